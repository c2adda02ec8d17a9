"""How a neighbour start enters its last stage, probed two ways.

    python -m bench.probes.neighbour_entry hop --variants base monotone lbfgs enter1e-2
        [--seeds 0 1] [--cache DIR] [--cases hop_mu0.5_from_mu1.0] [--limit S]
        [--violations]
    python -m bench.probes.neighbour_entry again --turns right45 left90 --points CACHE_DIR

hop: the monopod hop at N = 50 across surfaces (bench.neighbour_starts's hop cases: 0.2 from
    1.0 and back, 0.5 from either), each case planned in this process from the same
    neighbour start (its recorded step included) once per variant of the first stage from
    the neighbour: ``base`` (config/solver.yaml's stage_options.neighbour), ``monotone``
    (its mu_strategy monotone), ``lbfgs`` (its hessian_approximation limited-memory),
    ``enter1e-2`` (the ladder entered at eps 1e-2, three stages, instead of 1e-4), and
    ``fixed-contact``: the neighbour's contact modes fixed, so that only the friction
    complementarities are left (a node and foot in flight, its summed gap above 1 mm and
    its normal force below 1e-3 BW: the normal force fixed at 0; in stance, the reverse:
    the gap fixed at 0; either way its contact complementarity dropped), one leg from the
    neighbour (no recorded step). More Ipopt options of that stage: ``probing`` and
    ``loqo`` (its mu_oracle), ``push1e-3`` (warm_start_bound_push and
    warm_start_slack_bound_push 1e-3), ``monotone1e-3`` (monotone from mu_init 1e-3),
    ``mumax1e-4`` (mu_max 1e-4). Other starts, where the neighbour's surface breaks the
    friction constraints (--violations): ``samples`` (written from its samples, not its
    solver point), ``clip`` (the tangential force cut into the new cone at each loaded
    node where it lies outside, so that the dynamics break instead of the cone), ``stick``
    (the slip speed set to 0 wherever the new slack times it breaks the friction
    complementarity, so that the foot-velocity equations break instead), and, as a
    control, ``unloaded0`` (the start as shipped, but the tangential force of each node
    without a normal force set to 0, where the neighbour left at most 1e-9 BW). The random-seed
    hops are cached in ``--cache`` for the next run; ``--limit``: a time limit per plan.
    ``--violations``: first, per case, each constraint block the written start breaks by
    more than 1e-6: its worst violation and how many of its rows break.
again: the turns of the leave-one-out (bench.neighbour_starts turns) answered as the planner
    answers them, then their final stage solved again from the answer itself, up to three
    times while J falls by more than 0.5 %: does a second solve of the last stage lower the
    J of a neighbour start's answer?
One line of JSON per plan: the case, the variant or pass, iterations per stage, wall s, J,
the random-seed optimum, where the time went before and around the ladder (the
trajectory's ``request["timings"]``) and the load.
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import os
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import replace
from pathlib import Path
from typing import Any

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import pyomo.environ as pe

from bench.neighbour_starts import hop_request, random_hop, turn_cases
from traj_gen.io.library import Library
from traj_gen.optimize.backends import ModelIndex, get_backend
from traj_gen.optimize.contact import gap_node
from traj_gen.optimize.extract import extract_trajectory
from traj_gen.optimize.friction import FORCE_ACTIVE, ConeFriction, node_forces
from traj_gen.optimize.ladder import LadderConfig, enter_at, run_ladder
from traj_gen.optimize.problem_size import problem_size
from traj_gen.optimize.seeding import set_within_bounds
from traj_gen.optimize.trajectory_start import write_trajectory
from traj_gen.planning.built_problems import build_problem
from traj_gen.planning.neighbours import NeighbourRule
from traj_gen.planning.planner import (
    NeighbourStart,
    PlannerSettings,
    plan,
    solved_record,
    verify,
)
from traj_gen.planning.prerequisites import record
from traj_gen.planning.serve import _starts, serve
from traj_gen.request import PlanRequest
from traj_gen.trajectory import Trajectory

STAGE_OPTIONS = {"monotone": {"mu_strategy": "monotone"},
                 "lbfgs": {"hessian_approximation": "limited-memory"},
                 "probing": {"mu_oracle": "probing"}, "loqo": {"mu_oracle": "loqo"},
                 "push1e-3": {"warm_start_bound_push": 1e-3,
                              "warm_start_slack_bound_push": 1e-3},
                 "monotone1e-3": {"mu_strategy": "monotone", "mu_init": 1e-3},
                 "mumax1e-4": {"mu_max": 1e-4}}
STARTS = ("samples", "clip", "stick", "unloaded0")
VARIANTS = ("base", *STAGE_OPTIONS, "enter1e-2", "fixed-contact", *STARTS)
GAP_M, FORCE_BW = 1e-3, 1e-3  # fixed-contact: a mode is taken as clear beyond these
HOP_FINAL_EPS = 1e-4  # stick: the complementarity's bound in the hop's last stage
PAIRS = ((0.2, 1.0), (1.0, 0.2), (0.5, 0.2), (0.5, 1.0))  # (request mu, neighbour mu)


def _variant(name: str) -> tuple[PlannerSettings, float]:
    """The hop's settings with the variant's first stage, and the eps it enters at."""
    settings = PlannerSettings.load(robot="monopod", task="monopod-hop")
    options = {k: dict(v) for k, v in settings.ladder.stage_options.items()}
    extra = STAGE_OPTIONS.get(name, {})
    options["neighbour"] = {**options.get("neighbour", {}), **extra}
    settings.ladder = replace(settings.ladder, stage_options=options)
    return settings, 1e-2 if name == "enter1e-2" else NeighbourRule.load().enter_eps


def _outcome(run: Any, *args: Any, **kwargs: Any) -> dict[str, Any]:
    """run(*args, **kwargs), a Trajectory, timed: its row (the trajectory kept in it)."""
    t0 = time.monotonic()
    try:
        traj = run(*args, **kwargs)
    except Exception as exc:  # a failed variant is a result too
        return {"failed": str(exc)[:200], "wall_s": round(time.monotonic() - t0, 1)}
    return {"wall_s": round(time.monotonic() - t0, 1),
            "iterations": [int(s.iterations) for s in traj.stages],
            "J": round(float(traj.stages[-1].objective), 4),
            "verified": bool(traj.verification.get("passed")),
            "timings": {k: round(float(v), 2)
                        for k, v in (traj.request.get("timings") or {}).items()},
            "trajectory": traj}


def _print(row: dict[str, Any]) -> None:
    row.pop("trajectory", None)
    print(json.dumps({**row, "load": round(os.getloadavg()[0], 1)}), flush=True)


def _clipped_forces(self: ConeFriction, problem: Any, unloaded: bool = False) -> None:
    """ConeFriction.write_forces with each loaded node's tangential GRF cut into this mu's
    cone (``unloaded``: instead, the tangential GRF of every node without a normal force
    set to 0, where the neighbour left at most 1e-9 BW)."""
    m, mu = problem.m, problem.spec.mu
    for n, f, (lx, ly, lz) in node_forces(problem):
        lt = math.hypot(lx, ly)
        if lt > 0.0 and ((lz <= 0.0) if unloaded else (lz > 0.0 and lt > mu * lz)):
            scale = mu * max(lz, 0.0) / lt
            lx, ly, lt = lx * scale, ly * scale, lt * scale
            set_within_bounds(m.grf[n, f, 0], lx)
            set_within_bounds(m.grf[n, f, 1], ly)
        set_within_bounds(m.fr_lt[n, f], lt)
        if lt > FORCE_ACTIVE:
            set_within_bounds(m.fr_th[n, f], math.atan2(ly, lx))
        set_within_bounds(m.fr_fs[n, f], mu * lz - lt)


_WRITE_FORCES = ConeFriction.write_forces


def _sticking_forces(self: ConeFriction, problem: Any) -> None:
    """ConeFriction.write_forces, then the slip speed 0 wherever the new slack times it
    breaks the friction complementarity."""
    _WRITE_FORCES(self, problem)
    m = problem.m
    for n in m.N:
        for f in m.F:
            if pe.value(m.compl_friction[n, f].body) > HOP_FINAL_EPS:
                set_within_bounds(m.fr_sv[n, f], 0.0)


@contextmanager
def _start_written(name: str) -> Iterator[None]:
    """The cone's forces written the ``clip`` or ``stick`` way inside the block."""
    writer = {"clip": _clipped_forces, "stick": _sticking_forces,
              "unloaded0": lambda self, problem: _clipped_forces(self, problem, True)
              }.get(name)
    if writer is not None:
        ConeFriction.write_forces = writer  # type: ignore[method-assign]
    try:
        yield
    finally:
        ConeFriction.write_forces = _WRITE_FORCES  # type: ignore[method-assign]


