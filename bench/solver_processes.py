"""Seeds side by side and a time limit that holds (planning/seed_processes.py).

    python -m bench.solver_processes [--parts side time cancel] [--side hop|steady] [--out FILE]

side    the monopod hop at N = 50 (cone, mu 0.2, final eps 1e-4), or with ``--side steady``
        the biped 2 m/s steady state at N = 100 (the request of ``time`` below), seeds 0 and
        1, each solved to its end: first one after the other in this process (plan of the one-seed
        request [0], then [1]), then both at once, each in its own solver process; reported:
        the two wall times and their ratio (target <= 0.6), the CPU time each way, and the
        best ratio the two seeds allow (the longer one's time over both): it needs both
        cores free.
time    the biped 2 m/s steady state at N = 100, seeds [0, 1], time_limit 30 s, through
        serve: the wall time until the SolveFailed (target <= 33 s), in solver processes and,
        for comparison, in this process (processes.solver_process "never").
cancel  the same request without a time limit; ``should_stop`` turns true 15 s and 60 s
        after the start (stage 0 of both seeds runs): the wall time from then until the
        Cancelled (target <= 2 s).

Writes every measurement to ``--out`` (JSON), with the load average before and after each.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

ROOT = Path(__file__).resolve().parents[1]
HOP = {"robot": "monopod", "task": "monopod-hop", "nodes": 50, "friction": "cone", "mu": 0.2,
       "final_eps": 1e-4, "backend": "casadi"}
STEADY = {"robot": "biped", "task": "steady-state", "target_speed": 2.0, "nodes": 100,
          "friction": "cone", "mu": 0.2, "final_eps": 1e-4, "backend": "casadi",
          "seeds": [0, 1], "max_seed_attempts": 2,
          "extras": {"horizon": 1.0, "swing_height": 0.05}}


def _process_cpu_s(pid: int) -> float:
    """User + system CPU s of a live process (Linux /proc); NaN once it is gone."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except FileNotFoundError:
        return float("nan")
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _load() -> list[float]:
    return [round(x, 2) for x in os.getloadavg()]


def side_by_side(case: str = "hop") -> dict[str, Any]:
    """Seeds 0 and 1 of ``case``: one after the other here, then both in solver processes."""
    from traj_gen.planning.planner import plan
    from traj_gen.planning.solver_process import SolverChild, close_idle_solvers
    from traj_gen.request import PlanRequest

    fields, what = {"hop": (HOP, "monopod hop N=50"),
                    "steady": (STEADY, "biped 2 m/s steady state N=100")}[case]
    requests = [PlanRequest(**{**fields, "seeds": [s], "max_seed_attempts": 1})
                for s in (0, 1)]
    load0 = _load()
    t0, cpu0 = time.monotonic(), time.process_time()
    in_turn = []
    for r in requests:
        t = time.monotonic()
        traj = plan(r)
        in_turn.append({"seed": r.seeds[0], "wall_s": time.monotonic() - t,
                        "objective": traj.stages[-1].objective, "success": traj.success})
    sequential = time.monotonic() - t0
    sequential_cpu = time.process_time() - cpu0
    load1 = _load()
    close_idle_solvers()  # new solver processes: their CPU is this run's alone
    t0 = time.monotonic()
    children = [SolverChild(r) for r in requests]
    ended: dict[int, float] = {}
    while len(ended) < len(children):
        for k, child in enumerate(children):
            child.messages()
            if child.outcome is not None and k not in ended:
                ended[k] = time.monotonic() - t0
        time.sleep(0.05)
    parallel = time.monotonic() - t0
    # The solver processes are the fork server's children, not ours (RUSAGE_CHILDREN never
    # sees them): their CPU is read while they wait, kept, for the next solve.
    children_cpu = sum(_process_cpu_s(c.pid) for c in children)
    close_idle_solvers()
    walls = [r["wall_s"] for r in in_turn]
    at_once = [{"seed": c.seed, "wall_s": ended[k], "kind": c.outcome.kind,
                "objective": c.outcome.value.stages[-1].objective
                if c.outcome.kind == "trajectory" else None}
               for k, c in enumerate(children)]
    return {"what": f"{what} seeds 0 and 1 each to its end", "request": fields,
            "one_after_the_other_s": sequential, "side_by_side_s": parallel,
            "ratio": parallel / sequential, "in_turn": in_turn, "side_by_side": at_once,
            # CPU s: the same work either way? and the best ratio these two seeds allow on
            # two free cores (the longer seed alone, against both in turn)
            "one_after_the_other_cpu_s": sequential_cpu, "side_by_side_cpu_s": children_cpu,
            "best_ratio": max(walls) / sum(walls),
            "load_before": load0, "load_between": load1, "load_after": _load()}


