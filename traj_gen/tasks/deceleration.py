"""Deceleration of thesis Section 5.1.2, (5.6): from the apex of the gait to rest, x free.

Thesis conditions (node indices 0-based here):
    q[0] = q_steady-state with x = 0, dq[0] = dq_steady-state (bounds), the steady-state
    state being the apex (first sample) of the gait at the same speed (apex.py);
    q_end = q_rest except x, dq_end = 0 (equality constraints): the robot stands with all
    links stacked vertically, y = 0 and facing +x; the optimizer picks the stopping distance.
No contact schedule (contact-implicit). Defaults: T = 1.0 s.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from traj_gen.errors import InvalidRequest
from traj_gen.tasks.apex import (
    BIPED_COORDINATES,
    ApexState,
    apex_from_extras,
    apex_prerequisites,
    check_range,
    constrain_end,
    fix_start_state,
    speed_of,
    state_gap,
    task_extras,
)

_EXTRA_KEYS = ("horizon", "apex", "apex_from", "x_max")


@dataclass(frozen=True)
class DecelerationParams:
    # The apex state as plain tuples, so the params stay JSON-ready (trajectory metadata).
    apex_q: tuple[float, ...] = ()
    apex_dq: tuple[float, ...] = ()
    apex_source: str = ""
    speed: float = 2.0  # m/s, the speed of the gait whose apex is the start
    horizon: float = 1.0  # s, T of (3.32)
    x_max: float | None = None  # m, upper bound of x (None: the robot's, 2 m)

    def validate(self) -> DecelerationParams:
        check_range("target_speed", self.speed, 0.0, 10.0, "m/s")
        check_range("horizon", self.horizon, 0.05, 5.0, "s")
        if self.x_max is not None:
            check_range("x_max", self.x_max, 0.1, 50.0, "m")
        return self

    @property
    def apex(self) -> ApexState:
        return ApexState(BIPED_COORDINATES, self.apex_q, self.apex_dq, self.apex_source)


class Deceleration:
    name = "deceleration"
    robot = "biped"
    Params = DecelerationParams

    def params(self, request: Any) -> DecelerationParams:
        extras = task_extras(request, self.name, _EXTRA_KEYS)
        if getattr(request, "turn_angle", 0.0) not in (0, 0.0):
            raise InvalidRequest("turn_angle", f"{self.name} does not turn; allowed: 0")
        apex = apex_from_extras(extras, self.name)
        return DecelerationParams(
            apex_q=apex.q, apex_dq=apex.dq, apex_source=apex.source,
            speed=speed_of(request, 2.0),
            horizon=extras.get("horizon", 1.0),
            x_max=extras.get("x_max")).validate()

    def prerequisites(self, request: Any) -> list:
        return apex_prerequisites(request)

    def horizon(self, params: DecelerationParams) -> float:
        return params.horizon

    def apply(self, problem: Any, params: DecelerationParams) -> None:
        if params.x_max is not None:
            problem.set_bounds("x", problem.robot.bounds["x"][0], params.x_max)
        apex = params.apex
        q0 = np.asarray(apex.q, dtype=float).copy()
        q0[problem.ci("x")] = 0.0
        # (5.6) start: the apex state at the origin (bounds).
        fix_start_state(problem, q0, apex.dq)
        # (5.6) end: q_rest except x, at rest.
        rest = problem.robot.q_rest
        coords = problem.robot.coordinates
        constrain_end(problem, "end_q", {c: float(rest[i]) for i, c in enumerate(coords)
                                         if c != "x"}, rate=False)
        constrain_end(problem, "end_dq", dict.fromkeys(coords, 0.0), rate=True)

    def check(self, traj: Any, params: DecelerationParams, body_weight: float,
              eps: float) -> dict[str, tuple[float, float]]:
        from traj_gen.model import load_robot

        rest = np.asarray(load_robot(traj.robot).q_rest, dtype=float)
        q0 = np.asarray(params.apex.q, dtype=float).copy()
        q0[traj.coordinates.index("x")] = 0.0
        return {"task_start_apex": (state_gap(traj, 0, q0, params.apex.dq), 1e-6),
                "task_end_rest": (state_gap(traj, -1, rest, np.zeros_like(rest),
                                            skip_q=("x",)), 1e-6)}
