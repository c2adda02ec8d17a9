"""The committed results: every solved trajectory under docs/results/ passes the independent
verifier again, and the pages' turn tables are the numbers of their committed optima.

No solve: the trajectories are the full-size runs the pages were written from
(docs/results/chapter5-6.md says how they were solved).
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from traj_gen.analysis.turning import trajectory_turn
from traj_gen.model import load_robot
from traj_gen.optimize.verify import verify_trajectory
from traj_gen.trajectory import Trajectory

RESULTS = Path(__file__).resolve().parents[1] / "docs" / "results"
SEED_FILES = sorted(RESULTS.glob("**/seed_*.npz"))


def test_results_have_committed_trajectories():
    assert SEED_FILES, f"no seed_*.npz under {RESULTS}"


@pytest.mark.parametrize("path", SEED_FILES, ids=lambda p: str(p.relative_to(RESULTS)))
def test_committed_trajectory_passes_the_verifier(path: Path):
    traj = Trajectory.load(path)
    req = traj.request
    report = verify_trajectory(traj, load_robot(traj.robot), friction=req["friction"],
                               mu=req["mu"], eps=req["final_eps"], horizon=req["horizon"])
    assert report["passed"], report.get("failed")
    assert traj.n_nodes == req["nodes"]


def _table_value(text: str, section: str, row: str) -> float:
    body = text.split(f"## {section}\n", 1)[1].split("\n## ", 1)[0]
    match = re.search(rf"^\| {re.escape(row)} \| ([-0-9.]+) \|", body, flags=re.M)
    assert match, f"row {row!r} not in section {section}"
    return float(match.group(1))


def test_turn_table_is_the_committed_seeds_mean():
    text = (RESULTS / "chapter5-6.md").read_text()
    folder = RESULTS / "chapter5-6_runs" / "biped_turn_right45_2ms"
    index = json.loads((folder / "results.json").read_text())
    solved = [Trajectory.load(folder / r["file"]) for r in index["seeds"] if r["success"]]
    assert solved
    metrics = [trajectory_turn(traj).as_dict() for traj in solved]
    for row, key in (("system heading overshoot [deg]", "overshoot_deg"),
                     ("system heading undershoot [deg]", "undershoot_deg")):
        mean = sum(m[key] for m in metrics) / len(metrics)
        assert _table_value(text, "biped_turn_right45_2ms", row) == pytest.approx(
            mean, abs=0.006), row
