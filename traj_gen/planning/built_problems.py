"""Built problems kept by the process that solved them, for its next request of the same layout.

Building a plan's problem (the Pyomo model with its task, the model index, the backend's
converted NLP and its first solver) takes about 1 s for the monopod at N = 50 and 3-4 s for
the biped at N = 100, before the first iteration. A solver process of the planner serves
request after request (planning/solver_process.py), and the requests users send most are
the same robot and task with a parameter changed. So the last built problems of a process
are kept here and used again by a request that poses the same NLP: the same request but for
its seeds, time limit and final eps, its friction coefficient, which is a mutable Param of
the model (problem.Problem.set_mu), and what its task poses again on a built problem (the
task's ``value_fields`` and ``set_values``: a turn's angle, a steady gait's speed).

A kept problem is handed out as it was right after its build: every variable value and
every mutable Param are put back first (a solve changes nothing else: bounds, fixed
variables and the active components are the build's alone). The same request then takes
the same iterations from a kept problem as from a new one (test/test_built_problems.py).
Each thread keeps its own.
"""

from __future__ import annotations

import json
import threading
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import pyomo.environ as pe

from traj_gen.errors import InvalidRequest
from traj_gen.optimize.backends.base import Backend, ModelIndex
from traj_gen.optimize.problem import Problem, ProblemSpec
from traj_gen.request import PlanRequest
from traj_gen.tasks import get_task

# What a solve reads but the NLP's structure and bounds do not depend on.
SOLVE_ONLY_FIELDS = ("seeds", "max_seed_attempts", "time_limit", "final_eps", "mu")
KEEP = 2  # problems kept per thread: a plan's own and its coarse mesh's


@dataclass
class Built:
    """A problem ready to solve: ``index`` and ``backend`` prepared from ``problem.m``."""

    problem: Problem
    task: Any
    params: Any
    backend: Backend
    index: ModelIndex
    pristine: _Values


class _Values:
    """Every variable value and mutable Param of a model, to put back later."""

    def __init__(self, model: pe.ConcreteModel) -> None:
        self.variables = list(model.component_data_objects(pe.Var, descend_into=True))
        self.values = [v.value for v in self.variables]
        self.params = [p for p in model.component_data_objects(pe.Param, descend_into=True)
                       if p.is_parameter_type() and not p.is_constant()]
        self.param_values = [p.value for p in self.params]

    def restore(self) -> None:
        for v, value in zip(self.variables, self.values, strict=True):
            v.set_value(value, skip_validation=True)
        for p, value in zip(self.params, self.param_values, strict=True):
            p.set_value(value)


# Per thread: two plans of one layout at once (threads of one node) never share a model.
_local = threading.local()


def _kept() -> OrderedDict[tuple[str, int | None], Built]:
    kept = getattr(_local, "kept", None)
    if kept is None:
        kept = _local.kept = OrderedDict()
    return kept


def layout_key(request: PlanRequest) -> str:
    """What decides a request's NLP, as one string: every field but those a solve reads
    and those its task poses again on a built problem (the task's ``value_fields``)."""
    values = getattr(_task_or_none(request.task), "value_fields", ())
    data = {k: v for k, v in request.to_dict().items()
            if k not in SOLVE_ONLY_FIELDS and k not in values}
    return json.dumps(data, sort_keys=True, default=repr)


def _task_or_none(name: str) -> Any:
    try:
        return get_task(name)
    except InvalidRequest:  # an unknown task fails where the request is validated
        return None


def build_problem(request: PlanRequest, robot: Any | None = None
                  ) -> tuple[Problem, Any, Any]:
    """(problem with the task applied, task, task params) for a validated request, built
    anew (``robot``: the loaded robot, or None to load it)."""
    from traj_gen.model import load_robot

    robot = robot if robot is not None else load_robot(request.robot)
    task = get_task(request.task)
    params = task.params(request)
    spec = ProblemSpec(nodes=request.nodes, horizon=task.horizon(params),
                       friction=request.friction, mu=request.mu)
    problem = Problem(robot, spec)
    task.apply(problem, params)
    return problem, task, params


def build(request: PlanRequest, robot: Any, backend: Backend,
          lap: Callable[[str], None] = lambda _name: None) -> Built:
    """The problem of ``request`` built anew and ``backend`` prepared for it (not kept).
    ``lap(name)`` is called after each phase ("build_problem_s", "model_index_s",
    "prepare_s")."""
    problem, task, params = build_problem(request, robot)
    lap("build_problem_s")
    index = ModelIndex.build(problem.m)  # once: the backend and the size tally share it
    lap("model_index_s")
    backend.prepare(problem.m, index)
    lap("prepare_s")
    return Built(problem, task, params, backend, index, _Values(problem.m))


def built_problem(request: PlanRequest, robot: Any, new_backend: Callable[[], Backend],
                  lap: Callable[[str], None] = lambda _name: None) -> tuple[Built, bool]:
    """(the problem of ``request`` ready to solve, whether it was kept from an earlier
    request). ``robot``: the loaded robot, or None to load it (a kept problem is only
    used for the same robot object, or for one this function loaded). ``lap`` as for
    build, or "kept_problem_s" once for a kept one."""
    key = (layout_key(request), None if robot is None else id(robot))
    kept = _kept().get(key)
    if kept is not None:
        params = kept.task.params(request)
        if kept.task.horizon(params) == kept.problem.spec.horizon:
            _kept().move_to_end(key)
            kept.pristine.restore()
            kept.problem.set_mu(request.mu)
            if getattr(kept.task, "value_fields", ()):
                kept.task.set_values(kept.problem, params)
            lap("kept_problem_s")
            return replace(kept, params=params), True
    built = build(request, robot, new_backend(), lap)
    _kept()[key] = built
    while len(_kept()) > KEEP:
        _kept().popitem(last=False)
    return built, False


def forget_all() -> None:
    """Drop every problem this thread kept (their memory goes with them)."""
    _kept().clear()
