"""Convert a Pyomo model into CasADi by templates: one SX Function per constraint *shape*,
mapped over every row of that shape, with hand-assembled sparse derivatives.

Why: the flat converter (:mod:`pyomo_converter`) builds one SX graph with every node of
every row, and ``nlpsol`` then differentiates that whole graph twice; for the biped at
N = 100 that is about 85 s before Ipopt starts. But almost every row is one of a few dozen
shapes (the EOM at each collocation point, the collocation equations, each complementarity
family), repeated over the nodes with other variables.

What is templated
    The rows of one Constraint component that share Pyomo sub-expressions form a *group*
    (the ``nq`` EOM rows of one collocation point share the generated code's common
    sub-expressions; the feet of one point share the forward kinematics). The walk that
    builds the ModelIndex (:mod:`shapes`) gives each group a structural key: node types and
    arities, unary function names, strictness of relations, every numeric constant and
    immutable Param value, the pattern of repeated leaves and of shared sub-expressions.
    Groups with equal keys are the same function of their leaves (unfixed and fixed
    variables, mutable Params, in walk order), so one representative is converted to an SX
    Function ``g_t(z)`` and its Jacobian and upper-triangular Hessian-of-``lam' g_t``
    blocks (structural nonzeros) are formed symbolically on its few leaves. All instances
    are evaluated by ``Function.map`` on gathered inputs (a template so small that the
    map's per-instance overhead would dominate is unrolled instead, ``Function.expand``),
    and the blocks are scattered into the NLP's sparse Jacobian and Hessian (a leaf that
    is a parameter in one instance, e.g. a fixed boundary variable, drops its entries).
What falls back to the flat converter
    The objective, every group whose key no other group shares (scalar and boundary
    constraints, a task's one-off rows, a row built by a branch of its rule), and any shape
    whose template disagrees numerically with Pyomo's own evaluation of its bodies
    (checked on one instance per shape, at arbitrary values of its free variables).
    These rows go through :class:`~pyomo_converter._ToCasadi` into one small SX Function.
    A model with no repeated shape is converted flat, exactly as before.

The result is an MX NLP with the same ``x``/``p``/``g`` layout as the flat conversion
(ModelIndex order; fixed variables and mutable Params in ``p``), plus ready
``nlp_grad_f`` / ``nlp_jac_g`` / ``nlp_hess_l`` Functions for ``nlpsol``.
"""

from __future__ import annotations

import logging
import re
from dataclasses import dataclass, field
from itertools import repeat
from typing import Any

import casadi as ca
import numpy as np
import pyomo.environ as pe

from traj_gen.optimize.backends.base import ModelIndex
from traj_gen.optimize.backends.pyomo_converter import CasadiNLP, _ToCasadi, convert
from traj_gen.optimize.backends.shapes import RowGroup, leaves_of, walk_rows

log = logging.getLogger(__name__)

MIN_INSTANCES = 2  # a shape seen once is converted flat: a map of one buys nothing
_CHECK_TOL = 1e-9  # template vs Pyomo, relative and absolute
# A mapped call costs about 0.1 us per instance besides the template's own work; a
# template this small (collocation, continuity, bounds-like rows) is cheaper unrolled into
# one SX Function, which CasADi does in C++ (Function.expand) without any differentiation.
_UNROLL_INSTRUCTIONS = 64


class _LeafConverter(_ToCasadi):
    """The flat converter, with every leaf taken from a given map of symbols."""

    def __init__(self, leaf_sym: dict[int, Any]) -> None:
        super().__init__({})
        self.leaf_sym = leaf_sym

    def _leaf(self, obj: Any) -> Any:
        sym = self.leaf_sym.get(id(obj))
        if sym is not None:
            return sym
        if obj.is_variable_type() or (obj.is_parameter_type() and not obj.is_constant()):
            raise ValueError(f"{obj.name} is not a leaf of this conversion")
        return float(pe.value(obj))


def _nonzeros(expr: Any) -> Any:
    """The structural nonzeros of a sparse SX matrix as a dense column."""
    nz = expr.nonzeros()
    return ca.vertcat(*nz) if nz else ca.SX(0, 1)


@dataclass
class _Shape:
    """One template: the rows of ``groups[0]`` as Functions of its leaves, and where the
    nonzeros of its Jacobian (row in group, leaf) and triangular Hessian (leaf, leaf) sit."""

    groups: list[RowGroup]
    fg: Any
    fj: Any
    fh: Any
    jac_rc: tuple[np.ndarray, np.ndarray]
    hess_rc: tuple[np.ndarray, np.ndarray]


