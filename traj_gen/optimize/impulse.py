"""Vertical impulse of a foot over a window of nodes: the load it carries.

What it measures (per foot f and window W = nodes first..last, inclusive)
    I_f = sum_{n in W} lambda_z[n, f] h[n]                    [N s]
    the exact integral of lambda_z over the window's nodes (forces are constant per node),
    and its share of the period's weight impulse, I_f / (m g T) with T = sum_n h[n]   [-].
What it does not say
    It measures the total, not when in the window the force acts or how it is spread. A
    periodic gait's vertical impulse balances its weight over the period (the feet's shares
    sum to about 1, exactly so only in the continuous dynamics).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np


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

