"""One benchmark job in a fresh process: ``python bench/worker.py SPEC.json OUT.json``.

bench/run.py starts one of these per (case, backend, seed) and per model-build timing, so
timings start from a cold process, a crash or a hang is contained, and a hard timeout can
kill it. The job writes its record to OUT.json; a solve also streams one JSON line per
finished stage to OUT.json.partial, so a killed run still shows how far it got.

Job kinds (SPEC["kind"]):
  derive   SymPy derivation of a robot into an empty TRAJ_GEN_CACHE, then a cached load
  build    load_robot (cached), build_problem, problem_size, ModelIndex, CasADi prepare
           (conversion + nlpsol construction), NL writing (what pounce/ipopt pay per solve)
  solve    plan() for one seed and one backend through TimingBackend (below)
  prereq   resolve a task's prerequisites (the steady-state apex of a turn) via
           traj_gen.runner, so the turn's seeds only load a file
A profiled solve is sampled from outside by py-spy (bench/run.py, bench/samples.py).

TimingBackend is a thin wrapper registered in this process in place of get_backend's
result: it delegates every call to the real backend and only (a) caps each stage's wall
time (SolveOptions.max_wall_time = min(remaining deadline, stage cap)), (b) asks the NL-file
backends for Ipopt's ``print_timing_statistics`` and reads their log (the embedded Ipopt
writes it to its ``output_file``), and (c) records each solve's eval / linear algebra /
solver / wall split, which the ladder does not carry into StageStats. The output_file makes
CasADi build one more nlpsol object per stage; with a time_limit set (always, here) the
per-stage max_wall_time already does that, at milliseconds each (derivatives are reused).
"""

from __future__ import annotations

import json
import math
import os
import re
import shutil
import sys
import tempfile
import time
import traceback
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

_T0 = time.perf_counter()

# ----------------------------------------------------------------------------------------
# NL-file solver logs: "Total seconds in POUNCE = x" and the timing-statistics block.

_TOTAL_RE = re.compile(r"Total seconds in (?:IPOPT|POUNCE)[^=]*=\s*([0-9.eE+-]+)")
_TIMING_RE = re.compile(r"^\s*([A-Za-z][A-Za-z ]*?)\.{2,}:\s*([0-9.eE+-]+)s?"
                        r"(?:\s*\(sys:\s*[0-9.eE+-]+\s*wall:\s*([0-9.eE+-]+)\))?", re.M)


def parse_solver_timing(text: str) -> dict[str, Any]:
    """Solver-side times from an Ipopt/POUNCE log (print_level >= 3, timing statistics on).

    ``total_s`` sums every "Total seconds in ..." line (POUNCE re-solves print one per
    attempt); ``timing`` holds the last value of each timing-statistics entry (wall time
    when Ipopt prints it); ``eval_s`` and ``linear_algebra_s`` are read from those."""
    totals = [float(x) for x in _TOTAL_RE.findall(text)]
    timing: dict[str, float] = {}
    block = text[text.find("Timing Statistics"):] if "Timing Statistics" in text else ""
    for name, value, wall in _TIMING_RE.findall(block):
        timing[name.strip()] = float(wall or value)
    eval_s = timing.get("TotalFunctionEvaluations", timing.get("Function Evaluations"))
    # Ipopt: every KKT solve (factorization, back solves, inertia corrections) is inside
    # PDSystemSolverTotal; POUNCE reports the LinearSystem* parts only.
    la: float | None = timing.get("PDSystemSolverTotal")
    if la is None:
        parts = [timing[k] for k in ("LinearSystemSymbolicFactorization",
                                     "LinearSystemFactorization", "LinearSystemBackSolve")
                 if k in timing]
        la = sum(parts) if parts else None
    return {"total_s": sum(totals) if totals else None, "attempts": len(totals),
            "eval_s": eval_s, "linear_algebra_s": la, "timing": timing}


_LOG_CAPTURE: list[str] = []


