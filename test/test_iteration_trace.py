"""The iteration trace (every Ipopt iteration's time, mu, regularization, steps and KKT
factorizations), its per-stage summary, and the ladder's per-stage Ipopt options."""

from __future__ import annotations

import math
import os

import numpy as np
import pyomo.environ as pe
import pytest
import yaml

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from traj_gen.optimize.backends import SolveOptions, get_backend
from traj_gen.optimize.backends.base import TRACE_KEYS
from traj_gen.optimize.backends.solver_log import (
    factorizations_per_iteration,
    pivot_tolerance_per_iteration,
)
from traj_gen.optimize.iteration_profile import summarize
from traj_gen.optimize.ladder import LadderConfig, Stage


def concave_nlp() -> pe.ConcreteModel:
    """Maximizing a bowl inside a box: the Hessian is negative definite, so the first steps
    (before the barrier terms of the active bounds dominate) need Ipopt to regularize it."""
    m = pe.ConcreteModel()
    m.x = pe.Var(bounds=(-1, 2), initialize=0.3)
    m.y = pe.Var(bounds=(-1, 2), initialize=0.2)
    m.c = pe.Constraint(expr=m.x + m.y <= 1.5)
    m.obj = pe.Objective(expr=-(m.x - 0.1) ** 2 - (m.y + 0.2) ** 2)
    return m


def test_casadi_trace_has_every_iteration_and_sees_regularization() -> None:
    m = concave_nlp()
    backend = get_backend("casadi")
    backend.prepare(m)
    res = backend.solve(m, SolveOptions(tol=1e-8, trace_iterations=True))
    assert res.status == "solved"
    trace = res.trace
    assert set(trace) == set(TRACE_KEYS)
    assert all(len(v) == res.iterations + 1 for v in trace.values())  # iteration 0 included
    steps = range(1, res.iterations + 1)
    assert all(trace["time"][k] > 0 for k in steps)
    assert sum(trace["time"]) <= res.wall_time + 1e-3
    # the solving thread's CPU time: never negative, never more than the wall time it took
    assert all(trace["cpu_time"][k] >= 0 for k in steps)
    assert sum(trace["cpu_time"]) <= sum(trace["time"]) + 1e-3
    # A regularized step costs at least one factorization more (delta_w = 0 is tried first);
    # an unregularized one exactly one, and the trace lines the two up.
    regularized = [k for k in steps if trace["regularization"][k] > 0]
    assert regularized and regularized[0] == 1
    for k in steps:
        assert (trace["factorizations"][k] >= 2) == (k in regularized), k
    assert all(trace["mu"][k] > 0 for k in steps)
    # without the option, no trace and no journal
    plain = backend.solve(concave_nlp(), SolveOptions(tol=1e-8))
    assert plain.trace == {} and plain.iterations == res.iterations


def test_factorization_counts_per_iteration_from_the_journal() -> None:
    text = ("*** Beginning Iteration 0 from the following point:\n"
            "Number of trial factorizations performed: 1\n"
            "*** Beginning Iteration 1 from the following point:\n"
            "Number of trial factorizations performed: 3\n"
            "Number of trial factorizations performed: 1\n"  # a second-order correction
            "*** Beginning Iteration 2 from the following point:\n")
    assert factorizations_per_iteration(text) == [1, 4, 0]


def test_pivot_tolerance_per_iteration_from_the_journal() -> None:
    text = ("*** Beginning Iteration 0 from the following point:\n"
            "*** Beginning Iteration 1 from the following point:\n"
            "Asking augmented system solver to improve quality of its solutions.\n"
            "Increasing pivot tolerance for MUMPS from 1.00e-06 to 1.00e-03.\n"
            "*** Beginning Iteration 2 from the following point:\n"
            "*** Beginning Iteration 3 from the following point:\n"
            "Increasing pivot tolerance for MUMPS from 1.00e-03 to 3.16e-02.\n")
    values = pivot_tolerance_per_iteration(text)
    assert np.isnan(values[0]) and values[1:] == [1e-3, 1e-3, 3.16e-2]


def test_profile_summarizes_the_steps_not_the_start() -> None:
    trace = {"time": [9.0, 0.1, 0.1, 0.4, 0.2], "cpu_time": [1.0, 0.1, 0.1, 0.3, 0.05],
             "mu": [0.1, 0.1, 1e-2, 1e3, 1e-3],
             "regularization": [0.0, 0.0, 1e-4, 1e2, 0.0],
             "alpha_pr": [0.0, 1.0, 1.0, 1e-3, 0.5], "factorizations": [0, 1, 2, 5, 1]}
    p = summarize([trace])
    assert p["ms_per_iteration"] == pytest.approx(150.0)  # median of 0.1, 0.1, 0.4, 0.2 s
    assert p["cpu_ms_per_iteration"] == pytest.approx(100.0)
    assert p["factorizations_per_iteration"] == pytest.approx(9 / 4)
    assert p["regularized_share"] == pytest.approx(0.5)
    assert p["max_lg_rg"] == pytest.approx(2.0) and p["max_lg_mu"] == pytest.approx(3.0)
    # only iteration 3 is degenerate (5 factorizations and a step of 1e-3)
    assert p["degenerate_share"] == pytest.approx(0.25)
    assert p["degenerate_time_share"] == pytest.approx(0.4 / 0.8)
    never = summarize([{**trace, "regularization": [0.0] * 5}])
    assert "max_lg_rg" not in never and never["regularized_share"] == 0.0
    assert summarize([]) == {} and all(math.isfinite(v) for v in p.values())


