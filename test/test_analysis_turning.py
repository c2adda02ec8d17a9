"""Heading overshoot and initial undershoot on hand-made heading profiles."""

import numpy as np
import pytest

from traj_gen.analysis.turning import path_heading, system_heading, turn_metrics

D = np.deg2rad


def piecewise(t: np.ndarray, knots_t: list[float], knots_deg: list[float]) -> np.ndarray:
    return D(np.interp(t, knots_t, knots_deg))


T = np.linspace(0.0, 1.0, 1001)  # holds every knot below exactly


def test_right_turn_with_undershoot_and_overshoot():
    # Goes 10 deg the wrong way (left), then 60 deg right (15 past -45), settles at -45.
    h = piecewise(T, [0, 0.1, 0.5, 0.8, 1.0], [0, 10, -60, -45, -45])
    m = turn_metrics(T, h)
    assert m.direction == -1
    assert np.rad2deg(m.turn_angle) == pytest.approx(45.0)
    assert np.rad2deg(m.overshoot) == pytest.approx(15.0)
    assert m.overshoot_time == pytest.approx(0.5)
    assert np.rad2deg(m.undershoot) == pytest.approx(10.0)
    assert m.undershoot_time == pytest.approx(0.1)
    # -45 is first reached on the way down from 10 to -60: at t = 0.1 + 0.4 * 55/70.
    assert m.reach_time == pytest.approx(0.1 + 0.4 * 55 / 70, abs=1e-3)
    assert m.as_dict()["overshoot_deg"] == pytest.approx(15.0)


def test_left_turn_mirror_image():
    h = piecewise(T, [0, 0.2, 0.6, 1.0], [0, -38, 70, 60])
    m = turn_metrics(T, h)
    assert m.direction == 1
    assert np.rad2deg(m.undershoot) == pytest.approx(38.0)
    assert np.rad2deg(m.overshoot) == pytest.approx(10.0)


def test_clean_turn_has_neither():
    h = piecewise(T, [0, 1.0], [0, -30])
    m = turn_metrics(T, h)
    assert m.overshoot == 0.0 and m.undershoot == 0.0
    assert np.isnan(m.overshoot_time) and np.isnan(m.undershoot_time)


def test_commanded_final_value():
    # Ends at -40 but the command was -45: measured against the command there is no overshoot,
    # against the last sample the 5 deg it ends short are not overshoot either (wrong side).
    h = piecewise(T, [0, 1.0], [0, -40])
    assert turn_metrics(T, h, final=D(-45)).overshoot == 0.0
    late = piecewise(T, [0, 0.5, 1.0], [0, -50, -40])
    assert np.rad2deg(turn_metrics(T, late, final=D(-45)).overshoot) == pytest.approx(5.0)
    assert np.rad2deg(turn_metrics(T, late).overshoot) == pytest.approx(10.0)


def test_undershoot_only_counts_before_the_turn_is_reached():
    # After reaching -45 it swings back past the start (to +5): that is not initial undershoot.
    h = piecewise(T, [0, 0.3, 0.6, 1.0], [0, -45, 5, -45])
    m = turn_metrics(T, h)
    assert m.undershoot == 0.0


def test_headings_unwrap_and_ignore_rest():
    psi = np.linspace(0, 3 * np.pi, 50)
    assert np.allclose(system_heading(np.angle(np.exp(1j * psi))), psi)
    a = np.linspace(np.pi / 2, 3 * np.pi / 2, 40)  # velocity turning through +-pi
    dx, dy = np.cos(a), np.sin(a)
    dx[:3] = dy[:3] = 0.0  # at rest: undefined
    h = path_heading(dx, dy)
    assert np.isnan(h[:3]).all()
    assert np.allclose(h[3:], a[3:])
    m = turn_metrics(np.arange(40.0), h)
    assert m.direction == 1 and m.turn_angle == pytest.approx(a[-1] - a[3])


def test_requested_right_turn_is_psi_decreasing():
    """turn_angle > 0 is a right turn (psi decreasing), as in PlanRequest and the thesis."""
    from helpers import segment

    from traj_gen.analysis.turning import trajectory_turn

    traj = segment("turn", 20, 2.0, turn=np.deg2rad(-45.0))
    traj.request = {"turn_angle": 45.0}
    m = trajectory_turn(traj)
    assert np.rad2deg(m.final) == pytest.approx(-45.0)
    assert np.rad2deg(m.turn_angle) == pytest.approx(45.0)
    assert m.overshoot == pytest.approx(0.0, abs=1e-9)


