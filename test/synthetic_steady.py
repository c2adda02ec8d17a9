"""A hand-made biped steady-state Trajectory with chosen foot loads (no solve, no physics).

The base runs along x at a constant height with every link vertical (feet 5 cm up); each
foot's normal force is constant over its Figure 5.2 window and set so that the foot carries
the asked share of m g T there. Node steps vary, so h-weighting errors show.
"""

from __future__ import annotations

import numpy as np

from traj_gen.tasks.contact_schedule import contact_windows
from traj_gen.trajectory import Trajectory

COORDS = ("x", "y", "z", "phi", "theta", "psi", "theta_left_hip", "theta_left_knee",
          "theta_right_hip", "theta_right_knee")
FEET = ("left_foot", "right_foot")
JOINTS = ("left_hip", "left_knee", "right_hip", "right_knee")
RADAU = np.array([(4 - np.sqrt(6)) / 10, (4 + np.sqrt(6)) / 10, 1.0])
WEIGHT = 4.75 * 9.81  # N, the biped's m g


def steady_like(shares: dict[str, float], nodes: int = 12, duration: float = 0.3,
                outside: float = 0.0, extras: dict | None = None) -> Trajectory:
    """Steady-state biped trajectory whose feet carry ``shares`` of m g T in their windows;
    ``outside`` (N) is a constant normal force on every node outside a foot's window."""
    rng = np.random.default_rng(3)
    h = rng.uniform(0.5, 1.5, nodes)
    h *= duration / h.sum()
    node_times = np.concatenate([[0.0], np.cumsum(h)])
    t = np.concatenate([[0.0], (node_times[:-1, None] + h[:, None] * RADAU).ravel()])
    q = np.zeros((t.size, len(COORDS)))
    dq = np.zeros_like(q)
    q[:, 0], dq[:, 0] = 2.0 * t, 2.0
    q[:, 2] = 0.45
    q[:, 4:] = np.pi / 2
    q[:, 5] = 0.0
    grf = np.zeros((nodes, 2, 3))
    for f, foot in enumerate(FEET):
        first, last = contact_windows(nodes)[foot]
        grf[:, f, 2] = outside
        window_time = node_times[last + 1] - node_times[first]
        grf[first:last + 1, f, 2] = shares.get(foot, 0.0) * WEIGHT * duration / window_time
    loaded = grf[..., 2] > 0.01 * WEIGHT
    return Trajectory(
        robot="biped", task="steady-state", coordinates=COORDS, joints=JOINTS, feet=FEET,
        t=t, q=q, dq=dq, ddq=np.zeros_like(q), node_times=node_times,
        tau=np.zeros((nodes, 4)), grf=grf, in_contact=loaded, slipping=np.zeros_like(loaded),
        request={"mu": 0.2, "friction": "cone", "extras": dict(extras or {})},
        verification={"passed": True},
    )
