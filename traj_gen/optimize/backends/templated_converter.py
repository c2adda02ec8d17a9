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
    sub-expressions; the feet of one point share the forward kinematics). One walk over the
    bodies gives each group a structural key: node types and arities, unary function
    names, strictness of relations, every numeric constant and immutable Param value, the
    pattern of repeated leaves and of shared sub-expressions. Groups with equal keys are the
    same function of their leaves (unfixed and fixed variables, mutable Params, in walk
    order), so one representative is converted to an SX Function ``g_t(z)`` and its dense
    Jacobian and triangular Hessian-of-``lam' g_t`` blocks are formed symbolically on its
    few leaves. All instances are evaluated by ``Function.map`` on gathered inputs, and the
    blocks are scattered into the NLP's sparse Jacobian and Hessian (a leaf that is a
    parameter in one instance, e.g. a fixed boundary variable, just drops its entries).
What falls back to the flat converter
    The objective, every group whose key no other group shares (scalar and boundary
    constraints, a task's one-off rows, a row built by a branch of its rule), and any shape
    whose template disagrees numerically with Pyomo's own evaluation of its bodies at the
    current point (checked on a few instances per shape in :func:`convert_templated`).
    These rows go through :class:`~pyomo_converter._ToCasadi` into one small SX Function.
    A model with no repeated shape is converted flat, exactly as before.

The result is an MX NLP with the same ``x``/``p``/``g`` layout as the flat conversion
(ModelIndex order; fixed variables and mutable Params in ``p``), plus ready
``nlp_grad_f`` / ``nlp_jac_g`` / ``nlp_hess_l`` Functions for ``nlpsol``.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np
import pyomo.environ as pe
from pyomo.common.numeric_types import native_numeric_types
from pyomo.core import expr as pex

from traj_gen.optimize.backends.base import ModelIndex
from traj_gen.optimize.backends.pyomo_converter import CasadiNLP, _ToCasadi, convert

log = logging.getLogger(__name__)

MIN_INSTANCES = 2  # a shape seen once is converted flat: a map of one buys nothing
_CHECKED_INSTANCES = 3  # per shape, compared with Pyomo's own evaluation in prepare
_CHECK_TOL = 1e-9

# Placeholders in a key's token stream; the leaf / shared-node numbers go to side lists.
_LEAF = "L"
_REF = "R"


def _extra_token(node: Any) -> Any:
    """What a node carries besides its type and arguments (None if nothing)."""
    if isinstance(node, pex.UnaryFunctionExpression):
        return node.getname()
    if isinstance(node, pex.RangedExpression):
        return tuple(node._strict)
    if isinstance(node, pex.InequalityExpression):
        return node.strict
    return None


@dataclass
class _Group:
    """Consecutive rows of one component that share sub-expressions, and their leaves."""

    rows: list[int]
    leaves: list
    key: tuple = ()


@dataclass
class _OpenGroup:
    """A group while it is being walked. Node and leaf numbers count from the group start,
    so two groups of the same shape give equal keys."""

    component: Any
    rows: list[int] = field(default_factory=list)
    # per row: where its tokens, leaf refs, node refs, nodes and new leaves start
    row_marks: list[tuple[int, int, int, int, int]] = field(default_factory=list)
    tokens: list = field(default_factory=list)
    leaf_refs: list[int] = field(default_factory=list)
    node_refs: list[int] = field(default_factory=list)
    nodes: list = field(default_factory=list)  # keeps temporaries alive (trap 6)
    memo: dict[int, int] = field(default_factory=dict)
    leaves: list = field(default_factory=list)
    leaf_pos: dict[int, int] = field(default_factory=dict)

    def close(self) -> _Group:
        key = (len(self.rows), tuple(self.tokens), tuple(self.leaf_refs),
               tuple(self.node_refs))
        return _Group(self.rows, self.leaves, key)


class _Fingerprinter:
    """The one walk over all bodies: splits rows into groups and keys each group."""

    def __init__(self) -> None:
        self._extra: dict[type, bool] = {}

    def walk_row(self, grp: _OpenGroup, row: int, body: Any) -> bool:
        """Append ``body`` to ``grp``; True if it reused a node of an earlier row."""
        tokens, leaf_refs, node_refs = grp.tokens, grp.leaf_refs, grp.node_refs
        memo, nodes, leaves, leaf_pos = grp.memo, grp.nodes, grp.leaves, grp.leaf_pos
        first_node = len(nodes)
        grp.row_marks.append((len(tokens), len(leaf_refs), len(node_refs), first_node,
                              len(leaves)))
        grp.rows.append(row)
        shared = False
        stack = [body]
        while stack:
            node = stack.pop()
            cls = type(node)
            if cls in native_numeric_types:
                tokens.append(float(node))
            elif not node.is_expression_type():
                if node.is_variable_type() or (node.is_parameter_type()
                                               and not node.is_constant()):
                    k = leaf_pos.get(id(node))
                    if k is None:
                        k = leaf_pos[id(node)] = len(leaves)
                        leaves.append(node)
                    tokens.append(_LEAF)
                    leaf_refs.append(k)
                else:  # immutable Param, NumericConstant: its value is part of the shape
                    tokens.append(float(pe.value(node)))
            else:
                k = memo.get(id(node))
                if k is not None:
                    tokens.append(_REF)
                    node_refs.append(k)
                    shared = shared or k < first_node
                    continue
                memo[id(node)] = len(nodes)
                nodes.append(node)
                args = node.args
                tokens.append(cls)
                tokens.append(len(args))
                has_extra = self._extra.get(cls)
                if has_extra is None:
                    has_extra = self._extra[cls] = _extra_token(node) is not None
                if has_extra:
                    tokens.append(_extra_token(node))
                stack.extend(reversed(args))
        return shared

    @staticmethod
    def split_last(grp: _OpenGroup) -> _OpenGroup:
        """Move the last row of ``grp`` into a group of its own, renumbering its leaves and
        nodes from zero (it shared no node, so its tokens need no other change). ``grp``
        must be closed next: its memo still names the moved row's nodes."""
        t0, l0, r0, n0, v0 = grp.row_marks.pop()
        new = _OpenGroup(grp.component, rows=[grp.rows.pop()],
                         row_marks=[(0, 0, 0, 0, 0)], tokens=grp.tokens[t0:],
                         node_refs=[k - n0 for k in grp.node_refs[r0:]],
                         nodes=grp.nodes[n0:])
        renumber: dict[int, int] = {}
        for k in grp.leaf_refs[l0:]:
            j = renumber.get(k)
            if j is None:
                j = renumber[k] = len(new.leaves)
                new.leaves.append(grp.leaves[k])
            new.leaf_refs.append(j)
        new.leaf_pos = {id(v): j for j, v in enumerate(new.leaves)}
        new.memo = {id(nd): j for j, nd in enumerate(new.nodes)}
        # The old group is closed next: only what its key and leaves read is trimmed.
        del grp.tokens[t0:], grp.leaf_refs[l0:], grp.node_refs[r0:], grp.nodes[n0:]
        del grp.leaves[v0:]
        return new

    def groups(self, constraints: list) -> list[_Group]:
        """All rows of ``constraints`` (ModelIndex order) as groups, in row order."""
        out: list[_Group] = []
        grp: _OpenGroup | None = None
        for row, con in enumerate(constraints):
            comp = con.parent_component()
            if grp is None or grp.component is not comp:
                if grp is not None:
                    out.append(grp.close())
                grp = _OpenGroup(comp)
                self.walk_row(grp, row, con.body)
                continue
            if not self.walk_row(grp, row, con.body):
                new = self.split_last(grp)
                out.append(grp.close())
                grp = new
        if grp is not None:
            out.append(grp.close())
        return out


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

    groups: list[_Group]
    fg: Any
    fj: Any
    fh: Any
    jac_rc: tuple[np.ndarray, np.ndarray]
    hess_rc: tuple[np.ndarray, np.ndarray]


def _template(name: str, group: _Group, constraints: list) -> _Shape:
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
        fj=ca.Function(f"{name}_jac", [z], [_nonzeros(jac)]),
        fh=ca.Function(f"{name}_hess", [z, lam], [_nonzeros(hess)]),
        jac_rc=tuple(np.asarray(a, dtype=np.int64) for a in jac.sparsity().get_triplet()),
        hess_rc=tuple(np.asarray(a, dtype=np.int64) for a in hess.sparsity().get_triplet()),
    )


