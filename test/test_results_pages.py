"""The committed results: every solved trajectory under docs/results/ passes the independent
verifier again, and the pages' turn tables are the numbers of their committed optima.

No solve: the trajectories are the full-size runs the pages were written from
(docs/results/chapter5-6.md says how they were solved).
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from traj_gen.analysis.turning import trajectory_turn
from traj_gen.experiments.report import COUNTED_COLUMNS
from traj_gen.model import load_robot
from traj_gen.optimize.verify import verify_trajectory
from traj_gen.trajectory import Trajectory

RESULTS = Path(__file__).resolve().parents[1] / "docs" / "results"
SEED_FILES = sorted(RESULTS.glob("**/seed_*.npz"))


def test_every_results_index_names_its_committed_seeds_and_optimum():
    indexes = sorted(RESULTS.glob("*_runs/*/results.json"))
    assert indexes and SEED_FILES, f"no committed runs under {RESULTS}"
    for index_path in indexes:
        index = json.loads(index_path.read_text())
        named = {r["file"] for r in index["seeds"] if r.get("file")}
        assert named == {p.name for p in index_path.parent.glob("seed_*.npz")}, index_path
        solved = [r for r in index["seeds"] if r["success"]]
        best = min(solved, key=lambda r: r["objective"])["file"] if solved else None
        assert index["optimum_file"] == best, index_path
        assert index["success_count"] == len(solved), index_path


@pytest.mark.parametrize("path", SEED_FILES, ids=lambda p: str(p.relative_to(RESULTS)))
def test_committed_trajectory_passes_the_verifier(path: Path):
    traj = Trajectory.load(path)
    req = traj.request
    report = verify_trajectory(traj, load_robot(traj.robot), friction=req["friction"],
                               mu=req["mu"], eps=req["final_eps"], horizon=req["horizon"],
                               coordinate_bounds=req.get("coordinate_bounds"))
    assert report["passed"], report.get("failed")
    # Full size: the mesh carries the momentum between the collocation points (verify.py).
    assert report["momentum_balance"]["within"], report["momentum_balance"]
    assert traj.n_nodes == req["nodes"]


SPEED_NAMES = {0.5: "05ms", 1.0: "1ms", 2.0: "2ms", 4.0: "4ms"}  # the steady presets' names


def test_committed_runs_resume_as_the_same_problems():
    """The page's commands (`traj-gen run ... --out docs/results/chapter5-6_runs --resume`,
    with `--apex-from` the steady seed they name) would solve no committed seed again: every
    committed trajectory poses its preset's problem, the apex tasks from the apex of a
    committed steady seed at their speed (numbers, not the file they were first read from;
    the optimum when they were solved, which a later seed may have beaten). A seed recorded
    as failed has no file."""
    from dataclasses import replace

    from traj_gen.experiments.presets import load_experiment
    from traj_gen.experiments.records import same_problem
    from traj_gen.experiments.stitched_runs import seed_with_apex
    from traj_gen.tasks.apex import apex_state

    runs = RESULTS / "chapter5-6_runs"
    for index_path in sorted(runs.glob("*/results.json")):
        index = json.loads(index_path.read_text())
        exp = load_experiment(index["experiment"])
        for rec in (r for r in index["seeds"] if r["success"]):
            path = index_path.parent / rec["file"]
            request = replace(exp.request, seeds=[rec["seed"]])
            if request.task != "steady-state":
                params = Trajectory.load(path).request["task_params"]
                # Any committed steady state at the speed: the gait of the mu 0.2 presets, or
                # the two-footed gait the mu 1.0 presets name as their prerequisite.
                speed = SPEED_NAMES[request.target_speed]
                found = next(filter(None, (
                    seed_with_apex(steady, params["apex_q"], params["apex_dq"])
                    for steady in sorted(runs.glob(f"biped_steady_{speed}*"))
                    if (steady / "results.json").is_file())), None)
                assert found, f"{path}: its apex is no committed seed of a {speed} steady state"
                apex = apex_state(found[2])
                request = replace(request, extras={**request.extras, "apex": apex.as_extras()})
            assert same_problem(path, request), path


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


def test_side_by_side_slip_share_by_load_is_the_committed_seeds_mean():
    """The side-by-side's last column (slip share with contact counted by load alone) is
    the committed turn seeds' slip time over loaded time."""
    from traj_gen.analysis import contact

    folder = RESULTS / "chapter5-6_runs" / "biped_turn_right45_2ms"
    index = json.loads((folder / "results.json").read_text())
    solved = [Trajectory.load(folder / r["file"]) for r in index["seeds"] if r["success"]]
    robot = load_robot(solved[0].robot)
    shares = []
    for traj in solved:
        phases = contact.trajectory_phases(traj, robot)
        shares.append(100 * phases.slip_time / phases.loaded_time)
    text = (RESULTS / "chapter5-6.md").read_text()
    row = next(line for line in text.splitlines()
               if line.startswith("| biped_turn_right45_2ms | "))
    cell = row.strip("|").split("|")[-1].strip().strip("*")
    assert float(cell.split()[0]) == pytest.approx(sum(shares) / len(shares), abs=0.006)


