"""The multi-seed runner, presets, prerequisite resolution and the report, on tiny problems.

The runner's mechanics (seeds in parallel on the grid's LocalCluster, every seed kept,
optimum marked, failed seeds, resume) run on crude monopod hops (N = 12, ladder stopped at
eps = 100: two stages), solved in seconds. The biped experiments (a prerequisite found in a
sibling folder, the report) reuse the session's small-N steady gait and acceleration
(conftest.py): saved as an experiment's seed file, ``resume`` reads them back as the very
problems the runner poses, so nothing biped is solved here again. Physics at realistic N is
test_tasks_biped.py's job.
"""

from __future__ import annotations

import json
import os
import shutil
from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from helpers import FINAL_EPS, N

from traj_gen.errors import InvalidRequest
from traj_gen.experiments.presets import Experiment, load_experiment
from traj_gen.experiments.records import find_solved
from traj_gen.experiments.runner import default_resolver, run_experiment
from traj_gen.planning.keys import request_key
from traj_gen.request import PlanRequest
from traj_gen.tasks import validate_request

PRESET_DIR = Path(__file__).resolve().parents[1] / "config" / "experiments"
PRESETS = sorted(PRESET_DIR.glob("biped_*.yaml"))
TINY = {"nodes": 12, "final_eps": 100.0}  # monopod: two ladder stages, seconds per seed
SMALL = {"nodes": N, "final_eps": FINAL_EPS}  # biped: the session solves' N and eps


def monopod_experiment(**changes: Any) -> Experiment:
    request = PlanRequest(robot="monopod", task="monopod-hop", target_speed=1.0,
                          max_seed_attempts=1, backend="casadi", **changes)
    return Experiment(name="monopod_hop", request=request, source="test_runner.py")


def run_resumed(exp: Experiment, out: Path, traj: Any, **kw: Any) -> dict[str, Any]:
    """``exp`` run into ``out`` with ``traj`` (a session solve) as its solved seed file."""
    seed = traj.request["seed_used"]
    out.mkdir(parents=True)
    traj.save(out / f"seed_{seed}.npz")
    return run_experiment(exp, out, seeds=[seed], workers=1, resume=True, **SMALL, **kw)


def test_every_thesis_experiment_has_a_preset():
    names = {p.stem for p in PRESETS}
    for v in ("05", "1", "2", "4"):
        assert {f"biped_steady_{v}ms", f"biped_accel_{v}ms", f"biped_decel_{v}ms",
                f"biped_turn_right45_{v}ms"} <= names
    for a in ("22p5", "30", "60", "90"):
        assert f"biped_turn_right{a}_2ms" in names
    for a in ("30", "45", "60", "90"):
        assert f"biped_turn_left{a}_2ms" in names


@pytest.mark.parametrize("path", PRESETS, ids=lambda p: p.stem)
def test_presets_load(path):
    exp = load_experiment(path)
    req = exp.request
    assert req.robot == "biped" and req.max_seed_attempts == 1
    assert req.nodes == (150 if req.target_speed == 4.0 else 100)
    assert req.extras["horizon"] == 1.0 and len(req.seeds) == 5
    assert exp.thesis.get("section")
    assert exp.source == f"config/experiments/{path.name}"  # not this checkout's path
    if req.task == "steady-state":
        validate_request(req)
        assert exp.prerequisites(req) == []
    elif "apex_from" in req.extras:  # a named gait's apex, a committed seed: nothing to resolve
        assert exp.prerequisites(req) == []
        assert (PRESET_DIR.parents[1] / req.extras["apex_from"]).is_file()
    else:
        (pre,) = exp.prerequisites(req)
        assert pre.task == "steady-state" and pre.target_speed == req.target_speed
        assert pre.nodes == req.nodes


