"""Vertical impulse of a foot over a window of nodes: the load it carries, and a floor on it.

What it measures (per foot f and window W = nodes first..last, inclusive)
    I_f = sum_{n in W} lambda_z[n, f] h[n]                    [N s]
    the exact integral of lambda_z over the window's nodes (forces are constant per node),
    and its share of the period's weight impulse, I_f / (m g T) with T = sum_n h[n]   [-].
What the floor enforces (``add_min_window_impulse``, one row per floor)
    I_f >= share * m g T, written in the problem's scaling (lambda in BW, h = hM hs) as
    sum_{n in W} grf[n, f, 2] hs[n] - share * sum_n hs[n] >= 0          [BW * hM units]
    (both sides divided by BW hM: a row value of 1 is one body weight for one nominal step).
    It is bilinear in grf and hs, like the dynamics.
Where it does not hold, and what it does not say
    It constrains the total, not when in the window the force acts or how it is spread. A
    periodic gait's vertical impulse balances its weight over the period (the feet's shares
    sum to about 1, exactly so only in the continuous dynamics), so a floor above 0.5 on both
    feet of a biped is infeasible.
The verifier (verify.py) recomputes I_f from the Trajectory with ``window_impulses``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from traj_gen.optimize.problem import Problem


@dataclass(frozen=True)
class ImpulseFloor:
    """I_foot over nodes first..last (inclusive) >= share * m g T."""

    foot: str
    first: int
    last: int
    share: float  # of m g T, dimensionless


def add_min_window_impulse(problem: Problem, floors: Sequence[ImpulseFloor]) -> None:
    """One constraint row per floor, in ``problem.m.task``; records the floors on the problem
    (``problem.impulse_floors``) so the verifier checks the same ones."""
    feet = problem.robot.feet
    floors = tuple(floors)

    def rule(m, k):
        fl = floors[k]
        f = feet.index(fl.foot)
        carried = sum(m.grf[n, f, 2] * m.hs[n] for n in range(fl.first, fl.last + 1))
        return carried - fl.share * sum(m.hs[n] for n in m.N) >= 0.0

    problem.add_constraint("min_foot_impulse", index=range(len(floors)), rule=rule)
    problem.impulse_floors = problem.impulse_floors + floors


def window_impulses(grf_z: np.ndarray, node_times: np.ndarray,
                    windows: Mapping[str, tuple[int, int]], feet: Sequence[str]
                    ) -> dict[str, float]:
    """{foot: I (N s)} over each foot's window: sum of lambda_z[n] h[n] on nodes first..last.

    grf_z: (N, n_feet) normal forces (N); node_times: (N + 1,) s; feet: column names of grf_z.
    """
    h = np.diff(np.asarray(node_times, dtype=float))
    out = {}
    for foot, (first, last) in windows.items():
        f = list(feet).index(foot)
        out[foot] = float(np.sum(grf_z[first:last + 1, f] * h[first:last + 1]))
    return out


def impulse_shares(traj: Any, body_weight: float, windows: Mapping[str, tuple[int, int]]
                   ) -> dict[str, float]:
    """{foot: I_foot / (m g T)} of a Trajectory, T its duration, body_weight = m g (N)."""
    impulses = window_impulses(traj.grf[..., 2], traj.node_times, windows, traj.feet)
    weight_impulse = body_weight * float(traj.node_times[-1] - traj.node_times[0])
    return {foot: i / weight_impulse for foot, i in impulses.items()}


def floor_violation(traj: Any, body_weight: float, floors: Sequence[ImpulseFloor]) -> float:
    """max over floors of (share - I_foot / (m g T)), at least 0 (dimensionless)."""
    worst = 0.0
    for fl in floors:
        share = impulse_shares(traj, body_weight, {fl.foot: (fl.first, fl.last)})[fl.foot]
        worst = max(worst, fl.share - share)
    return worst
