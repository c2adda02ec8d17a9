"""A turn started from the mirror image of the opposite turn (biped, Table 6.1 at 2 m/s).

    python -m bench.probes.mirror_start [--turns left90 right90] [--seed K] [--out FILE.jsonl]

The biped is symmetric about its sagittal plane and the ground's friction is isotropic, so
the mirror image of a solved right turn (y, roll phi and yaw psi negated, the left and right
legs, joints and feet swapped, the lateral forces negated) satisfies the dynamics, contact
and friction of a left turn of the same angle. It does not satisfy that turn's boundary
conditions: both turns start and end at the same apex gait's state, which is not itself
symmetric, so the mirror starts at the mirrored apex. Each case plans the committed turn's
own problem (mu 0.2, N = 100) from the mirror (model/mirror.py) of the opposite turn's
random-seed optimum (``--seed K``: of its committed seed K instead), from its samples,
entering the ladder where a neighbour start does (config/neighbours.yaml enter_eps), in
this process, one case at a time. Reported as the
neighbour starts are (bench/neighbour_starts.py): wall time, iterations, J against the
turn's own random-seed optimum, verified.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from bench.neighbour_starts import RUNS, optimum, problem_of, report
from traj_gen.planning.neighbours import NeighbourRule, mirrored_trajectory
from traj_gen.planning.planner import NeighbourStart, plan
from traj_gen.trajectory import Trajectory

OPPOSITE = {"left": "right", "right": "left"}


def case(name: str, rule: NeighbourRule, seed: int | None = None) -> dict[str, object]:
    side = "left" if name.startswith("left") else "right"
    angle = name[len(side):]
    target = optimum(RUNS / f"biped_turn_{name}_2ms")
    folder = RUNS / f"biped_turn_{OPPOSITE[side]}{angle}_2ms"
    other = optimum(folder) if seed is None else Trajectory.load(folder / f"seed_{seed}.npz")
    label = f"mirror of {OPPOSITE[side]}{angle}" + ("" if seed is None else f" seed {seed}")
    start = NeighbourStart(mirrored_trajectory(problem_of(target), other), label,
                           enter_eps=rule.enter_eps)
    t0 = time.monotonic()
    try:
        traj = plan(problem_of(target), start=start)
    except Exception as exc:  # a case that fails is a result too
        return {"case": name, "failed": str(exc)[:400], "wall_s": round(time.monotonic() - t0, 1)}
    J, reference = float(traj.stages[-1].objective), float(target.stages[-1].objective)
    return {"case": name, "start": start.source, "wall_s": round(time.monotonic() - t0, 1),
            "iterations": sum(int(s.iterations) for s in traj.stages),
            "entered_stage": traj.stages[0].index, "J": round(J, 3),
            "J_mirror": round(float(other.stages[-1].objective), 3),
            "J_random_optimum": round(reference, 3), "J_ratio": round(J / reference, 3),
            "verified": bool(traj.verification.get("passed")),
            "load": round(os.getloadavg()[0], 1)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--turns", nargs="*", default=["left90", "right90"])
    ap.add_argument("--seed", type=int, help="mirror this committed seed, not the optimum")
    ap.add_argument("--out", type=Path)
    args = ap.parse_args()
    rule = NeighbourRule.load()
    for name in args.turns:
        report(case(name, rule, args.seed), args.out)


if __name__ == "__main__":
    main()
