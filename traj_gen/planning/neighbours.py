"""Neighbour starts: the solved problem a request starts from (config/neighbours.yaml).

A request is described by what decides its solution (``describe``): its robot, task and
friction model, which must be equal; and its numbers (mu, N, final eps and the task's
validated parameters: speed, turn angle, horizon...), each compared on its scale. The
library's index holds every recorded trajectory's description, so the nearest solved
neighbour is found without opening a file. ``nearest`` returns it with its distance;
``across`` the nearest one on the request's other side (the request lies between the two:
a start from each, side by side, keeps the lower J); and ``steps_towards`` the requests
between a neighbour and a farther request (each solved and recorded on the way, so the
library grows along the path).

Where the robot is its own mirror image (model/mirror.py) and the task names the parameters
that the mirror negates (``mirror_odd``: a turn's angle), each recorded solution is also a
neighbour as its mirror image, with those parameters negated, at its distance plus
``rule.mirror``: the mirror satisfies the request's dynamics, contact and friction but not
its start and end states, which are the mirror of the apex's.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from traj_gen.io.library import Library, is_id
from traj_gen.model.description import load_description
from traj_gen.model.mirror import MirrorMap
from traj_gen.model.robot import resolve_robot_file
from traj_gen.optimize.settings import load_yaml
from traj_gen.planning.keys import keyed_params
from traj_gen.planning.seed_processes import KEEPS
from traj_gen.request import PlanRequest
from traj_gen.tasks import get_task
from traj_gen.trajectory import Trajectory

SEEDINGS = ("auto", "random", "neighbour")
_EQUAL = ("robot", "task", "friction")
# Task parameters set by request fields rather than by extras (for the steps' requests).
_REQUEST_FIELD = {"speed": "target_speed", "turn_deg": "turn_angle", "mu": "mu",
                  "nodes": "nodes", "final_eps": "final_eps"}


@dataclass(frozen=True)
class NeighbourRule:
    """config/neighbours.yaml: which solved problems are neighbours and how one is used."""

    max_distance: float = 1.0
    reach: float = 4.0
    scales: dict[str, float] = field(default_factory=dict)
    enter_eps: float = 1e-4
    # Hand the neighbour's multipliers on with its solver point (config/neighbours.yaml)?
    multipliers: bool = False
    # Also start from the nearest neighbour on the request's other side within this
    # distance, side by side with the nearest (0: the nearest only).
    other_side: float = 2.0
    # Of the starts side by side: the first answer ("first") or the lowest J ("lowest").
    keep: str = "first"
    # The distance a mirrored solution adds to its parameters' (0: no mirrored neighbours).
    mirror: float = 0.0

    @classmethod
    def load(cls, overrides: dict[str, Any] | None = None) -> NeighbourRule:
        data = {**load_yaml("neighbours.yaml"), **(overrides or {})}
        unknown = sorted(set(data) - set(cls.__dataclass_fields__))
        if unknown:
            raise ValueError(f"neighbours: unknown settings {unknown}; allowed "
                             f"{sorted(cls.__dataclass_fields__)}")
        rule = cls(max_distance=float(data.get("max_distance", 1.0)),
                   reach=float(data.get("reach", 4.0)),
                   scales={str(k): float(v) for k, v in (data.get("scales") or {}).items()},
                   enter_eps=float(data.get("enter_eps", 1e-4)),
                   multipliers=bool(data.get("multipliers", False)),
                   other_side=float(data.get("other_side", 2.0)),
                   keep=str(data.get("keep", "first")),
                   mirror=float(data.get("mirror", 0.0)))
        if not 0 < rule.max_distance <= rule.reach:
            raise ValueError(f"neighbours.max_distance: allowed (0, reach = {rule.reach}], "
                             f"got {rule.max_distance}")
        if not any(s > 0 for s in rule.scales.values()):
            raise ValueError("neighbours.scales: no scale above 0, so no solution could be a "
                             "neighbour (every number would have to be equal); give each "
                             "number that may differ its scale, e.g. mu: 0.5")
        if any(s < 0 for s in rule.scales.values()):
            raise ValueError("neighbours.scales: allowed >= 0 (0: must be equal)")
        if not rule.enter_eps > 0:
            raise ValueError(f"neighbours.enter_eps: allowed > 0, got {rule.enter_eps}")
        if rule.keep not in KEEPS:
            raise ValueError(f"neighbours.keep: allowed {list(KEEPS)}, got {rule.keep!r}")
        if not 0 <= rule.mirror <= rule.reach:
            raise ValueError(f"neighbours.mirror: allowed [0, reach = {rule.reach}] (0: "
                             f"off), got {rule.mirror}")
        if not 0 <= rule.other_side <= rule.reach:
            raise ValueError(f"neighbours.other_side: allowed [0, reach = {rule.reach}], "
                             f"got {rule.other_side}")
        return rule


def describe(request: PlanRequest) -> dict[str, Any]:
    """What decides the request's solution, as plain values: the equal-only fields, and
    ``numbers`` and ``kinds`` (the task's other parameters: text, yes/no, unset)."""
    params = keyed_params(get_task(request.task).params(request))
    numbers: dict[str, float] = {"mu": float(request.mu), "nodes": float(request.nodes),
                                 "final_eps": float(request.final_eps)}
    kinds: dict[str, Any] = {}
    for name, value in params.items():
        if isinstance(value, bool) or value is None or isinstance(value, str):
            kinds[name] = value
        elif isinstance(value, (int, float)):
            numbers[name] = float(value)
        # sequences (the apex state) follow from the other parameters: not compared
    return {**{k: getattr(request, k) for k in _EQUAL}, "numbers": numbers, "kinds": kinds}


def distance(a: dict[str, Any], b: dict[str, Any], rule: NeighbourRule) -> float | None:
    """The distance between two descriptions, or None when they are no neighbours."""
    offsets = _offsets(a, b, rule)
    return None if offsets is None else math.sqrt(sum(o * o for o in offsets.values()))


def _offsets(a: dict[str, Any], b: dict[str, Any], rule: NeighbourRule
             ) -> dict[str, float] | None:
    """(b - a) / scale for every number that differs, or None when they are no neighbours."""
    if any(a.get(k) != b.get(k) for k in _EQUAL) or a.get("kinds") != b.get("kinds"):
        return None
    na, nb = a.get("numbers") or {}, b.get("numbers") or {}
    if set(na) != set(nb):
        return None
    offsets: dict[str, float] = {}
    for name, va in na.items():
        diff = nb[name] - va
        if abs(diff) <= 1e-9 * max(1.0, abs(va)):
            continue
        scale = rule.scales.get(name, 0.0)
        if scale <= 0:
            return None
        offsets[name] = diff / scale
    return offsets


@dataclass(frozen=True)
class Neighbour:
    trajectory_id: str
    path: Path
    distance: float  # in the parameters (what steps_towards steps through)
    description: dict[str, Any]  # the mirror's, for a mirrored neighbour
    mirrored: bool = False  # start from the solution's mirror image (module docstring)
    penalty: float = 0.0  # what choosing it adds to its distance: rule.mirror for a mirror

    @property
    def rank(self) -> float:
        """The distance neighbours are chosen by."""
        return self.distance + self.penalty


def mirror_of(request: PlanRequest) -> tuple[MirrorMap, tuple[str, ...]] | None:
    """The request's robot's mirror map and its task's mirror-odd parameters, or None when
    there is no mirror (an asymmetric robot, a task that declares none)."""
    odd = tuple(getattr(get_task(request.task), "mirror_odd", ()))
    if not odd:
        return None
    mirror = MirrorMap.of(load_description(resolve_robot_file(request.robot)))
    return None if mirror is None else (mirror, odd)


def mirrored_trajectory(request: PlanRequest, traj: Trajectory) -> Trajectory:
    """``traj``, a solution of the mirror image of ``request``'s problem, mirrored."""
    mirror = mirror_of(request)
    if mirror is None:
        raise ValueError(f"a {request.robot} {request.task} has no mirror image")
    return mirror[0].trajectory(traj, tuple(_REQUEST_FIELD.get(k, k) for k in mirror[1]))


def mirrored_description(desc: dict[str, Any], odd: tuple[str, ...]) -> dict[str, Any]:
    """``desc`` of a solution as its mirror image's: the ``odd`` numbers negated."""
    numbers = {k: -v if k in odd else v for k, v in (desc.get("numbers") or {}).items()}
    return {**desc, "numbers": numbers}


def nearest(library: Library, request: PlanRequest, rule: NeighbourRule,
            exclude: tuple[str, ...] = ()) -> Neighbour | None:
    """The nearest recorded solution within ``rule.reach`` (of equals, the lower final
    objective), or None. Entries recorded without a description are not considered."""
    return _nearest_of(library, request, rule.reach, rule, exclude)


def across(library: Library, request: PlanRequest, rule: NeighbourRule,
           neighbour: Neighbour) -> Neighbour | None:
    """The nearest recorded solution within ``rule.other_side`` that lies on the other side
    of ``request`` from ``neighbour`` (the request between the two), or None.

    A continuation that shrinks a motion (a 60 deg turn from a 90 deg one) found lower J
    than one that stretches it (from a 45 deg one) in 5 of the 7 biped turns where both
    answered (docs/benchmarks.md, "Two starts side by side"), so a request between two
    solutions starts from both."""
    if rule.other_side <= 0:
        return None
    own = describe(request)
    towards = _offsets(own, neighbour.description, rule) or {}
    if not towards:
        return None

    def opposite(desc: dict[str, Any]) -> bool:
        there = _offsets(own, desc, rule) or {}
        return sum(v * there.get(k, 0.0) for k, v in towards.items()) < 0

    # A mirror image is taken only as the nearest: where the request had a solution on its
    # own side within 1.0, the mirror ended above it in 6 of 6 Table 6.1 turns (2026-12-25).
    return _nearest_of(library, request, rule.other_side, rule,
                       (neighbour.trajectory_id,), opposite, mirrors=False)


def _nearest_of(library: Library, request: PlanRequest, reach: float, rule: NeighbourRule,
                exclude: tuple[str, ...] = (),
                accept: Callable[[dict[str, Any]], bool] | None = None,
                mirrors: bool = True) -> Neighbour | None:
    own = describe(request)
    mirror = mirror_of(request) if mirrors and rule.mirror > 0 else None
    best: tuple[float, float, bool, str] | None = None
    found: Neighbour | None = None
    for tid, entry in library.index().items():
        if tid in exclude or not is_id(tid) or not isinstance(entry, dict):
            continue
        desc = entry.get("problem")
        path = library.folder / str(entry.get("file", ""))
        if not isinstance(desc, dict) or not path.is_file():
            continue
        objective = entry.get("objective")
        J = objective if isinstance(objective, (int, float)) else math.inf
        views = [(desc, False)]
        if mirror is not None:
            views.append((mirrored_description(desc, mirror[1]), True))
        for view, mirrored in views:
            d = distance(own, view, rule)
            if d is None or (accept is not None and not accept(view)):
                continue
            neighbour = Neighbour(tid, path, d, view, mirrored,
                                  rule.mirror if mirrored else 0.0)
            key = (neighbour.rank, J, mirrored, tid)
            if neighbour.rank <= reach and (best is None or key < best):
                best, found = key, neighbour
    return found


def steps_towards(request: PlanRequest, neighbour: Neighbour,
                  rule: NeighbourRule) -> list[PlanRequest]:
    """The requests between ``neighbour`` and ``request``, each within ``max_distance`` of the
    one before (the last is ``request`` itself); [request] when it is in range. Only numbers
    a request field or an extra sets can be stepped; [] when another one differs."""
    count = max(1, math.ceil(neighbour.distance / rule.max_distance - 1e-9))
    if count == 1:
        return [request]
    own = describe(request)["numbers"]
    theirs = neighbour.description["numbers"]
    differing = {k: (theirs[k], v) for k, v in own.items() if abs(v - theirs[k]) > 1e-12}
    fields = set(PlanRequest.__dataclass_fields__)
    if any(_REQUEST_FIELD.get(k, k) not in fields and k not in request.extras
           for k in differing):
        return []
    steps = []
    for i in range(1, count):
        frac = i / count
        changes: dict[str, Any] = {}
        extras = dict(request.extras)
        for name, (start, end) in differing.items():
            value = start + frac * (end - start)
            target = _REQUEST_FIELD.get(name, name)
            if name == "nodes":
                continue  # the first step interpolates in time; every step has the request's N
            if target in fields:
                changes[target] = round(value, 9)
            else:
                extras[name] = round(value, 9)
        steps.append(replace(request, extras=extras, **changes))
    return [*steps, request]