def _template(name: str, group: RowGroup, constraints: list) -> _Shape:
    z = ca.SX.sym("z", len(group.leaves))
    conv = _LeafConverter({id(v): s for v, s in zip(group.leaves, ca.vertsplit(z),
                                                     strict=True)})
    out = ca.vertcat(*[conv.convert(constraints[r].body) for r in group.rows])
    lam = ca.SX.sym("lam", out.numel())
    jac = ca.jacobian(out, z)
    hess = ca.triu(ca.hessian(ca.dot(lam, out), z)[0])
    return _Shape(
        groups=[group],
        fg=ca.Function(f"{name}_g", [z], [out]),
        # g and its Jacobian in one Function: the Jacobian's sweep reuses g's values
        fj=ca.Function(f"{name}_jac", [z], [out, _nonzeros(jac)]),
        fh=ca.Function(f"{name}_hess", [z, lam], [_nonzeros(hess)]),
        jac_rc=tuple(np.asarray(a, dtype=np.int64) for a in jac.sparsity().get_triplet()),
        hess_rc=tuple(np.asarray(a, dtype=np.int64) for a in hess.sparsity().get_triplet()),
    )


def _agrees_with_pyomo(shape: _Shape, constraints: list) -> bool:
    """The template against Pyomo's own evaluation on one of its instances (the keys
    already guarantee equal shapes: this guards the conversion itself). The free variables
    are set to arbitrary values in (0.2, 0.9) for the comparison and restored after, so
    the check does not depend on the model having been seeded."""
    # The last instance, not the representative the template was made from: that checks
    # the key's claim too. One is enough (Pyomo's evaluation of an EOM row is slow).
    grp = shape.groups[-1]
    free = [v for v in grp.leaves if v.is_variable_type() and not v.fixed]
    saved = [v.value for v in free]
    rng = np.random.default_rng(len(free))
    try:
        for v, val in zip(free, rng.uniform(0.2, 0.9, len(free)), strict=True):
            v.set_value(float(val), skip_validation=True)
        return _instance_agrees(shape, grp, constraints)
    finally:
        for v, val in zip(free, saved, strict=True):
            v.set_value(val, skip_validation=True)


def _instance_agrees(shape: _Shape, grp: RowGroup, constraints: list) -> bool:
    vals = [pe.value(v, exception=False) for v in grp.leaves]
    if any(v is None for v in vals):
        return True  # a Param or fixed variable without a value: nothing to compare at
    try:
        expect = np.array([float(pe.value(constraints[r].body)) for r in grp.rows])
    except (ValueError, ZeroDivisionError, OverflowError):  # outside a function's domain
        return True
    got = np.asarray(shape.fg(np.array(vals, dtype=float))).ravel()
    return bool(np.allclose(got, expect, rtol=_CHECK_TOL, atol=_CHECK_TOL, equal_nan=True))


class _Registry:
    """Positions of leaves in ``vertcat(x, p)``; p grows by first appearance."""

    def __init__(self, index: ModelIndex) -> None:
        self.nx = index.nx
        self._x = {id(v): i for i, v in enumerate(index.variables)}
        self._known: dict[int, int] = {}
        self.param_objs: list = []

    def positions(self, leaves: list) -> list[int]:
        out = list(map(self._known.get, map(id, leaves), repeat(-1)))
        if -1 in out:
            out = [k if k >= 0 else self._place(v) for k, v in zip(out, leaves, strict=True)]
        return out

    def _place(self, leaf: Any) -> int:
        i = self._x.get(id(leaf))
        if i is None or leaf.fixed:  # a Param, or a variable fixed since the index was built
            i = self.nx + len(self.param_objs)
            self.param_objs.append(leaf)
        self._known[id(leaf)] = i
        return i


def _csc(nrow: int, ncol: int, keys: np.ndarray) -> Any:
    """The Sparsity of the sorted, unique column-major keys ``col * nrow + row``."""
    cols, rows = np.divmod(keys, nrow)
    colind = np.searchsorted(cols, np.arange(ncol + 1))
    return ca.Sparsity(nrow, ncol, colind.tolist(), rows.tolist())


@dataclass
class _Pieces:
    """The mapped outputs and where each of their entries belongs in g, J and H."""

    g: list = field(default_factory=list)
    g_rows: list = field(default_factory=list)
    g_jac: list = field(default_factory=list)  # the same rows, from the Jacobian's pass
    jac: list = field(default_factory=list)
    jac_rc: list = field(default_factory=list)  # (rows, cols) per piece, cols in zcat
    hess: list = field(default_factory=list)
    hess_ab: list = field(default_factory=list)  # (a, b) per piece, in zcat


