"""One benchmark job in a fresh process: ``python -m bench.worker SPEC.json OUT.json``.

bench/run.py starts one of these per (case, backend, seed) and per model-build timing, so
timings start from a cold process, a crash or a hang is contained, and a hard timeout can
kill it. The job writes its record to OUT.json; a solve also streams one JSON line per
finished stage to OUT.json.partial, so a killed run still shows how far it got.

Job kinds (SPEC["kind"]):
  derive   SymPy derivation of a robot into an empty TRAJ_GEN_CACHE, then a cached load
  build    load_robot (cached), build_problem, problem_size, ModelIndex, CasADi prepare
           (conversion + nlpsol construction), NL writing (what pounce/ipopt pay per solve)
  solve    plan() for one seed and one backend through RecordingBackend (below)
  prereq   resolve a task's prerequisites (the steady-state apex of a turn) via
           traj_gen.experiments.runner, so the turn's seeds only load a file
A profiled solve is sampled from outside by py-spy (bench/run.py, bench/samples.py).

Timing comes from the package itself: the ladder's per-stage cap and timing statistics
(LadderConfig.stage_time_limit / timing_statistics) fill StageStats' eval / solver / linear
algebra split, and plan() returns the build phases in traj.request["timings"]. The only
extra is RecordingBackend, handed to plan(backend=...): it delegates to the real backend and
keeps each solve's result (the warm/cold fallback solves and the per-function eval split).
"""

from __future__ import annotations

import json
import math
import os
import shutil
import sys
import tempfile
import time
import traceback
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any

import yaml

_T0 = time.perf_counter()

class RecordingBackend:
    """Delegates to a real backend and records each solve (passed to plan(backend=...))."""

    def __init__(self, inner: Any) -> None:
        self.inner = inner
        self.name = inner.name
        self.calls: list[dict[str, Any]] = []

    def prepare(self, model: Any, index: Any = None) -> None:
        self.inner.prepare(model, index)

    @property
    def prepare_detail(self) -> dict[str, float]:
        return {f"{a.replace('_time', '')}_s": float(getattr(self.inner, a))
                for a in ("conversion_time", "construction_time") if hasattr(self.inner, a)}

    def solve(self, model: Any, options: Any, warm: Any = None) -> Any:
        res = self.inner.solve(model, options, warm)
        self.calls.append({
            "status": res.status, "raw_status": res.raw_status, "iterations": res.iterations,
            "wall_s": float(res.wall_time), "max_wall_time": options.max_wall_time,
            "warm_multipliers": bool(options.warm_start_multipliers),
            "solver_s": res.solver_time, "eval_s": res.eval_time,
            "linear_algebra_s": res.linear_algebra_time, "timing": dict(res.timing),
            "eval_breakdown": dict(res.eval_breakdown)})
        return res


# ----------------------------------------------------------------------------------------
# helpers


def _finite(x: Any) -> float | None:
    try:
        x = float(x)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def _sum(values: list[Any]) -> float | None:
    vals = [v for v in values if v is not None]
    return float(sum(vals)) if vals else None


def _stage_record(stage: Any, calls: list[dict[str, Any]]) -> dict[str, Any]:
    rec = asdict(stage)
    rec = {k: (bool(v) if k == "success" else v) for k, v in rec.items()}
    for k in ("objective", "constraint_violation", "eps", "wall_time"):
        rec[k] = _finite(rec[k])
    rec["calls"] = calls  # the stage's solves (2 when the cold fallback ran)
    rec["eval_s"] = rec.pop("eval_time")
    rec["solver_s"] = rec.pop("solver_time")
    rec["linear_algebra_s"] = rec.pop("linear_algebra_time")
    return rec


def _verification(report: dict[str, Any] | None) -> dict[str, Any]:
    if not report:
        return {}
    checks = {k: {"max": _finite(c.get("max")), "tol": _finite(c.get("tol")),
                  "passed": bool(c.get("passed"))}
              for k, c in (report.get("checks") or {}).items()}
    return {"passed": bool(report.get("passed")), "failed": list(report.get("failed", [])),
            "checks": checks}


def _request(spec: dict[str, Any], seeds: list[int], attempts: int) -> Any:
    from traj_gen.request import PlanRequest

    data = {**spec["request"], "seeds": seeds, "max_seed_attempts": attempts,
            "time_limit": float(spec["caps"]["run_s"]), "backend": spec.get("backend", "casadi")}
    return PlanRequest.from_dict(data)


