"""Backends that go through Pyomo's SolverFactory and an NL file: "ipopt" and "pounce".

Pyomo writes the NL file afresh on every solve (that costs a fraction of a second for a
few thousand variables, small next to a stage). Warm starts: the primal point is the
variable values; multipliers go out through the ``dual``, ``ipopt_zL_in`` and
``ipopt_zU_in`` suffixes, which both Ipopt's AMPL driver and POUNCE read when
``warm_start_init_point yes``. Signs are converted from the AMPL/Pyomo convention
(``dual`` of an active ``<=`` row is negative when minimising, ``zL >= 0``, ``zU <= 0``)
to the CasADi convention of :mod:`base` (``lam_g = -dual``, ``lam_x = -(zL + zU)``).
Iterations, the exit message and the time split are parsed from the solver log
(:mod:`solver_log`).
"""

from __future__ import annotations

import os
import shutil
import tempfile
from typing import Any

import numpy as np
import pyomo.environ as pe
from pyomo.opt import TerminationCondition

from traj_gen.optimize.backends.base import (
    ModelIndex,
    SolveOptions,
    SolveResult,
    Stopwatch,
    WarmStart,
    finish_result,
    violations,
)
from traj_gen.optimize.backends.solver_log import parse_solver_log

# Fallback when the log has no EXIT line: Pyomo's termination condition.
_TC_STATUS: dict[Any, str] = {
    TerminationCondition.optimal: "Solve_Succeeded",
    TerminationCondition.locallyOptimal: "Solve_Succeeded",
    TerminationCondition.maxIterations: "Maximum_Iterations_Exceeded",
    TerminationCondition.maxTimeLimit: "Maximum_WallTime_Exceeded",
    TerminationCondition.infeasible: "Infeasible_Problem_Detected",
}

def _suffix(model: pe.ConcreteModel, name: str, direction: Any) -> Any:
    """The model's Suffix ``name`` (created on first use; the solver plugins look them up
    by these exact names)."""
    suf = model.component(name)
    if suf is None:
        suf = pe.Suffix(direction=direction)
        model.add_component(name, suf)
    elif not isinstance(suf, pe.Suffix):
        raise ValueError(f"model component {name!r} exists and is not a Suffix")
    else:
        suf.set_direction(direction)
    return suf


