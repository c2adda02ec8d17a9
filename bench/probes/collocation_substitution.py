"""Does substituting the collocation states (3.27)-(3.28) make a solve cheaper?

One plan, run by the planner's own ``plan()`` (seeding, ladder with its warm starts and
fallbacks, extraction, verification), on the model as the planner builds it ("full") or
rewritten in place after the task is applied ("substituted"):

* dq[n, j, i] -> dq0[n, i] + hM hs[n] sum_k a[k-1, j-1] ddq[n, k, i]         (3.28)
  q[n, j, i]  -> q0[n, i]  + hM hs[n] sum_k a[k-1, j-1] dq_expr[n, k, i]     (3.27)
  in every active constraint and the objective (a memoised replacement walk, so the
  generated code's shared sub-expressions stay shared: Pyomo's own replace_expressions
  has no memo and would expand the EOM DAG into a tree);
* colloc_q / colloc_dq deactivated, q / dq fixed (no active row references them, so they
  are neither in x nor in p: ModelIndex takes only referenced variables);
* every finite bound of a substituted Var becomes a row ``lb <= expr <= ub``;
* after every solve q / dq get their expressions' values, so node_extras (after each
  stage), extraction and the verifier see an ordinary solution.

    nice -n 19 python -m bench.probes.collocation_substitution --robot biped --task steady-state \\
        --speed 2 --nodes 24 --seed 0 --variant substituted --final-eps 1e-2

Prints each stage and one RESULT line, appends a JSON record to ``--out``.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import tempfile
import time
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any

import numpy as np
import pyomo.environ as pe
from pyomo.core.expr.visitor import ExpressionReplacementVisitor

from bench.sweep import add_problem_arguments
from traj_gen.optimize.collocation import RADAU_A

ROOT = Path(__file__).resolve().parents[2]
RESULTS = ROOT / "bench" / "results" / "collocation_substitution.jsonl"


class _MemoReplacement(ExpressionReplacementVisitor):
    """replace_expressions with a memo over every walk: a node met again (a shared
    sub-expression, in the same body or another) gets the same replacement object."""

    def __init__(self, substitute: dict[int, Any]) -> None:
        super().__init__(substitute=substitute, descend_into_named_expressions=True,
                         remove_named_expressions=False)
        self.memo: dict[int, tuple[Any, Any]] = {}  # id -> (node kept alive, replacement)

    def beforeChild(self, node: Any, child: Any, child_idx: int) -> tuple[bool, Any]:
        hit = self.memo.get(id(child))
        if hit is not None:
            return False, hit[1]
        return super().beforeChild(node, child, child_idx)

    def exitNode(self, node: Any, data: Any) -> Any:
        result = super().exitNode(node, data)
        self.memo[id(node)] = (node, result)
        return result


class Substitution:
    """The rewrite of one Problem's model (module docstring)."""

    def __init__(self, problem: Any) -> None:
        t0 = time.perf_counter()
        m = problem.m
        a = RADAU_A
        hM = m.hM
        self.dq_expr = {(n, j, i): m.dq0[n, i] + hM * m.hs[n] * sum(
            float(a[k - 1, j - 1]) * m.ddq[n, k, i] for k in m.J)
            for n in m.N for j in m.J for i in m.Q}
        self.q_expr = {(n, j, i): m.q0[n, i] + hM * m.hs[n] * sum(
            float(a[k - 1, j - 1]) * self.dq_expr[n, k, i] for k in m.J)
            for n in m.N for j in m.J for i in m.Q}
        self.pairs = [(m.q[k], e) for k, e in self.q_expr.items()] + \
            [(m.dq[k], e) for k, e in self.dq_expr.items()]
        substitute = {id(v): e for v, e in self.pairs}
        visitor = _MemoReplacement(substitute)
        skip = {m.colloc_q, m.colloc_dq}
        self.rewritten = 0
        for c in list(m.component_data_objects(pe.Constraint, active=True, descend_into=True)):
            if c.parent_component() in skip:
                continue
            new = visitor.walk_expression(c.expr)
            if new is not c.expr:
                c.set_value(new)
                self.rewritten += 1
        for obj in m.component_data_objects(pe.Objective, active=True, descend_into=True):
            new = visitor.walk_expression(obj.expr)
            if new is not obj.expr:
                obj.set_value(new)
                self.rewritten += 1
        m.colloc_q.deactivate()
        m.colloc_dq.deactivate()
        # Finite bounds (and a fixed value, if a task fixed one) become rows on the expression.
        rows: dict[tuple, Any] = {}
        for label, var, expr_of in (("q", m.q, self.q_expr), ("dq", m.dq, self.dq_expr)):
            for key in var:
                v, e = var[key], expr_of[key]
                if v.fixed:
                    rows[(label, *key)] = (e == float(v.value))
                    continue
                lo, hi = v.lb, v.ub
                if lo is not None and hi is not None:
                    rows[(label, *key)] = pe.inequality(float(lo), e, float(hi))
                elif lo is not None:
                    rows[(label, *key)] = e >= float(lo)
                elif hi is not None:
                    rows[(label, *key)] = e <= float(hi)
        # (n, i, j) order: the three rows of one coordinate that share dq_expr are adjacent.
        keys = sorted(rows, key=lambda k: (k[0], k[1], k[3], k[2]))
        m.subst_bounds = pe.Constraint(keys, rule=lambda _m, *k: rows[tuple(k)])
        self.bound_rows = len(keys)
        for v, _ in self.pairs:
            v.fix()  # kept out of x (and out of p: nothing references them any more)
        self.seconds = time.perf_counter() - t0

    def write_values(self) -> None:
        """q, dq from their expressions (skip samples whose leaves have no value yet)."""
        for v, e in self.pairs:
            val = pe.value(e, exception=False)
            if val is not None:
                v.set_value(float(val), skip_validation=True)


