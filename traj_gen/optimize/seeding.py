"""Initial guesses (3.2.8): random states from a seed, everything else small.

Strategies (``strategy`` argument, default from config/solver.yaml):

``uniform``  the thesis literally, except for the accelerations: q and dq uniformly random within
             their ranges independently at every sample; accelerations and all other
             variables 0.01 (random accelerations leave Ipopt in restoration until max_iter).
``consistent`` two random poses qa, qb (uniform within the bounds) joined by a straight
             line in time over the horizon T: q(t) = qa + (qb - qa) t / T, dq = (qb - qa)/T,
             ddq = 0. This satisfies the collocation and continuity equations (3.27)-(3.32)
             exactly, so the first stage only has to fix dynamics, contact and the task.

In both, steps start at h = hM, times follow from them, foot heights and the friction
model's slacks are set from the seeded states (numpy, outside the NLP), GRFs and torques
are 0.01 (in BW and stall torques).

``gait``     (the turn) the steady-state gait the apex comes from (``GaitSeed``), repeated
             over the horizon in whole periods (steps K P / N, K = round(T / P)), so the seed
             starts and ends at the apex, with its forces and torques; its heading turns by
             the task's heading change over a window [a, b] of the span drawn from the seed
             (a in [0, 0.3], b in [0.7, 1] of it), the base velocity, path and horizontal
             forces turning with it. It is nearly dynamically feasible where the random line
             is not: the biped's 45 deg turn, N = 100, stage 0 took 63 and 111 iterations
             (seeds 0 and 1) against the line's 847 and 1042 (bench/findings.md, 2026-12-18:
             the turn seeded by its apex gait, with an L-BFGS stage 0). Without a gait (an
             apex given as bare numbers) it falls back to ``consistent``, and the
             trajectory's request says so (``seeding``).
             Acceleration and deceleration ramp the gait in from rest, or out to it, over
             the same window: q = q_rest + w (q_gait - q_rest) with w a smoothstep from 0 to
             1 (or 1 to 0), the base's speed w times the gait's, forces and torques blended
             between standing (half the weight on each foot, no torque) and the gait's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from traj_gen.optimize.collocation import RADAU_C

if TYPE_CHECKING:
    from traj_gen.optimize.problem import Problem

STRATEGIES = ("uniform", "consistent", "gait")
SMALL = 0.01
# The heading window of the gait seed: it starts in [0, 0.3] and ends in [0.7, 1] of the span.
BLEND_START = (0.0, 0.3)
BLEND_END = (0.7, 1.0)
RAMPS = ("", "in", "out")


@dataclass(frozen=True)
class GaitSeed:
    """What the ``gait`` strategy repeats: a steady-state Trajectory starting at the task's
    apex, the heading change (rad) the task asks of psi, and its ramp: "in" from the
    robot's rest pose into the gait (acceleration), "out" from the gait to rest
    (deceleration), "" the gait throughout."""

    gait: Any  # Trajectory
    heading_change: float = 0.0
    source: str = ""  # where the gait was read from, for the trajectory's request record
    ramp: str = ""

    def __post_init__(self) -> None:
        if self.ramp not in RAMPS:
            raise ValueError(f"gait seed: ramp {self.ramp!r}; allowed {RAMPS}")


def set_within_bounds(var: Any, value: float) -> None:
    """Set an initial value inside the variable's bounds; fixed variables (task conditions)
    keep their value."""
    if var.fixed:
        return
    lo, hi = var.lb, var.ub
    if lo is not None:
        value = max(value, lo)
    if hi is not None:
        value = min(value, hi)
    var.set_value(float(value))


def _ranges(problem: Problem) -> tuple[np.ndarray, np.ndarray]:
    lo = np.array([problem.robot.bounds[c][0] for c in problem.robot.coordinates])
    hi = np.array([problem.robot.bounds[c][1] for c in problem.robot.coordinates])
    return lo, hi


def seed_problem(problem: Problem, seed: int, strategy: str = "consistent",
                 rate_range: float = 1.0, gait: GaitSeed | None = None) -> dict[str, Any]:
    """Write an initial guess into the Pyomo variables; returns what was seeded, for the
    trajectory's request record. ``rate_range``: |dq| range of the uniform strategy (SI
    units per second); ``gait``: the gait strategy's input (module docstring)."""
    if strategy not in STRATEGIES:
        raise ValueError(f"unknown seeding strategy {strategy!r}; allowed {STRATEGIES}")
    rng = np.random.default_rng(seed)
    if strategy == "gait":
        if gait is not None:
            return {"strategy": "gait", **seed_from_gait(problem, gait, rng)}
        strategy = "consistent"
        record = {"strategy": strategy, "asked": "gait",
                  "why": "no readable gait file came with the apex (extras.apex.gait)"}
    else:
        record = {"strategy": strategy}
    _seed_random(problem, rng, strategy, rate_range)
    return record


