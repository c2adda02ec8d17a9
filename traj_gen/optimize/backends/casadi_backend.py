"""The embedded default backend: Pyomo -> CasADi SX -> Ipopt 3.14 (MUMPS) from the casadi wheel.

prepare() converts the model and builds one ``nlpsol``. The default conversion is by
templates (templated_converter: one SX Function per constraint shape, mapped over the
nodes, with its Jacobian and Hessian blocks built on the template's few leaves), which
hands nlpsol ready derivative Functions; ``CasadiBackend(templated=False)`` converts flat
(one SX graph; nlpsol then generates the exact Hessian of the whole graph symbolically,
which is what made the biped's prepare take minutes). CasADi fixes Ipopt options when
the solver object is constructed, so a stage with different options needs another solver
object; those reuse the derivative Functions of the first one (``grad_f``, ``jac_g``,
``hess_lag`` options), so they cost milliseconds, and they are cached per option set.
Each solve() only reads parameter values, bounds and the initial point from Pyomo.
"""

from __future__ import annotations

import logging
import math
import os
import tempfile
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np
import pyomo.environ as pe

from traj_gen.optimize.backends.base import (
    TRACE_KEYS,
    ModelIndex,
    SolveOptions,
    SolveResult,
    Stopwatch,
    WarmStart,
    finish_result,
    violations_from_values,
)
from traj_gen.optimize.backends.pyomo_converter import CasadiNLP, convert
from traj_gen.optimize.backends.solver_log import (
    factorizations_per_iteration,
    parse_solver_log,
    pivot_tolerance_per_iteration,
)
from traj_gen.optimize.backends.templated_converter import convert_templated

log = logging.getLogger(__name__)

_MAX_CACHED_SOLVERS = 8
_EVAL_FUNCS = ("nlp_f", "nlp_grad_f", "nlp_g", "nlp_jac_g", "nlp_hess_l", "nlp_grad")


class _IterationHook(ca.Callback):
    """Forwards Ipopt's per-iteration callback to a Python function (obj, inf_pr), and
    stamps the wall time and the thread's CPU time of every iteration (the iteration trace;
    Ipopt and MUMPS run in the calling thread).

    Installed only into solvers built for options that carry an ``iteration_callback`` or
    ask for a trace; the target function and the bounds it measures against are swapped in
    per solve."""

    def __init__(self, nx: int, ng: int, np_: int) -> None:
        ca.Callback.__init__(self)
        self._shapes = {"x": nx, "f": 1, "g": ng, "lam_x": nx, "lam_g": ng, "lam_p": np_}
        self.target: Any = None
        self.sense = 1.0
        self.lbg = np.zeros(ng)
        self.ubg = np.zeros(ng)
        self.count = 0
        self.stamps: list[float] = []
        self.cpu_stamps: list[float] = []
        self.construct("iteration_hook", {})

    def get_n_in(self) -> int:
        return ca.nlpsol_n_out()

    def get_n_out(self) -> int:
        return 1

    def get_name_in(self, i: int) -> str:
        return ca.nlpsol_out(i)

    def get_name_out(self, i: int) -> str:
        return "ret"

    def get_sparsity_in(self, i: int) -> Any:
        return ca.Sparsity.dense(self._shapes[ca.nlpsol_out(i)], 1)

    def eval(self, arg: list) -> list:
        self.stamps.append(time.perf_counter())
        self.cpu_stamps.append(time.thread_time())
        if self.target is None:
            return [0]
        g = np.asarray(arg[2]).ravel()
        inf_pr = float(max(np.max(self.lbg - g, initial=0.0), np.max(g - self.ubg, initial=0.0)))
        stop = self.target(self.count, self.sense * float(arg[1]), inf_pr)
        self.count += 1
        return [1 if stop else 0]


