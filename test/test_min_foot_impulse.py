"""The steady state's switchable minimum impulse per window (extras.min_foot_impulse_share):
validation, the request key, the constraint rows of a biped problem at N = 12 evaluated at a
hand-set point, and the verifier's check of the same floors. No solve.
"""

from __future__ import annotations

import numpy as np
import pyomo.environ as pe
import pytest
from helpers import WEIGHT, steady_like

from traj_gen.errors import InvalidRequest
from traj_gen.optimize.impulse import ImpulseFloor, floor_violation
from traj_gen.optimize.verify import verify_trajectory
from traj_gen.planning.built_problems import build_problem
from traj_gen.planning.keys import request_key
from traj_gen.request import PlanRequest
from traj_gen.tasks import validate_request
from traj_gen.tasks.contact_schedule import contact_windows, window_floors

N = 12
SHARE = 0.3


def steady(nodes: int = N, **extras) -> PlanRequest:
    return PlanRequest(robot="biped", task="steady-state", target_speed=2.0, nodes=nodes,
                       backend="casadi", extras={"horizon": 0.3, **extras})


@pytest.mark.parametrize("value", [0.7, -0.1, "0.2", True, float("nan")])
def test_share_is_validated_naming_the_field(value):
    with pytest.raises(InvalidRequest) as exc:
        validate_request(steady(min_foot_impulse_share=value))
    assert exc.value.field == "extras.min_foot_impulse_share"
    assert "0..0.5" in str(exc.value)


def test_off_keeps_the_request_key_of_the_thesis_problem():
    assert request_key(steady()) == request_key(steady(min_foot_impulse_share=0.0))
    assert request_key(steady()) != request_key(steady(min_foot_impulse_share=SHARE))


def test_floors_follow_the_figure_5_2_windows():
    floors = window_floors(N, SHARE)
    assert floors == (ImpulseFloor("left_foot", 2, 3, SHARE),
                      ImpulseFloor("right_foot", 8, 9, SHARE))
    assert {f.foot: (f.first, f.last) for f in floors} == contact_windows(N)


@pytest.fixture(scope="module")
def problem(biped):
    problem, _, params = build_problem(steady(min_foot_impulse_share=SHARE), biped)
    assert params.min_foot_impulse_share == SHARE
    return problem


def test_off_adds_no_rows(biped):
    problem, _, _ = build_problem(steady(nodes=6), biped)
    assert problem.m.task.find_component("min_foot_impulse") is None
    assert problem.impulse_floors == ()


def test_rows_exist_and_evaluate_as_intended(problem):
    m = problem.m
    con = m.task.min_foot_impulse
    assert len(con) == 2  # one per foot
    assert problem.impulse_floors == window_floors(N, SHARE)
    rng = np.random.default_rng(0)
    hs = rng.uniform(0.5, 1.5, N)  # steps in units of hM
    grf = rng.uniform(0.0, 3.0, (N, 2))  # lambda_z in BW
    for n in range(N):
        m.hs[n].set_value(float(hs[n]))
        for f in range(2):
            m.grf[n, f, 2].set_value(float(grf[n, f]))
    for k, fl in enumerate(problem.impulse_floors):
        f = problem.robot.feet.index(fl.foot)
        window = slice(fl.first, fl.last + 1)
        expected = float(np.sum(grf[window, f] * hs[window]) - SHARE * hs.sum())
        assert pe.value(con[k].body) == pytest.approx(expected)
        assert pe.value(con[k].lower) == 0.0 and con[k].upper is None
        # Satisfied exactly when the foot's share of m g T reaches SHARE: rows are the share
        # gap times sum(hs), the weight impulse in units of BW * hM.
        share = np.sum(grf[window, f] * hs[window]) / hs.sum()
        assert expected == pytest.approx((share - SHARE) * hs.sum())


def test_verifier_checks_the_floors_it_is_given(biped):
    floors = window_floors(N, SHARE)
    two_footed = steady_like({"left_foot": 0.45, "right_foot": 0.55})
    hop = steady_like({"left_foot": 0.1, "right_foot": 0.9})
    assert floor_violation(two_footed, WEIGHT, floors) == 0.0
    assert floor_violation(hop, WEIGHT, floors) == pytest.approx(SHARE - 0.1)
    for traj, passed in ((two_footed, True), (hop, False)):
        rep = verify_trajectory(traj, biped, friction="cone", mu=0.2, eps=1e-4,
                                impulse_floors=floors)
        assert rep["checks"]["min_foot_impulse"]["passed"] is passed
    rep = verify_trajectory(hop, biped, friction="cone", mu=0.2, eps=1e-4)
    assert "min_foot_impulse" not in rep["checks"]  # off: nothing to check
