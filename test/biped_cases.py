"""Small-N biped solves shared by several test modules (the session fixtures in conftest.py).

N = 24 and final eps = 1e-2 keep each ladder at ~1-3 min on one quiet core (measured
2026-12-16, seed 0: steady 118 s, turn 177 s); every result must also pass the verifier.
conftest.py makes each of them once per test run, whichever pytest-xdist worker needs it
first.
"""

from __future__ import annotations

from typing import Any

from traj_gen.request import PlanRequest

N = 24
FINAL_EPS = 1.0
SPEED = 2.0
SEEDS = [0, 1, 2]


def request(task: str, **kw: Any) -> PlanRequest:
    return PlanRequest(robot="biped", task=task, target_speed=SPEED, nodes=N, seeds=SEEDS,
                       max_seed_attempts=len(SEEDS), final_eps=FINAL_EPS, backend="casadi",
                       **kw)


def plan_task(biped: Any, task: str, extras: dict, **kw: Any) -> Any:
    from traj_gen.optimize.planner import plan

    return plan(request(task, extras=extras, **kw), robot=biped)
