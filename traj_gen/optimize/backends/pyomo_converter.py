"""Convert the active part of a Pyomo model into a CasADi SX NLP.

Layout (see :class:`~traj_gen.optimize.backends.base.ModelIndex`):

* ``x`` holds the unfixed variables the active objective and constraints reference.
* ``p`` holds every mutable Param *and every fixed variable* that appears in an objective
  or constraint body. Their values are read from Pyomo at each solve, so changing eps, a
  weight or a fixed variable's value needs no rebuild; fixing/unfixing a variable does.
* ``g`` has one row per constraint and is the Pyomo ``body`` itself. Its bounds are
  *not* part of the graph: Pyomo keeps ``a*b <= m.eps`` as body ``a*b``, upper ``m.eps``,
  and the backend evaluates ``lower``/``upper`` numerically at every solve. That is the
  simplest exact handling of parameter-dependent bounds: the NLP structure stays fixed,
  each row keeps a single pair of bounds, equalities stay equalities (Ipopt counts and
  treats them as such), and the row ordering matches the NL-file backends one to one.
* ``f`` is the objective, negated for ``maximize`` (CasADi always minimises).

Shared sub-expressions are converted once. Memo keys are object ids, and the memo holds a
reference to every node it keys, so no id can be recycled while the memo lives
(Pyomo builds some constraint bodies on access, and their temporaries die right away).
"""

from __future__ import annotations

import operator
from dataclasses import dataclass, field
from functools import reduce
from typing import Any

import casadi as ca
import numpy as np
import pyomo.environ as pe
from pyomo.common.numeric_types import native_numeric_types
from pyomo.core import expr as pex
from pyomo.core.expr.visitor import StreamBasedExpressionVisitor

from traj_gen.optimize.backends.base import ModelIndex

_UNARY: dict[str, Any] = {
    "sin": ca.sin, "cos": ca.cos, "tan": ca.tan, "asin": ca.asin, "acos": ca.acos,
    "atan": ca.atan, "sinh": ca.sinh, "cosh": ca.cosh, "tanh": ca.tanh, "asinh": ca.asinh,
    "acosh": ca.acosh, "atanh": ca.atanh, "exp": ca.exp, "log": ca.log, "log10": ca.log10,
    "sqrt": ca.sqrt, "ceil": ca.ceil, "floor": ca.floor, "abs": ca.fabs,
}


def _sum(node: Any, args: list) -> Any:
    return reduce(operator.add, args) if args else 0.0


def _unary(node: Any, args: list) -> Any:
    name = node.getname()
    try:
        return _UNARY[name](args[0])
    except KeyError:
        raise NotImplementedError(f"unary function {name!r} has no CasADi conversion") from None


def _ranged(node: Any, args: list) -> Any:
    lo, mid, hi = args
    first = lo < mid if node._strict[0] else lo <= mid
    second = mid < hi if node._strict[1] else mid <= hi
    return ca.logic_and(first, second)


# Most specific classes first: dispatch walks each node class's MRO to the first match.
_HANDLERS: list[tuple[type, Any]] = [
    (pex.AbsExpression, lambda n, a: ca.fabs(a[0])),
    (pex.UnaryFunctionExpression, _unary),
    (pex.SumExpressionBase, _sum),
    (pex.DivisionExpression, lambda n, a: a[0] / a[1]),
    (pex.ProductExpression, lambda n, a: a[0] * a[1]),
    (pex.PowExpression, lambda n, a: a[0] ** a[1]),
    (pex.NegationExpression, lambda n, a: -a[0]),
    (pex.Expr_ifExpression, lambda n, a: ca.if_else(a[0], a[1], a[2])),
    (pex.MaxExpression, lambda n, a: reduce(ca.fmax, a)),
    (pex.MinExpression, lambda n, a: reduce(ca.fmin, a)),
    (pex.InequalityExpression, lambda n, a: a[0] < a[1] if n.strict else a[0] <= a[1]),
    (pex.EqualityExpression, lambda n, a: a[0] == a[1]),
    (pex.RangedExpression, _ranged),
]


def _handler_for(cls: type) -> Any:
    for base in cls.__mro__:
        for known, fn in _HANDLERS:
            if base is known:
                return fn
    raise NotImplementedError(f"Pyomo expression type {cls.__name__} has no CasADi conversion")


