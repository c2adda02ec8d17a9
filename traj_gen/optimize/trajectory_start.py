"""A solved Trajectory written into a problem as its start (a neighbour start).

The trajectory may have another N, another mu or other boundary conditions than the problem:
it is the solution of a neighbouring problem. What is written:
    node boundaries: the neighbour's node times at the same fractions of its node count
        (tt0[n] = its time at node n * Nn / N, interpolated), so its horizon and the shape
        of its step sizes are kept; hs = h / hM of this problem;
    q, dq, ddq at this problem's collocation times: the neighbour's own samples where N is
        the same, else the polynomials its collocation implies on its nodes
        (CollocationPolynomials);
    foot heights rho: recomputed from the written q (as seeding does);
    torques and GRFs (per node): the neighbour's value on the node holding this node's
        midpoint;
    the friction variables: the force side from the GRFs with this problem's mu
        (FrictionModel.write_forces), the slip side from the foot velocities (reseed_slip).
Fixed variables (this problem's boundary conditions) keep their values, and every value is
clipped into its bounds: the start is not feasible where the problems differ, and the first
stage after it makes it so.

A trajectory that carries its solver point (Trajectory.point) of this problem's layout is
written from that point instead: every variable exactly as the neighbour's solution had it,
the friction force side recomputed only where mu differs. The point of a mirror image
(SolverPoint.mirror, model/mirror.py) is first mapped through the mirror (mirrored_values).
Written from the samples, the biped 45 deg turn (N = 100) differed from its point only in
the friction angles' branch (by 2 pi), yet the 52.5 deg turn took 345 iterations from its
samples against 213 from its point (2026-12-24, bench/findings.md "the neighbour's solver
point"). The point's multipliers (NeighbourStart.multipliers) are what let a problem
restart where it stands: its own problem again in 45 iterations against 337.
"""

from __future__ import annotations

import hashlib
from typing import TYPE_CHECKING, Any

import numpy as np
import pyomo.environ as pe

from traj_gen.optimize.backends.base import WarmStart
from traj_gen.optimize.checkpoint import variable_values
from traj_gen.optimize.collocation import RADAU_C
from traj_gen.optimize.seeding import set_within_bounds, write_foot_heights, write_states
from traj_gen.trajectory import COLLOCATION_POINTS, SolverPoint, Trajectory

if TYPE_CHECKING:
    from traj_gen.optimize.problem import Problem