def _seed_random(problem: Problem, rng: np.random.Generator, strategy: str,
                 rate_range: float) -> None:
    m = problem.m
    N, nq = problem.N, problem.nq
    lo, hi = _ranges(problem)
    T = problem.spec.horizon
    # sample times, (N, 3) and node starts (N,)
    t0 = problem.h_nominal * np.arange(N)
    tc = t0[:, None] + problem.h_nominal * RADAU_C[None, :]
    if strategy == "uniform":
        q = rng.uniform(lo, hi, size=(N, 3, nq))
        dq = rng.uniform(-rate_range, rate_range, size=(N, 3, nq))
        ddq = np.full((N, 3, nq), SMALL)
        q_start = rng.uniform(lo, hi, size=nq)
        dq_start = rng.uniform(-rate_range, rate_range, size=nq)
    else:
        qa, qb = rng.uniform(lo, hi), rng.uniform(lo, hi)
        slope = (qb - qa) / T
        q = qa + slope * tc[..., None]
        dq = np.broadcast_to(slope, (N, 3, nq)).copy()
        ddq = np.zeros((N, 3, nq))
        q_start, dq_start = qa, slope
    q0 = np.vstack([q_start, q[:-1, 2, :]])
    dq0 = np.vstack([dq_start, dq[:-1, 2, :]])

    write_states(problem, np.ones(N), t0, tc, q, dq, ddq, q0, dq0)
    for v in list(m.taus.values()) + list(m.grf.values()):
        set_within_bounds(v, SMALL)

    # Slacks consistent with the states (computed in numpy, never through the NLP).
    v_sum = write_foot_heights(problem, q, dq)
    problem.friction.seed(problem, v_sum)


def write_states(problem: Problem, hs: np.ndarray, t0: np.ndarray, tc: np.ndarray,
                 q: np.ndarray, dq: np.ndarray, ddq: np.ndarray, q0: np.ndarray,
                 dq0: np.ndarray) -> None:
    """Steps hs (N,), node start times t0 (N,), collocation times tc (N, 3), states q, dq,
    ddq (N, 3, nq) and node starts q0, dq0 (N, nq) into the model, inside their bounds."""
    m = problem.m
    for n in range(problem.N):
        set_within_bounds(m.hs[n], float(hs[n]))
        set_within_bounds(m.tt0[n], float(t0[n]))
        for j in range(3):
            set_within_bounds(m.tt[n, j + 1], float(tc[n, j]))
            for i in range(problem.nq):
                set_within_bounds(m.q[n, j + 1, i], float(q[n, j, i]))
                set_within_bounds(m.dq[n, j + 1, i], float(dq[n, j, i]))
                set_within_bounds(m.ddq[n, j + 1, i], float(ddq[n, j, i]))
        for i in range(problem.nq):
            set_within_bounds(m.q0[n, i], float(q0[n, i]))
            set_within_bounds(m.dq0[n, i], float(dq0[n, i]))


