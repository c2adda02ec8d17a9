"""Why an Ipopt iteration costs what it does: inertia corrections and Jacobian conditioning.

    python -m bench.probes.kkt_probe [--robot monopod] [--nodes 50] [--final-eps 100]
                                     [--rank-nodes 12] [--ipopt KEY=VALUE ...]

Runs the first ladder stages (down to --final-eps) of one seed with the embedded Ipopt at
print_level 6, which prints "Number of trial factorizations performed" for every KKT solve,
and reads from that log how many factorizations each iteration needed and how often the
Hessian had to be regularized (the lg(rg) column). Then it takes the equality-constraint
Jacobian at the seeded point of a small instance (--rank-nodes) and reports its rank and
condition number, to tell rank deficiency (a modelling bug) from plain indefiniteness.
``--ipopt`` passes raw Ipopt options to every stage (e.g. ``mumps_pivot_order=5``), so an
option sweep is one command per option; ``--rank-nodes 0`` skips the Jacobian part.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import re
import sys
import tempfile
from collections import Counter
from dataclasses import replace
from typing import Any

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

from traj_gen.request import PlanRequest

_TRIALS = re.compile(r"Number of trial factorizations performed:\s*(\d+)")
_ITER_ROW = re.compile(r"^\s*\d+r?\s+\S+\s+\S+\s+\S+\s+\S+\s+\S+\s+(\S+)\s+\S+\s+\S+", re.M)


def _request(robot: str, nodes: int, final_eps: float) -> PlanRequest:
    if robot == "monopod":
        return PlanRequest(robot="monopod", task="monopod-hop", friction="cone", mu=0.2,
                           nodes=nodes, seeds=[0], max_seed_attempts=1, final_eps=final_eps)
    return PlanRequest(robot="biped", task="steady-state", target_speed=2.0, friction="cone",
                       mu=0.2, nodes=nodes, seeds=[0], max_seed_attempts=1,
                       final_eps=final_eps)


def factorizations(robot: str, nodes: int, final_eps: float,
                   ipopt: dict[str, Any] | None = None) -> dict[str, Any]:
    from traj_gen.errors import SolveFailed
    from traj_gen.planning.planner import PlannerSettings, plan

    base = PlannerSettings.load()
    settings = replace(base, ladder=replace(base.ladder, print_level=6,
                                            ipopt_extra={**base.ladder.ipopt_extra,
                                                         **(ipopt or {})}))
    stages: list[dict[str, Any]] = []
    with tempfile.TemporaryFile(mode="w+") as log:
        # Ipopt writes to the process's stdout (fd 1): redirect the descriptor, not sys.stdout.
        sys.stdout.flush()
        saved = os.dup(1)
        os.dup2(log.fileno(), 1)
        try:
            with contextlib.suppress(SolveFailed):
                plan(_request(robot, nodes, final_eps), settings=settings,
                     progress=lambda s: stages.append(
                         {"stage": s.index, "status": s.status, "iterations": s.iterations,
                          "wall_s": round(s.wall_time, 2)}))
        finally:
            sys.stdout.flush()
            os.dup2(saved, 1)
            os.close(saved)
        log.seek(0)
        text = log.read()
    trials = [int(t) for t in _TRIALS.findall(text)]
    reg = [r for r in _ITER_ROW.findall(text)]
    regularized = [r for r in reg if r != "-"]
    lg = [float(r) for r in regularized if re.fullmatch(r"-?\d+(\.\d+)?", r)]
    return {"robot": robot, "nodes": nodes, "final_eps": final_eps, "ipopt": ipopt or {},
            "stages": stages, "stage_wall_s": round(sum(s["wall_s"] for s in stages), 2),
            "kkt_solves": len(trials), "factorizations": int(sum(trials)),
            "factorizations_per_solve": float(np.mean(trials)) if trials else None,
            "histogram": dict(sorted(Counter(trials).items())),
            "iterations_logged": len(reg), "iterations_regularized": len(regularized),
            "max_lg_rg": max(lg) if lg else None}


def jacobian_rank(robot: str, nodes: int) -> dict[str, Any]:
    import casadi as ca

    from traj_gen.optimize.backends.pyomo_converter import convert
    from traj_gen.optimize.seeding import seed_problem
    from traj_gen.planning.built_problems import build_problem

    problem, _task, _params = build_problem(_request(robot, nodes, 1e-4))
    seed_problem(problem, 0, "consistent", 1.0)
    problem.set_stage(1000.0, 0.0, 0.0, 1e6)
    nlp = convert(problem.m)
    idx = nlp.index
    jac = ca.Function("eq_jacobian", [nlp.x, nlp.p], [ca.jacobian(nlp.g, nlp.x)])
    lbg, ubg = idx.con_bounds()
    eq = np.isfinite(lbg) & (lbg == ubg)
    a = np.array(jac(idx.primal(), nlp.param_values()).full())[eq]
    u, s, _vt = np.linalg.svd(a)
    rows = [c.name for c, e in zip(idx.constraints, eq, strict=True) if e]
    weakest = np.argsort(-np.abs(u[:, -1]))[:5]
    return {"nodes": nodes, "equality_rows": int(a.shape[0]), "variables": int(a.shape[1]),
            "rank": int((s > s[0] * 1e-10).sum()), "largest_sv": float(s[0]),
            "smallest_sv": float(s[-1]), "condition": float(s[0] / s[-1]),
            "weakest_rows": [rows[i] for i in weakest]}


def _value(text: str) -> Any:
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--robot", choices=["monopod", "biped"], default="monopod")
    p.add_argument("--nodes", type=int, default=50)
    p.add_argument("--final-eps", type=float, default=100.0)
    p.add_argument("--rank-nodes", type=int, default=12, help="0: skip the Jacobian rank")
    p.add_argument("--ipopt", nargs="*", default=[], metavar="KEY=VALUE")
    args = p.parse_args(argv)
    ipopt = {k: _value(v) for k, _, v in (o.partition("=") for o in args.ipopt)}
    out: dict[str, Any] = {"factorizations": factorizations(args.robot, args.nodes,
                                                            args.final_eps, ipopt)}
    if args.rank_nodes > 0:
        out["jacobian"] = jacobian_rank(args.robot, args.rank_nodes)
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
