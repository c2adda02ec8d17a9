"""Experiment grids on Dask: every (experiment, seed) of several presets is one task.

    from traj_gen.experiments.cluster import open_client
    from traj_gen.experiments.grid import run_grid
    with open_client() as (client, label):           # LocalCluster: one 1-thread worker a core
        summary = run_grid([load_experiment(p) for p in presets], "results", client)

The graph (thesis grid: 24 biped presets x 5 seeds, plus the monopod study):

* a **seed task** per (experiment, seed) runs that seed's epsilon ladder (seeds.py's
  ``solve_seed_trajectory``, the same step ``run_experiment`` runs) and returns its record and
  Trajectory to the client;
* a **prerequisite** (the steady-state apex that acceleration, deceleration and turn need) is
  looked up first where ``run_experiment`` looks (the output folders, ``prerequisites/``, the
  library). Not found, it becomes one node of the graph, keyed by its problem
  (``request_key``) so every experiment that needs it depends on the same node: it is solved
  once and never twice at once. When the grid itself runs that steady-state experiment, the
  node is the optimum of that experiment's seed tasks, so nothing is solved twice at all;
  otherwise it is a solve of the prerequisite's own request (``plan``, its seeds in turn).
* Only the client writes files, as each task finishes: the seed file (``Trajectory.save``:
  temp file + atomic rename), the experiment's ``results.json`` (rewritten atomically after
  every task) and the library. A worker lost mid-solve has written nothing; the scheduler
  gives its task to another worker (``distributed.scheduler.allowed-failures`` times), and a
  task is written once however often it ran. A task that raises, or whose prerequisite
  failed, is recorded as failed with the reason; it never holds the grid.
* Each result records where it was solved (``solved_on``: host, Dask worker address and name,
  pid, package versions, BLAS thread settings) in its record and in the Trajectory's
  request metadata.

Dask is imported only inside the functions that need it: importing this module stays cheap,
and the core (model, optimize, tasks, analysis, io) never imports it.
"""

from __future__ import annotations

import json
import os
import platform
import socket
import sys
import time
import uuid
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from traj_gen.experiments.presets import Experiment
from traj_gen.experiments.records import (
    build_index,
    checkpoint_path,
    folder_lookup,
    keep_result,
    kept_failure_line,
    other_seeds,
    record_from_file,
    recorded_failures,
    same_problem,
)
from traj_gen.experiments.seeds import solve_seed_trajectory
from traj_gen.planning.keys import request_key
from traj_gen.planning.prerequisites import attach_prerequisites, find_prerequisite, record
from traj_gen.planning.solver_process import SINGLE_THREAD_ENV
from traj_gen.request import PlanRequest
from traj_gen.tasks import validate_request

# Packages whose versions decide a solution (or how it was computed), recorded per result.
PROVENANCE_PACKAGES = ("traj_gen", "casadi", "pyomo", "numpy", "sympy", "dask", "distributed")
THREAD_VARIABLES = tuple(SINGLE_THREAD_ENV)
# Prerequisite solves and the seeds they are picked from sit on the grid's critical path:
# the scheduler starts them before the independent seeds.
PRIORITY_PREREQUISITE = 10


# ----- what runs on a worker --------------------------------------------------------------

def package_versions(names: Sequence[str]) -> dict[str, str | None]:
    """The installed version of each distribution (None where it is not installed)."""
    from importlib.metadata import PackageNotFoundError, version

    versions: dict[str, str | None] = {}
    for name in names:
        try:
            versions[name] = version(name)
        except PackageNotFoundError:
            versions[name] = None
    return versions


def where_solved() -> dict[str, Any]:
    """Host, Dask worker (address, name; empty outside a worker), pid, package versions and
    BLAS thread settings of the process running this call."""
    worker: dict[str, Any] = {"address": "", "name": ""}
    try:
        from distributed import get_worker

        w = get_worker()
        worker = {"address": str(w.address), "name": str(w.name)}
    except (ImportError, ValueError):  # not inside a Dask worker (a local run)
        pass
    versions = package_versions(PROVENANCE_PACKAGES)
    return {"host": socket.gethostname(), "worker": worker["address"],
            "worker_name": worker["name"], "pid": os.getpid(),
            "python": platform.python_version(), "versions": versions,
            "traj_gen_commit": _commit(),
            "threads": {k: os.environ.get(k) for k in THREAD_VARIABLES}}


