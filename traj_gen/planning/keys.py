"""What identifies a problem: ``request_key``, the key results folders and the library index
solved trajectories by, beside the request's own ``trajectory_id`` (io/library.py)."""

from __future__ import annotations

from dataclasses import asdict
from dataclasses import fields as dataclass_fields
from typing import Any

from traj_gen.io.library import trajectory_id
from traj_gen.request import PlanRequest
from traj_gen.tasks import get_task

# Fields that say how to search for a solution, not which problem is solved.
SEARCH_FIELDS = ("seeds", "max_seed_attempts", "time_limit", "backend")


def request_key(request: PlanRequest) -> str:
    """Identity of the *problem* a request poses: the fields that shape the NLP plus the
    task's validated parameters (defaults filled in), not the search fields (seeds...).

    Options added after results were keyed enter only when set, so the keys of every earlier
    problem (and the resume and apex links built on them) stay what they were: a task
    parameter marked ``metadata={"key": "when_set"}`` at its default, and the robot's
    ``hip_limit`` at "body", are left out.
    """
    params = get_task(request.task).params(request)
    data = {k: v for k, v in request.to_dict().items()
            if k not in (*SEARCH_FIELDS, "extras")}
    data["task_params"] = keyed_params(params)
    hip_limit = robot_hip_limit(request.robot)
    if hip_limit != "body":
        data["hip_limit"] = hip_limit
    return trajectory_id(data)


def keyed_params(params: Any) -> dict[str, Any]:
    """asdict(params) without the ``when_set`` fields that are at their default and the
    ``never`` fields (provenance, not problem)."""
    values = asdict(params)
    for f in dataclass_fields(params):
        rule = f.metadata.get("key")
        if rule == "never" or (rule == "when_set" and values[f.name] == f.default):
            del values[f.name]
    return values


def robot_hip_limit(robot: str) -> str:
    """The (3.40) hip reference of a robot's yaml (a parse, no derivation)."""
    from traj_gen.model.description import load_description
    from traj_gen.model.robot import resolve_robot_file

    return load_description(resolve_robot_file(robot)).hip_limit
