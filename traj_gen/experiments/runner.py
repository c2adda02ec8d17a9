"""Multi-seed experiments on this machine: resolve a preset's prerequisites, run its seeds,
keep every result in its folder (experiments/records.py).

    from traj_gen.experiments.presets import load_experiment
    from traj_gen.experiments.runner import run_experiment
    index = run_experiment(load_experiment("biped_steady_2ms"), "results/biped_steady_2ms")

Thesis 3.2.6 / 6.3: k random seeds per experiment (5), each its own epsilon ladder; a failed
seed is recorded, not replaced by another seed. With ``workers > 1`` the seeds run on an
embedded Dask LocalCluster through the grid (experiments/grid.py), the machinery
``traj-gen run`` sends whole grids through.

Prerequisites (the steady-state apex of accel/decel/turn) are resolved once, before the
seeds, by a resolver (PlanRequest -> Trajectory): ``default_resolver`` is
``planning.prerequisites.resolve_prerequisite`` looking in the output folder's
``prerequisites/``, the sibling experiment folders (a results.json of the same problem, its
optimum) and the library, else solving it and keeping it in all three. The apex is then
written into the experiment request's ``extras["apex"]``, so each seed's request (and its
saved metadata) is self-contained. ``extras["apex_from"]`` in the preset bypasses this.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

from traj_gen.errors import InvalidRequest
from traj_gen.experiments.presets import Experiment
from traj_gen.experiments.records import (
    build_index,
    folder_lookup,
    keep_prerequisite,
    kept_failure_line,
    log_record,
    other_seeds,
    record_from_file,
    recorded_failures,
    same_problem,
)
from traj_gen.experiments.seeds import solve_seed
from traj_gen.io.library import Library
from traj_gen.planning.keys import request_key
from traj_gen.planning.prerequisites import (
    attach_prerequisites,
    resolve_prerequisite,
    solve_label,
)
from traj_gen.planning.progress import heartbeat_printer, stage_printer
from traj_gen.planning.serve import serve
from traj_gen.request import PlanRequest
from traj_gen.tasks import validate_request
from traj_gen.trajectory import Trajectory

Resolver = Callable[[PlanRequest], Trajectory]


def default_resolver(search: Sequence[str | Path] = (), library: str | Path | None = None,
                     save_to: str | Path | None = None,
                     log: Callable[[str], None] = print) -> Resolver:
    """PlanRequest -> Trajectory: ``resolve_prerequisite`` over these stores, solving through
    ``serve`` (stages logged as "[prereq]") and logging where it came from."""

    def solve(request: PlanRequest) -> Trajectory:
        printer = stage_printer("prereq", time.monotonic(), log)
        return serve(request, progress=lambda stage, _solve: printer(stage),
                     heartbeat=heartbeat_printer("prereq", log)).trajectory

    def resolve(request: PlanRequest) -> Trajectory:
        found = resolve_prerequisite(
            request, solve, Library(library) if library is not None else None,
            lookup=folder_lookup(search) if search else None,
            keep=keep_prerequisite(save_to) if save_to is not None else None, log=log)
        log(f"{solve_label(request)}: {found.note}")
        return found.traj

    return resolve


def run_experiment(exp: Experiment, out_dir: str | Path, *, seeds: Sequence[int] | None = None,
                   nodes: int | None = None, final_eps: float | None = None,
                   workers: int | None = None, resolver: Resolver | None = None,
                   resume: bool = False, retry_failed: bool = False,
                   log: Callable[[str], None] = print) -> dict[str, Any]:
    """Run every seed of ``exp`` into ``out_dir``; return (and write) the results.json index.
    ``resume``: solved seeds are read back, and failures recorded there are kept
    (recorded_failures) unless ``retry_failed``; the results of seeds not asked for this
    time stay in the index (other_seeds)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    request = exp.request
    changes: dict[str, Any] = {}
    if seeds is not None:
        changes["seeds"] = list(seeds)
    if nodes is not None:
        changes["nodes"] = int(nodes)
    if final_eps is not None:
        changes["final_eps"] = float(final_eps)
    request = replace(request, **changes)

    t_start = time.monotonic()
    prereqs = exp.prerequisites(request)
    resolver = resolver or default_resolver(search=[out, out.parent], save_to=out, log=log)
    pre_info, pre_trajs = [], []
    for pre in prereqs:
        t0 = time.monotonic()
        traj = resolver(pre)
        pre_trajs.append(traj)
        pre_info.append({"task": pre.task, "request_key": request_key(pre),
                         "seed_used": (traj.request or {}).get("seed_used"),
                         "resolve_time_s": time.monotonic() - t0,
                         "solve_time_s": (traj.request or {}).get("elapsed_s")})
    request = attach_prerequisites(request, pre_trajs,
                                   [f"{p['task']}:{p['request_key']}" for p in pre_info])
    validate_request(request)

    jobs = {s: replace(request, seeds=[s], max_seed_attempts=1).to_dict() for s in request.seeds}
    n_workers = workers or min(2, os.cpu_count() or 1)
    if n_workers < 1:
        raise InvalidRequest("workers", f"must be at least 1, got {n_workers}")
    log(f"{exp.name}: {request.task} v = {request.target_speed} turn = {request.turn_angle} "
        f"N = {request.nodes} final eps = {request.final_eps:g}, seeds {request.seeds}, "
        f"{n_workers} worker(s)")
    records = []
    if resume:  # seeds already solved into out/ (same problem) are read back, not re-solved
        for s in [s for s in jobs if (out / f"seed_{s}.npz").is_file()]:
            rec = record_from_file(out / f"seed_{s}.npz", s)
            if rec["success"] and same_problem(out / f"seed_{s}.npz", request):
                records.append(rec)
                jobs.pop(s)
                log(f"seed {s}: resumed from {out / f'seed_{s}.npz'}")
        failures = {} if retry_failed else recorded_failures(out, request)
        for s in [s for s in failures if s in jobs]:
            records.append(failures[s])
            jobs.pop(s)
            log(kept_failure_line(s, failures[s]))
        for rec in other_seeds(out, request):
            records.append(rec)
            log(f"seed {rec['seed']}: kept from an earlier run (not asked for this time)")
    if n_workers <= 1 or len(jobs) <= 1:
        for s, data in jobs.items():
            records.append(solve_seed(data, str(out / f"seed_{s}.npz")))
            log_record(records[-1], log)
    else:  # in parallel: the grid's machinery on an embedded LocalCluster (experiments/grid.py)
        from traj_gen.experiments.cluster import local_client
        from traj_gen.experiments.grid import run_grid

        todo = replace(exp, request=replace(request, seeds=list(jobs)))
        with local_client(n_workers) as (client, label):
            summary = run_grid([todo], out, client, out_dirs={exp.name: out}, log=log,
                               progress=False, cluster_label=label)
        records += summary["experiments"][exp.name]["seeds"]
    records.sort(key=lambda r: r["seed"])
    index = build_index(exp, request, records, pre_info, time.monotonic() - t_start, n_workers)
    (out / "results.json").write_text(json.dumps(index, indent=1, default=str))
    log(f"{exp.name}: {index['success_count']}/{len(records)} seeds succeeded; optimum seed "
        f"{index['optimum_seed']}; wall {index['wall_time_s']:.1f} s -> {out / 'results.json'}")
    return index
