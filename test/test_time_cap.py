"""The time cap (3.39) and its reference T_max: the previous stage's duration (the thesis's
words, the default), or the last minimum-time stage's, held over the torque stages
(``ladder.time_cap_from: time_stage``)."""

from __future__ import annotations

import os

import pytest

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from traj_gen.analysis.time_cap import stage_durations
from traj_gen.optimize.checkpoint import read_meta
from traj_gen.optimize.ladder import LadderConfig
from traj_gen.planning.planner import PlannerSettings, plan
from traj_gen.request import PlanRequest

# Stages: J_initialize at 1000, J_time at 100 and 10, J_torque at 1 and 0.1.
REQUEST = PlanRequest(friction="cone", mu=0.2, nodes=10, seeds=[0], max_seed_attempts=1,
                      final_eps=0.1, backend="casadi", target_speed=1.0)
LAST_TIME_STAGE = 2


@pytest.fixture(scope="module")
def robot():
    from traj_gen.model import load_robot

    return load_robot("monopod")


@pytest.fixture(scope="module")
def ladders(robot, tmp_path_factory):
    """Per reference: (each stage's duration [s], the T_max its checkpoint kept, verified?)."""
    out = {}
    for cap_from in ("previous", "time_stage"):
        settings = PlannerSettings.load({"ladder": {"time_cap_from": cap_from}},
                                        robot="monopod", task=REQUEST.task)
        path = tmp_path_factory.mktemp(cap_from) / "seed_0.checkpoint.npz"
        traj = plan(REQUEST, robot=robot, settings=settings, checkpoint=path)
        durations = stage_durations(traj)
        out[cap_from] = (durations, read_meta(path)["t_max"], traj.verification["passed"])
    return out


def test_the_literal_cap_follows_the_previous_stage(ladders):
    durations, t_max, verified = ladders["previous"]
    assert verified
    assert t_max == pytest.approx(durations[-1], rel=1e-9)
    for k in range(LAST_TIME_STAGE + 1, len(durations)):
        assert durations[k] <= 2.0 * durations[k - 1] + 1e-9


def test_the_held_cap_stays_at_the_last_minimum_time_stage(ladders):
    durations, t_max, verified = ladders["time_stage"]
    assert verified
    assert t_max == pytest.approx(durations[LAST_TIME_STAGE], rel=1e-9)
    assert durations[-1] != pytest.approx(durations[LAST_TIME_STAGE], rel=1e-6)
    for k in range(LAST_TIME_STAGE + 1, len(durations)):
        assert durations[k] <= 2.0 * durations[LAST_TIME_STAGE] + 1e-9


def test_an_unknown_cap_reference_names_the_setting_and_its_choices():
    with pytest.raises(ValueError, match=r"time_cap_from: allowed \['previous', 'time_stage'\]"):
        LadderConfig.from_dict({"time_cap_from": "first"})