def test_turn_durations_respect_the_friction_limit():
    """Every committed turn lasts at least its friction-limited minimum, with the vertical
    impulse m g T that the limit assumes; seeds of one experiment share that minimum (it is
    the task's: apex and angle). The page's friction table prints it."""
    from traj_gen.analysis.kinematics import body_weight
    from traj_gen.analysis.turning import friction_budget

    text = (RESULTS / "chapter5-6.md").read_text()
    table = text.split("## Turn durations against friction\n", 1)[1].split("\n## ", 1)[0]
    for folder in sorted((RESULTS / "chapter5-6_runs").glob("biped_turn_*")):
        if not (folder / "results.json").is_file():  # a first seed still solving (checkpoint)
            continue
        index = json.loads((folder / "results.json").read_text())
        solved = [Trajectory.load(folder / r["file"]) for r in index["seeds"] if r["success"]]
        if not solved:
            continue
        weight = body_weight(load_robot(solved[0].robot))
        minima = []
        for traj in solved:
            b = friction_budget(traj.node_times, traj.grf, traj.request["mu"], weight)
            # Apex to turned apex: the centre of mass ends with the vertical momentum it
            # started with. (Left 30 seed 2 was 0.28 % off, from the quadrature at its
            # impacts; its momentum balance, 0.27, is over the limit held above.)
            assert b.vertical_impulse == pytest.approx(weight * b.duration, rel=1e-3)
            assert b.utilization <= 1 + 1e-4, folder.name
            assert b.duration >= b.min_duration * (1 - 1e-4), folder.name
            minima.append(b.min_duration)
        assert max(minima) == pytest.approx(min(minima), rel=2e-3), folder.name
        row = next(line for line in table.splitlines()
                   if line.startswith(f"| {folder.name} | "))
        cell = row.strip("|").split("|")[4].strip()
        assert float(cell.split()[0]) == pytest.approx(1e3 * sum(minima) / len(minima),
                                                       abs=0.006)


def test_committed_turns_keep_the_time_cap_and_the_page_prints_their_durations():
    """Every torque stage of a committed turn lasts at most 2 T_max, T_max its previous
    stage's duration (3.39); the page's time-cap table prints the seeds' final durations
    and how many first torque stages ended at their cap."""
    from traj_gen.analysis.time_cap import time_cap_use

    text = (RESULTS / "chapter5-6.md").read_text()
    table = text.split("## The time cap and the turns' durations\n", 1)[1].split("\n## ", 1)[0]
    for folder in sorted((RESULTS / "chapter5-6_runs").glob("biped_turn_*")):
        if not (folder / "results.json").is_file():
            continue
        index = json.loads((folder / "results.json").read_text())
        uses = [time_cap_use(Trajectory.load(folder / r["file"]))
                for r in index["seeds"] if r["success"]]
        uses = [u for u in uses if u is not None]
        if not uses:
            continue
        for use in uses:
            d = use.stage_durations
            for k, name in enumerate(use.objectives):
                if name == "torque":
                    assert d[k] <= 2 * d[k - 1] * (1 + 1e-6), (folder.name, k)
        row = next(line for line in table.splitlines()
                   if line.startswith(f"| {folder.name} | "))
        cells = [c.strip() for c in row.strip("|").split("|")]
        assert cells[5] == f"{sum(u.first_torque_at_cap for u in uses)} of {len(uses)}"
        assert float(cells[6].split()[0]) == pytest.approx(
            1e3 * sum(u.final for u in uses) / len(uses), abs=0.006)


