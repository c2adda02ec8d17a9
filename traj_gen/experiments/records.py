"""An experiment's folder: one ``seed_<k>.npz`` per seed beside ``results.json``, the index
of its seeds (success, objective, wall time, stages), and ``prerequisites/``.

Every result is saved (failed seeds too when they produced a trajectory that failed
verification); the lowest final objective among the successes is marked the optimum. A
seed's stage checkpoint (``seed_<k>.checkpoint``) lives beside it while it solves. Only the
process that runs the experiment (the grid's client) writes here.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

from traj_gen.errors import InvalidRequest
from traj_gen.experiments.presets import Experiment
from traj_gen.planning.keys import request_key
from traj_gen.request import PlanRequest
from traj_gen.trajectory import Trajectory


def find_solved(request: PlanRequest, folders: Sequence[str | Path]) -> Path | None:
    """An already solved trajectory for ``request``: a prerequisites/ file or the optimum of
    an experiment folder (``results.json``) whose request poses the same problem."""
    key = request_key(request)
    for folder in folders:
        folder = Path(folder)
        direct = folder / "prerequisites" / f"{request.task}_{key}.npz"
        if direct.is_file():
            return direct
        for index_path in [*sorted(folder.glob("*/results.json")), folder / "results.json"]:
            try:
                index = json.loads(index_path.read_text())
            except (OSError, ValueError):
                continue
            if index.get("request_key") == key and index.get("optimum_file"):
                path = index_path.parent / index["optimum_file"]
                if path.is_file():
                    return path
    return None


def folder_lookup(folders: Sequence[str | Path]) -> Callable[[PlanRequest], Path | None]:
    """``find_solved`` over ``folders``: a prerequisite lookup (planning.prerequisites)."""
    return lambda request: find_solved(request, folders)


def keep_prerequisite(out: str | Path) -> Callable[[PlanRequest, Trajectory], Path]:
    """Saves a solved prerequisite under ``out/prerequisites/``, where ``find_solved`` looks
    first: a prerequisite keep (planning.prerequisites)."""

    def keep(request: PlanRequest, traj: Trajectory) -> Path:
        path = Path(out) / "prerequisites" / f"{request.task}_{request_key(request)}.npz"
        path.parent.mkdir(parents=True, exist_ok=True)
        return traj.save(path)

    return keep


def checkpoint_path(out_file: str | Path) -> Path:
    """Where the seed saved to ``out_file`` keeps its stage checkpoint while it solves
    (optimize/checkpoint.py): ``seed_<k>.checkpoint``, not matched by ``seed_*.npz``."""
    return Path(out_file).with_suffix(".checkpoint")


def coarse_summary(traj: Any) -> dict[str, Any] | None:
    """What the coarse start of a plan did (optimize/coarse_start.py), or None without one:
    its iterations are not among the trajectory's stages."""
    coarse = (traj.request or {}).get("coarse_start")
    if not coarse:
        return None
    return {k: coarse.get(k) for k in ("nodes", "until_eps", "fine_ladder", "used",
                                       "iterations", "wall_time_s")}


def keep_result(record: dict[str, Any], traj: Any, out_file: str | Path) -> None:
    """Save a seed's trajectory (if it has one) to ``out_file`` and name it in ``record``.
    Its stage checkpoint is dropped once it is of no more use: the seed file holds more, and
    a failure a resume keeps (kept_on_resume) would take the same path again from it. A seed
    stopped by a time limit keeps it, to go on from."""
    if traj is not None:
        traj.save(out_file)
        record["file"] = Path(out_file).name
    if traj is not None or kept_on_resume(record):
        checkpoint_path(out_file).unlink(missing_ok=True)


def kept_on_resume(record: dict[str, Any]) -> bool:
    """A failed seed's record that a resume keeps as tried (recorded_failures): the solver's
    own failure. Not a failure without a ladder (a lost task, a failed prerequisite) or one
    that hit a time limit, which depends on the limit and the machine."""
    return not record.get("success") and bool(record.get("stages")) \
        and all(st.get("status") != "time_limit" for st in record["stages"])


def _earlier_records(out: Path, request: PlanRequest) -> list[dict[str, Any]]:
    """The seed records of ``out``'s results.json when it indexes the same problem."""
    try:
        index = json.loads((out / "results.json").read_text())
    except (OSError, ValueError):
        return []
    if index.get("request_key") != request_key(request):
        return []
    return list(index.get("seeds", []))


def recorded_failures(out: Path, request: PlanRequest) -> dict[int, dict[str, Any]]:
    """Seeds of ``request`` that failed on their own in an earlier run of the same problem
    into ``out`` (its results.json), by seed (kept_on_resume). A resume keeps them as tried
    rather than solving them again: a ladder takes the same path and fails the same way."""
    return {int(r["seed"]): {**r, "resumed": True} for r in _earlier_records(out, request)
            if r.get("seed") in request.seeds and kept_on_resume(r)}


