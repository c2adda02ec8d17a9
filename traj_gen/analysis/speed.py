"""Speed profiles: acceleration/deceleration rates and the sliding-mass (bang-coast-bang) fit.

The sliding mass (5.7), m x'' = F(t) - c x', driven bang-coast-bang (full force, no net force,
full braking) with negligible viscous friction c, has the speed profile

    v(t) = v0 + a1 (t - t0)          for t0 <= t <= t1   (bang: accelerate at a1 > 0)
    v(t) = v_top = v0 + a1 (t1 - t0) for t1 <= t <= t2   (coast)
    v(t) = v_top - a2 (t - t2)       for t2 <= t <= tf   (bang: decelerate at a2 > 0)

which is the template Hubicki and Fisher found in long-horizon legged trajectories and the
thesis in Figure 5.8. For fixed switching times (t1, t2) the profile is linear in (v0, a1, a2),
so the fit searches (t1, t2) on a grid, refined around the best pair, with a linear
least-squares solve at every pair. Residuals are weighted by each sample's share of the time
line (trapezoid weights), so the fit integrates over the variable time steps instead of
favouring densely sampled stretches.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

GRID_POINTS = 80  # switching-time candidates per axis and refinement level
REFINE_LEVELS = 4  # each level shrinks the search window to +-2 cells of the best pair


def time_weights(t: np.ndarray) -> np.ndarray:
    """Trapezoid weights (s): sum(w * f) approximates the integral of f over [t0, tf]."""
    t = np.asarray(t, dtype=float)
    if t.size < 2:
        return np.ones_like(t)
    dt = np.diff(t)
    w = np.zeros_like(t)
    w[:-1] += dt / 2
    w[1:] += dt / 2
    return w


def horizontal_speed(dx: np.ndarray, dy: np.ndarray) -> np.ndarray:
    """|(dx, dy)| (m/s): the base's speed over the ground."""
    return np.hypot(np.asarray(dx, dtype=float), np.asarray(dy, dtype=float))


def net_rate(t: np.ndarray, v: np.ndarray) -> float:
    """(v_end - v_start) / duration (m/s^2): the mean rate of an acceleration segment.

    Positive when accelerating; a deceleration segment gives a negative value.
    """
    return float((v[-1] - v[0]) / (t[-1] - t[0]))


def fitted_rate(t: np.ndarray, v: np.ndarray) -> float:
    """Slope (m/s^2) of the time-weighted least-squares line through v(t).

    Less sensitive than net_rate to where in a stride the segment starts and ends, since the
    speed of a running robot oscillates within every stride.
    """
    t, v = np.asarray(t, dtype=float), np.asarray(v, dtype=float)
    w = time_weights(t)
    tm = np.sum(w * t) / np.sum(w)
    vm = np.sum(w * v) / np.sum(w)
    return float(np.sum(w * (t - tm) * (v - vm)) / np.sum(w * (t - tm) ** 2))


