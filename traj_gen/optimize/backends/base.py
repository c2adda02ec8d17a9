"""The backend contract: options in, a result out, the same for every solver.

The epsilon ladder only ever sees the types in this module. Everything a backend needs to
know about the Pyomo model's layout lives in :class:`ModelIndex`, which is computed the
same way for every backend, so a :class:`WarmStart` produced by one backend has the same
ordering as one produced by another.

Multiplier sign convention (CasADi's, used by every backend here): the Lagrangian is
``f + lam_g' g + lam_x' x``, so a multiplier is positive when its upper bound is active
and negative when its lower bound is active. The NL-file backends convert Pyomo's
``dual`` / ``ipopt_zL_out`` / ``ipopt_zU_out`` suffixes into this convention.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal, Protocol, runtime_checkable

import numpy as np
import pyomo.environ as pe
from pyomo.common.numeric_types import native_numeric_types
from pyomo.core.expr.visitor import identify_variables

from traj_gen.optimize.backends.shapes import RowGroup, walk_rows

Status = Literal["solved", "acceptable", "max_iter", "time_limit", "infeasible", "error"]
STATUSES: tuple[str, ...] = ("solved", "acceptable", "max_iter", "time_limit", "infeasible",
                             "error")
SUCCESS_STATUSES = frozenset({"solved", "acceptable"})

# Ipopt's return statuses (CasADi spells them like this in stats()['return_status']).
_IPOPT_STATUS: dict[str, str] = {
    "Solve_Succeeded": "solved",
    "Solved_To_Acceptable_Level": "acceptable",
    "Feasible_Point_Found": "acceptable",
    "Maximum_Iterations_Exceeded": "max_iter",
    "Maximum_CpuTime_Exceeded": "time_limit",
    "Maximum_WallTime_Exceeded": "time_limit",
    "Infeasible_Problem_Detected": "infeasible",
    # Everything else (Restoration_Failed, Search_Direction_Becomes_Too_Small,
    # Diverging_Iterates, Error_In_Step_Computation, Invalid_Number_Detected,
    # Not_Enough_Degrees_Of_Freedom, User_Requested_Stop, ...) is "error": Ipopt has not
    # proven local infeasibility, it simply could not continue. The raw string is kept in
    # SolveResult.raw_status so the ladder can tell them apart if it wants to.
}


def map_ipopt_status(raw: str) -> str:
    """Map an Ipopt return status string to one of :data:`STATUSES`."""
    return _IPOPT_STATUS.get(raw, "error")


# What an iteration trace holds (SolveResult.trace): the wall time of each iteration (s),
# the CPU time the solving thread spent on it (s: the machine's load does not inflate it, so
# the ladder's pace guard judges this one), the barrier parameter, the Hessian
# regularization delta_w Ipopt had to add (0 when the inertia was right at once), the primal
# and dual step sizes, the infeasibilities and the number of KKT factorizations (each
# inertia correction costs one more).
TRACE_KEYS = ("time", "cpu_time", "mu", "regularization", "alpha_pr", "alpha_du", "inf_pr",
              "inf_du", "factorizations", "pivtol")

IterationCallback = Callable[[int, float, float], "bool | None"]


@dataclass
class SolveOptions:
    """Ipopt-style options for one solve. ``None`` means "the solver's own default".

    ``extra`` is passed verbatim to the solver (raw Ipopt option names), after and over
    the named fields. ``warm_start_multipliers`` asks the backend to pass the multipliers
    of the WarmStart and set ``warm_start_init_point yes``; for useful warm starts also set
    e.g. ``extra={"warm_start_bound_push": 1e-9, "warm_start_mult_bound_push": 1e-9,
    "mu_init": 1e-4}`` (what works is problem-dependent: on the monopod these cut the
    pyramid's minimum-time stages from 800-1300 iterations to 10-30 and made two of the cone's
    stages 3-7x slower).
    ``iteration_callback(iter, obj, inf_pr)`` is called once per Ipopt iteration by the
    CasADi backend only (the NL-file backends run a separate process); returning True stops
    the solve (status "error", raw_status "User_Requested_Stop").
    """

    tol: float = 1e-6
    max_iter: int = 3000
    max_wall_time: float | None = None
    acceptable_tol: float | None = None
    acceptable_iter: int | None = None
    mu_strategy: str | None = None
    mu_init: float | None = None
    print_level: int = 0
    extra: dict[str, Any] = field(default_factory=dict)
    warm_start_multipliers: bool = False
    iteration_callback: IterationCallback | None = None
    # Ask the solver for its timing statistics, so the result can tell linear algebra apart
    # (SolveResult.linear_algebra_time). Off by default: the timers cost a few per cent.
    timing_statistics: bool = False
    # Record every iteration (SolveResult.trace): wall time, mu, regularization, step
    # sizes and the KKT factorizations it took. Backends that cannot leave the trace empty.
    trace_iterations: bool = False

    def ipopt_options(self, warm_multipliers: bool) -> dict[str, Any]:
        """The raw Ipopt option dict these settings stand for."""
        opts: dict[str, Any] = {"tol": float(self.tol), "max_iter": int(self.max_iter),
                                "print_level": int(self.print_level)}
        named = {"max_wall_time": self.max_wall_time, "acceptable_tol": self.acceptable_tol,
                 "acceptable_iter": self.acceptable_iter, "mu_strategy": self.mu_strategy,
                 "mu_init": self.mu_init}
        opts.update({k: v for k, v in named.items() if v is not None})
        if warm_multipliers:
            opts["warm_start_init_point"] = "yes"
        opts.update(self.extra)
        return opts


@dataclass
class WarmStart:
    """A primal-dual point in :class:`ModelIndex` order, CasADi sign convention.

    ``x`` may be None to mean "the values currently in the Pyomo variables"; ``lam_x`` and
    ``lam_g`` may be None when no multipliers are known.
    """

    x: np.ndarray | None
    lam_x: np.ndarray | None = None
    lam_g: np.ndarray | None = None

    @property
    def has_multipliers(self) -> bool:
        return self.lam_x is not None and self.lam_g is not None


@dataclass
class SolveResult:
    """What one solve produced. ``constraint_violation`` and ``bound_violation`` are the
    max absolute violations at the returned point, evaluated by us through Pyomo (not the
    solver's own inf_pr). ``eval_time`` is wall time in function/derivative evaluations
    (None if the backend cannot tell); ``eval_breakdown`` splits it per function;
    ``solver_time`` is the solver's own total and ``linear_algebra_time`` its KKT solves."""

    status: str
    success: bool
    iterations: int | None
    wall_time: float
    objective: float | None
    constraint_violation: float
    bound_violation: float
    message: str
    warm: WarmStart
    raw_status: str = ""
    backend: str = ""
    eval_time: float | None = None
    solver_time: float | None = None
    eval_breakdown: dict[str, float] = field(default_factory=dict)
    linear_algebra_time: float | None = None  # only with SolveOptions.timing_statistics
    timing: dict[str, float] = field(default_factory=dict)  # Ipopt's timing statistics, s
    # Per iteration (SolveOptions.trace_iterations), equal-length lists keyed by TRACE_KEYS.
    trace: dict[str, list[float]] = field(default_factory=dict)


@runtime_checkable
class Backend(Protocol):
    """What the epsilon ladder calls. ``prepare`` once per ladder, ``solve`` per stage."""

    name: str

    def prepare(self, model: pe.ConcreteModel, index: ModelIndex | None = None) -> None: ...

    def solve(self, model: pe.ConcreteModel, options: SolveOptions,
              warm: WarmStart | None = None) -> SolveResult: ...


# ----------------------------------------------------------------------------------------
# The model layout shared by every backend.


def active_objective(model: pe.ConcreteModel) -> Any:
    """The single active objective (ObjectiveData); raises ValueError otherwise."""
    objs = list(model.component_data_objects(pe.Objective, active=True, descend_into=True))
    if len(objs) != 1:
        raise ValueError(f"model must have exactly one active objective, found {len(objs)}")
    return objs[0]


def structure_signature(model: pe.ConcreteModel) -> tuple:
    """A cheap fingerprint of what prepare() depends on: which constraints and objective are
    active and which variables are fixed. Holding the component objects (not their ids)
    keeps them alive, so a recycled id can never produce a false match (Pyomo builds
    temporary constraint bodies on access, and a recycled id would silently give a wrong
    expression)."""
    cons = tuple(model.component_data_objects(pe.Constraint, active=True, descend_into=True))
    objs = tuple(model.component_data_objects(pe.Objective, active=True, descend_into=True))
    fixed = tuple(v for v in model.component_data_objects(pe.Var, descend_into=True)
                  if v.fixed)
    return cons, objs, fixed


def _same_signature(a: tuple, b: tuple) -> bool:
    return all(len(x) == len(y) and all(p is q for p, q in zip(x, y, strict=True))
               for x, y in zip(a, b, strict=True))


@dataclass
class ModelIndex:
    """Ordering of the NLP as Ipopt would see it through Pyomo's NL writer: the variables
    are the unfixed ones referenced by the active objective or constraints (order of first
    appearance, objective first), the constraints are the active ones whose body contains
    at least one unfixed variable (constant constraints are dropped, as the NL writer does,
    but still count in the violation we report).

    ``row_groups`` (from the one walk over the bodies that finds the variables, see
    :mod:`shapes`) tells a converter which rows share a shape; positions are in
    ``constraints``. Like the cached bounds, it assumes no body is replaced afterwards."""

    variables: list
    constraints: list
    constant_constraints: list
    objective: Any
    signature: tuple
    row_groups: list[RowGroup] | None = field(default=None, repr=False)

    @classmethod
    def build(cls, model: pe.ConcreteModel) -> ModelIndex:
        obj = active_objective(model)
        seen: dict[int, Any] = {}
        for v in identify_variables(obj.expr, include_fixed=False):
            seen.setdefault(id(v), v)
        active = list(model.component_data_objects(pe.Constraint, active=True,
                                                   descend_into=True))
        # One pre-order walk (memoised within a group) meets the variables in the order
        # identify_variables would, row after row: a group's leaves are in that order.
        walk = walk_rows(active)
        for grp in walk.groups:
            for v in grp.leaves:
                if v.is_variable_type() and not v.fixed:
                    seen.setdefault(id(v), v)
        position: dict[int, int] = {}
        cons, constant = [], []
        for i, (c, free) in enumerate(zip(active, walk.has_free_var, strict=True)):
            if free is None:  # its own part had no free variable: look at the whole body
                free = any(True for _ in identify_variables(c.body, include_fixed=False))
            if free:
                position[i] = len(cons)
                cons.append(c)
            else:
                constant.append(c)
        index = cls(list(seen.values()), cons, constant, obj, structure_signature(model),
                    _index_groups(walk.groups, position))
        index._cache_bounds()
        return index

    def _cache_bounds(self) -> None:
        # Reading ``lower``/``upper`` makes Pyomo build expressions (0.2 s for 12k rows), so
        # constant bounds are read once here and only Param-dependent ones at every solve.
        self._lo, self._hi = _con_bounds(self.constraints)
        self._dynamic: list[tuple[int, Any, Any]] = []
        for i, c in enumerate(self.constraints):
            lower, upper = c.lower, c.upper
            if not (_is_const(lower) and _is_const(upper)):
                self._dynamic.append((i, lower, upper))

    def matches(self, model: pe.ConcreteModel) -> bool:
        """True if the model's structure is still what this index was built from."""
        return _same_signature(self.signature, structure_signature(model))

    @property
    def nx(self) -> int:
        return len(self.variables)

    @property
    def ng(self) -> int:
        return len(self.constraints)

    def primal(self) -> np.ndarray:
        """Current variable values (None -> 0, as Ipopt would start)."""
        return np.array([0.0 if v.value is None else float(v.value) for v in self.variables])

    def set_primal(self, x: np.ndarray) -> None:
        for v, val in zip(self.variables, x, strict=True):
            v.set_value(float(val), skip_validation=True)

    def var_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Variable bounds now (they may depend on mutable Params); None -> +-inf."""
        lb = np.array([-math.inf if v.lb is None else float(v.lb) for v in self.variables])
        ub = np.array([math.inf if v.ub is None else float(v.ub) for v in self.variables])
        return lb, ub

    def con_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Constraint bounds on the Pyomo body, evaluated now (they may contain Params).

        Bounds that were constant when the index was built are cached: replacing a
        constraint's expression (``set_value``) needs a new index (``prepare()``)."""
        if not hasattr(self, "_lo"):
            self._cache_bounds()
        lo, hi = self._lo.copy(), self._hi.copy()
        for i, lower, upper in self._dynamic:
            lo[i] = -math.inf if lower is None else float(pe.value(lower))
            hi[i] = math.inf if upper is None else float(pe.value(upper))
        return lo, hi


def _index_groups(groups: list[RowGroup], position: dict[int, int]) -> list[RowGroup]:
    """The groups in ``constraints`` positions; a group that lost a constant row keeps its
    other rows but no key (it matches no other group)."""
    out = []
    for grp in groups:
        rows = [position[r] for r in grp.rows if r in position]
        if rows:
            key = grp.key if len(rows) == len(grp.rows) else None
            out.append(RowGroup(rows, grp.leaves, key))
    return out


def _is_const(bound: Any) -> bool:
    return bound is None or type(bound) in native_numeric_types or bound.is_constant()


def _con_bounds(cons: list) -> tuple[np.ndarray, np.ndarray]:
    lo = np.empty(len(cons))
    hi = np.empty(len(cons))
    for i, c in enumerate(cons):
        lower, upper = c.lower, c.upper
        lo[i] = -math.inf if lower is None else float(pe.value(lower))
        hi[i] = math.inf if upper is None else float(pe.value(upper))
    return lo, hi


def violations(index: ModelIndex) -> tuple[float, float]:
    """(max constraint violation, max variable bound violation) at the current Pyomo
    values, evaluated by Pyomo itself so it is independent of any backend's converter."""
    cons = index.constraints + index.constant_constraints
    lo, hi = _con_bounds(cons)
    body = np.array([_value_or_nan(c.body) for c in cons])
    g_viol = _max_violation(body, lo, hi)
    lb, ub = index.var_bounds()
    return g_viol, _max_violation(index.primal(), lb, ub)


def violations_from_values(index: ModelIndex, g: np.ndarray, lbg: np.ndarray,
                           ubg: np.ndarray, x: np.ndarray, lbx: np.ndarray,
                           ubx: np.ndarray) -> tuple[float, float]:
    """As :func:`violations`, from already evaluated constraint rows ``g`` (index order);
    only the constant constraints are evaluated through Pyomo. Used where re-walking every
    Pyomo expression would cost more than the stage itself (0.8 s at 13k rows)."""
    g_viol = _max_violation(np.asarray(g, dtype=float), lbg, ubg)
    if index.constant_constraints:
        lo, hi = _con_bounds(index.constant_constraints)
        body = np.array([_value_or_nan(c.body) for c in index.constant_constraints])
        g_viol = max(g_viol, _max_violation(body, lo, hi))
    return g_viol, _max_violation(np.asarray(x, dtype=float), lbx, ubx)


def _value_or_nan(expr: Any) -> float:
    try:
        val = pe.value(expr, exception=False)
    except (ValueError, ZeroDivisionError, OverflowError):  # e.g. log of a negative number
        return math.nan
    return math.nan if val is None else float(val)


def _max_violation(val: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> float:
    if val.size == 0:
        return 0.0
    if np.isnan(val).any():
        return math.inf
    return float(max(np.max(lo - val, initial=0.0), np.max(val - hi, initial=0.0), 0.0))


class Stopwatch:
    """Wall-clock timer as a context manager."""

    def __enter__(self) -> Stopwatch:
        self.start = time.perf_counter()
        self.elapsed = 0.0
        return self

    def __exit__(self, *exc: object) -> None:
        self.elapsed = time.perf_counter() - self.start


def finish_result(index: ModelIndex, raw_status: str, notes: list[str],
                  violation: tuple[float, float], warm: WarmStart, *, backend: str,
                  wall_time: float, iterations: int | None, **timings: Any) -> SolveResult:
    """The SolveResult of a finished solve, built the same way by every backend: the status
    from Ipopt's raw one, success only with a finite violation, and the objective evaluated
    through Pyomo at the returned point (None where it cannot be, e.g. a log of a negative).
    ``timings`` are SolveResult's timing fields (eval_time, solver_time, ...)."""
    status = map_ipopt_status(raw_status)
    g_viol, b_viol = violation
    objective = _value_or_nan(index.objective.expr)
    return SolveResult(
        status=status, success=status in SUCCESS_STATUSES and math.isfinite(g_viol),
        iterations=iterations, wall_time=wall_time,
        objective=objective if math.isfinite(objective) else None,
        constraint_violation=g_viol, bound_violation=b_viol,
        message="; ".join([raw_status, *notes]), warm=warm, raw_status=raw_status,
        backend=backend, **timings)
