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
    from traj_gen.tasks.apex import apex_state

    return {"apex": apex_state(steady, source="test steady").as_extras()}


@pytest.fixture(scope="session")
def accel(biped, apex_extras):
    from biped_cases import plan_task

    return plan_task(biped, "acceleration", apex_extras)


@pytest.fixture(scope="session")
def decel(biped, apex_extras):
    from biped_cases import plan_task

    return plan_task(biped, "deceleration", apex_extras)