class _Probe:
    """The real backend; keeps traces, sizes, and writes q/dq back after each solve."""

    def __init__(self, inner: Any) -> None:
        self.inner, self.name = inner, inner.name
        self.traces: list[dict[str, list[float]]] = []
        self.subst: Substitution | None = None
        self.cpu_s = 0.0  # process CPU time in solve(): the machine is shared

    def prepare(self, model: Any, index: Any = None) -> None:
        self.inner.prepare(model, index)

    def solve(self, model: Any, options: Any, warm: Any = None) -> Any:
        if self.subst is not None:
            self.subst.write_values()  # a fallback's _restore or the seeding left old ones
        cpu = time.process_time()
        result = self.inner.solve(model, options, warm)
        self.cpu_s += time.process_time() - cpu
        if self.subst is not None:
            self.subst.write_values()
        if result.trace:
            self.traces.append(result.trace)
        return result


_CPU_LA: list[float] = []  # CPU s in PDSystemSolverTotal, one entry per timed solve
_LA_RE = re.compile(r"PDSystemSolverTotal\.*:\s*([0-9.eE+-]+)")


def _capture_cpu_la() -> None:
    """Wrap the backend's log parser to keep Ipopt's CPU (not wall) time of the KKT solves:
    wall time is what a shared machine inflates."""
    from traj_gen.optimize.backends import casadi_backend

    parse = casadi_backend.parse_solver_log

    def parse_and_keep(text: str) -> Any:
        hit = _LA_RE.search(text)
        if hit:
            _CPU_LA.append(float(hit.group(1)))
        return parse(text)

    casadi_backend.parse_solver_log = parse_and_keep


def nlp_size(backend: Any, model: Any) -> dict[str, Any]:
    """x/g size, equality rows, Jacobian and Hessian nonzeros of the prepared NLP, and
    which substituted Vars (if any) are in x or p (must be none)."""
    nlp = backend.nlp
    idx = nlp.index
    lbg, ubg = idx.con_bounds()
    d = backend._derivs
    out = {"nx": idx.nx, "ng": idx.ng, "n_eq": int(np.sum(lbg == ubg)),
           "n_ineq": int(np.sum(lbg != ubg)),
           "jac_nnz": int(d["jac_g"].sparsity_out(1).nnz()),
           "hess_nnz": int(d["hess_lag"].sparsity_out(0).nnz()),
           "conversion_s": backend.conversion_time, "construction_s": backend.construction_time}
    subst_ids = {id(v) for v in list(model.q.values()) + list(model.dq.values())}
    out["q_dq_in_x"] = sum(1 for v in idx.variables if id(v) in subst_ids)
    out["q_dq_in_p"] = sum(1 for v in nlp.param_objs if id(v) in subst_ids)
    return out


_JOURNAL = {
    "ipopt_variables": r"Total number of variables\.*:\s*(\d+)",
    "ipopt_eq": r"Total number of equality constraints\.*:\s*(\d+)",
    "ipopt_ineq": r"Total number of inequality constraints\.*:\s*(\d+)",
    "ipopt_jac_eq_nnz": r"Number of nonzeros in equality constraint Jacobian\.*:\s*(\d+)",
    "ipopt_jac_ineq_nnz": r"Number of nonzeros in inequality constraint Jacobian\.*:\s*(\d+)",
    "ipopt_hess_nnz": r"Number of nonzeros in Lagrangian Hessian\.*:\s*(\d+)",
}


