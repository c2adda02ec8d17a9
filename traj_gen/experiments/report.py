"""``traj-gen report``: a markdown report of experiment folders, thesis-style, beside the thesis.

For each folder (written by traj-gen run: results.json + seed_<k>.npz) it lists
    * the seeds: success, final objective, trajectory duration, ladder iterations and wall
      time of every seed on this machine, and the optimum (lowest objective);
    * the Table 6.1 / 6.2 statistics over the *successful* seeds: mean and variance (ms^2)
      and standard deviation (ms) of the trajectory, air, contact and slip durations, the
      contact and slip shares and, for turns, the system-heading overshoot and undershoot;
      steady states add average speed, gait class, the periodicity gaps and the load each
      foot carries in its Figure 5.2 window (a column of the seed table, rows of the
      statistics and the two-footed verdict: traj_gen.analysis.foot_load);
    * the thesis's own numbers for the same experiment (config/thesis_reference.yaml), and a
      side-by-side table of every experiment against them (flagged where > 25 % off);
    * Figure 5.4's table: each steady state, with or without (5.2), walk or run per seed
      with its Froude number, beside the gait the thesis reports for that column;
    * the figures of the optimum (traj_gen.analysis.plots.plot_all) next to the markdown.
All metrics come from traj_gen.analysis.summarize (definitions and thresholds:
docs/analysis.md); nothing is recomputed here.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

ROWS = (  # (label, summary key, scale to the table's unit)
    ("trajectory duration [ms]", "duration", 1e3),
    ("air time [ms]", "air_time", 1e3),
    ("contact time [ms]", "contact_time", 1e3),
    ("slip time [ms]", "slip_time", 1e3),
)
THESIS_KEYS = {"duration": "duration", "air_time": "air", "contact_time": "contact",
               "slip_time": "slip"}
# (label, summary key, scale, thesis reference key): rows without a variance. The by-load
# rows count contact by the forces alone, against the same thesis columns (docs/analysis.md).
SHARE_ROWS = (
    ("contact share [% of duration]", "contact_share", 100, "contact_share_pct"),
    ("slip share [% of contact]", "slip_share_of_contact", 100, "slip_share_of_contact_pct"),
    ("contact by load alone [ms]", "loaded_time", 1e3, "contact_mean_ms"),
    ("slip share by load alone [% of loaded time]", "slip_share_of_load", 100,
     "slip_share_of_contact_pct"),
)


def thesis_reference() -> dict[str, Any]:
    from traj_gen.optimize.settings import load_yaml

    return dict(load_yaml("thesis_reference.yaml").get("experiments") or {})


def load_results(folder: str | Path) -> dict[str, Any]:
    path = Path(folder) / "results.json"
    if not path.is_file():
        raise FileNotFoundError(f"{path}: not an experiment folder (run traj-gen run first)")
    return json.loads(path.read_text())


def seeding_of(traj: Any) -> str:
    """How a trajectory's seed was made: the seeding strategy its planner used ("line" for
    ``consistent``, the straight line)."""
    seeding = (traj.request or {}).get("seeding") or "consistent"
    strategy = seeding.get("strategy", "consistent") if isinstance(seeding, dict) else seeding
    return {"consistent": "line"}.get(str(strategy), str(strategy))


def _seeding_mix(sums: dict[int, dict]) -> str:
    counts: dict[str, int] = {}
    for s in sums.values():
        counts[s.get("seeding", "line")] = counts.get(s.get("seeding", "line"), 0) + 1
    return ", ".join(f"{k} {v}" for k, v in sorted(counts.items()))


def summaries(folder: str | Path, index: dict[str, Any], robot: Any) -> dict[int, dict]:
    """summarize() of every successful seed's trajectory, by seed."""
    from traj_gen.analysis import summarize, turning
    from traj_gen.analysis.time_cap import time_cap_use
    from traj_gen.trajectory import Trajectory

    out = {}
    for rec in index["seeds"]:
        if rec.get("success") and rec.get("file"):
            traj = Trajectory.load(Path(folder) / rec["file"])
            s = summarize(traj, robot)
            s["seeding"] = seeding_of(traj)
            cap = time_cap_use(traj)
            if cap is not None:
                s["time_cap"] = cap.as_dict()
            if "turn_system" in s:
                # analysis.turning reads request["turn_angle"] as psi *increasing*; our turns
                # are positive to the right (psi decreasing, tasks/turn.py). The final heading
                # is constrained to the target, so measure against the last sample instead.
                for which in ("system", "path"):
                    s[f"turn_{which}"] = turning.trajectory_turn(
                        traj, use_request=False, which=which).as_dict()
            out[rec["seed"]] = s
    return out


def _stats(values: list[float]) -> tuple[float, float, float]:
    """(mean, variance, std) with the population variance (ddof 0), nan when empty."""
    if not values:
        return math.nan, math.nan, math.nan
    arr = np.asarray(values, dtype=float)
    return float(arr.mean()), float(arr.var()), float(arr.std())


