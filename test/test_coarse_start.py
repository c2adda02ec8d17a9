"""The coarse start (optimize/coarse_start.py): the interpolation onto the full mesh, the
settings' validation, and a real plan that uses it and still verifies."""

from __future__ import annotations

import os
from dataclasses import replace

import numpy as np
import pyomo.environ as pe
import pytest

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from traj_gen.optimize.coarse_start import CoarseStart, interpolate_solution
from traj_gen.optimize.collocation import RADAU_C
from traj_gen.optimize.problem import Problem, ProblemSpec
from traj_gen.planning.planner import PlannerSettings, plan
from traj_gen.request import PlanRequest


@pytest.fixture(scope="module")
def robot():
    from traj_gen.model import load_robot

    return load_robot("monopod")


def _request(nodes: int) -> PlanRequest:
    return PlanRequest(friction="cone", mu=0.2, nodes=nodes, seeds=[0], max_seed_attempts=1,
                       final_eps=1e-2, backend="casadi", target_speed=1.0)


def test_a_parabola_is_interpolated_exactly_and_torques_follow_their_node(robot):
    # No task: nothing fixed but the clock, so every value written is the one read back.
    coarse = Problem(robot, ProblemSpec(nodes=6, horizon=0.6))
    fine = Problem(robot, ProblemSpec(nodes=12, horizon=0.6))
    mc = coarse.m
    lo, hi = (np.array([robot.bounds[c][k] for c in robot.coordinates]) for k in (0, 1))
    # constant acceleration: the collocation polynomials are exact, and it stays inside
    # the bounds over 0.6 s
    qa, slope, acc = 0.5 * (lo + hi), 0.1 * (hi - lo), -0.2 * (hi - lo)

    def line(t):
        return qa + slope * t + 0.5 * acc * t**2, slope + acc * t

    # Uneven steps (same horizon) and distinct torques per coarse node, to see where each
    # value lands.
    steps = [1.0 + 0.3 * (-1) ** n for n in mc.N]
    t = 0.0
    for n in mc.N:
        h = coarse.h_nominal * steps[n]
        mc.hs[n].set_value(steps[n])
        mc.tt0[n].set_value(t)
        mc.taus[n, 0].set_value(0.1 * (n + 1))
        q0, dq0 = line(t)
        for i in mc.Q:
            mc.q0[n, i].set_value(q0[i])
            mc.dq0[n, i].set_value(dq0[i])
        for j, c in zip(mc.J, RADAU_C, strict=True):
            mc.tt[n, j].set_value(t + c * h)
            q, dq = line(t + c * h)
            for i in mc.Q:
                mc.q[n, j, i].set_value(q[i])
                mc.dq[n, j, i].set_value(dq[i])
                mc.ddq[n, j, i].set_value(acc[i])
        t += h

    interpolate_solution(fine, coarse)
    mf = fine.m
    hs = fine.values(mf.hs)
    assert np.allclose(hs, np.repeat(steps, 2))
    assert fine.h_nominal * hs.sum() == pytest.approx(t)  # the horizon is kept
    tt = fine.values(mf.tt)
    q = fine.values(mf.q)
    exact_q, exact_dq = line(tt[..., None])
    assert np.allclose(q, exact_q, atol=1e-9)
    assert np.allclose(fine.values(mf.dq), exact_dq, atol=1e-9)
    assert np.allclose(fine.values(mf.ddq), acc)
    for row in (mf.colloc_q, mf.colloc_dq):  # (3.27)-(3.28) hold on the fine mesh
        assert max(abs(pe.value(c.body) - pe.value(c.upper)) for c in row.values()) < 1e-9
    assert np.allclose(fine.values(mf.q0)[1:], q[:-1, -1, :])  # continuity (3.29)
    assert np.allclose(fine.values(mf.taus)[:, 0], np.repeat([0.1 * (n + 1) for n in mc.N], 2))


