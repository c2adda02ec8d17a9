"""Acceleration of thesis Section 5.1.2, (5.5): from rest at the origin to the apex of the gait.

Thesis conditions (node indices 0-based here):
    q[0] = q_rest with x = 0 (all links stacked vertically, feet on the ground, facing +x),
    dq[0] = 0 (set by bounds);
    q_end = q_steady-state except x, dq_end = dq_steady-state (equality constraints), where
    the steady-state state is the *apex* (first sample) of the steady-state gait at the same
    speed (traj_gen/tasks/apex.py).
No contact schedule: contact is free (contact-implicit), as in the thesis. Defaults: T = 1.0 s.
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
    constrain_end,
    fix_start_state,
    reject_turn,
    state_gap,
    task_extras,
)


@dataclass(frozen=True)
class AccelerationParams(ApexTaskParams):
    """The apex (the goal), the speed of its gait and T (ApexTaskParams); nothing else."""


class Acceleration(ApexTask):
    name = "acceleration"
    ramp = "in"  # its gait seed ramps the gait in from rest
    Params = AccelerationParams

    def params(self, request: Any) -> AccelerationParams:
        extras = task_extras(request, self.name, APEX_EXTRA_KEYS)
        reject_turn(request, self.name)
        apex = apex_from_extras(extras, self.name)
        return AccelerationParams.from_apex(apex, request, extras)

    def apply(self, problem: Any, params: AccelerationParams) -> None:
        rest = np.asarray(problem.robot.q_rest, dtype=float).copy()
        rest[problem.ci("x")] = 0.0
        # (5.5) start: q_rest at the origin, at rest (bounds).
        fix_start_state(problem, rest, np.zeros_like(rest))
        # (5.5) end: the apex state of the gait, x free.
        apex = params.apex
        constrain_end(problem, "end_q", {c: apex.value(c) for c in apex.coordinates if c != "x"},
                      rate=False)
        constrain_end(problem, "end_dq", {c: apex.rate(c) for c in apex.coordinates}, rate=True)

    def check(self, traj: Any, params: AccelerationParams, body_weight: float,
              eps: float) -> dict[str, tuple[float, float]]:
        from traj_gen.model import load_robot

        rest = np.asarray(load_robot(traj.robot).q_rest, dtype=float).copy()
        rest[traj.coordinates.index("x")] = 0.0
        apex = params.apex
        return {"task_start_rest": (state_gap(traj, 0, rest, np.zeros_like(rest)), 1e-6),
                "task_end_apex": (state_gap(traj, -1, apex.q, apex.dq, skip_q=("x",)), 1e-6)}