@dataclass(frozen=True)
class SlidingMassFit:
    """The bang-coast-bang profile that best fits a speed profile (SI units)."""

    t_start: float  # s
    t_end: float  # s
    t_accel_end: float  # t1, s: end of the acceleration bang
    t_decel_start: float  # t2, s: start of the braking bang
    v_start: float  # v0, m/s
    a_accel: float  # a1, m/s^2 (positive when accelerating)
    a_decel: float  # a2, m/s^2 (positive when decelerating)
    r_squared: float  # time-weighted coefficient of determination (nan for a constant v)
    rmse: float  # m/s, time-weighted root-mean-square residual

    @property
    def v_top(self) -> float:
        return self.v_start + self.a_accel * (self.t_accel_end - self.t_start)

    @property
    def v_end(self) -> float:
        return self.v_top - self.a_decel * (self.t_end - self.t_decel_start)

    def predict(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        return (self.v_start + self.a_accel * (np.minimum(t, self.t_accel_end) - self.t_start)
                - self.a_decel * np.maximum(0.0, t - self.t_decel_start))

    def as_dict(self) -> dict[str, float]:
        d = {k: float(v) for k, v in self.__dict__.items()}
        d.update(v_top=self.v_top, v_end=self.v_end)
        return d


def _grid_sse(t: np.ndarray, v: np.ndarray, w: np.ndarray, t1s: np.ndarray, t2s: np.ndarray,
              v_start: float | None) -> tuple[np.ndarray, np.ndarray]:
    """Weighted SSE and coefficients (v0, a1, a2) for every (t1, t2) pair of the grid."""
    t0 = t[0]
    b1 = np.minimum(t[None, :], t1s[:, None]) - t0  # (G1, M)
    b2 = -np.maximum(0.0, t[None, :] - t2s[:, None])  # (G2, M), minus: a2 is a deceleration
    g1, g2 = len(t1s), len(t2s)
    if v_start is None:
        one = np.ones_like(t)
        target = v
    else:
        one = None
        target = v - v_start
    wb1, wb2 = b1 * w, b2 * w
    # Normal equations N c = r for every pair, assembled from inner products.
    bases = 2 if one is None else 3
    n = np.zeros((g1, g2, bases, bases))
    r = np.zeros((g1, g2, bases))
    k = 0
    if one is not None:
        n[..., 0, 0] = np.sum(w)
        n[..., 0, 1] = n[..., 1, 0] = (wb1 @ one)[:, None]
        n[..., 0, 2] = n[..., 2, 0] = (wb2 @ one)[None, :]
        r[..., 0] = np.sum(w * target)
        k = 1
    n[..., k, k] = np.sum(wb1 * b1, axis=1)[:, None]
    n[..., k + 1, k + 1] = np.sum(wb2 * b2, axis=1)[None, :]
    n[..., k, k + 1] = n[..., k + 1, k] = wb1 @ b2.T
    r[..., k] = (wb1 @ target)[:, None]
    r[..., k + 1] = (wb2 @ target)[None, :]
    # A tiny ridge keeps pairs with an (almost) empty phase solvable; it moves nothing else.
    scale = np.trace(n, axis1=-2, axis2=-1)[..., None, None] + 1e-300
    coef = np.linalg.solve(n + 1e-12 * scale * np.eye(bases), r[..., None])[..., 0]
    sse = np.sum(w * target**2) - np.sum(coef * r, axis=-1)
    sse = np.where(t1s[:, None] <= t2s[None, :], sse, np.inf)  # accelerate before braking
    if one is None:
        coef = np.concatenate([np.full((g1, g2, 1), v_start), coef], axis=-1)
    return sse, coef


def fit_sliding_mass(t: np.ndarray, v: np.ndarray, *, v_start: float | None = None,
                     grid_points: int = GRID_POINTS,
                     refine_levels: int = REFINE_LEVELS) -> SlidingMassFit:
    """Least-squares bang-coast-bang fit of a speed profile v(t) (m/s) over time t (s).

    ``v_start`` pins the start speed (e.g. 0 for a start at rest); None fits it.
    """
    t, v = np.asarray(t, dtype=float), np.asarray(v, dtype=float)
    if t.shape != v.shape or t.ndim != 1 or t.size < 4:
        raise ValueError("t and v must be 1-D, of equal length >= 4")
    w = time_weights(t)
    lo1, hi1, lo2, hi2 = t[0], t[-1], t[0], t[-1]
    best = (np.inf, 0.0, 0.0, np.zeros(3))
    for _ in range(refine_levels):
        t1s = np.linspace(lo1, hi1, grid_points)
        t2s = np.linspace(lo2, hi2, grid_points)
        sse, coef = _grid_sse(t, v, w, t1s, t2s, v_start)
        i, j = np.unravel_index(int(np.argmin(sse)), sse.shape)
        if sse[i, j] < best[0]:
            best = (float(sse[i, j]), float(t1s[i]), float(t2s[j]), coef[i, j])
        d1, d2 = 2 * (hi1 - lo1) / (grid_points - 1), 2 * (hi2 - lo2) / (grid_points - 1)
        lo1, hi1 = max(t[0], best[1] - d1), min(t[-1], best[1] + d1)
        lo2, hi2 = max(t[0], best[2] - d2), min(t[-1], best[2] + d2)
    sse, t1, t2, (v0, a1, a2) = best
    sse = max(sse, 0.0)  # the normal-equation identity can round a perfect fit below zero
    mean = np.sum(w * v) / np.sum(w)
    sst = float(np.sum(w * (v - mean) ** 2))
    fit = SlidingMassFit(
        t_start=float(t[0]), t_end=float(t[-1]), t_accel_end=t1, t_decel_start=t2,
        v_start=float(v0), a_accel=float(a1), a_decel=float(a2),
        r_squared=float("nan"), rmse=float("nan"))
    # Recompute the residual directly: exact, and independent of the grid's algebra.
    resid = v - fit.predict(t)
    sse = float(np.sum(w * resid**2))
    # A constant profile has no variance to explain: R^2 is undefined there, not -1e10.
    flat = sst <= 1e-12 * float(np.sum(w * v**2)) + 1e-300
    return SlidingMassFit(**{**fit.__dict__,
                             "r_squared": float("nan") if flat else 1.0 - sse / sst,
                             "rmse": float(np.sqrt(sse / np.sum(w)))})


# ----- thin wrappers over a Trajectory -----

def rest_start(traj: Any) -> float | None:
    """0.0 for a stitched trajectory whose first segment is an acceleration (it starts at
    rest, (5.5)), the start speed a sliding-mass fit then pins (Figure 5.8); None otherwise
    (the fit finds it)."""
    segments = (traj.request or {}).get("segments") or []
    return 0.0 if segments and (segments[0] or {}).get("task") == "acceleration" else None


def trajectory_speed(traj: Any) -> np.ndarray:
    """Horizontal base speed (m/s) per sample."""
    ix, iy = traj.coordinates.index("x"), traj.coordinates.index("y")
    return horizontal_speed(traj.dq[:, ix], traj.dq[:, iy])
