"""Acceleration rates and the sliding-mass (bang-coast-bang) fit on synthetic speed profiles."""

import numpy as np
import pytest

from traj_gen.analysis.speed import (
    SlidingMassFit,
    fit_sliding_mass,
    fitted_rate,
    net_rate,
    time_weights,
)


def variable_time_line(seed: int, duration: float, n: int = 900) -> np.ndarray:
    t = np.sort(np.random.default_rng(seed).uniform(0.0, duration, n))
    t[0], t[-1] = 0.0, duration
    return t


TRUE = SlidingMassFit(t_start=0.0, t_end=5.0, t_accel_end=0.9, t_decel_start=3.8,
                      v_start=0.0, a_accel=2.2, a_decel=1.6, r_squared=1.0, rmse=0.0)


def test_time_weights_integrate():
    t = variable_time_line(0, 2.0)
    assert np.sum(time_weights(t)) == pytest.approx(2.0)
    assert np.sum(time_weights(t) * t) == pytest.approx(2.0, rel=1e-5)  # int_0^2 t dt


def test_fit_recovers_an_exact_profile():
    t = variable_time_line(1, 5.0)
    fit = fit_sliding_mass(t, TRUE.predict(t))
    assert fit.a_accel == pytest.approx(2.2, rel=1e-3)
    assert fit.a_decel == pytest.approx(1.6, rel=1e-3)
    assert fit.t_accel_end == pytest.approx(0.9, abs=2e-3)
    assert fit.t_decel_start == pytest.approx(3.8, abs=2e-3)
    assert fit.v_top == pytest.approx(2.2 * 0.9, rel=1e-3)
    assert fit.r_squared == pytest.approx(1.0, abs=1e-6)
    pinned = fit_sliding_mass(t, TRUE.predict(t), v_start=0.0)
    assert pinned.v_start == 0.0 and pinned.a_accel == pytest.approx(2.2, rel=1e-3)


def test_noisy_profile_has_r2_below_one_but_close_parameters():
    t = variable_time_line(2, 5.0)
    rng = np.random.default_rng(3)
    # In-stride speed oscillation plus noise, as a running robot's speed has.
    v = TRUE.predict(t) + 0.15 * np.sin(2 * np.pi * 3.0 * t) + 0.05 * rng.standard_normal(t.size)
    fit = fit_sliding_mass(t, v)
    assert 0.9 < fit.r_squared < 0.995
    assert fit.a_accel == pytest.approx(2.2, rel=0.15)
    assert fit.a_decel == pytest.approx(1.6, rel=0.15)
    assert fit.rmse == pytest.approx(np.sqrt(0.15**2 / 2 + 0.05**2), rel=0.2)


def test_a_profile_that_is_not_bang_coast_bang_fits_worse():
    t = variable_time_line(4, 5.0)
    v = 1.0 + np.sin(2 * np.pi * t / 5.0 * 2)  # two humps: no single coast explains it
    assert fit_sliding_mass(t, v).r_squared < 0.8


def test_rates_of_a_linear_ramp_with_oscillation():
    t = variable_time_line(5, 1.0)
    v = 0.3 + 2.0 * t
    assert net_rate(t, v) == pytest.approx(2.0)
    assert fitted_rate(t, v) == pytest.approx(2.0)
    wobbly = v + 0.3 * np.sin(2 * np.pi * 4.25 * t)  # ends mid-stride: the net rate is off
    assert abs(net_rate(t, wobbly) - 2.0) > 0.25
    assert fitted_rate(t, wobbly) == pytest.approx(2.0, abs=0.25)
    assert net_rate(t, 2.0 - 1.5 * t) == pytest.approx(-1.5)


def test_constant_speed_has_undefined_r2():
    t = variable_time_line(6, 1.0)
    fit = fit_sliding_mass(t, np.full_like(t, 0.3))
    assert np.isnan(fit.r_squared) and fit.rmse < 1e-9