def _without_point(traj: Trajectory) -> Trajectory:
    out = copy.copy(traj)
    out.point = None
    return out


def start_violations(request: PlanRequest, neighbour: Trajectory) -> dict[str, Any]:
    """Each constraint block the neighbour's written start breaks by more than 1e-6 in
    ``request``'s last stage: {block: [worst violation, rows broken]}."""
    problem, _task, _params = build_problem(request)
    duration = float(neighbour.node_times[-1] - neighbour.node_times[0])
    problem.set_stage(request.final_eps, 0.0, 1.0, 2.0 * duration)
    write_trajectory(problem, neighbour)
    broken: dict[str, list[float]] = {}
    for con in problem.m.component_data_objects(pe.Constraint, active=True):
        body = pe.value(con.body)
        low = pe.value(con.lower) - body if con.has_lb() else 0.0
        high = body - pe.value(con.upper) if con.has_ub() else 0.0
        worst = max(low, high)
        if worst > 1e-6:
            row = broken.setdefault(con.parent_component().name, [0.0, 0])
            row[0], row[1] = max(row[0], worst), row[1] + 1
    return {k: [float(f"{v:.3g}"), n] for k, (v, n) in broken.items()}


def _fix_contact(problem: Any) -> dict[str, int]:
    """The neighbour's clear contact modes fixed in ``problem`` (module docstring)."""
    m = problem.m
    modes = {"flight": 0, "stance": 0, "left free": 0}
    for n in m.N:
        for f in m.F:
            g = gap_node(problem, n)
            gap = sum(pe.value(m.rho[g, j, f]) for j in m.J)
            force = pe.value(m.grf[n, f, 2])
            if gap > GAP_M and force < FORCE_BW:
                m.grf[n, f, 2].fix(0.0)
                modes["flight"] += 1
            elif force > FORCE_BW and gap < GAP_M:
                for j in m.J:
                    m.rho[g, j, f].fix(0.0)
                modes["stance"] += 1
            else:
                modes["left free"] += 1
                continue
            m.compl_contact[n, f].deactivate()
    return modes


