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

from traj_gen.tasks.apex import (
    APEX_EXTRA_KEYS,
    ApexTask,
    ApexTaskParams,
    apex_from_extras,
    check_range,
    constrain_end,
    fix_start_state,
    reject_turn,
    state_gap,
    task_extras,
)

_EXTRA_KEYS = (*APEX_EXTRA_KEYS, "x_max")


@dataclass(frozen=True)
class DecelerationParams(ApexTaskParams):
    """The apex (the start), the speed of its gait and T (ApexTaskParams), plus x's bound."""

    x_max: float | None = None  # m, upper bound of x (None: the robot's, 2 m)

    def validate(self) -> DecelerationParams:
        super().validate()
        if self.x_max is not None:
            check_range("x_max", self.x_max, 0.1, 50.0, "m")
        return self


class Deceleration(ApexTask):
    name = "deceleration"
    ramp = "out"  # its gait seed ramps the gait out to rest
    Params = DecelerationParams

    def params(self, request: Any) -> DecelerationParams:
        extras = task_extras(request, self.name, _EXTRA_KEYS)
        reject_turn(request, self.name)
        apex = apex_from_extras(extras, self.name)
        return DecelerationParams.from_apex(apex, request, extras, x_max=extras.get("x_max"))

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