def _fmt(x: Any, digits: int = 2) -> str:
    if x is None:
        return "-"
    if isinstance(x, (list, tuple)):
        return " to ".join(_fmt(v, digits) for v in x)
    if isinstance(x, str):
        return x
    if not math.isfinite(float(x)):
        return "-"
    return f"{float(x):.{digits}f}"


def _seed_wall(index: dict[str, Any]) -> float:
    return float(sum(r.get("wall_time_s") or 0.0 for r in index["seeds"]))


def _foot_load_cell(summary: dict[str, Any] | None) -> str:
    """'left / right' window loads in % of m g T, '-' without them (failed seed)."""
    if not summary or "foot_load" not in summary:
        return "-"
    feet = summary["foot_load"]["feet"]
    return " / ".join(_fmt(100 * feet[f]["share"], 1) for f in sorted(feet))


def _seed_table(index: dict[str, Any], sums: dict[int, dict] | None = None) -> list[str]:
    sums = sums or {}
    loads = any("foot_load" in s for s in sums.values())
    head = "| seed | success | objective | duration [ms] | stages | iterations | wall [s] |"
    rule = "|---|---|---|---|---|---|---|"
    if loads:  # steady state: what each foot carries inside its own window
        head += " foot loads left / right [% m g T] |"
        rule += "---|"
    lines = [head + " note |", rule + "---|"]
    for r in index["seeds"]:
        stages = r.get("stages") or []
        iters: int | str = sum(int(s.get("iterations", 0)) for s in stages)
        coarse = r.get("coarse_start") or {}
        if coarse.get("used"):  # the stages the coarse mesh solved are not among `stages`
            iters = f"{iters} + {coarse['iterations']} at N = {coarse['nodes']}"
        note = "optimum" if r.get("optimum") else ""
        if r["seed"] in sums:
            note = f"{note}, seeded: {sums[r['seed']]['seeding']}".lstrip(", ")
        if r.get("resumed"):
            note = f"{note}, resumed".lstrip(", ")
        if not r.get("success"):
            note = (r.get("message") or ", ".join(r.get("failed_checks") or []))[:120]
            note = note.replace("|", "/")
        load = f" {_foot_load_cell(sums.get(r['seed']))} |" if loads else ""
        lines.append(f"| {r['seed']} | {'yes' if r.get('success') else 'no'} | "
                     f"{_fmt(r.get('objective'), 4)} | {_fmt(1e3 * r['duration_s']) if r.get('duration_s') else '-'} | "  # noqa: E501
                     f"{len(stages)} | {iters} | {_fmt(r.get('wall_time_s'), 1)} |{load} "
                     f"{note} |")
    return lines


def _stage_table(index: dict[str, Any]) -> list[str]:
    """The optimum's ladder, stage by stage (where the time goes)."""
    best = next((r for r in index["seeds"] if r.get("optimum")), None)
    if best is None:
        return []
    lines = [f"Ladder of the optimum (seed {best['seed']}):", "",
             "| stage | eps | objective | status | iterations | wall [s] |",
             "|---|---|---|---|---|---|"]
    for s in best.get("stages") or []:
        lines.append(f"| {s['index']} | {s['eps']:.0e} | {s['objective_name']} | {s['status']} "
                     f"| {s['iterations']} | {s['wall_time']:.1f} |")
    return lines


def _stats_table(sums: dict[int, dict], ref: dict[str, Any], is_turn: bool) -> list[str]:
    lines = ["| quantity | mean | variance [ms^2] | std [ms] | thesis mean | thesis 'variance' |",
             "|---|---|---|---|---|---|"]
    for label, key, scale in ROWS:
        mean, var, std = _stats([scale * s[key] for s in sums.values()])
        tk = THESIS_KEYS[key]
        lines.append(f"| {label} | {_fmt(mean)} | {_fmt(var)} | {_fmt(std)} | "
                     f"{_fmt(ref.get(f'{tk}_mean_ms'))} | {_fmt(ref.get(f'{tk}_var_ms'))} |")
    for label, key, scale, thesis in SHARE_ROWS:
        mean, _, std = _stats([scale * s[key] for s in sums.values()])
        lines.append(f"| {label} | {_fmt(mean)} | | {_fmt(std)} | {_fmt(ref.get(thesis))} | |")
    loaded = [s["foot_load"] for s in sums.values() if "foot_load" in s]
    if loaded:
        for foot in sorted(loaded[0]["feet"]):
            mean, _, std = _stats([100 * fl["feet"][foot]["share"] for fl in loaded])
            lines.append(f"| {foot.replace('_', ' ')} load in its window [% of m g T] | "
                         f"{_fmt(mean)} | | {_fmt(std)} | - | |")
        two = sum(bool(fl["two_footed"]) for fl in loaded)
        lines.append(f"| two-footed seeds (each foot >= {_fmt(100 * loaded[0]['min_share'], 0)}"
                     f" % of m g T) | {two} of {len(loaded)} | | | - | |")
    swings = [s["heading_swing"] for s in sums.values() if "heading_swing" in s]
    if swings:
        for side in ("min", "max"):
            mean, _, std = _stats([sw[f"{side}_deg"] for sw in swings])
            lines.append(f"| system heading swing from the apex, {side} [deg] | {_fmt(mean)} "
                         f"| | {_fmt(std)} | - | |")
    if is_turn:
        for which, key, tref in (("system", "overshoot_deg", "overshoot_deg"),
                                 ("system", "undershoot_deg", "undershoot_deg")):
            vals = [s[f"turn_{which}"][key] for s in sums.values() if f"turn_{which}" in s]
            mean, _, std = _stats(vals)
            thesis = ref.get(tref, ref.get(tref.replace("_deg", "_range_deg")))
            lines.append(f"| {which} heading {key.replace('_deg', '')} [deg] | {_fmt(mean)} | "
                         f"| {_fmt(std)} | {_fmt(thesis)} | |")
    return lines