def ipopt_journal_size(backend: Any, model: Any) -> dict[str, int]:
    """Ipopt's own problem statistics: one 0-iteration solve with a journal (run last: it
    writes its point back into the model)."""
    from traj_gen.optimize.backends import SolveOptions

    fd, path = tempfile.mkstemp(prefix="subst_probe_", suffix=".log")
    os.close(fd)
    try:
        backend.solve(model, SolveOptions(max_iter=0, extra={
            "output_file": path, "file_print_level": 5}, trace_iterations=False))
        text = Path(path).read_text(errors="replace")
    finally:
        Path(path).unlink(missing_ok=True)
    out = {}
    for key, pat in _JOURNAL.items():
        hit = re.search(pat, text)
        if hit:
            out[key] = int(hit.group(1))
    return out


def _line(s: Any) -> str:
    p = s.profile
    la = s.linear_algebra_time
    return (f"  stage {s.index} eps {s.eps:7.0e} {s.objective_name[:6]:6s} {s.status:10s} "
            f"it {s.iterations:5d} {s.wall_time:7.1f} s  ms/it(median) "
            f"{p.get('ms_per_iteration', 0):5.0f}  fact/it "
            f"{p.get('factorizations_per_iteration', 0):4.2f}  LA "
            f"{'-' if la is None else f'{la:.1f} s'}  {s.fallback_reason}")


def _stage_ms_per_fact(stage: dict[str, Any]) -> float:
    facts = stage["iterations"] * stage["profile"].get("factorizations_per_iteration", 0.0)
    la = stage.get("linear_algebra_time") or 0.0
    return 1e3 * la / facts if facts else float("nan")


def _fmt(value: float | None) -> str:
    return "-" if value is None else f"{value:.0f}"


