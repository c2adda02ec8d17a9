"""The verifier checks q against the bounds the problem was solved under, not the robot
yaml's: a turn widens psi's to 90 deg past both headings, so a 90 deg left turn that
overshoots by 30 deg (psi 120 deg) is inside its problem's bounds and outside the yaml's
[-90, 90] deg. Before this check a verified solve of exactly that was rejected ("bounds
0.52 > 1e-06", the 90 deg left turn of docs/results, seed 0). No solve: a problem at N = 6
and a committed trajectory.
"""

from __future__ import annotations

import copy
import math
from pathlib import Path

import pytest

from traj_gen.optimize.verify import verify_trajectory
from traj_gen.planning.built_problems import build_problem
from traj_gen.request import PlanRequest
from traj_gen.trajectory import Trajectory

APEX = {"q": [0, 0, 0.45, 0, 1.57, 0, 1.2, 1.6, 1.3, 1.7],
        "dq": [2.0, 0.1, 0, 0, 0, 0.3, 0, 0, 0, 0]}
TURN = (Path(__file__).resolve().parents[1] / "docs" / "results" / "chapter5-6_runs"
        / "biped_turn_right45_2ms" / "seed_0.npz")


def test_a_left_90_turn_problem_widens_psi_past_the_robot_bounds(biped):
    request = PlanRequest(robot="biped", task="turn", turn_angle=-90.0, nodes=6,
                          backend="casadi", extras={"apex": APEX, "horizon": 0.3})
    problem, _, params = build_problem(request, biped)
    assert params.final_psi() == pytest.approx(math.pi / 2)  # left = psi increasing
    lo, hi = problem.coordinate_bounds["psi"]
    assert (lo, hi) == pytest.approx((-math.pi / 2, math.pi))
    assert hi > biped.bounds["psi"][1] + 1.0
    m = problem.m
    psi = m.q[m.N.last(), m.J.first(), problem.ci("psi")]
    assert (psi.lb, psi.ub) == pytest.approx((lo, hi))
    assert problem.coordinate_bounds["z"] == biped.bounds["z"]  # the rest: the robot's


def _verify(traj: Trajectory, robot, **kw):
    req = traj.request
    return verify_trajectory(traj, robot, friction=req["friction"], mu=req["mu"],
                             eps=req["final_eps"], horizon=req["horizon"], **kw)


def test_the_verifier_checks_the_problems_bounds_not_the_robots(biped):
    traj = Trajectory.load(TURN)
    psi = traj.q[:, traj.coordinates.index("psi")]
    assert _verify(traj, biped)["passed"]
    # A robot whose yaml bounds psi tighter than the trajectory turns ...
    narrow = copy.copy(biped)
    narrow.bounds = {**biped.bounds, "psi": (-0.1, 0.1)}
    report = _verify(traj, narrow)
    assert report["failed"] == ["bounds"]
    assert report["checks"]["bounds"]["max"] == pytest.approx(
        max(-0.1 - psi.min(), psi.max() - 0.1))
    # ... passes when the problem's own (task) bounds are given, and those are checked too.
    wide = {"psi": (psi.min() - 1e-3, psi.max() + 1e-3)}
    assert _verify(traj, narrow, coordinate_bounds=wide)["passed"]
    tight = {"psi": (psi.min() + 0.05, psi.max())}
    report = _verify(traj, biped, coordinate_bounds=tight)
    assert report["checks"]["bounds"]["max"] == pytest.approx(0.05)