def _mapped(fn: Any, n: int) -> Any:
    """``fn`` over ``n`` instances: a Map, or unrolled for a small ``fn``."""
    mapped = fn.map(n)
    return mapped.expand() if fn.n_instructions() <= _UNROLL_INSTRUCTIONS else mapped


def _map_shape(shape: _Shape, positions: list[list[int]], zcat: Any, lam_g: Any,
               out: _Pieces) -> None:
    n = len(shape.groups)
    idx = np.array(positions, dtype=np.int64).T  # (leaves, instances)
    rows = np.array([g.rows for g in shape.groups], dtype=np.int64).T
    z = ca.reshape(zcat[idx.ravel(order="F").tolist()], idx.shape[0], n)
    lam = ca.reshape(lam_g[rows.ravel(order="F").tolist()], rows.shape[0], n)
    out.g.append(ca.vec(_mapped(shape.fg, n)(z)))
    out.g_rows.append(rows.ravel(order="F"))
    jr, jc = shape.jac_rc
    g_jac, jac = _mapped(shape.fj, n)(z)
    out.g_jac.append(ca.vec(g_jac))
    out.jac.append(ca.vec(jac))
    out.jac_rc.append((rows[jr, :].ravel(order="F"), idx[jc, :].ravel(order="F")))
    hr, hc = shape.hess_rc
    if len(hr):  # linear rows have no Hessian block: no call at all
        out.hess.append(ca.vec(_mapped(shape.fh, n)(z, lam)))
        out.hess_ab.append((idx[hr, :].ravel(order="F"), idx[hc, :].ravel(order="F")))


def _flat_part(index: ModelIndex, reg: _Registry, rows: list[int], sense: float,
               out: _Pieces, x: Any, p: Any, lam_f: Any, lam_g: Any) -> tuple[Any, Any]:
    """The objective and the fallback rows through the flat converter, as SX Functions of
    the whole (x, p) called on the MX symbols; returns (f, grad_f)."""
    xs = ca.SX.sym("x", index.nx)
    ps = ca.SX.sym("p", len(reg.param_objs))
    leaf_sym = {id(v): s for v, s in zip(index.variables, ca.vertsplit(xs), strict=True)}
    leaf_sym.update({id(o): s for o, s in zip(reg.param_objs, ca.vertsplit(ps), strict=True)})
    conv = _LeafConverter(leaf_sym)
    f = sense * conv.convert(index.objective.expr)
    g = ca.vertcat(*[conv.convert(index.constraints[r].body) for r in rows]) if rows \
        else ca.SX(0, 1)
    sigma, lam = ca.SX.sym("sigma"), ca.SX.sym("lam", g.numel())
    jac = ca.jacobian(g, xs)
    hess = ca.triu(ca.hessian(sigma * f + ca.dot(lam, g), xs)[0])
    grad = ca.Function("flat_grad_f", [xs, ps], [f, ca.densify(ca.gradient(f, xs))])
    f_mx, grad_mx = grad(x, p)
    rows_arr = np.asarray(rows, dtype=np.int64)
    out.g.append(ca.Function("flat_g", [xs, ps], [g])(x, p))
    out.g_rows.append(rows_arr)
    jr, jc = (np.asarray(a, dtype=np.int64) for a in jac.sparsity().get_triplet())
    g_jac, jac_nz = ca.Function("flat_jac", [xs, ps], [g, _nonzeros(jac)])(x, p)
    out.g_jac.append(g_jac)
    out.jac.append(jac_nz)
    out.jac_rc.append((rows_arr[jr], jc))
    hr, hc = (np.asarray(a, dtype=np.int64) for a in hess.sparsity().get_triplet())
    fh = ca.Function("flat_hess", [xs, ps, sigma, lam], [_nonzeros(hess)])
    out.hess.append(fh(x, p, lam_f, lam_g[rows]) if rows else fh(x, p, lam_f, ca.MX(0, 1)))
    out.hess_ab.append((hr, hc))
    return f_mx, grad_mx


def _assemble_jac(ng: int, nx: int, pieces: _Pieces) -> Any:
    rows = np.concatenate([r for r, _ in pieces.jac_rc])
    cols = np.concatenate([c for _, c in pieces.jac_rc])
    keep = np.flatnonzero(cols < nx)  # a parameter leaf has no column
    keys = cols[keep] * ng + rows[keep]
    order = np.argsort(keys, kind="stable")
    vals = ca.vertcat(*pieces.jac)[keep[order].tolist()]
    return ca.MX(_csc(ng, nx, keys[order]), vals)