def _fixed_contact_plan(request: PlanRequest, neighbour: Trajectory,
                        settings: PlannerSettings) -> Trajectory:
    """The last stage from ``neighbour`` with its contact modes fixed, verified."""
    cfg = LadderConfig(**{**settings.ladder.__dict__, "final_eps": request.final_eps})
    problem, task, params = build_problem(request)
    backend = get_backend(request.backend)
    write_trajectory(problem, neighbour)
    modes = _fix_contact(problem)
    index = ModelIndex.build(problem.m)
    backend.prepare(problem.m, index)
    deadline = time.monotonic() + request.time_limit if request.time_limit > 0 else None
    result = run_ladder(problem, backend, cfg, stages=enter_at(cfg, request.final_eps),
                        seed=None, deadline=deadline)
    if not result.success:
        raise RuntimeError(f"{result.message} (modes fixed: {modes})")
    record = {**solved_record(request, problem, params, result.fallbacks, {}),
              "seed_used": None, "fixed_modes": modes}
    traj = extract_trajectory(problem, task.name, record, result.stages,
                              dict(problem_size(problem.m, index)))
    traj.verification = verify(traj, problem, task, params, request, cfg, settings)
    return traj


def hop(variants: list[str], seeds: list[int], cache: Path, cases: list[str],
        limit: float, violations: bool = False) -> None:
    rule = NeighbourRule.load()
    for seed in seeds:
        solved = {mu: random_hop(mu, seed, cache) for mu in (0.2, 0.5, 1.0)}
        for mu, source in PAIRS:
            if cases and f"hop_mu{mu}_from_mu{source}" not in cases:
                continue
            lib = Library(tempfile.mkdtemp(prefix="neighbour-entry-"))
            record(lib, solved[source], hop_request(source, seed))
            starts, _why = _starts(hop_request(mu, seed), lib, rule)
            request = replace(hop_request(mu, seed), time_limit=limit)
            if violations:
                _print({"case": f"hop_mu{mu}_from_mu{source}_seed{seed}", "variant": "start",
                        "broken": start_violations(request, solved[source])})
            for name in variants:
                settings, enter = _variant(name)
                if name == "fixed-contact":
                    row = _outcome(_fixed_contact_plan, request, solved[source], settings)
                    _print({"case": f"hop_mu{mu}_from_mu{source}_seed{seed}", "variant": name,
                            **row, "J_random_seed": round(float(
                                solved[mu].stages[-1].objective), 4)})
                    continue
                start = replace(starts[0], enter_eps=enter)
                if name == "samples":
                    start = replace(start, trajectory=_without_point(start.trajectory))
                with _start_written(name):
                    row = _outcome(plan, request, start=start, settings=settings)
                _print({"case": f"hop_mu{mu}_from_mu{source}_seed{seed}", "variant": name,
                        **row, "J_random_seed": round(float(solved[mu].stages[-1].objective), 4)})