def table(path: str) -> str:
    """The markdown table of the records in ``path`` (one line per record)."""
    head = ("| case | seed | variant | iterations | ladder s | ms/it | CPU ms/it | fact/it | "
            "LA share | ms/fact (all; median of stages) | CPU ms/fact | stage 0: it, ms/fact | "
            "nx / ng (eq) | Jacobian / Hessian nnz | objective | verified |")
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    records = [json.loads(line) for line in Path(path).read_text().splitlines()]
    records.sort(key=lambda r: (r["args"]["robot"], r["args"]["nodes"],
                                -r["args"]["final_eps"], r["args"]["seed"],
                                r["args"]["variant"] != "full"))
    for r in records:
        a, z, st = r["args"], r["size"], r["stages"]
        case = f"{a['robot']} {a['task']} N={a['nodes']}" + \
            (f" {a['speed']:g} m/s" if a.get("speed") else "") + f", to {a['final_eps']:g}"
        per_stage = [_stage_ms_per_fact(s) for s in st]
        med = float(np.nanmedian(per_stage)) if per_stage else float("nan")
        s0 = f"{st[0]['iterations']}, {per_stage[0]:.0f}" if st else "-"
        obj = f"{r['objective']:.4g}" if r["objective"] is not None else "-"
        lines.append(
            f"| {case} | {a['seed']} | {a['variant']} | {r['iterations']} | "
            f"{r['ladder_s']:.1f} | {r['ms_per_it']:.0f} | {_fmt(r.get('cpu_ms_per_it'))} | "
            f"{r['fact_per_it']:.2f} | {100 * r['la_share']:.0f} % | "
            f"{r['ms_per_fact']:.0f}; {med:.0f} | {_fmt(r.get('cpu_ms_per_fact'))} | {s0} | "
            f"{z.get('ipopt_variables', z['nx'])} / {z['ng']} ({z['n_eq']}) | "
            f"{z['jac_nnz']} / {z['hess_nnz']} | {obj} | "
            f"{'yes' if r['verified'] else 'no: ' + r['message'][:60]} |")
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--table", metavar="JSONL", help="print the table of a results file, stop")
    add_problem_arguments(ap)
    ap.add_argument("--variant", choices=("full", "substituted"), default="full")
    ap.add_argument("--flat", action="store_true", help="CasadiBackend(templated=False)")
    ap.add_argument("--final-eps", type=float, default=1e-4)
    ap.add_argument("--stage-limit", type=float, default=None, help="s per stage")
    ap.add_argument("--tag", default="")
    ap.add_argument("--out", default=str(RESULTS))
    a = ap.parse_args()
    if a.table:
        print(table(a.table))
        return 0

    import traj_gen.planning.built_problems as built_problems
    import traj_gen.planning.planner as planner
    from traj_gen.errors import SolveFailed
    from traj_gen.optimize.backends.casadi_backend import CasadiBackend
    from traj_gen.request import PlanRequest

    req = PlanRequest(robot=a.robot, task=a.task, friction=a.friction, mu=a.mu, nodes=a.nodes,
                      seeds=[a.seed], max_seed_attempts=1, final_eps=a.final_eps,
                      backend="casadi", target_speed=a.speed)
    base = planner.PlannerSettings.load(robot=a.robot)
    settings = replace(base, ladder=replace(base.ladder, timing_statistics=True,
                                            trace_iterations=True,
                                            stage_time_limit=a.stage_limit))
    backend = _Probe(CasadiBackend(templated=not a.flat))
    _capture_cpu_la()
    holder: dict[str, Any] = {}
    original_build = built_problems.build_problem

    def build(request: Any, robot: Any = None) -> Any:
        problem, task, params = original_build(request, robot)
        holder["problem"] = problem
        if a.variant == "substituted":
            backend.subst = Substitution(problem)
        return problem, task, params

    # plan() builds through built_problems.build, which looks the name up at call time
    built_problems.build_problem = build
    t0 = time.perf_counter()
    ok, verified, msg, stages, timings, traj = False, False, "", [], {}, None
    try:
        traj = planner.plan(req, progress=lambda s: print(_line(s), flush=True),
                            settings=settings, backend=backend)
        ok, stages, timings = True, traj.stages, traj.request.get("timings", {})
        verified = bool(traj.verification["passed"])
        msg = f"verified={verified}"
    except SolveFailed as exc:
        msg = str(exc)[:400]
        stages, timings = (exc.attempts[0].stages if exc.attempts else []), exc.timings
        if exc.attempts and exc.attempts[0].verification:
            msg += f" failed checks {exc.attempts[0].verification.get('failed')}"
    finally:
        built_problems.build_problem = original_build
    problem = holder["problem"]
    size = nlp_size(backend.inner, problem.m)
    size.update(ipopt_journal_size(backend.inner, problem.m))
    its = sum(s.iterations for s in stages)
    ladder_s = sum(s.wall_time for s in stages)
    la = sum(s.linear_algebra_time or 0.0 for s in stages)
    facts = [f for tr in backend.traces for f in tr.get("factorizations", [])[1:]
             if np.isfinite(f)]
    fact_it = float(np.mean(facts)) if facts else float("nan")
    times = [t for tr in backend.traces for t in tr.get("time", [])[1:] if np.isfinite(t)]
    checks = {}
    if traj is not None:
        checks = {k: c["max"] for k, c in traj.verification["checks"].items()}
    subst = backend.subst
    rec = {
        "tag": a.tag, "args": vars(a), "ok": ok, "verified": verified, "message": msg,
        "iterations": its, "ladder_s": ladder_s, "ms_per_it": 1e3 * ladder_s / max(its, 1),
        "fact_per_it": fact_it, "factorizations": int(np.sum(facts)) if facts else 0,
        "eval_s": sum(s.eval_time or 0.0 for s in stages),
        "median_ms_per_it": 1e3 * float(np.median(times)) if times else float("nan"),
        "la_s": la, "la_share": la / ladder_s if ladder_s else float("nan"),
        "ms_per_fact": 1e3 * la / max(np.sum(facts), 1) if facts else float("nan"),
        "cpu_s": backend.cpu_s, "cpu_ms_per_it": 1e3 * backend.cpu_s / max(its, 1),
        "la_cpu_s": sum(_CPU_LA),
        "cpu_ms_per_fact": 1e3 * sum(_CPU_LA) / max(np.sum(facts), 1) if facts else None,
        "size": size, "timings": timings, "wall_s": time.perf_counter() - t0,
        "substitution_s": subst.seconds if subst else 0.0,
        "rewritten_rows": subst.rewritten if subst else 0,
        "bound_rows": subst.bound_rows if subst else 0,
        "objective": stages[-1].objective if stages else None,
        "checks": checks, "loadavg": os.getloadavg(),
        "stages": [asdict(s) for s in stages],
    }
    print(f"RESULT {a.tag} {a.variant}: {a.robot} {a.task} N={a.nodes} seed {a.seed}: ok={ok}, "
          f"{its} it, ladder {ladder_s:.1f} s, {rec['ms_per_it']:.0f} ms/it, fact/it "
          f"{fact_it:.2f}, LA {100 * rec['la_share']:.0f} %, {rec['ms_per_fact']:.0f} ms/fact, "
          f"CPU {rec['cpu_ms_per_it']:.0f} ms/it, LA CPU {rec['la_cpu_s']:.1f} s, "
          f"nx {size['nx']} ng {size['ng']} (eq {size['n_eq']}), jac {size['jac_nnz']}, "
          f"hess {size['hess_nnz']}, q/dq in x/p {size['q_dq_in_x']}/{size['q_dq_in_p']}, "
          f"prepare {timings.get('prepare_s', 0):.1f} s (subst {rec['substitution_s']:.1f} s), "
          f"obj {rec['objective']}; {msg}", flush=True)
    print("  ipopt:", {k: v for k, v in size.items() if k.startswith("ipopt")}, flush=True)
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    with open(a.out, "a") as fh:
        fh.write(json.dumps(rec, default=str) + "\n")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