def write_foot_heights(problem: Problem, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
    """Foot heights rho from the states q (N, 3, nq) into the model; returns the feet's
    tangential velocities summed over each node's points, (N, n_feet, 2), for the friction
    model's slacks."""
    m = problem.m
    fns = problem.robot.functions("numpy")
    v_sum = np.zeros((problem.N, problem.n_feet, 2))
    for n in range(problem.N):
        for j in range(3):
            pos = np.asarray(fns.foot_positions(q[n, j]), dtype=float)
            vel = np.asarray(fns.foot_velocities(q[n, j], dq[n, j]), dtype=float)
            for f in range(problem.n_feet):
                set_within_bounds(m.rho[n, j + 1, f], float(pos[3 * f + 2]))
                v_sum[n, f] += vel[3 * f: 3 * f + 2]
    return v_sum


def seed_from_gait(problem: Problem, seed: GaitSeed, rng: np.random.Generator,
                   ) -> dict[str, Any]:
    """The ``gait`` strategy (module docstring); returns its choices."""
    gait = seed.gait
    N = problem.N
    coords = list(problem.robot.coordinates)
    if list(gait.coordinates) != coords:
        raise ValueError(f"gait seed: the gait's coordinates {list(gait.coordinates)} are not "
                         f"the problem's {coords}")
    ix, iy, ipsi = coords.index("x"), coords.index("y"), coords.index("psi")
    period = float(gait.node_times[-1] - gait.node_times[0])
    periods = max(1, round(problem.spec.horizon / period))
    span = periods * period
    h = span / N
    t0 = h * np.arange(N)
    tc = t0[:, None] + h * RADAU_C[None, :]
    times = np.concatenate([[0.0], tc.reshape(-1)])  # node 0's start, then every point
    a = float(rng.uniform(*BLEND_START)) * span
    b = float(rng.uniform(*BLEND_END)) * span
    turn = float(seed.heading_change)

    def heading(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        share = np.clip((t - a) / (b - a), 0.0, 1.0)
        return turn * share, np.where((t > a) & (t < b), turn / (b - a), 0.0)

    phase = np.mod(times, period)
    gait_t = gait.t - gait.t[0]
    q, dq, ddq = (np.stack([np.interp(phase, gait_t, arr[:, i]) for i in range(len(coords))],
                           axis=-1) for arr in (gait.q, gait.dq, gait.ddq))
    if seed.ramp:
        rest = np.asarray(problem.robot.q_rest, dtype=float)
        q, dq, ddq = _ramped(q, dq, ddq, rest, _ramp_weight(times, a, b, seed.ramp), (ix, iy))
    psi_off, psi_rate = heading(times)
    c, s = np.cos(psi_off), np.sin(psi_off)
    for arr in (dq, ddq):  # the horizontal rates turn with the heading
        x, y = arr[:, ix].copy(), arr[:, iy].copy()
        arr[:, ix], arr[:, iy] = c * x - s * y, s * x + c * y
    for i in (ix, iy):  # the base's path: the turned velocity integrated (trapezoids)
        steps = 0.5 * (dq[1:, i] + dq[:-1, i]) * np.diff(times)
        q[:, i] = gait.q[0, i] + np.concatenate([[0.0], np.cumsum(steps)])
    q[:, ipsi] += psi_off
    dq[:, ipsi] += psi_rate
    qc, dqc, ddqc = (arr[1:].reshape(N, 3, -1) for arr in (q, dq, ddq))
    q0 = np.vstack([q[0], qc[:-1, 2]])
    dq0 = np.vstack([dq[0], dqc[:-1, 2]])
    write_states(problem, np.full(N, h), t0, tc, qc, dqc, ddqc, q0, dq0)

    # The gait node under each seed node's middle gives its forces and torques, turned.
    m = problem.m
    mid = t0 + 0.5 * h
    mid_off, _ = heading(mid)
    rel = gait.node_times - gait.node_times[0]
    nodes = np.clip(np.searchsorted(rel, np.mod(mid, period), side="right") - 1,
                    0, len(rel) - 2)
    w_mid = (_ramp_weight(mid, a, b, seed.ramp)[0] if seed.ramp else np.ones(N))
    standing = 1.0 / problem.n_feet  # BW per foot
    for n in range(N):
        cn, sn = math.cos(mid_off[n]), math.sin(mid_off[n])
        w = float(w_mid[n])
        for f in range(problem.n_feet):
            fx, fy, fz = (w * float(v) / problem.bw for v in gait.grf[nodes[n], f])
            fz += (1.0 - w) * standing
            for axis, value in enumerate((cn * fx - sn * fy, sn * fx + cn * fy, fz)):
                set_within_bounds(m.grf[n, f, axis], value)
        for k in range(problem.n_joints):
            set_within_bounds(m.taus[n, k], w * float(gait.tau[nodes[n], k]) / problem.tau_max)
    problem.friction.seed(problem, write_foot_heights(problem, qc, dqc))
    record = {"gait": seed.source, "periods": periods, "step_s": h,
              "heading_window_s": [a, b]}
    if seed.ramp:
        record["ramp"] = seed.ramp
    return record


def _ramp_weight(t: np.ndarray, a: float, b: float, ramp: str,
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The gait's weight w(t) and its first two derivatives: a smoothstep over [a, b], from
    0 to 1 ("in") or 1 to 0 ("out"), flat outside, so the seed starts and ends at rest."""
    d = b - a
    s = np.clip((t - a) / d, 0.0, 1.0)
    inside = (t > a) & (t < b)
    w, dw, ddw = 3 * s**2 - 2 * s**3, np.where(inside, 6 * s * (1 - s) / d, 0.0), \
        np.where(inside, (6 - 12 * s) / d**2, 0.0)
    if ramp == "out":
        return 1.0 - w, -dw, -ddw
    return w, dw, ddw


def _ramped(q: np.ndarray, dq: np.ndarray, ddq: np.ndarray, rest: np.ndarray,
            weight: tuple[np.ndarray, np.ndarray, np.ndarray], horizontal: tuple[int, int],
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The gait's samples (points, nq) blended with the rest pose, q = rest + w (q - rest),
    differentiated exactly; the base's horizontal rates are w times the gait's (its path is
    integrated from them afterwards)."""
    w, dw, ddw = (c[:, None] for c in weight)
    off = q - rest
    q_r = rest + w * off
    dq_r = dw * off + w * dq
    ddq_r = ddw * off + 2 * dw * dq + w * ddq
    for i in horizontal:
        dq_r[:, i] = w[:, 0] * dq[:, i]
        ddq_r[:, i] = dw[:, 0] * dq[:, i] + w[:, 0] * ddq[:, i]
    return q_r, dq_r, ddq_r
