"""Small-N biped solves shared by several test modules (the session fixtures in conftest.py).

N = 24 and final eps = 1 (four stages: J_initialize at 1000, J_time at 100 and 10, J_torque
at 1) keep each ladder at 2-3 min in the suite, two processes on two cores (2026-12-17, seed
0: steady 127 s, acceleration 185 s, deceleration 169 s, turn 106 s; to eps 1e-2 they took
166, 262, 251 and 171 s). The tests check the tasks, stitching and the ROS path, which do not
depend on how far eps is squeezed; the ladder to 1e-2 and 1e-4 is test_optimize_ladder's
(monopod). Every result must still pass the verifier at its eps.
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


def plan_task(biped: Any, task: str, extras: dict, gait: Any = None, **kw: Any) -> Any:
    """``gait``: the steady state the apex came from, in memory (plan's ``gait``), as a grid
    hands it to the tasks that start from its gait (the acceleration's ramp seed)."""
    from traj_gen.planning.planner import plan

    return plan(request(task, extras=extras, **kw), robot=biped, gait=gait)
