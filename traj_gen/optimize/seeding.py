"""Initial guesses (3.2.8): random states from a seed, everything else small.

Strategies (``strategy`` argument, default from config/solver.yaml):

``uniform``  the thesis literally, with the prototype's fix: q and dq uniformly random within
             their ranges independently at every sample; accelerations and all other
             variables 0.01 (random accelerations leave Ipopt in restoration: trap 1).
``consistent`` two random poses qa, qb (uniform within the bounds) joined by a straight
             line in time over the horizon T: q(t) = qa + (qb - qa) t / T, dq = (qb - qa)/T,
             ddq = 0. This satisfies the collocation and continuity equations (3.27)-(3.32)
             exactly, so the first stage only has to fix dynamics, contact and the task.

In both, steps start at h = hM, times follow from them, foot heights and the friction
model's slacks are set from the seeded states (numpy, outside the NLP), GRFs and torques
are 0.01 (in BW and stall torques).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from traj_gen.optimize.collocation import RADAU_C

if TYPE_CHECKING:
    from traj_gen.optimize.problem import Problem

STRATEGIES = ("uniform", "consistent")
SMALL = 0.01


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
                 rate_range: float = 1.0) -> None:
    """Write an initial guess into the Pyomo variables. ``rate_range``: |dq| range of the
    uniform strategy (SI units per second)."""
    if strategy not in STRATEGIES:
        raise ValueError(f"unknown seeding strategy {strategy!r}; allowed {STRATEGIES}")
    m = problem.m
    rng = np.random.default_rng(seed)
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