def _optimum_lines(best: dict[str, Any]) -> list[str]:
    lines = [f"Optimum: average velocity {best['average_velocity']:.3f} m/s, mean speed "
             f"{best['mean_speed']:.3f} m/s, gait **{best['gait']}**, Froude "
             f"{best['froude']:.2f}, net rate {best['net_rate']:.2f} m/s^2."]
    if "periodicity" in best:
        p = best["periodicity"]
        lines.append(f"Periodicity (5.1): q gap {p['q_gap']:.1e} ({p['worst_q']}), dq gap "
                     f"{p['dq_gap']:.1e} ({p['worst_dq']}), phase closure {p['closure']:.1e}.")
    if "foot_load" in best:
        fl = best["foot_load"]
        parts = ", ".join(f"{f.replace('_', ' ')} {100 * v['share']:.1f} % "
                          f"({v['impulse_Ns']:.2f} N s)" for f, v in sorted(fl["feet"].items()))
        verdict = ("both feet carry the gait" if fl["two_footed"] else
                   "**one foot carries the gait**")
        imposed = (f"; imposed minimum {100 * fl['imposed_share']:.0f} % per foot"
                   if fl.get("imposed_share") else "; no minimum imposed (the thesis)")
        lines.append(f"Foot loads in their Figure 5.2 windows, of m g T = "
                     f"{fl['weight_impulse_Ns']:.2f} N s: {parts}; {verdict} (two-footed: "
                     f"each >= {100 * fl['min_share']:.0f} %){imposed}.")
    if "turn_system" in best:
        t, pth = best["turn_system"], best["turn_path"]
        lines.append(f"Turn: system heading {t['initial_deg']:.2f} -> {t['final_deg']:.2f} deg "
                     f"(overshoot {t['overshoot_deg']:.2f}, undershoot "
                     f"{t['undershoot_deg']:.2f}); path heading overshoot "
                     f"{pth['overshoot_deg']:.2f} deg, undershoot {pth['undershoot_deg']:.2f}.")
    return lines


def _min_impulse_note(req: dict[str, Any]) -> str:
    """The steady state's minimum foot impulse, when the request set one (not the thesis)."""
    share = (req.get("extras") or {}).get("min_foot_impulse_share")
    return f", min foot impulse {100 * float(share):.0f} % of m g T per window" if share else ""


def _prerequisite_line(p: dict[str, Any]) -> str:
    """One prerequisite of results.json: the runner records how it was resolved, the grid
    where it was found (or which experiment of the grid solved it)."""
    head = f"Prerequisite {p['task']} (apex state, problem {p.get('request_key', '-')}): "
    if "resolve_time_s" in p:
        solve = p.get("solve_time_s")
        return (head + f"seed {p.get('seed_used')}, resolved in {p['resolve_time_s']:.0f} s"
                + (f" (its solve took {solve:.0f} s)" if solve else "") + ".")
    if p.get("from_experiment"):
        return head + f"the optimum of experiment `{p['from_experiment']}` of the same grid."
    return head + f"read from `{p.get('found_at') or '-'}`."


def _thesis_ref(index: dict[str, Any], refs: dict[str, Any]) -> tuple[str | None, dict]:
    ref_key = (index.get("thesis") or {}).get("reference")
    return ref_key, (refs.get(ref_key, {}) if ref_key else {})


DIFFERS = 0.25  # |ours - thesis| / thesis above which the side-by-side table flags a cell


def _compare(values: list[float], thesis: Any) -> tuple[str, bool | None]:
    """``mean +- std (thesis)`` and whether the mean is within 25 % of the thesis (None: no
    reference or no value). ``thesis`` is a number, or a range [lo, hi] the text gives
    (within: inside [lo (1 - 25 %), hi (1 + 25 %)]); the cell is bold when it is not."""
    ref = None if thesis is None else f"({_fmt(thesis)})"
    if not values:
        return ("-" if ref is None else f"- {ref}"), None
    mean, _, std = _stats(values)
    cell = f"{_fmt(mean)} +- {_fmt(std)}"
    if thesis is None:
        return cell, None
    if isinstance(thesis, (list, tuple)):
        lo, hi = sorted(float(v) for v in thesis)
        within = lo * (1 - DIFFERS) <= mean <= hi * (1 + DIFFERS)
    else:
        within = thesis == 0 or abs(mean - thesis) / abs(thesis) <= DIFFERS
    return (f"{cell} {ref}" if within else f"**{cell}** {ref}"), within