def _commit() -> str | None:
    """The checkout's commit (the package version alone says nothing between releases), with
    "-dirty" when tracked files differ from it: a robot yaml edited in place changes every
    solve while the commit stays the same."""
    import subprocess

    try:
        out = subprocess.run(["git", "-C", str(Path(__file__).resolve().parent), "describe",
                              "--always", "--dirty", "--abbrev=7", "--exclude=*"],
                             capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return out.stdout.strip() or None if out.returncode == 0 else None


@dataclass
class TaskResult:
    """What a seed or prerequisite task sends back to the client."""

    record: dict[str, Any]  # the results.json record (success, objective, stages, ...)
    traj: Any = None  # the Trajectory, None when the seed produced none

    @property
    def ok(self) -> bool:
        return bool(self.record.get("success")) and self.traj is not None


def seed_task(request_data: dict[str, Any], prerequisites: Sequence[TaskResult] = (),
              sources: Sequence[str] = (), checkpoint: str | None = None) -> TaskResult:
    """One seed's ladder; ``prerequisites`` (results of the graph's prerequisite nodes) give
    the apex first. A failed prerequisite fails the seed at once, with its reason.
    ``checkpoint``: the seed's stage checkpoint (records.checkpoint_path), on a file system
    the worker shares with the controller; a worker that cannot write it solves on."""
    request = PlanRequest.from_dict(request_data)
    failed = [(src, p) for src, p in zip(sources, prerequisites, strict=True) if not p.ok]
    if failed:
        src, p = failed[0]
        reason = p.record.get("message") or p.record.get("failed_checks") or "no trajectory"
        return TaskResult({"seed": request.seeds[0], "success": False, "file": None,
                           "wall_time_s": 0.0, "stages": [], "failed_checks": [],
                           "message": f"prerequisite {src} failed: {reason}",
                           "solved_on": where_solved()})
    gait = None
    if prerequisites:
        request = attach_prerequisites(request, [p.traj for p in prerequisites], sources)
        # Solved in this run, the gait has no file yet: the turn's gait seed takes it as is.
        gait = prerequisites[0].traj
    record, traj = solve_seed_trajectory(request, gait, checkpoint)
    record["solved_on"] = where_solved()
    if traj is not None:
        traj.request["solved_on"] = record["solved_on"]
    return TaskResult(record, traj)


def prerequisite_task(request_data: dict[str, Any]) -> TaskResult:
    """A prerequisite's own request, served without a library (its seeds in turn)."""
    from traj_gen.errors import SolveFailed
    from traj_gen.planning.progress import heartbeat_printer, say, stage_printer
    from traj_gen.planning.serve import serve

    request = PlanRequest.from_dict(request_data)
    t0 = time.monotonic()
    on = where_solved()
    label = f"prerequisite {request.task}"
    printer = stage_printer(label, t0, say)
    try:
        traj = serve(request, progress=lambda stage, _solve: printer(stage),
                     heartbeat=heartbeat_printer(label, say)).trajectory
    except SolveFailed as exc:
        return TaskResult({"success": False, "message": str(exc), "solved_on": on,
                           "wall_time_s": time.monotonic() - t0})
    traj.request["solved_on"] = on
    return TaskResult({"success": traj.success, "solved_on": on,
                       "wall_time_s": time.monotonic() - t0,
                       "message": "" if traj.success else "failed verification"}, traj)


def pick_optimum(*results: TaskResult) -> TaskResult:
    """The prerequisite taken from an experiment of the grid: its lowest-objective success,
    as ``run_experiment`` marks the optimum."""
    ok = [r for r in results if r.ok]
    if not ok:
        reasons = "; ".join(f"seed {r.record.get('seed')}: {r.record.get('message', '')}"
                            for r in results)
        return TaskResult({"success": False, "message": f"no seed succeeded ({reasons})"})
    return min(ok, key=lambda r: r.record["objective"])


# ----- the graph, on the client -------------------------------------------------------------

@dataclass
class _Prereq:
    """One prerequisite problem of the grid, shared by every experiment that needs it."""

    request: PlanRequest
    key: str  # request_key
    source: str  # "task:request_key": the apex source every dependent request records
    traj: Any = None  # found already solved
    node: Any = None  # else the Dask future that produces it
    from_experiment: str = ""  # the grid experiment it is picked from ("" = own solve)
    found_at: str = ""


@dataclass
class _Task:
    experiment: str
    seed: int
    out_file: Path
    future: Any
    prereqs: list[_Prereq] = field(default_factory=list)


@dataclass
class _ExpState:
    exp: Experiment
    request: PlanRequest
    out: Path
    records: dict[int, dict[str, Any]] = field(default_factory=dict)
    prereqs: list[_Prereq] = field(default_factory=list)
    t0: float = field(default_factory=time.monotonic)
    workers: int = 0  # the cluster's worker count when the grid started (results.json)


def run_grid(experiments: Sequence[Experiment], out_root: str | Path, client: Any, *,
             resume: bool = False, retry_failed: bool = False,
             library: str | Path | None = None,
             log: Callable[[str], None] = print, progress: bool = True,
             poll_s: float = 0.5, cluster_label: str = "",
             out_dirs: dict[str, Path] | None = None) -> dict[str, Any]:
    """Run every seed of every experiment on ``client``'s cluster into ``out_root/<name>/``
    (``out_dirs[name]`` where given; module docstring). Returns ``{"experiments": {name:
    results.json index}, "tasks": n, "failed": n, "wall_time_s": s}``, also written to
    ``out_root/grid.json``."""
    from traj_gen.io.library import Library

    out_root = Path(out_root)
    out_root.mkdir(parents=True, exist_ok=True)
    lib = Library(library) if library is not None else None
    names = [e.name for e in experiments]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        from traj_gen.errors import InvalidRequest

        raise InvalidRequest("preset", f"experiment {dup[0]!r} is named twice in the grid; "
                             "each experiment needs its own output folder")
    t_start = time.monotonic()
    run_id = uuid.uuid4().hex[:8]  # keys unique per run on a long-lived shared scheduler
    outs = out_dirs or {}
    n_workers = len(client.scheduler_info().get("workers", {}))
    states = {e.name: _ExpState(e, e.request, Path(outs.get(e.name, out_root / e.name)),
                                workers=n_workers)
              for e in experiments}
    # Problems the grid solves as experiments of its own (the ones needing no apex). A bad
    # field is reported now, naming it, not by every worker after the grid has started.
    by_problem = {(s.request.task, request_key(validate_request(s.request))): s
                  for s in states.values() if not s.exp.prerequisites(s.request)}

    prereqs: dict[tuple[str, str], _Prereq] = {}
    for st in states.values():
        for pre in st.exp.prerequisites(st.request):
            k = (pre.task, request_key(pre))
            if k not in prereqs:
                prereqs[k] = _find_prerequisite(pre, k[1], out_root, [s.out for s in
                                                                      states.values()], lib)
            st.prereqs.append(prereqs[k])

    # Experiments a prerequisite is picked from: their seeds are on the critical path.
    picked_from = {by_problem[k].exp.name for k, p in prereqs.items()
                   if k in by_problem and p.traj is None}
    tasks: dict[str, _Task] = {}
    seed_inputs: dict[str, list[Any]] = {}  # per experiment: its seeds' futures or results
    # Submission order matters as much as priority: idle workers take whatever reaches the
    # scheduler first. So: the prerequisites' own solves, then the seeds they are picked
    # from, then the other independent seeds, then the dependents (a pick needs the futures).
    for p in prereqs.values():
        if p.traj is None and (p.request.task, p.key) not in by_problem:
            p.node = _prerequisite_node(client, p, by_problem, seed_inputs, run_id)
    for st in sorted(states.values(),
                     key=lambda s: (bool(s.prereqs), s.exp.name not in picked_from)):
        st.out.mkdir(parents=True, exist_ok=True)
        for p in st.prereqs:
            if p.traj is None and p.node is None:
                p.node = _prerequisite_node(client, p, by_problem, seed_inputs, run_id)
        ready = all(p.traj is not None for p in st.prereqs)
        if st.prereqs and ready:  # the apex is known now: the seeds pose complete problems
            st.request = attach_prerequisites(st.request, [p.traj for p in st.prereqs],
                                              [p.source for p in st.prereqs])
        request = st.request
        critical = st.exp.name in picked_from
        seed_inputs[st.exp.name] = []
        failures = (recorded_failures(st.out, request) if resume and ready and not retry_failed
                    else {})
        for s in request.seeds:
            out_file = st.out / f"seed_{s}.npz"
            if resume and ready and _resumable(out_file, request):
                st.records[s] = record_from_file(out_file, s)
                log(f"{st.exp.name} seed {s}: resumed from {out_file}")
                seed_inputs[st.exp.name].append(_resumed_result(st.records[s], out_file))
                continue
            if s in failures:
                st.records[s] = failures[s]
                log(f"{st.exp.name} {kept_failure_line(s, failures[s])}")
                continue
            data = replace(request, seeds=[s], max_seed_attempts=1).to_dict()
            pending = [p for p in st.prereqs if p.traj is None]
            fut = client.submit(seed_task, data, [p.node for p in pending],
                                [p.source for p in pending], str(checkpoint_path(out_file)),
                                key=f"{st.exp.name}/seed-{s}-{run_id}", pure=False,
                                priority=PRIORITY_PREREQUISITE if critical else 0)
            tasks[fut.key] = _Task(st.exp.name, s, out_file, fut, pending)
            seed_inputs[st.exp.name].append(fut)
        if resume and ready:  # seeds not asked for this time stay in the index
            for rec in other_seeds(st.out, request):
                st.records[rec["seed"]] = rec
                log(f"{st.exp.name} seed {rec['seed']}: kept from an earlier run "
                    "(not asked for this time)")

    dashboard = getattr(client, "dashboard_link", "") or ""
    resumed = sum(len(s.records) for s in states.values())
    log(f"grid: {len(states)} experiment(s), {len(tasks)} task(s) to run"
        f"{f', {resumed} resumed' if resume else ''}"
        f"{f' on {cluster_label}' if cluster_label else ''}; dashboard {dashboard or 'none'}")
    own = [p for p in prereqs.values() if p.node is not None and not p.from_experiment]
    failed = _drain(client, tasks, own, states, out_root, lib, log, progress, poll_s, dashboard)
    summary: dict[str, Any] = {"experiments": {}, "tasks": len(tasks), "failed": failed,
                               "wall_time_s": time.monotonic() - t_start,
                               "cluster": cluster_label, "dashboard": dashboard}
    for st in states.values():
        summary["experiments"][st.exp.name] = _write_index(st)
    _write_json(out_root / "grid.json", summary)
    log(f"grid: {len(tasks) - failed}/{len(tasks)} task(s) succeeded, "
        f"{summary['wall_time_s']:.1f} s -> {out_root / 'grid.json'}")
    return summary


def _find_prerequisite(pre: PlanRequest, key: str, out_root: Path, outs: Sequence[Path],
                       lib: Any) -> _Prereq:
    """Already solved where run_experiment would look (output folders, then the library)?"""
    p = _Prereq(pre, key, f"{pre.task}:{key}")
    found = find_prerequisite(pre, lib, lookup=folder_lookup([out_root, *outs]),
                              log=lambda _text: None)
    if found is not None:
        p.traj, p.found_at = found.traj, str(found.path)
    return p


def _prerequisite_node(client: Any, p: _Prereq, by_problem: dict[tuple[str, str], _ExpState],
                       seed_inputs: dict[str, list[Any]], run_id: str) -> Any:
    """The graph node that yields ``p``: the optimum of a grid experiment posing the same
    problem (its seeds are submitted already), else a solve of its own."""
    st = by_problem.get((p.request.task, p.key))
    if st is not None and st.exp.name in seed_inputs:
        p.from_experiment = st.exp.name
        return client.submit(pick_optimum, *seed_inputs[st.exp.name],
                             key=f"prerequisite/{p.request.task}-{p.key}-{run_id}", pure=False,
                             priority=PRIORITY_PREREQUISITE)
    return client.submit(prerequisite_task, p.request.to_dict(),
                         key=f"prerequisite/{p.request.task}-{p.key}-{run_id}", pure=False,
                         priority=PRIORITY_PREREQUISITE)


def _resumable(path: Path, request: PlanRequest) -> bool:
    return path.is_file() and record_from_file(path, 0)["success"] and same_problem(path, request)


def _resumed_result(record: dict[str, Any], path: Path) -> TaskResult:
    from traj_gen.trajectory import Trajectory

    return TaskResult(record, Trajectory.load(path))


# ----- collecting results, on the client ----------------------------------------------------

def _drain(client: Any, tasks: dict[str, _Task], own: Sequence[_Prereq],
           states: dict[str, _ExpState], out_root: Path, lib: Any,
           log: Callable[[str], None], progress: bool, poll_s: float, dashboard: str) -> int:
    """Write each task's result as it finishes, until none is left; the number failed."""
    from tqdm import tqdm

    pending = dict(tasks)
    own_pending = {p.node.key: p for p in own}
    failed = 0
    bar = tqdm(total=len(tasks), unit="task", disable=not progress, dynamic_ncols=True,
               desc="grid", file=sys.stderr)
    say = bar.write if progress else log
    if progress and dashboard:
        bar.write(f"Dask dashboard: {dashboard}")
    try:
        while pending or own_pending:
            for key, p in list(own_pending.items()):
                if p.node.done():
                    own_pending.pop(key)
                    _store_prerequisite(p, out_root, lib, say)
            done = [t for t in pending.values() if t.future.done()]
            for t in done:
                pending.pop(t.future.key)
                st = states[t.experiment]
                rec = _collect(t, st, lib)
                st.records[t.seed] = rec
                _write_index(st)
                failed += not rec["success"]
                _say_record(t.experiment, rec, say)
                bar.update(1)
            running = _running(client, pending)
            bar.set_postfix(done=bar.n - failed, running=running, failed=failed, refresh=False)
            bar.refresh()
            if pending or own_pending:
                time.sleep(poll_s)
    finally:
        bar.close()
    return failed


def _collect(t: _Task, st: _ExpState, lib: Any) -> dict[str, Any]:
    """The task's record, its seed file written (atomic) and recorded into the library."""
    try:
        res: TaskResult = t.future.result()
    except Exception as exc:  # a raising task or a lost one: record, go on
        reason = f"{type(exc).__name__}: {exc}"
        if t.prereqs and any(p.node.status == "error" for p in t.prereqs):
            reason = f"prerequisite {t.prereqs[0].source} failed: {reason}"
        return {"seed": t.seed, "success": False, "file": None, "wall_time_s": 0.0,
                "stages": [], "failed_checks": [], "message": reason}
    finally:
        t.future.release()
    rec = dict(res.record)
    keep_result(rec, res.traj, t.out_file)  # Trajectory.save: temp file + rename
    if res.traj is not None:
        if lib is not None and res.traj.success:
            req = PlanRequest.from_dict({k: v for k, v in res.traj.request.items()
                                         if k in PlanRequest.__dataclass_fields__})
            rec["library_file"] = str(record(lib, res.traj, req, namespace="/grid",
                                             wall_time=rec.get("wall_time_s")))
        if st.prereqs and st.request.extras.get("apex") is None:
            # The index names the apex the seeds were solved from (the first result's).
            st.request = replace(st.request, extras={**st.request.extras,
                                                     "apex": res.traj.request["extras"]["apex"]})
    return rec


def _store_prerequisite(p: _Prereq, out_root: Path, lib: Any, say: Callable[[str], None]) -> None:
    """A prerequisite solved by its own task, kept where the next run looks for it."""
    try:
        res: TaskResult = p.node.result()
    except Exception as exc:
        say(f"prerequisite {p.source}: FAILED: {type(exc).__name__}: {exc}")
        return
    if not res.ok:
        say(f"prerequisite {p.source}: FAILED: {res.record.get('message')}")
        return
    path = out_root / "prerequisites" / f"{p.request.task}_{p.key}.npz"
    path.parent.mkdir(parents=True, exist_ok=True)
    res.traj.save(path)
    p.found_at = str(path)
    if lib is not None:
        record(lib, res.traj, p.request, namespace="/grid",
               wall_time=res.record.get("wall_time_s"))
    say(f"prerequisite {p.source}: solved on {res.record['solved_on']['worker'] or 'local'} "
        f"in {res.record['wall_time_s']:.1f} s -> {path}")


def _running(client: Any, pending: dict[str, _Task]) -> int:
    try:
        processing = client.processing()
    except Exception:  # the display must not end the grid
        return 0
    return sum(1 for keys in processing.values() for k in keys if k in pending)


def _say_record(name: str, r: dict[str, Any], say: Callable[[str], None]) -> None:
    where = (r.get("solved_on") or {}).get("worker") or "?"
    if r["success"]:
        say(f"{name} seed {r['seed']}: success, objective {r['objective']:.6g}, wall "
            f"{r['wall_time_s']:.1f} s on {where}")
    else:
        say(f"{name} seed {r['seed']}: FAILED: {r.get('message') or r.get('failed_checks')}")


def _write_index(st: _ExpState) -> dict[str, Any]:
    records = [st.records[s] for s in sorted(st.records)]
    pre_info = [{"task": p.request.task, "request_key": p.key, "found_at": p.found_at,
                 "from_experiment": p.from_experiment} for p in st.prereqs]
    from traj_gen.errors import InvalidRequest

    try:
        key = request_key(st.request)
    except InvalidRequest:  # the apex never came (its prerequisite failed): no problem key
        key = ""
    index = build_index(st.exp, st.request, records, pre_info, time.monotonic() - st.t0,
                        workers=st.workers, key=key)
    index["scheduler"] = "dask"
    _write_json(st.out / "results.json", index)
    return index


def _write_json(path: Path, data: dict[str, Any]) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(data, indent=1, default=str))
    os.replace(tmp, path)
