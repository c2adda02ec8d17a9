"""Stitching: hand-made segments with known geometry, joins continuous, bad joins named."""

import numpy as np
import pytest
from helpers import MONOPOD, segment

from traj_gen.errors import InvalidRequest
from traj_gen.stitch import stitch


def test_turn_then_straight_continues_along_the_new_heading():
    turn = np.deg2rad(-45.0)
    parts = [segment("steady", 10, 2.0), segment("turn", 20, 2.0, turn), segment("steady", 10, 2.0)]
    whole = stitch(parts)
    assert whole.n_nodes == 40
    assert whole.q.shape == (1 + 3 * 40, len(MONOPOD))
    assert np.all(np.diff(whole.t) > 0), "time must increase strictly across joins"
    assert whole.duration == pytest.approx(sum(p.duration for p in parts))
    # The last segment is rotated by the turn: heading and velocity direction both at -45 deg.
    assert whole.q[-1, 5] == pytest.approx(turn)
    assert np.arctan2(whole.dq[-1, 1], whole.dq[-1, 0]) == pytest.approx(turn)
    # ... and its push, along its local x, now points along the new heading.
    assert np.arctan2(whole.grf[-1, 0, 1], whole.grf[-1, 0, 0]) == pytest.approx(turn)
    # Positions are continuous: no sample-to-sample step larger than speed * sample spacing.
    steps = np.linalg.norm(np.diff(whole.q[:, :2], axis=0), axis=1)
    assert steps.max() <= 2.0 * np.diff(whole.t).max() * 1.001
    assert whole.verification["passed"] and len(whole.verification["join_gaps"]) == 2


def test_a_join_that_does_not_fit_names_both_segments():
    with pytest.raises(InvalidRequest, match=r"segment 0 \(steady\) and segment 1 \(decel\)"):
        stitch([segment("steady", 5, 2.0), segment("decel", 5, 1.0)])


def test_different_robots_are_refused():
    other = segment("steady", 5, 2.0)
    other.robot = "biped"
    with pytest.raises(InvalidRequest, match="same robot"):
        stitch([segment("steady", 5, 2.0), other])


def test_empty_list_is_refused():
    with pytest.raises(InvalidRequest, match="segments"):
        stitch([])


def test_a_horizon_that_starts_with_an_acceleration_is_fitted_from_rest():
    """Figure 5.8: the sliding-mass fit of a long horizon from rest pins v0 = 0 (the
    acceleration starts at rest, (5.5)); any other trajectory fits its start speed."""
    from traj_gen.analysis.speed import rest_start
    from traj_gen.analysis.summary import summarize
    from traj_gen.model import load_robot

    accel, steady = segment("acceleration", 20, 0.8), segment("steady-state", 20, 0.8)
    accel.request, steady.request = {"task": "acceleration"}, {"task": "steady-state"}
    whole = stitch([accel, steady])
    assert rest_start(whole) == 0.0 and rest_start(steady) is None
    fit = summarize(whole, load_robot("monopod"), sections=("sliding_mass",))["sliding_mass"]
    assert fit["v_start"] == 0.0  # pinned, though the segments run at 0.8 m/s throughout
    free = summarize(stitch([steady, steady]), load_robot("monopod"),
                     sections=("sliding_mass",))["sliding_mass"]
    assert free["v_start"] == pytest.approx(0.8, abs=1e-6)