def test_heading_figure_draws_the_tables_numbers():
    """The heading figure marks the summary's final heading, overshoot and undershoot (the
    report's table), at their places: a right turn to -45 deg that first swings 35 deg left
    and overshoots by 5 deg. (A figure drawn before the right-turn sign was fixed put the
    final heading at +45 deg and labelled a 49.7 deg "undershoot" that the table gave as
    34.6 deg.)"""
    from helpers import segment

    from traj_gen.analysis import summarize
    from traj_gen.analysis.plots import heading_figure
    from traj_gen.model import load_robot

    traj = segment("turn", 40, 2.0, turn=D(-45.0))
    ipsi = traj.coordinates.index("psi")
    traj.q[:, ipsi] = piecewise(traj.t, [0, 0.2, 0.5, 0.65, 0.8],
                                [0, 35, -50, -45, -45])
    traj.request = {"turn_angle": 45.0}
    table = summarize(traj, load_robot("monopod"))["turn_system"]
    assert table["final_deg"] == pytest.approx(-45.0)
    assert table["overshoot_deg"] == pytest.approx(5.0, abs=0.05)
    assert table["undershoot_deg"] == pytest.approx(35.0, abs=0.05)

    ax = heading_figure(traj).axes[0]

    def line(label: str):
        return next(li for li in ax.get_lines() if li.get_label().startswith(label))

    final = line("final heading")
    assert np.allclose(final.get_ydata(), table["final_deg"])
    assert f"{table['final_deg']:.1f} deg" in final.get_label()
    over = line("overshoot")
    assert f"{table['overshoot_deg']:.1f} deg" in over.get_label()
    assert over.get_ydata()[0] == pytest.approx(table["final_deg"] - table["overshoot_deg"])
    assert over.get_xdata()[0] == pytest.approx(table["overshoot_time"])
    under = line("initial undershoot")
    assert f"{table['undershoot_deg']:.1f} deg" in under.get_label()
    # The wrong-way swing of a right turn is to the left: psi above its start.
    assert under.get_ydata()[0] == pytest.approx(table["initial_deg"] + table["undershoot_deg"])
    assert under.get_xdata()[0] == pytest.approx(table["undershoot_time"])


def test_friction_budget_of_hand_made_forces():
    from traj_gen.analysis.turning import friction_budget

    # 4 nodes of 0.1 s, two feet; only node 1 loads foot 0: 2 mg up, 0.3 mg sideways.
    weight, mu = 50.0, 0.2
    grf = np.zeros((4, 2, 3))
    grf[1, 0] = [0.3 * weight * 0.6, 0.3 * weight * 0.8, 2 * weight]
    b = friction_budget(np.linspace(0.0, 0.4, 5), grf, mu, weight)
    assert b.duration == pytest.approx(0.4)
    assert b.horizontal_impulse == pytest.approx(0.03 * weight)
    assert b.vertical_impulse == pytest.approx(0.2 * weight)
    assert b.utilization == pytest.approx(0.03 / (mu * 0.2))  # 0.75 of the cone's impulse
    assert b.min_duration == pytest.approx(0.03 / mu)  # 0.15 s at a full cone all along
    assert b.mu_for(b.min_duration) == pytest.approx(mu)
    assert b.mu_for(0.1) == pytest.approx(0.3)


def test_a_stitched_turn_is_measured_over_its_turn_segment_only():
    """In a long horizon the turn's heading metrics are the turn segment's: a slow start
    that wanders in heading (the velocity's direction is noise near rest) before the turn
    must not count as the turn's undershoot, nor shift its path heading by an unwrap."""
    from helpers import segment

    from traj_gen.analysis.plots import heading_figure
    from traj_gen.analysis.turning import trajectory_turn, turn_window
    from traj_gen.stitch import stitch

    start = segment("acceleration", 20, 0.1)
    ipsi = start.coordinates.index("psi")
    start.q[:, ipsi] = D(25.0) * np.sin(np.linspace(0, np.pi, start.t.size))  # a left swing
    start.q[-1, ipsi] = 0.0  # the join: the turn starts at heading 0
    turn = segment("turn", 40, 2.0, turn=D(-45.0))
    turn.q[:, ipsi] = piecewise(turn.t, [0, 0.2, 0.5, 0.65, 0.8], [0, 10, -50, -45, -45])
    turn.request = {"task": "turn", "turn_angle": 45.0}
    start.request = {"task": "acceleration"}
    whole = stitch([start, turn], join_tolerance=10.0)

    window = turn_window(whole)
    assert window == pytest.approx((start.duration, start.duration + turn.duration))
    alone, stitched = trajectory_turn(turn).as_dict(), trajectory_turn(whole).as_dict()
    for key in ("final_deg", "overshoot_deg", "undershoot_deg", "turn_angle_deg"):
        assert stitched[key] == pytest.approx(alone[key], abs=1e-9), key
    assert stitched["undershoot_deg"] == pytest.approx(10.0, abs=0.05)  # not the 25 before
    assert window[0] <= stitched["undershoot_time"] <= window[1]
    drawn = heading_figure(whole).axes[0].get_lines()[0].get_xdata()
    assert drawn.min() >= window[0] - 1e-9  # the figure spans the turn segment


def test_heading_swing_is_measured_from_the_first_sample():
    # A steady period that yaws 30 deg right and 5 deg left of its apex heading (20 deg) and
    # returns to it: the swing is (-30, +5) deg, whatever the apex heading.
    from types import SimpleNamespace

    from traj_gen.analysis.turning import heading_swing

    psi = piecewise(T, [0, 0.2, 0.6, 1.0], [20, 25, -10, 20])
    traj = SimpleNamespace(coordinate=lambda name: psi)
    low, high = heading_swing(traj)
    assert np.rad2deg(low) == pytest.approx(-30.0)
    assert np.rad2deg(high) == pytest.approx(5.0)