# ----------------------------------------------------------------------------------------
# jobs


def job_derive(spec: dict[str, Any]) -> dict[str, Any]:
    tmp = tempfile.mkdtemp(prefix="traj_gen_bench_cache_")
    os.environ["TRAJ_GEN_CACHE"] = tmp
    try:
        t = time.perf_counter()
        from traj_gen.model import load_robot
        import_s = time.perf_counter() - t
        t = time.perf_counter()
        robot = load_robot(spec["robot"])
        fresh_s = time.perf_counter() - t
        fresh_stats = dict(robot.stats)
        t = time.perf_counter()
        robot = load_robot(spec["robot"])
        cached_s = time.perf_counter() - t
        return {"status": "ok", "success": True, "import_s": import_s, "fresh_load_s": fresh_s,
                "cached_load_s": cached_s, "from_cache": [fresh_stats.get("from_cache"),
                                                          robot.stats.get("from_cache")],
                "derivation_stats": fresh_stats}
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def job_build(spec: dict[str, Any]) -> dict[str, Any]:
    t = time.perf_counter()
    import pyomo.environ as pe  # noqa: F401

    from traj_gen.model import load_robot
    from traj_gen.optimize.backends import get_backend
    from traj_gen.optimize.backends.base import ModelIndex
    from traj_gen.optimize.problem_size import problem_size
    from traj_gen.planning.built_problems import build_problem
    from traj_gen.request import PlanRequest
    import_s = time.perf_counter() - t

    rec: dict[str, Any] = {"import_s": import_s}
    t = time.perf_counter()
    robot = load_robot(spec["robot"])
    rec["load_robot_s"] = time.perf_counter() - t
    rec["robot_from_cache"] = bool(robot.stats.get("from_cache"))
    fields = {k: spec[k] for k in ("robot", "task", "nodes", "friction", "mu", "target_speed",
                                   "extras") if k in spec}
    request = PlanRequest(**{**fields, "seeds": [0]})
    t = time.perf_counter()
    problem, _task, _params = build_problem(request, robot)
    rec["build_problem_s"] = time.perf_counter() - t
    t = time.perf_counter()
    index = ModelIndex.build(problem.m)  # as plan() does: one index for the tally and backend
    rec["model_index_s"] = time.perf_counter() - t
    t = time.perf_counter()
    size = dict(problem_size(problem.m, index))
    rec["problem_size_s"] = time.perf_counter() - t
    size["complementarities"] = len(problem.complementarity_constraints())
    rec["problem_size"] = size
    backend = get_backend("casadi")
    t = time.perf_counter()
    backend.prepare(problem.m, index)
    rec["casadi_prepare_s"] = time.perf_counter() - t
    rec["casadi_conversion_s"] = float(getattr(backend, "conversion_time", math.nan))
    rec["casadi_construction_s"] = float(getattr(backend, "construction_time", math.nan))
    with tempfile.TemporaryDirectory(prefix="traj_gen_bench_nl_") as tmp:
        path = Path(tmp) / "model.nl"
        t = time.perf_counter()
        problem.m.write(str(path), format="nl")
        rec["nl_write_s"] = time.perf_counter() - t
        rec["nl_bytes"] = path.stat().st_size
    rec["pyomo_total_s"] = rec["load_robot_s"] + rec["build_problem_s"]
    rec["casadi_ready_s"] = rec["pyomo_total_s"] + rec["model_index_s"] + rec["casadi_prepare_s"]
    rec["nl_ready_s"] = rec["pyomo_total_s"] + rec["model_index_s"] + rec["nl_write_s"]
    rec.update(status="ok", success=True)
    return rec


def _candidates_to_prerequisites(spec: dict[str, Any], pre: Any) -> str | None:
    """Put the best successful benchmark run that solved ``pre`` where runner looks first."""
    from traj_gen.planning.keys import request_key

    key = request_key(pre)
    ok = [c for c in spec.get("candidates", []) if c.get("request_key") == key
          and c.get("file") and Path(c["file"]).is_file()]
    if not ok:
        return None
    best = min(ok, key=lambda c: (c.get("backend") != "casadi", c.get("objective", math.inf)))
    target = Path(spec["workdir"]) / "prerequisites" / f"{pre.task}_{key}.npz"
    target.parent.mkdir(parents=True, exist_ok=True)
    if not target.is_file():
        shutil.copyfile(best["file"], target)
    return f"{best['run']} ({best['file']})"


