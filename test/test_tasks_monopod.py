"""The monopod-hop task parameters, the task registry and PlanRequest validation."""

from __future__ import annotations

import pytest

from traj_gen.errors import InvalidRequest
from traj_gen.request import PlanRequest
from traj_gen.tasks import TASKS, get_task, validate_request
from traj_gen.tasks.monopod_hop import MonopodHopParams


def test_registry():
    assert "monopod-hop" in TASKS
    assert get_task("monopod-hop").robot == "monopod"
    with pytest.raises(InvalidRequest) as exc:
        get_task("moonwalk")
    assert exc.value.field == "task"


def test_contact_window_of_the_thesis():
    assert MonopodHopParams().window(50) == (20, 30)


@pytest.mark.parametrize("changes, field", [
    ({"friction": "ice"}, "friction"),
    ({"mu": -1.0}, "mu"),
    ({"nodes": 2}, "nodes"),
    ({"seeds": []}, "seeds"),
    ({"final_eps": 0.0}, "final_eps"),
    ({"time_limit": -1.0}, "time_limit"),
    ({"target_speed": 50.0}, "target_speed"),
    ({"turn_angle": 30.0}, "turn_angle"),
    ({"task": "nope"}, "task"),
    ({"max_seed_attempts": 0}, "max_seed_attempts"),
    ({"extras": {"heading_deg": 120.0}}, "heading_deg"),
    ({"extras": {"flight_time": -0.1}}, "flight_time"),
    ({"extras": {"wings": 2}}, "extras.wings"),
])
def test_request_validation_names_the_field(changes, field):
    req = PlanRequest(**changes)
    with pytest.raises(InvalidRequest) as exc:
        validate_request(req)
    assert exc.value.field == field
    assert "allowed" in str(exc.value)


def test_valid_request_and_round_trip():
    req = validate_request(PlanRequest(extras={"flight_time": 0.1}))
    assert PlanRequest.from_dict(req.to_dict()) == req
    params = get_task("monopod-hop").params(req)
    assert params.flight_time == 0.1 and params.speed == 1.0  # target_speed None: default


def test_task_adds_its_constraints():
    from traj_gen.model import load_robot
    from traj_gen.planning.built_problems import build_problem

    problem, _task, _params = build_problem(PlanRequest(nodes=10, target_speed=1.0),
                                          load_robot("monopod"))
    names = {c.local_name for c in problem.m.task.component_objects()}
    assert {"apex_accel", "periodic", "contact_window", "flight_time_1",
            "flight_time_2"} <= names
    assert problem.start_rate("x").fixed and problem.start_rate("x").value == pytest.approx(
        2 ** -0.5)
