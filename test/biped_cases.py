"""Small-N biped solves shared by several test modules (the session fixtures in conftest.py).

N = 24 and final eps = 1e-2 keep each ladder at ~1-2.5 min on one shared core (measured:
steady 80 s, accel 118 s, turn 134 s); every result must also pass the verifier.
"""

from __future__ import annotations

from typing import Any

from traj_gen.request import PlanRequest

N = 24
FINAL_EPS = 1e-2
SPEED = 2.0
SEEDS = [0, 1, 2]


def request(task: str, **kw: Any) -> PlanRequest:
    return PlanRequest(robot="biped", task=task, target_speed=SPEED, nodes=N, seeds=SEEDS,
                       max_seed_attempts=len(SEEDS), final_eps=FINAL_EPS, backend="casadi",
                       **kw)


def plan_task(biped: Any, task: str, extras: dict, **kw: Any) -> Any:
    from traj_gen.optimize.planner import plan

    return plan(request(task, extras=extras, **kw), robot=biped)