def time_limit(limit: float = 30.0) -> list[dict[str, Any]]:
    from traj_gen.errors import SolveFailed
    from traj_gen.planning.serve import serve
    from traj_gen.request import PlanRequest

    request = PlanRequest(**STEADY, time_limit=limit)
    rows = []
    for mode in ("auto", "never"):
        load0 = _load()
        t0 = time.monotonic()
        try:
            serve(request, solver_overrides={"processes": {"solver_process": mode}},
                  log=lambda _t: None)
            message = "solved"
        except SolveFailed as exc:
            message = str(exc)
        rows.append({"solver_process": mode, "time_limit_s": limit,
                     "answered_after_s": time.monotonic() - t0, "message": message,
                     "load_before": load0, "load_after": _load()})
        print(f"time_limit {limit:g} s, solver_process {mode}: answered after "
              f"{rows[-1]['answered_after_s']:.2f} s: {message[:160]}", flush=True)
    return rows


def cancel(after: tuple[float, ...] = (15.0, 60.0)) -> list[dict[str, Any]]:
    from traj_gen.errors import Cancelled
    from traj_gen.planning.serve import serve
    from traj_gen.request import PlanRequest

    request = PlanRequest(**STEADY)
    rows = []
    for wait in after:
        load0 = _load()
        t0 = time.monotonic()
        asked = {"at": None}

        def stop(wait: float = wait, t0: float = t0, asked: dict = asked) -> bool:
            if asked["at"] is None and time.monotonic() - t0 >= wait:
                asked["at"] = time.monotonic()
            return asked["at"] is not None

        try:
            serve(replace(request), should_stop=stop, log=lambda _t: None)
            message = "solved"
        except Cancelled as exc:
            message = str(exc)
        took = time.monotonic() - (asked["at"] or t0)
        rows.append({"stop_after_s": wait, "answered_after_stop_s": took, "message": message,
                     "load_before": load0, "load_after": _load()})
        print(f"stop at {wait:g} s: answered {took:.2f} s later: {message}", flush=True)
    return rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--parts", nargs="+", default=["side", "time", "cancel"],
                    choices=["side", "time", "cancel"])
    ap.add_argument("--side", default="hop", choices=["hop", "steady"],
                    help="the request of the side part")
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" /
                                         f"{time.strftime('%Y-%m-%d')}-solver-processes.json"))
    a = ap.parse_args()
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT,
                            capture_output=True, text=True).stdout.strip()
    out: dict[str, Any] = {"commit": commit, "cores": os.cpu_count(),
                           "started": time.strftime("%Y-%m-%dT%H:%M:%S")}
    path = Path(a.out)
    if path.is_file():  # parts measured at other times (a paused machine) add up
        out = {**json.loads(path.read_text()), **out}
    if "side" in a.parts:
        out["side"] = side_by_side(a.side)
        s = out["side"]
        print(f"seeds 0 and 1: one after the other {s['one_after_the_other_s']:.1f} s, side "
              f"by side {s['side_by_side_s']:.1f} s: {s['ratio']:.2f}x (CPU "
              f"{s['one_after_the_other_cpu_s']:.1f} / {s['side_by_side_cpu_s']:.1f} s; at "
              f"best {s['best_ratio']:.2f}x)", flush=True)
    if "time" in a.parts:
        out["time_limit"] = time_limit()
    if "cancel" in a.parts:
        out["cancel"] = cancel()
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(out, indent=1, default=str))
    print(f"-> {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