class CasadiBackend:
    """Backend "casadi": embedded Ipopt through CasADi, NLP built once per prepare()."""

    name = "casadi"

    def __init__(self, templated: bool = True) -> None:
        self.templated = templated
        self.nlp: CasadiNLP | None = None
        self.conversion_time = 0.0
        self.construction_time = 0.0
        self._derivs: dict[str, Any] = {}
        self._solvers: dict[tuple, Any] = {}
        self._hook: _IterationHook | None = None

    # ------------------------------------------------------------------------------------
    def prepare(self, model: pe.ConcreteModel, index: ModelIndex | None = None) -> None:
        """Convert the model and build the first solver (with its symbolic derivatives)."""
        index = index if index is not None else ModelIndex.build(model)
        with Stopwatch() as sw:
            self.nlp = convert_templated(model, index) if self.templated \
                else convert(model, index)
        self.conversion_time = sw.elapsed
        self._solvers.clear()
        self._derivs = dict(self.nlp.derivatives)
        self._hook = None
        with Stopwatch() as sw:
            first = self._solver(SolveOptions(), warm_multipliers=False, hook=False)
            self._derivs = {"grad_f": first.get_function("nlp_grad_f"),
                            "jac_g": first.get_function("nlp_jac_g"),
                            "hess_lag": first.get_function("nlp_hess_l")}
        self.construction_time = sw.elapsed
        log.debug("casadi prepare: nx=%d ng=%d np=%d, convert %.2fs, construct %.2fs",
                  self.nlp.index.nx, self.nlp.index.ng, self.nlp.p.numel(),
                  self.conversion_time, self.construction_time)

    def _solver(self, options: SolveOptions, warm_multipliers: bool, hook: bool) -> Any:
        ipopt = options.ipopt_options(warm_multipliers)
        ipopt.setdefault("sb", "yes")  # no banner
        key = (tuple(sorted((k, repr(v)) for k, v in ipopt.items())), hook)
        solver = self._solvers.get(key)
        if solver is None:
            assert self.nlp is not None
            opts: dict[str, Any] = {"ipopt": ipopt, "print_time": False, "record_time": True,
                                    "error_on_fail": False, **self._derivs}
            if hook:
                if self._hook is None:
                    idx = self.nlp.index
                    self._hook = _IterationHook(idx.nx, idx.ng, int(self.nlp.p.numel()))
                opts["iteration_callback"] = self._hook
            solver = ca.nlpsol("traj_gen_nlp", "ipopt", self.nlp.as_dict(), opts)
            # Options such as a per-stage max_wall_time differ every stage: bound the cache.
            while len(self._solvers) >= _MAX_CACHED_SOLVERS:
                self._solvers.pop(next(iter(self._solvers)))
            self._solvers[key] = solver
        return solver

    # ------------------------------------------------------------------------------------
    def solve(self, model: pe.ConcreteModel, options: SolveOptions,
              warm: WarmStart | None = None) -> SolveResult:
        """One stage: read p, bounds and x0 from Pyomo (or ``warm``), solve, write back."""
        notes: list[str] = []
        if self.nlp is None or not self.nlp.index.matches(model):
            if self.nlp is not None:
                notes.append("model structure changed since prepare(): rebuilt the NLP")
            self.prepare(model)
        nlp = self.nlp
        assert nlp is not None
        idx = nlp.index
        lbx, ubx = idx.var_bounds()
        lbg, ubg = idx.con_bounds()
        args: dict[str, Any] = {"p": nlp.param_values(), "lbx": lbx, "ubx": ubx,
                                "lbg": lbg, "ubg": ubg}
        args["x0"] = warm.x if warm is not None and warm.x is not None else idx.primal()
        use_mult = bool(options.warm_start_multipliers and warm is not None
                        and warm.has_multipliers)
        if use_mult and (len(warm.lam_x) != idx.nx or len(warm.lam_g) != idx.ng):
            notes.append("warm-start multipliers have the wrong size: ignored")
            use_mult = False
        if use_mult:
            args["lam_x0"], args["lam_g0"] = warm.lam_x, warm.lam_g

        hook = options.iteration_callback is not None or options.trace_iterations
        timing_file = None
        if options.timing_statistics or options.trace_iterations:
            # CasADi's Ipopt prints its timing statistics and the factorizations of each
            # iteration only to a journal file (level 6 for the latter: about 5 kB per
            # iteration, whatever the problem size). A file per solve means a solver object
            # per solve: milliseconds, the derivatives are shared.
            fd, timing_file = tempfile.mkstemp(prefix="traj_gen_ipopt_", suffix=".log")
            os.close(fd)
            journal: dict[str, Any] = {"output_file": timing_file,
                                       "file_print_level": 6 if options.trace_iterations else 3}
            if options.timing_statistics:
                journal["print_timing_statistics"] = "yes"
            options = replace(options, extra={**options.extra, **journal})
        solver = self._solver(options, use_mult, hook)
        if hook and self._hook is not None:
            self._hook.target, self._hook.sense = options.iteration_callback, nlp.sense
            self._hook.lbg, self._hook.ubg, self._hook.count = lbg, ubg, 0
            self._hook.stamps, self._hook.cpu_stamps = [], []

        with Stopwatch() as sw:
            # inside the stopwatch: the iteration times never add up to more than it
            start, cpu_start = time.perf_counter(), time.thread_time()
            try:
                sol = solver(**args)
                raw = str(solver.stats().get("return_status", "unknown"))
            except RuntimeError as exc:  # e.g. NaN at the initial point
                sol, raw = None, "Exception"
                notes.append(f"casadi raised: {exc}")
        stats = _safe_stats(solver)
        if self._hook is not None:
            self._hook.target = None
        timing = None
        factorizations: list[int] = []
        pivtol: list[float] = []
        if timing_file is not None:
            self._solvers = {k: v for k, v in self._solvers.items() if v is not solver}
            del solver  # closes the journal file
            text = Path(timing_file).read_text(errors="replace")
            timing = parse_solver_log(text) if options.timing_statistics else None
            factorizations = factorizations_per_iteration(text)
            pivtol = pivot_tolerance_per_iteration(text)
            Path(timing_file).unlink(missing_ok=True)
        stamper = self._hook
        trace = (_trace(stats, (stamper.stamps, stamper.cpu_stamps) if stamper is not None
                        else ([], []), (start, cpu_start), factorizations, pivtol)
                 if options.trace_iterations else {})

        if sol is not None:
            x = np.asarray(sol["x"]).ravel()
            g = np.asarray(sol["g"]).ravel()
            lam_x = np.asarray(sol["lam_x"]).ravel()
            lam_g = np.asarray(sol["lam_g"]).ravel()
        else:
            x = np.asarray(args["x0"], dtype=float)
            g = np.full(idx.ng, np.nan)
            lam_x = lam_g = None
        idx.set_primal(x)
        # Unscaled rows of our own graph at the returned x, against the bounds we passed:
        # not Ipopt's (scaled, relaxed) inf_pr. The graph itself is tested against Pyomo;
        # base.violations(index) re-checks through Pyomo when a caller wants that.
        violation = violations_from_values(idx, g, lbg, ubg, x, lbx, ubx)
        breakdown = {k: float(stats.get(f"t_wall_{k}", 0.0)) for k in _EVAL_FUNCS}
        breakdown = {k: v for k, v in breakdown.items() if v > 0.0}
        total = stats.get("t_wall_total")
        return finish_result(
            idx, raw, notes, violation, WarmStart(x=x.copy(), lam_x=lam_x, lam_g=lam_g),
            backend=self.name, wall_time=sw.elapsed, iterations=stats.get("iter_count"),
            eval_time=sum(breakdown.values()),
            solver_time=float(total) if total is not None else sw.elapsed,
            eval_breakdown=breakdown,
            linear_algebra_time=timing.linear_algebra_time if timing is not None else None,
            timing=timing.timing if timing is not None else {}, trace=trace)


