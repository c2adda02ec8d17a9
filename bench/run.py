"""The benchmark harness of traj_gen: ``make bench`` / ``make bench-quick``.

    python -m bench.run [--quick] [--jobs 1] [--resume [ID]] [--cases NAME ...]
                        [--backends casadi pounce] [--profile CASE|slowest|none]
                        [--prereq-search DIR ...] [--out-dir bench/results] [--docs PATH]
                        [--dry-run]

Runs the fixed cases of bench/cases.yaml (``full`` or, with --quick, ``quick``): every
(case, backend, seed), every model-build timing and every SymPy derivation in its own fresh
process (``python -m bench.worker``) with a hard timeout. Each finished job is appended to
``<out-dir>/<id>.jsonl`` at once (id = <date>-<commit>[-quick]), so an interrupted run keeps
what it measured and ``--resume`` skips the jobs already there. At the end the runs are
summarised into ``<out-dir>/<id>.json`` and rendered by bench/benchmark_page.py into the
markdown summary (docs/benchmarks.md for the full run; <out-dir>/<id>.md for --quick unless
--docs).

Timings are cleanest with --jobs 1 (the default): a second job shares the two cores.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import math
import os
import platform
import shlex
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import yaml

BENCH = Path(__file__).resolve().parent
ROOT = BENCH.parent
if not __package__:
    # Run as a script (`python bench/run.py`, as test/test_bench_harness.py does): put the
    # checkout's root where `python -m bench.run` puts it, so `bench` is this package.
    sys.path.insert(0, str(ROOT))

from bench import benchmark_page, calibration, samples  # noqa: E402

WORKER = ["-m", "bench.worker"]  # run with cwd=ROOT and ROOT on PYTHONPATH
PACKAGES = ("casadi", "pyomo", "sympy", "numpy", "scipy", "pounce-solver", "pyomo-pounce",
            "pyyaml")
_print_lock = threading.Lock()


def log(msg: str) -> None:
    with _print_lock:
        print(msg, flush=True)


# ----------------------------------------------------------------------------------------
# machine, commit


def git_commit() -> tuple[str, bool]:
    """(short commit, dirty) without touching the repository (no index refresh)."""
    env = {**os.environ, "GIT_OPTIONAL_LOCKS": "0"}
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, env=env,
                                capture_output=True, text=True, check=True).stdout.strip()
        status = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                                cwd=ROOT, env=env, capture_output=True, text=True).stdout
        return commit, bool(status.strip())
    except (OSError, subprocess.CalledProcessError):
        return "nogit", False


def machine_info() -> dict[str, Any]:
    from traj_gen.experiments.grid import package_versions

    cpu = platform.processor() or ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    mem = None
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemTotal"):
                mem = round(int(line.split()[1]) / 2**20, 1)
    except OSError:
        pass
    versions = package_versions(PACKAGES)
    return {"nproc": os.cpu_count(), "cpu_model": cpu, "mem_gib": mem,
            "python": platform.python_version(), "platform": platform.platform(),
            "packages": versions, "loadavg_start": _loadavg(),
            "reference_start": _reference(),
            "env": {k: os.environ.get(k) for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS")}}


def _reference() -> dict[str, Any] | None:
    """The host's speed on a fixed NLP (bench/calibration.py); None if it cannot run."""
    try:
        return calibration.reference_solve()
    except Exception as exc:  # the benchmark goes on without it, and says why
        return {"error": f"{type(exc).__name__}: {exc}"}


def _loadavg() -> list[float] | None:
    try:
        return [round(x, 2) for x in os.getloadavg()]
    except OSError:
        return None


# ----------------------------------------------------------------------------------------
# the plan: jobs from cases.yaml


def load_config(quick: bool, path: str | Path | None = None) -> dict[str, Any]:
    data = yaml.safe_load(Path(path or BENCH / "cases.yaml").read_text())
    cfg = dict(data["quick" if quick else "full"])
    cfg["targets"] = dict(data.get("targets") or {})
    cfg["mode"] = "quick" if quick else "full"
    return cfg


