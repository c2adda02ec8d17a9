"""Multi-seed experiments: load a preset, resolve prerequisites, run k seeds, keep every result.

    from traj_gen.runner import load_experiment, run_experiment
    exp = load_experiment("config/experiments/biped_steady_2ms.yaml")
    index = run_experiment(exp, "results/biped_steady_2ms", workers=2)

Thesis 3.2.6 / 6.3: k random seeds per experiment (5), each its own epsilon ladder; a failed
seed is recorded, not replaced by another seed. The result with the lowest final objective
is marked the optimum; success counts are reported. Every result is saved
(``seed_<k>.npz``, failed seeds too when they produced a trajectory that failed verification)
beside ``results.json``: the index of seeds (success, objective, wall time, stages).
With ``workers > 1`` the seeds run on an embedded Dask LocalCluster through the grid
(traj_gen/grid.py), the same machinery ``traj-gen run`` sends whole grids through.

Prerequisites: accel/decel/turn need the apex of the steady-state gait at the same speed
(``task.prerequisites(request) -> [PlanRequest]``). They are resolved once, before the seeds,
by a resolver (PlanRequest -> Trajectory): ``default_resolver``, i.e. ``resolve_prerequisite``,
the one resolution step (the planner node and ``traj-gen plan`` use it through
traj_gen/prerequisites.py). It looks in the output folder's ``prerequisites/``, then in sibling
experiment folders (a results.json whose request matches, its optimum), then in an io Library
folder (the gait's own trajectory id, then its ``request_key``), and finally solves the request
(with ``plan``, or the caller's ``solve``) and stores it: under ``OUT/prerequisites/`` and into
the library when one is given. The apex is then written into ``extras["apex"]`` of the
experiment's request, so each seed's request (and its saved metadata) is self-contained.
``extras["apex_from"]`` in the preset (a .npz or .mcap file) bypasses all of this.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field, replace
from dataclasses import fields as dataclass_fields
from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml

from traj_gen.errors import InvalidRequest
from traj_gen.progress_format import heartbeat_printer, say, stage_printer
from traj_gen.request import PlanRequest

if TYPE_CHECKING:
    from traj_gen.io.library import Library

Resolver = Callable[[PlanRequest], Any]
# Request fields that decide *how* a solution is searched for, not *which* problem it solves.
SEARCH_FIELDS = ("seeds", "max_seed_attempts", "time_limit", "backend")
PRESET_KEYS = ("name", "thesis", "robot", "task", "params", "target_speed", "turn_angle", "N",
               "T", "friction", "mu", "seeds", "final_eps", "backend", "time_limit",
               "prerequisite", "description")


@dataclass
class Experiment:
    """A preset: the base request (seeds are run one per ladder) plus bookkeeping."""

    name: str
    request: PlanRequest
    thesis: dict[str, Any] = field(default_factory=dict)  # {section, reference}
    prerequisite: dict[str, Any] = field(default_factory=dict)  # overrides of prereq requests
    source: str = ""
    description: str = ""


PRESET_DIR = Path(__file__).resolve().parents[1] / "config" / "experiments"


def preset_path(name: str | Path) -> Path:
    """A preset file, or a preset name (``biped_turn_right45_2ms``) under config/experiments."""
    path = Path(name)
    if path.is_file():
        return path
    named = PRESET_DIR / f"{path.name.removesuffix('.yaml')}.yaml"
    if path.parent == Path(".") and named.is_file():
        return named
    known = sorted(p.stem for p in PRESET_DIR.glob("*.yaml"))
    raise InvalidRequest("preset", f"no such preset file or name: {name}; names: {known}")


def _shown_path(path: Path) -> str:
    """A preset's path as results.json and the report show it: config/experiments/<name>.yaml
    for the package's own presets (not this machine's checkout path), else as given."""
    resolved = path.resolve()
    if resolved.parent == PRESET_DIR:
        return str(resolved.relative_to(PRESET_DIR.parents[1]))
    return str(path)


def load_experiment(path: str | Path) -> Experiment:
    """Read a preset YAML (config/experiments/*.yaml, by path or name); InvalidRequest names a
    bad key. A ``traj-gen plan`` preset (``request:`` and ``task:`` sections, e.g.
    monopod_hop.yaml) is read as an experiment of the same name."""
    path = preset_path(path)
    data = yaml.safe_load(path.read_text()) or {}
    if not isinstance(data, dict):
        raise InvalidRequest("experiment", f"{path}: the top level must be a mapping")
    if "request" in data:
        data = _plan_preset_as_experiment(data, path)
    unknown = sorted(set(data) - set(PRESET_KEYS))
    if unknown:
        raise InvalidRequest(unknown[0], f"unknown preset key in {path.name}; allowed: "
                             f"{list(PRESET_KEYS)}")
    extras = dict(data.get("params") or {})
    if "T" in data:
        extras["horizon"] = float(data["T"])
    fields = {"robot": data.get("robot", "biped"), "task": data.get("task"),
              "target_speed": data.get("target_speed"),
              "turn_angle": float(data.get("turn_angle", 0.0)),
              "friction": data.get("friction", "cone"), "mu": float(data.get("mu", 0.2)),
              "nodes": int(data.get("N", 50)), "seeds": list(data.get("seeds", [0])),
              "final_eps": float(data.get("final_eps", 1e-4)),
              "backend": data.get("backend", "auto"),
              "time_limit": float(data.get("time_limit", 0.0)), "extras": extras}
    if fields["task"] is None:
        raise InvalidRequest("task", f"{path.name} names no task")
    fields["max_seed_attempts"] = 1
    request = PlanRequest(**fields)
    return Experiment(name=str(data.get("name", path.stem)), request=request,
                      thesis=dict(data.get("thesis") or {}),
                      prerequisite=dict(data.get("prerequisite") or {}),
                      source=_shown_path(path), description=str(data.get("description", "")))


def _plan_preset_as_experiment(data: dict[str, Any], path: Path) -> dict[str, Any]:
    """A plan preset's ``request`` / ``task`` sections in the experiment preset's keys."""
    req, task = dict(data.get("request") or {}), dict(data.get("task") or {})
    unknown = sorted(set(data) - {"request", "task"})
    if unknown:
        raise InvalidRequest(unknown[0], f"unknown key beside request/task in {path.name}")
    renamed = {"nodes": "N"}
    out: dict[str, Any] = {"name": path.stem, "task": path.stem.replace("_", "-"),
                           "params": task}
    allowed = set(PRESET_KEYS) | set(renamed) | {"max_seed_attempts"}
    for key, value in req.items():
        if key not in allowed:
            raise InvalidRequest(f"request.{key}", f"allowed in {path.name}: "
                                 f"{sorted(allowed)}")
        if key != "max_seed_attempts":  # an experiment runs every seed, one ladder each
            out[renamed.get(key, key)] = value
    return out


def request_key(request: PlanRequest) -> str:
    """Identity of the *problem* a request poses: the fields that shape the NLP plus the
    task's validated parameters (defaults filled in), not the search fields (seeds...).

    Options added after results were keyed enter only when set, so the keys of every earlier
    problem (and the resume and apex links built on them) stay what they were: a task
    parameter marked ``metadata={"key": "when_set"}`` at its default, and the robot's
    ``hip_limit`` at "body", are left out.
    """
    from traj_gen.io.library import trajectory_id
    from traj_gen.tasks import get_task

    params = get_task(request.task).params(request)
    data = {k: v for k, v in request.to_dict().items()
            if k not in (*SEARCH_FIELDS, "extras")}
    data["task_params"] = keyed_params(params)
    hip_limit = robot_hip_limit(request.robot)
    if hip_limit != "body":
        data["hip_limit"] = hip_limit
    return trajectory_id(data)


def keyed_params(params: Any) -> dict[str, Any]:
    """asdict(params) without the ``when_set`` fields that are at their default and the
    ``never`` fields (provenance, not problem)."""
    values = asdict(params)
    for f in dataclass_fields(params):
        rule = f.metadata.get("key")
        if rule == "never" or (rule == "when_set" and values[f.name] == f.default):
            del values[f.name]
    return values


def robot_hip_limit(robot: str) -> str:
    """The (3.40) hip reference of a robot's yaml (a parse, no derivation)."""
    from traj_gen.model.description import load_description
    from traj_gen.model.robot import resolve_robot_file

    return load_description(resolve_robot_file(robot)).hip_limit


# ----- prerequisites ------------------------------------------------------------------------

def find_solved(request: PlanRequest, folders: Sequence[str | Path]) -> Path | None:
    """An already solved trajectory for ``request``: a prerequisites/ file or the optimum of
    an experiment folder (``results.json``) whose request poses the same problem."""
    key = request_key(request)
    for folder in folders:
        folder = Path(folder)
        direct = folder / "prerequisites" / f"{request.task}_{key}.npz"
        if direct.is_file():
            return direct
        for index_path in [*sorted(folder.glob("*/results.json")), folder / "results.json"]:
            try:
                index = json.loads(index_path.read_text())
            except (OSError, ValueError):
                continue
            if index.get("request_key") == key and index.get("optimum_file"):
                path = index_path.parent / index["optimum_file"]
                if path.is_file():
                    return path
    return None


# The label of a prerequisite's solve in logs and progress reports (the action's ``solve``).
PREREQUISITE = "prerequisite"


def solve_label(pre: PlanRequest) -> str:
    """How a prerequisite's stages are labelled: ``prerequisite steady-state``."""
    return f"{PREREQUISITE} {pre.task}"


@dataclass
class Prerequisite:
    traj: Any  # the Trajectory
    path: Path | None  # the file it was found in or stored to (None: solved, nowhere to store)
    note: str  # where it came from, for logs and responses


def resolve_prerequisite(request: PlanRequest, search: Sequence[str | Path] = (),
                         library: Library | None = None, save_to: str | Path | None = None,
                         solve: Resolver | None = None, log: Callable[[str], None] = print,
                         namespace: str = "/planner", use_library: bool = True) -> Prerequisite:
    """The one way to resolve a prerequisite, for experiments and single requests alike: a
    solved file in ``search`` (``find_solved``), else the library (its own trajectory id, then
    a file of the same ``request_key``), else ``solve(request)`` (default: ``plan``, stages
    logged as "[prereq]"), saved under ``save_to/prerequisites`` and recorded into the library
    so the next resolve finds it. ``use_library=False`` skips the library lookup, not the
    recording. ``solve``'s errors (SolveFailed, Cancelled) propagate."""
    from traj_gen.io.library import trajectory_id
    from traj_gen.tasks.apex import load_trajectory

    found = find_solved(request, search)
    if found is not None:
        return Prerequisite(load_trajectory(found), found, f"apex from {found}")
    tid, key = trajectory_id(request.to_dict()), request_key(request)
    if library is not None and use_library:
        hit = library.find(tid) or library.find_problem(key, request.task)
        traj = _load_library_file(hit, log) if hit is not None else None
        if traj is not None:
            return Prerequisite(traj, hit, f"apex from library file {hit}")
    looked = [*map(str, search), *([f"the library {library.folder}"]
                                   if library is not None and use_library else [])]
    why = (f"not in {', '.join(looked)}" if looked
           else "use_library off" if library is not None else "no store to look in")
    log(f"{solve_label(request)}: v = {request.target_speed} m/s, N = {request.nodes}, seeds "
        f"{request.seeds}, {why}: solving it first")
    t0 = time.monotonic()
    if solve is None:
        from traj_gen.optimize.planner import plan

        traj = plan(request, progress=stage_printer("prereq", t0, log),
                    heartbeat=heartbeat_printer("prereq", log))
    else:
        traj = solve(request)
    wall = time.monotonic() - t0
    path = None
    if save_to is not None:  # beside the experiment's seeds, where find_solved looks first
        path = Path(save_to) / "prerequisites" / f"{request.task}_{key}.npz"
        path.parent.mkdir(parents=True, exist_ok=True)
        traj.save(path)
    if library is not None:
        path = library.record(traj, tid, namespace=namespace, wall_time=wall, problem_key=key)
    stored = f", recorded at {path}" if path is not None else ""
    return Prerequisite(traj, path,
                        f"apex from the {request.task} gait solved first ({wall:.1f} s){stored}")


def _load_library_file(path: Path, log: Callable[[str], None]) -> Any | None:
    from traj_gen.io.mcap_io import McapReadError, read_trajectory

    try:
        traj = read_trajectory(path)
    except McapReadError as exc:  # a damaged file is solved again, not an error
        log(f"library file unreadable, solving the prerequisite again: {exc}")
        return None
    if not traj.success:
        log(f"library file {path} holds a failed solve, solving the prerequisite again")
        return None
    return traj


def default_resolver(search: Sequence[str | Path] = (), library: str | Path | None = None,
                     save_to: str | Path | None = None,
                     log: Callable[[str], None] = print) -> Resolver:
    """PlanRequest -> Trajectory: ``resolve_prerequisite`` with these stores, logging where it
    came from (module docstring)."""

    def resolve(request: PlanRequest) -> Any:
        from traj_gen.io.library import Library

        lib = Library(library) if library is not None else None
        found = resolve_prerequisite(request, search, lib, save_to, log=log)
        log(f"{solve_label(request)}: {found.note}")
        return found.traj

    return resolve


def prerequisite_requests(exp: Experiment, request: PlanRequest) -> list[PlanRequest]:
    from traj_gen.tasks import get_task

    task = get_task(request.task)
    make = getattr(task, "prerequisites", None)
    reqs = list(make(request)) if make is not None else []
    if exp.prerequisite:
        reqs = [replace(r, **_prereq_overrides(exp.prerequisite)) for r in reqs]
    return reqs


def _prereq_overrides(over: dict[str, Any]) -> dict[str, Any]:
    allowed = set(PlanRequest.__dataclass_fields__) - {"task", "robot"}
    bad = sorted(set(over) - allowed)
    if bad:
        raise InvalidRequest(f"prerequisite.{bad[0]}", f"allowed: {sorted(allowed)}")
    return dict(over)


def attach_prerequisites(request: PlanRequest, trajs: Sequence[Any], sources: Sequence[str],
                         gaits: Sequence[str] | None = None) -> PlanRequest:
    """The request with the apex of its (steady-state) prerequisite in extras["apex"], and
    the file of its gait (``gaits``, else the file the trajectory was loaded from, if any:
    the turn's gait seed)."""
    from traj_gen.tasks.apex import apex_state

    if not trajs:
        return request
    apex = apex_state(trajs[0], source=sources[0])
    if gaits:
        apex = replace(apex, gait=gaits[0])
    return replace(request, extras={**request.extras, "apex": apex.as_extras()})


# ----- seeds --------------------------------------------------------------------------------

def checkpoint_path(out_file: str | Path) -> Path:
    """Where the seed saved to ``out_file`` keeps its stage checkpoint while it solves
    (optimize/checkpoint.py): ``seed_<k>.checkpoint``, not matched by ``seed_*.npz``."""
    return Path(out_file).with_suffix(".checkpoint")


def solve_seed_trajectory(request: PlanRequest, gait: Any | None = None,
                          checkpoint: str | Path | None = None) -> tuple[dict[str, Any], Any]:
    """One seed's ladder (``request.seeds[0]``): its results.json record (``file`` not yet
    set) and its Trajectory (None when no trajectory came out). SolveFailed is a record.
    ``gait``: the apex's gait Trajectory in memory (plan's ``gait``). ``checkpoint``: plan's
    stage checkpoint; the caller removes it once the trajectory is saved (keep_result)."""
    from traj_gen.errors import SolveFailed
    from traj_gen.optimize.checkpoint import read_meta
    from traj_gen.optimize.planner import plan

    seed = request.seeds[0]
    t0 = time.monotonic()
    record: dict[str, Any] = {"seed": seed, "success": False, "file": None}
    meta = read_meta(checkpoint) if checkpoint is not None and Path(checkpoint).is_file() \
        else None
    if meta is not None and meta.get("stages"):
        last = meta["stages"][-1]
        say(f"[seed {seed}] checkpoint {checkpoint}: stage {last['index']} (eps "
            f"{last['eps']:g}) solved; the ladder goes on from it if it holds this problem "
            "and these settings")
    try:
        traj = plan(request, progress=stage_printer(f"seed {seed}", t0, say),
                    heartbeat=heartbeat_printer(f"seed {seed}", say), gait=gait,
                    checkpoint=checkpoint)
    except SolveFailed as exc:
        record["wall_time_s"] = time.monotonic() - t0
        record["message"] = str(exc)
        attempts = getattr(exc, "attempts", []) or []
        record["stages"] = [asdict(s) for a in attempts for s in a.stages]
        record["failed_checks"] = [k for a in attempts for k in
                                   (a.verification or {}).get("failed", [])]
        return record, None
    used = (traj.request or {}).get("checkpoint") or {}
    if meta is not None and used.get("ignored"):
        say(f"[seed {seed}] checkpoint not used: {used['ignored']}; solved from the start")
    wall = time.monotonic() - t0
    if used.get("resumed_after_stage") is not None:  # the earlier runs' time counts too
        wall = float(traj.request.get("elapsed_s", wall))
        record["resumed_after_stage"] = used["resumed_after_stage"]
    record.update(success=traj.success, wall_time_s=wall,
                  objective=float(traj.stages[-1].objective), duration_s=traj.duration,
                  stages=[asdict(s) for s in traj.stages],
                  iterations=int(sum(s.iterations for s in traj.stages)),
                  coarse_start=coarse_summary(traj),
                  failed_checks=list(traj.verification.get("failed", [])))
    return record, traj


def coarse_summary(traj: Any) -> dict[str, Any] | None:
    """What the coarse start of a plan did (optimize/coarse_start.py), or None without one:
    its iterations are not among the trajectory's stages."""
    coarse = (traj.request or {}).get("coarse_start")
    if not coarse:
        return None
    return {k: coarse.get(k) for k in ("nodes", "until_eps", "fine_ladder", "used",
                                       "iterations", "wall_time_s")}


def solve_seed(request_data: dict[str, Any], out_file: str) -> dict[str, Any]:
    """One seed's ladder, saved to ``out_file``. Returns its results.json record."""
    record, traj = solve_seed_trajectory(PlanRequest.from_dict(request_data),
                                         checkpoint=checkpoint_path(out_file))
    keep_result(record, traj, out_file)
    return record


def keep_result(record: dict[str, Any], traj: Any, out_file: str | Path) -> None:
    """Save a seed's trajectory (if it has one) to ``out_file`` and name it in ``record``.
    Its stage checkpoint is dropped once it is of no more use: the seed file holds more, and
    a failure a resume keeps (kept_on_resume) would take the same path again from it. A seed
    stopped by a time limit keeps it, to go on from."""
    if traj is not None:
        traj.save(out_file)
        record["file"] = Path(out_file).name
    if traj is not None or kept_on_resume(record):
        checkpoint_path(out_file).unlink(missing_ok=True)


def kept_on_resume(record: dict[str, Any]) -> bool:
    """A failed seed's record that a resume keeps as tried (recorded_failures): the solver's
    own failure. Not a failure without a ladder (a lost task, a failed prerequisite) or one
    that hit a time limit, which depends on the limit and the machine."""
    return not record.get("success") and bool(record.get("stages")) \
        and all(st.get("status") != "time_limit" for st in record["stages"])


def recorded_failures(out: Path, request: PlanRequest) -> dict[int, dict[str, Any]]:
    """Seeds of ``request`` that failed on their own in an earlier run of the same problem
    into ``out`` (its results.json), by seed (kept_on_resume). A resume keeps them as tried
    rather than solving them again: a ladder takes the same path and fails the same way."""
    try:
        index = json.loads((out / "results.json").read_text())
    except (OSError, ValueError):
        return {}
    if index.get("request_key") != request_key(request):
        return {}
    return {int(r["seed"]): {**r, "resumed": True} for r in index.get("seeds", [])
            if r.get("seed") in request.seeds and kept_on_resume(r)}


def record_from_file(path: Path, seed: int) -> dict[str, Any]:
    """A results.json record rebuilt from a saved seed file (resume after an interruption);
    the wall time is the planner's own ``elapsed_s`` stored in the file."""
    from traj_gen.trajectory import Trajectory

    traj = Trajectory.load(path)
    return {"seed": seed, "success": traj.success, "file": path.name,
            "wall_time_s": float((traj.request or {}).get("elapsed_s", float("nan"))),
            "objective": float(traj.stages[-1].objective), "duration_s": traj.duration,
            "stages": [asdict(s) for s in traj.stages],
            "iterations": int(sum(s.iterations for s in traj.stages)),
            "coarse_start": coarse_summary(traj),
            "failed_checks": list(traj.verification.get("failed", [])), "resumed": True}


def run_experiment(exp: Experiment, out_dir: str | Path, *, seeds: Sequence[int] | None = None,
                   nodes: int | None = None, final_eps: float | None = None,
                   workers: int | None = None, resolver: Resolver | None = None,
                   resume: bool = False, retry_failed: bool = False,
                   log: Callable[[str], None] = print) -> dict[str, Any]:
    """Run every seed of ``exp`` into ``out_dir``; return (and write) the results.json index.
    ``resume``: solved seeds are read back, and failures recorded there are kept
    (recorded_failures) unless ``retry_failed``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    request = exp.request
    changes: dict[str, Any] = {}
    if seeds is not None:
        changes["seeds"] = list(seeds)
    if nodes is not None:
        changes["nodes"] = int(nodes)
    if final_eps is not None:
        changes["final_eps"] = float(final_eps)
    request = replace(request, **changes)

    t_start = time.monotonic()
    prereqs = prerequisite_requests(exp, request)
    resolver = resolver or default_resolver(search=[out, out.parent], save_to=out, log=log)
    pre_info, pre_trajs = [], []
    for pre in prereqs:
        t0 = time.monotonic()
        traj = resolver(pre)
        pre_trajs.append(traj)
        pre_info.append({"task": pre.task, "request_key": request_key(pre),
                         "seed_used": (traj.request or {}).get("seed_used"),
                         "resolve_time_s": time.monotonic() - t0,
                         "solve_time_s": (traj.request or {}).get("elapsed_s")})
    request = attach_prerequisites(request, pre_trajs,
                                   [f"{p['task']}:{p['request_key']}" for p in pre_info])
    request.validate()

    jobs = {s: replace(request, seeds=[s], max_seed_attempts=1).to_dict() for s in request.seeds}
    n_workers = workers or min(2, os.cpu_count() or 1)
    if n_workers < 1:
        raise InvalidRequest("workers", f"must be at least 1, got {n_workers}")
    log(f"{exp.name}: {request.task} v = {request.target_speed} turn = {request.turn_angle} "
        f"N = {request.nodes} final eps = {request.final_eps:g}, seeds {request.seeds}, "
        f"{n_workers} worker(s)")
    records = []
    if resume:  # seeds already solved into out/ (same problem) are read back, not re-solved
        for s in [s for s in jobs if (out / f"seed_{s}.npz").is_file()]:
            rec = record_from_file(out / f"seed_{s}.npz", s)
            if rec["success"] and same_problem(out / f"seed_{s}.npz", request):
                records.append(rec)
                jobs.pop(s)
                log(f"seed {s}: resumed from {out / f'seed_{s}.npz'}")
        failures = {} if retry_failed else recorded_failures(out, request)
        for s in [s for s in failures if s in jobs]:
            records.append(failures[s])
            jobs.pop(s)
            log(kept_failure_line(s, failures[s]))
    if n_workers <= 1 or len(jobs) <= 1:
        for s, data in jobs.items():
            records.append(solve_seed(data, str(out / f"seed_{s}.npz")))
            _log_record(records[-1], log)
    else:  # in parallel: the grid's machinery on an embedded LocalCluster (traj_gen/grid.py)
        from traj_gen.grid import run_grid
        from traj_gen.grid_cluster import local_client

        todo = replace(exp, request=replace(request, seeds=list(jobs)))
        with local_client(n_workers) as (client, label):
            summary = run_grid([todo], out, client, out_dirs={exp.name: out}, log=log,
                               progress=False, cluster_label=label)
        records += summary["experiments"][exp.name]["seeds"]
    records.sort(key=lambda r: r["seed"])
    index = build_index(exp, request, records, pre_info, time.monotonic() - t_start, n_workers)
    (out / "results.json").write_text(json.dumps(index, indent=1, default=str))
    log(f"{exp.name}: {index['success_count']}/{len(records)} seeds succeeded; optimum seed "
        f"{index['optimum_seed']}; wall {index['wall_time_s']:.1f} s -> {out / 'results.json'}")
    return index


def same_problem(path: Path, request: PlanRequest) -> bool:
    """Does the seed file at ``path`` solve the problem ``request`` poses (``request_key``)?"""
    from traj_gen.trajectory import Trajectory

    saved = dict(Trajectory.load(path).request or {})
    fields = {k: saved[k] for k in PlanRequest.__dataclass_fields__ if k in saved}
    params = saved.get("task_params") or {}
    if params.get("apex_q") and params.get("apex_dq"):
        # The apex the seed was solved from, as numbers: its apex_from file need not exist
        # here (a committed result checked out elsewhere).
        extras = {k: v for k, v in (fields.get("extras") or {}).items() if k != "apex_from"}
        extras["apex"] = {"q": params["apex_q"], "dq": params["apex_dq"],
                          "source": params.get("apex_source", "")}
        fields["extras"] = extras
    try:
        return request_key(PlanRequest.from_dict(fields)) == request_key(request)
    except InvalidRequest:
        return False


def kept_failure_line(seed: int, record: dict[str, Any]) -> str:
    """The log line of a failure a resume keeps (recorded_failures)."""
    reason = record.get("message") or f"failed checks {record.get('failed_checks')}"
    return (f"seed {seed}: failed in an earlier run ({reason}); kept as tried, not solved "
            "again (--retry-failed solves it again)")


def _log_record(r: dict[str, Any], log: Callable[[str], None]) -> None:
    if r["success"]:
        log(f"seed {r['seed']}: success, objective {r['objective']:.6g}, duration "
            f"{r['duration_s']:.4f} s, wall {r['wall_time_s']:.1f} s")
    else:
        log(f"seed {r['seed']}: FAILED after {r.get('wall_time_s', 0):.1f} s: "
            f"{r.get('message', r.get('failed_checks'))}")


def build_index(exp: Experiment, request: PlanRequest, records: list[dict[str, Any]],
                prerequisites: list[dict[str, Any]], wall: float, workers: int,
                key: str | None = None) -> dict[str, Any]:
    """The results.json index; ``key`` is the request_key when the caller has it already
    (None: computed from ``request``)."""
    ok = [r for r in records if r["success"]]
    best = min(ok, key=lambda r: r["objective"]) if ok else None
    for r in records:
        r["optimum"] = best is not None and r["seed"] == best["seed"]
    req = request.to_dict()
    apex = (req.get("extras") or {}).get("apex")
    if apex:  # keep the index readable: the apex is in every seed file's metadata anyway
        req["extras"] = {**req["extras"], "apex": {"source": apex.get("source", "")}}
    return {"experiment": exp.name, "preset": exp.source, "thesis": exp.thesis,
            "description": exp.description, "request": req,
            "request_key": request_key(request) if key is None else key,
            "prerequisites": prerequisites,
            "seeds": records, "success_count": len(ok), "seed_count": len(records),
            "optimum_seed": best["seed"] if best else None,
            "optimum_file": best["file"] if best else None,
            "wall_time_s": wall, "workers": workers,
            "machine": {"cpus": os.cpu_count(),
                        "omp_num_threads": os.environ.get("OMP_NUM_THREADS")}}
