"""The biped tasks of thesis Chapters 5 and 6 at small N: steady state, acceleration,
deceleration, a 45 deg right turn and the stitched accel + steady + decel.

One steady-state gait is solved per session and reused as the apex for the other tasks.
The solves are session fixtures (test/conftest.py, test/helpers.py), shared with the
stitcher-node test; the turn is the one the planner node plans from its library
(``planned_turn``, test_ros_prerequisites.py).
"""

from __future__ import annotations

import math
import os

import numpy as np
import pytest

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from helpers import SPEED, request

from traj_gen.errors import InvalidRequest
from traj_gen.request import PlanRequest
from traj_gen.tasks import TASKS, get_task, validate_request
from traj_gen.tasks.contact_schedule import contact_windows, swing_nodes

# ----- no solver ------------------------------------------------------------------------

def test_registry_has_the_biped_tasks():
    for name in ("steady-state", "acceleration", "deceleration", "turn"):
        assert TASKS[name].robot == "biped"


def test_six_phase_schedule_of_figure_5_2():
    assert contact_windows(100) == {"left_foot": (17, 32), "right_foot": (67, 82)}
    assert contact_windows(24) == {"left_foot": (4, 7), "right_foot": (16, 19)}
    sw = swing_nodes(24)
    assert list(sw["right_foot"]) == list(range(1, 12))
    assert list(sw["left_foot"]) == list(range(13, 24))


@pytest.mark.parametrize("task, changes, field", [
    ("steady-state", {"robot": "monopod"}, "robot"),
    ("steady-state", {"target_speed": 12.0}, "target_speed"),
    ("steady-state", {"extras": {"swing_height": -1.0}}, "swing_height"),
    ("steady-state", {"extras": {"legs": 3}}, "extras.legs"),
    ("acceleration", {}, "extras.apex"),
    ("turn", {"extras": {"apex": {"q": [0.0] * 3, "dq": [0.0] * 10}}}, "extras.apex.q"),
    ("turn", {"extras": {"apex_from": "/nonexistent.npz"}}, "extras.apex_from"),
])
def test_validation_names_the_field(task, changes, field):
    req = PlanRequest(**{"robot": "biped", "task": task, **changes})
    with pytest.raises(InvalidRequest) as exc:
        validate_request(req)
    assert exc.value.field == field


def test_turn_sign_and_final_velocity():
    apex = {"q": [0, 0, 0.45, 0, 1.57, 0, 1.2, 1.6, 1.3, 1.7],
            "dq": [2.0, 0.1, 0, 0, 0, 0.3, 0, 0, 0, 0]}
    p = get_task("turn").params(PlanRequest(robot="biped", task="turn", turn_angle=45.0,
                                            extras={"apex": apex}))
    assert p.final_psi() == pytest.approx(-math.pi / 4)  # right turn = psi decreasing
    vx, vy = p.final_velocity_xy()
    assert math.hypot(vx, vy) == pytest.approx(math.hypot(2.0, 0.1))
    assert math.atan2(vy, vx) == pytest.approx(math.atan2(0.1, 2.0) - math.pi / 4)


# ----- solved -----------------------------------------------------------------------------

def test_steady_state_is_periodic_at_the_average_speed(steady):
    assert steady.success, steady.verification["failed"]
    ix = steady.coordinates.index("x")
    others = [i for i, c in enumerate(steady.coordinates) if c != "x"]
    assert np.max(np.abs(steady.q[-1, others] - steady.q[0, others])) < 1e-6  # (5.1)
    assert np.max(np.abs(steady.dq[-1] - steady.dq[0])) < 1e-6
    assert steady.q[-1, ix] - steady.q[0, ix] >= SPEED * steady.duration - 1e-6  # (5.4)
    checks = steady.verification["checks"]
    assert checks["task_contact_schedule"]["passed"] and checks["task_swing_height"]["passed"]


def test_acceleration_starts_at_rest_and_ends_at_the_apex(accel, steady, biped):
    assert accel.success, accel.verification["failed"]
    rest = np.asarray(biped.q_rest)
    assert np.max(np.abs(accel.q[0] - rest)) < 1e-6
    assert np.max(np.abs(accel.dq[0])) < 1e-6
    skip_x = [i for i, c in enumerate(accel.coordinates) if c != "x"]
    assert np.max(np.abs(accel.q[-1, skip_x] - steady.q[0, skip_x])) < 1e-6
    assert np.max(np.abs(accel.dq[-1] - steady.dq[0])) < 1e-6


def test_deceleration_starts_at_the_apex_and_ends_at_rest(decel, steady, biped):
    assert decel.success, decel.verification["failed"]
    assert np.max(np.abs(decel.q[0] - steady.q[0])) < 1e-6
    assert np.max(np.abs(decel.dq[0] - steady.dq[0])) < 1e-6
    skip_x = [i for i, c in enumerate(decel.coordinates) if c != "x"]
    assert np.max(np.abs(decel.q[-1, skip_x] - np.asarray(biped.q_rest)[skip_x])) < 1e-6
    assert np.max(np.abs(decel.dq[-1])) < 1e-6


def test_right_turn_45_reaches_heading_and_velocity_direction(planned_turn, apex_extras, steady):
    from traj_gen.tasks.turn import heading_errors

    # Planned by the planner node from the gait in its library (conftest.py), same problem.
    traj = planned_turn.trajectory
    assert traj is not None, planned_turn.result.message
    assert traj.success, traj.verification["failed"]
    params = get_task("turn").params(request("turn", extras=apex_extras, turn_angle=45.0))
    err = heading_errors(traj, params)
    assert err["system_deg"] < 1.0 and err["path_deg"] < 1.0
    ix, iy, ipsi = (traj.coordinates.index(c) for c in ("x", "y", "psi"))
    assert math.degrees(traj.q[-1, ipsi]) == pytest.approx(-45.0, abs=1.0)  # right: psi down
    start_dir = math.atan2(steady.dq[0, iy], steady.dq[0, ix])
    end_dir = math.atan2(traj.dq[-1, iy], traj.dq[-1, ix])
    assert math.degrees(end_dir - start_dir) == pytest.approx(-45.0, abs=1.0)
    # The node's library gave the apex with its gait file: the turn's default gait seed
    # ran, with its L-BFGS stage 0 (optimize/seeding.py, config/solver.yaml tasks.turn).
    seeding = traj.request["seeding"]
    assert seeding["strategy"] == "gait", seeding
    assert seeding["ladder"]["stage_options"]["initialize"]["hessian_approximation"] == \
        "limited-memory"


def test_stitched_accel_steady_decel_is_continuous(accel, steady, decel):
    from traj_gen.stitch import stitch

    long = stitch([accel, steady, steady, decel], join_tolerance=1e-5)
    assert long.verification["passed"]
    assert max(long.verification["join_gaps"]) < 1e-5
    assert long.duration == pytest.approx(accel.duration + 2 * steady.duration
                                          + decel.duration)
    # At every join the state is continuous (the placement moves only x, y, psi).
    k = len(accel.t) - 1
    assert np.max(np.abs(long.q[k] - accel.q[-1])) < 1e-9
