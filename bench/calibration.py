"""The machine's speed on a fixed reference NLP, recorded with every benchmark run.

This host is a shared VM: on a quiet machine the same biped stage took 465 ms per iteration
one day and 534 the next, with the same iterations. A solve that does not depend on
traj_gen's code, timed at the start and the end of each run, tells a slower host from a
slower commit. The NLP: a 100 x 100 grid, a nonlinear Poisson equation as the constraints
and a tracking objective; Ipopt + MUMPS from the casadi wheel, as the planner uses them, with
a KKT system whose fill comes from a 2D mesh, as ours does from the node chain and the
coupled coordinates. It takes 3 iterations; the median of 8 solves took 0.24-0.29 s on 12-20.

    python -m bench.calibration      # the host's speed now, to set beside a timing
"""

from __future__ import annotations

import statistics
import time
from typing import Any

GRID = 100
REPEATS = 8


def _reference_solver(n: int) -> Any:
    import casadi as ca
    import numpy as np

    u, f = ca.SX.sym("u", n * n), ca.SX.sym("f", n * n)
    U, F = ca.reshape(u, n, n), ca.reshape(f, n, n)
    h2 = (1.0 / (n - 1)) ** 2
    inner = U[1:-1, 1:-1]
    laplacian = U[2:, 1:-1] + U[:-2, 1:-1] + U[1:-1, 2:] + U[1:-1, :-2] - 4 * inner
    g = ca.vec(laplacian - h2 * (inner ** 3 + 10 * ca.sin(inner) - F[1:-1, 1:-1]))
    xs = np.linspace(0.0, 1.0, n)
    X, Y = np.meshgrid(xs, xs)
    target = (np.sin(3 * X) * np.cos(2 * Y)).ravel()
    objective = ca.sumsqr(u - target) + 1e-3 * ca.sumsqr(f)
    return ca.nlpsol("reference", "ipopt", {"x": ca.vertcat(u, f), "f": objective, "g": g},
                     {"ipopt": {"print_level": 0, "sb": "yes", "tol": 1e-10, "max_iter": 50},
                      "print_time": False})


def reference_solve(n: int = GRID, repeats: int = REPEATS) -> dict[str, Any]:
    """Median wall and CPU seconds of ``repeats`` solves of the reference NLP (built once)."""
    solver = _reference_solver(n)
    wall, cpu = [], []
    for _ in range(repeats):
        w0, c0 = time.perf_counter(), time.thread_time()
        solver(x0=0, lbg=0, ubg=0)
        wall.append(time.perf_counter() - w0)
        cpu.append(time.thread_time() - c0)
    stats = solver.stats()
    return {"grid": n, "repeats": repeats, "iterations": int(stats["iter_count"]),
            "status": str(stats["return_status"]),
            "median_wall_s": statistics.median(wall), "median_cpu_s": statistics.median(cpu)}


if __name__ == "__main__":
    ref = reference_solve()
    print(f"reference NLP ({ref['grid']} x {ref['grid']} grid, {ref['iterations']} iterations, "
          f"{ref['status']}): median of {ref['repeats']} solves {ref['median_wall_s']:.3f} s "
          f"wall, {ref['median_cpu_s']:.3f} s CPU")