class _ToCasadi(StreamBasedExpressionVisitor):
    """Pyomo expression -> CasADi SX, with a memo shared across all expressions of a model."""

    def __init__(self, var_sym: dict[int, Any]) -> None:
        super().__init__()
        self.var_sym = var_sym
        self.param_objs: list = []          # mutable ParamData / fixed VarData, in p order
        self.param_syms: list = []
        self._param_sym: dict[int, Any] = {}
        self._memo: dict[int, tuple[Any, Any]] = {}  # id -> (node kept alive, SX)
        self._dispatch: dict[type, Any] = {}

    # -- leaves ---------------------------------------------------------------------------
    def _leaf(self, obj: Any) -> Any:
        if obj.is_variable_type():
            if obj.fixed:
                return self._param(obj)
            try:
                return self.var_sym[id(obj)]
            except KeyError:
                raise ValueError(f"variable {obj.name} is not in the model index") from None
        if obj.is_parameter_type() and not obj.is_constant():
            return self._param(obj)
        return float(pe.value(obj))  # immutable Param, NumericConstant, ...

    def _param(self, obj: Any) -> Any:
        sym = self._param_sym.get(id(obj))
        if sym is None:
            sym = ca.SX.sym(obj.name)
            self._param_sym[id(obj)] = sym
            self.param_objs.append(obj)
            self.param_syms.append(sym)
        return sym

    def _shortcut(self, node: Any) -> tuple[bool, Any]:
        """(descend?, value): leaves and already-converted nodes are not descended into."""
        if type(node) in native_numeric_types:
            return False, float(node)
        if not node.is_expression_type():
            return False, self._leaf(node)
        hit = self._memo.get(id(node))
        if hit is not None:
            return False, hit[1]
        return True, None

    # -- visitor callbacks ----------------------------------------------------------------
    def initializeWalker(self, expr: Any) -> tuple[bool, Any]:
        descend, val = self._shortcut(expr)
        return descend, val

    def beforeChild(self, node: Any, child: Any, child_idx: int) -> tuple[bool, Any]:
        return self._shortcut(child)

    def exitNode(self, node: Any, data: list) -> Any:
        if node.is_named_expression_type():
            result = data[0]
        else:
            fn = self._dispatch.get(type(node))
            if fn is None:
                fn = self._dispatch[type(node)] = _handler_for(type(node))
            result = fn(node, data)
        self._memo[id(node)] = (node, result)
        return result

    def convert(self, expr: Any) -> Any:
        return self.walk_expression(expr)


@dataclass
class CasadiNLP:
    """The converted NLP. ``param_objs[i]`` is the Pyomo object whose value feeds ``p[i]``."""

    x: Any
    p: Any
    f: Any
    g: Any
    index: ModelIndex
    param_objs: list
    sense: float  # +1 minimise, -1 maximise (f = sense * objective)
    # Ready nlpsol derivative Functions (grad_f, jac_g, hess_lag), when the converter made
    # them (templated_converter); empty: nlpsol differentiates f and g itself.
    derivatives: dict[str, Any] = field(default_factory=dict)
    summary: str = ""

    def param_values(self) -> np.ndarray:
        """Current values of the mutable Params / fixed variables, in p order."""
        return np.array([float(pe.value(o)) for o in self.param_objs])

    def as_dict(self) -> dict[str, Any]:
        return {"x": self.x, "p": self.p, "f": self.f, "g": self.g}


def convert(model: pe.ConcreteModel, index: ModelIndex | None = None) -> CasadiNLP:
    """Convert the active objective and constraints of ``model`` into a :class:`CasadiNLP`."""
    index = index or ModelIndex.build(model)
    x = ca.SX.sym("x", index.nx)
    x_elems = ca.vertsplit(x) if index.nx else []
    visitor = _ToCasadi({id(v): s for v, s in zip(index.variables, x_elems, strict=True)})
    obj = index.objective
    sense = -1.0 if obj.sense == pe.maximize else 1.0
    f = sense * visitor.convert(obj.expr)
    g_rows = [visitor.convert(c.body) for c in index.constraints]
    g = ca.vertcat(*g_rows) if g_rows else ca.SX(0, 1)
    p = ca.vertcat(*visitor.param_syms) if visitor.param_syms else ca.SX(0, 1)
    return CasadiNLP(x=x, p=p, f=ca.SX(f), g=ca.SX(g), index=index,
                     param_objs=visitor.param_objs, sense=sense)
