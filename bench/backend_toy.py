"""Synthetic benchmark for the backend layer: a 2-DOF pendulum-with-contact swing-up,
Radau-3 collocation with variable h, N elements, complementarity y*lam <= eps."""
import sys
import time

import numpy as np
import pyomo.environ as pe

from traj_gen.optimize.backends import SolveOptions, get_backend
from traj_gen.optimize.backends.base import ModelIndex, violations
from traj_gen.optimize.problem_size import problem_size

A = np.array([[0.19681547722366, -0.06553542585020, 0.02377097434822],
              [0.39442431473909, 0.29207341166523, -0.04154875212600],
              [0.37640306270047, 0.51248582618842, 0.11111111111111]])


def build(N: int) -> pe.ConcreteModel:
    m = pe.ConcreteModel()
    m.N = pe.RangeSet(1, N)
    m.C = pe.RangeSet(1, 3)
    m.D = pe.RangeSet(1, 2)
    m.eps = pe.Param(mutable=True, initialize=1.0)
    m.w_h = pe.Param(mutable=True, initialize=1.0)
    rng = np.random.default_rng(0)
    m.q0 = pe.Var(m.D, initialize=0.0)
    m.dq0 = pe.Var(m.D, initialize=0.0)
    for d in m.D:
        m.q0[d].fix(0.0)
        m.dq0[d].fix(0.0)
    m.q = pe.Var(m.N, m.C, m.D, bounds=(-4, 4), initialize=lambda _, n, c, d: rng.uniform(-.1, .1))
    m.dq = pe.Var(m.N, m.C, m.D, bounds=(-20, 20), initialize=0.0)
    m.ddq = pe.Var(m.N, m.C, m.D, bounds=(-200, 200), initialize=0.01)
    m.u = pe.Var(m.N, m.D, bounds=(-10, 10), initialize=0.0)
    m.lam = pe.Var(m.N, bounds=(0, 50), initialize=1.0)
    m.h = pe.Var(m.N, bounds=(0.002, 0.02), initialize=0.01)

    def prev(v0, v, n, d):
        return v0[d] if n == 1 else v[n - 1, 3, d]

    m.col_q = pe.Constraint(m.N, m.C, m.D, rule=lambda m, n, c, d: m.q[n, c, d] == prev(
        m.q0, m.q, n, d) + m.h[n] * sum(A[c - 1, k - 1] * m.dq[n, k, d] for k in m.C))
    m.col_dq = pe.Constraint(m.N, m.C, m.D, rule=lambda m, n, c, d: m.dq[n, c, d] == prev(
        m.dq0, m.dq, n, d) + m.h[n] * sum(A[c - 1, k - 1] * m.ddq[n, k, d] for k in m.C))
    m.y = pe.Expression(m.N, rule=lambda m, n: 1.2 + pe.cos(m.q[n, 1, 1])
                        + 0.5 * pe.cos(m.q[n, 1, 1] + m.q[n, 1, 2]))

    def dyn(m, n, c, d):
        q1, q2 = m.q[n, c, 1], m.q[n, c, 2]
        dq1, dq2 = m.dq[n, c, 1], m.dq[n, c, 2]
        a1, a2 = m.ddq[n, c, 1], m.ddq[n, c, 2]
        if d == 1:
            return ((2 + pe.cos(q2)) * a1 + (0.5 + 0.5 * pe.cos(q2)) * a2
                    - 0.5 * pe.sin(q2) * (2 * dq1 * dq2 + dq2 ** 2) + 9.81 * pe.sin(q1)
                    == m.u[n, 1] + m.lam[n] * pe.sin(q1))
        return ((0.5 + 0.5 * pe.cos(q2)) * a1 + 0.5 * a2 + 0.5 * pe.sin(q2) * dq1 ** 2
                + 4.9 * pe.sin(q1 + q2) == m.u[n, 2] + 0.5 * m.lam[n] * pe.sin(q1 + q2))

    m.dyn = pe.Constraint(m.N, m.C, m.D, rule=dyn)
    m.gap = pe.Constraint(m.N, rule=lambda m, n: m.y[n] >= 0)
    m.comp = pe.Constraint(m.N, rule=lambda m, n: m.y[n] * m.lam[n] <= m.eps)
    m.end_q = pe.Constraint(expr=m.q[N, 3, 1] == 3.0)
    m.end_dq = pe.Constraint(m.D, rule=lambda m, d: m.dq[N, 3, d] == 0)
    m.obj = pe.Objective(expr=sum(m.h[n] * (m.u[n, 1] ** 2 + m.u[n, 2] ** 2) for n in m.N)
                         + m.w_h * sum(m.h[n] for n in m.N))
    return m


def main(N: int, backends: list[str]) -> None:
    t = time.perf_counter()
    m0 = build(N)
    print(f"N={N}: Pyomo build {time.perf_counter() - t:.2f}s; size {problem_size(m0)}")
    t = time.perf_counter()
    idx = ModelIndex.build(m0)
    print(f"ModelIndex.build {time.perf_counter() - t:.3f}s")
    t = time.perf_counter()
    violations(idx)
    print(f"violations() {time.perf_counter() - t:.3f}s")
    ladder = [1.0, 0.1, 0.01, 0.001]
    for name in backends:
        m = build(N)
        b = get_backend(name)
        t = time.perf_counter()
        b.prepare(m)
        prep = time.perf_counter() - t
        extra = ""
        if name == "casadi":
            extra = f" (conversion {b.conversion_time:.2f}s, solver construction " \
                    f"{b.construction_time:.2f}s)"
        print(f"[{name}] prepare {prep:.2f}s{extra}")
        warm = None
        tot_it, tot_t = 0, 0.0
        for eps in ladder:
            m.eps.set_value(eps)
            wm = warm is not None
            opts = SolveOptions(tol=1e-6, max_iter=1000, max_wall_time=120,
                                mu_strategy="adaptive", warm_start_multipliers=wm,
                                extra={"warm_start_bound_push": 1e-9,
                                       "warm_start_mult_bound_push": 1e-9,
                                       "mu_init": 1e-4} if wm else {})
            r = b.solve(m, opts, warm)
            it = r.iterations or 0
            tot_it += it
            tot_t += r.wall_time
            ev = "" if r.eval_time is None else \
                f" eval {r.eval_time:.3f}s ({100 * r.eval_time / max(r.solver_time, 1e-9):.0f}%)"
            print(f"  eps={eps:g}: {r.status:10s} it={it:4d} wall={r.wall_time:6.2f}s "
                  f"{1000 * r.wall_time / max(it, 1):6.1f} ms/it obj={r.objective:.6f} "
                  f"viol={r.constraint_violation:.1e}{ev}")
            if r.warm.lam_g is not None:
                warm = r.warm
        print(f"  total {tot_it} it, {tot_t:.2f}s, {1000 * tot_t / max(tot_it, 1):.1f} ms/it")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 200,
         sys.argv[2].split(",") if len(sys.argv) > 2 else ["casadi", "pounce"])