def resolve_backends(wanted: Any) -> list[str]:
    from traj_gen.optimize.backends import available_backends

    avail = [b for b in available_backends() if b != "auto"]
    if wanted in (None, "all"):
        return ["casadi", *[b for b in avail if b != "casadi"]] if "casadi" in avail else avail
    return [b for b in wanted if b in avail]


def has_prerequisites(request: dict[str, Any]) -> bool:
    """True if the task needs another solve first (a turn: the steady-state apex)."""
    from traj_gen.request import PlanRequest
    from traj_gen.tasks import get_task

    make = getattr(get_task(request["task"]), "prerequisites", None)
    return bool(make is not None and make(PlanRequest.from_dict(request)))


def safe(key: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in key)


def plan_jobs(cfg: dict[str, Any], args: argparse.Namespace, workdir: Path
              ) -> tuple[list[list[dict[str, Any]]], dict[str, Any]]:
    """Phases of job specs (a phase starts when the previous one is done) and the caps."""
    backends = resolve_backends(args.backends or cfg.get("backends", "all"))
    caps = cfg["caps"]
    build_caps = {"stage_s": None, "run_s": None, "hard_s": 900.0 if cfg["mode"] == "full"
                  else 120.0}
    setup: list[dict[str, Any]] = []
    for robot in ([] if args.only_solves else cfg.get("derive", [])):
        setup.append({"kind": "derive", "key": f"derive:{robot}", "robot": robot,
                      "caps": build_caps})
    for b in ([] if args.only_solves else cfg.get("build", [])):
        for friction in b.get("frictions", ["cone"]):
            for rep in range(int(b.get("repeats", 1))):
                spec = {k: v for k, v in b.items() if k not in ("frictions", "repeats")}
                key = f"build:{b['robot']}:N{b['nodes']}:{friction}:{rep}"
                setup.append({**spec, "kind": "build", "key": key, "friction": friction,
                              "rep": rep, "caps": build_caps})
    variants = list(args.settings or ["default"])
    settings_files = {v: settings_file(v) for v in variants if v != "default"}
    first, prereq, after = [], [], []
    selected = [c for c in cfg["cases"] if not args.cases or c["name"] in args.cases]
    for case in selected:
        case_caps = caps[case["caps"]] if isinstance(case["caps"], str) else case["caps"]
        case_backends = [b for b in (case.get("backends") or backends) if b in backends]
        seeds = args.seeds if args.seeds else case["seeds"]
        needs = has_prerequisites(case["request"])
        common = {"case": case["name"], "group": case.get("group"),
                  "request": case["request"], "caps": case_caps, "workdir": str(workdir),
                  "prereq_search": [str(Path(p).resolve()) for p in args.prereq_search]}
        if needs:
            prereq.append({**common, "kind": "prereq", "key": f"prereq:{case['name']}",
                           "seeds": seeds})
        for backend in case_backends:
            for seed in (seeds if args.seeds else
                         (case.get("backend_seeds") or {}).get(backend, seeds)):
                for variant in variants:
                    label = backend if variant == "default" else f"{backend}@{variant}"
                    key = f"solve:{case['name']}:{label}:{seed}"
                    job = {**common, "kind": "solve", "key": key, "backend": backend,
                           "seed": int(seed), "save_dir": str(workdir / "traj"),
                           "file_stem": safe(key)}
                    if variant != "default":
                        job.update(variant=variant, settings_file=str(settings_files[variant]))
                    (after if needs else first).append(job)
    mark_sampled(cfg, args, first + after)
    phases = [setup + first, prereq, after]
    return [p for p in phases if p], {"backends": backends, "build": build_caps, **caps}


def settings_file(variant: str) -> Path:
    """bench/settings/<variant>.yaml: a whole ladder section to run the cases with."""
    path = BENCH / "settings" / f"{variant}.yaml"
    if not path.is_file():
        known = sorted(p.stem for p in (BENCH / "settings").glob("*.yaml"))
        raise SystemExit(f"--settings: no {path}; allowed: default, {', '.join(known)}")
    return path