def _install_log_capture() -> None:
    """Keep the log text solverfactory_backend reads (it deletes the file afterwards)."""
    from traj_gen.optimize.backends import solverfactory_backend as sfb

    original = sfb.parse_log
    if getattr(original, "_bench_capture", False):
        return

    def capturing(text: str) -> Any:
        _LOG_CAPTURE.append(text)
        return original(text)

    capturing._bench_capture = True  # type: ignore[attr-defined]
    sfb.parse_log = capturing


class TimingBackend:
    """Delegates to a real backend; caps each stage and records its time split."""

    def __init__(self, inner: Any, stage_cap_s: float | None) -> None:
        self.inner = inner
        self.name = inner.name
        self.stage_cap_s = stage_cap_s
        self.calls: list[dict[str, Any]] = []
        self.prepare_s: float | None = None
        self.prepare_detail: dict[str, Any] = {}

    def prepare(self, model: Any) -> None:
        t = time.perf_counter()
        self.inner.prepare(model)
        self.prepare_s = time.perf_counter() - t
        for attr in ("conversion_time", "construction_time"):
            if hasattr(self.inner, attr):
                self.prepare_detail[attr.replace("_time", "_s")] = float(getattr(self.inner, attr))

    def solve(self, model: Any, options: Any, warm: Any = None) -> Any:
        cap = options.max_wall_time
        if self.stage_cap_s:
            cap = self.stage_cap_s if cap is None else min(cap, self.stage_cap_s)
        extra = dict(options.extra)
        nl_file = self.name != "casadi"
        extra.setdefault("print_timing_statistics", "yes")
        out_file = None
        if not nl_file:  # embedded Ipopt: its own output file carries the timing statistics
            fd, out_file = tempfile.mkstemp(prefix="bench_ipopt_", suffix=".txt")
            os.close(fd)
            extra.update(output_file=out_file, file_print_level=3)
        opts = replace(options, max_wall_time=cap, extra=extra)
        _LOG_CAPTURE.clear()
        try:
            res = self.inner.solve(model, opts, warm)
            ipopt_log = Path(out_file).read_text(errors="replace") if out_file else ""
        finally:
            if out_file:
                Path(out_file).unlink(missing_ok=True)
        call: dict[str, Any] = {
            "status": res.status, "raw_status": res.raw_status, "iterations": res.iterations,
            "wall_s": float(res.wall_time), "max_wall_time": cap,
            "warm_multipliers": bool(options.warm_start_multipliers)}
        if nl_file:
            log = parse_solver_timing(_LOG_CAPTURE[-1]) if _LOG_CAPTURE else {}
            call["solver_s"] = log.get("total_s")
            call["eval_s"] = log.get("eval_s") if log.get("eval_s") is not None \
                else res.eval_time
            call["linear_algebra_s"] = log.get("linear_algebra_s")
            call["solver_attempts"] = log.get("attempts")
            call["timing"] = log.get("timing", {})
        else:
            log = parse_solver_timing(ipopt_log)
            call["solver_s"] = res.solver_time
            call["eval_s"] = res.eval_time
            call["linear_algebra_s"] = log.get("linear_algebra_s")
            call["timing"] = log.get("timing", {})
            call["eval_breakdown"] = dict(res.eval_breakdown)
        self.calls.append(call)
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
    rec["calls"] = calls
    rec["eval_s"] = _sum([c.get("eval_s") for c in calls])
    rec["solver_s"] = _sum([c.get("solver_s") for c in calls])
    rec["linear_algebra_s"] = _sum([c.get("linear_algebra_s") for c in calls])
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
    from traj_gen.optimize.planner import build_problem
    from traj_gen.optimize.problem_size import problem_size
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
    size = dict(problem_size(problem.m))
    rec["problem_size_s"] = time.perf_counter() - t
    size["complementarities"] = len(problem.complementarity_constraints())
    rec["problem_size"] = size
    t = time.perf_counter()
    ModelIndex.build(problem.m)
    rec["model_index_s"] = time.perf_counter() - t
    backend = get_backend("casadi")
    t = time.perf_counter()
    backend.prepare(problem.m)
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
    rec["casadi_ready_s"] = rec["pyomo_total_s"] + rec["casadi_prepare_s"]
    rec["nl_ready_s"] = rec["pyomo_total_s"] + rec["model_index_s"] + rec["nl_write_s"]
    rec.update(status="ok", success=True)
    return rec


