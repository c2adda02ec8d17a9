"""The multi-seed runner, presets, prerequisite resolution and the report, on tiny problems.

The solves here are deliberately crude (N = 12, ladder stopped at eps = 100: two stages) so
the plumbing is tested in seconds; physics at realistic N is test_tasks_biped.py's job.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from traj_gen.errors import InvalidRequest
from traj_gen.runner import (
    default_resolver,
    find_solved,
    load_experiment,
    prerequisite_requests,
    request_key,
    run_experiment,
)

PRESETS = sorted((Path(__file__).resolve().parents[1] / "config" / "experiments")
                 .glob("biped_*.yaml"))
TINY = {"nodes": 24, "final_eps": 100.0}  # N = 12 took minutes per stage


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
    if req.task == "steady-state":
        req.validate()
        assert prerequisite_requests(exp, req) == []
    else:
        (pre,) = prerequisite_requests(exp, req)
        assert pre.task == "steady-state" and pre.target_speed == req.target_speed
        assert pre.nodes == req.nodes


def test_bad_preset_key_is_named(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("task: steady-state\nspeed: 2.0\n")
    with pytest.raises(InvalidRequest) as exc:
        load_experiment(bad)
    assert exc.value.field == "speed"


def test_request_key_ignores_search_fields_and_fills_defaults():
    exp = load_experiment(PRESETS[0].parent / "biped_steady_2ms.yaml")
    from dataclasses import replace

    a = exp.request
    b = replace(a, seeds=[7], max_seed_attempts=3, backend="casadi",
                extras={"horizon": 1.0})  # swing_height 0.05 is the default
    assert request_key(a) == request_key(b)
    assert request_key(a) != request_key(replace(a, nodes=50))


@pytest.fixture(scope="module")
def steady_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("experiments")
    exp = load_experiment(PRESETS[0].parent / "biped_steady_2ms.yaml")
    index = run_experiment(exp, root / exp.name, seeds=[0, 1], workers=2, **TINY)
    return root, exp, index


def test_runner_keeps_every_seed_and_marks_the_optimum(steady_run):
    root, exp, _index = steady_run
    on_disk = json.loads((root / exp.name / "results.json").read_text())
    assert on_disk["seed_count"] == 2 and [r["seed"] for r in on_disk["seeds"]] == [0, 1]
    assert on_disk["success_count"] >= 1
    ok = [r for r in on_disk["seeds"] if r["success"]]
    best = min(ok, key=lambda r: r["objective"])
    assert on_disk["optimum_seed"] == best["seed"] and best["optimum"]
    assert sum(r["optimum"] for r in on_disk["seeds"]) == 1
    for r in ok:
        assert (root / exp.name / r["file"]).is_file()
        assert r["wall_time_s"] > 0 and r["stages"][-1]["eps"] == TINY["final_eps"]


def test_prerequisite_found_in_sibling_folder_and_shared(steady_run):
    from dataclasses import replace

    root, _steady_exp, steady_index = steady_run
    exp = load_experiment(PRESETS[0].parent / "biped_accel_2ms.yaml")
    (pre,) = prerequisite_requests(exp, replace(exp.request, **TINY))
    found = find_solved(pre, [root])
    assert found is not None and found.name == steady_index["optimum_file"]

    def no_solving(request):  # the resolver must not plan: the sibling has the answer
        path = find_solved(request, [root])
        assert path is not None, "prerequisite would have been re-solved"
        return default_resolver(search=[root])(request)

    index = run_experiment(exp, root / exp.name, seeds=[0], workers=1, resolver=no_solving,
                           **TINY)
    assert index["prerequisites"][0]["task"] == "steady-state"
    assert index["request"]["extras"]["apex"]["source"].startswith("steady-state:")
    if index["success_count"]:
        from traj_gen.trajectory import Trajectory

        traj = Trajectory.load(root / exp.name / index["optimum_file"])
        assert traj.request["extras"]["apex"]["q"]  # the seed file carries its apex


def test_report_writes_tables_and_figures(steady_run, tmp_path):
    from traj_gen.report import write_report

    root, exp, index = steady_run
    md = write_report([root / exp.name], tmp_path / "report.md", plots=True,
                      command="traj-gen report test")
    text = md.read_text()
    assert f"## {exp.name}" in text and "succeeded" in text
    assert "trajectory duration [ms]" in text and "wall [s]" in text
    assert "Thesis reference `steady_2.0`" in text
    if index["success_count"]:
        assert (tmp_path / "report_figures" / exp.name / "speed.png").is_file()
