"""Summaries and the markdown report of a benchmark run (bench/run.py writes the JSON).

    python -m bench.benchmark_page bench/results/<id>.json [--out docs/benchmarks.md]

``summarize(runs, meta)`` turns the per-job records into per-case statistics, the ratios
that hold across machines and the targets beside the measurements; ``render(result)`` is the
markdown. Medians are over seeds; "successful" means plan() returned a trajectory that
passed verification.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
from collections import defaultdict
from pathlib import Path
from typing import Any

import yaml

# ----------------------------------------------------------------------------------------
# statistics


def med(values: list[Any]) -> float | None:
    vals = [float(v) for v in values if v is not None and math.isfinite(float(v))]
    return statistics.median(vals) if vals else None


def _solves(runs: list[dict[str, Any]]) -> list[dict[str, Any]]:
    return [r for r in runs if r.get("kind") == "solve" and not r.get("profile")]


def slowest_case(runs: list[dict[str, Any]]) -> str | None:
    """The case with the largest median process wall time of its casadi runs."""
    by_case: dict[str, list[float]] = defaultdict(list)
    for r in _solves(runs):
        if r.get("backend") == "casadi" and r.get("status") != "skipped":
            by_case[r["case"]].append(float(r.get("plan_s") or r.get("process_wall_s") or 0.0))
    if not by_case:
        return None
    return max(by_case, key=lambda c: med(by_case[c]) or 0.0)


def _stage_table(runs: list[dict[str, Any]]) -> list[dict[str, Any]]:
    rows: dict[int, list[dict[str, Any]]] = defaultdict(list)
    for r in runs:
        for s in r.get("stages") or []:
            rows[int(s["index"])].append(s)
    out = []
    for index in sorted(rows):
        ss = rows[index]
        out.append({"index": index, "eps": ss[0].get("eps"),
                    "objective_name": ss[0].get("objective_name"), "reached": len(ss),
                    "succeeded": sum(1 for s in ss if s.get("success")),
                    "statuses": sorted({s.get("status") for s in ss}),
                    "iterations_median": med([s.get("iterations") for s in ss]),
                    "wall_median_s": med([s.get("wall_time") for s in ss]),
                    "wall_max_s": max((s.get("wall_time") or 0.0) for s in ss),
                    "eval_median_s": med([s.get("eval_s") for s in ss]),
                    "solver_median_s": med([s.get("solver_s") for s in ss]),
                    "linear_algebra_median_s": med([s.get("linear_algebra_s") for s in ss]),
                    "fallback_solves": sum(max(len(s.get("calls") or []) - 1, 0) for s in ss)})
    return out


PROFILE_COLUMNS = ("ms_per_iteration", "cpu_ms_per_iteration", "factorizations_per_iteration",
                   "regularized_share", "max_lg_rg", "max_lg_mu", "median_alpha_pr",
                   "degenerate_share", "degenerate_time_share")


def _profile_table(runs: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per stage, medians over seeds of StageStats.profile (traj_gen/optimize/
    iteration_profile.py), beside the stage's iterations and wall time."""
    rows: dict[int, list[dict[str, Any]]] = defaultdict(list)
    for r in runs:
        for st in r.get("stages") or []:
            if st.get("profile"):
                rows[int(st["index"])].append(st)
    return [{"index": i, "eps": ss[0].get("eps"), "objective_name": ss[0].get("objective_name"),
             "seeds": len(ss), "iterations_median": med([x.get("iterations") for x in ss]),
             "wall_median_s": med([x.get("wall_time") for x in ss]),
             **{k: med([(x.get("profile") or {}).get(k) for x in ss]) for k in PROFILE_COLUMNS}}
            for i, ss in sorted(rows.items())]


