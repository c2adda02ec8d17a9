"""Cost per Ipopt iteration against N: the biped 2 m/s steady state at N = 25, 50, 100, 200.

    python -m bench.probes.iteration_cost [--nodes 25 50 100 200] [--iterations 30]
        [--out bench/results/iteration_cost.json] [--plot docs/figures/iteration_cost.png]

Each N builds the problem, seeds it (seed 0) and runs the first ``--iterations`` of stage 0
with the default settings (its iteration trace). It reports the median wall time per
iteration, the KKT factorizations per iteration and the time per factorization, which is
the structural cost of the node-banded KKT system (a healthy iteration takes one or two).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

ROOT = Path(__file__).resolve().parents[2]
REQUEST = {"robot": "biped", "task": "steady-state", "target_speed": 2.0, "friction": "cone",
           "mu": 0.2, "extras": {"horizon": 1.0, "swing_height": 0.05}}


def measure(nodes: int, iterations: int) -> dict[str, Any]:
    from traj_gen.optimize.backends import SolveOptions, get_backend
    from traj_gen.optimize.seeding import seed_problem
    from traj_gen.planning.built_problems import build_problem
    from traj_gen.planning.planner import PlannerSettings
    from traj_gen.request import PlanRequest

    request = PlanRequest(**REQUEST, nodes=nodes, seeds=[0], backend="casadi").validate()
    settings = PlannerSettings.load(robot="biped")
    t = time.perf_counter()
    problem, _task, _params = build_problem(request)
    backend = get_backend("casadi")
    backend.prepare(problem.m)
    build_s = time.perf_counter() - t
    seed_problem(problem, 0, settings.seeding, settings.rate_range)
    problem.set_stage(settings.ladder.eps_start, 0.0, 0.0, 1e6)
    opts = SolveOptions(tol=settings.ladder.tol, max_iter=iterations,
                        mu_strategy=settings.ladder.mu_strategy, trace_iterations=True)
    res = backend.solve(problem.m, replace(opts))
    trace = res.trace
    steps = trace["time"][1:]
    fact = trace["factorizations"][1:]
    per_fact = [t / f for t, f in zip(steps, fact, strict=True) if f > 0]
    return {"nodes": nodes, "nx": backend.nlp.index.nx, "ng": backend.nlp.index.ng,
            "build_s": build_s, "iterations": len(steps),
            "ms_per_iteration": 1e3 * statistics.median(steps),
            "factorizations_per_iteration": statistics.mean(fact),
            "ms_per_factorization": 1e3 * statistics.median(per_fact),
            "loadavg": os.getloadavg()}


def plot(rows: list[dict[str, Any]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = [r["nodes"] for r in rows]
    fig, ax = plt.subplots(figsize=(5, 3.5))
    ax.loglog(n, [r["ms_per_iteration"] for r in rows], "o-", label="ms per iteration")
    ax.loglog(n, [r["ms_per_factorization"] for r in rows], "s--",
              label="ms per KKT factorization")
    ax.loglog(n, [rows[0]["ms_per_iteration"] * x / n[0] for x in n], ":", color="grey",
              label="linear in N")
    ax.set_xlabel("nodes N")
    ax.set_ylabel("ms")
    ax.set_title("Biped 2 m/s steady state, stage 0")
    ax.legend()
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--nodes", type=int, nargs="+", default=[25, 50, 100, 200])
    ap.add_argument("--iterations", type=int, default=30)
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "iteration_cost.json"))
    ap.add_argument("--plot", default=str(ROOT / "docs" / "figures" / "iteration_cost.png"))
    a = ap.parse_args()
    rows = []
    for n in a.nodes:
        rows.append(measure(n, a.iterations))
        r = rows[-1]
        print(f"N={n}: {r['nx']} variables, {r['ng']} rows, build {r['build_s']:.1f} s, "
              f"{r['ms_per_iteration']:.0f} ms/iteration, {r['factorizations_per_iteration']:.2f}"
              f" factorizations/iteration, {r['ms_per_factorization']:.0f} ms/factorization",
              flush=True)
    Path(a.out).write_text(json.dumps(rows, indent=1))
    plot(rows, Path(a.plot))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
