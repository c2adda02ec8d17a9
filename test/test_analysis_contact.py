"""Contact, flight and slip durations and the effective friction ratio, on hand-made arrays."""

import numpy as np
import pytest

from traj_gen.analysis import intervals as iv
from traj_gen.analysis.contact import (
    contact_phases,
    effective_friction,
    foot_phases,
    slip_friction_ratio,
    touchdown_nodes,
)

RADAU = np.array([(4 - np.sqrt(6)) / 10, (4 + np.sqrt(6)) / 10, 1.0])


def time_line(seed: int, duration: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Variable node steps (5-20 ms) and the 1 + 3N sample times of the Radau convention."""
    rng = np.random.default_rng(seed)
    steps = rng.uniform(0.005, 0.02, size=400)
    node_times = np.concatenate([[0.0], np.cumsum(steps)])
    node_times = node_times[node_times <= duration]
    node_times[-1] = duration
    h = np.diff(node_times)
    t = np.concatenate([[0.0], (node_times[:-1, None] + h[:, None] * RADAU).ravel()])
    return t, node_times


def dip(t: np.ndarray) -> np.ndarray:
    """A foot that is within 1 cm of the ground exactly on [0.3, 0.5] s.

    Linear ramps at 0.2 m/s cross 1 cm at 0.3 and 0.5 s and flatten at 0 on [0.35, 0.45]:
    the crossings are 50 ms from any kink, more than the largest sample spacing (20 ms).
    """
    return np.maximum(0.0, 0.01 + 0.2 * (np.abs(t - 0.4) - 0.1))


def test_level_set_interpolates_crossings_between_samples():
    t = np.array([0.0, 1.0, 2.0, 3.0])
    v = np.array([1.0, -1.0, -1.0, 1.0])
    assert iv.level_set(t, v, 0.0).tolist() == [[0.5, 2.5]]
    assert iv.measure(iv.level_set(t, v, 0.0, below=False)) == pytest.approx(1.0)


def test_interval_algebra():
    a = np.array([[0.0, 1.0], [2.0, 3.0]])
    b = np.array([[0.5, 2.5]])
    assert iv.union(a, b).tolist() == [[0.0, 3.0]]
    assert iv.intersect(a, b).tolist() == [[0.5, 1.0], [2.0, 2.5]]
    assert iv.complement(a, -1.0, 4.0).tolist() == [[-1.0, 0.0], [1.0, 2.0], [3.0, 4.0]]
    assert iv.measure(iv.node_set([0, 1, 3, 6], [True, False, True])) == pytest.approx(4.0)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_contact_window_of_0p2_s_whatever_the_time_steps(seed):
    t, node_times = time_line(seed)
    phases = foot_phases(t, dip(t), np.zeros_like(t), node_times,
                         np.zeros(len(node_times) - 1), load_threshold=1.0)
    assert phases.contact_time == pytest.approx(0.2, abs=1e-9)
    assert np.allclose(phases.contact, [[0.3, 0.5]], atol=1e-9, rtol=0)
    assert phases.slip_time == 0.0  # unloaded: a fast foot in the air does not slip


def test_load_alone_makes_contact_over_whole_nodes():
    t, node_times = time_line(3)
    high = np.full_like(t, 0.2)  # foot far above ground: only the load can make contact
    force = np.zeros(len(node_times) - 1)
    force[10:20] = 50.0
    force[20] = 0.5  # below the 1 N threshold: not loaded
    phases = foot_phases(t, high, np.zeros_like(t), node_times, force, load_threshold=1.0)
    assert phases.contact_time == pytest.approx(node_times[20] - node_times[10])
    assert phases.loaded_time == pytest.approx(phases.contact_time)


@pytest.mark.parametrize("seed", [4, 5])
def test_loaded_foot_sliding_for_a_known_time(seed):
    t, node_times = time_line(seed)
    # Tangential speed above 0.05 m/s exactly on [0.6, 0.75] s (ramps of slope 1 m/s^2 that
    # reach 0 at 0.55 and 0.8 s, so the crossings sit 50 ms from the kinks).
    v = np.maximum(0.0, 0.05 + np.minimum(t - 0.6, 0.75 - t))
    force = np.where((node_times[:-1] >= 0.5) & (node_times[1:] <= 0.85), 40.0, 0.0)
    phases = foot_phases(t, np.zeros_like(t), v, node_times, force, load_threshold=1.0,
                         slip_speed=0.05)
    assert phases.slip_time == pytest.approx(0.15, abs=1e-9)
    assert np.allclose(phases.slip, [[0.6, 0.75]], atol=1e-9, rtol=0)
    # A stricter threshold shortens the slip by the ramp: speed > 0.1 on [0.65, 0.70].
    strict = foot_phases(t, np.zeros_like(t), v, node_times, force, load_threshold=1.0,
                         slip_speed=0.1)
    assert strict.slip_time == pytest.approx(0.05, abs=1e-9)


def test_slip_needs_load():
    t, node_times = time_line(6)
    force = np.where(node_times[:-1] < 0.5, 40.0, 0.0)
    phases = foot_phases(t, np.zeros_like(t), np.full_like(t, 1.0), node_times, force,
                         load_threshold=1.0)
    loaded_until = node_times[np.flatnonzero(force == 0)[0]]
    assert phases.slip_time == pytest.approx(loaded_until)


def test_two_feet_union_flight_and_shares():
    t, node_times = time_line(7)
    left = dip(t)  # contact on [0.3, 0.5]
    right = np.maximum(0.0, 0.01 + 0.2 * (np.abs(t - 0.6) - 0.15))  # contact on [0.45, 0.75]
    speeds = np.zeros((len(t), 2))
    force = np.zeros((len(node_times) - 1, 2))
    report = contact_phases(t, np.stack([left, right], 1), speeds, node_times, force,
                            load_threshold=1.0, feet=("left_foot", "right_foot"))
    assert report.feet[0].contact_time == pytest.approx(0.2, abs=1e-9)
    assert report.feet[1].contact_time == pytest.approx(0.3, abs=1e-9)
    assert report.contact_time == pytest.approx(0.45, abs=1e-9)  # overlap counted once
    assert report.air_time == pytest.approx(0.55, abs=1e-9)
    assert report.contact_share == pytest.approx(0.45)
    assert np.allclose(report.flight, [[0.0, 0.3], [0.75, 1.0]], atol=1e-9, rtol=0)
    d = report.as_dict()
    assert d["feet"]["right_foot"]["contact_share"] == pytest.approx(0.3)
    assert d["slip_share_of_contact"] == 0.0


def test_unloaded_time_ignores_a_foot_skimming_inside_the_contact_band():
    """No force at all, one foot 5 mm above the ground throughout: no flight by the
    contact definition (the foot is within 1 cm), the whole horizon by load."""
    t, node_times = time_line(3)
    heights = np.stack([np.full_like(t, 0.005), np.full_like(t, 0.2)], 1)
    report = contact_phases(t, heights, np.zeros((len(t), 2)), node_times,
                            np.zeros((len(node_times) - 1, 2)), load_threshold=1.0,
                            feet=("left_foot", "right_foot"))
    assert report.air_time == pytest.approx(0.0, abs=1e-12)
    assert iv.measure(report.unloaded) == pytest.approx(1.0, abs=1e-9)
    loaded = np.zeros((len(node_times) - 1, 2))
    loaded[: len(loaded) // 2, 0] = 5.0  # the left foot loaded over the first half of nodes
    half = contact_phases(t, heights, np.zeros((len(t), 2)), node_times, loaded,
                          load_threshold=1.0, feet=("left_foot", "right_foot"))
    assert iv.measure(half.unloaded) == pytest.approx(1.0 - node_times[len(loaded) // 2],
                                                      abs=1e-9)


def test_slip_share_by_load_counts_only_loaded_time():
    """The left foot skims inside the 1 cm band all along (contact the whole horizon) and
    slides at 1 m/s, loaded over the first 40 % of the nodes; the right foot stands loaded
    and still over the last 20 %. By contact, the left foot slips for its loaded part of
    a 1 s contact; by load, it slips over all of its loaded time, and the right foot
    adds loaded time without slip."""
    t, node_times = time_line(4)
    n = len(node_times) - 1
    heights = np.stack([np.full_like(t, 0.005), np.full_like(t, 0.2)], 1)
    speeds = np.stack([np.full_like(t, 1.0), np.zeros_like(t)], 1)
    force = np.zeros((n, 2))
    a, b = int(0.4 * n), int(0.8 * n)
    force[:a, 0] = 5.0
    force[b:, 1] = 5.0
    report = contact_phases(t, heights, speeds, node_times, force, load_threshold=1.0,
                            feet=("left_foot", "right_foot"))
    left_loaded = node_times[a]
    right_loaded = node_times[-1] - node_times[b]
    assert report.slip_time == pytest.approx(left_loaded, abs=1e-9)
    assert report.contact_time == pytest.approx(1.0, abs=1e-9)
    assert report.slip_share == pytest.approx(left_loaded, abs=1e-9)
    assert report.loaded_time == pytest.approx(left_loaded + right_loaded, abs=1e-9)
    assert report.slip_share_of_load == pytest.approx(
        left_loaded / (left_loaded + right_loaded), abs=1e-9)
    d = report.as_dict()
    assert d["loaded_time"] == report.loaded_time
    assert d["slip_share_of_load"] == report.slip_share_of_load


def _force(direction_deg: float, ratio: float, mu: float, lam_z: float) -> np.ndarray:
    a = np.deg2rad(direction_deg)
    lam_t = ratio * mu * lam_z
    return np.array([lam_t * np.cos(a), lam_t * np.sin(a), lam_z])


def test_effective_friction_pyramid_clip_at_45_deg():
    mu, lam_z = 0.2, 30.0
    grf = np.stack([
        _force(45.0, 1 / np.sqrt(2), mu, lam_z),  # pyramid corner-to-face clip: 0.707
        _force(10.0, 1.0, mu, lam_z),  # on the cone
        np.array([1.0, 0.0, 0.1]),  # unloaded: NaN, however large the ratio would be
        _force(45.0, 0.9, mu, lam_z),  # excluded (e.g. the impact node): NaN
    ])
    ratio = effective_friction(grf, mu, load_threshold=0.3, exclude={3})
    assert ratio[0] == pytest.approx(0.70710678, rel=1e-6)
    assert ratio[1] == pytest.approx(1.0)
    assert np.isnan(ratio[2]) and np.isnan(ratio[3])
    assert slip_friction_ratio(ratio, np.array([True, False, True, True])) == pytest.approx(
        0.70710678, rel=1e-6)


def test_effective_friction_per_foot_shape_and_touchdowns():
    grf = np.zeros((6, 2, 3))
    grf[:, :, 2] = [[0, 5], [10, 5], [10, 0], [0, 0], [10, 5], [10, 5]]
    grf[:, :, 0] = 1.0
    ratio = effective_friction(grf, 0.5, load_threshold=1.0)
    assert ratio.shape == (6, 2)
    assert ratio[1, 0] == pytest.approx(1.0 / (0.5 * 10))
    assert np.isnan(ratio[0, 0]) and np.isnan(ratio[3, 1])
    assert touchdown_nodes(grf[:, 0, 2], 1.0).tolist() == [1, 4]
    assert touchdown_nodes(grf[:, 1, 2], 1.0).tolist() == [0, 4]
