"""Neighbour starts measured on the committed results (docs/benchmarks.md, "Neighbour
starts"): each case plans one problem from a library that holds its neighbours but not the
problem itself, and is compared with the random-seed optimum of the same problem.

    python -m bench.neighbour_starts turns [--only right45 left60] [--out FILE.jsonl]
        [--points CACHE_DIR] [--multipliers] [--rule KEY=VALUE ...]
        [--seeding auto|random|neighbour] [--time-limit S]
    python -m bench.neighbour_starts steady [--points CACHE_DIR]
    python -m bench.neighbour_starts hop [--seeds 0 1] [--points CACHE_DIR] [--multipliers]
    python -m bench.neighbour_starts mirror-hop [--seeds 0 1] [--points CACHE_DIR] \
        --rule mirror=1.5

turns: leave-one-out over Table 6.1 (the nine 2 m/s turns at N = 100, mu 0.2): the library
    holds the optimum of the other eight and the steady gait; two angles no preset has
    (right 52.5, left 75 deg) are planned from all nine.
steady: 1.5 and 3 m/s at N = 100 from the optima of the 1, 2 and 4 m/s gaits.
hop: the monopod hop at N = 50 from a neighbour of another mu (0.2 from 1.0 and back, 0.5
    from either), each seed's random-seed solve against its neighbour start.
mirror-hop: the hop along -45 deg from the same hop along +45 deg, its mirror image (with
    ``--rule mirror=D``; without it, out of reach), on mu 0.2 and 1.0.
Each case is one line of JSON (appended to ``--out``): wall time, iterations, the stage
entered, J against the optimum, whether it verified, the neighbour and the steps taken.

--points: the committed trajectories carry no solver point (trajectory.SolverPoint), which a
    library the planner fills keeps beside each file. Each library trajectory is first planned
    again from itself (a neighbour start at distance 0), so the library holds it with its
    point, as the planner would have recorded it; kept in CACHE_DIR for the next run, and
    each such refresh printed as a line of its own. The hop's library is solved here from
    random seeds (it has its points anyway), or read from CACHE_DIR when it holds those hops
    (hop_mu<mu>_seed<k>.npz, as random_hop and the probes keep them): two commits are then
    compared on the same neighbours.
--multipliers: hand the neighbour's multipliers on too (config/neighbours.yaml multipliers).
--rule KEY=VALUE: other config/neighbours.yaml settings for the run (max_distance=2: a start
    2.0 away is planned straight, without a step). --seeding: the planner's (auto, random,
    neighbour: a start only, no seed beside it). --time-limit S: each case's limit.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import yaml

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from traj_gen.io.library import Library
from traj_gen.planning.neighbours import SEEDINGS, NeighbourRule
from traj_gen.planning.planner import NeighbourStart, plan
from traj_gen.planning.prerequisites import record
from traj_gen.planning.serve import serve
from traj_gen.request import PlanRequest
from traj_gen.trajectory import SolverPoint, Trajectory

ROOT = Path(__file__).resolve().parents[1]
RUNS = ROOT / "docs/results/chapter5-6_runs"
TURNS = ("right22p5", "right30", "right45", "right60", "right90", "left30", "left45",
         "left60", "left90")
NEW_TURNS = {"right52p5": 52.5, "left75": -75.0}


def optimum(folder: Path) -> Trajectory:
    """The lowest-J verified seed of a committed experiment."""
    best = None
    for path in sorted(folder.glob("seed_*.npz")):
        traj = Trajectory.load(path)
        if traj.verification.get("passed") and (
                best is None or traj.stages[-1].objective < best.stages[-1].objective):
            best = traj
    if best is None:
        raise SystemExit(f"{folder}: no verified seed")
    return best


def problem_of(traj: Trajectory, **changes: Any) -> PlanRequest:
    """The request a trajectory solved, its apex attached as a state, with ``changes``."""
    fields = set(PlanRequest.__dataclass_fields__)
    data = {k: v for k, v in traj.request.items() if k in fields}
    extras = dict(data.get("extras") or {})
    params = traj.request.get("task_params") or {}
    if "apex_q" in params:
        extras.pop("apex_from", None)
        extras["apex"] = {"q": params["apex_q"], "dq": params["apex_dq"]}
    data["extras"] = extras
    return replace(PlanRequest.from_dict(data), seeds=[0], max_seed_attempts=1,
                   time_limit=0.0, **changes)


def library_of(trajectories: list[Trajectory]) -> Library:
    lib = Library(tempfile.mkdtemp(prefix="neighbours-"))
    for traj in trajectories:
        record(lib, traj, problem_of(traj))
    return lib


def plan_case(name: str, request: PlanRequest, lib: Library, reference: float | None,
              seeding: str = "auto", rule: NeighbourRule | None = None) -> dict[str, Any]:
    t0 = time.monotonic()
    try:
        served = serve(request, lib, seeding=seeding, use_library=False,
                       log=lambda _text: None, neighbour_rule=rule)
    except Exception as exc:  # a case that fails is a result too
        return {"case": name, "failed": str(exc)[:400], "wall_s": time.monotonic() - t0}
    traj = served.trajectory
    start = traj.request.get("start") or {}
    J = float(traj.stages[-1].objective)
    return {"case": name, "wall_s": round(time.monotonic() - t0, 1),
            "iterations": sum(int(s.iterations) for s in traj.stages),
            "entered_stage": traj.stages[0].index, "J": round(J, 3),
            "J_random_optimum": None if reference is None else round(reference, 3),
            "J_ratio": None if reference is None else round(J / reference, 3),
            "verified": bool(traj.verification.get("passed")),
            "used_neighbour": bool(start.get("used")), "distance": start.get("distance"),
            "steps": len(start.get("steps") or []), "message": start.get("message", ""),
            "written": start.get("written"), "multipliers": start.get("multipliers"),
            "origin": start.get("origin"), "candidates": start.get("candidates"),
            "note": served.note, "load": os.getloadavg()[0]}


def report(row: dict[str, Any], out: Path | None) -> None:
    """Print a case's row as a line of JSON, and append it to ``out`` when given."""
    line = json.dumps(row, default=str)
    print(line, flush=True)
    if out is not None:
        with open(out, "a") as f:
            f.write(line + "\n")


