"""Costs (3.34) and the time upper bound (3.39), with weights as mutable Params.

    J_initialize = 1                  (w_time = w_torque = 0: a constant objective)
    J_time   = sum_n h[n]                                 [s]
    J_torque = sum_n sum_k tau[n, k]^2 h[n]               [N^2 m^2 s]
    (3.39)     sum_n h[n] <= time_cap                     [s]  (huge when inactive)

The solver sees the dimensionless objective
    w_time * sum_n hs[n] / N  +  w_torque * sum_n sum_k (tau/tau_max)^2 hs[n] / N
(= J_time / T and J_torque / (tau_max^2 T)), so both are O(1) and Ipopt's tol means the
same for both. Stage statistics report the SI values.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import pyomo.environ as pe

if TYPE_CHECKING:
    from traj_gen.optimize.problem import Problem

OBJECTIVES = ("initialize", "time", "torque")
WEIGHTS = {"initialize": (0.0, 0.0), "time": (1.0, 0.0), "torque": (0.0, 1.0)}


def add_costs(problem: Problem) -> None:
    m = problem.m
    inv_n = 1.0 / problem.N
    m.J_time_scaled = pe.Expression(expr=inv_n * sum(m.hs[n] for n in m.N))
    m.J_torque_scaled = pe.Expression(
        expr=inv_n * sum(m.taus[n, k] ** 2 * m.hs[n] for n in m.N for k in m.K))
    m.objective = pe.Objective(
        expr=m.w_time * m.J_time_scaled + m.w_torque * m.J_torque_scaled, sense=pe.minimize)
    m.time_upper_bound = pe.Constraint(expr=m.hM * sum(m.hs[n] for n in m.N) <= m.time_cap)


def objective_value(problem: Problem, name: str) -> float:
    """The SI value of the named cost at the current point (J_initialize = 1)."""
    if name == "time":
        return problem.duration()
    if name == "torque":
        return problem.torque_cost()
    return 1.0
