"""The verifier's momentum balance: per node, the change of the robot's linear momentum
against the impulse of its ground forces and gravity (reported, not a check: verify.py).

The dynamics are checked at the collocation points; this check sees the motion between
them. A turn can satisfy every collocation point and still take part of its momentum change
from the quadrature where friction binds: the 90 deg right turn's seed 2 (2026-12-19)
did, by 4 % of its horizontal impulse, and passed every other check. No solve: it
and its sister seed are committed files.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from traj_gen.model import load_robot
from traj_gen.optimize.verify import momentum_balance, verify_trajectory
from traj_gen.trajectory import Trajectory

ROOT = Path(__file__).resolve().parents[1]
REJECTED = ROOT / "bench" / "results" / "2026-12-19-turn-right90-seed2-momentum-rejected.npz"
SISTER = ROOT / "docs" / "results" / "chapter5-6_runs" / "biped_turn_right90_2ms" / "seed_0.npz"


def _verify(traj: Trajectory) -> dict:
    req = traj.request
    return verify_trajectory(traj, load_robot(traj.robot), friction=req["friction"],
                             mu=req["mu"], eps=req["final_eps"], horizon=req["horizon"],
                             coordinate_bounds=req.get("coordinate_bounds"))


def test_a_turn_that_takes_momentum_from_the_quadrature_is_out_of_the_momentum_limit():
    """It passes every check of the posed problem; the reported balance gives it away."""
    from traj_gen.optimize.verify import format_report

    report = _verify(Trajectory.load(REJECTED))
    assert report["passed"], report["failed"]
    balance = report["momentum_balance"]
    assert not balance["within"] and balance["max"] > 0.5  # 0.77 BW*hM in one node
    assert "HIGH momentum_balance" in format_report(report)


def test_the_balance_of_a_sound_turn_is_small_and_sums_to_its_whole_momentum_change():
    traj = Trajectory.load(SISTER)
    robot = load_robot(traj.robot)
    balance = momentum_balance(traj, robot)
    assert balance.shape == (traj.n_nodes, 3)
    assert np.max(np.abs(balance)) < 0.05
    assert _verify(traj)["momentum_balance"]["within"]
    # Summed over the nodes: the momentum change from the first sample to the last, less the
    # whole impulse; and the base's x, y, z rows of M carry the whole mass.
    rows = [traj.coordinates.index(c) for c in ("x", "y", "z")]
    p = np.array([(robot.mass_matrix(q) @ dq)[rows] for q, dq in zip(traj.q, traj.dq, strict=True)])
    h = np.diff(traj.node_times)
    weight = robot.total_mass * robot.g
    impulse = np.einsum("n,nfa->a", h, traj.grf) - np.array([0.0, 0.0, weight * h.sum()])
    total = balance.sum(axis=0) * weight * float(np.mean(h))
    np.testing.assert_allclose(total, p[-1] - p[0] - impulse, atol=1e-9 * weight)
    assert np.allclose(robot.mass_matrix(traj.q[0])[np.ix_(rows, rows)],
                       robot.total_mass * np.eye(3))
