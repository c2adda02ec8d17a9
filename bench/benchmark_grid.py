"""The Dask grid on this machine: a small grid on 1 and 2 workers, and a projection to 64.

    python -m bench.benchmark_grid [--workers 1 2] [--out build/grid-bench] [--json FILE]
                         [--plan-times bench/results/A.json [B.json ...]] [--project-only]

1. Runs the small grid of test/test_grid.py (monopod hop N = 14, seeds 0 and 1; biped
   steady state N = 24 and the 45 deg right turn from its apex; final eps 1e-2) on an
   embedded LocalCluster of each worker count, fresh output folder each time, and reports
   wall time, the speedup and the per-plan wall times the grid recorded.
2. Projects the full thesis grid (every config/experiments/biped_*.yaml at its own N x its
   seeds, plus the Chapter 4 monopod study) on 1, 2 and 64 workers: a list schedule of
   per-plan times with the grid's dependencies (a speed's acceleration, deceleration and
   turns start when that speed's steady-state seeds are done). The per-plan times are read
   from `make bench` results (``summary.cases.<case>.casadi.plan_median_s``; later files
   override earlier ones) or a plain ``{"steady-state": s, "turn": s, ...}`` JSON, so the
   projection follows the solver as it gets faster. Tasks without a measured time take the
   nearest measured one (listed as such in the output).

The machine's load (``os.getloadavg``) is recorded before and after each run: other jobs
share the two cores, and the speedup is only as clean as the load was flat.
"""

from __future__ import annotations

import argparse
import heapq
import json
import os
import shutil
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]

SMALL = {"monopod_hop": {"nodes": 14, "seeds": [0, 1]},
         "biped_steady_2ms": {"nodes": 24, "seeds": [0]},
         "biped_turn_right45_2ms": {"nodes": 24, "seeds": [0]}}
FINAL_EPS = 1e-2
# bench/cases.yaml case names whose plan time stands for each task of the thesis grid.
CASE_OF_TASK = {"steady-state": "biped-steady-2ms", "turn": "biped-turn-right45-2ms",
                "acceleration": "biped-accel-2ms", "deceleration": "biped-decel-2ms",
                "monopod-hop": "monopod-hop-cone-mu0.2"}
# If a task has no time of its own: the closest problem (same robot, apex to apex).
STAND_IN = {"acceleration": "turn", "deceleration": "turn", "turn": "steady-state",
            "steady-state": "turn"}
MONOPOD_STUDY = 4 * 10  # Chapter 4: cone/pyramid x mu 0.2/1.0, the preset's 10 seeds each


def small_grid() -> list[Any]:
    """The small grid as experiments (casadi, final eps 1e-2, the sizes of SMALL)."""
    from traj_gen.experiments.presets import load_experiment

    exps = []
    for name, over in SMALL.items():
        exp = load_experiment(name)
        exp.request = replace(exp.request, nodes=over["nodes"], seeds=list(over["seeds"]),
                              final_eps=FINAL_EPS, backend="casadi")
        exps.append(exp)
    return exps


def run_small(workers: int, out: Path) -> dict[str, Any]:
    from traj_gen.experiments.cluster import local_client
    from traj_gen.experiments.grid import run_grid

    shutil.rmtree(out, ignore_errors=True)
    load0, t0 = os.getloadavg(), time.monotonic()
    with local_client(workers, dashboard_address=":0") as (client, label):
        summary = run_grid(small_grid(), out, client, progress=False, cluster_label=label,
                           log=lambda s: print(f"[{workers}w] {s}", flush=True))
    wall = time.monotonic() - t0
    plans = {f"{name}/seed_{r['seed']}": {"wall_s": r.get("wall_time_s"),
                                          "success": r["success"],
                                          "worker": (r.get("solved_on") or {}).get("worker")}
             for name, index in summary["experiments"].items() for r in index["seeds"]}
    return {"workers": workers, "wall_s": wall, "grid_wall_s": summary["wall_time_s"],
            "failed": summary["failed"], "tasks": summary["tasks"], "plans": plans,
            "loadavg_before": load0, "loadavg_after": os.getloadavg()}


# ----- projection ---------------------------------------------------------------------------

def read_plan_times(paths: list[Path]) -> dict[str, float]:
    """task -> s per plan, from `make bench` result files or plain {task: s} files."""
    times: dict[str, float] = {}
    for path in paths:
        data = json.loads(path.read_text())
        cases = (data.get("summary") or {}).get("cases")
        if cases is None:
            times.update({k: float(v) for k, v in data.items()})
            continue
        for task, case in CASE_OF_TASK.items():
            s = ((cases.get(case) or {}).get("casadi") or {}).get("plan_median_s")
            if s:
                times[task] = float(s)
    if not times:
        raise SystemExit(f"no per-plan time in {[str(p) for p in paths]}; expected "
                         f"summary.cases.<{'|'.join(CASE_OF_TASK.values())}>.casadi"
                         ".plan_median_s or a {{task: seconds}} mapping")
    return times


