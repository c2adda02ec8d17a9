"""Tests of the solver-backend layer (traj_gen.optimize.backends, problem_size).

Run with OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 (the bundled BLAS threads spin otherwise).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pyomo.environ as pe
import pytest

from traj_gen.errors import InvalidRequest
from traj_gen.optimize.backends import (
    STATUSES,
    SolveOptions,
    available_backends,
    get_backend,
)
from traj_gen.optimize.backends.base import map_ipopt_status, violations
from traj_gen.optimize.backends.pyomo_converter import convert
from traj_gen.optimize.backends.solver_log import parse_solver_log
from traj_gen.optimize.backends.solverfactory_backend import ipopt_executable_available
from traj_gen.optimize.problem_size import problem_size

# ---------------------------------------------------------------------------------------
# models


def expression_zoo() -> pe.ConcreteModel:
    """Every expression kind the converter handles, with mutable Params in bodies and
    bounds, a fixed variable, a named Expression shared by several constraints, and a
    constraint whose body Pyomo builds on access (both sides contain variables)."""
    m = pe.ConcreteModel()
    m.I = pe.RangeSet(0, 3)
    m.x = pe.Var(m.I, bounds=(-2, 2), initialize=0.3)
    m.y = pe.Var(bounds=(0.1, 5), initialize=1.0)
    m.z = pe.Var(initialize=0.7)
    m.z.fix(0.7)
    m.eps = pe.Param(mutable=True, initialize=0.5)
    m.w = pe.Param(m.I, mutable=True, initialize=lambda _, i: 1.0 + i)
    m.k = pe.Param(initialize=3.0)  # immutable: becomes a constant
    m.e = pe.Expression(expr=pe.sin(m.x[0]) * m.x[1] + m.z)
    m.e2 = pe.Expression(expr=m.e**2 + pe.cos(m.x[2]))  # nested named expressions
    m.c_sum = pe.Constraint(expr=sum(m.w[i] * m.x[i] for i in m.I) + 2 * m.y - m.k == 1)
    m.c_prod = pe.Constraint(expr=m.x[0] * m.x[1] * m.y <= m.eps)          # param in upper
    m.c_div = pe.Constraint(expr=m.eps * m.w[1] <= m.x[2] / m.y + m.e)     # param in lower
    m.c_range = pe.Constraint(expr=pe.inequality(-m.eps, m.e2 - m.x[3] ** 3, 2 * m.eps))
    m.c_both = pe.Constraint(expr=m.x[0] ** 2 + m.z * m.y >= m.x[1] - m.x[3])
    m.c_fun = pe.Constraint(expr=pe.sqrt(m.y) + pe.exp(-m.x[1]) + pe.log(m.y + 1)
                            + pe.tanh(m.x[3]) - abs(m.x[2]) + m.y ** m.eps <= 10)
    m.c_neg = pe.Constraint(expr=-(m.x[0] - m.x[1]) + m.x[2] ** 0.5 * 0 + m.e * m.e >= -5)
    m.c_if = pe.Constraint(expr=pe.Expr_if(IF=m.x[0] <= 0, THEN=m.x[1], ELSE=-m.x[1]) <= 3)
    m.obj = pe.Objective(expr=m.e2 + (m.x[3] - m.w[2]) ** 2 / (1 + m.y) + m.eps * m.y,
                         sense=pe.maximize)
    return m


def complementarity_model(n: int = 6) -> pe.ConcreteModel:
    """A small MPCC relaxation: a_i, b_i >= 0, a_i b_i <= eps, a_i - b_i = d_i, plus a
    coupling row, so each pair must pick a branch as eps -> 0."""
    m = pe.ConcreteModel()
    m.I = pe.RangeSet(0, n - 1)
    d = np.linspace(-1.0, 1.0, n)
    m.a = pe.Var(m.I, bounds=(0, None), initialize=1.0)
    m.b = pe.Var(m.I, bounds=(0, None), initialize=1.0)
    m.s = pe.Var(bounds=(-10, 10), initialize=0.0)
    m.eps = pe.Param(mutable=True, initialize=1.0)
    m.comp = pe.Constraint(m.I, rule=lambda m, i: m.a[i] * m.b[i] <= m.eps)
    m.link = pe.Constraint(m.I, rule=lambda m, i: m.a[i] - m.b[i] + 0.1 * m.s == float(d[i]))
    m.obj = pe.Objective(expr=sum((m.a[i] - 0.5) ** 2 + (m.b[i] - 0.5) ** 2 for i in m.I)
                         + (m.s - 1) ** 2)
    return m


def complementarity_residual(m: pe.ConcreteModel) -> float:
    """Max violation of the complementarity model, computed here from first principles."""
    d = np.linspace(-1.0, 1.0, len(m.I))
    eps = pe.value(m.eps)
    res = [0.0]
    for i in m.I:
        a, b, s = pe.value(m.a[i]), pe.value(m.b[i]), pe.value(m.s)
        res += [a * b - eps, abs(a - b + 0.1 * s - d[i]), -a, -b]
    return max(res)


def small_nlp() -> pe.ConcreteModel:
    m = pe.ConcreteModel()
    m.x = pe.Var(bounds=(0, 3), initialize=1.0)
    m.y = pe.Var(bounds=(None, 5), initialize=1.0)
    m.u = pe.Var(bounds=(-1, 1), initialize=0.0)
    m.eps = pe.Param(mutable=True, initialize=0.1)
    m.c = pe.Constraint(expr=m.x * m.y <= m.eps)
    m.d = pe.Constraint(expr=m.x + m.y + pe.sin(m.u) == 1)
    m.obj = pe.Objective(expr=(m.x - 2) ** 2 + (m.y - 2) ** 2 + (m.u - 2) ** 2)
    return m


# ---------------------------------------------------------------------------------------
# converter


def test_converter_reproduces_pyomo_values() -> None:
    m = expression_zoo()
    nlp = convert(m)
    idx = nlp.index
    # the fixed z and every mutable Param seen become parameters; k is a constant
    names = {o.name for o in nlp.param_objs}
    assert {"z", "eps", "w[0]", "w[1]", "w[2]", "w[3]"} == names
    assert idx.nx == 5 and idx.ng == len(list(m.component_data_objects(pe.Constraint)))
    fg = ca.Function("fg", [nlp.x, nlp.p], [nlp.f, nlp.g])
    rng = np.random.default_rng(0)
    for _ in range(20):
        x = rng.uniform(-1.5, 1.5, idx.nx)
        x[[i for i, v in enumerate(idx.variables) if v.name == "y"]] = rng.uniform(0.2, 4)
        idx.set_primal(x)
        m.eps.set_value(rng.uniform(0.1, 2.0))
        m.w[2].set_value(rng.uniform(-3, 3))
        m.z.fix(rng.uniform(-1, 1))
        f, g = fg(x, nlp.param_values())
        assert float(f) == pytest.approx(-pe.value(m.obj.expr), rel=1e-12, abs=1e-12)
        expect = [pe.value(c.body) for c in idx.constraints]
        np.testing.assert_allclose(np.asarray(g).ravel(), expect, rtol=1e-12, atol=1e-12)
        lo, hi = idx.con_bounds()  # bounds follow the Params at every read
        c_prod, c_div = idx.constraints.index(m.c_prod), idx.constraints.index(m.c_div)
        assert hi[c_prod] == pytest.approx(pe.value(m.eps))
        assert lo[c_div] == pytest.approx(pe.value(m.eps) * pe.value(m.w[1]))


def test_converter_memo_survives_temporary_bodies() -> None:
    """Bodies built on access (both sides variable) are temporaries: converting many of them
    must not alias a recycled id to an earlier sub-expression (Pyomo builds temporary
    bodies on access)."""
    m = pe.ConcreteModel()
    m.I = pe.RangeSet(0, 199)
    m.x = pe.Var(m.I, initialize=lambda _, i: 0.01 * i)
    m.c = pe.Constraint(m.I, rule=lambda m, i: pe.sin(m.x[i]) >= m.x[(i + 1) % 200] ** 2)
    m.obj = pe.Objective(expr=sum(m.x[i] for i in m.I))
    nlp = convert(m)
    g = ca.Function("g", [nlp.x, nlp.p], [nlp.g])(nlp.index.primal(), nlp.param_values())
    expect = [pe.value(c.body) for c in nlp.index.constraints]
    np.testing.assert_allclose(np.asarray(g).ravel(), expect, rtol=1e-12, atol=1e-14)


# ---------------------------------------------------------------------------------------
# casadi backend


def test_casadi_ladder_prepared_once_and_warm_started() -> None:
    m = complementarity_model()
    backend = get_backend("casadi")
    backend.prepare(m)
    nlp = backend.nlp
    warm, results = None, []
    for eps in (1.0, 0.1, 0.01):
        m.eps.set_value(eps)
        opts = SolveOptions(tol=1e-8, warm_start_multipliers=warm is not None,
                            extra={"warm_start_bound_push": 1e-9,
                                   "warm_start_mult_bound_push": 1e-9} if warm else {})
        res = backend.solve(m, opts, warm)
        assert res.status == "solved", res.message
        assert res.success and res.iterations is not None and res.iterations > 0
        assert complementarity_residual(m) < 1e-6
        assert res.constraint_violation < 1e-6 and res.bound_violation < 1e-6
        # the fast violation (our CasADi rows) equals the one Pyomo itself computes
        assert res.constraint_violation == pytest.approx(violations(nlp.index)[0], abs=1e-12)
        # the result carries a full primal-dual point in index order
        assert res.warm.x.shape == (nlp.index.nx,) and res.warm.lam_g.shape == (nlp.index.ng,)
        np.testing.assert_allclose(res.warm.x, nlp.index.primal())
        assert res.eval_time is not None and 0 < res.eval_time <= res.solver_time
        assert {"nlp_hess_l", "nlp_jac_g"} <= set(res.eval_breakdown)
        results.append(res)
        warm = res.warm
    assert backend.nlp is nlp  # the NLP was never rebuilt
    # at eps = 0.01 each pair is on a branch: min(a, b) is small
    assert max(min(pe.value(m.a[i]), pe.value(m.b[i])) for i in m.I) < 0.11
    # the comp rows are active with positive multipliers (CasADi sign convention)
    comp_rows = [nlp.index.constraints.index(m.comp[i]) for i in m.I]
    assert np.all(results[-1].warm.lam_g[comp_rows] > 0)


def test_casadi_status_mapping_and_callback() -> None:
    m = complementarity_model()
    m.eps.set_value(1e-4)
    backend = get_backend("casadi")
    backend.prepare(m)
    res = backend.solve(m, SolveOptions(max_iter=2))
    assert res.status == "max_iter" and not res.success and res.iterations == 2
    seen: list[tuple[int, float, float]] = []
    res = backend.solve(m, SolveOptions(iteration_callback=lambda *a: seen.append(a)))
    assert res.status == "solved" and len(seen) == res.iterations + 1
    assert seen[-1][1] == pytest.approx(res.objective, rel=1e-9)
    m.a[0].set_value(5.0)
    res = backend.solve(m, SolveOptions(iteration_callback=lambda i, f, inf: i >= 1))
    assert res.status == "error" and res.raw_status == "User_Requested_Stop"
    assert map_ipopt_status("Maximum_WallTime_Exceeded") == "time_limit"
    assert map_ipopt_status("Restoration_Failed") == "error"
    assert set(map(map_ipopt_status, ["Solve_Succeeded", "Infeasible_Problem_Detected"])) \
        <= set(STATUSES)


def test_casadi_rebuilds_when_structure_changes() -> None:
    m = small_nlp()
    backend = get_backend("casadi")
    backend.prepare(m)
    assert backend.solve(m, SolveOptions()).success
    m.c.deactivate()  # now x, y are free of the product row
    m.u.fix(0.0)
    res = backend.solve(m, SolveOptions(tol=1e-9))
    assert res.success and "rebuilt" in res.message
    assert backend.nlp.index.ng == 1 and backend.nlp.index.nx == 2
    assert pe.value(m.x) == pytest.approx(0.5, abs=1e-6)  # closest point of x + y = 1 to (2, 2)


# ---------------------------------------------------------------------------------------
# NL-file backends


def _agree(m_factory, name: str) -> None:
    results = {}
    for backend_name in ("casadi", name):
        m = m_factory()
        backend = get_backend(backend_name)
        backend.prepare(m)
        res = backend.solve(m, SolveOptions(tol=1e-9))
        assert res.status == "solved", (backend_name, res.message)
        assert res.iterations is not None and res.iterations > 0
        results[backend_name] = res
    a, b = results["casadi"], results[name]
    np.testing.assert_allclose(a.warm.x, b.warm.x, atol=1e-6)
    assert a.objective == pytest.approx(b.objective, rel=1e-6)  # both stop at tol 1e-9
    # multipliers agree once converted to one sign convention
    np.testing.assert_allclose(a.warm.lam_g, b.warm.lam_g, atol=1e-5)
    np.testing.assert_allclose(a.warm.lam_x, b.warm.lam_x, atol=1e-5)


def test_casadi_and_pounce_agree() -> None:
    # must fail, not skip, when pounce is missing: the bootstrap installs it
    assert "pounce" in available_backends()
    _agree(small_nlp, "pounce")
    _agree(lambda: _at_eps(complementarity_model(), 0.01), "pounce")


def _at_eps(m: pe.ConcreteModel, eps: float) -> pe.ConcreteModel:
    m.eps.set_value(eps)
    return m


def test_pounce_warm_start_and_status() -> None:
    m = complementarity_model()
    backend = get_backend("pounce")
    backend.prepare(m)
    m.eps.set_value(0.1)
    cold = backend.solve(m, SolveOptions(tol=1e-8))
    assert cold.status == "solved" and complementarity_residual(m) < 1e-6
    m.eps.set_value(0.01)
    opts = SolveOptions(tol=1e-8, warm_start_multipliers=True,
                        extra={"warm_start_bound_push": 1e-9, "warm_start_mult_bound_push": 1e-9,
                               "mu_init": 1e-4})
    warm = backend.solve(m, opts, cold.warm)
    assert warm.status == "solved" and complementarity_residual(m) < 1e-6
    m.eps.set_value(1e-4)
    res = backend.solve(m, SolveOptions(max_iter=1), warm.warm)
    assert res.status == "max_iter" and res.iterations == 1


@pytest.mark.skipif(not ipopt_executable_available(), reason="no ipopt executable on PATH")
def test_casadi_and_ipopt_executable_agree() -> None:
    _agree(small_nlp, "ipopt")


@pytest.mark.parametrize("name", ["casadi", "pounce"])
def test_timing_statistics_split_the_solver_time(name: str) -> None:
    m = small_nlp()
    backend = get_backend(name)
    backend.prepare(m)
    plain = backend.solve(m, SolveOptions(tol=1e-9))
    assert plain.linear_algebra_time is None and not plain.timing
    timed = backend.solve(small_nlp(), SolveOptions(tol=1e-9, timing_statistics=True))
    assert timed.status == "solved" and timed.iterations == plain.iterations
    assert timed.linear_algebra_time is not None and timed.solver_time is not None
    assert 0.0 < timed.linear_algebra_time <= timed.solver_time + 1e-3
    assert timed.eval_time is not None and timed.eval_time <= timed.solver_time + 1e-3


def test_parse_solver_log() -> None:
    text = ("Number of Iterations....: 17\n...\nEXIT: Solved To Acceptable Level.\n"
            "Timing Statistics:\n\nOverallAlgorithm....................:      2.500 "
            "(sys:      0.010 wall:      2.600)\n PDSystemSolverTotal.................:      "
            "1.900 (sys:      0.000 wall:      2.000)\n")
    log = parse_solver_log(text)
    assert (log.iterations, log.raw_status) == (17, "Solved_To_Acceptable_Level")
    assert log.linear_algebra_time == 2.0 and log.timing["OverallAlgorithm"] == 2.6
    assert parse_solver_log("EXIT: Maximum Number of Iterations Exceeded.").raw_status \
        == "Maximum_Iterations_Exceeded"


# ---------------------------------------------------------------------------------------
# registry and problem size


def test_unknown_backend_names_available_ones() -> None:
    with pytest.raises(InvalidRequest) as info:
        get_backend("nope")
    assert info.value.field == "backend"
    assert "unknown backend 'nope'" in str(info.value)
    assert "casadi" in str(info.value) and "pounce" in str(info.value)
    assert get_backend("auto").name == ("ipopt" if ipopt_executable_available() else "casadi")
    assert {"auto", "casadi", "pounce"} <= set(available_backends())


def test_problem_size_matches_hand_count() -> None:
    m = pe.ConcreteModel()
    m.a = pe.Var(bounds=(0, None))        # only lower
    m.b = pe.Var(bounds=(0, 1))           # lower and upper
    m.c = pe.Var(bounds=(None, 2))        # only upper
    m.d = pe.Var()                        # free
    m.e = pe.Var(bounds=(1, 1))           # lb == ub: Ipopt removes it
    m.f = pe.Var(bounds=(0, 4))
    m.f.fix(2)                            # fixed: removed
    m.g = pe.Var(bounds=(0, 1))           # referenced nowhere: not in the NLP
    m.p = pe.Param(mutable=True, initialize=0.5)
    m.eq1 = pe.Constraint(expr=m.a + m.b == 1)
    m.eq2 = pe.Constraint(expr=m.c * m.d == m.f)
    m.lo = pe.Constraint(expr=m.a * m.d >= m.p)                       # only lower
    m.rng = pe.Constraint(expr=pe.inequality(0, m.b + m.e, m.p + 1))  # both
    m.up1 = pe.Constraint(expr=m.c ** 2 <= m.p)                       # only upper
    m.up2 = pe.Constraint(expr=m.a <= m.d)                            # only upper (a - d <= 0)
    m.const = pe.Constraint(expr=m.f <= 3)                            # no free var: dropped
    m.off = pe.Constraint(expr=m.g >= 0)
    m.off.deactivate()
    m.obj = pe.Objective(expr=m.a + m.b ** 2 + m.e)
    assert problem_size(m) == {
        "variables": 4, "variables_only_lower": 1, "variables_lower_and_upper": 1,
        "variables_only_upper": 1, "equality_constraints": 2, "inequality_constraints": 4,
        "inequality_only_lower": 1, "inequality_lower_and_upper": 1,
        "inequality_only_upper": 2,
    }


_TALLY = {
    "variables": "Total number of variables",
    "variables_only_lower": "variables with only lower bounds",
    "variables_lower_and_upper": "variables with lower and upper bounds",
    "variables_only_upper": "variables with only upper bounds",
    "equality_constraints": "Total number of equality constraints",
    "inequality_constraints": "Total number of inequality constraints",
    "inequality_only_lower": "inequality constraints with only lower bounds",
    "inequality_lower_and_upper": "inequality constraints with lower and upper bounds",
    "inequality_only_upper": "inequality constraints with only upper bounds",
}


def test_problem_size_matches_the_solver_printout(tmp_path) -> None:
    """POUNCE prints Ipopt's tally for the NL file Pyomo wrote: ours must be identical."""
    import pyomo_pounce  # noqa: F401  (registers the solver)

    m = expression_zoo()
    m.x[1].setlb(0.5)
    m.x[1].setub(0.5)  # lb == ub: removed by the solver
    m.x[2].setub(None)
    m.x[3].setlb(None)
    m.x[3].setub(None)
    log = tmp_path / "pounce.log"
    pe.SolverFactory("pounce").solve(m, options={"max_iter": 0, "print_level": 5},
                                     logfile=str(log), load_solutions=False)
    text = log.read_text()
    printed = {}
    for key, label in _TALLY.items():
        line = next(ln for ln in text.splitlines() if ln.strip().startswith(label))
        printed[key] = int(line.rsplit(":", 1)[1])
    assert problem_size(m) == printed