def job_prereq(spec: dict[str, Any]) -> dict[str, Any]:
    from traj_gen.experiments.runner import default_resolver
    from traj_gen.planning.keys import request_key
    from traj_gen.planning.prerequisites import prerequisite_requests

    seeds = list(spec["seeds"])
    request = _request(spec, seeds, len(seeds))
    pres = prerequisite_requests(request)
    out: list[dict[str, Any]] = []
    search = [spec["workdir"], *spec.get("prereq_search", [])]
    resolve = default_resolver(search=search, save_to=spec["workdir"],
                               log=lambda s: print(s, flush=True))
    for pre in pres:
        from_bench = _candidates_to_prerequisites(spec, pre)
        t = time.perf_counter()
        traj = resolve(pre)
        out.append({"task": pre.task, "request_key": request_key(pre),
                    "from_benchmark_run": from_bench, "resolve_s": time.perf_counter() - t,
                    "seed_used": (traj.request or {}).get("seed_used"),
                    "solve_s": (traj.request or {}).get("elapsed_s")})
    return {"status": "ok", "success": True, "prerequisites": out}


def _attach_prerequisites(spec: dict[str, Any], request: Any) -> tuple[Any, dict[str, Any]]:
    """Lookup only (no solving inside a timed run): runner's find_solved + attach."""
    from traj_gen.experiments.records import find_solved
    from traj_gen.planning.keys import request_key
    from traj_gen.planning.prerequisites import attach_prerequisites, prerequisite_requests
    from traj_gen.tasks.apex import load_trajectory

    pres = prerequisite_requests(request)
    if not pres:
        return request, {}
    trajs, sources = [], []
    for pre in pres:
        found = find_solved(pre, [spec["workdir"], *spec.get("prereq_search", [])])
        if found is None:
            raise LookupError(f"prerequisite {pre.task} ({request_key(pre)}) not available")
        trajs.append(load_trajectory(found))
        sources.append(f"{pre.task}:{request_key(pre)}")
    info = {"prerequisites": [{"task": p.task, "file": str(find_solved(p, [spec["workdir"],
                              *spec.get("prereq_search", [])]))} for p in pres]}
    return attach_prerequisites(request, trajs, sources), info


