"""A coarse start: the first stages of the ladder solved on a mesh of N / divisor nodes, then
interpolated onto the full mesh as the initial guess of its ladder.

Why: stage 0 (J_initialize, eps 1000) is a feasibility problem whose iterations are mostly
degenerate (median primal step 0.002-0.009 on the biped at N = 100, 600-1000 iterations, a
quarter to a half of a plan; bench/findings.md). The same problem on a quarter of the nodes
costs about a third per iteration (0.1 s against 0.3 s), and its point, interpolated, leaves
the full mesh little more than the interpolation error to remove.

The interpolation, for a coarse solution with steps hs_c (in units of its own hM = T / Nc):
    fine node n lies in coarse node c(n) = floor(n Nc / N), and hs[n] = hs_c[c(n)], so every
    coarse step is split into N / Nc equal fine steps and the horizon is kept;
    q, dq, ddq at the fine collocation times: the polynomials the coarse collocation implies
    on each coarse node (trajectory_start.CollocationPolynomials);
    foot heights rho: recomputed from the interpolated q (as seeding does);
    every other node-indexed variable (torques, GRFs, friction slacks): the value of c(n).
    the slip variables: re-seeded from the fine foot velocities, the force directions kept
    (FrictionModel.reseed_slip).
What it does not do: the interpolated point does not satisfy the dynamics or the
complementarities exactly (forces are constant over a coarse node); a J_initialize stage on
the full mesh restores them before its ladder goes on, so the last stages (and the
verifier) are the thesis's method on the thesis's mesh. The
random seed enters through the coarse problem's seeding, so a seed reaches another local
optimum than without the coarse start.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pyomo.environ as pe

from traj_gen.optimize.collocation import RADAU_C
from traj_gen.optimize.seeding import set_within_bounds, write_foot_heights, write_states
from traj_gen.optimize.trajectory_start import CollocationPolynomials

if TYPE_CHECKING:
    from traj_gen.optimize.problem import Problem

# Solved by interpolation or from the interpolated states, not copied.
_STATE_VARS = ("q", "dq", "ddq", "q0", "dq0", "tt", "tt0", "hs", "rho")
FINE_LADDERS = ("restart", "continue")


@dataclass(frozen=True)
class CoarseStart:
    """``divisor``: the coarse mesh has round(N / divisor) nodes (0 or 1: off).
    ``until_eps``: the coarse ladder runs down to this eps (1000: stage 0 only).
    ``fine_ladder``: "restart" runs the full ladder on the fine mesh from stage 0;
    "continue" makes the interpolated point feasible there at ``until_eps`` (a J_initialize
    stage) and then runs only the stages after ``until_eps``.
    ``min_nodes``: no coarse start when the coarse mesh would have fewer nodes."""

    divisor: int = 0
    until_eps: float = 1000.0
    fine_ladder: str = "restart"
    min_nodes: int = 10

    @classmethod
    def from_dict(cls, data: dict[str, Any] | None) -> CoarseStart:
        data = dict(data or {})
        unknown = sorted(set(data) - set(cls.__dataclass_fields__))
        if unknown:
            raise ValueError(f"seeding.coarse: unknown options {unknown}; allowed: "
                             f"{sorted(cls.__dataclass_fields__)}")
        start = cls(divisor=int(data.get("divisor", 0)),
                    until_eps=float(data.get("until_eps", 1000.0)),
                    fine_ladder=str(data.get("fine_ladder", "restart")),
                    min_nodes=int(data.get("min_nodes", 10)))
        if start.fine_ladder not in FINE_LADDERS:
            raise ValueError(f"seeding.coarse.fine_ladder: allowed {list(FINE_LADDERS)}, got "
                             f"{start.fine_ladder!r}")
        if start.divisor < 0:
            raise ValueError(f"seeding.coarse.divisor: allowed 0 (off) or >= 2, got "
                             f"{start.divisor}")
        if start.until_eps <= 0:
            raise ValueError(f"seeding.coarse.until_eps: allowed > 0, got {start.until_eps}")
        return start

    def nodes(self, full_nodes: int) -> int | None:
        """The coarse mesh's node count for a full mesh of ``full_nodes``, or None (off)."""
        if self.divisor <= 1:
            return None
        coarse = round(full_nodes / self.divisor)
        return coarse if coarse >= self.min_nodes else None


def interpolate_solution(fine: Problem, coarse: Problem) -> None:
    """Write the coarse problem's current point into the fine problem's variables (module
    docstring). Fixed variables (task conditions) keep their values."""
    if fine.nq != coarse.nq or fine.n_feet != coarse.n_feet:
        raise ValueError("coarse and fine problems are of different robots")
    mf, mc = fine.m, coarse.m
    N, Nc = fine.N, coarse.N
    owner = (np.arange(N) * Nc) // N  # c(n)

    hs = coarse.values(mc.hs)[owner]
    h = fine.h_nominal * hs
    t0 = np.concatenate([[0.0], np.cumsum(h)[:-1]])
    tc = t0[:, None] + h[:, None] * RADAU_C[None, :]
    states = CollocationPolynomials.of_problem(coarse)
    q, dq, ddq = states.at(tc)
    q0, dq0, _ = states.at(t0)
    write_states(fine, hs, t0, tc, q, dq, ddq, q0, dq0)
    v_sum = write_foot_heights(fine, q, dq)

    for fine_var in mf.component_objects(pe.Var, descend_into=True):
        name = fine_var.local_name
        if name in _STATE_VARS:
            continue
        coarse_var = mc.find_component(fine_var.name)
        if coarse_var is None:
            continue
        _copy_by_owner(fine_var, coarse_var, mf.N, owner)
    fine.friction.reseed_slip(fine, v_sum)


def _copy_by_owner(fine_var: Any, coarse_var: Any, node_set: Any, owner: np.ndarray) -> None:
    """fine_var[n, *rest] = coarse_var[c(n), *rest] for a variable indexed by the node set
    first; any other variable is copied index by index."""
    index_set = fine_var.index_set() if fine_var.is_indexed() else None
    first = next(iter(index_set.subsets()), None) if index_set is not None else None
    by_node = index_set is node_set or first is node_set
    for index, var in fine_var.items():
        key = index
        if by_node:
            idx = index if isinstance(index, tuple) else (index,)
            key = (int(owner[idx[0]]), *idx[1:]) if len(idx) > 1 else int(owner[idx[0]])
        if key in coarse_var and coarse_var[key].value is not None:
            set_within_bounds(var, float(coarse_var[key].value))