def _trace(stats: dict[str, Any], stamps: tuple[list[float], list[float]],
           start: tuple[float, float], factorizations: list[int],
           pivtol: list[float]) -> dict[str, list[float]]:
    """The iteration trace (base.TRACE_KEYS) from CasADi's per-iteration record, the hook's
    (wall, CPU) time stamps (one per iteration, iteration 0 included) and the journal's
    factorization counts and pivot tolerances. Iteration 0 has no step: its time is the
    setup before it."""
    its = stats.get("iterations") or {}
    n = len(its.get("mu", []))

    def steps(marks: list[float], t0: float) -> list[float]:
        return [b - a for a, b in zip([t0, *marks], marks, strict=False)]

    columns = {"time": steps(stamps[0], start[0]), "cpu_time": steps(stamps[1], start[1]),
               "mu": its.get("mu", []),
               "regularization": its.get("regularization_size", []),
               "alpha_pr": its.get("alpha_pr", []), "alpha_du": its.get("alpha_du", []),
               "inf_pr": its.get("inf_pr", []), "inf_du": its.get("inf_du", []),
               # the journal counts from iteration 0's step
               "factorizations": [0, *factorizations], "pivtol": [math.nan, *pivtol]}
    return {k: [float(v) for v in columns[k][:n]] + [math.nan] * (n - len(columns[k][:n]))
            for k in TRACE_KEYS}


def _safe_stats(solver: Any) -> dict[str, Any]:
    try:
        return dict(solver.stats())
    except RuntimeError:  # no stats when the call raised before Ipopt ran
        return {}
