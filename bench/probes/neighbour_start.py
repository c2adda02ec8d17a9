"""One plan started from a solved neighbour: the neighbour's trajectory file, the request's
changed fields, and how the ladder is entered; prints wall time, iterations per stage, J and
the verifier's verdict.

    python -m bench.probes.neighbour_start \\
        --neighbour docs/results/chapter5-6_runs/biped_turn_right45_2ms/seed_1.npz \\
        --set turn_angle=52.5 --enter-eps 1e-4
"""

from __future__ import annotations

import argparse
import builtins
import functools
import json
import time

import yaml

from bench.neighbour_starts import problem_of
from traj_gen.planning.planner import NeighbourStart, PlannerSettings, plan
from traj_gen.planning.progress import stage_printer
from traj_gen.trajectory import StageStats, Trajectory


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--neighbour", required=True)
    ap.add_argument("--set", action="append", default=[], help="field=value (YAML value)")
    ap.add_argument("--enter-eps", type=float, default=1e-4)
    ap.add_argument("--options", default="{}",
                    help="Ipopt options of the first stage (YAML mapping), over "
                    "config/solver.yaml's stage_options.neighbour")
    args = ap.parse_args()
    print = functools.partial(builtins.print, flush=True)
    traj = Trajectory.load(args.neighbour)
    changes = {k: yaml.safe_load(v) for k, v in (s.split("=", 1) for s in args.set)}
    request = problem_of(traj, **changes)
    start = NeighbourStart(traj, args.neighbour, enter_eps=args.enter_eps)
    t0 = time.monotonic()
    printer = stage_printer("neighbour", t0, print)
    done = {"ladder": False}  # the probe measures the neighbour start alone: no seed after it

    def progress(stage: StageStats) -> None:
        printer(stage)
        done["ladder"] = done["ladder"] or not stage.success \
            or stage.eps <= request.final_eps * (1 + 1e-9)

    ladder = {"stage_options": {"neighbour": yaml.safe_load(args.options)}}
    settings = PlannerSettings.load({"ladder": ladder}, robot=request.robot, task=request.task)
    try:
        out = plan(request, progress=progress, should_stop=lambda: done["ladder"],
                   start=start, settings=settings)
        rec = out.request["start"]
        print(json.dumps({"wall_s": round(time.monotonic() - t0, 1),
                          "objective": out.stages[-1].objective,
                          "duration_s": out.duration, "verified": out.verification["passed"],
                          "neighbour_J": traj.stages[-1].objective, **rec}, default=str))
    except Exception as exc:  # the probe reports whatever ended it
        print(json.dumps({"wall_s": round(time.monotonic() - t0, 1), "failed": str(exc)}))


if __name__ == "__main__":
    main()
