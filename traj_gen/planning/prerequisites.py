"""A request's prerequisites: the steady-state gait whose apex an acceleration, deceleration or
turn starts or ends at.

``task.prerequisites(request)`` names that gait's request (traj_gen/tasks/apex.py). A
prerequisite is a request like any other; resolving it is one step for every caller
(``serve`` for a single request, the experiments for a preset):

1. ``extras.apex`` or ``extras.apex_from`` in the request: used as given, nothing is resolved
   (the task declares no prerequisite then);
2. the caller's ``lookup`` (an experiment's results folders), then the library: the gait's own
   trajectory id, else a file of the same problem (``request_key``: the gait solved with other
   seeds, or with the task's defaults spelled out);
3. the caller's ``solve``, whose result is handed to ``keep`` (an experiment's folder) and
   recorded into the library, so the next request finds it.

    pres = pending(request)               # checks the other fields first; [] = nothing to do
    resolved = resolve(request, pres, Library(folder), solve=my_solve, log=print)
    request, note = resolved.request, resolved.note   # note: where the apex came from
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from traj_gen.errors import InvalidRequest
from traj_gen.io.library import Library, trajectory_id
from traj_gen.planning.keys import request_key
from traj_gen.planning.neighbours import describe
from traj_gen.request import PlanRequest
from traj_gen.tasks import get_task, validate_request
from traj_gen.tasks.apex import BIPED_COORDINATES, apex_state, load_trajectory
from traj_gen.trajectory import Trajectory

Solve = Callable[[PlanRequest], Trajectory]
Lookup = Callable[[PlanRequest], "Path | None"]  # a solved file of the problem, or None
Keep = Callable[[PlanRequest, Trajectory], "Path | None"]  # where a solved one was saved

# The label of a prerequisite's solve in logs and progress reports (the action's ``solve``).
PREREQUISITE = "prerequisite"


def solve_label(pre: PlanRequest) -> str:
    """How a prerequisite's stages are labelled: ``prerequisite steady-state``."""
    return f"{PREREQUISITE} {pre.task}"


def prerequisite_requests(request: PlanRequest,
                          overrides: dict[str, Any] | None = None) -> list[PlanRequest]:
    """The requests ``request``'s task needs solved first, with ``overrides`` (an
    experiment preset's ``prerequisite:`` fields) applied to each."""
    make = getattr(get_task(request.task), "prerequisites", None)
    reqs = list(make(request)) if make is not None else []
    if overrides:
        allowed = set(PlanRequest.__dataclass_fields__) - {"task", "robot"}
        bad = sorted(set(overrides) - allowed)
        if bad:
            raise InvalidRequest(f"prerequisite.{bad[0]}", f"allowed: {sorted(allowed)}")
        reqs = [replace(r, **overrides) for r in reqs]
    return reqs


def pending(request: PlanRequest, overrides: dict[str, Any] | None = None) -> list[PlanRequest]:
    """The prerequisite requests still to resolve for ``request`` ([] when its task has none
    or its extras carry ``apex`` / ``apex_from``). Every other field is checked first (raises
    InvalidRequest naming it), so a bad turn angle is reported before a long gait solve."""
    request.validate()
    pres = prerequisite_requests(request, overrides)
    if not pres:
        validate_request(request)
        return []
    # The apex is the one thing the prerequisites provide; a stand-in lets the task check
    # everything else now (the apex tasks read only its shape here, not its values).
    zeros = [0.0] * len(BIPED_COORDINATES)
    validate_request(replace(request, extras={**request.extras,
                                              "apex": {"q": zeros, "dq": zeros}}))
    for pre in pres:
        validate_request(pre)
    return pres


@dataclass
class Prerequisite:
    traj: Trajectory
    path: Path | None  # the file it was found in or stored to (None: solved, nowhere to store)
    note: str  # where it came from, for logs and responses


def find_prerequisite(request: PlanRequest, library: Library | None, *,
                      lookup: Lookup | None = None, use_library: bool = True,
                      log: Callable[[str], None] = print) -> Prerequisite | None:
    """An already solved ``request``: the caller's ``lookup``, then the library (its own
    trajectory id, then a file of the same ``request_key``); None when neither has it. A
    library file that cannot be read, or holds a failed solve, is passed over (logged)."""
    found = lookup(request) if lookup is not None else None
    if found is not None:
        return Prerequisite(load_trajectory(found), found, f"apex from {found}")
    if library is None or not use_library:
        return None
    hit = library.find(trajectory_id(request.to_dict())) \
        or library.find_problem(request_key(request), request.task)
    traj = _readable_success(hit, log) if hit is not None else None
    return None if traj is None else Prerequisite(traj, hit, f"apex from library file {hit}")


