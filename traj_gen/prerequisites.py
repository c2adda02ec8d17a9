"""A single request's prerequisites, for the planner node and ``traj-gen plan``.

Acceleration, deceleration and turn start or end at the apex of a steady-state gait at the same
speed: ``task.prerequisites(request)`` names that gait's request (traj_gen/tasks/apex.py).
``traj-gen run`` resolves it per experiment (traj_gen/runner.py); here the same runner
functions (``prerequisite_requests``, ``request_key``, ``attach_prerequisites``) resolve it per
request, with the trajectory library (traj_gen/io/library.py) as the store. Sources, in order:

1. ``extras.apex`` or ``extras.apex_from`` in the request: used as given, nothing is resolved
   (the task declares no prerequisite then);
2. the library: the prerequisite's own file (its trajectory id, as ``default_resolver`` looks
   it up), else a file of the same problem (``request_key``: the gait solved with other seeds,
   or with the task's defaults spelled out, recorded by the node or by this module);
3. a solve of the prerequisite by the caller's ``solve`` (a ``runner.Resolver``: the node
   passes its own, which streams stages and can be cancelled; the CLI passes
   ``runner.default_resolver()``), recorded into the library so the next request finds it.

The apex is then written into ``extras["apex"]`` with ``source = "library:<file name>"``: the
same text whether the gait was solved now or found later, so a repeated request gets the same
trajectory id and is served from the library.

    pres = pending(request)               # checks the other fields first; [] = nothing to do
    if pres:
        resolved = resolve(request, pres, Library(folder), solve=my_solver, log=print)
        request, note = resolved.request, resolved.note   # note: where the apex came from
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from traj_gen.io.library import Library, trajectory_id
from traj_gen.request import PlanRequest
from traj_gen.runner import (
    Experiment,
    Resolver,
    attach_prerequisites,
    prerequisite_requests,
    request_key,
)

# The label of a prerequisite's solve in progress reports (the action's feedback ``solve``).
PREREQUISITE = "prerequisite"


@dataclass
class Resolved:
    request: PlanRequest  # the request with extras["apex"] filled in
    note: str  # where the apex came from, for the response and the log
    files: list[Path]  # the library file of each prerequisite


def solve_label(pre: PlanRequest) -> str:
    """How a prerequisite's stages are labelled: ``prerequisite steady-state``."""
    return f"{PREREQUISITE} {pre.task}"


def pending(request: PlanRequest) -> list[PlanRequest]:
    """The prerequisite requests still to resolve for ``request`` ([] when its task has none
    or its extras carry ``apex`` / ``apex_from``). Every other field is checked first (raises
    InvalidRequest naming it), so a bad turn angle is reported before a long gait solve."""
    # A one-request "experiment" without prerequisite overrides: the task alone decides.
    pres = prerequisite_requests(Experiment(name=request.task, request=request), request)
    if not pres:
        request.validate()
        return []
    # The apex is the one thing the prerequisites provide; a stand-in lets the task check
    # everything else now (the apex tasks read only its shape here, not its values).
    from traj_gen.tasks.apex import BIPED_COORDINATES

    zeros = [0.0] * len(BIPED_COORDINATES)
    replace(request, extras={**request.extras, "apex": {"q": zeros, "dq": zeros}}).validate()
    for pre in pres:
        pre.validate()
    return pres


def find_in_library(library: Library, pre: PlanRequest) -> Path | None:
    """The library file of ``pre``: its own id first, then any file of the same problem."""
    return library.find(trajectory_id(pre.to_dict())) or library.find_problem(
        request_key(pre), pre.task)


def _load(path: Path, log: Callable[[str], None]) -> Any | None:
    from traj_gen.io.mcap_io import McapReadError, read_trajectory

    try:
        traj = read_trajectory(path)
    except McapReadError as exc:  # a damaged file is solved again, not an error
        log(f"library file unreadable, solving the prerequisite again: {exc}")
        return None
    if not traj.success:
        log(f"library file {path} holds a failed solve, solving the prerequisite again")
        return None
    return traj


def resolve(request: PlanRequest, pres: Sequence[PlanRequest], library: Library,
            solve: Resolver, log: Callable[[str], None] = print,
            namespace: str = "/planner", use_library: bool = True) -> Resolved:
    """``request`` with the apex of its prerequisites (``pending(request)``) attached: from the
    library, else solved by ``solve`` and recorded there (module docstring). ``solve``'s
    errors (SolveFailed, Cancelled) propagate: the caller says which solve failed.
    ``use_library=False`` (the node's parameter) always solves, and still records."""
    trajs, files, notes = [], [], []
    for pre in pres:
        tid = trajectory_id(pre.to_dict())
        found = find_in_library(library, pre) if use_library else None
        traj = _load(found, log) if found is not None else None
        if traj is not None:
            notes.append(f"apex from library file {found}")
        else:
            why = f"not in the library {library.folder}" if use_library else "use_library off"
            log(f"{solve_label(pre)}: v = {pre.target_speed} m/s, N = {pre.nodes}, {why}: "
                "solving it first")
            t0 = time.monotonic()
            traj = solve(pre)
            found = library.record(traj, tid, namespace=namespace,
                                   wall_time=time.monotonic() - t0,
                                   problem_key=request_key(pre))
            notes.append(f"apex from the {pre.task} gait solved first "
                         f"({time.monotonic() - t0:.1f} s), recorded at {found}")
        log(f"{request.task}: {notes[-1]}")
        trajs.append(traj)
        files.append(found)
    attached = attach_prerequisites(request, trajs, [f"library:{p.name}" for p in files])
    return Resolved(attached.validate(), "; ".join(notes), files)


def apex_note(request: PlanRequest) -> str:
    """Where the apex of a request that names one came from ("" for tasks without an apex)."""
    extras = request.extras or {}
    if extras.get("apex") is not None:
        source = extras["apex"].get("source") if isinstance(extras["apex"], dict) else ""
        return f"apex from extras.apex{f' ({source})' if source else ''}"
    if extras.get("apex_from"):
        return f"apex from extras.apex_from {extras['apex_from']}"
    return ""
