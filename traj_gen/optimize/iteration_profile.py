"""Where a stage's iterations went: a summary of the solver's iteration traces.

A healthy interior-point iteration takes one KKT factorization and a long step. The biped's
slow stages were slow because their iterations were not: the barrier parameter climbed, the
Hessian needed regularization again and again (one more factorization each time) and the
steps shrank to 1e-4 (measured 2026-12-16, biped N = 100). These numbers make that visible per
stage (StageStats.profile) and in the benchmark ("where the iterations went").
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np

# An iteration is "degenerate" when its step needed more than this many factorizations
# (the inertia was corrected at least twice) or was cut below SHORT_STEP.
MAX_HEALTHY_FACTORIZATIONS = 2
SHORT_STEP = 1e-2

PROFILE_KEYS = ("ms_per_iteration", "ms_per_iteration_p90", "cpu_ms_per_iteration",
                "factorizations_per_iteration", "regularized_share", "max_lg_rg", "max_lg_mu",
                "median_alpha_pr", "degenerate_share", "degenerate_time_share", "max_pivtol")


def summarize(traces: Iterable[dict[str, list[float]]]) -> dict[str, float]:
    """One stage's profile (PROFILE_KEYS, those that are known) over the traces of its
    solves; {} without any."""
    cols: dict[str, list[float]] = {}
    for trace in traces:
        # Iteration 0 is the starting point, not a step: leave it out.
        for key, values in trace.items():
            cols.setdefault(key, []).extend(values[1:])
    if not cols.get("time"):
        return {}
    t = np.asarray(cols["time"], dtype=float)
    rg = np.asarray(cols.get("regularization", []), dtype=float)
    mu = np.asarray(cols.get("mu", []), dtype=float)
    alpha = np.asarray(cols.get("alpha_pr", []), dtype=float)
    cpu = np.asarray(cols.get("cpu_time", []), dtype=float)
    fact = np.asarray(cols.get("factorizations", []), dtype=float)
    pivtol = np.asarray(cols.get("pivtol", []), dtype=float)
    degenerate = np.zeros(t.size, dtype=bool)
    if fact.size == t.size:
        degenerate |= np.nan_to_num(fact) > MAX_HEALTHY_FACTORIZATIONS
    if alpha.size == t.size:
        degenerate |= alpha < SHORT_STEP
    total = float(np.sum(t))
    profile = {
        "ms_per_iteration": 1e3 * float(np.median(t)),
        "ms_per_iteration_p90": 1e3 * float(np.percentile(t, 90)),
        # the solving thread's CPU time: what the pace guard judges (ladder.py)
        "cpu_ms_per_iteration": 1e3 * float(np.nanmedian(cpu)) if np.isfinite(cpu).any()
        else math.nan,
        "factorizations_per_iteration": _mean(fact),
        "regularized_share": float(np.mean(rg > 0)) if rg.size else math.nan,
        "max_lg_rg": _lg_max(rg),  # None: never regularized
        "max_lg_mu": _lg_max(mu),
        "median_alpha_pr": float(np.median(alpha)) if alpha.size else math.nan,
        "degenerate_share": float(np.mean(degenerate)),
        "degenerate_time_share": float(np.sum(t[degenerate]) / total) if total > 0 else 0.0,
        # None: Ipopt never raised MUMPS's pivot tolerance (solver_log.py)
        "max_pivtol": float(np.nanmax(pivtol)) if np.isfinite(pivtol).any() else None,
    }
    # JSON (npz metadata, MCAP, bench records) has no NaN or infinity: unknown keys are left out.
    return {k: v for k, v in profile.items() if v is not None and math.isfinite(v)}


def _mean(values: np.ndarray) -> float:
    finite = values[np.isfinite(values)]
    return float(np.mean(finite)) if finite.size else math.nan


def _lg_max(values: np.ndarray) -> float | None:
    positive = values[np.isfinite(values) & (values > 0)]
    return float(np.log10(np.max(positive))) if positive.size else None
