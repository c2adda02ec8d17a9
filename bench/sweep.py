"""One plan with ladder overrides, printed stage by stage with its iteration profile: the
tool behind the settings in config/solver.yaml (bench/findings.md lists the runs).

    python -m bench.sweep --robot biped --task steady-state --speed 2 --nodes 100 --seed 0 \\
        --extras '{horizon: 1.0, swing_height: 0.05}' --final-eps 1000 \\
        --ladder '{mu_strategy: monotone}' --tag s0-monotone

``--ladder`` is YAML merged over config/solver.yaml's ladder (for the request's robot and
task); ``--final-eps 1000`` runs stage 0 alone. An acceleration, deceleration or turn
takes its apex from a steady-state file:
``--task turn --turn-angle 45 --extras '{apex_from: S.npz}'``. Each run appends one JSON
line (stages, their profiles and every solve's iteration trace) to ``--out``.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import yaml

ROOT = Path(__file__).resolve().parent.parent


class _Tracing:
    """The real backend; keeps every solve's iteration trace."""

    def __init__(self, inner: Any) -> None:
        self.inner, self.name, self.traces = inner, inner.name, []

    def prepare(self, model: Any, index: Any = None) -> None:
        self.inner.prepare(model, index)

    def solve(self, model: Any, options: Any, warm: Any = None) -> Any:
        result = self.inner.solve(model, options, warm)
        self.traces.append(result.trace)
        return result


def _line(s: Any) -> str:
    p = s.profile
    return (f"  stage {s.index} eps {s.eps:7.0e} {s.objective_name[:6]:6s} {s.status:10s} "
            f"it {s.iterations:5d} {s.wall_time:7.1f} s  ms/it {p.get('ms_per_iteration', 0):5.0f}"
            f" (CPU {p.get('cpu_ms_per_iteration', 0):5.0f})"
            f"  fact/it {p.get('factorizations_per_iteration', 0):4.2f}"
            f"  lg(mu) {p.get('max_lg_mu', float('nan')):4.1f}"
            f"  step {p.get('median_alpha_pr', float('nan')):.2g}"
            f"  degenerate {100 * p.get('degenerate_time_share', 0):3.0f} %  "
            f"{s.fallback_reason}")


def add_problem_arguments(ap: argparse.ArgumentParser) -> None:
    """The one-plan probes' problem (robot, task, friction, mu, N, seed, speed)."""
    ap.add_argument("--robot", default="monopod")
    ap.add_argument("--task", default="monopod-hop")
    ap.add_argument("--friction", default="cone")
    ap.add_argument("--mu", type=float, default=0.2)
    ap.add_argument("--nodes", type=int, default=50)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--speed", type=float, default=None)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_problem_arguments(ap)
    ap.add_argument("--turn-angle", type=float, default=0.0, help="deg (task turn)")
    ap.add_argument("--extras", default="{}", help="task parameters (YAML)")
    ap.add_argument("--ladder", default="{}", help="ladder overrides (YAML)")
    ap.add_argument("--settings", default="default",
                    help="the ladder to start from: default (config/solver.yaml) or a "
                         "bench/settings/<name>.yaml, e.g. legacy")
    ap.add_argument("--coarse", default=None,
                    help="seeding.coarse over config/solver.yaml's (YAML: {divisor: 4})")
    ap.add_argument("--seeding", default=None,
                    help="seeding strategy over the settings' (uniform, consistent, gait)")
    ap.add_argument("--final-eps", type=float, default=1e-4)
    ap.add_argument("--stage-limit", type=float, default=None, help="s per stage")
    ap.add_argument("--tag", default="")
    ap.add_argument("--save", default=None, help="write the verified trajectory here (.npz)")
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "sweeps.jsonl"))
    a = ap.parse_args()

    from traj_gen.errors import SolveFailed
    from traj_gen.optimize.backends import get_backend
    from traj_gen.optimize.coarse_start import CoarseStart
    from traj_gen.optimize.ladder import LadderConfig
    from traj_gen.planning.planner import PlannerSettings, merge_settings, plan
    from traj_gen.planning.progress import heartbeat_printer
    from traj_gen.request import PlanRequest

    req = PlanRequest(robot=a.robot, task=a.task, friction=a.friction, mu=a.mu, nodes=a.nodes,
                      seeds=[a.seed], max_seed_attempts=1, final_eps=a.final_eps,
                      backend="casadi", target_speed=a.speed, turn_angle=a.turn_angle,
                      extras=yaml.safe_load(a.extras))
    base = PlannerSettings.load(robot=a.robot, task=a.task)
    start = asdict(base.ladder)
    if a.settings != "default":
        start = yaml.safe_load((ROOT / "bench" / "settings" / f"{a.settings}.yaml")
                               .read_text())["ladder"]
    over = yaml.safe_load(a.ladder) or {}
    ladder = LadderConfig.from_dict(merge_settings(start, over))
    settings = replace(base, ladder=replace(ladder, stage_time_limit=a.stage_limit))
    if a.coarse is not None:
        settings = replace(settings, coarse=CoarseStart.from_dict(yaml.safe_load(a.coarse)))
    if a.seeding is not None:
        settings = replace(settings, seeding=a.seeding)
    backend = _Tracing(get_backend("casadi"))
    t0 = time.perf_counter()
    ok, msg, stages, timings, coarse, seeding = False, "", [], {}, None, None
    try:
        traj = plan(req, progress=lambda s: print(_line(s), flush=True), settings=settings,
                    backend=backend,
                    heartbeat=heartbeat_printer(a.tag or "sweep", lambda m: print(m, flush=True)))
        ok, stages, timings = True, traj.stages, traj.request.get("timings", {})
        coarse, seeding = traj.request.get("coarse_start"), traj.request.get("seeding")
        msg = f"verified={traj.verification['passed']}"
        if a.save:
            traj.save(a.save)
    except SolveFailed as exc:
        msg = str(exc)[:300]
        stages, timings = (exc.attempts[0].stages if exc.attempts else []), exc.timings
    iterations = sum(s.iterations for s in stages)
    ladder_s = sum(s.wall_time for s in stages)
    coarse_s = timings.get("coarse_build_s", 0.0) + timings.get("coarse_ladder_s", 0.0)
    if "coarse_ladder_s" in timings:
        print(f"coarse start: {coarse_s:.1f} s (build {timings.get('coarse_build_s', 0):.1f} s"
              f", {coarse['iterations'] if coarse else '?'} iterations)", flush=True)
    # total_s counts the coarse start as bench/worker.py's ladder_s does; ladder_s (the fine
    # stages only) keeps its meaning in the records made before 2026-12-18.
    total_s = ladder_s + coarse_s
    print(f"RESULT {a.tag}: {a.robot} {a.task} N={a.nodes} seed {a.seed}: ok={ok}, total "
          f"{total_s:.1f} s (fine ladder {ladder_s:.1f} s, {iterations} iterations, "
          f"{1e3 * ladder_s / max(iterations, 1):.0f} ms/iteration; coarse {coarse_s:.1f} s), "
          f"prepare {timings.get('prepare_s', 0):.1f} s; {msg}", flush=True)
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    with open(a.out, "a") as fh:
        fh.write(json.dumps({
            "tag": a.tag, "args": vars(a), "ok": ok, "ladder_s": ladder_s, "total_s": total_s,
            "iterations": iterations, "wall_s": time.perf_counter() - t0, "message": msg,
            "loadavg": os.getloadavg(), "timings": timings, "coarse_start": coarse,
            "seeding": seeding,
            "stages": [asdict(s) for s in stages], "traces": backend.traces}, default=str)
            + "\n")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
