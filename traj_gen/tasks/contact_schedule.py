"""The six-phase contact schedule of thesis Figure 5.2 and the swing-foot constraint (5.2).

Figure 5.2 splits the N nodes of a steady-state period into six phases: descending flight,
left contact window, ascending flight, descending flight, right contact window, ascending
flight. In node fractions (0-based nodes, windows rounded to whole nodes):

    left  foot may touch on [N/6, 2N/6),  lambda_z,left  <= eps elsewhere;
    right foot may touch on [4N/6, 5N/6), lambda_z,right <= eps elsewhere.

Contact is *allowed*, not forced, inside a window (no lower bound on lambda_z): the thesis
"encouraged" contact by removing the flight bound. The bound is relaxed with the ladder's eps
(N), like every complementarity, so at eps = 1000 it is inactive.

(5.2) the swing foot stays >= 5 cm above the ground: the right foot on the first half of the
nodes (while the left one is the stance leg), the left foot on the second half. The thesis
writes rho >= 0.05 for n in (1, N/2) and (N/2, N), open intervals of 1-based nodes; here it is
imposed at every collocation point of nodes 1..N/2-1 (right) and N/2+1..N-1 (left), so the
first node stays free for the start state and the mid node for the hand-over.

The load each foot carries in its window (its vertical impulse, as a share of m g T) is
``window_load_shares``; ``each_foot_carries`` is the two-footed check the tests and the report
use, and ``window_floors`` the optional minimum of the steady-state task (optimize/impulse.py).
"""

from __future__ import annotations

from typing import Any

from traj_gen.optimize.impulse import ImpulseFloor, impulse_shares

LEFT, RIGHT = "left_foot", "right_foot"
# Figure 5.2 in sixths of the period: the window where each foot may touch down.
WINDOWS_SIXTHS = {LEFT: (1, 2), RIGHT: (4, 5)}
# A periodic gait's feet share its weight impulse m g T (the shares sum to about 1), so both
# feet cannot each carry more than half of it.
MAX_FOOT_IMPULSE_SHARE = 0.5


def contact_windows(n_nodes: int) -> dict[str, tuple[int, int]]:
    """{foot: (first, last)} nodes, inclusive, where contact is allowed (Figure 5.2)."""
    out = {}
    for foot, (a, b) in WINDOWS_SIXTHS.items():
        first, end = round(a * n_nodes / 6), round(b * n_nodes / 6)
        out[foot] = (first, max(first, end - 1))
    return out


def swing_nodes(n_nodes: int) -> dict[str, range]:
    """{foot: nodes where it must stay >= the swing height} of (5.2)."""
    half = n_nodes // 2
    return {RIGHT: range(1, half), LEFT: range(half + 1, n_nodes)}


def add_contact_schedule(problem: Any) -> dict[str, tuple[int, int]]:
    """Flight bound lambda_z <= eps (N) on every node outside the foot's window."""
    feet = problem.robot.feet
    windows = contact_windows(problem.N)
    keys = [(n, feet.index(foot)) for foot, (first, last) in windows.items()
            for n in range(problem.N) if not first <= n <= last]
    # Enforces: no (or eps-small) normal force outside the windows; approximates a scheduled
    # contact order without fixing touchdown times (the optimizer picks them in the window).
    problem.add_constraint("contact_schedule", index=keys,
                           rule=lambda m, n, f: m.compl_scale * problem.grf_z(n, f) <= m.eps)
    return windows


def add_swing_height(problem: Any, height: float) -> None:
    """(5.2): the swing foot's height rho >= ``height`` (m) on its half of the period."""
    m = problem.m
    feet = problem.robot.feet
    keys = [(n, j, feet.index(foot)) for foot, nodes in swing_nodes(problem.N).items()
            for n in nodes for j in m.J]
    # Enforces: a real swing (and so a flight phase) instead of grazing the ground (5.2.1).
    problem.add_constraint("swing_height", index=keys,
                           rule=lambda m, n, j, f: problem.foot_position(n, j, f)[2] >= height)


def window_floors(n_nodes: int, share: float) -> tuple[ImpulseFloor, ...]:
    """Each foot's impulse over its Figure 5.2 window >= share * m g T, as impulse floors."""
    return tuple(ImpulseFloor(foot, first, last, float(share))
                 for foot, (first, last) in contact_windows(n_nodes).items())


def window_load_shares(traj: Any, body_weight: float) -> dict[str, float]:
    """{foot: vertical impulse inside its Figure 5.2 window / (m g T)} of a steady-state
    Trajectory (body_weight = m g in N, T its duration)."""
    return impulse_shares(traj, body_weight, contact_windows(traj.n_nodes))


def each_foot_carries(traj: Any, body_weight: float, min_share: float,
                      tol: float = 1e-6) -> bool:
    """Does every foot carry at least ``min_share`` of m g T inside its own window?"""
    return all(s >= min_share - tol for s in window_load_shares(traj, body_weight).values())