def _agrees_with_pyomo(shape: _Shape, constraints: list) -> bool:
    """The template against Pyomo's own evaluation, at the current point, on a few of its
    instances (the keys already guarantee equal shapes: this guards the conversion)."""
    groups = shape.groups
    for grp in {id(g): g for g in (groups[0], groups[len(groups) // 2], groups[-1])}.values():
        vals = [pe.value(v, exception=False) for v in grp.leaves]
        if any(v is None for v in vals):
            continue  # an uninitialised variable: nothing to compare at
        try:
            expect = np.array([float(pe.value(constraints[r].body)) for r in grp.rows])
        except (ValueError, ZeroDivisionError, OverflowError):
            continue
        got = np.asarray(shape.fg(np.array(vals, dtype=float))).ravel()
        if not np.allclose(got, expect, rtol=_CHECK_TOL, atol=_CHECK_TOL, equal_nan=True):
            return False
    return True


class _Registry:
    """Positions of leaves in ``vertcat(x, p)``; p grows by first appearance."""

    def __init__(self, index: ModelIndex) -> None:
        self.nx = index.nx
        self._x = {id(v): i for i, v in enumerate(index.variables)}
        self._p: dict[int, int] = {}
        self.param_objs: list = []

    def position(self, leaf: Any) -> int:
        i = self._x.get(id(leaf))
        if i is not None and not leaf.fixed:
            return i
        j = self._p.get(id(leaf))
        if j is None:
            j = self._p[id(leaf)] = len(self.param_objs)
            self.param_objs.append(leaf)
        return self.nx + j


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
    jac: list = field(default_factory=list)
    jac_rc: list = field(default_factory=list)  # (rows, cols) per piece, cols in zcat
    hess: list = field(default_factory=list)
    hess_ab: list = field(default_factory=list)  # (a, b) per piece, in zcat


def _map_shape(shape: _Shape, reg: _Registry, zcat: Any, lam_g: Any, out: _Pieces) -> None:
    n = len(shape.groups)
    idx = np.array([[reg.position(v) for v in g.leaves] for g in shape.groups],
                   dtype=np.int64).T  # (leaves, instances)
    rows = np.array([g.rows for g in shape.groups], dtype=np.int64).T
    z = ca.reshape(zcat[idx.ravel(order="F").tolist()], idx.shape[0], n)
    lam = ca.reshape(lam_g[rows.ravel(order="F").tolist()], rows.shape[0], n)
    out.g.append(ca.vec(shape.fg.map(n)(z)))
    out.g_rows.append(rows.ravel(order="F"))
    jr, jc = shape.jac_rc
    out.jac.append(ca.vec(shape.fj.map(n)(z)))
    out.jac_rc.append((rows[jr, :].ravel(order="F"), idx[jc, :].ravel(order="F")))
    hr, hc = shape.hess_rc
    out.hess.append(ca.vec(shape.fh.map(n)(z, lam)))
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
    out.jac.append(ca.Function("flat_jac", [xs, ps], [_nonzeros(jac)])(x, p))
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


def _shapes_and_fallback(groups: list[_Group], constraints: list,
                         min_instances: int) -> tuple[list[_Shape], list[_Group]]:
    buckets: dict[tuple, list[_Group]] = {}
    for grp in groups:
        buckets.setdefault(grp.key, []).append(grp)
    shapes: list[_Shape] = []
    fallback: list[_Group] = []
    for k, same in enumerate(buckets.values()):
        if len(same) < min_instances:
            fallback.extend(same)
            continue
        comp = constraints[same[0].rows[0]].parent_component().local_name
        shape = _template(f"t{k}_" + "".join(c if c.isalnum() else "_" for c in comp),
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
    shapes, fallback = _shapes_and_fallback(_Fingerprinter().groups(cons), cons,
                                            min_instances)
    if not shapes:
        return convert(model, index)
    # p is ordered by first appearance: templated leaves, fallback rows, then the objective.
    reg = _Registry(index)
    objective = _OpenGroup(None)
    _Fingerprinter().walk_row(objective, -1, index.objective.expr)
    for grp in [g for s in shapes for g in s.groups] + fallback + [objective.close()]:
        for v in grp.leaves:
            reg.position(v)
    x = ca.MX.sym("x", index.nx)
    p = ca.MX.sym("p", len(reg.param_objs))
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", index.ng)
    zcat = ca.vertcat(x, p)
    pieces = _Pieces()
    for shape in shapes:
        _map_shape(shape, reg, zcat, lam_g, pieces)
    fb_rows = sorted(r for g in fallback for r in g.rows)
    sense = -1.0 if index.objective.sense == pe.maximize else 1.0
    f, grad = _flat_part(index, reg, fb_rows, sense, pieces, x, p, lam_f, lam_g)

    position = np.empty(index.ng, dtype=np.int64)
    position[np.concatenate(pieces.g_rows)] = np.arange(index.ng)
    g = ca.vertcat(*pieces.g)[position.tolist()]
    jac = _assemble_jac(index.ng, index.nx, pieces)
    hess = _assemble_hess(index.nx, pieces)
    derivatives = {
        "grad_f": ca.Function("nlp_grad_f", [x, p], [f, grad], ["x", "p"], ["f", "grad_f_x"]),
        "jac_g": ca.Function("nlp_jac_g", [x, p], [g, jac], ["x", "p"], ["g", "jac_g_x"]),
        "hess_lag": ca.Function("nlp_hess_l", [x, p, lam_f, lam_g], [hess],
                                ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"]),
    }
    templated = index.ng - len(fb_rows)
    summary = (f"{len(shapes)} templates cover {templated} of {index.ng} rows; "
               f"{len(fb_rows)} rows and the objective converted flat")
    log.debug("templated conversion: %s", summary)
    return CasadiNLP(x=x, p=p, f=f, g=g, index=index, param_objs=reg.param_objs,
                     sense=sense, derivatives=derivatives, summary=summary)