def thesis_plans(times: dict[str, float]) -> tuple[list[dict[str, Any]], list[str]]:
    """Every plan of the thesis grid with its time and the steady-state group it waits for."""
    from traj_gen.experiments.presets import PRESET_DIR, load_experiment

    notes, plans = [], []

    def time_of(task: str, nodes: int) -> float:
        if task not in times:
            stand = STAND_IN.get(task)
            if stand not in times:
                raise SystemExit(f"no plan time for {task!r} nor its stand-in {stand!r}")
            notes.append(f"{task}: no time of its own, the {stand} time stands in")
            times[task] = times[stand]
        # Linear in N from the measured N = 100 (a lower bound: the factorizations grow
        # faster than linearly), so the 4 m/s presets at N = 150 cost 1.5x.
        return times[task] * nodes / 100.0

    for path in sorted(PRESET_DIR.glob("biped_*.yaml")):
        exp = load_experiment(path)
        r = exp.request
        group = f"steady-{r.target_speed:g}"
        for s in r.seeds:
            plans.append({"name": f"{exp.name}/{s}", "s": time_of(r.task, r.nodes),
                          "group": group if r.task == "steady-state" else "",
                          "after": "" if r.task == "steady-state" else group})
    monopod = times.get("monopod-hop")
    if monopod is None:
        raise SystemExit("no plan time for 'monopod-hop'")
    plans += [{"name": f"monopod/{i}", "s": monopod * 1.0, "group": "", "after": ""}
              for i in range(MONOPOD_STUDY)]
    return plans, sorted(set(notes))


def makespan(plans: list[dict[str, Any]], workers: int) -> float:
    """Event-driven list schedule: whenever a worker is free it takes the longest ready plan,
    steady states first (they gate the rest); a dependent plan becomes ready when every plan
    of its steady-state group has finished (the grid's pick of the optimum)."""
    left = {}
    for p in plans:
        if p["group"]:
            left[p["group"]] = left.get(p["group"], 0) + 1
    ready = [(0 if p["group"] else 1, -p["s"], i) for i, p in enumerate(plans) if not p["after"]]
    heapq.heapify(ready)
    running: list[tuple[float, int]] = []
    t, free, done = 0.0, workers, 0
    while done < len(plans):
        while free and ready:
            _, _, i = heapq.heappop(ready)
            heapq.heappush(running, (t + plans[i]["s"], i))
            free -= 1
        if not running:
            raise RuntimeError("plans wait for a steady-state group that never finishes")
        t, i = heapq.heappop(running)
        free, done = free + 1, done + 1
        g = plans[i]["group"]
        if g:
            left[g] -= 1
            if left[g] == 0:
                for j, q in enumerate(plans):
                    if q["after"] == g:
                        heapq.heappush(ready, (1, -q["s"], j))
    return t


def projection(paths: list[Path], worker_counts: list[int]) -> dict[str, Any]:
    times = read_plan_times(paths)
    plans, notes = thesis_plans(dict(times))
    total = sum(p["s"] for p in plans)
    # No schedule beats the longest steady state followed by its longest dependent.
    longest = {}
    for p in plans:
        g = p["group"] or p["after"]
        slot = "steady" if p["group"] else "after"
        longest.setdefault(g, {"steady": 0.0, "after": 0.0})
        longest[g][slot] = max(longest[g][slot], p["s"])
    critical = max(v["steady"] + v["after"] for v in longest.values())
    return {"plan_times_from": [str(p) for p in paths], "plan_times_s": times,
            "notes": notes, "plans": len(plans), "plan_hours": total / 3600,
            "critical_path_h": critical / 3600,
            "makespan_h": {str(w): makespan(plans, w) / 3600 for w in worker_counts}}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--out", type=Path, default=ROOT / "build" / "grid-bench")
    parser.add_argument("--json", type=Path, help="write the measurements here")
    parser.add_argument("--plan-times", type=Path, nargs="+",
                        default=[ROOT / "bench/results/2026-12-12-98b635a.json",
                                 ROOT / "bench/results/2026-12-12-6c4d3d2.json"])
    parser.add_argument("--project-only", action="store_true", help="skip the small grid")
    args = parser.parse_args(argv)
    result: dict[str, Any] = {"uptime_before": _uptime(), "runs": []}
    if not args.project_only:
        for w in args.workers:
            run = run_small(w, args.out / f"{w}w")
            result["runs"].append(run)
            print(f"{w} worker(s): {run['wall_s']:.1f} s, {run['failed']} failed, load "
                  f"{run['loadavg_before'][0]:.2f} -> {run['loadavg_after'][0]:.2f}")
        base = result["runs"][0]["wall_s"]
        for run in result["runs"]:
            run["speedup"] = base / run["wall_s"]
            print(f"  {run['workers']} worker(s): speedup {run['speedup']:.2f}x over "
                  f"{result['runs'][0]['workers']}")
        for name, p in result["runs"][-1]["plans"].items():
            print(f"  {name}: {p['wall_s']:.1f} s on {p['worker']}")
    proj = projection(args.plan_times, [1, 2, 64])
    result["projection"] = proj
    result["uptime_after"] = _uptime()
    print(f"thesis grid: {proj['plans']} plans, {proj['plan_hours']:.1f} plan-hours, critical "
          f"path {proj['critical_path_h']:.2f} h; makespan "
          + ", ".join(f"{w} workers {h:.2f} h" for w, h in proj["makespan_h"].items()))
    print("  per-plan times [s]: " + ", ".join(f"{k} {v:.0f}"
                                                for k, v in proj["plan_times_s"].items()))
    for n in proj["notes"]:
        print(f"  note: {n}")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(result, indent=1, default=str))
        print(f"wrote {args.json}")
    return 0 if all(r["failed"] == 0 for r in result["runs"]) else 1


def _uptime() -> str:
    try:
        return Path("/proc/loadavg").read_text().strip()
    except OSError:
        return ""


if __name__ == "__main__":
    sys.exit(main())
