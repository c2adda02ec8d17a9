"""Shared test setup: quiet BLAS threads, an isolated ROS graph and a per-session EOM cache."""

import os

# Bundled BLAS/MUMPS threads spin on 2 cores (prototype finding 7); set before numpy loads.
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
# Keep DDS discovery on this machine and away from other test runs' graphs.
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("ROS_DOMAIN_ID", str(100 + os.getpid() % 100))


# ----- small-N biped solutions, solved once per session and shared across modules -----

import pytest


@pytest.fixture(scope="session")
def biped():
    from traj_gen.model import load_robot

    return load_robot("biped")


@pytest.fixture(scope="session")
def steady(biped):
    from biped_cases import request

    from traj_gen.optimize.planner import plan

    return plan(request("steady-state"), robot=biped)


@pytest.fixture(scope="session")
def apex_extras(steady):
    from biped_cases import request

    from traj_gen.runner import request_key
    from traj_gen.tasks.apex import apex_state

    # Named as the runner names a resolved prerequisite ("task:request_key"): then the
    # session's accel is the very problem the runner poses for biped_accel_2ms at this N, and
    # test_runner resumes it as a seed instead of solving it again.
    source = f"steady-state:{request_key(request('steady-state'))}"
    return {"apex": apex_state(steady, source=source).as_extras()}


@pytest.fixture(scope="session")
def accel(biped, apex_extras):
    from biped_cases import plan_task

    return plan_task(biped, "acceleration", apex_extras)


@pytest.fixture(scope="session")
def decel(biped, apex_extras):
    from biped_cases import plan_task

    return plan_task(biped, "deceleration", apex_extras)


@pytest.fixture(scope="session")
def planned_turn(biped, steady, apex_extras, tmp_path_factory):
    """The 45 deg right turn from the steady gait's apex, solved once per session: by a real
    planner node asked for a turn *without* an apex, the gait being in its library
    (test_ros_prerequisites checks the node's answer; test_tasks_biped the turn itself), or,
    where rclpy is missing, by plan() with the apex given."""
    from types import SimpleNamespace

    try:
        import rclpy  # noqa: F401
    except ImportError:
        from biped_cases import plan_task

        return SimpleNamespace(trajectory=plan_task(biped, "turn", apex_extras, turn_angle=45.0))
    from test_ros_prerequisites import plan_turn_through_node

    return plan_turn_through_node(steady, tmp_path_factory.mktemp("turn_library"))