def _time_split(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """Per-iteration split over every solve of these runs (sums, so long stages weigh more)."""
    calls = [c for r in runs for s in r.get("stages") or [] for c in s.get("calls") or []]
    it = sum(int(c.get("iterations") or 0) for c in calls)
    wall = sum(float(c.get("wall_s") or 0.0) for c in calls)
    if not calls or it == 0:
        return {}

    def total(key: str) -> float | None:
        vals = [c.get(key) for c in calls]
        return None if any(v is None for v in vals) else float(sum(vals))

    ev, solver, la = total("eval_s"), total("solver_s"), total("linear_algebra_s")
    out: dict[str, Any] = {"iterations": it, "wall_s": wall, "ms_per_iter": 1e3 * wall / it}
    if ev is not None:
        out["eval_ms_per_iter"] = 1e3 * ev / it
    if solver is not None:
        out["solver_ms_per_iter"] = 1e3 * solver / it
        out["outside_solver_ms_per_iter"] = 1e3 * (wall - solver) / it
        if ev is not None:
            out["internal_ms_per_iter"] = 1e3 * (solver - ev) / it
            out["eval_fraction_of_solver"] = ev / solver if solver > 0 else None
    if la is not None:
        out["linear_algebra_ms_per_iter"] = 1e3 * la / it
    breakdown: dict[str, float] = defaultdict(float)
    for c in calls:
        for k, v in (c.get("eval_breakdown") or {}).items():
            breakdown[k] += float(v)
    if breakdown:
        out["eval_breakdown_ms_per_iter"] = {k: 1e3 * v / it for k, v in sorted(breakdown.items())}
    return out


def summarize_case(runs: list[dict[str, Any]]) -> dict[str, Any]:
    ok = [r for r in runs if r.get("success")]
    size = next((r["problem_size"] for r in runs if r.get("problem_size")), {})
    residuals: dict[str, dict[str, Any]] = {}
    for r in ok:
        for name, c in ((r.get("verification") or {}).get("checks") or {}).items():
            cur = residuals.setdefault(name, {"max": None, "tol": c.get("tol")})
            if c.get("max") is not None:
                cur["max"] = c["max"] if cur["max"] is None else max(cur["max"], c["max"])
    ladder = [r.get("ladder_s") for r in ok]
    plan_ok = [r.get("plan_s") for r in ok]
    return {
        "seeds": [r.get("seed") for r in runs], "n": len(runs), "successes": len(ok),
        "problem_size": size, "stages": _stage_table(runs),
        "ladder_median_s": med(ladder), "ladder_min_s": min(ladder) if ladder else None,
        "ladder_max_s": max(ladder) if ladder else None,
        "plan_median_s": med(plan_ok),
        "ladder_median_all_s": med([r.get("ladder_s") for r in runs]),
        "iterations_median": med([r.get("iterations") for r in ok]),
        "ms_per_iteration_median": med([1e3 * r["ladder_s"] / r["iterations"] for r in ok
                                        if r.get("iterations") and r.get("ladder_s")]),
        "iteration_profile": _profile_table(runs),
        "build_median_s": med([(r.get("build_problem_s") or 0) + (r.get("prepare_s") or 0)
                               for r in runs if r.get("prepare_s") is not None]),
        "objective_median": med([r.get("final_objective") for r in ok]),
        "objective_min": min((r["final_objective"] for r in ok
                              if r.get("final_objective") is not None), default=None),
        "residuals": residuals, "time_split": _time_split(runs),
        "fallbacks": [{"seed": r.get("seed"), "stage": st.get("index"),
                       "reason": st.get("fallback_reason")} for r in runs
                      for st in r.get("stages") or [] if st.get("fallback_reason")],
        "failures": [{"seed": r.get("seed"), "status": r.get("status"),
                      "failed_in": r.get("failed_in"),
                      "message": (r.get("message") or "")[:300]} for r in runs
                     if not r.get("success")],
        "per_seed": {str(r.get("seed")): {"success": bool(r.get("success")),
                                          "ladder_s": r.get("ladder_s"),
                                          "iterations": r.get("iterations"),
                                          "objective": r.get("final_objective")}
                     for r in runs},
    }


def _ratio_rows(a: dict[str, Any], b: dict[str, Any]) -> dict[str, Any]:
    """Per-seed a/b of ladder time and iterations on the seeds where both succeeded."""
    seeds = sorted(set(a["per_seed"]) & set(b["per_seed"]), key=int)
    both = [s for s in seeds if a["per_seed"][s]["success"] and b["per_seed"][s]["success"]]
    t = [a["per_seed"][s]["ladder_s"] / b["per_seed"][s]["ladder_s"] for s in both
         if b["per_seed"][s]["ladder_s"]]
    it = [a["per_seed"][s]["iterations"] / b["per_seed"][s]["iterations"] for s in both
          if b["per_seed"][s]["iterations"]]
    return {"seeds_both_ok": [int(s) for s in both], "seeds_compared": [int(s) for s in seeds],
            "time_ratio_median": med(t), "time_ratio_per_seed": t,
            "iteration_ratio_median": med(it)}


def _headline(s: dict[str, Any]) -> dict[str, Any]:
    return {k: s.get(k) for k in ("n", "successes", "ladder_median_s", "iterations_median",
                                  "ms_per_iteration_median", "seeds")}


def summarize(runs: list[dict[str, Any]], meta: dict[str, Any]) -> dict[str, Any]:
    cases: dict[str, dict[str, dict[str, Any]]] = defaultdict(dict)
    groups: dict[str, dict[str, str]] = defaultdict(dict)
    requests: dict[str, dict[str, Any]] = {}
    by: dict[tuple[str, str], list[dict[str, Any]]] = defaultdict(list)
    for r in _solves(runs):
        by[(r["case"], r["backend"])].append(r)
        requests[r["case"]] = r.get("request_resolved") or r.get("request") or {}
        if r.get("group"):
            groups[r["group"]][(r.get("request") or {}).get("friction", "")] = r["case"]
    for (case, backend), rs in sorted(by.items()):
        cases[case][backend] = summarize_case(sorted(rs, key=lambda r: r.get("seed", 0)))

    ratios: dict[str, list[dict[str, Any]]] = {"cone_vs_pyramid": [], "backend_vs_casadi": [],
                                               "build_vs_solve": []}
    for group, members in sorted(groups.items()):
        cone, pyr = members.get("cone"), members.get("pyramid")
        if not (cone and pyr):
            continue
        for backend in sorted(set(cases[cone]) & set(cases[pyr])):
            row = _ratio_rows(cases[cone][backend], cases[pyr][backend])
            tr = row["time_ratio_median"]
            row.update(group=group, backend=backend, cone=cone, pyramid=pyr,
                       cone_faster_pct=None if tr is None else 100.0 * (1.0 - tr))
            ratios["cone_vs_pyramid"].append(row)
    ratios["settings"] = []
    for case, per in sorted(cases.items()):
        for label in sorted(per):
            base = label.split("@")[0]
            if "@" in label and base in per:
                row = _ratio_rows(per[label], per[base])
                row.update(case=case, backend=base, variant=label.split("@", 1)[1],
                           variant_summary=_headline(per[label]),
                           default_summary=_headline(per[base]),
                           variant_per_seed=per[label]["per_seed"],
                           default_per_seed=per[base]["per_seed"])
                ratios["settings"].append(row)
        for backend in sorted(per):
            if "@" in backend:
                continue
            if backend != "casadi" and "casadi" in per:
                row = _ratio_rows(per[backend], per["casadi"])
                row.update(case=case, backend=backend)
                ratios["backend_vs_casadi"].append(row)
            s = per[backend]
            if s["build_median_s"] is not None and s["plan_median_s"]:
                ratios["build_vs_solve"].append({
                    "case": case, "backend": backend, "build_median_s": s["build_median_s"],
                    "plan_median_s": s["plan_median_s"],
                    "ratio": s["build_median_s"] / s["plan_median_s"]})

    builds: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for r in runs:
        if r.get("kind") == "build":
            builds[f"{r['robot']} N={r['nodes']} {r['friction']}"].append(r)
    build_summary = {}
    keys = ("import_s", "load_robot_s", "build_problem_s", "problem_size_s", "model_index_s",
            "casadi_conversion_s", "casadi_construction_s", "casadi_prepare_s", "nl_write_s",
            "pyomo_total_s", "casadi_ready_s", "nl_ready_s", "process_wall_s")
    for name, rs in sorted(builds.items()):
        ok = [r for r in rs if r.get("status") == "ok"]
        build_summary[name] = {"robot": rs[0]["robot"], "nodes": rs[0]["nodes"],
                               "friction": rs[0]["friction"], "repeats": len(rs),
                               "ok": len(ok), "problem_size": next(
                                   (r["problem_size"] for r in ok if r.get("problem_size")), {}),
                               **{k: med([r.get(k) for r in ok]) for k in keys},
                               "errors": [r.get("message") for r in rs if r not in ok]}
    derive = {r["robot"]: {k: r.get(k) for k in ("status", "fresh_load_s", "cached_load_s",
                                                  "import_s", "derivation_stats", "message")}
              for r in runs if r.get("kind") == "derive"}
    prereqs = {r["case"]: {k: r.get(k) for k in ("status", "prerequisites", "message",
                                                  "process_wall_s")}
               for r in runs if r.get("kind") == "prereq"}
    profile = next((r for r in runs if r.get("kind") == "solve" and r.get("native_profile")),
                   None)
    summary = {"cases": cases, "requests": requests, "ratios": ratios, "build": build_summary,
               "derive": derive, "prerequisites": prereqs}
    summary["targets"] = targets(summary, meta.get("targets") or {})
    if profile is not None:
        summary["profile"] = {k: profile.get(k) for k in (
            "case", "backend", "seed", "overrides", "status", "plan_s", "ladder_s", "iterations",
            "profile", "native_profile")}
        summary["profile"]["stages"] = _stage_table([profile])
        summary["profile"]["time_split"] = _time_split([profile])
    return summary


# ----------------------------------------------------------------------------------------
# targets


def _setting(req: dict[str, Any]) -> str:
    return (f"N={req.get('nodes')}, eps {req.get('final_eps'):g}, {req.get('friction')}, "
            f"mu {req.get('mu')}")


def targets(summary: dict[str, Any], goals: dict[str, Any]) -> list[dict[str, Any]]:
    rows: list[dict[str, Any]] = []
    cases, reqs = summary["cases"], summary["requests"]

    def add(target: str, goal: str, measured: float | None, unit: str, comparable: bool,
            setting: str, met: bool | None, distance: str) -> None:
        rows.append({"target": target, "goal": goal, "measured": measured, "unit": unit,
                     "comparable": comparable, "setting": setting,
                     "met": met if comparable else None, "distance": distance})

    def time_target(target: str, m: float | None, goal: float, comp: bool,
                    setting: str) -> None:
        add(target, f"<= {goal:g} s median", m, "s", comp, setting,
            None if m is None else m <= goal,
            "no successful seed" if m is None else f"{m / goal:.2f}x the target")

    for case, per in cases.items():
        req = reqs.get(case, {})
        task = req.get("task")
        full = req.get("final_eps") == 1e-4
        for backend, s in per.items():
            rate = s["successes"] / s["n"] if s["n"] else None
            if task == "monopod-hop":
                comp = full and req.get("nodes") == 50
                time_target(f"monopod hop time ({case}, {backend})", s["ladder_median_s"],
                            goals.get("monopod_hop_median_s", 20.0), comp, _setting(req))
                sg = goals.get("monopod_success", 0.8)
                add(f"monopod hop success ({case}, {backend})", f">= {100 * sg:.0f} %",
                    None if rate is None else 100 * rate, "%", comp, _setting(req),
                    None if rate is None else rate >= sg,
                    f"{s['successes']}/{s['n']} seeds")
            elif req.get("robot") == "biped":
                comp = full and req.get("nodes") == 100
                if task == "steady-state":
                    time_target(f"biped steady-state time ({case}, {backend})",
                                s["ladder_median_s"], goals.get("steady_median_s", 240.0),
                                comp, _setting(req))
                if task == "turn":
                    time_target(f"biped turn time ({case}, {backend})", s["ladder_median_s"],
                                goals.get("turn_median_s", 300.0), comp, _setting(req))
                sg = goals.get("biped_success", 0.5)
                add(f"biped success ({case}, {backend})", f">= {100 * sg:.0f} %",
                    None if rate is None else 100 * rate, "%", full and req.get("nodes") == 100,
                    _setting(req), None if rate is None else rate >= sg,
                    f"{s['successes']}/{s['n']} seeds")
    goal = goals.get("speedup_vs_legacy", 6.0)
    for row in summary["ratios"].get("settings") or []:
        req = reqs.get(row["case"], {})
        if req.get("robot") != "biped":
            continue
        m = row["time_ratio_median"]
        add(f"speedup over {row['variant']} ({row['case']}, {row['backend']})", f">= {goal:g}x",
            m, "x", req.get("final_eps") == 1e-4, _setting(req), None if m is None else m >= goal,
            "no seed both solved" if m is None else f"{m / goal:.2f} of the target "
            f"({len(row['seeds_both_ok'])} seeds)")
        seeds = row["seeds_compared"]
        today = sum(bool(row["default_per_seed"][str(s)]["success"]) for s in seeds)
        then = sum(bool(row["variant_per_seed"][str(s)]["success"]) for s in seeds)
        add(f"success not lower than {row['variant']} ({row['case']}, {row['backend']})",
            ">= the variant's on its seeds", 100 * today / len(seeds) if seeds else None, "%",
            req.get("final_eps") == 1e-4, _setting(req), today >= then if seeds else None,
            f"{today}/{len(seeds)} against {then}/{len(seeds)} (seeds {seeds})")
    goal = goals.get("biped_build_s", 5.0)
    for name, b in summary["build"].items():
        if b["robot"] != "biped":
            continue
        comp = b["nodes"] == 100
        for label, key in (("Pyomo construction (load cached + build_problem)", "pyomo_total_s"),
                           ("to a ready CasADi solver (+ conversion + nlpsol)", "casadi_ready_s")):
            m = b.get(key)
            add(f"biped model build, {label} ({name})", f"<= {goal:g} s", m, "s", comp,
                f"N={b['nodes']}", None if m is None else m <= goal,
                "not measured" if m is None else f"{m / goal:.2f}x the target")
    for label, wanted in (("biped model build", "biped"), ("biped turn time", "turn")):
        if not any(r["target"].startswith(label) for r in rows):
            rows.append({"target": label, "goal": "", "measured": None, "unit": "",
                         "comparable": False, "setting": "", "met": None,
                         "distance": f"not measured in this run (no {wanted} case)"})
    return rows


# ----------------------------------------------------------------------------------------
# markdown


def _f(x: Any, fmt: str = ".3g", none: str = "-") -> str:
    if x is None:
        return none
    if isinstance(x, float) and not math.isfinite(x):
        return none
    return format(x, fmt) if isinstance(x, (int, float)) else str(x)


def _table(header: list[str], rows: list[list[str]]) -> list[str]:
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return [*out, ""]


def render(result: dict[str, Any], json_path: str | Path | None = None) -> str:
    meta, summ = result["meta"], result["summary"]
    mach = meta["machine"]
    quick = meta["mode"] == "quick"
    L: list[str] = ["# Benchmarks", ""]
    if quick:
        L += ["> **QUICK RUN** (`python -m bench.run --quick`): tiny N, final eps 1e-2, one "
              "seed. It checks the harness; its numbers are **not** the benchmark and are not "
              "comparable with the targets. The full run is `make bench` "
              "(`python -m bench.run`).", ""]
    L += [f"Generated by `bench/benchmark_page.py` from `{json_path or meta['run_id'] + '.json'}`.",
          "",
          f"- command: `{meta['command']}` (run `{meta['run_id']}`, {meta['date']}, commit "
          f"`{meta['commit']}`{' with uncommitted changes' if meta.get('dirty') else ''}, "
          f"--jobs {meta['jobs']}, harness wall {_f(meta.get('harness_wall_s'), '.0f')} s)",
          *([f"- **the jobs ran on more than one code version**: "
             f"{', '.join(meta['commits_in_runs'])} (the tree changed during the run)"]
            if len(meta.get("commits_in_runs") or []) > 1 else []),
          f"- machine: {mach['nproc']} cores, {mach['cpu_model']}, {mach.get('mem_gib')} GiB, "
          f"Python {mach['python']}, {mach['platform']}",
          f"- load average at start {mach.get('loadavg_start')}, at end "
          f"{mach.get('loadavg_end')} (the machine is shared: a load above 1 before a job "
          "means it shared the cores; every job records its own load before/after)",
          _reference_line(mach),
          "- threads: " + ", ".join(f"{k}={v}" for k, v in mach["env"].items()),
          "- packages: " + ", ".join(f"{k} {v}" for k, v in mach["packages"].items() if v), ""]

    caps = meta["caps"]
    L += ["## Caps", "",
          "Most seeds that \"fail\" in a benchmark run out of time at a per-stage wall-time "
          "cap rather than fail to converge, so the caps are stated here. "
          "`stage_s` is each Ipopt solve's `max_wall_time` (the ladder's `stage_time_limit`; "
          "a stage that hits it ends `time_limit` and fails the seed), `run_s` the "
          "request's `time_limit` (the planner's deadline for build + ladder + verification), "
          "`hard_s` when the process is killed. Iteration caps are the ladder's "
          "(config/solver.yaml: max_iter_first 3000, max_iter 1500).", ""]
    L += _table(["caps set", "stage_s", "run_s", "hard_s"],
                [[k, _f(v.get("stage_s")), _f(v.get("run_s")), _f(v.get("hard_s"))]
                 for k, v in caps.items() if isinstance(v, dict)])
    L += [f"Backends: {', '.join(caps['backends'])} (casadi = the embedded default; every "
          "other installed backend beside it).", ""]

    L += ["## Targets", "", "Measured against the targets of bench/cases.yaml; nothing is "
          "tuned to them. "
          "Times are the ladder's wall time (sum of stage solves, the coarse start included), "
          "median over successful seeds.", ""]
    rows = []
    for t in summ["targets"]:
        met = {True: "yes", False: "**no**", None: "-"}[t["met"]]
        dist = t["distance"] if t["comparable"] or not t["setting"] else (
            f"n/a: setting differs ({t['distance']})")
        rows.append([t["target"], t["goal"], _f(t["measured"], ".3g") + (
            f" {t['unit']}" if t["measured"] is not None else ""), t["setting"], met, dist])
    L += _table(["target", "goal", "measured", "setting", "met", "distance"], rows)
    summary = Path(__file__).with_name("summary.md")
    if meta.get("mode") == "full" and summary.is_file():
        # The hand-written summary of bench/findings.md (one line per entry, linked), kept
        # beside the generated tables so a regenerated page does not lose it.
        L += [summary.read_text().rstrip(), ""]

    L += ["## Model build", "", "SymPy derivation into an empty cache (per robot, own "
          "process):", ""]
    L += _table(["robot", "fresh load (derive) s", "cached load s", "simplify s", "codegen s",
                 "status"],
                [[r, _f(d.get("fresh_load_s")), _f(d.get("cached_load_s"), ".2g"),
                  _f((d.get("derivation_stats") or {}).get("simplify_s")),
                  _f((d.get("derivation_stats") or {}).get("codegen_s")),
                  d.get("status") or "-"] for r, d in summ["derive"].items()])
    L += ["Model construction per robot and N (median over repeats, each a fresh process; "
          "robot loaded from the cache). *Pyomo* = load + build_problem; *CasADi ready* = "
          "Pyomo + conversion + nlpsol construction (symbolic Hessian); *NL ready* = Pyomo + "
          "ModelIndex + writing the NL file, which pounce/ipopt pay again at every stage.", ""]
    L += _table(["model", "vars", "eq", "ineq", "compl", "load s", "build_problem s",
                 "problem_size s", "CasADi convert s", "nlpsol s", "NL write s", "Pyomo s",
                 "CasADi ready s", "NL ready s", "repeats"],
                [[name, _f(b["problem_size"].get("variables"), "d"),
                  _f(b["problem_size"].get("equality_constraints"), "d"),
                  _f(b["problem_size"].get("inequality_constraints"), "d"),
                  _f(b["problem_size"].get("complementarities"), "d"),
                  _f(b["load_robot_s"], ".2g"), _f(b["build_problem_s"]),
                  _f(b["problem_size_s"]), _f(b["casadi_conversion_s"]),
                  _f(b["casadi_construction_s"]), _f(b["nl_write_s"]), _f(b["pyomo_total_s"]),
                  _f(b["casadi_ready_s"]), _f(b["nl_ready_s"]), f"{b['ok']}/{b['repeats']}"]
                 for name, b in summ["build"].items()])

    L += ["## Cases", ""]
    for case, per in summ["cases"].items():
        req = summ["requests"].get(case, {})
        L += [f"### {case}", "",
              f"Request: `{json.dumps({k: v for k, v in req.items() if k != 'extras'})}`"
              + (f", extras `{json.dumps(req.get('extras'))}`" if req.get("extras") else ""),
              ""]
        if case in summ.get("prerequisites", {}):
            p = summ["prerequisites"][case]
            L += [f"Prerequisite: {p.get('status')}; "
                  + "; ".join(f"{q['task']} from "
                              f"{q.get('from_benchmark_run') or 'runner resolver'} "
                              f"(seed {q.get('seed_used')}, resolved in "
                              f"{_f(q.get('resolve_s'))} s)"
                              for q in (p.get("prerequisites") or []))
                  + (f" {p.get('message')}" if p.get("message") else "")
                  + " (not counted in the times below)", ""]
        first = next(iter(per.values()))
        size = first["problem_size"]
        if size:
            L += ["Problem size: " + ", ".join(f"{k} {v}" for k, v in size.items()), ""]
        L += _table(["backend", "success", "ladder median s", "min", "max", "plan() median s",
                     "iterations median", "final objective median (min)", "build+prepare s"],
                    [[b, f"{s['successes']}/{s['n']}", _f(s["ladder_median_s"]),
                      _f(s["ladder_min_s"]), _f(s["ladder_max_s"]), _f(s["plan_median_s"]),
                      _f(s["iterations_median"], ".0f"),
                      f"{_f(s['objective_median'], '.6g')} ({_f(s['objective_min'], '.6g')})",
                      _f(s["build_median_s"])] for b, s in per.items()])
        for b, s in per.items():
            L += [f"Stages, {b} (medians over the seeds that reached the stage; eval = "
                  "function/derivative evaluation, solver = the solver's own total, LA = "
                  "linear algebra where the backend reports it):", ""]
            L += _table(["stage", "eps", "objective", "reached", "ok", "statuses",
                         "iterations", "wall s", "max wall s", "eval s", "solver s", "LA s",
                         "fallback solves"],
                        [[str(r["index"]), _f(r["eps"], ".0e"), str(r["objective_name"]),
                          str(r["reached"]), str(r["succeeded"]), ", ".join(r["statuses"]),
                          _f(r["iterations_median"], ".0f"), _f(r["wall_median_s"]),
                          _f(r["wall_max_s"]), _f(r["eval_median_s"]), _f(r["solver_median_s"]),
                          _f(r["linear_algebra_median_s"]), str(r["fallback_solves"])]
                         for r in s["stages"]])
            if s["residuals"]:
                L += ["Max verification residuals over successful seeds: " + ", ".join(
                    f"{k} {_f(v['max'], '.1e')} (tol {_f(v['tol'], '.0e')})"
                    for k, v in s["residuals"].items()), ""]
            if s.get("fallbacks"):  # results from before the field have none
                L += ["Cold fallbacks: " + "; ".join(
                    f"seed {f['seed']} stage {f['stage']}: {f['reason']}"
                    for f in s["fallbacks"]), ""]
            if s["failures"]:
                L += ["Failures: " + "; ".join(
                    f"seed {f['seed']}: {f['status']}"
                    + (f" in {f['failed_in']}" if f.get("failed_in") else "")
                    + (f" ({f['message'][:160]})" if f.get("message") else "")
                    for f in s["failures"]), ""]

    L += ["## Time per iteration", "",
          "Sums over every solve of the case's runs. casadi: eval = CasADi's t_wall of "
          "nlp_f/grad_f/g/jac_g/hess_l, solver = t_wall_total of the nlpsol call, internal = "
          "solver - eval (everything Ipopt does itself), LA = Ipopt's PDSystemSolverTotal "
          "(KKT factorizations and solves with MUMPS, inertia corrections; from "
          "print_timing_statistics in Ipopt's output_file), outside = the backend's Python "
          "around the call. pounce/ipopt: solver = \"Total seconds in ...\" of the log, eval "
          "and LA = its timing statistics (POUNCE: TotalFunctionEvaluations and the "
          "LinearSystem* entries), outside = NL write + process start + SOL read.", ""]
    rows = []
    for case, per in summ["cases"].items():
        for b, s in per.items():
            t = s["time_split"]
            if not t:
                continue
            rows.append([case, b, str(t["iterations"]), _f(t["ms_per_iter"]),
                         _f(t.get("eval_ms_per_iter")), _f(t.get("internal_ms_per_iter")),
                         _f(t.get("linear_algebra_ms_per_iter")),
                         _f(t.get("outside_solver_ms_per_iter")),
                         _f(None if t.get("eval_fraction_of_solver") is None
                            else 100 * t["eval_fraction_of_solver"], ".0f")])
    L += _table(["case", "backend", "iterations", "ms/iter (wall)", "eval ms/iter",
                 "internal ms/iter", "LA ms/iter", "outside ms/iter", "eval % of solver"], rows)

    L += _render_settings(summ)
    L += _render_iteration_profile(summ)

    r = summ["ratios"]
    L += ["## Ratios", "", "These should hold across machines (same seeds, same run).", ""]
    L += ["Cone vs pyramid (ladder time cone/pyramid per seed, median; seeds where both "
          "succeeded):", ""]
    L += _table(["group", "backend", "seeds both ok", "time cone/pyramid", "cone faster by",
                 "iterations cone/pyramid"],
                [[x["group"], x["backend"], str(x["seeds_both_ok"]),
                  _f(x["time_ratio_median"]), _f(x["cone_faster_pct"], ".0f") + " %",
                  _f(x["iteration_ratio_median"])] for x in r["cone_vs_pyramid"]]
                or [["-", "-", "-", "-", "-", "-"]])
    L += ["Backend vs casadi (ladder time backend/casadi per seed, median):", ""]
    L += _table(["case", "backend", "seeds both ok", "time ratio", "iteration ratio"],
                [[x["case"], x["backend"], str(x["seeds_both_ok"]), _f(x["time_ratio_median"]),
                  _f(x["iteration_ratio_median"])] for x in r["backend_vs_casadi"]]
                or [["-", "-", "-", "-", "-"]])
    L += ["Model build vs solve (build_problem + backend.prepare inside plan(), over the whole "
          "plan() wall time; medians):", ""]
    L += _table(["case", "backend", "build s", "plan() s", "build / plan"],
                [[x["case"], x["backend"], _f(x["build_median_s"]), _f(x["plan_median_s"]),
                  _f(x["ratio"], ".2f")] for x in r["build_vs_solve"]] or [["-"] * 5])

    prof = summ.get("profile")
    L += ["## Profile", ""]
    if prof and prof.get("native_profile", {}).get("samples"):
        ov = prof.get("overrides") or {}
        npf = prof["native_profile"]
        which = ("one extra run" if prof.get("profile") else "one of the timed runs")
        L += [f"py-spy (`record --native`, {npf['samples']} samples at 20 Hz, stacks in "
              f"`{npf.get('file')}`) of {which} of `{prof['case']}` ({prof['backend']}, seed "
              f"{prof['seed']}{', overrides ' + json.dumps(ov) if ov else ''}): "
              f"{prof['status']}, plan() {_f(prof['plan_s'])} s, ladder {_f(prof['ladder_s'])} "
              f"s, {prof['iterations']} iterations. py-spy samples from outside the process, so "
              "it sees the native frames inside CasADi, Ipopt, MUMPS and BLAS.", ""]
        t = prof.get("time_split") or {}
        if t:
            L += [f"Backend split: {_f(t.get('ms_per_iter'))} ms/iteration wall, eval "
                  f"{_f(t.get('eval_ms_per_iter'))} ms, internal (linear algebra etc.) "
                  f"{_f(t.get('internal_ms_per_iter'))} ms, outside the solver "
                  f"{_f(t.get('outside_solver_ms_per_iter'))} ms"
                  + ("; eval per function (ms/iteration): " + ", ".join(
                      f"{k} {_f(v)}" for k, v in t["eval_breakdown_ms_per_iter"].items())
                     if t.get("eval_breakdown_ms_per_iter") else ""), ""]
        L += ["Where the samples' innermost frame is:", ""]
        L += _table(["part", "share", "samples"],
                    [[c["category"], f"{100 * c['share']:.1f} %", str(c["samples"])]
                     for c in npf["categories"]])
        L += ["Top 20 innermost frames (own time):", ""]
        L += _table(["share", "function", "library / file"],
                    [[f"{100 * p['share']:.1f} %", f"`{p['function']}`", f"`{p['where']}`"]
                     for p in npf["self"]])
        L += ["Top 20 Python frames by inclusive time (which of our calls holds it):", ""]
        L += _table(["share", "function", "file"],
                    [[f"{100 * p['share']:.1f} %", f"`{p['function']}`", f"`{p['where']}`"]
                     for p in npf["inclusive_python"]])
    else:
        L += ["No profile in this run (`--profile CASE` or `--profile slowest`).", ""]

    L += ["## Reproduce", "",
          "```", "make bench          # python -m bench.run  (full set; hours, run it alone)",
          "make bench-quick    # python -m bench.run --quick  (checks the harness, about a minute)",
          "python -m bench.run --resume            # continue an interrupted run",
          "python -m bench.benchmark_page bench/results/<id>.json --out docs/benchmarks.md",
          "```", "",
          "Cases, seeds, caps and targets: bench/cases.yaml. Per-job logs and records: "
          f"bench/results/{meta['run_id']}/ (not meant for git).", ""]
    return "\n".join(L)


def _render_settings(summ: dict[str, Any]) -> list[str]:
    """Today's settings (config/solver.yaml) against a named variant on the same seeds."""
    rows = summ["ratios"].get("settings") or []
    if not rows:
        return []
    L = ["## Settings compared", "",
         "Each case run with config/solver.yaml (\"today\") and with a bench/settings/ variant, "
         "same seeds, same run. Ladder times are medians over the successful seeds; the "
         "speedup is the median over seeds both solved of variant time / today's time.", ""]
    body = []
    for x in rows:
        a, b = x["default_summary"], x["variant_summary"]
        body.append([x["case"], x["variant"],
                     f"{a['successes']}/{a['n']} vs {b['successes']}/{b['n']}",
                     f"{_f(a['ladder_median_s'])} vs {_f(b['ladder_median_s'])}",
                     f"{_f(a['iterations_median'], '.0f')} vs {_f(b['iterations_median'], '.0f')}",
                     f"{_f(a['ms_per_iteration_median'], '.0f')} vs "
                     f"{_f(b['ms_per_iteration_median'], '.0f')}",
                     _f(x["time_ratio_median"], ".2f"), _f(x["iteration_ratio_median"], ".2f")])
    L += _table(["case", "variant", "success (today vs variant)", "median ladder s",
                 "median iterations", "ms/iteration", "speedup (variant/today time)",
                 "iterations variant/today"], body)
    return L


def _render_iteration_profile(summ: dict[str, Any]) -> list[str]:
    """Where the iterations went, per case, settings and stage."""
    L = ["## Where the iterations went", "",
         "Per stage, medians over seeds of the iteration traces (StageStats.profile, "
         "traj_gen/optimize/iteration_profile.py): ms per iteration (median iteration; wall "
         "time, and the solving thread's CPU time, which the pace guard judges), KKT "
         "factorizations per iteration (1 = the inertia was right at once; each correction "
         "adds one), share of iterations whose Hessian was regularized, the largest lg(rg) "
         "and lg(mu), the median primal step, and the share of iterations (and of the "
         "stage's time) that were degenerate: more than 2 factorizations or a step below "
         "0.01.", ""]
    rows = []
    for case, per in summ["cases"].items():
        for label, s in per.items():
            for p in s.get("iteration_profile") or []:
                rows.append([case, label, str(p["index"]), _f(p["eps"], ".0e"),
                             str(p["objective_name"]), _f(p["iterations_median"], ".0f"),
                             _f(p["wall_median_s"]), _f(p["ms_per_iteration"], ".0f"),
                             _f(p.get("cpu_ms_per_iteration"), ".0f"),
                             _f(p["factorizations_per_iteration"], ".2f"),
                             _f(None if p["regularized_share"] is None
                                else 100 * p["regularized_share"], ".0f"),
                             _f(p["max_lg_rg"], ".1f"), _f(p["max_lg_mu"], ".1f"),
                             _f(p["median_alpha_pr"], ".2g"),
                             _f(None if p["degenerate_share"] is None
                                else 100 * p["degenerate_share"], ".0f"),
                             _f(None if p["degenerate_time_share"] is None
                                else 100 * p["degenerate_time_share"], ".0f")])
    if not rows:
        return [*L, "No iteration traces in this run.", ""]
    return L + _table(["case", "settings", "stage", "eps", "objective", "iterations", "wall s",
                       "ms/iter", "CPU ms/iter", "fact./iter", "regularized %", "max lg(rg)",
                       "max lg(mu)", "median step", "degenerate %", "degenerate time %"], rows)


def _reference_line(mach: dict[str, Any]) -> str:
    """The host's speed on bench/calibration.py's fixed NLP, at the start and the end."""
    def one(ref: dict[str, Any] | None) -> str:
        if not ref:
            return "not measured"
        if "error" in ref:
            return f"failed ({ref['error']})"
        return (f"{1e3 * ref['median_wall_s']:.0f} ms wall, {1e3 * ref['median_cpu_s']:.0f} ms "
                f"CPU")
    return ("- the host's speed, a fixed NLP that does not depend on traj_gen "
            "(bench/calibration.py, median of 8 solves): "
            f"{one(mach.get('reference_start'))} at the start, "
            f"{one(mach.get('reference_end'))} at the end")


def write_markdown(result: dict[str, Any], path: str | Path,
                   json_path: str | Path | None = None) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    shown = json_path
    if json_path is not None:
        try:
            shown = Path(json_path).resolve().relative_to(Path(__file__).resolve().parents[1])
        except ValueError:
            shown = json_path
    path.write_text(render(result, shown))
    return path


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description="render a benchmark JSON as markdown")
    p.add_argument("json", help="bench/results/<id>.json")
    p.add_argument("--out", default=None, help="default: docs/benchmarks.md (full), "
                                              "<json>.md (quick)")
    p.add_argument("--resummarize", action="store_true",
                   help="recompute the summary from the runs (after a change to this file)")
    args = p.parse_args(argv)
    result = json.loads(Path(args.json).read_text())
    if args.resummarize:
        result["summary"] = summarize(result["runs"], result["meta"])
    root = Path(__file__).resolve().parents[1]
    # The page states the targets of bench/cases.yaml as it is, not as it was on the run's
    # day: a target dropped since (the cone's ">= 39 % faster") leaves the page with it.
    goals = yaml.safe_load((root / "bench" / "cases.yaml").read_text()).get("targets") or {}
    result["summary"]["targets"] = targets(result["summary"], goals)
    out = args.out or (Path(args.json).with_suffix(".md") if result["meta"]["mode"] == "quick"
                       else root / "docs" / "benchmarks.md")
    write_markdown(result, out, args.json)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
