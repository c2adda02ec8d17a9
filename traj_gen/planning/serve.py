"""serve(request, library): the one way a request is answered.

Every caller goes through it: ``traj-gen plan``, the planner node, and every seed of an
experiment (local or on the Dask grid). In order:

1. validate the request (``prerequisites.pending``: every field but an apex still to come);
2. resolve its prerequisites (the steady-state gait of a turn): from the library, else
   solved here with the same progress, stop and time limit, and recorded into the library;
3. look the request itself up in the library by its trajectory id (``use_library``);
4. choose its start (``seeding``): the nearest solved neighbour in the library, and the
   nearest on the request's other side where there is one (planning/neighbours.py; the
   two solved side by side, the first answer or the lower J kept as config/neighbours.yaml
   says; a far one is approached in steps, each solved and recorded), else the request's
   random seeds;
5. solve it with ``plan``, its seeds side by side in solver processes
   (``seed_processes.solve_seeds``), each going on from its stage checkpoint when one holds
   this problem (the library's, or the caller's ``checkpoint``); behind neighbour starts
   the seeds are queued in the same solver processes, the fallback begun on any core no
   start needs, and the trajectory says which answered;
6. record it into the library, and drop the checkpoints.

Without a library (an experiment's seeds: their folder is the store), steps 3, 4 and 6 are
skipped and a prerequisite must already be attached. The caller keeps only its own concerns:
the node its goals, queue, feedback and publishing; the experiments their folders.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from traj_gen.errors import Cancelled, InvalidRequest, SolveFailed
from traj_gen.io.library import Library, trajectory_id
from traj_gen.io.mcap_io import McapReadError, read_trajectory_with_info
from traj_gen.io.messages import trajectory_records
from traj_gen.planning import neighbours, prerequisites
from traj_gen.planning.neighbours import SEEDINGS, NeighbourRule
from traj_gen.planning.planner import NeighbourStart, PlannerSettings
from traj_gen.planning.seed_processes import ProcessSettings, remove_checkpoints, solve_seeds
from traj_gen.request import PlanRequest
from traj_gen.trajectory import StageStats, Trajectory

# progress(stage, solve): solve = the requested task, or "prerequisite steady-state".
Progress = Callable[[StageStats, str], None]


@dataclass
class Served:
    trajectory: Trajectory
    trajectory_id: str
    path: Path | None  # the library file it was found in or recorded to
    from_library: bool  # found there: nothing was solved
    note: str  # where the apex came from, and whether a stopped solve was gone on from
    stamp_ns: int  # the recording's stamp
    records: list  # the recorded messages (io/messages.py), to publish as they are


def serve(request: PlanRequest, library: Library | None = None, *,
          progress: Progress | None = None, heartbeat: Callable[[Any], None] | None = None,
          should_stop: Callable[[], bool] | None = None,
          solver_overrides: dict[str, Any] | None = None, use_library: bool = True,
          checkpoint: str | Path | None = None, gait: Trajectory | None = None,
          started: float | None = None, namespace: str = "/planner",
          log: Callable[[str], None] = print, seeding: str = "auto",
          neighbour_rule: NeighbourRule | None = None) -> Served:
    """Answer ``request`` (module docstring). Raises InvalidRequest, Cancelled or SolveFailed,
    whose message says which solve (the request's, or its prerequisite's) it was.

    ``started`` (monotonic s): when the request's time limit began, if before now (a request
    that waited in a queue); the time limit covers the prerequisite solve too.
    ``solver_overrides``: PlannerSettings overrides (config/solver.yaml's sections), applied
    to the request and to its prerequisite, each with its own robot's and task's settings.
    ``checkpoint``: the stage checkpoint file; default the library's for this request.
    ``gait``: the steady-state gait of the apex, held in memory (plan's ``gait``).
    ``use_library=False`` always solves, and still records.
    ``seeding``: "auto" starts from a solved neighbour where one is within reach, else from
    the random seeds; "random" always from the seeds; "neighbour" only from a neighbour
    (SolveFailed when none is within reach). ``neighbour_rule``: default
    config/neighbours.yaml.
    """
    if seeding not in SEEDINGS:
        raise InvalidRequest("seeding", f"allowed {list(SEEDINGS)}, got {seeding!r}")
    now = time.monotonic()
    started = now if started is None else min(started, now)
    pres = prerequisites.pending(request)
    deadline = started + request.time_limit if request.time_limit > 0 else None
    processes = ProcessSettings.load(solver_overrides)
    solving = {"label": request.task}  # which solve an error or a stage belongs to
    iterations = {"n": 0}

    def on_stage(stage: StageStats) -> None:
        if solving["label"] == request.task:  # a prerequisite's are in its own recording
            iterations["n"] += int(stage.iterations)
        if progress is not None:
            progress(stage, solving["label"])

    def solve(req: PlanRequest, checkpoint: str | Path | None = None,
              starts: list[NeighbourStart] | None = None, seeds_beside: bool = True
              ) -> Trajectory:
        """From ``starts`` where given (side by side, ``rule.keep``), with the request's
        seeds queued beside them when ``seeds_beside`` (seed_processes: a free core
        starts on the fallback at once), the trajectory saying why (``request["start"]``)."""
        settings = None if not solver_overrides else \
            PlannerSettings.load(solver_overrides, robot=req.robot, task=req.task)

        def run(r: PlanRequest, **kw: Any) -> Trajectory:
            return solve_seeds(_time_left(r, deadline), progress=on_stage,
                               should_stop=should_stop, settings=settings,
                               heartbeat=heartbeat, gait=gait if req is request else None,
                               processes=processes, checkpoint=checkpoint, **kw)

        if not starts:
            return run(req)
        return run(req, starts=starts, keep=rule.keep, on_step=record_step,
                   seeds_beside=seeds_beside)

    def record_step(step: PlanRequest, solved: Trajectory) -> None:
        prerequisites.record(library, solved, step, namespace=namespace)
        log(f"{request.task}: a step towards the request solved and recorded "
            f"({trajectory_id(step.to_dict())})")

    def solve_prerequisite(pre: PlanRequest) -> Trajectory:
        solving["label"] = prerequisites.solve_label(pre)
        try:
            return solve(pre)
        finally:
            solving["label"] = request.task

    note = prerequisites.apex_note(request)
    if pres:
        if library is None:
            raise SolveFailed(f"{request.task}: its prerequisite "
                              f"{prerequisites.solve_label(pres[0])} is not attached and "
                              "there is no library to resolve it in")
        try:
            resolved = prerequisites.resolve(request, pres, library, solve_prerequisite,
                                             log=log, namespace=namespace,
                                             use_library=use_library)
        except Cancelled as exc:
            raise Cancelled(f"{exc} ({solving['label']})") from exc
        except SolveFailed as exc:
            raise SolveFailed(f"{solving['label']}: {exc}", exc.attempts, exc.timings,
                              exc.problem_size) from exc
        request, note = resolved.request, resolved.note
        if deadline is not None and time.monotonic() >= deadline:
            raise SolveFailed(f"time_limit: {request.time_limit:g} s used up by the "
                              f"prerequisite ({note}); ask again (it is in the library now) "
                              "or give a longer time_limit")

    tid = trajectory_id(request.to_dict())
    if library is not None and use_library:
        found = library.find(tid)
        if found is not None:
            try:
                traj, info = read_trajectory_with_info(found)
            except McapReadError as exc:
                log(f"library file unreadable, solving again: {exc}")
            else:
                stamp = int(info.get("stamp_ns", 0)) or time.time_ns()
                return Served(traj, tid, found, True, note, stamp,
                              trajectory_records(traj, stamp, namespace, tid, None))

    # A canceled, timed-out or crashed solve leaves its last solved stage in the checkpoint;
    # the same request (time_limit is not part of the id) goes on from it.
    if checkpoint is None and library is not None and use_library:
        checkpoint = library.checkpoint_path(request.task, tid)
    after = f" ({note})" if pres else ""  # the prerequisite stays recorded for next time
    starts: list[NeighbourStart] = []
    rule = neighbour_rule or NeighbourRule.load()
    if seeding != "random" and library is not None:
        starts, said = _starts(request, library, rule)
        if not starts and seeding == "neighbour":
            raise SolveFailed(f"seeding 'neighbour': {said}")
        if not starts:
            note = "; ".join(filter(None, [note, f"{said}: random seeds"]))
    if seeding == "neighbour" and not starts:
        raise SolveFailed("seeding 'neighbour': no library to look in")
    try:
        traj = solve(request, checkpoint, starts, seeding != "neighbour")
    except Cancelled as exc:
        raise Cancelled(f"{exc}{after}") from exc
    except SolveFailed as exc:
        raise SolveFailed(f"{exc}{after}", exc.attempts, exc.timings,
                          exc.problem_size) from exc
    if starts:
        note = "; ".join(filter(None, [note, _started_from(traj.request.get("start") or {})]))
    wall = time.monotonic() - started
    traj.request = {**traj.request, "wall_time": wall, "iterations_all_seeds": iterations["n"]}
    resumed = (traj.request.get("checkpoint") or {}).get("resumed_after_stage")
    if resumed is not None:
        note = "; ".join(filter(None, [note, f"went on after stage {resumed} of a stopped "
                                       "solve of the same request"]))
    stamp = time.time_ns()
    records = trajectory_records(traj, stamp, namespace, tid, wall) if library else []
    path = None
    if library is not None:
        path = prerequisites.record(library, traj, request, namespace=namespace,
                                    wall_time=wall, stamp_ns=stamp, records=records)
        remove_checkpoints(checkpoint, request)
    return Served(traj, tid, path, False, note, stamp, records)


def _starts(request: PlanRequest, library: Library, rule: NeighbourRule
            ) -> tuple[list[NeighbourStart], str]:
    """The starts of ``request``: the nearest solved neighbour, and the nearest on the
    request's other side (neighbours.across), each with the steps ahead of it when it is
    farther than ``rule.max_distance``; ([], why) when there is none."""
    found = neighbours.nearest(library, request, rule)
    if found is None:
        return [], f"no solved neighbour within distance {rule.reach:g}"
    other = neighbours.across(library, request, rule, found)
    starts: list[NeighbourStart] = []
    why = ""
    for neighbour in [found] + ([other] if other is not None else []):
        steps = neighbours.steps_towards(request, neighbour, rule)
        if not steps:
            why = why or (f"the nearest neighbour {neighbour.trajectory_id} (distance "
                          f"{neighbour.distance:.2f}) differs in a parameter no step can "
                          "change")
            continue
        try:
            traj, _info = read_trajectory_with_info(neighbour.path)
        except McapReadError as exc:
            why = why or f"the nearest neighbour's file is unreadable ({exc})"
            continue
        traj.point = library.point_of(neighbour.path)
        if neighbour.mirrored:
            traj = neighbours.mirrored_trajectory(request, traj)
        starts.append(NeighbourStart(traj, neighbour.trajectory_id,
                                     neighbour.distance / len(steps), rule.enter_eps,
                                     multipliers=rule.multipliers, ahead=tuple(steps[:-1]),
                                     mirrored=neighbour.mirrored))
    return starts, why


def _started_from(start: dict[str, Any]) -> str:
    """Where a neighbour-started trajectory came from, for ``Served.note``."""
    candidates = start.get("candidates") or []
    if not start.get("used"):
        seed = next((c["seed"] for c in candidates if "seed" in c and "J" in c), None)
        by = "random seeds" if seed is None else f"seed {seed}, solved beside the start"
        return f"the neighbour start did not answer ({start.get('message', '')}): {by}"
    origin = start.get("origin", start.get("neighbour"))
    chosen = next((c for c in candidates if c.get("neighbour") == origin), None)
    mirror = "the mirror image of " if start.get("mirrored") else ""
    text = f"started from {mirror}the solved neighbour {origin}"
    if chosen is not None:
        text += f" at distance {chosen['distance']:.2f}"
    if start.get("steps"):
        text += f", through {len(start['steps'])} recorded step(s)"
    others = [c for c in candidates if c is not chosen]
    if others:
        ends = [f"J {c['J']:.4g}" if c.get("J") is not None else c.get("message", "")
                for c in others]
        kept = "the lower J kept" if start.get("keep") == "lowest" else "the first answer kept"
        text += "; side by side with " + ", ".join(
            f"{c['neighbour'] if 'neighbour' in c else 'seed ' + str(c['seed'])} ({end})"
            for c, end in zip(others, ends, strict=True)) + f": {kept}"
    return text


def _time_left(request: PlanRequest, deadline: float | None) -> PlanRequest:
    """``request`` with what is left of its time limit (not part of its id); plan itself
    ends a solve at its limit, and one already used up fails there with every seed's
    reason."""
    if deadline is None:
        return request
    return replace(request, time_limit=max(deadline - time.monotonic(), 1e-9))