def _side_cell(values: list[float], thesis: Any) -> str:
    """``mean +- std (thesis)``, flagged with ``**`` when the mean is > 25 % off the thesis."""
    return _compare(values, thesis)[0]


def _reference(ref: dict[str, Any], key: str) -> Any:
    """The thesis's value for ``key``: a number (``key``), else the range its text gives
    (``<key>`` with ``_pct`` / ``_deg`` / ``_m_s2`` read as ``_range_...``)."""
    if key in ref:
        return ref[key]
    stem, _, unit = key.rpartition("_")
    return ref.get(f"{stem}_range_{unit}")


def _rate_reference(index: dict[str, Any], refs: dict[str, Any]) -> Any:
    task = (index.get("request") or {}).get("task")
    if task == "acceleration":
        return (refs.get("acceleration") or {}).get("acceleration_rate_range_m_s2")
    if task == "deceleration":
        return (refs.get("deceleration") or {}).get("deceleration_rate_range_m_s2")
    return None


# The side-by-side columns that count towards "within 25 %", in the table's order.
COUNTED_COLUMNS = ("duration", "air", "contact", "slip", "slip share", "overshoot",
                   "undershoot", "rate")
SURFACES = {1.0: "the sticky surface, our reading of Chapters 5 and 6 (the main table)",
            0.2: "the slippery surface"}