def cached(file: Path) -> Trajectory | None:
    """The trajectory ``keep`` put in ``file``, with its solver point; None if not there."""
    point = file.with_suffix(".point.npz")  # beside it, as the library keeps one
    if not (file.is_file() and point.is_file()):
        return None
    traj = Trajectory.load(file)
    traj.point = SolverPoint.load(point)
    return traj


def keep(traj: Trajectory, file: Path) -> Trajectory:
    """``traj`` and its solver point saved to ``file`` (and its .point.npz), for ``cached``."""
    file.parent.mkdir(parents=True, exist_ok=True)
    traj.save(file)
    traj.point.save(file.with_suffix(".point.npz"))
    return traj


def with_point(name: str, traj: Trajectory, cache: Path | None) -> Trajectory:
    """``traj`` planned again from itself, with its solver point (--points), from ``cache``
    when an earlier run kept it there; ``traj`` itself without a cache."""
    if cache is None:
        return traj
    file = cache / f"{name}.npz"
    kept = cached(file)
    if kept is not None:
        return kept
    t0 = time.monotonic()
    try:
        again = plan(problem_of(traj), start=NeighbourStart(traj, "itself"))
    except Exception as exc:  # keep the committed one: a start from its samples
        print(json.dumps({"refresh": name, "failed": str(exc)[:300]}), flush=True)
        return traj
    print(json.dumps({"refresh": name, "wall_s": round(time.monotonic() - t0, 1),
                      "iterations": sum(int(s.iterations) for s in again.stages),
                      "J_committed": round(float(traj.stages[-1].objective), 3),
                      "J": round(float(again.stages[-1].objective), 3),
                      "verified": bool(again.verification.get("passed"))}), flush=True)
    return keep(again, file)


def turn_cases(only: list[str], cache: Path | None = None
               ) -> list[tuple[str, PlanRequest, Library, float | None]]:
    committed = {name: optimum(RUNS / f"biped_turn_{name}_2ms") for name in TURNS}
    optima = {name: with_point(name, traj, cache) for name, traj in committed.items()}
    gait = with_point("steady_2ms", optimum(RUNS / "biped_steady_2ms"), cache)
    cases = []
    for name in TURNS:
        if only and name not in only:
            continue
        others = [t for n, t in optima.items() if n != name]
        target = committed[name]
        cases.append((name, problem_of(target), library_of([*others, gait]),
                      float(target.stages[-1].objective)))
    for name, angle in NEW_TURNS.items():
        if only and name not in only:
            continue
        cases.append((name, problem_of(optima["right45"], turn_angle=angle),
                      library_of([*optima.values(), gait]), None))
    return cases


def steady_cases(only: list[str], cache: Path | None = None
                 ) -> list[tuple[str, PlanRequest, Library, float | None]]:
    gaits = [with_point(f"steady_{v}ms", optimum(RUNS / f"biped_steady_{v}ms"), cache)
             for v in ("1", "2", "4")]
    lib = library_of(gaits)
    return [(f"steady_{v}ms", problem_of(gaits[1], target_speed=v, nodes=100), lib, None)
            for v in (1.5, 3.0) if not only or f"steady_{v}ms" in only]


