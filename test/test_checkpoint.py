"""Stage checkpoints (optimize/checkpoint.py): a ladder stopped after a stage goes on from
its saved point and takes the uninterrupted run's path; a checkpoint of another problem or
other settings is not used."""

from __future__ import annotations

import os
from dataclasses import replace

import numpy as np
import pytest

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from traj_gen.errors import Cancelled
from traj_gen.optimize.checkpoint import (
    checkpoint_key,
    read_meta,
    usable_checkpoint,
)
from traj_gen.planning.planner import PlannerSettings, plan, settings_record
from traj_gen.request import PlanRequest

N = 14
# Stages: J_initialize at 1000, J_time at 100 and 10, J_torque at 1. Stopped after the
# second, the resumed run starts with the multipliers saved (config/solver.yaml,
# warm_multipliers) and its torque stage's time cap comes from the saved run's T_max.
FINAL_EPS = 1.0
STOP_AFTER = 2


def _request(**kw) -> PlanRequest:
    fields = dict(friction="cone", mu=0.2, nodes=N, seeds=[0], max_seed_attempts=1,
                  final_eps=FINAL_EPS, backend="casadi", target_speed=1.0)
    return PlanRequest(**{**fields, **kw})


@pytest.fixture(scope="module")
def robot():
    from traj_gen.model import load_robot

    return load_robot("monopod")


@pytest.fixture(scope="module")
def stopped_then_resumed(robot, tmp_path_factory):
    """(the checkpoint file, its metadata after the stop, the stages the second run
    solved, the resumed trajectory)."""
    path = tmp_path_factory.mktemp("ckpt") / "seed_0.checkpoint.npz"
    done = []
    with pytest.raises(Cancelled):
        plan(_request(), progress=done.append, should_stop=lambda: len(done) >= STOP_AFTER,
             robot=robot, checkpoint=path)
    meta = read_meta(path)
    again = []
    traj = plan(_request(), progress=again.append, robot=robot, checkpoint=path)
    return path, meta, again, traj


def test_a_stopped_ladder_goes_on_from_its_last_solved_stage(stopped_then_resumed):
    _path, meta, again, traj = stopped_then_resumed
    assert [s["index"] for s in meta["stages"]] == list(range(STOP_AFTER))
    assert all(s["success"] for s in meta["stages"])
    assert {"lam_x", "lam_g"} <= set(meta["warm"]) and meta["t_max"] > 0
    assert traj.request["checkpoint"]["resumed_after_stage"] == STOP_AFTER - 1
    assert traj.request["checkpoint"]["ignored"] is None
    assert again and again[0].index == STOP_AFTER  # nothing before it was solved again
    assert [s.index for s in traj.stages] == list(range(len(traj.stages)))
    assert traj.stages[-1].eps == pytest.approx(FINAL_EPS)
    assert traj.verification["passed"], traj.verification["failed"]
    # one slack snapshot per stage, the saved ones included
    assert traj.extras["stage_history__foot_height"].shape[1] == len(traj.stages)


def test_the_resumed_ladder_takes_the_uninterrupted_path(stopped_then_resumed, robot):
    _path, _meta, _again, traj = stopped_then_resumed
    whole = plan(_request(), robot=robot)
    assert [(s.index, s.status, s.iterations) for s in traj.stages] == \
        [(s.index, s.status, s.iterations) for s in whole.stages]
    for a, b in zip(traj.stages, whole.stages, strict=True):
        assert a.objective == pytest.approx(b.objective, rel=1e-9, abs=1e-12)
    np.testing.assert_allclose(traj.q, whole.q, rtol=0, atol=1e-9)
    np.testing.assert_allclose(traj.grf, whole.grf, rtol=0, atol=1e-7)


def test_a_checkpoint_of_another_problem_or_settings_is_not_used(stopped_then_resumed):
    path, _meta, _again, traj = stopped_then_resumed
    planner = PlannerSettings.load(robot="monopod", task="monopod-hop")
    settings = settings_record(replace(planner.ladder, final_eps=FINAL_EPS), planner)
    n = traj.problem_size["variables"]
    key = checkpoint_key(_request(), 0, settings)
    assert read_meta(path)["key"] == key  # the planner keys it so
    assert checkpoint_key(replace(_request(), seeds=[0, 1, 2], max_seed_attempts=3), 0,
                          settings) == key  # the search fields are not the problem
    for other in (checkpoint_key(_request(mu=0.3), 0, settings),
                  checkpoint_key(_request(), 1, settings),
                  checkpoint_key(_request(), 0, {**settings, "seeding": "line"})):
        assert other != key
        assert usable_checkpoint(path, other, n) == (None, "another problem or other "
                                                           "solver settings")
    assert usable_checkpoint(path, checkpoint_key(_request(), 1, settings), n, seed=1) == \
        (None, "it is seed 0's, not seed 1's")
    ckpt, why = usable_checkpoint(path, key, n + 1)
    assert ckpt is None and "variables" in why
    assert usable_checkpoint(path.with_name("none.npz"), key, n) == (None, "none saved")


def test_a_seed_saved_after_its_final_stage_is_only_extracted_then_its_checkpoint_removed(
        stopped_then_resumed, tmp_path):
    """The resumed run's checkpoint holds its final stage (a kill between the last stage and
    the seed file): the runner's seed step extracts and verifies it without a solve, saves
    the seed file and removes the checkpoint."""
    import shutil

    from traj_gen.experiments.records import checkpoint_path
    from traj_gen.experiments.seeds import solve_seed
    from traj_gen.trajectory import Trajectory

    path, _meta, _again, traj = stopped_then_resumed
    out_file = tmp_path / "seed_0.npz"
    shutil.copy(path, checkpoint_path(out_file))
    assert checkpoint_path(out_file).name == "seed_0.checkpoint"  # not a seed_*.npz
    record = solve_seed(_request().to_dict(), str(out_file))
    assert record["success"] and record["file"] == "seed_0.npz"
    # its time is the planner's on the seed across both runs, not the extraction's
    assert record["resumed_after_stage"] == traj.stages[-1].index
    assert record["wall_time_s"] == pytest.approx(traj.request["elapsed_s"], abs=5.0)
    assert record["wall_time_s"] >= sum(s.wall_time for s in traj.stages)
    assert not checkpoint_path(out_file).exists()
    saved = Trajectory.load(out_file)
    assert saved.request["checkpoint"]["resumed_after_stage"] == traj.stages[-1].index
    assert [s.iterations for s in saved.stages] == [s.iterations for s in traj.stages]
    assert saved.verification["passed"]
    np.testing.assert_allclose(saved.q, traj.q, rtol=0, atol=0)


@pytest.mark.parametrize("status, kept", [("max_iter", False), ("time_limit", True)])
def test_a_failed_seed_keeps_its_checkpoint_only_when_a_time_limit_stopped_it(
        tmp_path, status, kept):
    """A failure a resume keeps as tried would take the same path again from its checkpoint;
    a time limit's would go on."""
    from traj_gen.experiments.records import checkpoint_path, keep_result, kept_on_resume

    out_file = tmp_path / "seed_3.npz"
    checkpoint_path(out_file).write_bytes(b"saved stages")
    record = {"seed": 3, "success": False, "file": None,
              "stages": [{"index": 0, "status": "solved"}, {"index": 1, "status": status}]}
    keep_result(record, None, out_file)
    assert checkpoint_path(out_file).exists() == kept
    assert kept_on_resume(record) != kept and record["file"] is None
    assert not out_file.exists()
