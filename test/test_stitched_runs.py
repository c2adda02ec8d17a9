"""``traj-gen stitch``: the optima of committed experiment folders (the 2 m/s gait, the 45 deg
right turn, the gait again) stitched into one folder, and its report section. No solve.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from traj_gen.errors import InvalidRequest
from traj_gen.experiments.cli import main
from traj_gen.experiments.report import write_report
from traj_gen.experiments.stitched_runs import optimum_of
from traj_gen.trajectory import Trajectory

RUNS = Path(__file__).resolve().parents[1] / "docs" / "results" / "chapter5-6_runs"
FOLDERS = [RUNS / "biped_steady_2ms", RUNS / "biped_turn_right45_2ms", RUNS / "biped_steady_2ms"]


def test_stitch_writes_the_optima_end_to_end(tmp_path: Path):
    out = tmp_path / "long"
    assert main(["stitch", *map(str, FOLDERS), "--out", str(out), "--no-animation"]) == 0
    rec = json.loads((out / "stitched.json").read_text())
    segments = [Trajectory.load(RUNS / Path(s["folder"]).name / s["file"])
                for s in rec["segments"]]
    assert [s["task"] for s in rec["segments"]] == ["steady-state", "turn", "steady-state"]
    # The turn is its folder's optimum; each gait is the seed whose first state is the turn's
    # apex, whichever seed has the lowest objective.
    assert rec["segments"][1]["seed"] == optimum_of(FOLDERS[1])[1]
    apex = segments[1].request["task_params"]
    for k in (0, 2):
        assert rec["segments"][k]["picked"] == "the apex of biped_turn_right45_2ms"
        np.testing.assert_allclose(segments[k].q[0], apex["apex_q"], rtol=0, atol=1e-9)
        np.testing.assert_allclose(segments[k].dq[0], apex["apex_dq"], rtol=0, atol=1e-9)
    assert all(s["verified"] for s in rec["segments"])
    assert len(rec["join_gaps"]) == 2 and max(rec["join_gaps"]) <= rec["join_tolerance"]
    stitched = Trajectory.load(out / "stitched.npz")
    assert stitched.n_nodes == sum(s.n_nodes for s in segments)
    assert stitched.duration == pytest.approx(sum(s.duration for s in segments))
    assert rec["duration_s"] == pytest.approx(stitched.duration)
    # The second gait is turned with the turn's end: it runs 45 deg to the right.
    i = stitched.coordinates.index("psi")
    assert stitched.q[-1, i] == pytest.approx(
        segments[1].q[-1, i] + segments[2].q[-1, i] - segments[2].q[0, i], abs=1e-6)
    fit = rec["summary"]["sliding_mass"]
    assert fit["t_start"] <= fit["t_accel_end"] <= fit["t_decel_start"] <= fit["t_end"]
    assert (out / rec["figures"]["speed"]).is_file() and (out / rec["figures"]["heading"]).is_file()

    page = write_report([out], tmp_path / "page.md", plots=False).read_text()
    assert f"## {out.name}" in page
    assert f"R^2 = {fit['r_squared']:.3f}" in page
    assert page.count("| yes |") == 3


def test_a_folder_without_a_solved_seed_is_named(tmp_path: Path):
    failed = tmp_path / "biped_turn_right90_2ms"
    failed.mkdir()
    (failed / "results.json").write_text(json.dumps(
        {"optimum_file": None, "success_count": 0, "seed_count": 1}))
    with pytest.raises(InvalidRequest) as exc:
        optimum_of(failed)
    assert "biped_turn_right90_2ms" in str(exc.value) and "0 of 1" in str(exc.value)
    assert exc.value.field == "segments"
    with pytest.raises(InvalidRequest, match=r"no results\.json"):
        optimum_of(tmp_path)


def test_speed_profiles_take_each_horizon_without_a_turn(tmp_path: Path):
    """Figures 5.6-5.7 and their table: the committed 2 m/s horizons, of which only the one
    without a turn qualifies; its rates are the acceleration's and deceleration's own."""
    from traj_gen.analysis.speed import net_rate, trajectory_speed
    from traj_gen.experiments.report import thesis_reference
    from traj_gen.experiments.speed_profiles import load_horizon, speed_profiles_section

    with_turn, no_turn = RUNS / "biped_long_horizon_2ms", RUNS / "biped_long_horizon_2ms_no_turn"
    assert load_horizon(with_turn) is None
    horizon = load_horizon(no_turn)
    assert horizon is not None and (horizon.speed, horizon.mu) == (2.0, 0.2)
    ends = [Trajectory.load(optimum_of(RUNS / name)[0]) for name in
            ("biped_accel_2ms", "biped_decel_2ms")]
    rates = [net_rate(t.t, trajectory_speed(t)) for t in ends]
    assert horizon.rate(0) == pytest.approx(rates[0], abs=1e-9)
    assert horizon.rate(len(horizon.bounds) - 2) == pytest.approx(rates[1], abs=1e-9)
    assert horizon.bounds[-1] == pytest.approx(horizon.t[-1])

    page = tmp_path / "page.md"
    lines = speed_profiles_section([with_turn, no_turn], page, thesis_reference())
    rows = [line for line in lines if line.startswith("| biped_long_horizon")]
    assert [row.split(" | ")[0] for row in rows] == ["| biped_long_horizon_2ms_no_turn"]
    assert f"| {rates[0]:.2f} |" in rows[0] and f"| {-rates[1]:.2f} |" in rows[0]
    for name in ("figure_5_6.png", "figure_5_7.png"):
        assert (tmp_path / "page_figures" / "speed_profiles" / name).is_file()
    assert speed_profiles_section([with_turn], page, thesis_reference()) == []
