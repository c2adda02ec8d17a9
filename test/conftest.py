"""Shared test setup: quiet BLAS threads, an isolated ROS graph per test process, the
small biped solves shared across modules, and how pytest-xdist splits the suite."""

import os

import pytest

# Bundled BLAS/MUMPS threads spin on 2 cores (80 % system time; single threads ran ~20 %
# faster and repeatable); set before numpy loads.
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
# Keep DDS discovery on this machine and away from other test runs' graphs.
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
# Each test process its own domain. Under pytest-xdist (setup.cfg: at most 4 workers,
# gw0-gw3) the workers of one run share the controller's pid as parent, so their domains
# differ; they must override the domain they inherit from the controller, or one worker's
# planner answers the other's clients.
_WORKER = os.environ.get("PYTEST_XDIST_WORKER", "")
if _WORKER.startswith("gw"):
    os.environ["ROS_DOMAIN_ID"] = str(100 + (os.getppid() % 25) * 4 + int(_WORKER[2:]) % 4)
else:
    os.environ.setdefault("ROS_DOMAIN_ID", str(100 + os.getpid() % 100))


# ----- how pytest-xdist splits the suite (setup.cfg: -n auto) -----

# A work unit is a module, so a module fixture (a Dask cluster, a ladder at N = 14) is built
# once. The session's biped solves below are made once per run whichever worker needs them
# first (_once_per_run). The long units go first, in an order that lets the two chains run
# side by side: the steady state, acceleration and deceleration on one worker (the
# stitch/replay module needs all three), the grid and then the turn on the other; the
# modules that only read those solves come last.
_FIRST = ("test/test_ros_stitch_replay.py", "test/test_grid.py", "test/test_colcon_build.py",
          "test/test_ros_prerequisites.py", "test/test_bench_harness.py",
          "test/test_optimize_ladder.py")
_LAST = ("test/test_prerequisites.py", "test/test_runner.py", "test/test_tasks_biped.py")


def _module(nodeid: str) -> str:
    return nodeid.split("::", 1)[0]


def pytest_xdist_make_scheduler(config, log):
    # (xdist's --dist loadgroup cannot group across modules under pytest 9: it renames node
    # ids through an attribute pytest 9 no longer reads, so its groups are silently ignored.)
    from xdist.scheduler import LoadScopeScheduling

    class ByModule(LoadScopeScheduling):
        def _split_scope(self, nodeid: str) -> str:
            return _module(nodeid)

    return ByModule(config, log)


def pytest_collection_modifyitems(config, items):
    def rank(item):
        module = _module(item.nodeid)
        if module in _FIRST:
            return _FIRST.index(module)
        return len(_FIRST) + 1 + _LAST.index(module) if module in _LAST else len(_FIRST)

    items.sort(key=rank)  # stable: collection order within a rank


def _once_per_run(tmp_path_factory, name, make):
    """``make()`` once per test run: the first test process that needs it makes it (holding
    a lock) and pickles it into the run's temporary folder; under pytest-xdist the other
    workers wait for the lock and load it. A ``make()`` that raises leaves nothing behind."""
    import fcntl
    import pickle

    base = tmp_path_factory.getbasetemp()
    shared = base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base
    path = shared / f"shared-{name}.pkl"
    with open(shared / f"shared-{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if path.is_file():
            return pickle.loads(path.read_bytes())
        value = make()
        tmp = path.with_suffix(".tmp")
        tmp.write_bytes(pickle.dumps(value))
        tmp.replace(path)
        return value


# ----- small-N biped solutions, solved once per session and shared across modules -----

@pytest.fixture(scope="session")
def biped():
    from traj_gen.model import load_robot

    return load_robot("biped")


@pytest.fixture(scope="session")
def steady(biped, tmp_path_factory):
    from helpers import request

    from traj_gen.planning.planner import plan

    return _once_per_run(tmp_path_factory, "steady",
                         lambda: plan(request("steady-state"), robot=biped))


@pytest.fixture(scope="session")
def apex_extras(steady):
    from helpers import request

    from traj_gen.planning.keys import request_key
    from traj_gen.tasks.apex import apex_state

    # Named as the runner names a resolved prerequisite ("task:request_key"): then the
    # session's accel is the very problem the runner poses for biped_accel_2ms at this N, and
    # test_runner resumes it as a seed instead of solving it again.
    source = f"steady-state:{request_key(request('steady-state'))}"
    return {"apex": apex_state(steady, source=source).as_extras()}


@pytest.fixture(scope="session")
def accel(biped, steady, apex_extras, tmp_path_factory):
    from helpers import plan_task

    # With its gait, as the grid plans it: the ramp seed. From the line, with the warm
    # monotone torque stages, it took 925 iterations at this N; from the ramp 717.
    return _once_per_run(tmp_path_factory, "accel",
                         lambda: plan_task(biped, "acceleration", apex_extras, gait=steady))


@pytest.fixture(scope="session")
def decel(biped, apex_extras, tmp_path_factory):
    from helpers import plan_task

    return _once_per_run(tmp_path_factory, "decel",
                         lambda: plan_task(biped, "deceleration", apex_extras))


@pytest.fixture(scope="session")
def planned_turn(biped, steady, apex_extras, tmp_path_factory):
    """The 45 deg right turn from the steady gait's apex, solved once per run: by a real
    planner node asked for a turn *without* an apex, the gait being in its library
    (test_ros_prerequisites checks the node's answer; test_tasks_biped the turn itself), or,
    where rclpy is missing, by plan() with the apex given."""

    def make():
        from types import SimpleNamespace

        try:
            import rclpy  # noqa: F401
        except ImportError:
            from helpers import plan_task

            return SimpleNamespace(
                trajectory=plan_task(biped, "turn", apex_extras, turn_angle=45.0))
        from test_ros_prerequisites import plan_turn_through_node

        return plan_turn_through_node(steady, tmp_path_factory.mktemp("turn_library"))

    return _once_per_run(tmp_path_factory, "planned_turn", make)