def job_solve(spec: dict[str, Any], partial: Path) -> dict[str, Any]:
    t = time.perf_counter()
    from traj_gen.errors import SolveFailed
    from traj_gen.model import load_robot
    from traj_gen.optimize.backends import get_backend
    from traj_gen.optimize.coarse_start import CoarseStart
    from traj_gen.optimize.ladder import LadderConfig
    from traj_gen.planning.keys import request_key
    from traj_gen.planning.planner import PlannerSettings, plan
    rec: dict[str, Any] = {"import_s": time.perf_counter() - t}

    seed = int(spec["seed"])
    request = _request(spec, [seed], 1)
    resolved = request.to_dict()
    resolved["extras"] = {k: v for k, v in (resolved.get("extras") or {}).items() if k != "apex"}
    rec["request_resolved"] = resolved
    t = time.perf_counter()
    try:
        request, info = _attach_prerequisites(spec, request)
    except LookupError as exc:
        return {**rec, "status": "skipped", "success": False, "message": str(exc)}
    rec.update(info)
    rec["prereq_load_s"] = time.perf_counter() - t
    rec["request_key"] = request_key(request)

    t = time.perf_counter()
    robot = load_robot(request.robot)
    rec["load_robot_s"] = time.perf_counter() - t

    base = PlannerSettings.load(robot=request.robot, task=request.task)
    if spec.get("settings_file"):  # a named variant (bench/settings/): its whole ladder,
        variant = yaml.safe_load(Path(spec["settings_file"]).read_text())  # and its coarse start
        base = replace(base, ladder=LadderConfig.from_dict(variant["ladder"]),
                       coarse=CoarseStart.from_dict((variant.get("seeding") or {}).get("coarse")))
    settings = replace(base, ladder=replace(base.ladder, timing_statistics=True,
                                            stage_time_limit=spec["caps"].get("stage_s")))
    backend = RecordingBackend(get_backend(request.backend))

    stages: list[dict[str, Any]] = []
    used = [0]

    def progress(stage: Any) -> None:
        calls = backend.calls[used[0]:]
        used[0] += len(calls)
        stages.append(_stage_record(stage, calls))
        with open(partial, "a") as fh:
            fh.write(json.dumps(stages[-1], default=str) + "\n")
        s = stages[-1]
        print(f"stage {s['index']} eps {s['eps']:.0e} {s['objective_name']:<10s} "
              f"{s['status']:<10s} iter {s['iterations']:5d} {s['wall_time']:.2f} s", flush=True)

    traj, failure, attempts, size, timings = None, None, [], {}, {}
    t = time.perf_counter()
    try:
        traj = plan(request, progress=progress, robot=robot, settings=settings,
                    backend=backend)
        timings = dict(traj.request.get("timings") or {})
    except SolveFailed as exc:
        failure = str(exc)
        attempts = list(exc.attempts)
        timings = dict(exc.timings)
        size = dict(exc.problem_size)
    finally:
        rec["plan_s"] = time.perf_counter() - t
    rec["timings"] = timings
    rec["prepare_s"] = timings.get("prepare_s")
    rec["prepare_detail"] = backend.prepare_detail
    rec["build_problem_s"] = timings.get("build_problem_s")
    rec["problem_size_s"] = (timings.get("problem_size_s") or 0.0) + (
        timings.get("model_index_s") or 0.0)
    if traj is not None:
        size = dict(traj.problem_size)
        rec["verification"] = _verification(traj.verification)
        rec["final_objective"] = _finite(traj.stages[-1].objective)
        rec["duration_s"] = traj.duration
        rec["success"] = bool(traj.success)
        rec["status"] = "ok" if traj.success else "failed"
        if traj.success and spec.get("save_dir"):
            path = Path(spec["save_dir"]) / f"{spec['file_stem']}.npz"
            path.parent.mkdir(parents=True, exist_ok=True)
            traj.save(path)
            rec["file"] = str(path)
    else:
        rec["success"] = False
        rec["status"] = "failed"
        rec["message"] = failure
        if attempts and attempts[0].verification:
            rec["verification"] = _verification(attempts[0].verification)
        if stages and stages[-1].get("success"):
            rec["failed_in"] = "verification"
        elif stages:
            rec["failed_in"] = f"stage {stages[-1]['index']} ({stages[-1]['status']})"
        else:
            rec["failed_in"] = "before the first stage"
    rec["problem_size"] = size
    rec["stages"] = stages
    # The coarse start (optimize/coarse_start.py) is part of the ladder's cost: its build and
    # solve are counted in ladder_s, its iterations (on N/divisor nodes) in iterations.
    coarse = (traj.request.get("coarse_start") if traj is not None else None) or {}
    rec["coarse_start"] = coarse or None
    rec["coarse_s"] = (timings.get("coarse_build_s") or 0.0) + (
        timings.get("coarse_ladder_s") or 0.0)
    rec["fine_iterations"] = int(sum(s["iterations"] for s in stages))
    rec["fine_ladder_s"] = float(sum(s["wall_time"] or 0.0 for s in stages))
    rec["iterations"] = rec["fine_iterations"] + int(coarse.get("iterations") or 0)
    rec["ladder_s"] = rec["fine_ladder_s"] + rec["coarse_s"]
    for k in ("eval_s", "solver_s", "linear_algebra_s"):
        rec[k] = _sum([s.get(k) for s in stages])
    rec["other_s"] = rec["plan_s"] - sum(v or 0.0 for v in (
        rec["build_problem_s"], rec["prepare_s"], rec["problem_size_s"], rec["ladder_s"]))
    return rec


def main(argv: list[str]) -> int:
    spec_path, out_path = Path(argv[0]), Path(argv[1])
    spec = json.loads(spec_path.read_text())
    partial = Path(str(out_path) + ".partial")
    kind = spec["kind"]
    try:
        if kind == "derive":
            rec = job_derive(spec)
        elif kind == "build":
            rec = job_build(spec)
        elif kind == "prereq":
            rec = job_prereq(spec)
        elif kind == "solve":
            rec = job_solve(spec, partial)
        else:
            raise ValueError(f"unknown job kind {kind!r}")
    except Exception as exc:  # recorded, not lost: the harness reports it as a crash
        rec = {"status": "error", "success": False, "message": f"{type(exc).__name__}: {exc}",
               "traceback": traceback.format_exc()}
    rec["process_s"] = time.perf_counter() - _T0
    tmp = out_path.with_name(out_path.name + ".tmp")
    tmp.write_text(json.dumps(rec, default=str))
    tmp.replace(out_path)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
