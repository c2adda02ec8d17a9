"""Across surfaces: a neighbour start straight to the request's mu, or through the step
between, as config/neighbours.yaml's mu scale (0.5) has it for 0.2 <-> 1.0.

    python -m bench.probes.mu_steps [--robots biped monopod] [--cache DIR] [--out FILE]

biped: the 2 m/s steady state at N = 100, mu 1.0 from the two lowest-J committed mu 0.2
    seeds (docs/results/chapter5-6_runs/biped_steady_2ms) and mu 0.2 from the two lowest of
    mu 1.0 (biped_steady_2ms_mu1), each written from its samples (the committed files keep
    no solver point). The random-seed optimum: the lowest J committed for the request's mu.
monopod: the hop at N = 50, mu 1.0 from 0.2 and back, seeds 0 and 1: the random-seed hops of
    bench.probes.neighbour_entry (solved here, or taken from ``--cache``), written from
    their solver points; the random-seed optimum: the same seed's hop at the request's mu.
Each case is planned twice in this process from the same neighbour: ``direct``, into the
request's own problem; ``stepped``, through mu 0.6 first (the step solved from the
neighbour, then the request from the step). One line of JSON per plan: the iterations and
seconds of the step and of the request, J, and J over the random-seed optimum.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path
from typing import Any

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from bench.neighbour_starts import RUNS, hop_request, problem_of, random_hop
from traj_gen.planning.planner import NeighbourStart, plan
from traj_gen.request import PlanRequest
from traj_gen.trajectory import Trajectory

STEP_MU = 0.6
PAIRS = ((1.0, 0.2), (0.2, 1.0))  # (request mu, neighbour mu)


def _verified(folder: Path) -> list[Trajectory]:
    """The verified seeds of a committed experiment, lowest J first."""
    trajs = [Trajectory.load(p) for p in sorted(folder.glob("seed_*.npz"))]
    return sorted((t for t in trajs if t.verification.get("passed")),
                  key=lambda t: float(t.stages[-1].objective))


def biped_cases() -> list[tuple[str, PlanRequest, PlanRequest, Trajectory, float]]:
    solved = {0.2: _verified(RUNS / "biped_steady_2ms"),
              1.0: _verified(RUNS / "biped_steady_2ms_mu1")}
    cases = []
    for target, source in PAIRS:
        for traj in solved[source][:2]:
            cases.append((f"steady_2ms_mu{target}_from_mu{source}_seed{traj.request['seed_used']}",
                          problem_of(traj, mu=target), problem_of(traj, mu=STEP_MU), traj,
                          float(solved[target][0].stages[-1].objective)))
    return cases


def monopod_cases(cache: Path) -> list[tuple[str, PlanRequest, PlanRequest, Trajectory, float]]:
    cases = []
    for seed in (0, 1):
        for target, source in PAIRS:
            cases.append((f"hop_mu{target}_from_mu{source}_seed{seed}", hop_request(target, seed),
                          hop_request(STEP_MU, seed), random_hop(source, seed, cache),
                          float(random_hop(target, seed, cache).stages[-1].objective)))
    return cases


def _plan(request: PlanRequest, start: NeighbourStart) -> dict[str, Any]:
    steps: list[dict[str, Any]] = []
    t0 = time.monotonic()

    def on_step(_step: PlanRequest, solved: Trajectory) -> None:
        steps.append({"iterations": sum(int(s.iterations) for s in solved.stages),
                      "wall_s": round(time.monotonic() - t0, 1)})

    try:
        traj = plan(request, start=start, on_step=on_step)
    except Exception as exc:  # a failed plan is a result too
        return {"failed": str(exc)[:300], "wall_s": round(time.monotonic() - t0, 1),
                "step": steps}
    return {"wall_s": round(time.monotonic() - t0, 1),
            "iterations": sum(int(s.iterations) for s in traj.stages),
            "J": float(traj.stages[-1].objective),
            "verified": bool(traj.verification.get("passed")), "step": steps}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", nargs="*", default=["biped", "monopod"],
                    choices=("biped", "monopod"))
    ap.add_argument("--cache", type=Path,
                    default=Path(tempfile.gettempdir()) / "traj_gen_hop_cache")
    ap.add_argument("--out", type=Path)
    args = ap.parse_args()
    cases = [*(biped_cases() if "biped" in args.robots else []),
             *(monopod_cases(args.cache) if "monopod" in args.robots else [])]
    for name, request, step, neighbour, optimum in cases:
        for mode, ahead in (("direct", ()), ("stepped", (step,))):
            row = {"case": name, "mode": mode,
                   **_plan(request, NeighbourStart(neighbour, "neighbour", ahead=ahead))}
            if "J" in row:
                row["J_ratio"] = round(row["J"] / optimum, 3)
                row["J"] = round(row["J"], 4)
            row["J_random_optimum"] = round(optimum, 4)
            row["load"] = round(os.getloadavg()[0], 1)
            line = json.dumps(row)
            print(line, flush=True)
            if args.out is not None:
                with args.out.open("a") as f:
                    f.write(line + "\n")


if __name__ == "__main__":
    main()