def test_coarse_settings_name_the_bad_field():
    assert CoarseStart().nodes(100) is None  # off by default
    assert CoarseStart(divisor=4).nodes(100) == 25
    assert CoarseStart(divisor=4).nodes(30) is None  # 8 nodes < min_nodes 10
    with pytest.raises(ValueError, match=r"seeding\.coarse: unknown options"):
        CoarseStart.from_dict({"divsor": 4})
    with pytest.raises(ValueError, match=r"seeding\.coarse\.until_eps"):
        CoarseStart.from_dict({"divisor": 4, "until_eps": 0})
    with pytest.raises(ValueError, match=r"fine_ladder: allowed \['restart', 'continue'\]"):
        CoarseStart.from_dict({"divisor": 4, "fine_ladder": "skip"})


def test_a_plan_from_a_coarse_start_verifies_and_records_it(robot):
    base = PlannerSettings.load(robot="monopod", task="monopod-hop")
    settings = replace(base, coarse=CoarseStart(divisor=2, min_nodes=6))
    traj = plan(_request(14), settings=settings, robot=robot)
    assert traj.verification["passed"], traj.verification["failed"]
    record = traj.request["coarse_start"]
    assert record["nodes"] == 7 and record["used"], record
    assert record["iterations"] > 0 and len(record["stages"]) == 1  # stage 0 only
    assert {"coarse_build_s", "coarse_ladder_s"} <= set(traj.request["timings"])
    assert [st.index for st in traj.stages] == list(range(len(traj.stages)))  # restarted


def test_a_continued_ladder_solves_only_the_stages_after_the_coarse_ones(robot):
    base = PlannerSettings.load(robot="monopod", task="monopod-hop")
    settings = replace(base, coarse=CoarseStart(divisor=2, min_nodes=6, until_eps=10.0,
                                                fine_ladder="continue"))
    traj = plan(_request(14), settings=settings, robot=robot)
    assert traj.verification["passed"], traj.verification["failed"]
    record = traj.request["coarse_start"]
    assert [st["eps"] for st in record["stages"]] == [1000.0, 100.0, 10.0]
    # feasibility on the fine mesh at the coarse ladder's last eps, then the stages below it
    assert [(st.index, st.eps, st.objective_name) for st in traj.stages] == [
        (2, 10.0, "initialize"), (3, 1.0, "torque"), (4, 0.1, "torque"), (5, 0.01, "torque")]


def test_a_robot_or_task_section_sets_its_own_coarse_start():
    over = {"robots": {"biped": {"seeding": {"coarse": {"divisor": 4}}}},
            "tasks": {"turn": {"seeding": {"coarse": {"until_eps": 10.0}}}}}
    assert PlannerSettings.load(over, robot="biped").coarse == CoarseStart(divisor=4)
    assert PlannerSettings.load(over, robot="biped", task="turn").coarse == CoarseStart(
        divisor=4, until_eps=10.0)
    assert PlannerSettings.load(over, robot="monopod").coarse.divisor == 0


def test_continue_after_starts_with_a_feasibility_stage_that_hands_on_no_multipliers():
    from traj_gen.optimize.ladder import LadderConfig, continue_after, schedule

    stages = continue_after(LadderConfig(final_eps=1e-2), 10.0)
    assert [(st.index, st.eps, st.objective) for st in stages] == [
        (2, 10.0, "initialize"), (3, 1.0, "torque"), (4, 0.1, "torque"), (5, 0.01, "torque")]
    assert [st.pass_multipliers for st in stages] == [False, True, True, True]
    # Only the takeover stage gets the "takeover" options, over its objective's.
    cfg = LadderConfig(final_eps=1e-2, stage_options={
        "initialize": {"mu_strategy": "monotone", "mu_init": 0.1}, "takeover": {"mu_init": 1e-4}})
    opts = [cfg.options_for(st, final=False, warm_multipliers=False) for st in stages]
    assert opts[0] == {"mu_strategy": "monotone", "mu_init": 1e-4}
    assert all("mu_init" not in o for o in opts[1:])
    stage0 = cfg.options_for(schedule(cfg)[0], final=False, warm_multipliers=False)
    assert stage0["mu_init"] == 0.1
    with pytest.raises(ValueError, match=r"no stage of the ladder below eps 0\.01"):
        continue_after(LadderConfig(final_eps=1e-2), 1e-2)