def _assemble_hess(nx: int, pieces: _Pieces) -> Any:
    a = np.concatenate([r for r, _ in pieces.hess_ab])
    b = np.concatenate([c for _, c in pieces.hess_ab])
    keep = np.flatnonzero((a < nx) & (b < nx))
    lo, hi = np.minimum(a[keep], b[keep]), np.maximum(a[keep], b[keep])
    keys, slot = np.unique(hi * nx + lo, return_inverse=True)
    # Several rows touch the same pair of variables: their blocks add up.
    scatter = ca.DM(ca.Sparsity.triplet(len(keys), len(a), slot.tolist(), keep.tolist()), 1.0)
    vals = ca.mtimes(scatter, ca.vertcat(*pieces.hess))
    return ca.MX(_csc(nx, nx, keys), vals)


def _shapes_and_fallback(groups: list[RowGroup], constraints: list,
                         min_instances: int) -> tuple[list[_Shape], list[RowGroup]]:
    buckets: dict[tuple, list[RowGroup]] = {}
    fallback: list[RowGroup] = []
    for grp in groups:
        if grp.key is None:
            fallback.append(grp)
        else:
            buckets.setdefault(grp.key, []).append(grp)
    shapes: list[_Shape] = []
    for k, same in enumerate(buckets.values()):
        if len(same) < min_instances:
            fallback.extend(same)
            continue
        comp = constraints[same[0].rows[0]].parent_component().local_name
        shape = _template(f"t{k}_" + (re.sub(r"[^0-9A-Za-z]+", "_", comp).strip("_") or "c"),
                          same[0], constraints)
        shape.groups = same
        if not _agrees_with_pyomo(shape, constraints):
            log.warning("template of %s disagrees with Pyomo: %d rows converted flat",
                        comp, sum(len(g.rows) for g in same))
            fallback.extend(same)
            continue
        shapes.append(shape)
    return shapes, fallback


def convert_templated(model: pe.ConcreteModel, index: ModelIndex | None = None,
                      min_instances: int = MIN_INSTANCES) -> CasadiNLP:
    """Convert ``model`` by templates (module docstring); a model without a shape repeated
    ``min_instances`` times is converted flat (:func:`pyomo_converter.convert`)."""
    index = index or ModelIndex.build(model)
    cons = index.constraints
    groups = index.row_groups if index.row_groups is not None else walk_rows(cons).groups
    shapes, fallback = _shapes_and_fallback(groups, cons, min_instances)
    if not shapes:
        return convert(model, index)
    # p is ordered by first appearance: templated leaves, fallback rows, then the objective.
    reg = _Registry(index)
    positions = [[reg.positions(g.leaves) for g in shape.groups] for shape in shapes]
    for grp in fallback:
        reg.positions(grp.leaves)
    reg.positions(leaves_of(index.objective.expr))
    x = ca.MX.sym("x", index.nx)
    p = ca.MX.sym("p", len(reg.param_objs))
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", index.ng)
    zcat = ca.vertcat(x, p)
    pieces = _Pieces()
    for shape, pos in zip(shapes, positions, strict=True):
        _map_shape(shape, pos, zcat, lam_g, pieces)
    fb_rows = sorted(r for g in fallback for r in g.rows)
    sense = -1.0 if index.objective.sense == pe.maximize else 1.0
    f, grad = _flat_part(index, reg, fb_rows, sense, pieces, x, p, lam_f, lam_g)

    position = np.empty(index.ng, dtype=np.int64)
    position[np.concatenate(pieces.g_rows)] = np.arange(index.ng)
    g = ca.vertcat(*pieces.g)[position.tolist()]
    g_jac = ca.vertcat(*pieces.g_jac)[position.tolist()]
    jac = _assemble_jac(index.ng, index.nx, pieces)
    hess = _assemble_hess(index.nx, pieces)
    derivatives = {
        "grad_f": ca.Function("nlp_grad_f", [x, p], [f, grad], ["x", "p"], ["f", "grad_f_x"]),
        "jac_g": ca.Function("nlp_jac_g", [x, p], [g_jac, jac], ["x", "p"], ["g", "jac_g_x"]),
        "hess_lag": ca.Function("nlp_hess_l", [x, p, lam_f, lam_g], [hess],
                                ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"]),
    }
    templated = index.ng - len(fb_rows)
    summary = (f"{len(shapes)} templates cover {templated} of {index.ng} rows; "
               f"{len(fb_rows)} rows and the objective converted flat")
    log.debug("templated conversion: %s", summary)
    return CasadiNLP(x=x, p=p, f=f, g=g, index=index, param_objs=reg.param_objs,
                     sense=sense, derivatives=derivatives, summary=summary)