def _readable_success(path: Path, log: Callable[[str], None]) -> Trajectory | None:
    from traj_gen.io.mcap_io import McapReadError

    try:
        traj = load_trajectory(path)
    except McapReadError as exc:  # a damaged file is solved again, not an error
        log(f"library file unreadable, solving the prerequisite again: {exc}")
        return None
    if not traj.success:
        log(f"library file {path} holds a failed solve, solving the prerequisite again")
        return None
    return traj


def record(library: Library, traj: Trajectory, request: PlanRequest, *,
           namespace: str = "/planner", wall_time: float | None = None,
           stamp_ns: int | None = None, records: list | None = None) -> Path:
    """Record a solved ``request`` into the library, indexed by its trajectory id and its
    problem (``request_key``), so a lookup of either finds it."""
    return library.record(traj, trajectory_id(request.to_dict()), stamp_ns=stamp_ns,
                          namespace=namespace, wall_time=wall_time, records=records,
                          problem_key=request_key(request), problem=describe(request))


def resolve_prerequisite(request: PlanRequest, solve: Solve, library: Library | None = None, *,
                         lookup: Lookup | None = None, keep: Keep | None = None,
                         log: Callable[[str], None] = print, namespace: str = "/planner",
                         use_library: bool = True) -> Prerequisite:
    """The one way to resolve a prerequisite (module docstring): found already
    (``find_prerequisite``), else ``solve(request)``, handed to ``keep`` and recorded into the
    library. ``use_library=False`` skips the library lookup, not the recording. ``solve``'s
    errors (SolveFailed, Cancelled) propagate."""
    found = find_prerequisite(request, library, lookup=lookup, use_library=use_library, log=log)
    if found is not None:
        return found
    looked = [*(["the results folders"] if lookup is not None else []),
              *([f"the library {library.folder}"] if library is not None and use_library
                else [])]
    why = (f"not in {', '.join(looked)}" if looked
           else "use_library off" if library is not None else "no store to look in")
    log(f"{solve_label(request)}: v = {request.target_speed} m/s, N = {request.nodes}, seeds "
        f"{request.seeds}, {why}: solving it first")
    t0 = time.monotonic()
    traj = solve(request)
    wall = time.monotonic() - t0
    path = keep(request, traj) if keep is not None else None
    if library is not None:
        path = record(library, traj, request, namespace=namespace, wall_time=wall)
    stored = f", recorded at {path}" if path is not None else ""
    return Prerequisite(traj, path,
                        f"apex from the {request.task} gait solved first ({wall:.1f} s){stored}")


def attach_prerequisites(request: PlanRequest, trajs: Sequence[Trajectory],
                         sources: Sequence[str],
                         gaits: Sequence[str] | None = None) -> PlanRequest:
    """The request with the apex of its (steady-state) prerequisite in extras["apex"], and
    the file of its gait (``gaits``, else the file the trajectory was loaded from, if any:
    the turn's gait seed)."""
    if not trajs:
        return request
    apex = apex_state(trajs[0], source=sources[0])
    if gaits:
        apex = replace(apex, gait=gaits[0])
    return replace(request, extras={**request.extras, "apex": apex.as_extras()})


@dataclass
class Resolved:
    request: PlanRequest  # the request with extras["apex"] filled in
    note: str  # where the apex came from, for the response and the log
    files: list[Path]  # the library file of each prerequisite


def resolve(request: PlanRequest, pres: Sequence[PlanRequest], library: Library,
            solve: Solve, log: Callable[[str], None] = print,
            namespace: str = "/planner", use_library: bool = True) -> Resolved:
    """``request`` with the apex of its prerequisites (``pending(request)``) attached, each
    from the library or solved by ``solve`` and recorded there (module docstring). The apex
    source names the library file, solved now or found later, so a repeated request gets the
    same trajectory id and is served from the library."""
    found = []
    for pre in pres:
        found.append(resolve_prerequisite(pre, solve, library, log=log, namespace=namespace,
                                          use_library=use_library))
        log(f"{request.task}: {found[-1].note}")
    files = [f.path for f in found if f.path is not None]
    attached = attach_prerequisites(request, [f.traj for f in found],
                                    [f"library:{p.name}" for p in files],
                                    gaits=[str(p) for p in files])
    return Resolved(validate_request(attached), "; ".join(f.note for f in found), files)


def apex_note(request: PlanRequest) -> str:
    """Where the apex of a request that names one came from ("" for tasks without an apex)."""
    extras = request.extras or {}
    if extras.get("apex") is not None:
        source = extras["apex"].get("source") if isinstance(extras["apex"], dict) else ""
        return f"apex from extras.apex{f' ({source})' if source else ''}"
    if extras.get("apex_from"):
        return f"apex from extras.apex_from {extras['apex_from']}"
    return ""