class CollocationPolynomials:
    """A solution's states as the polynomials its collocation implies: on node c, with
    tau = (t - t0_c) / h_c and L_k the quadratic Lagrange basis on the Radau points,
    ddq(tau) = sum_k ddq_ck L_k(tau), dq its integral from dq0_c and q the integral of dq
    from q0_c. They pass through the solution's samples (to the quadrature's error), and their
    values at another mesh's points satisfy its (3.27)-(3.28) to the same.

    ``t0`` (N,) node start times, ``h`` (N,) steps in s, ``q0``/``dq0`` (N, nq) node starts,
    ``ddq`` (N, 3, nq) at the collocation points."""

    def __init__(self, t0: np.ndarray, h: np.ndarray, q0: np.ndarray, dq0: np.ndarray,
                 ddq: np.ndarray) -> None:
        self.t0, self.h, self.q0, self.dq0, self.ddq = t0, h, q0, dq0, ddq
        basis = []
        for k in range(3):
            others = [RADAU_C[i] for i in range(3) if i != k]
            lk = np.polynomial.Polynomial.fromroots(others)
            basis.append(lk / lk(RADAU_C[k]))
        self.L = basis
        self.I1 = [b.integ() for b in basis]  # integ(): from 0
        self.I2 = [b.integ(2) for b in basis]

    @classmethod
    def of_problem(cls, problem: Problem) -> CollocationPolynomials:
        m, N, nq = problem.m, problem.N, problem.nq
        return cls(problem.values(m.tt0).reshape(N),
                   problem.h_nominal * problem.values(m.hs).reshape(N),
                   problem.values(m.q0).reshape(N, nq), problem.values(m.dq0).reshape(N, nq),
                   problem.values(m.ddq).reshape(N, 3, nq))

    @classmethod
    def of_trajectory(cls, traj: Trajectory) -> CollocationPolynomials:
        N, nq = traj.n_nodes, traj.q.shape[1]
        starts = np.arange(N) * COLLOCATION_POINTS  # sample of node n's start
        return cls(np.asarray(traj.node_times[:-1], dtype=float),
                   np.diff(np.asarray(traj.node_times, dtype=float)),
                   traj.q[starts], traj.dq[starts], traj.ddq[1:].reshape(N, 3, nq))

    def at(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q, dq, ddq at ``times`` (any shape), each of shape times.shape + (nq,)."""
        flat = np.asarray(times, dtype=float).reshape(-1)
        c = np.clip(np.searchsorted(self.t0, flat, side="right") - 1, 0, len(self.t0) - 1)
        h = self.h[c]
        tau = np.clip((flat - self.t0[c]) / h, 0.0, 1.0)
        L = np.stack([b(tau) for b in self.L], -1)  # (S, 3)
        I1 = np.stack([b(tau) for b in self.I1], -1)
        I2 = np.stack([b(tau) for b in self.I2], -1)
        ddq_k = self.ddq[c]  # (S, 3, nq)
        ddq = np.einsum("sk,ski->si", L, ddq_k)
        dq = self.dq0[c] + h[:, None] * np.einsum("sk,ski->si", I1, ddq_k)
        q = (self.q0[c] + (h * tau)[:, None] * self.dq0[c]
             + (h ** 2)[:, None] * np.einsum("sk,ski->si", I2, ddq_k))
        shape = (*np.shape(times), q.shape[-1])
        return q.reshape(shape), dq.reshape(shape), ddq.reshape(shape)


def model_layout(model: pe.ConcreteModel) -> str:
    """A fingerprint of a model's variables and active constraints: their components' names
    and sizes, in order. Two models of one layout order their variables, constraints and so
    their multipliers alike."""
    parts = [f"{c.name}:{len(c)}" for c in model.component_objects(pe.Var, descend_into=True)]
    parts.append("|")
    parts += [f"{c.name}:{sum(1 for d in c.values() if d.active)}"
              for c in model.component_objects(pe.Constraint, active=True, descend_into=True)]
    return hashlib.sha1(";".join(parts).encode()).hexdigest()


def solver_point(problem: Problem, warm: WarmStart | None) -> SolverPoint:
    """The point ``problem`` now holds (a solution), with ``warm``'s multipliers if any."""
    lam_x, lam_g = (warm.lam_x, warm.lam_g) if warm is not None and warm.has_multipliers \
        else (None, None)
    return SolverPoint(model_layout(problem.m), variable_values(problem.m), lam_x, lam_g)


def point_fits(problem: Problem, traj: Trajectory) -> bool:
    """Does ``traj`` carry a solver point of ``problem``'s layout?"""
    point = traj.point
    return point is not None and point.layout == model_layout(problem.m)


def point_multipliers(traj: Trajectory) -> WarmStart | None:
    """The multipliers of ``traj``'s point as a warm start of the current values (None when
    it has none); only for a problem it fits (point_fits)."""
    point = traj.point
    if point is None or point.lam_x is None or point.lam_g is None:
        return None
    return WarmStart(None, point.lam_x, point.lam_g)


def _write_point(problem: Problem, traj: Trajectory, values: np.ndarray) -> None:
    variables = list(problem.m.component_data_objects(pe.Var, descend_into=True))
    for var, value in zip(variables, values, strict=True):
        if not np.isnan(value):
            set_within_bounds(var, float(value))
    if abs(float(traj.request.get("mu", problem.spec.mu)) - problem.spec.mu) > 1e-12:
        problem.friction.write_forces(problem)


# The variable families a mirror image maps (model/mirror.py), by their index sets: Q a
# coordinate (negated where the mirror negates it), K a joint, F a foot, D4 the pyramid's
# edges [x+, x-, y+, y-] (y+ and y- swap), A3 a force's axis (y negated); the friction
# angle is negated too. Time steps and node times are their own mirror.
_MIRRORED = frozenset({"q", "dq", "ddq", "q0", "dq0", "tt", "tt0", "hs", "taus", "grf", "rho",
                       "fr_lt", "fr_sv", "fr_fs", "fr_th", "fr_beta", "fr_ds", "fr_gamma"})
_NEGATED = frozenset({"fr_th"})
_EDGES = (0, 1, 3, 2)


def mirrored_values(problem: Problem, values: np.ndarray, mirror: Any) -> np.ndarray | None:
    """``values``, a solver point of the mirror image of ``problem`` (the same layout), as
    ``problem``'s own point: each variable takes its mirror counterpart's value, negated
    where the mirror negates it. None when the model holds a variable family without a
    known mirror (the start is then written from the samples)."""
    variables = list(problem.m.component_data_objects(pe.Var, descend_into=True))
    position = {id(v): i for i, v in enumerate(variables)}
    sets: dict[str, list[str]] = {}
    out = np.full(len(variables), np.nan)
    for i, var in enumerate(variables):
        family = var.parent_component()
        name = family.local_name
        if name not in _MIRRORED or family.parent_block() is not problem.m:
            return None
        if name not in sets:
            sets[name] = [sub.local_name for sub in family.index_set().subsets()] \
                if family.is_indexed() else []
        raw = var.index()
        index = list(raw) if isinstance(raw, tuple) else [raw]
        sign = -1.0 if name in _NEGATED else 1.0
        for k, kind in enumerate(sets[name]):
            value = index[k]
            if kind == "Q":
                index[k], sign = mirror.coordinates[value], sign * mirror.signs[value]
            elif kind == "K":
                index[k] = mirror.joints[value]
            elif kind == "F":
                index[k] = mirror.feet[value]
            elif kind == "D4":
                index[k] = _EDGES[value]
            elif kind == "A3" and value == 1:
                sign = -sign
        source = family[tuple(index) if len(index) > 1 else index[0]] \
            if family.is_indexed() else family
        out[i] = sign * values[position[id(source)]]
    return out


def write_trajectory(problem: Problem, traj: Trajectory) -> dict[str, Any]:
    """Write ``traj`` into ``problem``'s variables (module docstring); returns what was
    written, for the trajectory's request record."""
    if tuple(traj.coordinates) != tuple(problem.robot.coordinates) \
            or len(traj.feet) != problem.n_feet:
        raise ValueError(f"a {traj.robot} trajectory cannot start a {problem.robot.name} "
                         "problem")
    duration = float(traj.node_times[-1] - traj.node_times[0])
    if point_fits(problem, traj):
        point = traj.point
        assert point is not None
        values = point.values if point.mirror is None else mirrored_values(
            problem, point.values, point.mirror)
        if values is not None:
            _write_point(problem, traj, values)
            return {"nodes_from": traj.n_nodes, "nodes_to": problem.N, "duration_s": duration,
                    "written": "solver point" if point.mirror is None else
                    "mirrored solver point"}
    m, N, Nn = problem.m, problem.N, traj.n_nodes
    node_times = np.asarray(traj.node_times, dtype=float)
    t0_all = np.interp(np.arange(N + 1) * Nn / N, np.arange(Nn + 1), node_times)
    h = np.diff(t0_all)
    t0 = t0_all[:-1]
    tc = t0[:, None] + h[:, None] * RADAU_C[None, :]
    if Nn == N:  # the neighbour's own samples: exactly its collocation point
        nq = problem.nq
        starts = np.arange(N) * COLLOCATION_POINTS
        q, dq, ddq = (np.asarray(a, dtype=float)[1:].reshape(N, 3, nq)
                      for a in (traj.q, traj.dq, traj.ddq))
        q0, dq0 = np.asarray(traj.q, dtype=float)[starts], np.asarray(traj.dq, dtype=float)[starts]
    else:
        states = CollocationPolynomials.of_trajectory(traj)
        q, dq, ddq = states.at(tc)
        q0, dq0, _ = states.at(t0)
    write_states(problem, h / problem.h_nominal, t0, tc, q, dq, ddq, q0, dq0)
    v_sum = write_foot_heights(problem, q, dq)

    # the neighbour's node holding each node's midpoint
    owner = np.clip(np.searchsorted(node_times, t0 + 0.5 * h, side="right") - 1, 0, Nn - 1)
    taus = np.asarray(traj.tau, dtype=float) / problem.tau_max
    grf = np.asarray(traj.grf, dtype=float) / problem.bw
    for n in range(N):
        for k in range(problem.n_joints):
            set_within_bounds(m.taus[n, k], float(taus[owner[n], k]))
        for f in range(problem.n_feet):
            for a in range(3):
                set_within_bounds(m.grf[n, f, a], float(grf[owner[n], f, a]))
    problem.friction.write_forces(problem)
    problem.friction.reseed_slip(problem, v_sum)
    return {"nodes_from": Nn, "nodes_to": N, "duration_s": duration, "written": "samples"}
