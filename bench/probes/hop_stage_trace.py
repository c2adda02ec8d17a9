"""Where the monopod hop's stage from a neighbour on another surface spends its iterations.

    python -m bench.probes.hop_stage_trace --cache CACHE_DIR [--seeds 0 1] [--out FILE.jsonl]

The eight cases of ``bench.neighbour_starts hop`` (0.2 from 1.0 and back, 0.5 from either,
N = 50), each planned in this process from its neighbour start as the planner writes it.
Per case: the iterations, the final J, and from Ipopt's per-iteration record of the stage
the first iteration from which the objective stays within 1 % and 0.1 % of its final
value, the first at which the primal infeasibility is below 1e-6 and the dual below 1e-4,
and the first at which the barrier parameter is at most 1e-9. A stage whose objective
settles long before its last iteration has a tail that a looser tolerance could cut.
"""

from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import traj_gen.optimize.backends.casadi_backend as casadi_backend
from bench.neighbour_starts import hop_request, random_hop, report
from bench.probes.neighbour_entry import PAIRS, _starts
from traj_gen.io.library import Library
from traj_gen.planning.neighbours import NeighbourRule
from traj_gen.planning.planner import plan
from traj_gen.planning.prerequisites import record

_RECORDS: list[dict[str, list[float]]] = []
_trace = casadi_backend._trace


def _recording_trace(stats: dict[str, Any], *args: Any, **kwargs: Any) -> dict[str, list[float]]:
    its = stats.get("iterations") or {}
    _RECORDS.append({k: [float(v) for v in its.get(k, [])]
                     for k in ("obj", "inf_pr", "inf_du", "mu")})
    return _trace(stats, *args, **kwargs)


def _first(mask: np.ndarray) -> int | None:
    hits = np.flatnonzero(mask)
    return int(hits[0]) if len(hits) else None


def _settled(obj: np.ndarray, share: float) -> int:
    """The first iteration after which the objective stays within ``share`` of its last."""
    off = np.flatnonzero(np.abs(obj - obj[-1]) > share * abs(obj[-1]))
    return int(off[-1]) + 1 if len(off) else 0


def summary(stage: dict[str, list[float]]) -> dict[str, Any]:
    obj, pr, du, mu = (np.asarray(stage[k]) for k in ("obj", "inf_pr", "inf_du", "mu"))
    return {"iterations": len(obj) - 1, "obj_within_1pct_from": _settled(obj, 1e-2),
            "obj_within_0.1pct_from": _settled(obj, 1e-3),
            "inf_pr_below_1e-6_at": _first(pr < 1e-6), "inf_du_below_1e-4_at": _first(du < 1e-4),
            "mu_at_most_1e-9_at": _first(mu <= 1.01e-9)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cache", type=Path, required=True)
    ap.add_argument("--seeds", nargs="*", type=int, default=[0, 1])
    ap.add_argument("--out", type=Path)
    args = ap.parse_args()
    casadi_backend._trace = _recording_trace
    rule = NeighbourRule.load()
    for seed in args.seeds:
        solved = {mu: random_hop(mu, seed, args.cache) for mu in (0.2, 0.5, 1.0)}
        for mu, source in PAIRS:
            lib = Library(tempfile.mkdtemp(prefix="hop-trace-"))
            record(lib, solved[source], hop_request(source, seed))
            starts, _why = _starts(hop_request(mu, seed), lib, rule)
            _RECORDS.clear()
            traj = plan(hop_request(mu, seed), start=starts[0])
            report({"case": f"hop_mu{mu}_from_mu{source}_seed{seed}",
                    "J": round(float(traj.stages[-1].objective), 4),
                    "verified": bool(traj.verification.get("passed")),
                    **summary(_RECORDS[-1])}, args.out)


if __name__ == "__main__":
    main()