def test_side_by_side_counts_its_own_cells_per_surface():
    """Each surface's count of cells within 25 % is what its table shows: the cells with a
    thesis value in brackets, not bold, over the counted columns."""
    text = (RESULTS / "chapter5-6.md").read_text()
    body = text.split("## Side by side with the thesis\n", 1)[1].split("\n## ", 1)[0]
    surfaces = body.split("\n### mu = ")[1:]
    assert surfaces and surfaces[0].startswith("1:"), "the mu 1.0 table comes first"
    for block in surfaces:
        within, compared = map(int, re.search(r"Within 25 % of the thesis: (\d+) of (\d+)",
                                              block).groups())
        rows = [line.strip("|").split("|") for line in block.splitlines()
                if line.startswith("| biped_")]
        cells = [c.strip() for row in rows for c in row[2:-2]
                 if "(" in c and not c.strip().startswith("-")]
        assert compared == len(cells) and within == sum(not c.startswith("**") for c in cells)
        # and per column: the same cells, column by column
        named = re.search(r"Per column: (.*?)\.\n", block).group(1)
        counts = {}
        for part in named.split("; "):  # "<column> <within> of <compared>"
            name, within_col, _of, compared_col = part.rsplit(" ", 3)
            counts[name] = (int(within_col), int(compared_col))
        for i, name in enumerate(COUNTED_COLUMNS):
            column = [row[2 + i].strip() for row in rows]
            column = [c for c in column if "(" in c and not c.startswith("-")]
            assert counts.get(name, (0, 0)) == (
                sum(not c.startswith("**") for c in column), len(column)), name


def test_committed_speed_changes_keep_their_friction_budget_and_the_page_prints_it():
    """An acceleration or deceleration uses at most its friction budget (|J_xy| <= mu J_z)
    and lasts at least T_min = |J_xy| / (mu m g) up to its change of vertical momentum; the
    page's rate table prints the seeds' final durations, T_min and the thesis's rates
    (Section 5.2.2) as durations of the same speed change."""
    from traj_gen.analysis.kinematics import body_weight
    from traj_gen.analysis.time_cap import time_cap_use
    from traj_gen.analysis.turning import friction_budget

    text = (RESULTS / "chapter5-6.md").read_text()
    title = "## The time cap and the rates of acceleration and deceleration\n"
    table = text.split(title, 1)[1].split("\n## ", 1)[0]
    weight = body_weight(load_robot("biped"))
    rates = {"acceleration": (1.12, 4.12), "deceleration": (1.13, 2.42)}
    folders = [f for f in sorted((RESULTS / "chapter5-6_runs").glob("biped_*cel_*"))
               if (f / "results.json").is_file()]
    assert folders
    for folder in folders:
        index = json.loads((folder / "results.json").read_text())
        solved = [Trajectory.load(folder / r["file"]) for r in index["seeds"] if r["success"]]
        if not solved:  # a row of failed seeds only: no duration to tabulate
            assert f"| {folder.name} | " not in table
            continue
        budgets = [friction_budget(t.node_times, t.grf, t.request["mu"], weight)
                   for t in solved]
        for b in budgets:
            assert b.utilization <= 1 + 1e-4, folder.name
            # from rest to an apex or back: the vertical momentum changes by at most m g 0.1 s
            assert b.vertical_impulse == pytest.approx(weight * b.duration, abs=0.1 * weight)
        finals = [time_cap_use(t).final for t in solved]
        row = next(line for line in table.splitlines()
                   if line.startswith(f"| {folder.name} | "))
        cells = [c.strip() for c in row.strip("|").split("|")]
        assert float(cells[6].split()[0]) == pytest.approx(1e3 * np.mean(finals), abs=0.006)
        assert float(cells[8].split()[0]) == pytest.approx(
            1e3 * np.mean([b.min_duration for b in budgets]), abs=0.006)
        low, high = rates[index["request"]["task"]]
        speed = index["request"]["target_speed"]
        assert cells[11] == f"{1e3 * speed / high:.0f}-{1e3 * speed / low:.0f}"
