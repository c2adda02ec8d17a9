"""The templated Pyomo -> CasADi conversion against the flat one and against Pyomo itself:
the same f, g, Jacobian and Hessian of the Lagrangian, the same ModelIndex, and rows of an
odd shape falling back to the flat converter.

Run with OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 (the bundled BLAS threads spin otherwise).
"""

from __future__ import annotations

import re

import casadi as ca
import numpy as np
import pyomo.environ as pe
import pytest
from pyomo.core.expr.visitor import identify_variables

from traj_gen.optimize.backends import SolveOptions
from traj_gen.optimize.backends import templated_converter as tc
from traj_gen.optimize.backends.base import ModelIndex
from traj_gen.optimize.backends.casadi_backend import CasadiBackend
from traj_gen.optimize.backends.pyomo_converter import CasadiNLP, convert
from traj_gen.planning.built_problems import build_problem
from traj_gen.request import PlanRequest
from traj_gen.tasks import validate_request

# ---------------------------------------------------------------------------------------
# helpers


def _reference_index(model: pe.ConcreteModel) -> tuple[list, list, list]:
    """ModelIndex as it was built before the shape walk: identify_variables per body."""
    seen: dict[int, object] = {}
    obj = next(iter(model.component_data_objects(pe.Objective, active=True)))
    for v in identify_variables(obj.expr, include_fixed=False):
        seen.setdefault(id(v), v)
    cons, constant = [], []
    for c in model.component_data_objects(pe.Constraint, active=True, descend_into=True):
        found = False
        for v in identify_variables(c.body, include_fixed=False):
            found = True
            seen.setdefault(id(v), v)
        (cons if found else constant).append(c)
    return list(seen.values()), cons, constant


def _same_objects(a: list, b: list) -> bool:
    return len(a) == len(b) and all(x is y for x, y in zip(a, b, strict=True))


def _flat_derivatives(nlp: CasadiNLP) -> tuple[ca.Function, ca.Function]:
    lam_f, lam_g = ca.SX.sym("lam_f"), ca.SX.sym("lam_g", nlp.index.ng)
    jac = ca.Function("ref_jac", [nlp.x, nlp.p], [nlp.g, ca.jacobian(nlp.g, nlp.x)])
    lag = lam_f * nlp.f + ca.dot(lam_g, nlp.g)
    hess = ca.Function("ref_hess", [nlp.x, nlp.p, lam_f, lam_g],
                       [ca.triu(ca.hessian(lag, nlp.x)[0])])
    return jac, hess


