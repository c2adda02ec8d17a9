"""Inelastic hard contact (3.36)-(3.37): one complementarity per node and foot.

What it enforces (per foot f, units in brackets)
    rho[n, j] = z_foot(q[n, j]) >= 0                [m]   at every collocation point
    lambda_z[n] >= 0                                [BW]  (a variable bound)
    BW * (sum_j rho[n+1, j]) * lambda_z[n] <= eps   [N*m]   (lambda_z in BW, times BW)
    and z_foot(q0[0]) >= 0 at the very first sample.
What it approximates
    The complementarity rho * lambda_z = 0, relaxed to <= eps (3.35). The foot heights are
    summed over the three collocation points (3.36), so the contact mode is constant over a
    node. The product pairs lambda on node n with the gap on node n+1 (thesis 3.37): force may
    start one node before touchdown, which spreads the impact over that node (and shows up
    as a large lambda_z on the "impact node"; see docs/formulation.md).
Where it does not hold
    The last node has no successor; it is paired with its own gap. Between collocation
    points the foot may dip below the ground by the cubic's interpolation error. The ground is
    the plane z = 0.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import pyomo.environ as pe

if TYPE_CHECKING:
    from traj_gen.optimize.problem import Problem


def gap_node(problem: Problem, n: int) -> int:
    """Node whose summed foot height is paired with lambda_z[n] (n+1, or n on the last)."""
    return n + 1 if n + 1 < problem.N else n


def add_hard_contact(problem: Problem) -> None:
    m = problem.m
    m.rho = pe.Var(m.N, m.J, m.F, bounds=(0.0, None), initialize=0.01)  # m
    m.foot_height = pe.Constraint(
        m.N, m.J, m.F,
        rule=lambda m, n, j, f: m.rho[n, j, f] == problem.foot_position(n, j, f)[2],
    )
    m.foot_height_start = pe.Constraint(
        m.F, rule=lambda m, f: problem.start_position(f)[2] >= 0.0)

    def compl(m, n, f):
        g = gap_node(problem, n)
        return m.compl_scale * sum(m.rho[g, j, f] for j in m.J) * m.grf[n, f, 2] <= m.eps

    m.compl_contact = pe.Constraint(m.N, m.F, rule=compl)
