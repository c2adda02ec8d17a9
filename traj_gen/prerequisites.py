"""A single request's prerequisites, for the planner node and ``traj-gen plan``.

Acceleration, deceleration and turn start or end at the apex of a steady-state gait at the same
speed: ``task.prerequisites(request)`` names that gait's request (traj_gen/tasks/apex.py).
``traj-gen run`` resolves it per experiment, here it is resolved per request: both through
``runner.resolve_prerequisite``, the one lookup-then-solve-then-store step, with the trajectory
library (traj_gen/io/library.py) as the store. Sources, in order:

1. ``extras.apex`` or ``extras.apex_from`` in the request: used as given, nothing is resolved
   (the task declares no prerequisite then);
2. the library: the prerequisite's own file (its trajectory id), else a file of the same
   problem (``request_key``: the gait solved with other seeds, or with the task's defaults
   spelled out, recorded by the node or by this module);
3. a solve of the prerequisite by the caller's ``solve`` (a ``runner.Resolver``: the node
   passes its own, which streams stages and can be cancelled; the CLI passes none, so
   ``plan``), recorded into the library so the next request finds it.

The apex is then written into ``extras["apex"]`` with ``source = "library:<file name>"``: the
same text whether the gait was solved now or found later, so a repeated request gets the same
trajectory id and is served from the library.

    pres = pending(request)               # checks the other fields first; [] = nothing to do
    if pres:
        resolved = resolve(request, pres, Library(folder), solve=my_solver, log=print)
        request, note = resolved.request, resolved.note   # note: where the apex came from
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

from traj_gen.io.library import Library
from traj_gen.request import PlanRequest
from traj_gen.runner import (
    Experiment,
    Resolver,
    attach_prerequisites,
    prerequisite_requests,
    resolve_prerequisite,
)


@dataclass
class Resolved:
    request: PlanRequest  # the request with extras["apex"] filled in
    note: str  # where the apex came from, for the response and the log
    files: list[Path]  # the library file of each prerequisite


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


def resolve(request: PlanRequest, pres: Sequence[PlanRequest], library: Library,
            solve: Resolver | None = None, log: Callable[[str], None] = print,
            namespace: str = "/planner", use_library: bool = True) -> Resolved:
    """``request`` with the apex of its prerequisites (``pending(request)``) attached: from the
    library, else solved by ``solve`` (None: ``plan``) and recorded there (module docstring).
    ``solve``'s errors (SolveFailed, Cancelled) propagate: the caller says which solve failed.
    ``use_library=False`` (the node's parameter) always solves, and still records."""
    found = []
    for pre in pres:
        found.append(resolve_prerequisite(pre, library=library, solve=solve, log=log,
                                          namespace=namespace, use_library=use_library))
        log(f"{request.task}: {found[-1].note}")
    files = [f.path for f in found]  # a library file each: found there or recorded there
    # The gait file is the library's too, solved now or found: the same request id either way.
    attached = attach_prerequisites(request, [f.traj for f in found],
                                    [f"library:{p.name}" for p in files],
                                    gaits=[str(p) for p in files])
    return Resolved(attached.validate(), "; ".join(f.note for f in found), files)


def apex_note(request: PlanRequest) -> str:
    """Where the apex of a request that names one came from ("" for tasks without an apex)."""
    extras = request.extras or {}
    if extras.get("apex") is not None:
        source = extras["apex"].get("source") if isinstance(extras["apex"], dict) else ""
        return f"apex from extras.apex{f' ({source})' if source else ''}"
    if extras.get("apex_from"):
        return f"apex from extras.apex_from {extras['apex_from']}"
    return ""