def profile_choice(cfg: dict[str, Any], args: argparse.Namespace
                   ) -> tuple[str | None, dict[str, Any]]:
    """(case name, 'slowest' or None; request overrides) of the profile setting."""
    choice = args.profile if args.profile is not None else cfg.get("profile", "none")
    if choice in (None, "none"):
        return None, {}
    if isinstance(choice, dict):
        return choice["case"], {k: v for k, v in choice.items() if k != "case"}
    return str(choice), {}


def mark_sampled(cfg: dict[str, Any], args: argparse.Namespace,
                 jobs: list[dict[str, Any]]) -> None:
    """A named profile case without overrides is sampled in its first casadi seed's own run.

    py-spy samples from outside the process, so that run still counts; no extra run needed.
    """
    case, overrides = profile_choice(cfg, args)
    if case in (None, "slowest") or overrides:
        return
    for job in jobs:
        if job["case"] == case and job["backend"] == "casadi":
            job["sampled"] = True
            return


def profile_job(cfg: dict[str, Any], args: argparse.Namespace, runs: list[dict[str, Any]],
                workdir: Path) -> dict[str, Any] | None:
    """The extra sampled run of --profile slowest, or of a case with request overrides."""
    choice, overrides = profile_choice(cfg, args)
    if choice is None or any(r.get("sampled") for r in runs):
        return None
    if choice == "slowest":
        choice = benchmark_page.slowest_case(runs)
        if choice is None:
            return None
    case = next((c for c in cfg["cases"] if c["name"] == choice), None)
    if case is None:
        raise SystemExit(f"--profile: no case {choice!r} in the {cfg['mode']} set")
    caps = cfg["caps"][case["caps"]] if isinstance(case["caps"], str) else case["caps"]
    request = {**case["request"], **overrides}
    seed = int(case["seeds"][0])
    backend = "casadi"
    return {"kind": "solve", "profile": True, "key": f"profile:{case['name']}:{backend}:{seed}",
            "case": case["name"], "group": case.get("group"), "request": request,
            "caps": caps, "backend": backend, "seed": seed, "workdir": str(workdir),
            "prereq_search": [str(Path(p).resolve()) for p in args.prereq_search],
            "overrides": overrides}


# ----------------------------------------------------------------------------------------
# running one job