def _assert_same_nlp(model: pe.ConcreteModel, points: int = 2, seed: int = 0) -> CasadiNLP:
    """Templated vs flat (and vs Pyomo for g) at random points near the current one."""
    index = ModelIndex.build(model)
    flat = convert(model, index)
    tmpl = tc.convert_templated(model, index)
    assert set(tmpl.derivatives) == {"grad_f", "jac_g", "hess_lag"}, "not templated"
    assert _same_objects(flat.param_objs, tmpl.param_objs) or \
        {id(o) for o in flat.param_objs} == {id(o) for o in tmpl.param_objs}
    jac_flat, hess_flat = _flat_derivatives(flat)
    fg_flat = ca.Function("fg", [flat.x, flat.p], [flat.f, flat.g])
    fg_tmpl = ca.Function("fg", [tmpl.x, tmpl.p], [tmpl.f, tmpl.g])
    rng = np.random.default_rng(seed)
    x0 = index.primal()
    for _ in range(points):
        x = x0 + 0.05 * rng.standard_normal(index.nx)
        pf, pt = flat.param_values(), tmpl.param_values()
        f_a, g_a = (np.asarray(v).ravel() for v in fg_flat(x, pf))
        f_b, g_b = (np.asarray(v).ravel() for v in fg_tmpl(x, pt))
        np.testing.assert_allclose(f_b, f_a, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(g_b, g_a, rtol=1e-12, atol=1e-12)
        index.set_primal(x)  # and against Pyomo's own evaluation of the bodies
        np.testing.assert_allclose(g_b, [pe.value(c.body) for c in index.constraints],
                                   rtol=1e-10, atol=1e-10)
        g_j, jac_b = tmpl.derivatives["jac_g"](x, pt)
        np.testing.assert_allclose(np.asarray(g_j).ravel(), g_a, rtol=1e-12, atol=1e-12)
        jac_a = jac_flat(x, pf)[1]
        assert abs(jac_b - jac_a).full().max() < 1e-10
        lam, sigma = rng.standard_normal(index.ng), rng.uniform(0.1, 2.0)
        hess_a = hess_flat(x, pf, sigma, lam)
        hess_b = tmpl.derivatives["hess_lag"](x, pt, sigma, lam)
        assert hess_b.sparsity().is_triu()
        assert abs(hess_b - hess_a).full().max() < 1e-9 * max(1.0, abs(hess_a).full().max())
        f_g, grad_b = tmpl.derivatives["grad_f"](x, pt)
        grad_a = ca.Function("gf", [flat.x, flat.p], [ca.gradient(flat.f, flat.x)])(x, pf)
        np.testing.assert_allclose(np.asarray(grad_b).ravel(), np.asarray(grad_a).ravel(),
                                   rtol=1e-12, atol=1e-12)
        assert float(f_g) == pytest.approx(float(f_a[0]), rel=1e-12, abs=1e-12)
    index.set_primal(x0)
    return tmpl


def _fallback_rows(nlp: CasadiNLP) -> int:
    return int(re.search(r"(\d+) rows and the objective converted flat", nlp.summary)[1])


def _problem(robot: str, nodes: int):
    if robot == "biped":
        req = PlanRequest(robot="biped", task="steady-state", nodes=nodes, target_speed=1.0,
                          extras={"horizon": 0.5, "swing_height": 0.05}, backend="casadi")
    else:
        req = PlanRequest(robot="monopod", task="monopod-hop", nodes=nodes, target_speed=1.0,
                          backend="casadi")
    problem, _, _ = build_problem(validate_request(req))
    return problem


# ---------------------------------------------------------------------------------------
# the robots' problems


@pytest.mark.parametrize(("robot", "nodes"), [("monopod", 6), ("biped", 4)])
def test_templated_matches_flat_on_the_robot_problems(robot: str, nodes: int) -> None:
    problem = _problem(robot, nodes)
    m = problem.m
    # the tasks fix variables (initial rates / positions) and add their own constraints
    fixed = [v for v in m.component_data_objects(pe.Var) if v.fixed]
    assert fixed and len(list(m.task.component_data_objects(pe.Constraint))) > 0
    tmpl = _assert_same_nlp(m)
    assert {id(v) for v in fixed} & {id(o) for o in tmpl.param_objs}
    # almost every row is templated: only the one-off rows go flat
    assert _fallback_rows(tmpl) < 0.05 * tmpl.index.ng
    # the EOM rows are templated (it is the expensive shape)
    shapes, _ = tc._shapes_and_fallback(tmpl.index.row_groups, tmpl.index.constraints, 2)
    dynamics = {id(c) for c in m.dynamics.values()}
    templated = {id(tmpl.index.constraints[r]) for s in shapes for g in s.groups
                 for r in g.rows}
    assert dynamics <= templated


@pytest.mark.parametrize(("robot", "nodes"), [("monopod", 6), ("biped", 4)])
def test_shape_walk_keeps_the_model_index_order(robot: str, nodes: int) -> None:
    m = _problem(robot, nodes).m
    variables, cons, constant = _reference_index(m)
    index = ModelIndex.build(m)
    assert _same_objects(index.variables, variables)
    assert _same_objects(index.constraints, cons)
    assert _same_objects(index.constant_constraints, constant)
    assert sorted(r for g in index.row_groups for r in g.rows) == list(range(index.ng))


def test_templated_solve_takes_the_same_path_as_flat() -> None:
    """One stage of the monopod: the same iterations and point (up to round-off)."""
    results = {}
    for templated in (True, False):
        problem = _problem("monopod", 6)
        backend = CasadiBackend(templated=templated)
        backend.prepare(problem.m)
        seen: list = []
        # 12 iterations: an unconverged solve amplifies round-off (summation order) from
        # iteration to iteration; by 40 iterations the two drifted apart by 1e-4 (relative
        # 7.6e-6 in inf_pr at iteration 29) with the hip limit as printed
        opts = SolveOptions(max_iter=12, trace_iterations=True,
                            iteration_callback=lambda *a, seen=seen: seen.append(a))
        res = backend.solve(problem.m, opts)
        assert len(seen) >= res.iterations + 1
        results[templated] = res, len(seen)
    (a, calls_a), (b, calls_b) = results[True], results[False]
    assert a.iterations == b.iterations and a.raw_status == b.raw_status
    # the hook and the trace work through the templated NLP as through the flat one
    assert calls_a == calls_b and len(a.trace["time"]) == len(b.trace["time"])
    np.testing.assert_allclose(a.trace["inf_pr"], b.trace["inf_pr"], rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(a.warm.x, b.warm.x, rtol=1e-4, atol=1e-6)  # seen: 4e-6 rel


# ---------------------------------------------------------------------------------------
# shapes that differ inside a component


def odd_rows_model(n: int = 8) -> pe.ConcreteModel:
    """A component whose rule branches at one index, a constant that differs at another, a
    fixed variable at the boundary, rows sharing a sub-expression, a mutable Param in a
    body and a row that is constant (all its variables fixed)."""
    m = pe.ConcreteModel()
    m.I = pe.RangeSet(0, n - 1)
    m.x = pe.Var(m.I, initialize=lambda _, i: 0.3 + 0.1 * i)
    m.y = pe.Var(m.I, bounds=(0.1, 5), initialize=1.0)
    m.z = pe.Var(initialize=0.5)
    m.x[0].fix(0.25)  # a boundary value: a parameter in that instance only
    m.k = pe.Param(mutable=True, initialize=2.0)

    def rule(m, i):
        if i == 3:  # the branch: another shape
            return m.x[i] ** 3 + pe.cos(m.y[i]) == 1.0
        coef = 2.0 if i == 5 else 1.5  # another constant: another shape
        return coef * pe.sin(m.x[i]) * m.y[i] + m.k * m.x[i] ** 2 / m.y[i] == 1.0

    m.c = pe.Constraint(m.I, rule=rule)
    # rows of one index share the sub-expression s[i]: two rows per group
    s = {i: pe.exp(0.1 * m.x[i]) * m.y[i] for i in m.I}
    m.J = pe.RangeSet(0, 1)
    m.pair = pe.Constraint(m.I, m.J, rule=lambda m, i, j: s[i] * (1 + j) + m.z * j <= 4.0)
    m.const = pe.Constraint(expr=m.x[0] ** 2 <= 1.0)  # only a fixed variable: not in g
    m.obj = pe.Objective(expr=sum((m.x[i] - 0.5) ** 2 + m.y[i] ** 2 for i in m.I) + m.z ** 2)
    return m


def test_odd_rows_fall_back_and_everything_still_agrees() -> None:
    m = odd_rows_model()
    tmpl = _assert_same_nlp(m)
    index = tmpl.index
    assert index.constant_constraints == [m.const]
    shapes, fallback = tc._shapes_and_fallback(index.row_groups, index.constraints, 2)
    flat_rows = {id(index.constraints[r]) for g in fallback for r in g.rows}
    assert flat_rows == {id(m.c[3]), id(m.c[5])}  # the branch and the other constant
    pair_groups = [g for s in shapes for g in s.groups
                   if index.constraints[g.rows[0]].parent_component() is m.pair]
    assert len(pair_groups) == len(m.I) and all(len(g.rows) == 2 for g in pair_groups)
    assert _fallback_rows(tmpl) == 2
    # m.c[0]'s fixed x[0] and the mutable k are parameters
    assert {"x[0]", "k"} <= {o.name for o in tmpl.param_objs}


def test_template_disagreeing_with_pyomo_falls_back(monkeypatch) -> None:
    """The numerical check catches a wrong template; its rows are then converted flat."""
    m = odd_rows_model()
    index = ModelIndex.build(m)
    shapes, _ = tc._shapes_and_fallback(index.row_groups, index.constraints, 2)
    shape = shapes[0]
    assert tc._agrees_with_pyomo(shape, index.constraints)
    z = ca.SX.sym("z", len(shape.groups[0].leaves))
    shape.fg = ca.Function("wrong", [z], [shape.fg(z) + 1e-6])
    assert not tc._agrees_with_pyomo(shape, index.constraints)

    real_template = tc._template

    def broken_template(name, group, constraints):
        made = real_template(name, group, constraints)
        if constraints[group.rows[0]].parent_component() is m.pair:
            zz = ca.SX.sym("z", len(group.leaves))
            made.fg = ca.Function("wrong", [zz], [made.fg(zz) * 2.0])
        return made

    monkeypatch.setattr(tc, "_template", broken_template)
    tmpl = tc.convert_templated(m, index)
    assert _fallback_rows(tmpl) == 2 + len(m.pair)
    g = ca.Function("g", [tmpl.x, tmpl.p], [tmpl.g])(index.primal(), tmpl.param_values())
    np.testing.assert_allclose(np.asarray(g).ravel(), [pe.value(c.body) for c in
                                                       index.constraints], rtol=1e-12)


def test_model_without_repeated_shapes_is_converted_flat() -> None:
    m = pe.ConcreteModel()
    m.x = pe.Var(initialize=1.0)
    m.y = pe.Var(initialize=2.0)
    m.c = pe.Constraint(expr=m.x * m.y <= 3)
    m.d = pe.Constraint(expr=m.x + pe.sin(m.y) == 1)
    m.obj = pe.Objective(expr=m.x ** 2 + m.y ** 2)
    nlp = tc.convert_templated(m)
    assert nlp.derivatives == {} and isinstance(nlp.g, ca.SX)