def test_stage_options_apply_per_kind_of_stage_and_last_to_the_final_stage() -> None:
    cfg = LadderConfig.from_dict({
        "ipopt_extra": {"tol": 1e-6, "mu_init": 0.1},
        "warm_extra": {"mu_init": 1e-4},
        "stage_options": {"torque": {"tol": 1e-3}, "final": {"tol": 1e-7}}})
    torque = Stage(5, 1e-2, "torque")
    assert cfg.options_for(torque, final=False, warm_multipliers=True) == {
        "tol": 1e-3, "mu_init": 1e-4}
    assert cfg.options_for(torque, final=True, warm_multipliers=False) == {
        "tol": 1e-7, "mu_init": 0.1}
    assert cfg.options_for(Stage(0, 1e3, "initialize"), False, False)["tol"] == 1e-6
    with pytest.raises(ValueError, match=r"unknown stage kinds \['warm'\].*allowed"):
        LadderConfig.from_dict({"stage_options": {"warm": {}}})
    # "{initialize: {hessian_approximation:limited-memory}}": YAML's key without a value
    typo = yaml.safe_load("{initialize: {hessian_approximation:limited-memory}}")
    with pytest.raises(ValueError, match=r"stage_options.initialize: Ipopt options without a "
                       r"value \['hessian_approximation:limited-memory'\]"):
        LadderConfig.from_dict({"stage_options": typo})


def test_warm_multiplier_policy_has_a_final_entry_over_the_objectives() -> None:
    cfg = LadderConfig.from_dict({"warm_multipliers": {
        "initialize": False, "time": True, "torque": False, "final": True}})
    torque = Stage(6, 1e-3, "torque")
    assert not cfg.wants_multipliers(torque, final=False)
    assert cfg.wants_multipliers(torque, final=True)
    assert cfg.wants_multipliers(Stage(1, 1e2, "time"), final=False)
    without = LadderConfig.from_dict({"warm_multipliers": {"torque": False}})
    assert not without.wants_multipliers(torque, final=True)  # no "final": the objective's
    with pytest.raises(ValueError, match=r"warm_multipliers: unknown stage kinds \['last'\]"):
        LadderConfig.from_dict({"warm_multipliers": {"last": True}})


def test_robot_section_merges_over_the_ladder(tmp_path, monkeypatch) -> None:
    from traj_gen.planning.planner import PlannerSettings

    (tmp_path / "solver.yaml").write_text(
        "ladder:\n  tol: 1.0e-6\n  stage_options: {torque: {tol: 1.0e-4}}\n"
        "robots:\n  biped:\n    ladder:\n      stage_options: {initialize: {mu_strategy: "
        "monotone}}\n")
    monkeypatch.setenv("TRAJ_GEN_CONFIG", str(tmp_path))
    biped = PlannerSettings.load(robot="biped").ladder
    assert biped.stage_options == {"torque": {"tol": 1e-4},
                                   "initialize": {"mu_strategy": "monotone"}}
    assert PlannerSettings.load(robot="monopod").ladder.stage_options == {
        "torque": {"tol": 1e-4}}
    assert PlannerSettings.load().ladder.tol == 1e-6


def test_task_section_merges_over_the_robot_section(tmp_path, monkeypatch) -> None:
    from traj_gen.planning.planner import PlannerSettings

    (tmp_path / "solver.yaml").write_text(
        "ladder:\n  stage_options: {torque: {tol: 1.0e-4}}\n"
        "robots:\n  biped:\n    ladder:\n      stage_options: {initialize: {mu_strategy: "
        "monotone}}\n"
        "tasks:\n  turn:\n    ladder:\n      stage_options: {initialize: {mu_strategy: "
        "adaptive, mu_init: 0.01}}\n")
    monkeypatch.setenv("TRAJ_GEN_CONFIG", str(tmp_path))
    turn = PlannerSettings.load(robot="biped", task="turn").ladder
    assert turn.stage_options == {"torque": {"tol": 1e-4},
                                  "initialize": {"mu_strategy": "adaptive", "mu_init": 0.01}}
    steady = PlannerSettings.load(robot="biped", task="steady-state").ladder
    assert steady.stage_options["initialize"] == {"mu_strategy": "monotone"}


def test_shipped_turn_section_starts_monotone_and_falls_back_adaptive() -> None:
    from traj_gen.optimize.ladder import Stage
    from traj_gen.planning.planner import PlannerSettings

    cfg = PlannerSettings.load(robot="biped", task="turn").ladder
    stage0 = Stage(0, cfg.eps_start, "initialize")
    first = cfg.options_for(stage0, final=False, warm_multipliers=False)
    assert first["mu_strategy"] == "monotone"
    # L-BFGS first, but only from the gait seed (seeding.ladder), and its fallback is the
    # exact Hessian with adaptive mu, not L-BFGS again
    assert "hessian_approximation" not in first
    seeded = PlannerSettings.load(robot="biped", task="turn").seeded_ladder
    assert seeded["stage_options"]["initialize"] == {"hessian_approximation": "limited-memory"}
    assert cfg.fallback_options["initialize"] == {"mu_strategy": "adaptive",
                                                  "hessian_approximation": "exact"}
    other = PlannerSettings.load(robot="biped", task="deceleration").ladder
    assert "mu_strategy" not in other.options_for(stage0, final=False, warm_multipliers=False)