def _answer(request: PlanRequest, lib: Library) -> Trajectory:
    return serve(request, lib, use_library=False, log=lambda _text: None).trajectory


def again(turns: list[str], points: Path) -> None:
    for name, request, lib, reference in turn_cases(turns, points):
        row = _outcome(_answer, request, lib)
        traj = row.get("trajectory")
        _print({"case": name, "pass": 0, **row, "J_random_optimum": reference})
        for k in range(1, 4):
            if traj is None:
                break
            J = float(traj.stages[-1].objective)
            row = _outcome(plan, request, start=NeighbourStart(traj, "itself"))
            traj = row.get("trajectory")
            _print({"case": name, "pass": k, **row, "J_random_optimum": reference})
            if traj is None or float(traj.stages[-1].objective) > J * 0.995:
                break


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("kind", choices=("hop", "again"))
    ap.add_argument("--variants", nargs="*", choices=VARIANTS, default=list(VARIANTS))
    ap.add_argument("--seeds", nargs="*", type=int, default=[0, 1])
    ap.add_argument("--cache", type=Path, default=Path(tempfile.gettempdir()) / "hop-cache")
    ap.add_argument("--cases", nargs="*", default=[], help="e.g. hop_mu0.5_from_mu1.0")
    ap.add_argument("--limit", type=float, default=0.0, help="s per plan (0: none)")
    ap.add_argument("--turns", nargs="*", default=["right45", "left90"])
    ap.add_argument("--points", type=Path, metavar="CACHE_DIR")
    ap.add_argument("--violations", action="store_true",
                    help="first, what each case's written start breaks")
    args = ap.parse_args()
    if args.kind == "hop":
        hop(args.variants, args.seeds, args.cache, args.cases, args.limit, args.violations)
    else:
        again(args.turns, args.points)


if __name__ == "__main__":
    main()
