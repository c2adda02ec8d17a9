"""Foot loads of the two-footed steady gait: the vertical impulse each foot carries in its window.

For a steady-state Trajectory (thesis Figure 5.2: the left foot may touch on nodes
[N/6, 2N/6), the right one on [4N/6, 5N/6)) and each foot:

* ``impulse``: integral of lambda_z dt over the foot's window (N s); forces are constant per
  node, so it is the exact sum of lambda_z[n] h[n] over the window's nodes;
* ``total_impulse``: the same over the whole period (outside the window lambda_z <= eps);
* ``share``: impulse / (m g T), T the duration. A periodic gait's vertical impulse balances
  its weight, so the two shares sum to about 1: a symmetric run gives ~0.5 each, a hop on
  one foot 0 and ~1.

A gait is called **two-footed** here when each foot carries at least ``min_share`` of m g T
in its window (default ``TWO_FOOTED_SHARE``: at most 3 to 1 between the feet; a convention of
this package, not the thesis's). docs/analysis.md lists it with the other definitions.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from traj_gen.analysis.kinematics import body_weight
from traj_gen.optimize.impulse import window_impulses
from traj_gen.tasks.contact_schedule import contact_windows, each_foot_carries

TWO_FOOTED_SHARE = 0.25  # of m g T per foot


@dataclass(frozen=True)
class FootLoad:
    foot: str
    window_nodes: tuple[int, int]  # first, last (inclusive)
    window_time: tuple[float, float]  # s, start of the first node to end of the last
    impulse: float  # N s, inside the window
    total_impulse: float  # N s, over the period
    share: float  # impulse / (m g T)

    def as_dict(self) -> dict[str, Any]:
        return {"window_nodes": list(self.window_nodes), "window_time": list(self.window_time),
                "impulse_Ns": self.impulse, "total_impulse_Ns": self.total_impulse,
                "share": self.share}


def has_foot_windows(traj: Any) -> bool:
    """True for a trajectory whose feet are the two of Figure 5.2's schedule."""
    return set(contact_windows(traj.n_nodes)) <= set(traj.feet)


def foot_loads(traj: Any, weight: float) -> tuple[FootLoad, ...]:
    """Each foot's load in its Figure 5.2 window; ``weight`` = m g (N)."""
    windows = contact_windows(traj.n_nodes)
    grf_z = np.asarray(traj.grf)[..., 2]
    inside = window_impulses(grf_z, traj.node_times, windows, traj.feet)
    everywhere = window_impulses(grf_z, traj.node_times,
                                 {f: (0, traj.n_nodes - 1) for f in windows}, traj.feet)
    weight_impulse = weight * float(traj.node_times[-1] - traj.node_times[0])
    return tuple(
        FootLoad(foot, (first, last),
                 (float(traj.node_times[first]), float(traj.node_times[last + 1])),
                 inside[foot], everywhere[foot], inside[foot] / weight_impulse)
        for foot, (first, last) in windows.items())


def foot_load_summary(traj: Any, robot: Any, min_share: float = TWO_FOOTED_SHARE
                      ) -> dict[str, Any]:
    """JSON-ready loads of both feet and the two-footed verdict (each share >= min_share)."""
    weight = body_weight(robot)
    loads = foot_loads(traj, weight)
    return {"feet": {fl.foot: fl.as_dict() for fl in loads},
            "share_sum": float(sum(fl.share for fl in loads)),
            "min_share": float(min_share),
            "two_footed": each_foot_carries(traj, weight, min_share),
            "weight_impulse_Ns": weight * traj.duration}
