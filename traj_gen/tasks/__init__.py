"""Tasks: boundary conditions and task constraints added to a Problem, registered by name.

A task is an object with
    name: str                    the registry key (also the CLI's task argument)
    robot: str                   the robot it is written for
    params(request) -> P         a validated parameter dataclass (InvalidRequest on a bad field)
    horizon(params) -> float     T (s), the estimated duration of (3.32)
    apply(problem, params)       add bounds/constraints through Problem's accessors
    check(traj, params, body_weight, eps) -> dict   task-level verification
                                 {name: (violation, tol)}
Adding a task means adding a module and one registry line; the solver loop is untouched.
"""

from __future__ import annotations

from typing import Any, Protocol

from traj_gen.errors import InvalidRequest
from traj_gen.request import PlanRequest
from traj_gen.tasks.acceleration import Acceleration
from traj_gen.tasks.deceleration import Deceleration
from traj_gen.tasks.monopod_hop import MonopodHop
from traj_gen.tasks.steady_state import SteadyState
from traj_gen.tasks.turn import Turn


class Task(Protocol):
    name: str
    robot: str

    def params(self, request: Any) -> Any: ...

    def horizon(self, params: Any) -> float: ...

    def apply(self, problem: Any, params: Any) -> None: ...

    def check(self, traj: Any, params: Any, body_weight: float,
              eps: float) -> dict[str, tuple[float, float]]: ...


TASKS: dict[str, Task] = {t.name: t for t in (MonopodHop(), SteadyState(), Acceleration(),
                                                 Deceleration(), Turn())}


def validate_request(request: PlanRequest) -> PlanRequest:
    """``request`` checked whole: its own fields, then its task's name and parameters (each
    InvalidRequest names the bad field and what is allowed)."""
    request.validate()
    get_task(request.task).params(request)
    return request


def get_task(name: str) -> Task:
    try:
        return TASKS[name]
    except KeyError:
        raise InvalidRequest("task", f"unknown task '{name}'; allowed: {sorted(TASKS)}") from None


__all__ = ["TASKS", "Task", "get_task", "validate_request"]
