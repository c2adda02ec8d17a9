"""Froude number, walk/run and periodicity on hand-made data."""

import numpy as np
import pytest

from traj_gen.analysis.gait import (
    average_velocity,
    classify_gait,
    froude_number,
    periodicity,
    phase_closure,
)

COORDS = ("x", "y", "z", "phi", "theta", "psi", "theta_hip", "theta_knee")


def test_froude_at_the_thesis_walk_run_speed():
    # Thesis 5.2.1: Fr = 0.5 at ~1.42 m/s for its 0.4 m legs.
    assert froude_number(1.42, 0.4) == pytest.approx(0.514, abs=1e-3)
    assert froude_number(2.0, 0.4, gravity=10.0) == pytest.approx(1.0)
    with pytest.raises(ValueError):
        froude_number(1.0, 0.0)


def test_average_velocity_is_displacement_over_time():
    t = np.linspace(0.0, 2.0, 11)
    assert average_velocity(t, 3.0 * t, 4.0 * t) == pytest.approx(5.0)
    assert average_velocity(t, 1.0 + 0.5 * t) == pytest.approx(0.5)


def test_walk_or_run_from_flight_phases():
    assert classify_gait(np.zeros((0, 2))).gait == "walk"
    # A 0.5 ms gap (a grazing foot) is not a flight phase; 80 ms is.
    assert classify_gait(np.array([[0.2, 0.2005]])).gait == "walk"
    run = classify_gait(np.array([[0.2, 0.2005], [0.4, 0.48], [0.9, 0.93]]))
    assert run.gait == "run"
    assert run.flight_time == pytest.approx(0.11)
    assert run.longest_flight == pytest.approx(0.08)
    assert classify_gait(np.array([[0.2, 0.2005]]), min_flight=0.0).gait == "run"


def gait_samples(drift: float) -> tuple[np.ndarray, np.ndarray]:
    """One period of a gait moving along x; ``drift`` adds a ramp to z (m per period)."""
    t = np.linspace(0.0, 1.0, 301)
    w = 2 * np.pi
    q = np.zeros((t.size, len(COORDS)))
    dq = np.zeros_like(q)
    q[:, 0], dq[:, 0] = 2.0 * t + 0.05 * np.sin(w * t), 2.0 + 0.05 * w * np.cos(w * t)
    for j, (amp, phase) in enumerate([(0.02, 0), (0.05, 1), (0.1, 2), (0.3, 0.5), (0.05, 3),
                                      (0.4, 1.5), (0.6, 2.5)], start=1):
        q[:, j] = amp * np.sin(w * t + phase) + (0.4 if j == 2 else 0.0)
        dq[:, j] = amp * w * np.cos(w * t + phase)
    q[:, 2] += drift * t
    dq[:, 2] += drift
    return q, dq


def test_periodic_gait_closes_and_drifting_gait_does_not():
    q, dq = gait_samples(0.0)
    p = periodicity(q, dq, COORDS)
    assert p.q_gap < 1e-12 and p.dq_gap < 1e-12  # x advances 2 m but is excluded
    assert p.closure < 1e-12
    drift = periodicity(*gait_samples(0.1), COORDS)
    assert drift.q_gap == pytest.approx(0.1)
    assert drift.worst_q == "z"
    assert drift.closure > 0.3
    assert drift.closure_per_coordinate["psi"] < 1e-12


def test_x_counts_when_not_excluded():
    q, dq = gait_samples(0.0)
    assert periodicity(q, dq, COORDS, exclude=()).q_gap == pytest.approx(2.0)


def test_phase_closure_scale_free():
    s = np.linspace(0, 2 * np.pi, 200)
    assert phase_closure(np.sin(s), np.cos(s)) < 1e-12
    assert phase_closure(1e3 * np.sin(s), 1e3 * np.cos(s)) < 1e-9
    # Ends as far from its start as the curve is wide on both axes: closure 1.
    assert phase_closure(np.linspace(0, 1, 50), np.linspace(0, 5, 50)) == pytest.approx(1.0)
    assert phase_closure(np.ones(10), np.zeros(10)) == 0.0