class SolverFactoryBackend:
    """A Pyomo SolverFactory solver that speaks NL/SOL and Ipopt's option set."""

    def __init__(self, name: str, factory_name: str | None = None) -> None:
        self.name = name
        self.factory_name = factory_name or name
        self.index: ModelIndex | None = None

    def _factory(self) -> Any:
        if self.factory_name == "pounce":
            import pyomo_pounce  # noqa: F401  (registers 'pounce' with SolverFactory)
        return pe.SolverFactory(self.factory_name)

    def available(self) -> bool:
        """True if the solver's executable resolves and runs."""
        try:
            return bool(self._factory().available(exception_flag=False))
        except Exception:  # a missing plugin module, a broken executable, ...
            return False

    def prepare(self, model: pe.ConcreteModel, index: ModelIndex | None = None) -> None:
        """Index the model (for warm-start arrays) and declare the multiplier suffixes."""
        self.index = index if index is not None else ModelIndex.build(model)
        _suffix(model, "dual", pe.Suffix.IMPORT_EXPORT)
        _suffix(model, "ipopt_zL_out", pe.Suffix.IMPORT)
        _suffix(model, "ipopt_zU_out", pe.Suffix.IMPORT)
        _suffix(model, "ipopt_zL_in", pe.Suffix.EXPORT)
        _suffix(model, "ipopt_zU_in", pe.Suffix.EXPORT)

    def _export_multipliers(self, model: pe.ConcreteModel, warm: WarmStart) -> None:
        idx = self.index
        assert idx is not None and warm.lam_x is not None and warm.lam_g is not None
        dual, zl, zu = model.dual, model.ipopt_zL_in, model.ipopt_zU_in
        dual.clear()
        zl.clear()
        zu.clear()
        for c, lam in zip(idx.constraints, warm.lam_g, strict=True):
            dual[c] = -float(lam)
        for v, lam in zip(idx.variables, warm.lam_x, strict=True):
            zl[v] = max(-float(lam), 0.0)
            zu[v] = min(-float(lam), 0.0)

    def _import_multipliers(self, model: pe.ConcreteModel) -> tuple[np.ndarray, np.ndarray]:
        idx = self.index
        assert idx is not None
        dual, zl, zu = model.dual, model.ipopt_zL_out, model.ipopt_zU_out
        lam_g = np.array([-float(dual.get(c, 0.0)) for c in idx.constraints])
        lam_x = np.array([-(float(zl.get(v, 0.0)) + float(zu.get(v, 0.0)))
                          for v in idx.variables])
        return lam_x, lam_g

    def solve(self, model: pe.ConcreteModel, options: SolveOptions,
              warm: WarmStart | None = None) -> SolveResult:
        """Write the NL file, run the solver, load the point and the multipliers back."""
        notes: list[str] = []
        if self.index is None or not self.index.matches(model):
            self.prepare(model)
        idx = self.index
        assert idx is not None
        if warm is not None and warm.x is not None:
            idx.set_primal(warm.x)
        use_mult = bool(options.warm_start_multipliers and warm is not None
                        and warm.has_multipliers)
        if use_mult and (len(warm.lam_x) != idx.nx or len(warm.lam_g) != idx.ng):
            notes.append("warm-start multipliers have the wrong size: ignored")
            use_mult = False
        if use_mult:
            self._export_multipliers(model, warm)
        else:
            for name in ("dual", "ipopt_zL_in", "ipopt_zU_in"):
                model.component(name).clear()
        if options.iteration_callback is not None:
            notes.append(f"iteration_callback is not supported by the {self.name} backend")

        ipopt_opts = options.ipopt_options(use_mult)
        # The log goes to a file, not the console; the summary (iteration count, EXIT line,
        # timing) only appears from print_level 3 on.
        ipopt_opts["print_level"] = max(int(ipopt_opts.get("print_level", 0)), 3)
        if options.timing_statistics:
            ipopt_opts["print_timing_statistics"] = "yes"
        fd, logfile = tempfile.mkstemp(prefix=f"traj_gen_{self.name}_", suffix=".log")
        os.close(fd)
        results = None
        try:
            with Stopwatch() as sw:
                try:
                    results = self._factory().solve(model, options=ipopt_opts, tee=False,
                                                    logfile=logfile, load_solutions=True)
                except Exception as exc:  # solver crashed / no .sol written
                    notes.append(f"{type(exc).__name__}: {exc}")
            with open(logfile, errors="replace") as fh:
                log_text = fh.read()
        finally:
            os.unlink(logfile)

        parsed = parse_solver_log(log_text)
        raw = parsed.raw_status
        if raw is None:
            tc = results.solver.termination_condition if results is not None else None
            raw = _TC_STATUS.get(tc, f"unknown ({tc})")
        lam_x, lam_g = self._import_multipliers(model) if results is not None else (None, None)
        return finish_result(
            idx, raw, notes, violations(idx), WarmStart(x=idx.primal(), lam_x=lam_x, lam_g=lam_g),
            backend=self.name, wall_time=sw.elapsed, iterations=parsed.iterations,
            eval_time=parsed.eval_time, solver_time=parsed.total_time,
            linear_algebra_time=parsed.linear_algebra_time, timing=parsed.timing)


def ipopt_executable_available() -> bool:
    """True if an ``ipopt`` executable is on PATH or Pyomo can find one."""
    if shutil.which("ipopt"):
        return True
    return SolverFactoryBackend("ipopt").available()
