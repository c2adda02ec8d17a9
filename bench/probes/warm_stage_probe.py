"""One ladder stage solved several ways from the same start: the probe behind the warm
stages' settings in config/solver.yaml (bench/findings.md lists the runs).

    python -m bench.probes.warm_stage_probe --robot biped --task steady-state --speed 2 \\
        --nodes 100 --seed 1 --extras '{horizon: 1.0, swing_height: 0.05}' \\
        --prefix-eps 100 --cap 400 \\
        --variants '{mu_max1: {mu_max: 1.0}, monotone: {mu_strategy: monotone}}'

The ladder runs with the default settings down to ``--prefix-eps`` (stages 0 and 1 for
100), its last stage as an intermediate one (runs before 2026-12-18 00:50 solved it with the
final stage's tol 1e-6 instead: their probed stage started from a tighter point than the
ladder's). Its end point, multipliers included, is kept in ``--state`` (a pickle; a later run
with the same problem and file skips the prefix). The next stage (eps / factor) is then
solved once per variant from that same point: the default stage options with the
variant's raw Ipopt options over them, warm multipliers unless the variant says
``warm: false``, no pace guard, ``--cap`` s each. ``default`` (config/solver.yaml's options)
always runs last. Each solve appends one JSON line to ``--out``.
"""

from __future__ import annotations

import argparse
import json
import os
import pickle
import time
from dataclasses import asdict, replace
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import yaml

from bench.sweep import _line, _Tracing, add_problem_arguments

ROOT = Path(__file__).resolve().parents[2]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_problem_arguments(ap)
    ap.add_argument("--turn-angle", type=float, default=0.0, help="deg (task turn)")
    ap.add_argument("--extras", default="{}", help="task parameters (YAML)")
    ap.add_argument("--prefix-eps", type=float, default=100.0,
                    help="run the default ladder down to this eps first")
    ap.add_argument("--variants", default="{}",
                    help="YAML {tag: {raw Ipopt options, warm: bool}}")
    ap.add_argument("--cap", type=float, default=400.0, help="s per variant solve")
    ap.add_argument("--state", default=None, help="pickle of the prefix's end point")
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "warm_stage.jsonl"))
    a = ap.parse_args()

    import pyomo.environ as pe

    from traj_gen.optimize.backends import SolveOptions, get_backend
    from traj_gen.optimize.costs import WEIGHTS
    from traj_gen.optimize.iteration_profile import summarize
    from traj_gen.optimize.ladder import run_ladder, schedule, with_final_eps
    from traj_gen.optimize.seeding import seed_problem
    from traj_gen.planning.built_problems import build_problem
    from traj_gen.planning.planner import PlannerSettings, gait_seed_for
    from traj_gen.request import PlanRequest
    from traj_gen.trajectory import StageStats

    req = PlanRequest(robot=a.robot, task=a.task, friction=a.friction, mu=a.mu, nodes=a.nodes,
                      seeds=[a.seed], backend="casadi", target_speed=a.speed,
                      turn_angle=a.turn_angle, extras=yaml.safe_load(a.extras)).validate()
    settings = PlannerSettings.load(robot=a.robot, task=a.task)
    # The prefix's last stage is an intermediate one of the real ladder: without the "final"
    # options (tol 1e-6), which would hand the probed stage another start.
    cfg = replace(with_final_eps(settings.ladder, a.prefix_eps), stage_options={
        k: v for k, v in settings.ladder.stage_options.items() if k != "final"})
    problem, _task, _params = build_problem(req)
    backend = _Tracing(get_backend("casadi"))
    backend.prepare(problem.m)
    variables = list(problem.m.component_data_objects(pe.Var, descend_into=True))
    state_path = Path(a.state) if a.state else None
    if state_path is not None and state_path.exists():
        state = pickle.loads(state_path.read_bytes())
        print(f"prefix from {state_path}", flush=True)
    else:
        seed_problem(problem, a.seed, settings.seeding, settings.rate_range,
                     gait_seed_for(_task, _params, settings))
        result = run_ladder(problem, backend, cfg, seed=a.seed,
                            progress=lambda s: print(_line(s), flush=True))
        if not result.success:
            print(f"prefix failed: {result.message}")
            return 1
        state = {"values": [v.value for v in variables], "warm": result.warm,
                 "duration": problem.duration(),
                 "prefix": [asdict(s) for s in result.stages]}
        if state_path is not None:
            state_path.write_bytes(pickle.dumps(state))
    prev = state["prefix"][-1]
    prev_s_per_it = prev["wall_time"] / max(prev["iterations"], 1)
    stage = next(s for s in schedule(with_final_eps(settings.ladder, 1e-4))
                 if s.eps < a.prefix_eps * (1 - 1e-9))
    variants = yaml.safe_load(a.variants) or {}
    variants["default"] = {}
    for tag, spec in variants.items():
        spec = dict(spec or {})
        warm = bool(spec.pop("warm", True))
        for v, value in zip(variables, state["values"], strict=True):
            v.set_value(value, skip_validation=True)
        w_time, w_torque = WEIGHTS[stage.objective]
        cap = 1e6
        if stage.objective == "torque":
            cap = cfg.time_cap_factor * state["duration"]
        problem.set_stage(stage.eps, w_time, w_torque, cap)
        extra = settings.ladder.options_for(stage, final=False, warm_multipliers=warm)
        extra.update(spec)
        opts = SolveOptions(tol=settings.ladder.tol, max_iter=settings.ladder.max_iter,
                            max_wall_time=a.cap, mu_strategy=settings.ladder.mu_strategy,
                            extra=extra, warm_start_multipliers=warm, trace_iterations=True)
        t0 = time.perf_counter()
        res = backend.solve(problem.m, opts, state["warm"] if warm else None)
        wall = time.perf_counter() - t0
        cv = float(max(res.constraint_violation, res.bound_violation))
        s = StageStats(stage.index, stage.eps, stage.objective, res.status, res.status in (
            "solved", "acceptable"), int(res.iterations or 0), float(res.wall_time),
            float("nan"), cv, res.backend, profile=summarize([res.trace]))
        print(f"{tag:>14s} warm={warm!s:5s} duration {problem.duration():.3f} s "
              f"(prefix {state['duration']:.3f}); s/it {s.wall_time / max(s.iterations, 1):.2f}"
              f" vs prefix stage {prev_s_per_it:.2f}\n" + _line(s), flush=True)
        Path(a.out).parent.mkdir(parents=True, exist_ok=True)
        with open(a.out, "a") as fh:
            fh.write(json.dumps({
                "tag": tag, "args": vars(a), "warm": warm, "options": extra,
                "stage": asdict(s), "wall_s": wall, "duration": problem.duration(),
                "prefix": state["prefix"], "loadavg": os.getloadavg(), "trace": res.trace},
                default=str) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