class Runner:
    def __init__(self, workdir: Path, jsonl: Path) -> None:
        self.workdir = workdir
        self.jsonl = jsonl
        self.lock = threading.Lock()
        self.procs: dict[int, subprocess.Popen] = {}

    def candidates(self) -> list[dict[str, Any]]:
        """Successful solve runs with a saved trajectory (for prerequisites)."""
        return [{"run": r["key"], "file": r.get("file"), "request_key": r.get("request_key"),
                 "objective": r.get("final_objective"), "backend": r.get("backend")}
                for r in read_jsonl(self.jsonl) if r.get("kind") == "solve" and r.get("success")
                and r.get("file")]

    def run(self, spec: dict[str, Any]) -> dict[str, Any]:
        jobs = self.workdir / "jobs"
        logs = self.workdir / "logs"
        jobs.mkdir(parents=True, exist_ok=True)
        logs.mkdir(parents=True, exist_ok=True)
        name = safe(spec["key"])
        if spec["kind"] == "prereq":
            spec = {**spec, "candidates": self.candidates()}
        spec_path, out_path = jobs / f"{name}.json", jobs / f"{name}.out.json"
        partial = Path(str(out_path) + ".partial")
        for p in (out_path, partial):
            p.unlink(missing_ok=True)
        spec_path.write_text(json.dumps(spec, indent=1))
        hard = float(spec["caps"]["hard_s"])
        env = {**os.environ, "OMP_NUM_THREADS": os.environ.get("OMP_NUM_THREADS", "1"),
               "OPENBLAS_NUM_THREADS": os.environ.get("OPENBLAS_NUM_THREADS", "1"),
               "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
        started = dt.datetime.now().isoformat(timespec="seconds")
        head, dirty = git_commit()
        commit = head + ("-dirty" if dirty else "")
        load0 = _loadavg()
        log(f"[{started}] {spec['key']}: start (hard timeout {hard:g} s)")
        t0 = time.monotonic()
        cmd = [sys.executable, *WORKER, str(spec_path), str(out_path)]
        folded = logs / f"{name}.folded"
        if spec.get("profile") or spec.get("sampled"):
            cmd = [*sampler_command(folded), *cmd]
        with open(logs / f"{name}.log", "w") as fh:
            proc = subprocess.Popen(cmd,
                                    stdout=fh, stderr=subprocess.STDOUT, env=env, cwd=ROOT,
                                    start_new_session=True)
            with self.lock:
                self.procs[proc.pid] = proc
            timed_out = False
            try:
                proc.wait(timeout=hard)
            except subprocess.TimeoutExpired:
                timed_out = True
                kill_group(proc)
            finally:
                with self.lock:
                    self.procs.pop(proc.pid, None)
        wall = time.monotonic() - t0
        rec: dict[str, Any]
        if out_path.is_file():
            rec = json.loads(out_path.read_text())
        else:
            stages = [json.loads(line) for line in partial.read_text().splitlines()
                      if line.strip()] if partial.is_file() else []
            status = "timeout" if timed_out else "crash"
            rec = {"status": status, "success": False, "stages": stages,
                   "message": (f"killed after the hard timeout of {hard:g} s" if timed_out
                               else f"process exited with code {proc.returncode} and no "
                                    f"record"),
                   "log_tail": tail(logs / f"{name}.log"),
                   "iterations": int(sum(s.get("iterations") or 0 for s in stages)),
                   "ladder_s": float(sum(s.get("wall_time") or 0.0 for s in stages))}
        if folded.is_file():
            rec["native_profile"] = samples.summarize(folded)
            rec["native_profile"]["file"] = str(folded.relative_to(self.workdir.parent))
        keep = ("kind", "key", "case", "group", "backend", "seed", "robot", "task", "nodes",
                "friction", "rep", "caps", "request", "profile", "sampled", "overrides")
        rec.update({k: spec[k] for k in keep if k in spec})
        if spec.get("variant"):  # the report tells the settings apart by this label
            rec.update(backend=f"{spec['backend']}@{spec['variant']}", variant=spec["variant"])
        rec.update(process_wall_s=wall, returncode=proc.returncode, started_at=started,
                   commit=commit,
                   loadavg_before=load0, loadavg_after=_loadavg(),
                   log=str((logs / f"{name}.log").relative_to(self.workdir.parent)))
        if rec.get("success") or rec.get("status") == "ok":
            out_path.unlink(missing_ok=True)
            partial.unlink(missing_ok=True)
        append_jsonl(self.jsonl, rec)
        extra = f", ladder {rec['ladder_s']:.1f} s" if rec.get("ladder_s") is not None else ""
        log(f"{spec['key']}: {rec.get('status')} in {wall:.1f} s{extra}"
            + (f" - {rec.get('message')}" if rec.get("message") else ""))
        return rec

    def kill_all(self) -> None:
        with self.lock:
            procs = list(self.procs.values())
        for proc in procs:
            kill_group(proc)


SAMPLE_RATE_HZ = 20  # py-spy pauses the process to unwind native stacks: keep it rare


def sampler_command(folded: Path) -> list[str]:
    """``py-spy record --native`` writing folded stacks to FOLDED, then the job's command."""
    exe = shutil.which("py-spy", path=os.pathsep.join([str(Path(sys.executable).parent),
                                                       os.environ.get("PATH", "")]))
    if exe is None:
        raise SystemExit("py-spy is not installed in this environment: run `make setup` "
                         "(it is pinned in requirements.txt), or use --profile none")
    return [exe, "record", "--native", "--rate", str(SAMPLE_RATE_HZ), "--format", "raw",
            "--output", str(folded), "--"]


def kill_group(proc: subprocess.Popen) -> None:
    """SIGTERM the job's own process group (it was started in a new session), then SIGKILL."""
    for sig, wait in ((signal.SIGTERM, 10.0), (signal.SIGKILL, 5.0)):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            return
        try:
            proc.wait(timeout=wait)
            return
        except subprocess.TimeoutExpired:
            continue


def tail(path: Path, n: int = 15) -> str:
    try:
        return "\n".join(path.read_text(errors="replace").splitlines()[-n:])
    except OSError:
        return ""


def read_jsonl(path: Path) -> list[dict[str, Any]]:
    if not path.is_file():
        return []
    out = []
    for line in path.read_text().splitlines():
        if line.strip():
            try:
                out.append(json.loads(line))
            except ValueError:  # a line cut short by a crash of the harness itself
                continue
    return out


def append_jsonl(path: Path, rec: dict[str, Any]) -> None:
    with open(path, "a") as fh:
        fh.write(json.dumps(clean(rec)) + "\n")
        fh.flush()
        os.fsync(fh.fileno())


def clean(value: Any) -> Any:
    """JSON-safe: NaN/inf -> None, numpy scalars -> Python."""
    if isinstance(value, dict):
        return {str(k): clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [clean(v) for v in value]
    if hasattr(value, "item") and not isinstance(value, (str, bytes)):
        try:
            value = value.item()
        except (TypeError, ValueError):
            return str(value)
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if value is None or isinstance(value, (str, int, float, bool)):
        return value
    return str(value)


def run_phase(runner: Runner, jobs: list[dict[str, Any]], n_jobs: int,
              on_done: Callable[[dict[str, Any]], None] | None = None) -> None:
    if n_jobs <= 1:
        for job in jobs:
            rec = runner.run(job)
            if on_done:
                on_done(rec)
        return
    with ThreadPoolExecutor(max_workers=n_jobs) as pool:
        for rec in pool.map(runner.run, jobs):
            if on_done:
                on_done(rec)


# ----------------------------------------------------------------------------------------


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="the quick set (checks the harness)")
    p.add_argument("--jobs", type=int, default=1, help="parallel jobs (default 1: clean timing)")
    p.add_argument("--resume", nargs="?", const="latest", default=None, metavar="ID",
                   help="continue a run (its <id>.jsonl); default: the latest for this commit")
    p.add_argument("--cases", nargs="+", help="only these cases (names in cases.yaml)")
    p.add_argument("--backends", nargs="+", help="only these backends")
    p.add_argument("--seeds", nargs="+", type=int, help="override every case's seeds")
    p.add_argument("--settings", nargs="+", metavar="VARIANT",
                   help="solver settings to run each case with: 'default' (config/solver.yaml)"
                        " and/or a bench/settings/<VARIANT>.yaml, e.g. legacy (default: default)")
    p.add_argument("--profile", help="CASE, 'slowest' or 'none' (default: cases.yaml)")
    p.add_argument("--only-solves", action="store_true",
                   help="skip the derivation and model-build timings (the cases' solves only)")
    p.add_argument("--prereq-search", nargs="*", default=[], metavar="DIR",
                   help="more folders where runner looks for solved prerequisites")
    p.add_argument("--out-dir", default=str(BENCH / "results"))
    p.add_argument("--config", default=None, help="cases file (default bench/cases.yaml)")
    p.add_argument("--docs", help="markdown summary (default: docs/benchmarks.md for the full "
                                  "set, <out-dir>/<id>.md for --quick)")
    p.add_argument("--dry-run", action="store_true", help="print the jobs and the time budget")
    return p.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    cfg = load_config(args.quick, args.config)
    out_dir = Path(args.out_dir).resolve()
    out_dir.mkdir(parents=True, exist_ok=True)
    commit, dirty = git_commit()
    suffix = "-quick" if args.quick else ""
    if args.resume:
        run_id = args.resume if args.resume != "latest" else latest_id(out_dir, suffix)
        if run_id is None:
            raise SystemExit(f"--resume: no {'quick' if suffix else 'full'} run in {out_dir}")
        log(f"resuming {run_id}")
    else:
        run_id = f"{dt.date.today().isoformat()}-{commit}{'-dirty' if dirty else ''}{suffix}"
    jsonl = out_dir / f"{run_id}.jsonl"
    workdir = out_dir / run_id
    if jsonl.exists() and not args.resume and not args.dry_run:
        stamp = dt.datetime.now().strftime("%H%M%S")
        jsonl.rename(jsonl.with_name(f"{jsonl.stem}.{stamp}.old.jsonl"))
        log(f"an earlier {jsonl.name} was kept as {jsonl.stem}.{stamp}.old.jsonl")

    phases, caps = plan_jobs(cfg, args, workdir)
    done = {r["key"] for r in read_jsonl(jsonl)} if args.resume else set()
    n_total = sum(len(p) for p in phases)
    budget = sum(float(j["caps"]["hard_s"]) for p in phases for j in p if j["key"] not in done)
    n_done = sum(1 for p in phases for j in p if j["key"] in done)
    log(f"run {run_id}: {n_total} jobs ({n_done} already done), backends {caps['backends']},"
        f" worst case {budget / 3600:.1f} h of hard timeouts; results -> {jsonl}")
    if args.dry_run:
        for i, phase in enumerate(phases):
            for j in phase:
                mark = " (done)" if j["key"] in done else ""
                log(f"  phase {i}: {j['key']}  caps {j['caps']}{mark}")
        return 0

    workdir.mkdir(parents=True, exist_ok=True)
    meta = {"run_id": run_id, "mode": cfg["mode"], "commit": commit, "dirty": dirty,
            "date": dt.datetime.now().isoformat(timespec="seconds"),
            "command": "python -m bench.run " + " ".join(shlex.quote(a) for a in
                                                          (argv or sys.argv[1:])),
            "jobs": args.jobs, "machine": machine_info(), "caps": caps,
            "cases": cfg["cases"], "targets": cfg["targets"], "build": cfg.get("build", [])}
    runner = Runner(workdir, jsonl)
    t_start = time.monotonic()
    try:
        for phase in phases:
            run_phase(runner, [j for j in phase if j["key"] not in done], args.jobs)
        runs = read_jsonl(jsonl)
        prof = profile_job(cfg, args, runs, workdir)
        if prof is not None and prof["key"] not in {r["key"] for r in runs}:
            runner.run(prof)
    except KeyboardInterrupt:
        runner.kill_all()
        log(f"interrupted: what finished is in {jsonl}; continue with --resume {run_id}")
        return 130
    runs = read_jsonl(jsonl)
    meta["machine"]["loadavg_end"] = _loadavg()
    meta["machine"]["reference_end"] = _reference()
    meta["commits_in_runs"] = sorted({r.get("commit") or "?" for r in runs})
    meta["harness_wall_s"] = time.monotonic() - t_start
    result = clean({"meta": meta, "runs": runs, "summary": benchmark_page.summarize(runs, meta)})
    json_path = out_dir / f"{run_id}.json"
    json_path.write_text(json.dumps(result, indent=1))
    docs = Path(args.docs) if args.docs else (
        out_dir / f"{run_id}.md" if args.quick else ROOT / "docs" / "benchmarks.md")
    benchmark_page.write_markdown(result, docs, json_path)
    log(f"wrote {json_path} and {docs} ({meta['harness_wall_s']:.0f} s)")
    return 0


def latest_id(out_dir: Path, suffix: str) -> str | None:
    """The most recent run of this mode (any commit: the lead may commit during a run)."""
    found = sorted((p for p in out_dir.glob(f"*{suffix}.jsonl")
                    if ".old" not in p.name and (suffix or not p.stem.endswith("-quick"))),
                   key=lambda p: p.stat().st_mtime)
    return found[-1].stem if found else None


if __name__ == "__main__":
    sys.exit(main())
