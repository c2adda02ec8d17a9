"""A committed experiment's seeds planned again with the time cap (3.39) held at the last
minimum-time stage's duration (``ladder.time_cap_from: time_stage``) instead of the
previous stage's (the default, the thesis's words), to see how much of a turn's duration
the cap's growth from stage to stage decides.

    python -m bench.probes.time_cap docs/results/chapter5-6_runs/biped_turn_right45_2ms_mu1 \\
        --seeds 1 [--out FILE] [--checkpoints DIR]

Each seed is the committed seed's own request (its apex and its gait seed), so stages 0-2,
which the option does not touch, repeat the committed iterations (``same_until_torque``
says whether they did). One line of JSON per seed: the committed and the new duration of
every stage, J, iterations, seconds and the verifier's verdict.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from datetime import date
from pathlib import Path
from typing import Any

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from traj_gen.analysis.time_cap import stage_durations
from traj_gen.errors import SolveFailed
from traj_gen.planning.planner import PlannerSettings, plan
from traj_gen.request import PlanRequest
from traj_gen.trajectory import Trajectory


def committed_request(traj: Trajectory) -> PlanRequest:
    """The request the committed seed solved, for that seed alone."""
    fields = set(PlanRequest.__dataclass_fields__)
    data = {k: v for k, v in traj.request.items() if k in fields}
    return PlanRequest.from_dict({**data, "seeds": [int(traj.request["seed_used"])],
                                  "max_seed_attempts": 1, "time_limit": 0.0})


def replan(folder: Path, seed: int, checkpoints: Path | None) -> dict[str, Any]:
    committed = Trajectory.load(folder / f"seed_{seed}.npz")
    request = committed_request(committed)
    settings = PlannerSettings.load({"ladder": {"time_cap_from": "time_stage"}},
                                    robot=request.robot, task=request.task)
    row: dict[str, Any] = {
        "experiment": folder.name, "seed": seed,
        "committed": {"J": float(committed.stages[-1].objective),
                      "duration_s": committed.duration,
                      "stage_durations_s": stage_durations(committed),
                      "iterations": [s.iterations for s in committed.stages]}}
    checkpoint = checkpoints / f"{folder.name}_seed{seed}.checkpoint" if checkpoints else None
    t0 = time.monotonic()
    try:
        traj = plan(request, settings=settings, checkpoint=checkpoint)
    except SolveFailed as exc:
        row.update(held={"failed": str(exc)}, wall_s=time.monotonic() - t0)
        return row
    iterations = [s.iterations for s in traj.stages]
    row.update(wall_s=time.monotonic() - t0,
               held={"J": float(traj.stages[-1].objective), "duration_s": traj.duration,
                     "stage_durations_s": stage_durations(traj), "iterations": iterations,
                     "verified": bool(traj.verification.get("passed"))},
               same_until_torque=iterations[:3] == row["committed"]["iterations"][:3])
    return row


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("folder", type=Path, help="a committed experiment folder (seed_<k>.npz)")
    ap.add_argument("--seeds", type=int, nargs="+", required=True)
    ap.add_argument("--out", type=Path,
                    default=Path("bench/results") / f"{date.today()}-time-cap.jsonl")
    ap.add_argument("--checkpoints", type=Path, help="stage checkpoints: a stopped run goes on")
    args = ap.parse_args(argv)
    if args.checkpoints:
        args.checkpoints.mkdir(parents=True, exist_ok=True)
    for seed in args.seeds:
        row = replan(args.folder, seed, args.checkpoints)
        with args.out.open("a") as f:
            f.write(json.dumps(row) + "\n")
        print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()
