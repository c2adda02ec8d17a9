"""A built problem used again (planning/built_problems.py): by the same process for a request
of the same layout on another surface, with the same result as a new build; and kept by the
solver child that answered, for the next solve (planning/solver_process.py)."""

from __future__ import annotations

import time

import pytest

from traj_gen.planning import built_problems
from traj_gen.planning.planner import plan
from traj_gen.planning.seed_processes import ProcessSettings
from traj_gen.planning.solver_process import SolverChild, close_idle_solvers, idle_solvers
from traj_gen.request import PlanRequest


def _hop(mu: float, seed: int = 0) -> PlanRequest:
    return PlanRequest(robot="monopod", task="monopod-hop", mu=mu, nodes=8, seeds=[seed],
                       max_seed_attempts=1, final_eps=1.0, backend="casadi")


def _result(traj) -> tuple[int, float]:
    return sum(int(s.iterations) for s in traj.stages), float(traj.stages[-1].objective)


def test_a_kept_problem_solves_another_surface_as_a_new_build_does() -> None:
    built_problems.forget_all()
    first = plan(_hop(0.2))
    assert "build_problem_s" in first.request["timings"]
    kept = plan(_hop(0.6))
    assert "kept_problem_s" in kept.request["timings"]
    assert "build_problem_s" not in kept.request["timings"]
    assert kept.request["mu"] == 0.6 and kept.verification["passed"]
    built_problems.forget_all()
    new = plan(_hop(0.6))
    assert "build_problem_s" in new.request["timings"]
    assert _result(kept) == _result(new)
    again = plan(_hop(0.2))  # and back: the kept problem forgot the other surface
    assert _result(again) == _result(first)


def _answer(child: SolverChild, limit_s: float = 120.0):
    t0 = time.monotonic()
    while child.outcome is None and time.monotonic() - t0 < limit_s:
        child.messages()
        time.sleep(0.05)
    return child.outcome


def test_the_child_that_answered_serves_the_next_request_without_a_build() -> None:
    close_idle_solvers()
    try:
        first = SolverChild(_hop(0.2))
        outcome = _answer(first)
        assert outcome is not None and outcome.kind == "trajectory"
        assert idle_solvers() == [first.pid]
        second = SolverChild(_hop(0.6, seed=1))
        assert second.pid == first.pid and not idle_solvers()
        outcome = _answer(second)
        assert outcome is not None and outcome.kind == "trajectory"
        timings = outcome.value.request["timings"]
        assert "kept_problem_s" in timings and "build_problem_s" not in timings
        third = SolverChild(_hop(0.2))
        third.messages()
        third.stop()  # an ended child is never used again
        assert third.pid == first.pid and not idle_solvers()
        fourth = SolverChild(_hop(0.2))
        assert fourth.pid != first.pid
        fourth.stop()
    finally:
        close_idle_solvers()


def test_keep_solvers_false_ends_the_child_that_answered() -> None:
    close_idle_solvers()
    child = SolverChild(_hop(0.2), keep=False)
    outcome = _answer(child)
    assert outcome is not None and outcome.kind == "trajectory"
    assert not idle_solvers() and not child.process.is_alive()
    assert ProcessSettings.load({"processes": {"keep_solvers": False}}).keep_solvers is False
    with pytest.raises(ValueError, match=r"processes\.keep_solvers: allowed true or false"):
        ProcessSettings.load({"processes": {"keep_solvers": "sometimes"}})


def _turn(angle: float, mu: float = 1.0) -> PlanRequest:
    apex = {"q": [0.0, 0.0, 0.9, 0.0, 1.5, 0.0, 1.4, 1.6, 1.7, 1.5],
            "dq": [2.0, 0.1, 0.0, 0.0, 0.0, 0.0, 0.5, -0.5, -0.5, 0.5]}
    return PlanRequest(robot="biped", task="turn", turn_angle=angle, mu=mu, nodes=6,
                       seeds=[0], extras={"apex": apex}, backend="casadi")


def _nlp_data(built: built_problems.Built) -> list:
    """What Ipopt is given: the bounds, p, x0, and the objective and constraints at x0."""
    import casadi as ca

    idx, nlp = built.index, built.backend.nlp
    x0, p = idx.primal(), nlp.param_values()
    f, g = ca.Function("fg", [nlp.x, nlp.p], [nlp.f, nlp.g])(x0, p)
    return [*idx.var_bounds(), *idx.con_bounds(), p, x0, f.full().ravel(), g.full().ravel()]


def _gait(speed: float, mu: float = 1.0) -> PlanRequest:
    return PlanRequest(robot="biped", task="steady-state", target_speed=speed, mu=mu,
                       nodes=6, seeds=[0], backend="casadi")


@pytest.mark.parametrize(("first", "other"), [
    (_turn(45.0), _turn(-60.0, mu=0.4)),  # another angle, the other way, another surface
    (_gait(2.0), _gait(3.0, mu=0.5)),  # another speed
])
def test_a_kept_problem_poses_another_request_exactly_as_a_new_build(
        first: PlanRequest, other: PlanRequest) -> None:
    import numpy as np

    from traj_gen.optimize.backends import get_backend

    new_backend = lambda: get_backend("casadi")  # noqa: E731
    built_problems.forget_all()
    _built, kept = built_problems.built_problem(first, None, new_backend)
    assert not kept
    posed, kept = built_problems.built_problem(other, None, new_backend)
    assert kept and posed.params == posed.task.params(other)
    data = [np.array(a, dtype=float) for a in _nlp_data(posed)]
    built_problems.forget_all()
    fresh, kept = built_problems.built_problem(other, None, new_backend)
    assert not kept
    for a, b in zip(data, _nlp_data(fresh), strict=True):
        np.testing.assert_array_equal(a, np.array(b, dtype=float))
    assert posed.problem.coordinate_bounds == fresh.problem.coordinate_bounds


def test_a_kept_child_that_died_while_idle_is_replaced() -> None:
    import os
    import signal

    close_idle_solvers()
    try:
        first = SolverChild(_hop(0.2))
        assert _answer(first).kind == "trajectory"
        [idle] = idle_solvers()
        os.kill(idle, signal.SIGKILL)  # the OOM killer, say, while it waits
        first.process.join(5.0)
        second = SolverChild(_hop(0.6))
        assert second.pid != idle
        assert _answer(second).kind == "trajectory"
    finally:
        close_idle_solvers()
