"""What a neighbour start gains from the neighbour's solver point and its multipliers: the
neighbour's own problem is first solved again from its samples (the point it then holds is
the one the planner keeps), then the changed problem is started four ways: from the samples
or from the point, each with or without the point's multipliers. Prints one JSON line each:
wall time, iterations, J. config/neighbours.yaml ``multipliers`` was chosen from these.

    python -m bench.probes.solver_point \\
        --neighbour docs/results/chapter5-6_runs/biped_turn_right45_2ms/seed_1.npz \\
        --set turn_angle=52.5
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace

import yaml

from bench.neighbour_starts import problem_of
from traj_gen.optimize.backends import ModelIndex, get_backend
from traj_gen.optimize.ladder import LadderConfig, LadderState, enter_at, run_ladder
from traj_gen.optimize.trajectory_start import point_multipliers, solver_point, write_trajectory
from traj_gen.planning.built_problems import build_problem
from traj_gen.planning.planner import PlannerSettings
from traj_gen.request import PlanRequest
from traj_gen.trajectory import Trajectory


def solve(request: PlanRequest, traj: Trajectory, multipliers: bool, label: str) -> Trajectory:
    settings = PlannerSettings.load(robot=request.robot, task=request.task)
    cfg = LadderConfig(**{**settings.ladder.__dict__, "final_eps": request.final_eps})
    problem, _task, _params = build_problem(request)
    backend = get_backend(request.backend)
    backend.prepare(problem.m, ModelIndex.build(problem.m))
    written = write_trajectory(problem, traj)
    warm = point_multipliers(traj) if multipliers else None
    t0 = time.monotonic()
    result = run_ladder(problem, backend, cfg, stages=enter_at(cfg, request.final_eps),
                        resume=None if warm is None else LadderState([], warm, None, 0))
    print(json.dumps({"start": label, "written": written["written"],
                      "multipliers": warm is not None, "solved": result.success,
                      "wall_s": round(time.monotonic() - t0, 1),
                      "iterations": sum(s.iterations for s in result.stages),
                      "J": result.stages[-1].objective}), flush=True)
    return replace(traj, point=solver_point(problem, result.warm))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--neighbour", required=True)
    ap.add_argument("--set", action="append", default=[], help="field=value (YAML value)")
    args = ap.parse_args()
    traj = Trajectory.load(args.neighbour)
    changes = {k: yaml.safe_load(v) for k, v in (s.split("=", 1) for s in args.set)}
    own, new = problem_of(traj), problem_of(traj, **changes)
    with_point = solve(own, traj, False, "its own problem, from its samples")
    solve(own, with_point, True, "its own problem, from its point and multipliers")
    without_point = replace(with_point, point=None)
    for label, start, multipliers in (("samples", without_point, False),
                                      ("point", with_point, False),
                                      ("point and multipliers", with_point, True)):
        solve(new, start, multipliers, f"the changed problem, from its {label}")


if __name__ == "__main__":
    main()