def test_bad_preset_key_is_named(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("task: steady-state\nspeed: 2.0\n")
    with pytest.raises(InvalidRequest) as exc:
        load_experiment(bad)
    assert exc.value.field == "speed"


def test_request_key_ignores_search_fields_and_fills_defaults():
    exp = load_experiment(PRESET_DIR / "biped_steady_2ms.yaml")
    a = exp.request
    b = replace(a, seeds=[7], max_seed_attempts=3, backend="casadi",
                extras={"horizon": 1.0})  # swing_height 0.05 is the default
    assert request_key(a) == request_key(b)
    assert request_key(a) != request_key(replace(a, nodes=50))


def test_request_key_sees_the_apex_numbers_not_where_they_came_from():
    exp = load_experiment(PRESET_DIR / "biped_turn_right45_2ms.yaml")
    q = [0.0, 0.0, 0.4, 0.0, 1.9, 0.0, 1.2, 1.6, 1.4, 1.9]

    def turn(source: str, z: float = 0.4):
        apex = {"q": [*q[:2], z, *q[3:]], "dq": [2.0] + [0.0] * 9, "source": source}
        return replace(exp.request, extras={**exp.request.extras, "apex": apex})

    assert request_key(turn("a/seed_0.npz")) == request_key(turn("b/copy_of_seed_0.npz"))
    assert request_key(turn("a/seed_0.npz")) != request_key(turn("a/seed_0.npz", z=0.41))


# ----- the runner's mechanics, on monopod hops -------------------------------------------

@pytest.fixture(scope="module")
def monopod_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("experiments") / "monopod_hop"
    index = run_experiment(monopod_experiment(), out, seeds=[0, 1], workers=2, **TINY)
    return out, index


def test_runner_keeps_every_seed_and_marks_the_optimum(monopod_run):
    out, index = monopod_run
    on_disk = json.loads((out / "results.json").read_text())
    assert on_disk["optimum_file"] == index["optimum_file"]
    assert on_disk["workers"] == 2  # two seeds, two workers: the parallel (Dask) path
    assert on_disk["seed_count"] == 2 and [r["seed"] for r in on_disk["seeds"]] == [0, 1]
    assert on_disk["success_count"] >= 1
    ok = [r for r in on_disk["seeds"] if r["success"]]
    best = min(ok, key=lambda r: r["objective"])
    assert on_disk["optimum_seed"] == best["seed"] and best["optimum"]
    assert sum(r["optimum"] for r in on_disk["seeds"]) == 1
    for r in ok:
        assert (out / r["file"]).is_file()
        assert r["wall_time_s"] > 0 and r["stages"][-1]["eps"] == TINY["final_eps"]


def test_resume_reads_solved_seeds_back_and_solves_only_the_rest(monopod_run, tmp_path):
    out, first = monopod_run
    again = tmp_path / out.name
    shutil.copytree(out, again)
    index = run_experiment(monopod_experiment(), again, seeds=[0, 1, 2], workers=1,
                           resume=True, **TINY)
    by_seed = {r["seed"]: r for r in index["seeds"]}
    assert sorted(by_seed) == [0, 1, 2] and index["seed_count"] == 3
    for r in first["seeds"]:
        if r["success"]:  # read back from its file, not solved again
            assert by_seed[r["seed"]].get("resumed") and by_seed[r["seed"]]["file"] == r["file"]
            assert by_seed[r["seed"]]["objective"] == r["objective"]
    assert not by_seed[2].get("resumed") and by_seed[2]["stages"]  # solved, in this process
    assert sum(r["optimum"] for r in index["seeds"]) == 1


def test_a_resume_of_one_seed_keeps_the_others_in_the_index(monopod_run, tmp_path):
    # Running seed 1 alone must not drop seed 0's solved file, nor the failures the index
    # recorded (seed 7 the solver's own max_iter, seed 8 a time limit), from results.json.
    out, first = monopod_run
    again = tmp_path / out.name
    shutil.copytree(out, again)
    on_disk = json.loads((again / "results.json").read_text())
    failed = {"seed": 7, "success": False, "file": None, "message": "stage 1 ended 'max_iter'",
              "stages": [{"index": 1, "status": "max_iter"}]}
    timed_out = {"seed": 8, "success": False, "file": None, "message": "out of time",
                 "stages": [{"index": 0, "status": "time_limit"}]}
    on_disk["seeds"] += [failed, timed_out]
    (again / "results.json").write_text(json.dumps(on_disk))
    index = run_experiment(monopod_experiment(), again, seeds=[1], workers=1, resume=True,
                           **TINY)
    by_seed = {r["seed"]: r for r in index["seeds"]}
    assert sorted(by_seed) == sorted([r["seed"] for r in first["seeds"]] + [7, 8])
    for r in first["seeds"]:
        if r["success"]:
            assert by_seed[r["seed"]]["objective"] == r["objective"]
    assert by_seed[7]["message"] == failed["message"] and not by_seed[7]["success"]
    assert by_seed[8]["message"] == timed_out["message"]
    assert json.loads((again / "results.json").read_text())["seed_count"] == len(by_seed)
    best = min((r for r in first["seeds"] if r["success"]), key=lambda r: r["objective"])
    assert index["optimum_seed"] == best["seed"]


def test_failed_seeds_are_kept_and_none_is_the_optimum(tmp_path):
    # A time limit the ladder has passed before its first stage: every seed fails, quickly.
    out = tmp_path / "monopod_hop"
    index = run_experiment(monopod_experiment(time_limit=1e-3), out, seeds=[0, 1], workers=1,
                           **TINY)
    on_disk = json.loads((out / "results.json").read_text())
    assert [r["seed"] for r in on_disk["seeds"]] == [0, 1]  # failed seeds are not replaced
    assert on_disk["success_count"] == 0 and on_disk["optimum_seed"] is None
    for r in on_disk["seeds"]:
        assert not r["success"] and not r["optimum"] and r["file"] is None
        assert "no seed succeeded" in r["message"]
        assert [s["status"] for s in r["stages"]] == ["time_limit"]
    assert index["optimum_file"] is None


def test_resume_keeps_a_recorded_failure_and_retries_a_time_limit(tmp_path):
    # Real failures at a time limit (the ladder passed it before its first stage) are retried:
    # they depend on the limit and the machine. The same record marked as the solver's own
    # failure (max_iter) is kept as tried, unless retry_failed.
    out = tmp_path / "monopod_hop"
    exp = monopod_experiment(time_limit=1e-3)
    run_experiment(exp, out, seeds=[0], workers=1, **TINY)
    again = run_experiment(exp, out, seeds=[0], workers=1, resume=True, **TINY)
    (rec,) = again["seeds"]
    assert not rec["success"] and not rec.get("resumed")  # solved again
    on_disk = json.loads((out / "results.json").read_text())
    on_disk["seeds"][0]["stages"][-1]["status"] = "max_iter"
    on_disk["seeds"][0]["message"] = "stage 0 ended 'max_iter'"
    (out / "results.json").write_text(json.dumps(on_disk))
    kept = run_experiment(exp, out, seeds=[0, 1], workers=1, resume=True, **TINY)
    by_seed = {r["seed"]: r for r in kept["seeds"]}
    assert by_seed[0].get("resumed") and by_seed[0]["message"] == "stage 0 ended 'max_iter'"
    assert kept["seed_count"] == 2 and not by_seed[1].get("resumed")  # seed 1: solved now
    retried = run_experiment(exp, out, seeds=[0], workers=1, resume=True, retry_failed=True,
                             **TINY)
    assert not retried["seeds"][0].get("resumed")
    assert "no seed succeeded" in retried["seeds"][0]["message"]


def test_a_recorded_failure_of_another_problem_is_not_kept(tmp_path):
    out = tmp_path / "monopod_hop"
    exp = monopod_experiment(time_limit=1e-3)
    run_experiment(exp, out, seeds=[0], workers=1, **TINY)
    on_disk = json.loads((out / "results.json").read_text())
    on_disk["seeds"][0]["stages"][-1]["status"] = "max_iter"
    (out / "results.json").write_text(json.dumps(on_disk))
    other = run_experiment(exp, out, seeds=[0], workers=1, resume=True,
                           nodes=TINY["nodes"] + 2, final_eps=TINY["final_eps"])
    assert not other["seeds"][0].get("resumed")


# ----- biped experiments, from the session's solves ------------------------------------

@pytest.fixture(scope="module")
def steady_run(tmp_path_factory, steady):
    root = tmp_path_factory.mktemp("experiments")
    exp = load_experiment(PRESET_DIR / "biped_steady_2ms.yaml")
    index = run_resumed(exp, root / exp.name, steady)
    (rec,) = index["seeds"]
    assert rec.get("resumed"), "the session's gait is not biped_steady_2ms at this N"
    return root, exp, index


def test_prerequisite_found_in_sibling_folder_and_resolved_once(steady_run, accel):
    from traj_gen.trajectory import Trajectory

    root, _steady_exp, steady_index = steady_run
    exp = load_experiment(PRESET_DIR / "biped_accel_2ms.yaml")
    (pre,) = exp.prerequisites(replace(exp.request, **SMALL))
    found = find_solved(pre, [root])
    assert found is not None and found.name == steady_index["optimum_file"]

    asked = []

    def no_solving(request):  # the resolver must not plan: the sibling has the answer
        asked.append(request)
        path = find_solved(request, [root])
        assert path is not None, "prerequisite would have been re-solved"
        return default_resolver(search=[root])(request)

    index = run_resumed(exp, root / exp.name, accel, resolver=no_solving)
    assert [r.task for r in asked] == ["steady-state"]  # resolved once, before the seeds
    assert index["prerequisites"][0]["task"] == "steady-state"
    assert index["request"]["extras"]["apex"]["source"].startswith("steady-state:")
    # Resumed only if the seed file's problem is the runner's, i.e. the apex the runner
    # attached from the sibling is the one the session's accel was planned from.
    (rec,) = index["seeds"]
    assert rec.get("resumed"), "the request with the sibling's apex is not the session's accel"
    assert rec["success"] and rec["optimum"]
    traj = Trajectory.load(root / exp.name / index["optimum_file"])
    steady = Trajectory.load(found)
    assert traj.request["extras"]["apex"]["q"] == pytest.approx(list(steady.q[0]))


def test_report_writes_tables_and_figures(steady_run, tmp_path):
    from traj_gen.experiments.report import write_report

    root, exp, index = steady_run
    md = write_report([root / exp.name], tmp_path / "report.md", plots=True,
                      command="traj-gen report test")
    text = md.read_text()
    assert f"## {exp.name}" in text and "succeeded" in text
    assert "trajectory duration [ms]" in text and "wall [s]" in text
    assert "Thesis reference `steady_2.0`" in text
    assert index["success_count"] == 1
    assert (tmp_path / "report_figures" / exp.name / "speed.png").is_file()


def test_report_names_a_prerequisite_in_either_record_format():
    from traj_gen.experiments.report import _prerequisite_line

    runner = {"task": "steady-state", "request_key": "k1", "seed_used": 2,
              "resolve_time_s": 3.2, "solve_time_s": 700.0}
    assert _prerequisite_line(runner) == ("Prerequisite steady-state (apex state, problem k1): "
                                          "seed 2, resolved in 3 s (its solve took 700 s).")
    grid = {"task": "steady-state", "request_key": "k1", "found_at": "out/steady/seed_0.npz",
            "from_experiment": ""}
    assert _prerequisite_line(grid).endswith("read from `out/steady/seed_0.npz`.")
    assert "experiment `biped_steady_2ms`" in _prerequisite_line(
        {**grid, "found_at": "", "from_experiment": "biped_steady_2ms"})


def test_side_by_side_cells_flag_what_is_over_25_percent_off():
    from traj_gen.experiments.report import _side_cell

    assert _side_cell([100.0, 110.0], 100.0) == "105.00 +- 5.00 (100.00)"
    assert _side_cell([880.0], 390.2) == "**880.00 +- 0.00** (390.20)"
    assert _side_cell([], 390.2) == "- (390.20)" and _side_cell([1.0], None) == "1.00 +- 0.00"


def test_side_by_side_compares_with_the_ranges_of_the_text():
    from traj_gen.experiments.report import _compare

    # Table 6.2's slip share is a range in the text (97.75-100 %), the left turns'
    # undershoot too (36.23-39.76 deg): within means inside the range widened by 25 %.
    assert _compare([99.0], [97.75, 100.0]) == ("99.00 +- 0.00 (97.75 to 100.00)", True)
    assert _compare([28.0], [36.23, 39.76])[1] is True  # 28 >= 0.75 * 36.23
    assert _compare([20.0], [36.23, 39.76]) == ("**20.00 +- 0.00** (36.23 to 39.76)", False)
    assert _compare([1.0], None) == ("1.00 +- 0.00", None)
