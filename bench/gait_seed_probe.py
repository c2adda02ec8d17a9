"""The turn's stage 0 from a gait seed: the steady-state gait the apex comes from, repeated
over the horizon with its heading blended to the turn's, instead of the random straight
line of optimize/seeding.py. A screen (bench/findings.md says what it measured):

    python bench/gait_seed_probe.py --turn-angle 45 --seed 1 \\
        --gait docs/results/chapter5-6_runs/biped_steady_2ms/seed_0.npz --final-eps 1000

Builds the planner's problem, writes the seed, runs the ladder (the turn's settings) to
``--final-eps`` and prints every stage; one JSON line per run goes to ``--out``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time
from dataclasses import asdict, replace
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np
import yaml
from sweep import _line, _Tracing

ROOT = Path(__file__).resolve().parent.parent


def _periodic(gait, tau: np.ndarray, values: np.ndarray) -> np.ndarray:
    t = gait.t - gait.t[0]
    return np.stack([np.interp(tau, t, values[:, i]) for i in range(values.shape[1])], axis=-1)


def gait_seed(problem, gait, delta_psi: float, blend: tuple[float, float] = (0.0, 1.0),
              ) -> dict[str, float]:
    """Write the gait seed into ``problem``; returns what it chose (periods, step)."""
    from traj_gen.optimize.collocation import RADAU_C
    from traj_gen.optimize.seeding import set_within_bounds, write_foot_heights, write_states

    N, coords = problem.N, list(problem.robot.coordinates)
    ix, iy, ipsi = coords.index("x"), coords.index("y"), coords.index("psi")
    period = float(gait.duration)
    periods = max(1, round(problem.spec.horizon / period))
    span = periods * period
    h = span / N
    t0 = h * np.arange(N)
    tc = t0[:, None] + h * RADAU_C[None, :]
    times = np.concatenate([[0.0], tc.reshape(-1)])  # sorted: node 0 start, then every point
    a, b = blend[0] * span, blend[1] * span

    def offset(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        s = np.clip((t - a) / max(b - a, 1e-9), 0.0, 1.0)
        rate = np.where((t > a) & (t < b), delta_psi / max(b - a, 1e-9), 0.0)
        return delta_psi * s, rate

    tau = np.mod(times, period)
    laps = np.floor(times / period + 1e-12)
    q = _periodic(gait, tau, gait.q)
    dq = _periodic(gait, tau, gait.dq)
    ddq = _periodic(gait, tau, gait.ddq)
    q[:, ix] += laps * (gait.q[-1, ix] - gait.q[0, ix])
    psi_off, psi_rate = offset(times)
    c, s = np.cos(psi_off), np.sin(psi_off)
    vx, vy = dq[:, ix].copy(), dq[:, iy].copy()
    dq[:, ix], dq[:, iy] = c * vx - s * vy, s * vx + c * vy
    ax, ay = ddq[:, ix].copy(), ddq[:, iy].copy()
    ddq[:, ix], ddq[:, iy] = c * ax - s * ay, s * ax + c * ay
    # The base's path: the rotated velocity integrated (trapezoids over the sample times).
    for i in (ix, iy):
        steps = 0.5 * (dq[1:, i] + dq[:-1, i]) * np.diff(times)
        q[:, i] = gait.q[0, i] + np.concatenate([[0.0], np.cumsum(steps)])
    q[:, ipsi] += psi_off
    dq[:, ipsi] += psi_rate
    pts = (slice(1, None),)
    qc, dqc, ddqc = (arr[pts].reshape(N, 3, -1) for arr in (q, dq, ddq))
    q0 = np.vstack([q[0], qc[:-1, 2]])
    dq0 = np.vstack([dq[0], dqc[:-1, 2]])
    write_states(problem, np.full(N, h), t0, tc, qc, dqc, ddqc, q0, dq0)

    # Forces and torques of the gait node under each seed node's middle, turned with it.
    m = problem.m
    mid = t0 + 0.5 * h
    mid_off, _ = offset(mid)
    gait_nodes = np.clip(np.searchsorted(gait.node_times - gait.node_times[0],
                                         np.mod(mid, period), side="right") - 1,
                         0, gait.n_nodes - 1)
    for n in range(N):
        g = np.asarray(gait.grf[gait_nodes[n]], dtype=float)  # (feet, 3), N
        cn, sn = math.cos(mid_off[n]), math.sin(mid_off[n])
        for f in range(problem.n_feet):
            fx, fy, fz = g[f]
            for axis, value in enumerate((cn * fx - sn * fy, sn * fx + cn * fy, fz)):
                set_within_bounds(m.grf[n, f, axis], value / problem.bw)
        for k in range(problem.n_joints):
            set_within_bounds(m.taus[n, k], float(gait.tau[gait_nodes[n], k]) / problem.tau_max)
    v_sum = write_foot_heights(problem, qc, dqc)
    problem.friction.seed(problem, v_sum)
    return {"periods": periods, "step_s": h, "span_s": span}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--turn-angle", type=float, default=45.0)
    ap.add_argument("--speed", type=float, default=2.0)
    ap.add_argument("--nodes", type=int, default=100)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--gait", required=True, help="steady-state trajectory (.npz)")
    ap.add_argument("--blend", default="random",
                    help="heading blend start,end (share of span), or random: start in "
                         "[0, 0.3], end in [0.7, 1] from --seed")
    ap.add_argument("--final-eps", type=float, default=1000.0)
    ap.add_argument("--ladder", default="{}", help="ladder overrides (YAML)")
    ap.add_argument("--tag", default="gait-seed")
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "gait_seed.jsonl"))
    a = ap.parse_args()

    from traj_gen.optimize.backends import get_backend
    from traj_gen.optimize.ladder import LadderConfig, run_ladder
    from traj_gen.optimize.planner import PlannerSettings, build_problem, merge_settings
    from traj_gen.request import PlanRequest
    from traj_gen.tasks.apex import apex_state
    from traj_gen.trajectory import Trajectory

    gait = Trajectory.load(a.gait)
    apex = apex_state(gait)
    req = PlanRequest(robot="biped", task="turn", nodes=a.nodes, seeds=[a.seed],
                      final_eps=a.final_eps, backend="casadi", target_speed=a.speed,
                      turn_angle=a.turn_angle,
                      extras={"horizon": 1.0, "final_velocity": "rotated",
                              "apex": apex.as_extras()}).validate()
    settings = PlannerSettings.load(robot="biped", task="turn")
    ladder = LadderConfig.from_dict(merge_settings(asdict(settings.ladder),
                                                   yaml.safe_load(a.ladder) or {}))
    cfg = replace(ladder, final_eps=a.final_eps)
    problem, _task, params = build_problem(req)
    backend = _Tracing(get_backend("casadi"))
    backend.prepare(problem.m)
    delta = params.final_psi() - apex.value("psi")
    if a.blend == "random":
        rng = np.random.default_rng(a.seed)
        blend = (float(rng.uniform(0.0, 0.3)), float(rng.uniform(0.7, 1.0)))
    else:
        blend = tuple(float(v) for v in a.blend.split(","))
    chose = gait_seed(problem, gait, delta, blend)
    chose["blend"] = list(blend)
    print(f"gait seed: {chose}", flush=True)
    t_start = time.perf_counter()
    result = run_ladder(problem, backend, cfg, seed=a.seed,
                        progress=lambda s: print(_line(s), flush=True))
    wall = time.perf_counter() - t_start
    print(f"{a.tag}: success {result.success}, {sum(s.iterations for s in result.stages)} "
          f"iterations, {wall:.1f} s, duration {problem.duration():.3f} s {result.message}")
    with open(a.out, "a") as fh:
        fh.write(json.dumps({"tag": a.tag, "args": vars(a), "seed_choice": chose,
                             "ok": bool(result.success), "wall_s": wall, "message": result.message,
                             "loadavg": os.getloadavg(),
                             "stages": [asdict(s) for s in result.stages]}, default=str) + "\n")
    return 0 if result.success else 1


if __name__ == "__main__":
    raise SystemExit(main())
