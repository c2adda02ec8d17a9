"""Foot loads of the two-footed steady gait on hand-made Trajectories: the window impulse, its
share of m g T, the two-footed check, summarize()'s section and the report's column. No solve.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from helpers import WEIGHT, steady_like

from traj_gen.analysis import summarize
from traj_gen.analysis.foot_load import TWO_FOOTED_SHARE, foot_load_summary, foot_loads
from traj_gen.optimize.impulse import window_impulses
from traj_gen.tasks.contact_schedule import (
    contact_windows,
    each_foot_carries,
    window_load_shares,
)


def test_window_impulse_is_the_sum_of_force_times_step():
    grf_z = np.array([[0.0, 1.0], [2.0, 1.0], [3.0, 1.0], [0.0, 5.0]])  # N, 4 nodes x 2 feet
    node_times = np.array([0.0, 0.1, 0.3, 0.6, 1.0])  # steps 0.1, 0.2, 0.3, 0.4 s
    got = window_impulses(grf_z, node_times, {"a": (1, 2), "b": (3, 3)}, ("a", "b"))
    assert got == pytest.approx({"a": 2.0 * 0.2 + 3.0 * 0.3, "b": 5.0 * 0.4})


def test_shares_of_a_two_footed_gait():
    traj = steady_like({"left_foot": 0.4, "right_foot": 0.6})
    shares = window_load_shares(traj, WEIGHT)
    assert shares == pytest.approx({"left_foot": 0.4, "right_foot": 0.6})
    loads = {fl.foot: fl for fl in foot_loads(traj, WEIGHT)}
    assert loads["left_foot"].impulse == pytest.approx(0.4 * WEIGHT * traj.duration)
    assert loads["left_foot"].window_nodes == contact_windows(12)["left_foot"] == (2, 3)
    assert loads["right_foot"].window_time == pytest.approx(
        (traj.node_times[8], traj.node_times[10]))
    assert each_foot_carries(traj, WEIGHT, 0.4)
    assert not each_foot_carries(traj, WEIGHT, 0.41)


def test_a_hop_on_one_foot_is_not_two_footed():
    traj = steady_like({"right_foot": 1.0})
    assert window_load_shares(traj, WEIGHT) == pytest.approx({"left_foot": 0.0,
                                                              "right_foot": 1.0})
    assert each_foot_carries(traj, WEIGHT, 0.0)
    assert not each_foot_carries(traj, WEIGHT, 0.01)


def test_force_outside_the_window_is_not_the_foot_carrying_the_gait():
    outside = 0.5  # N on every node outside the windows (a relaxed flight bound)
    traj = steady_like({"left_foot": 0.5, "right_foot": 0.5}, outside=outside)
    fl = {f.foot: f for f in foot_loads(traj, WEIGHT)}["left_foot"]
    first, last = fl.window_nodes
    h = np.diff(traj.node_times)
    outside_time = h.sum() - h[first:last + 1].sum()
    assert fl.share == pytest.approx(0.5)
    assert fl.total_impulse - fl.impulse == pytest.approx(outside * outside_time)


def test_summarize_has_the_foot_load_section(biped):
    traj = steady_like({"left_foot": 0.1, "right_foot": 0.9},
                       extras={"min_foot_impulse_share": 0.1})
    s = summarize(traj, biped)
    assert "foot_load" in s["sections"]
    fl = s["foot_load"]
    assert fl["feet"]["left_foot"]["share"] == pytest.approx(0.1)
    assert fl["share_sum"] == pytest.approx(1.0)
    assert fl["min_share"] == TWO_FOOTED_SHARE and fl["two_footed"] is False
    assert fl["imposed_share"] == 0.1
    assert fl["weight_impulse_Ns"] == pytest.approx(biped.total_mass * biped.g * traj.duration)
    json.dumps(s)  # JSON-ready
    assert foot_load_summary(traj, biped, min_share=0.1)["two_footed"] is True


def _experiment(folder, seeds: dict[int, dict | None]) -> None:
    """An experiment folder as traj-gen run writes it: results.json + seed_<k>.npz."""
    folder.mkdir(parents=True)
    records = []
    for seed, shares in seeds.items():
        rec = {"seed": seed, "success": shares is not None, "objective": 1.0 + seed,
               "duration_s": 0.3, "stages": [], "wall_time_s": 1.0, "optimum": seed == 0}
        if shares is not None:
            rec["file"] = f"seed_{seed}.npz"
            steady_like(shares).save(folder / rec["file"])
        else:
            rec["message"] = "no seed succeeded"
        records.append(rec)
    index = {"experiment": folder.name, "preset": "test", "thesis": {},
             "request": {"robot": "biped", "task": "steady-state", "target_speed": 2.0,
                         "turn_angle": 0.0, "nodes": 12, "friction": "cone", "mu": 0.2,
                         "final_eps": 1e-4,
                         "extras": {"horizon": 0.3, "min_foot_impulse_share": 0.2}},
             "seeds": records, "success_count": sum(r["success"] for r in records),
             "seed_count": len(records), "wall_time_s": 3.0, "workers": 1,
             "machine": {"cpus": 2}, "optimum_seed": 0}
    (folder / "results.json").write_text(json.dumps(index))


def test_report_has_the_foot_load_column(biped, tmp_path):
    from traj_gen.experiments.report import write_report

    folder = tmp_path / "biped_steady_test"
    _experiment(folder, {0: {"left_foot": 0.4, "right_foot": 0.6},
                         1: {"right_foot": 1.0}, 2: None})
    text = write_report([folder], tmp_path / "report.md", plots=False).read_text()
    header = next(line for line in text.splitlines() if line.startswith("| seed |"))
    assert "foot loads left / right [% m g T]" in header
    rows = {line.split("|")[1].strip(): line for line in text.splitlines()
            if line.startswith("| ") and line.split("|")[1].strip() in ("0", "1", "2")}
    assert "| 40.0 / 60.0 |" in rows["0"]
    assert "| 0.0 / 100.0 |" in rows["1"]
    assert "| - |" in rows["2"]  # a failed seed has no trajectory
    assert "left foot load in its window [% of m g T] | 20.00 |" in text  # mean of 40, 0
    assert "two-footed seeds (each foot >= 25 % of m g T) | 1 of 2 |" in text
    assert "min foot impulse 20 % of m g T per window" in text
    assert "both feet carry the gait" in text  # the optimum, seed 0


def test_figure_5_4_reads_the_thesis_column_the_swing_constraint_selects(biped, tmp_path):
    """The same gait beside the thesis at 0.5 m/s: with (5.2) it ran, without it walked,
    so exactly one of the two rows agrees, and each row shows the gait summarize() finds."""
    from traj_gen.experiments.report import write_report

    folders = []
    for name, swing in (("biped_steady_with", 0.05), ("biped_steady_without", 0.0)):
        folder = tmp_path / name
        _experiment(folder, {0: {"left_foot": 0.5, "right_foot": 0.5}})
        index = json.loads((folder / "results.json").read_text())
        index["thesis"] = {"reference": "steady_0.5"}
        index["request"].update(target_speed=0.5, extras={"horizon": 0.3, "swing_height": swing})
        (folder / "results.json").write_text(json.dumps(index))
        folders.append(folder)
    text = write_report(folders, tmp_path / "report.md", plots=False).read_text()
    gait = summarize(steady_like({"left_foot": 0.5, "right_foot": 0.5}), biped)["gait"]
    rows = {line.split("|")[1].strip(): [c.strip() for c in line.split("|")[1:-1]]
            for line in text.split("## Figure 5.4")[1].splitlines()
            if line.startswith("| biped_steady_")}
    assert rows["biped_steady_with"][2] == "5 cm" and rows["biped_steady_with"][8] == "run"
    assert rows["biped_steady_without"][2] == "without"
    assert rows["biped_steady_without"][8] == "walk"
    assert rows["biped_steady_with"][4] == rows["biped_steady_without"][4] == gait
    assert rows["biped_steady_with"][5] == f"{gait} (seed 0)"  # the only, so the optimum
    by_load = summarize(steady_like({"left_foot": 0.5, "right_foot": 0.5}), biped)
    assert rows["biped_steady_with"][10] == by_load["gait_by_load"]
    assert rows["biped_steady_with"][11].startswith(f"{100 * by_load['unloaded_share']:.2f}")
    verdicts = sorted(r[9] for r in rows.values())
    assert verdicts == ["**no** (0 of 1)", "yes"]