def other_seeds(out: Path, request: PlanRequest) -> list[dict[str, Any]]:
    """The results an earlier run of the same problem left in ``out`` for seeds that
    ``request`` does not ask for: its solved seed files, and the failures its results.json
    recorded. A resume of some seeds keeps them in the index, so that running seed 1 does
    not drop seed 0 from the folder's results (a failure is retried only when its seed is
    asked for again: recorded_failures)."""
    found: dict[int, dict[str, Any]] = {}
    for path in sorted(out.glob("seed_*.npz")):
        name = path.name.removeprefix("seed_").removesuffix(".npz")
        if not name.isdigit() or int(name) in request.seeds:
            continue  # not a seed file (seed_1.point.npz...), or a seed being run now
        rec = record_from_file(path, int(name))
        if rec["success"] and same_problem(path, request):
            found[int(name)] = rec
    for r in _earlier_records(out, request):
        seed = r.get("seed")
        if seed not in request.seeds and seed not in found and not r.get("success"):
            found[int(seed)] = {**r, "resumed": True}
    return [found[s] for s in sorted(found)]


def record_from_file(path: Path, seed: int) -> dict[str, Any]:
    """A results.json record rebuilt from a saved seed file (resume after an interruption);
    the wall time is the planner's own ``elapsed_s`` stored in the file."""
    traj = Trajectory.load(path)
    return {"seed": seed, "success": traj.success, "file": path.name,
            "wall_time_s": float((traj.request or {}).get("elapsed_s", float("nan"))),
            "objective": float(traj.stages[-1].objective), "duration_s": traj.duration,
            "stages": [asdict(s) for s in traj.stages],
            "iterations": int(sum(s.iterations for s in traj.stages)),
            "coarse_start": coarse_summary(traj),
            "failed_checks": list(traj.verification.get("failed", [])), "resumed": True}


def same_problem(path: Path, request: PlanRequest) -> bool:
    """Does the seed file at ``path`` solve the problem ``request`` poses (``request_key``)?"""
    saved = dict(Trajectory.load(path).request or {})
    fields = {k: saved[k] for k in PlanRequest.__dataclass_fields__ if k in saved}
    params = saved.get("task_params") or {}
    if params.get("apex_q") and params.get("apex_dq"):
        # The apex the seed was solved from, as numbers: its apex_from file need not exist
        # here (a committed result checked out elsewhere).
        extras = {k: v for k, v in (fields.get("extras") or {}).items() if k != "apex_from"}
        extras["apex"] = {"q": params["apex_q"], "dq": params["apex_dq"],
                          "source": params.get("apex_source", "")}
        fields["extras"] = extras
    try:
        return request_key(PlanRequest.from_dict(fields)) == request_key(request)
    except InvalidRequest:
        return False


def kept_failure_line(seed: int, record: dict[str, Any]) -> str:
    """The log line of a failure a resume keeps (recorded_failures)."""
    reason = record.get("message") or f"failed checks {record.get('failed_checks')}"
    return (f"seed {seed}: failed in an earlier run ({reason}); kept as tried, not solved "
            "again (--retry-failed solves it again)")


def log_record(r: dict[str, Any], log: Callable[[str], None]) -> None:
    if r["success"]:
        log(f"seed {r['seed']}: success, objective {r['objective']:.6g}, duration "
            f"{r['duration_s']:.4f} s, wall {r['wall_time_s']:.1f} s")
    else:
        log(f"seed {r['seed']}: FAILED after {r.get('wall_time_s', 0):.1f} s: "
            f"{r.get('message', r.get('failed_checks'))}")


def build_index(exp: Experiment, request: PlanRequest, records: list[dict[str, Any]],
                prerequisites: list[dict[str, Any]], wall: float, workers: int,
                key: str | None = None) -> dict[str, Any]:
    """The results.json index; ``key`` is the request_key when the caller has it already
    (None: computed from ``request``)."""
    ok = [r for r in records if r["success"]]
    best = min(ok, key=lambda r: r["objective"]) if ok else None
    for r in records:
        r["optimum"] = best is not None and r["seed"] == best["seed"]
    req = request.to_dict()
    apex = (req.get("extras") or {}).get("apex")
    if apex:  # keep the index readable: the apex is in every seed file's metadata anyway
        req["extras"] = {**req["extras"], "apex": {"source": apex.get("source", "")}}
    return {"experiment": exp.name, "preset": exp.source, "thesis": exp.thesis,
            "description": exp.description, "request": req,
            "request_key": request_key(request) if key is None else key,
            "prerequisites": prerequisites,
            "seeds": records, "success_count": len(ok), "seed_count": len(records),
            "optimum_seed": best["seed"] if best else None,
            "optimum_file": best["file"] if best else None,
            "wall_time_s": wall, "workers": workers,
            "machine": {"cpus": os.cpu_count(),
                        "omp_num_threads": os.environ.get("OMP_NUM_THREADS")}}