def side_by_side(loaded: list[tuple[dict[str, Any], dict[int, dict]]],
                 refs: dict[str, Any]) -> list[str]:
    """One table per surface (mu), one row per experiment: seeds solved of tried and the
    Table 6.1 / 6.2 columns, ours (mean +- std over the solved seeds) with the thesis's value
    in brackets, and how many of the compared cells are within 25 % of the thesis."""
    lines = ["## Side by side with the thesis", "",
             "Ours: mean +- std (population) over the solved seeds; the thesis's mean in "
             "brackets, or the range its text gives; **bold**: more than "
             f"{100 * DIFFERS:.0f} % off the thesis (outside the range widened by "
             f"{100 * DIFFERS:.0f} %; the experiment's notes say why, or what was tried). "
             "Times in ms. The thesis states no mu for Chapters 5 and 6; mu 1.0, Chapter 4's "
             "sticky surface, is our reading of it (the friction budget below: at mu 0.2 no "
             "turn can be as short as the thesis's).", "",
             "The last two columns count contact by the forces alone (a foot is in contact "
             "when loaded, without the 1 cm band; docs/analysis.md), against the same thesis "
             "columns. Undershoot is the left turns' initial turn the wrong way (Section "
             "6.3.3); rate is the acceleration's or deceleration's net rate (Section 5.2.2).", "",
             "Seeds are seeded by the random line (`line`, the thesis's random start) or, "
             "since 2026-12-18, the turns by their apex's gait (`gait`; "
             "docs/formulation.md, \"Seeding\"); the count of each is beside the seeds.", ""]
    header = ["| experiment | seeds solved / tried | duration | air | contact | slip | "
              "slip share [% of contact] | overshoot [deg] | undershoot [deg] | "
              "rate [m/s^2] | contact by load | slip share by load [% of loaded time] |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    by_mu: dict[float, list] = {}
    for index, sums in loaded:
        by_mu.setdefault(float((index.get("request") or {}).get("mu", 0.2)), []).append(
            (index, sums))
    for mu in sorted(by_mu, reverse=True):
        rows: list[str] = []
        per_column: list[list[bool]] = [[] for _ in COUNTED_COLUMNS]
        for index, sums in by_mu[mu]:
            _, ref = _thesis_ref(index, refs)
            seeds = list(sums.values())
            turns = [s["turn_system"] for s in seeds if "turn_system" in s]
            compared = [_compare([1e3 * s[key] for s in seeds],
                                 ref.get(f"{THESIS_KEYS[key]}_mean_ms")) for _, key, _ in ROWS]
            compared.append(_compare([100 * s["slip_share_of_contact"] for s in seeds],
                                     _reference(ref, "slip_share_of_contact_pct")))
            compared.append(_compare([t["overshoot_deg"] for t in turns],
                                     _reference(ref, "overshoot_deg")) if turns else ("-", None))
            compared.append(_compare([t["undershoot_deg"] for t in turns],
                                     _reference(ref, "undershoot_deg")) if turns else ("-", None))
            rate_ref = _rate_reference(index, refs)
            compared.append(_compare([abs(s["net_rate"]) for s in seeds], rate_ref)
                            if rate_ref is not None else ("-", None))
            compared.append(_compare([1e3 * s["loaded_time"] for s in seeds],
                                     ref.get("contact_mean_ms")))
            compared.append(_compare([100 * s["slip_share_of_load"] for s in seeds],
                                     _reference(ref, "slip_share_of_contact_pct")))
            for column, (_, v) in zip(per_column, compared[:-2], strict=True):
                if v is not None:
                    column.append(v)
            mix = f" ({_seeding_mix(sums)})" if sums else ""
            rows.append(f"| {index['experiment']} | {index['success_count']} / "
                        f"{index['seed_count']}{mix} | "
                        + " | ".join(c for c, _ in compared) + " |")
        name = SURFACES.get(mu, "")
        lines += [f"### mu = {mu:g}" + (f": {name}" if name else ""), "",
                  f"Within 25 % of the thesis: {sum(map(sum, per_column))} of "
                  f"{sum(map(len, per_column))} compared "
                  "cells (the two by-load columns not counted: they restate contact and slip "
                  "share). Per column: " + "; ".join(
                      f"{name} {sum(v)} of {len(v)}" for name, v in zip(
                          COUNTED_COLUMNS, per_column, strict=True) if v) + ".",
                  "", *header, *rows, ""]
    return lines


def _seeds_with(loaded: list[tuple[dict[str, Any], dict[int, dict]]], key: str,
                tasks: tuple[str, ...]
                ) -> Iterator[tuple[dict[str, Any], list[dict[str, Any]]]]:
    """Per experiment of one of ``tasks`` with any: (its index, the summaries of its seeds
    that have ``key``)."""
    for index, sums in loaded:
        seeds = [s for s in sums.values() if key in s]
        if seeds and index["request"].get("task") in tasks:
            yield index, seeds


def _turn_summaries(loaded: list[tuple[dict[str, Any], dict[int, dict]]],
                    refs: dict[str, Any], key: str
                    ) -> Iterator[tuple[dict[str, Any], list[dict[str, Any]], Any]]:
    """Per turn experiment with any: (its index, its seeds' ``key`` summaries, the thesis's
    mean duration or None)."""
    for index, seeds in _seeds_with(loaded, key, ("turn",)):
        yield (index, [s[key] for s in seeds],
               _thesis_ref(index, refs)[1].get("duration_mean_ms"))


def friction_table(loaded: list[tuple[dict[str, Any], dict[int, dict]]],
                   refs: dict[str, Any]) -> list[str]:
    """The turns' durations against the shortest one friction allows (analysis.turning,
    the friction budget), and the mu the thesis's duration would need for the same
    momentum change."""
    turns = list(_turn_summaries(loaded, refs, "friction_budget"))
    if not turns:
        return []
    lines = ["## Turn durations against friction", "",
             "A turn from apex to rotated apex changes the horizontal momentum of the centre of "
             "mass by a fixed amount, and Coulomb friction supplies at most mu m g per second "
             "of it (the vertical impulse is m g T, start and end being the same apex). So no "
             "trajectory of the task is shorter than T_min = |J_xy| / (mu m g), J_xy the "
             "horizontal ground impulse (docs/analysis.md, \"The friction budget\"). The last "
             "column is the mu that the thesis's mean duration needs for the same momentum "
             "change. Times in ms.", "",
             "| experiment | mu | seeds | duration | friction-limited minimum T_min | "
             "friction used [% of mu J_z] | thesis duration | mu the thesis's duration needs |",
             "|---|---|---|---|---|---|---|---|"]
    for index, budgets, thesis in turns:
        needs = [b["horizontal_impulse"] / (b["weight"] * 1e-3 * thesis) for b in budgets] \
            if thesis else []
        lines.append(
            f"| {index['experiment']} | {index['request']['mu']:g} | {len(budgets)} | "
            f"{_side_cell([1e3 * b['duration'] for b in budgets], None)} | "
            f"{_side_cell([1e3 * b['min_duration'] for b in budgets], None)} | "
            f"{_side_cell([100 * b['utilization'] for b in budgets], None)} | "
            f"{_fmt(thesis)} | {_side_cell(needs, None) if needs else '-'} |")
    return [*lines, ""]


def _cap_cells(index: dict[str, Any], caps: list[dict[str, Any]]) -> str:
    """A time-cap row's first cells: experiment, mu, seeds and the stage durations."""
    return (f"| {index['experiment']} | {index['request']['mu']:g} | {len(caps)} | "
            f"{_side_cell([1e3 * c['min_time'] for c in caps], None)} | "
            f"{_side_cell([1e3 * c['first_torque'] for c in caps], None)} | "
            f"{sum(c['first_torque_at_cap'] for c in caps)} of {len(caps)} | "
            f"{_side_cell([1e3 * c['final'] for c in caps], None)} | "
            f"{_side_cell([c['stretch'] for c in caps], None)}")


def time_cap_table(loaded: list[tuple[dict[str, Any], dict[int, dict]]],
                   refs: dict[str, Any]) -> list[str]:
    """The turns' durations through the ladder (analysis.time_cap): the last minimum-time
    stage's, the first torque stage's against its cap, the final one, and the thesis's
    duration over our minimum-time stage's."""
    turns = list(_turn_summaries(loaded, refs, "time_cap"))
    if not turns:
        return []
    lines = ["## The time cap and the turns' durations", "",
             "The minimum-time stages (J_time, eps 100 and 10) find the shortest turn the "
             "relaxed problem allows; from eps 1 the torque stages may last up to 2 T_max, "
             "T_max the previous stage's duration (3.39). A first torque stage that ends at "
             "its cap (within 0.2 %) wanted a longer turn than the cap let it have, and the "
             "cap grows with each stage after it (docs/analysis.md, \"The time cap\"). Times "
             "in ms; \"stretch\": the final duration over the last minimum-time stage's.", "",
             "| experiment | mu | seeds | last minimum-time stage | first torque stage | "
             "seeds at its cap | final duration | stretch | thesis duration | thesis over "
             "our minimum-time stage |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for index, caps, thesis in turns:
        over = [thesis / (1e3 * c["min_time"]) for c in caps] if thesis else []
        lines.append(f"{_cap_cells(index, caps)} | "
                     f"{_fmt(thesis)} | {_side_cell(over, None) if over else '-'} |")
    return [*lines, ""]


def rate_cap_table(loaded: list[tuple[dict[str, Any], dict[int, dict]]],
                   refs: dict[str, Any]) -> list[str]:
    """The accelerations' and decelerations' durations through the ladder, as the turns'
    (time_cap_table), with their friction budget and the thesis's rates as durations of the
    same speed change."""
    rows = list(_seeds_with(loaded, "time_cap", ("acceleration", "deceleration")))
    if not rows:
        return []
    lines = ["## The time cap and the rates of acceleration and deceleration", "",
             "The same stages as the turns' above, for a speed change between rest and the "
             "apex of a gait. The friction budget is the turns' too: the horizontal ground "
             "impulse over mu m g is the shortest such change friction allows. The last "
             "column is the thesis's range of rates (Section 5.2.2) as durations of a change "
             "between rest and the experiment's target speed. Times in ms.", "",
             "| experiment | mu | seeds | last minimum-time stage | first torque stage | "
             "seeds at its cap | final duration | stretch | friction-limited minimum T_min "
             "| friction used [% of mu J_z] | net rate [m/s^2] | the thesis's rates as "
             "durations |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for index, seeds in rows:
        caps = [s["time_cap"] for s in seeds]
        budgets = [s["friction_budget"] for s in seeds if "friction_budget" in s]
        rate = _rate_reference(index, refs)
        speed = float(index["request"].get("target_speed") or 0.0)
        thesis = (f"{1e3 * speed / max(rate):.0f}-{1e3 * speed / min(rate):.0f}"
                  if rate and speed > 0 else "-")
        lines.append(
            f"{_cap_cells(index, caps)} | "
            f"{_side_cell([1e3 * b['min_duration'] for b in budgets], None)} | "
            f"{_side_cell([100 * b['utilization'] for b in budgets], None)} | "
            f"{_side_cell([abs(s['net_rate']) for s in seeds], None)} | {thesis} |")
    return [*lines, ""]


def _swing_height(req: dict[str, Any]) -> float:
    from traj_gen.tasks.steady_state import SteadyStateParams

    default = SteadyStateParams.swing_height
    return float((req.get("extras") or {}).get("swing_height", default))


def figure_5_4(loaded: list[tuple[dict[str, Any], dict[int, dict]]],
               refs: dict[str, Any]) -> list[str]:
    """Figure 5.4's claim, row by row: the steady states with and without (5.2) at each
    speed, walk or run (a flight phase, analysis.gait) on every solved seed, with the
    Froude number, beside the gait the thesis reports for that column and speed."""
    steady = [(i, s) for i, s in loaded if i["request"].get("task") == "steady-state"]
    if not steady:
        return []
    lines = ["## Figure 5.4: walk or run", "",
             "A gait is a run when it has a flight phase (no foot in contact, contact = "
             "loaded or foot <= 1 cm); the thesis's left column is with (5.2) (the swing foot "
             "5 cm above the ground, which forces flight), its right column without. Its "
             "reading: walks at 0.5 and 1 m/s, runs at 2 and 4 m/s without (5.2), runs at "
             "every speed with it; walk-run transition at Fr ~ 0.5 (v ~ 1.42 m/s). Froude "
             "number v^2 / (g l), l = leg length (docs/analysis.md).", "",
             "A second reading uses the forces alone (flight = no foot loaded): an unloaded "
             "foot skimming within the 1 cm band makes a walk by the first reading that is "
             "airborne by load.", "",
             "| experiment | v [m/s] | (5.2) | seeds solved / tried | ours: gait per seed | "
             "ours: the optimum (lowest J) | Froude | air share [% of the period] | thesis | "
             "agrees (seeds) | by load alone: gait per seed | no foot loaded [% of the "
             "period] |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for index, sums in sorted(steady, key=lambda x: (_swing_height(x[0]["request"]) > 0,
                                                     x[0]["request"]["target_speed"])):
        req = index["request"]
        with_52 = _swing_height(req) > 0
        _, ref = _thesis_ref(index, refs)
        thesis = ref.get("gait_with_5_2" if with_52 else "gait_without_5_2")
        gaits = [sums[k]["gait"] for k in sorted(sums)]
        best = index.get("optimum_seed")
        optimum = f"{sums[best]['gait']} (seed {best})" if best in sums else "-"
        froude = [s["froude"] for s in sums.values()]
        air = [100 * s["air_time"] / s["duration"] for s in sums.values() if s["duration"]]
        by_load = [sums[k]["gait_by_load"] for k in sorted(sums)]
        unloaded = [100 * s["unloaded_share"] for s in sums.values()]
        agrees = "-" if not gaits or thesis is None else (
            "yes" if all(g == thesis for g in gaits) else
            f"**no** ({sum(g == thesis for g in gaits)} of {len(gaits)})")
        label = (f"{100 * _swing_height(req):.0f} cm" if with_52 else "without") \
            + _min_impulse_note(req).replace(", min foot impulse", ", min impulse")
        lines.append(f"| {index['experiment']} | {req['target_speed']:g} | {label} | "
                     f"{index['success_count']} / {index['seed_count']} | "
                     f"{', '.join(gaits) or '-'} | {optimum} | "
                     f"{_side_cell(froude, None) if froude else '-'} | "
                     f"{_side_cell(air, None) if air else '-'} | {thesis or '-'} | {agrees} | "
                     f"{', '.join(by_load) or '-'} | "
                     f"{_side_cell(unloaded, None) if unloaded else '-'} |")
    return [*lines, ""]


def experiment_section(folder: str | Path, index: dict[str, Any], sums: dict[int, dict],
                       out_md: Path, robot: Any, plots: bool,
                       refs: dict[str, Any]) -> list[str]:
    folder = Path(folder)
    req = index["request"]
    ref_key, ref = _thesis_ref(index, refs)
    is_turn = req.get("task") == "turn"
    lines = [f"## {index['experiment']}", "",
             f"Task `{req['task']}`, v = {req.get('target_speed')} m/s, turn "
             f"{req.get('turn_angle', 0)} deg, N = {req['nodes']}, T = "
             f"{(req.get('extras') or {}).get('horizon', '-')} s, {req['friction']} mu = "
             f"{req['mu']}, final eps = {req['final_eps']:g}"
             + _min_impulse_note(req) + f"; preset `{index.get('preset')}`; "
             f"thesis {(index.get('thesis') or {}).get('section', '-')}.", "",
             f"**{index['success_count']} of {index['seed_count']} seeds succeeded** "
             f"(ladder to final eps and independent verification). Sum of the seeds' solve "
             f"times {_seed_wall(index):.0f} s; this run of the runner took "
             f"{index['wall_time_s']:.0f} s with {index['workers']} worker(s) on "
             f"{index['machine']['cpus']} shared cores"
             + (" (seeds marked resumed were solved by an earlier, interrupted run and read "
                "back; their wall time is the planner's own)" if any(
                    r.get("resumed") for r in index["seeds"]) else "") + ".", ""]
    for p in index.get("prerequisites") or []:
        lines.append(_prerequisite_line(p))
    lines += ["", *_seed_table(index, sums), "", *_stage_table(index), ""]
    if sums:
        lines += [f"Statistics over the {len(sums)} successful seeds (population variance):",
                  "", *_stats_table(sums, ref, is_turn), ""]
        best_seed = index.get("optimum_seed")
        if best_seed in sums:
            lines += [*_optimum_lines(sums[best_seed]), ""]
    if ref:
        lines += [f"Thesis reference `{ref_key}` ({ref.get('source', '')})"
                  + (f": {ref['note']}" if ref.get("note") else "."), ""]
    else:
        lines += ["The thesis gives no numbers for this experiment.", ""]
    if plots and index.get("optimum_file"):
        lines += _plots(folder / index["optimum_file"], out_md, index["experiment"], robot)
    return lines


def stitched_section(folder: str | Path, out_md: Path) -> list[str]:
    """A stitched long-horizon folder (experiments/stitched_runs.py): its segments, joins,
    the sliding-mass fit of its speed (Chapter 5, Figure 5.8), its figures and animation."""
    from traj_gen.experiments.stitched_runs import INDEX

    folder = Path(folder)
    rec = json.loads((folder / INDEX).read_text())
    summary = rec["summary"]
    lines = [f"## {folder.name}", "",
             f"Stitched by `traj-gen stitch` (traj_gen/experiments/stitched_runs.py) from "
             f"{len(rec['segments'])} experiments (each one's optimum; a steady state the seed "
             "its neighbours' apex came from), "
             f"{1e3 * rec['duration_s']:.0f} ms in all; "
             f"largest state gap at a join {max(rec['join_gaps'], default=0.0):.1e} "
             f"(tolerance {rec['join_tolerance']:g}).", "",
             "| segment | experiment | seed | picked as | duration [ms] | verified |",
             "|---|---|---|---|---|---|"]
    for i, seg in enumerate(rec["segments"]):
        lines.append(f"| {i} ({seg['task']}) | {Path(seg['folder']).name} | {seg['seed']} | "
                     f"{seg.get('picked', 'optimum')} | {1e3 * seg['duration_s']:.1f} | "
                     f"{'yes' if seg['verified'] else '**no**'} |")
    fit = summary.get("sliding_mass")
    if fit:
        lines += ["", "Sliding-mass (bang-coast-bang) fit of the horizontal base speed (5.7), "
                  "time-weighted least squares (docs/analysis.md): accelerate at "
                  f"a1 = {fit['a_accel']:.2f} m/s^2 until {fit['t_accel_end']:.2f} s (to "
                  f"{fit['v_top']:.2f} m/s), coast, brake at a2 = {fit['a_decel']:.2f} m/s^2 "
                  f"from {fit['t_decel_start']:.2f} s (to {fit['v_end']:.2f} m/s); "
                  f"R^2 = {fit['r_squared']:.3f}, RMSE {fit['rmse']:.3f} m/s."]
    turn = summary.get("turn_system")
    if turn:
        window = summary.get("turn_window")
        start = (thesis_reference().get("long_horizon_2.0_turn45") or {}).get("turn_start_s")
        span = "" if window is None else (
            f", measured over the turn segment at {window[0]:.2f}-{window[1]:.2f} s"
            + (f"; the thesis's turn starts at {start:.2f} s" if start is not None else ""))
        lines += ["", f"System heading {turn['initial_deg']:.1f} -> {turn['final_deg']:.1f} deg "
                  f"(overshoot {turn['overshoot_deg']:.1f}, undershoot "
                  f"{turn['undershoot_deg']:.1f} deg{span})."]
    lines += ["", "Figures:", ""]
    for label, rel in rec["figures"].items():
        path = (folder / rel).relative_to(out_md.parent)
        lines.append(f"![{folder.name} {label}]({path.as_posix()})")
    return [*lines, ""]


def _plots(traj_file: Path, out_md: Path, name: str, robot: Any) -> list[str]:
    from traj_gen.analysis.plots import plot_all
    from traj_gen.trajectory import Trajectory

    fig_dir = out_md.parent / f"{out_md.stem}_figures" / name
    fig_dir.mkdir(parents=True, exist_ok=True)
    paths = plot_all(Trajectory.load(traj_file), robot, fig_dir)
    lines = ["Figures of the optimum:", ""]
    for label, path in paths.items():
        rel = Path(path).relative_to(out_md.parent)
        lines.append(f"![{name} {label}]({rel.as_posix()})")
    return [*lines, ""]


def write_report(folders: list[str | Path], out: str | Path, *, plots: bool = True,
                 command: str = "") -> Path:
    """Write the markdown report of ``folders`` to ``out``; return its path."""
    from traj_gen.model import load_robot

    out_md = Path(out)
    out_md.parent.mkdir(parents=True, exist_ok=True)
    refs = thesis_reference()
    robots: dict[str, Any] = {}
    lines = ["# Biped experiments: thesis Chapters 5 and 6", "",
             "Written by `traj-gen report` (traj_gen/experiments/report.py)"
             + (f": `{command}`" if command else "") + ".",
             "Durations, air, contact and slip times use the analysis layer's definitions "
             "(docs/analysis.md: contact = loaded or foot <= 1 cm; slip = loaded and foot "
             "speed > 0.05 m/s). Thesis numbers: config/thesis_reference.yaml. The thesis "
             "prints its variance rows in ms without saying whether they are variances or "
             "standard deviations; both are given here.", ""]
    from traj_gen.experiments.speed_profiles import speed_profiles_section
    from traj_gen.experiments.stitched_runs import INDEX

    loaded, sections, stitched = [], [], []
    for folder in folders:
        if (Path(folder) / INDEX).is_file():
            sections += stitched_section(folder, out_md)
            stitched.append(folder)
            continue
        index = load_results(folder)
        robot_name = index["request"]["robot"]
        robot = robots.setdefault(robot_name, load_robot(robot_name))
        sums = summaries(folder, index, robot)
        loaded.append((index, sums))
        sections += experiment_section(folder, index, sums, out_md, robot, plots, refs)
    lines += side_by_side(loaded, refs) + friction_table(loaded, refs) \
        + time_cap_table(loaded, refs) + rate_cap_table(loaded, refs) \
        + figure_5_4(loaded, refs) \
        + speed_profiles_section(stitched, out_md, refs, plots=plots) + sections
    out_md.write_text("\n".join(lines).rstrip() + "\n")
    return out_md
