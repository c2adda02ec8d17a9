"""Three-point Radau collocation: the matrix of (3.31), state/time variables and continuity.

What it enforces
    (3.27)  q[n, j]  = q0[n]  + h[n] * sum_k a[k, j] * dq[n, k]
    (3.28)  dq[n, j] = dq0[n] + h[n] * sum_k a[k, j] * ddq[n, k]
    (3.29)  q0[n]    = q[n-1, 3]          (3.30)  dq0[n] = dq[n-1, 3]
    (3.32)  tt[n, j] = tt0[n] + h[n] * sum_k a[k, j],  tt0[n] = tt[n-1, 3],
            0.1 hM <= h[n] <= 2 hM,  hM = T / N.
What it approximates
    Each state is a cubic polynomial over a node (Radau IIA, order 2K-1 = 5 at the nodes);
    the dynamics hold only at the three collocation points. Between them nothing is enforced.
Where it does not hold
    Across an impact the true velocity jumps; here it is a steep but continuous cubic, so the
    impulse is spread over the first contact node (bounded by the GRF bound 10 BW).

Scaling: h is stored as ``hs = h / hM`` (dimensionless, in [0.1, 2]) so that every step
variable is O(1) whatever T and N are. Node indices are 0-based here (thesis: 1-based);
collocation indices are j = 1, 2, 3 as in the thesis.
"""

from __future__ import annotations

import numpy as np
import pyomo.environ as pe

# (3.31) exactly as printed: a[k-1, j-1] multiplies dq[n, k] in the equation of point j.
# It is the transpose of the Radau IIA Butcher matrix; column sums are the nodes c_j.
RADAU_A = np.array(
    [
        [0.19681547722366, 0.39442431473909, 0.37640306270047],
        [-0.06553542585020, 0.29207341166523, 0.51248582618842],
        [0.02377097434822, -0.04154875212600, 0.11111111111111],
    ]
)
RADAU_C = RADAU_A.sum(axis=0)  # (0.155, 0.645, 1.0): collocation times as fractions of h
COLLOCATION_POINTS = 3
H_MIN, H_MAX = 0.1, 2.0  # (3.32), in units of hM


def add_collocation(m: pe.ConcreteModel, nq: int, n_nodes: int, h_nominal: float) -> None:
    """Add the index sets, states, times and the collocation/continuity equations to ``m``.

    Parameters: nq generalised coordinates (SI: m, rad), n_nodes N, h_nominal hM (s).
    Creates ``m.N, m.J, m.Q``; variables ``q, dq, ddq`` (n, j, i), ``tt`` (n, j) in s,
    ``q0, dq0`` (n, i), ``tt0`` (n) in s, ``hs`` (n) dimensionless (h = hM * hs).
    """
    m.N = pe.RangeSet(0, n_nodes - 1)
    m.J = pe.RangeSet(1, COLLOCATION_POINTS)
    m.Q = pe.RangeSet(0, nq - 1)
    m.hM = pe.Param(initialize=h_nominal)  # s, fixed for the problem's lifetime

    m.q = pe.Var(m.N, m.J, m.Q)
    m.dq = pe.Var(m.N, m.J, m.Q)
    m.ddq = pe.Var(m.N, m.J, m.Q)
    m.tt = pe.Var(m.N, m.J)
    m.q0 = pe.Var(m.N, m.Q)
    m.dq0 = pe.Var(m.N, m.Q)
    m.tt0 = pe.Var(m.N)
    m.hs = pe.Var(m.N, bounds=(H_MIN, H_MAX), initialize=1.0)

    a = RADAU_A

    def integ_q(m, n, j, i):  # (3.27)
        return m.q[n, j, i] == m.q0[n, i] + m.hM * m.hs[n] * sum(
            a[k - 1, j - 1] * m.dq[n, k, i] for k in m.J
        )

    def integ_dq(m, n, j, i):  # (3.28)
        return m.dq[n, j, i] == m.dq0[n, i] + m.hM * m.hs[n] * sum(
            a[k - 1, j - 1] * m.ddq[n, k, i] for k in m.J
        )

    def integ_t(m, n, j):  # (3.32)
        return m.tt[n, j] == m.tt0[n] + m.hM * m.hs[n] * float(RADAU_C[j - 1])

    m.colloc_q = pe.Constraint(m.N, m.J, m.Q, rule=integ_q)
    m.colloc_dq = pe.Constraint(m.N, m.J, m.Q, rule=integ_dq)
    m.colloc_t = pe.Constraint(m.N, m.J, rule=integ_t)

    last = COLLOCATION_POINTS
    inner = pe.RangeSet(1, n_nodes - 1) if n_nodes > 1 else pe.Set(initialize=[])
    m.N_inner = inner
    m.cont_q = pe.Constraint(inner, m.Q, rule=lambda m, n, i: m.q0[n, i] == m.q[n - 1, last, i])
    m.cont_dq = pe.Constraint(
        inner, m.Q, rule=lambda m, n, i: m.dq0[n, i] == m.dq[n - 1, last, i]
    )
    m.cont_t = pe.Constraint(inner, rule=lambda m, n: m.tt0[n] == m.tt[n - 1, last])
    m.tt0[0].fix(0.0)  # the clock starts at 0 (a fixed variable, not a constraint)