def hop_request(mu: float, seed: int) -> PlanRequest:
    """The benchmark's monopod hop at N = 50 on ``mu``, one seed."""
    return PlanRequest(robot="monopod", task="monopod-hop", mu=mu, nodes=50, seeds=[seed],
                       max_seed_attempts=1)


def random_hop(mu: float, seed: int, cache: Path) -> Trajectory:
    """That hop solved from its random seed, with its solver point, kept in ``cache``."""
    file = cache / f"hop_mu{mu}_seed{seed}.npz"
    kept = cached(file)
    if kept is not None:
        return kept
    return keep(serve(hop_request(mu, seed), None, log=lambda _text: None).trajectory, file)


def hop_cases(seeds: list[int], cache: Path | None = None
              ) -> list[tuple[str, PlanRequest, Library, float | None]]:
    """The hop on mu 0.2, 0.5 and 1.0 from the same seed's hop on another mu. The library
    hops are solved here from their random seeds, or read from ``cache`` (random_hop) when it
    holds them: a paired comparison of two commits then plans the same cases from the same
    neighbours."""
    cases = []
    for seed in seeds:
        solved = {}
        for mu in (0.2, 0.5, 1.0):
            if cache is not None:
                solved[mu] = random_hop(mu, seed, cache)
                continue
            t0 = time.monotonic()
            traj = serve(hop_request(mu, seed), None, log=lambda _text: None).trajectory
            solved[mu] = traj
            print(json.dumps({"case": f"hop_mu{mu}_random_seed{seed}",
                              "wall_s": round(time.monotonic() - t0, 1),
                              "iterations": sum(int(s.iterations) for s in traj.stages),
                              "J": round(float(traj.stages[-1].objective), 4)}), flush=True)
        for target, source in ((0.2, 1.0), (1.0, 0.2), (0.5, 0.2), (0.5, 1.0)):
            lib = Library(tempfile.mkdtemp(prefix="neighbours-"))
            record(lib, solved[source], hop_request(source, seed))
            cases.append((f"hop_mu{target}_from_mu{source}_seed{seed}", hop_request(target, seed),
                          lib, float(solved[target].stages[-1].objective)))
    return cases


def mirror_hop_cases(seeds: list[int], cache: Path | None = None
                     ) -> list[tuple[str, PlanRequest, Library, float | None]]:
    """The hop along -45 deg on mu 0.2 and 1.0 from the same seed's hop along +45 deg (the
    default heading) on the same surface, its mirror image; the library holds that hop only.
    The reference J is the +45 deg hop's: by the symmetry, the two problems' optima are equal."""
    cases = []
    for seed in seeds:
        for mu in (0.2, 1.0):
            solved = (random_hop(mu, seed, cache) if cache is not None else
                      serve(hop_request(mu, seed), None, log=lambda _text: None).trajectory)
            lib = Library(tempfile.mkdtemp(prefix="neighbours-"))
            record(lib, solved, hop_request(mu, seed))
            away = replace(hop_request(mu, seed), extras={"heading_deg": -45.0})
            cases.append((f"hop_mu{mu}_heading-45_from_+45_seed{seed}", away, lib,
                          float(solved.stages[-1].objective)))
    return cases


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("kind", choices=("turns", "steady", "hop", "mirror-hop"))
    ap.add_argument("--only", nargs="*", default=[])
    ap.add_argument("--seeds", nargs="*", type=int, default=[0, 1])
    ap.add_argument("--out", type=Path)
    ap.add_argument("--points", type=Path, metavar="CACHE_DIR")
    ap.add_argument("--multipliers", action="store_true")
    ap.add_argument("--rule", nargs="*", default=[], metavar="KEY=VALUE",
                    help="config/neighbours.yaml settings for this run, e.g. max_distance=2")
    ap.add_argument("--seeding", choices=SEEDINGS, default="auto")
    ap.add_argument("--time-limit", type=float, default=0.0, metavar="S",
                    help="each case's time_limit (0: none)")
    args = ap.parse_args()
    overrides = {k: yaml.safe_load(v) for k, _, v in (r.partition("=") for r in args.rule)}
    if args.multipliers:
        overrides["multipliers"] = True
    rule = NeighbourRule.load(overrides) if overrides else None
    cases = {"turns": lambda: turn_cases(args.only, args.points),
             "steady": lambda: steady_cases(args.only, args.points),
             "hop": lambda: hop_cases(args.seeds, args.points),
             "mirror-hop": lambda: mirror_hop_cases(args.seeds, args.points)}[args.kind]()
    for name, request, lib, reference in cases:
        request = replace(request, time_limit=args.time_limit)
        report(plan_case(name, request, lib, reference, seeding=args.seeding, rule=rule),
               args.out)


if __name__ == "__main__":
    main()
