"""Rapid turn of thesis Chapter 6, (6.1)-(6.2): from the apex of the gait to the same apex with
the path and system heading turned by psi_turn.

Sign convention: a positive ``turn_angle`` (deg, PlanRequest.turn_angle) is a *right* turn,
clockwise seen from above, i.e. psi *decreasing* (psi is the world heading, counter-clockwise
positive, docs/model.md), as the thesis calls its positive turns right turns. A negative angle
turns left.

Thesis conditions (node indices 0-based here), with the apex state (q_ss, dq_ss) of the
steady-state gait at the same speed (apex.py; it starts at x = y = psi = 0):
    (6.1) q[0] = q_ss, dq[0] = dq_ss (bounds);
          q_end = q_ss except x, y, psi; dq_end = dq_ss except x', y' (equality constraints);
    (6.2) psi_end = -psi_turn (right turn positive) and the final base velocity is the apex
          velocity turned by the same angle: (x', y')_end = Rz(-psi_turn) (x', y')_ss.
          The thesis writes (|v| cos psi_turn, |v| sin psi_turn), which is the same when the
          apex velocity points along x; the rotated form is exact whatever the apex's lateral
          velocity, so the turn's end joins the rotated gait with no jump (stitch.py).
          ``final_velocity: heading`` uses the thesis's literal form instead.
    x_end, y_end free.
Departure: psi is bounded to within 90 deg of the start and of the end heading (the robot
bound is |psi| < 90 deg, which would forbid any overshoot of a 90 deg turn, yet the thesis
reports ~20 deg of it). Rz(psi) is the outermost rotation, so a wider psi has no singularity.
Defaults: T = 1.0 s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from traj_gen.errors import InvalidRequest
from traj_gen.tasks.apex import (
    APEX_EXTRA_KEYS,
    ApexTask,
    ApexTaskParams,
    apex_from_extras,
    check_range,
    constrain_end,
    fix_start_state,
    set_end_values,
    state_gap,
    task_extras,
)

_EXTRA_KEYS = (*APEX_EXTRA_KEYS, "final_velocity")
FINAL_VELOCITY = ("rotated", "heading")
TURN_LIMIT_DEG = 135.0


@dataclass(frozen=True)
class TurnParams(ApexTaskParams):
    """The apex (start and, turned, end), the gait's speed and T (ApexTaskParams), plus the
    turn."""

    turn_deg: float = 45.0  # deg, positive = right turn (psi decreasing)
    final_velocity: str = "rotated"  # "rotated" (exact join) | "heading" (thesis (6.2) literal)

    def validate(self) -> TurnParams:
        check_range("turn_angle", self.turn_deg, -TURN_LIMIT_DEG, TURN_LIMIT_DEG, "deg")
        super().validate()
        if self.final_velocity not in FINAL_VELOCITY:
            raise InvalidRequest("extras.final_velocity", f"allowed: {list(FINAL_VELOCITY)}, "
                                 f"got {self.final_velocity!r}")
        return self

    @property
    def delta(self) -> float:
        """The change of psi (rad): -turn, since a positive turn is to the right."""
        return -math.radians(self.turn_deg)

    def final_psi(self) -> float:
        return self.apex.value("psi") + self.delta

    def final_velocity_xy(self) -> tuple[float, float]:
        vx, vy = self.apex.rate("x"), self.apex.rate("y")
        c, s = math.cos(self.delta), math.sin(self.delta)
        if self.final_velocity == "heading":
            v = math.hypot(vx, vy)
            return v * math.cos(self.final_psi()), v * math.sin(self.final_psi())
        return c * vx - s * vy, s * vx + c * vy


class Turn(ApexTask):
    name = "turn"
    Params = TurnParams

    def params(self, request: Any) -> TurnParams:
        extras = task_extras(request, self.name, _EXTRA_KEYS)
        apex = apex_from_extras(extras, self.name)
        return TurnParams.from_apex(apex, request, extras,
                                    turn_deg=float(getattr(request, "turn_angle", 45.0)),
                                    final_velocity=extras.get("final_velocity", "rotated"))

    def heading_change(self, params: TurnParams) -> float:
        return params.delta

    # What set_values poses again on a problem built for another turn (built_problems.py).
    value_fields = ("turn_angle",)
    # The parameters a mirror image negates (planning/neighbours.py): a right turn's mirror
    # is a left turn.
    mirror_odd = ("turn_deg",)

    def apply(self, problem: Any, params: TurnParams) -> None:
        apex = params.apex
        # (6.1) end: the apex pose and rates except x, y, psi and x', y'.
        constrain_end(problem, "end_q", {c: apex.value(c) for c in apex.coordinates
                                         if c not in ("x", "y", "psi")}, rate=False)
        constrain_end(problem, "end_dq", {c: apex.rate(c) for c in apex.coordinates
                                          if c not in ("x", "y")}, rate=True)
        # (6.2): system heading and path heading turned by psi_turn (values: set_values).
        constrain_end(problem, "end_heading", {"psi": 0.0}, rate=False)
        constrain_end(problem, "end_velocity", {"x": 0.0, "y": 0.0}, rate=True)
        self.set_values(problem, params)

    def set_values(self, problem: Any, params: TurnParams) -> None:
        """What the turn angle decides: the heading's bounds and the end's heading and
        velocity; the start is set again with them (the bounds cover node 0 too)."""
        apex = params.apex
        psi0, psi_end = apex.value("psi"), params.final_psi()
        # Heading within 90 deg of both ends (module docstring, departure).
        problem.set_bounds("psi", min(psi0, psi_end) - math.pi / 2,
                              max(psi0, psi_end) + math.pi / 2)
        # (6.1) start: the apex state (bounds).
        fix_start_state(problem, apex.q, apex.dq)
        vx, vy = params.final_velocity_xy()
        set_end_values(problem, "end_heading", {"psi": psi_end})
        set_end_values(problem, "end_velocity", {"x": vx, "y": vy})

    def check(self, traj: Any, params: TurnParams, body_weight: float,
              eps: float) -> dict[str, tuple[float, float]]:
        apex = params.apex
        idx = {c: i for i, c in enumerate(traj.coordinates)}
        vx, vy = params.final_velocity_xy()
        end_v = traj.dq[-1, [idx["x"], idx["y"]]]
        return {"task_start_apex": (state_gap(traj, 0, apex.q, apex.dq), 1e-6),
                "task_end_apex": (state_gap(traj, -1, apex.q, apex.dq,
                                            skip_q=("x", "y", "psi"), skip_dq=("x", "y")), 1e-6),
                "task_end_heading": (abs(float(traj.q[-1, idx["psi"]]) - params.final_psi()),
                                     1e-6),
                "task_end_velocity": (float(np.max(np.abs(end_v - [vx, vy]))), 1e-6)}


def heading_errors(traj: Any, params: TurnParams) -> dict[str, float]:
    """Final system-heading and path-heading errors (deg) against the commanded turn."""
    idx = {c: i for i, c in enumerate(traj.coordinates)}
    apex = params.apex
    target_path = math.atan2(apex.rate("y"), apex.rate("x")) + params.delta
    if params.final_velocity == "heading":
        target_path = params.final_psi()
    path = math.atan2(traj.dq[-1, idx["y"]], traj.dq[-1, idx["x"]])
    wrap = lambda a: (a + math.pi) % (2 * math.pi) - math.pi  # noqa: E731
    return {"system_deg": math.degrees(abs(wrap(traj.q[-1, idx["psi"]] - params.final_psi()))),
            "path_deg": math.degrees(abs(wrap(path - target_path)))}