def _candidates_to_prerequisites(spec: dict[str, Any], pre: Any) -> str | None:
    """Put the best successful benchmark run that solved ``pre`` where runner looks first."""
    from traj_gen.runner import request_key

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
    from traj_gen.runner import (
        Experiment,
        default_resolver,
        prerequisite_requests,
        request_key,
    )

    seeds = list(spec["seeds"])
    request = _request(spec, seeds, len(seeds))
    pres = prerequisite_requests(Experiment(spec["case"], request), request)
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
    from traj_gen.runner import (
        Experiment,
        attach_prerequisites,
        find_solved,
        prerequisite_requests,
        request_key,
    )
    from traj_gen.tasks.apex import load_trajectory

    pres = prerequisite_requests(Experiment(spec["case"], request), request)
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
    import traj_gen.optimize.backends as backends_mod
    import traj_gen.optimize.planner as planner_mod
    import traj_gen.optimize.problem_size as size_mod
    from traj_gen.errors import SolveFailed
    from traj_gen.model import load_robot
    from traj_gen.runner import request_key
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

    # Register the timing wrapper and the timers (this process only).
    original_get = backends_mod.get_backend
    wrapper: dict[str, TimingBackend] = {}

    def get_backend(name: str = "auto") -> Any:
        wrapper["b"] = TimingBackend(original_get(name), spec["caps"].get("stage_s"))
        return wrapper["b"]

    original_build = planner_mod.build_problem
    original_size = size_mod.problem_size
    timers: dict[str, Any] = {}

    def build_problem(*a: Any, **k: Any) -> Any:
        t0 = time.perf_counter()
        out = original_build(*a, **k)
        timers["build_problem_s"] = time.perf_counter() - t0
        return out

    def problem_size(*a: Any, **k: Any) -> Any:
        t0 = time.perf_counter()
        out = original_size(*a, **k)
        timers["problem_size_s"] = time.perf_counter() - t0
        timers["problem_size"] = dict(out)
        return out

    backends_mod.get_backend = get_backend
    planner_mod.build_problem = build_problem
    size_mod.problem_size = problem_size
    _install_log_capture()

    stages: list[dict[str, Any]] = []
    used = [0]

    def progress(stage: Any) -> None:
        calls = wrapper["b"].calls[used[0]:] if "b" in wrapper else []
        used[0] += len(calls)
        stages.append(_stage_record(stage, calls))
        with open(partial, "a") as fh:
            fh.write(json.dumps(stages[-1], default=str) + "\n")
        s = stages[-1]
        print(f"stage {s['index']} eps {s['eps']:.0e} {s['objective_name']:<10s} "
              f"{s['status']:<10s} iter {s['iterations']:5d} {s['wall_time']:.2f} s", flush=True)

    traj, failure, attempts = None, None, []
    t = time.perf_counter()
    try:
        traj = planner_mod.plan(request, progress=progress, robot=robot)
    except SolveFailed as exc:
        failure = str(exc)
        attempts = list(getattr(exc, "attempts", []) or [])
    finally:
        rec["plan_s"] = time.perf_counter() - t
    b = wrapper.get("b")
    rec["prepare_s"] = b.prepare_s if b else None
    rec["prepare_detail"] = b.prepare_detail if b else {}
    rec["build_problem_s"] = timers.get("build_problem_s")
    rec["problem_size_s"] = timers.get("problem_size_s")
    size = dict(timers.get("problem_size") or {})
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
    rec["iterations"] = int(sum(s["iterations"] for s in stages))
    rec["ladder_s"] = float(sum(s["wall_time"] or 0.0 for s in stages))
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
