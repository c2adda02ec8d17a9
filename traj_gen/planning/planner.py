"""plan(request) -> Trajectory: one request's problem built and solved, seed by seed.

Callers answer a request through ``planning.serve``, which calls this after the library and
the prerequisites; benchmarks and tests call it directly to solve a problem as posed.

request -> robot (model layer) + task -> Problem -> backend.prepare once -> for each seed:
seed the variables, run the epsilon ladder, extract the Trajectory, verify it independently;
the first seed whose ladder succeeds *and* whose trajectory passes verification is returned.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

from traj_gen.errors import Cancelled, SolveFailed
from traj_gen.io.library import trajectory_id
from traj_gen.optimize.backends.base import Backend
from traj_gen.optimize.checkpoint import (
    Checkpoint,
    checkpoint_key,
    restore_values,
    save_checkpoint,
    usable_checkpoint,
    variable_values,
)
from traj_gen.optimize.coarse_start import CoarseStart, interpolate_solution
from traj_gen.optimize.extract import extract_trajectory, node_extras, stage_history
from traj_gen.optimize.ladder import (
    Heartbeat,
    LadderConfig,
    LadderState,
    continue_after,
    enter_at,
    run_ladder,
    with_final_eps,
)
from traj_gen.optimize.problem import Problem
from traj_gen.optimize.seeding import GaitSeed, seed_problem
from traj_gen.optimize.settings import solver_settings
from traj_gen.optimize.trajectory_start import point_multipliers, solver_point, write_trajectory
from traj_gen.optimize.verify import VerifyTolerances, failure_summary, verify_trajectory
from traj_gen.planning.built_problems import build, built_problem
from traj_gen.request import PlanRequest
from traj_gen.tasks import validate_request
from traj_gen.trajectory import StageStats, Trajectory


@dataclass
class SeedAttempt:
    seed: int
    stages: list[StageStats]
    message: str
    verification: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class NeighbourStart:
    """A start from a solved neighbouring problem (planning/neighbours.py chooses it): its
    trajectory is written into the problem (optimize/trajectory_start.py) and the ladder is
    entered at ``enter_eps`` (ladder.enter_at)."""

    trajectory: Trajectory
    source: str  # the neighbour's trajectory id or file
    distance: float = 0.0
    enter_eps: float = 1e-4
    steps: tuple[str, ...] = ()  # the ids of the steps solved on the way to it, if any
    # Hand its solver point's multipliers on too (where the point fits the problem)?
    multipliers: bool = False
    # The requests between it and the request, still to be solved on the way (plan).
    ahead: tuple[PlanRequest, ...] = ()
    origin: str = ""  # the library solution the steps began at (default: source)
    # The start began as the mirror image of the library's solution (planning/neighbours.py;
    # through any steps after it).
    mirrored: bool = False

    def record(self) -> dict[str, Any]:
        """Where a solve started from, for its trajectory's ``request["start"]``."""
        return {"strategy": "neighbour", "neighbour": self.source,
                "origin": self.origin or self.source, "distance": self.distance,
                "steps": list(self.steps), "enter_eps": self.enter_eps,
                "mirrored": self.mirrored}


@dataclass
class PlannerSettings:
    ladder: LadderConfig
    seeding: str = "consistent"
    rate_range: float = 1.0
    # Ladder overrides that hold only where ``seeding``'s own seed was written, not where it
    # fell back to the line (``seeding.ladder``: the turn's L-BFGS stage 0 goes with its gait
    # seed; from the line it left seed 0 of the N = 24 turn stuck in stage 3).
    seeded_ladder: dict[str, Any] = field(default_factory=dict)
    verify: VerifyTolerances = field(default_factory=VerifyTolerances)
    coarse: CoarseStart = field(default_factory=CoarseStart)

    @classmethod
    def load(cls, overrides: dict[str, Any] | None = None, robot: str | None = None,
             task: str | None = None) -> PlannerSettings:
        """config/solver.yaml with ``overrides`` merged in, key by key (``{"ladder": {"tol":
        1e-8}}`` changes that one setting and keeps the rest of the ladder); for ``robot``,
        its ``robots.<robot>.ladder`` and ``.seeding`` sections are merged over the ladder
        and the seeding, then for ``task`` its ``tasks.<task>`` ones (a setting measured to
        help one robot or task and hurt another lives there, not in the defaults)."""
        data = merge_settings(solver_settings(), overrides or {})
        ladder = dict(data.get("ladder") or {})
        seeding = dict(data.get("seeding") or {})
        for group, name in (("robots", robot), ("tasks", task)):
            section = (data.get(group) or {}).get(name) or {} if name is not None else {}
            ladder = merge_settings(ladder, section.get("ladder") or {})
            seeding = merge_settings(seeding, section.get("seeding") or {})
        if seeding.get("ladder"):  # its errors now, not after a seed was written
            LadderConfig.from_dict(merge_settings(ladder, seeding["ladder"]))
        return cls(ladder=LadderConfig.from_dict(ladder),
                   seeding=str(seeding.get("strategy", "consistent")),
                   rate_range=float(seeding.get("rate_range", 1.0)),
                   seeded_ladder=dict(seeding.get("ladder") or {}),
                   verify=VerifyTolerances.from_dict(data.get("verify")),
                   coarse=CoarseStart.from_dict(seeding.get("coarse")))


def merge_settings(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    """``over`` merged into ``base``, mappings key by key (stage_options.initialize...)."""
    out = dict(base)
    for key, value in over.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = merge_settings(out[key], value)
        else:
            out[key] = value
    return out


def load_robot_model(name: str) -> Any:
    from traj_gen.model import load_robot

    return load_robot(name)


def gait_seed_for(task: Any, params: Any, settings: PlannerSettings,
                  gait: Trajectory | None = None) -> GaitSeed | None:
    """The gait strategy's input where the settings ask for it and the task has one (the
    turn: ``Turn.gait_seed``; ``gait``: the apex's gait held in memory); None otherwise
    (seed_problem then records why)."""
    if settings.seeding != "gait" or not hasattr(task, "gait_seed"):
        return None
    return task.gait_seed(params, gait)


def plan(request: PlanRequest, progress: Callable[[StageStats], None] | None = None,
         should_stop: Callable[[], bool] | None = None, *,
         settings: PlannerSettings | None = None, robot: Any | None = None,
         backend: Backend | None = None,
         heartbeat: Callable[[Heartbeat], None] | None = None,
         gait: Trajectory | None = None,
         checkpoint: str | Path | None = None,
         start: NeighbourStart | None = None,
         on_step: Callable[[PlanRequest, Trajectory], None] | None = None) -> Trajectory:
    """Plan a trajectory. Raises InvalidRequest, SolveFailed (with every attempt) or Cancelled.

    ``progress`` gets every finished stage, ``heartbeat`` every iteration of the running one
    (run_ladder). ``gait`` is the steady-state gait the request's apex came from, where the
    caller holds it in memory rather than as the apex's gait file (the turn's gait seed).
    ``checkpoint``: a file the seed's ladder is saved to after every solved stage, and goes
    on from when it holds this problem and seed (optimize/checkpoint.py; what happened is
    in ``traj.request["checkpoint"]``). The caller removes it once the result is kept.

    ``start``: solve from this solved neighbour instead of the seeds (what happened is in
    ``traj.request["start"]``); SolveFailed when its ladder or the verifier fails (the
    caller falls back to the seeds: planning.serve). Its ``ahead``, the requests between it
    and ``request``, are each solved from the one before and handed to ``on_step`` (to be
    recorded) before the next; a step that fails ends them, and the request starts from
    the last one solved.

    ``robot`` skips loading the model again; ``backend`` replaces the one
    ``request.backend`` names (e.g. an instrumented wrapper). Where the time went before
    and around the ladder is in ``traj.request["timings"]`` (or ``SolveFailed.timings``).
    """
    from traj_gen.optimize.backends import get_backend
    from traj_gen.optimize.problem_size import problem_size

    validate_request(request)
    settings = settings or PlannerSettings.load(robot=request.robot, task=request.task)
    if start is not None and start.ahead:
        robot = robot if robot is not None else load_robot_model(request.robot)
        start = _through_steps(start, request, on_step, progress=progress,
                               should_stop=should_stop, settings=settings, robot=robot,
                               backend=backend, heartbeat=heartbeat)
    cfg = LadderConfig(**{**settings.ladder.__dict__, "final_eps": request.final_eps})
    t_start = time.monotonic()
    deadline = t_start + request.time_limit if request.time_limit > 0 else None
    stop = should_stop or (lambda: False)
    timings: dict[str, float] = {}
    lap = _Laps(timings)

    # A caller's own backend (an instrumented one) is prepared anew, on a new build.
    built = build(request, robot, backend, lap) if backend is not None else \
        built_problem(request, robot, lambda: get_backend(request.backend), lap)[0]
    problem, task, params, backend, index = \
        built.problem, built.task, built.params, built.backend, built.index
    size = dict(problem_size(problem.m, index))
    size.setdefault("complementarities", len(problem.complementarity_constraints()))
    lap("problem_size_s")

    if start is not None:  # no seeds, so no coarse mesh
        traj, start_record = _from_neighbour(start, request, problem, task, params, backend,
                                             cfg, settings, size, timings, progress=progress,
                                             should_stop=should_stop, deadline=deadline,
                                             heartbeat=heartbeat)
        lap("neighbour_s")
        if traj is not None:
            return traj
        raise SolveFailed(f"the neighbour start failed: {start_record['message']}",
                          timings=timings, problem_size=size)
    coarse = _CoarseMesh.build(request, settings, problem.robot)
    lap("coarse_build_s")

    gait = gait_seed_for(task, params, settings, gait)
    n_variables = len(variable_values(problem.m))
    attempts: list[SeedAttempt] = []
    for seed in request.seeds[: request.max_seed_attempts]:
        if stop():
            raise Cancelled("stopped before seeding")
        key = checkpoint_key(request, seed, settings_record(cfg, settings))
        saved, why_not = (None, "") if checkpoint is None else \
            usable_checkpoint(checkpoint, key, n_variables, seed)
        if saved is not None:
            restore_values(problem.m, saved.values)
            seeding = saved.seeding
        else:
            seeding = seed_problem(problem, seed, settings.seeding, settings.rate_range, gait)
        run_cfg = cfg
        if settings.seeded_ladder and seeding["strategy"] == settings.seeding:
            run_cfg = LadderConfig.from_dict(merge_settings(asdict(cfg), settings.seeded_ladder))
            seeding["ladder"] = settings.seeded_ladder  # the trajectory says what it ran
        coarse_record = None if saved is None else saved.coarse_start
        if coarse is not None and saved is None:
            coarse_record = coarse.start(problem, seed, run_cfg, gait, should_stop=should_stop,
                                         deadline=deadline, heartbeat=heartbeat)
            lap("coarse_ladder_s")
        history: list[dict[str, Any]] = [] if saved is None else list(saved.history)
        before = 0.0 if saved is None else saved.elapsed_s  # earlier runs' time on the seed

        def on_stage(stage: StageStats, history: list[dict[str, Any]] = history) -> None:
            # The slacks after every stage: how they converge as eps falls (Section 4.3.3).
            if stage.success:
                history.append(node_extras(problem))
            if progress is not None:
                progress(stage)

        saver = None if checkpoint is None else _StageSaver(
            Path(checkpoint), problem, key, seed, seeding, coarse_record, history,
            before - t_start)

        lap("seeding_s")
        stages = None
        if coarse_record is not None and coarse_record["used"] \
                and coarse_record["fine_ladder"] == "continue":
            stages = continue_after(run_cfg, coarse_record["until_eps"])
        result = run_ladder(problem, backend, run_cfg, progress=on_stage, should_stop=should_stop,
                            deadline=deadline, seed=seed, heartbeat=heartbeat, stages=stages,
                            resume=None if saved is None else saved.state, on_state=saver)
        lap("ladder_s")
        if not result.success:
            attempts.append(SeedAttempt(seed, result.stages, result.message))
            if deadline is not None and time.monotonic() >= deadline:
                break
            continue
        req = {**solved_record(request, problem, params, result.fallbacks, timings),
               "seed_used": seed, "seeding": seeding, "coarse_start": coarse_record,
               "elapsed_s": before + time.monotonic() - t_start}
        if saver is not None:
            req["checkpoint"] = {
                "file": saver.path.name, "ignored": why_not or None,
                "resumed_after_stage": None if saved is None else saved.last_stage.index,
                "save_errors": saver.errors}
        traj = extract_trajectory(problem, task.name, req, result.stages, size)
        traj.point = solver_point(problem, result.warm)
        traj.extras.update(stage_history(history))
        report = verify(traj, problem, task, params, request, cfg, settings)
        lap("extract_verify_s")
        if report["passed"]:
            return traj
        attempts.append(SeedAttempt(seed, result.stages,
                                    f"seed {seed}: verification failed: {failure_summary(report)}",
                                    report))
    tried = ", ".join(a.message for a in attempts) or "no seed tried"
    raise SolveFailed(f"no seed succeeded ({len(attempts)} tried): {tried}", attempts,
                      timings=timings, problem_size=size)


def solved_record(request: PlanRequest, problem: Problem, params: Any, fallbacks: int,
                  timings: dict[str, float]) -> dict[str, Any]:
    """The request as solved, for ``traj.request``: with the horizon, hip limit, task
    parameters and coordinate bounds the problem was built with."""
    return {**request.to_dict(), "horizon": problem.spec.horizon,
            "hip_limit": problem.robot.hip_limit, "task_params": params.__dict__,
            "coordinate_bounds": {c: list(b) for c, b in problem.coordinate_bounds.items()},
            "fallbacks": fallbacks, "timings": timings}


def verify(traj: Trajectory, problem: Problem, task: Any, params: Any, request: PlanRequest,
           cfg: LadderConfig, settings: PlannerSettings) -> dict[str, Any]:
    """The independent verifier's report on ``traj``, the task's own checks included; it is
    also ``traj.verification``."""
    report = verify_trajectory(traj, problem.robot, friction=request.friction,
                               mu=request.mu, eps=cfg.final_eps,
                               horizon=problem.spec.horizon, tolerances=settings.verify,
                               impulse_floors=problem.impulse_floors,
                               coordinate_bounds=problem.coordinate_bounds)
    add_task_checks(report, task.check(traj, params, problem.bw, cfg.final_eps))
    traj.verification = report
    return report


def _through_steps(start: NeighbourStart, request: PlanRequest,
                   on_step: Callable[[PlanRequest, Trajectory], None] | None,
                   **options: Any) -> NeighbourStart:
    """The start ``request`` goes on from: ``start`` carried through its ``ahead``, each
    step solved within what is left of the request's time limit."""
    deadline = time.monotonic() + request.time_limit if request.time_limit > 0 else None
    done = list(start.steps)
    ahead, start = start.ahead, replace(start, ahead=())
    for step in ahead:
        left = 0.0 if deadline is None else max(deadline - time.monotonic(), 1e-9)
        try:
            solved = plan(replace(step, time_limit=left), start=start, **options)
        except SolveFailed:
            break  # the request itself goes on from the last step solved
        if on_step is not None:
            on_step(step, solved)
        done.append(trajectory_id(step.to_dict()))
        start = replace(start, trajectory=solved, source=done[-1], steps=tuple(done),
                        origin=start.origin or start.source)
    return start


def _from_neighbour(start: NeighbourStart, request: PlanRequest, problem: Problem, task: Any,
                    params: Any, backend: Backend, cfg: LadderConfig,
                    settings: PlannerSettings, size: dict[str, int], timings: dict[str, float],
                    *, progress: Callable[[StageStats], None] | None,
                    should_stop: Callable[[], bool] | None, deadline: float | None,
                    heartbeat: Callable[[Heartbeat], None] | None
                    ) -> tuple[Trajectory | None, dict[str, Any]]:
    """Solve ``problem`` from ``start``: (the verified trajectory or None, what happened)."""
    t0 = time.monotonic()
    written = write_trajectory(problem, start.trajectory)
    warm = point_multipliers(start.trajectory) \
        if start.multipliers and written["written"] == "solver point" else None
    stages = enter_at(cfg, max(start.enter_eps, cfg.final_eps))  # a request of a looser eps
    result = run_ladder(problem, backend, cfg, progress=progress, should_stop=should_stop,
                        deadline=deadline, seed=None, heartbeat=heartbeat, stages=stages,
                        resume=None if warm is None else LadderState([], warm, None, 0))
    record: dict[str, Any] = {
        **start.record(), "entered_stage": stages[0].index, **written,
        "multipliers": warm is not None,
        "iterations": sum(st.iterations for st in result.stages),
        "used": False, "message": ""}
    if not result.success:
        record.update(message=result.message.replace("seed None: ", ""),
                      wall_time_s=time.monotonic() - t0)
        return None, record
    req = {**solved_record(request, problem, params, result.fallbacks, timings),
           "seed_used": None, "seeding": {"strategy": "neighbour"}, "start": record}
    traj = extract_trajectory(problem, task.name, req, result.stages, size)
    traj.point = solver_point(problem, result.warm)
    report = verify(traj, problem, task, params, request, cfg, settings)
    record["wall_time_s"] = time.monotonic() - t0
    req["elapsed_s"] = record["wall_time_s"]
    if not report["passed"]:
        record["message"] = f"verification failed: {failure_summary(report)}"
        return None, record
    record["used"] = True
    return traj, record


class _StageSaver:
    """run_ladder's ``on_state``: the seed's checkpoint, written after every solved stage.
    A checkpoint that cannot be written (a worker without the controller's file system)
    does not fail the solve: the error is kept for the trajectory's record."""

    def __init__(self, path: Path, problem: Problem, key: str, seed: int,
                 seeding: dict[str, Any], coarse_record: dict[str, Any] | None,
                 history: list[dict[str, Any]], clock_offset: float) -> None:
        self.path, self.problem, self.key, self.seed = path, problem, key, seed
        self.seeding, self.coarse_record, self.history = seeding, coarse_record, history
        self.clock_offset = clock_offset  # + time.monotonic(): the seed's planner time
        self.errors: list[str] = []

    def __call__(self, state: LadderState) -> None:
        try:
            save_checkpoint(self.path, Checkpoint(
                self.key, self.seed, state, variable_values(self.problem.m),
                list(self.history), self.seeding, self.coarse_record,
                self.clock_offset + time.monotonic()))
        except OSError as exc:
            self.errors.append(f"after stage {state.stages[-1].index}: {exc}")


def settings_record(cfg: LadderConfig, settings: PlannerSettings) -> dict[str, Any]:
    """The settings that choose a seed's path through the ladder (a checkpoint's key)."""
    ladder = asdict(cfg)
    if ladder["time_cap_from"] == "previous":  # keeps the checkpoints from before the option
        del ladder["time_cap_from"]
    return {"ladder": ladder, "seeding": settings.seeding,
            "rate_range": settings.rate_range, "seeded_ladder": settings.seeded_ladder,
            "coarse": asdict(settings.coarse)}


class _CoarseMesh:
    """The coarse problem of one plan (coarse_start.py): built once, solved once per seed."""

    def __init__(self, problem: Problem, backend: Backend, settings: PlannerSettings) -> None:
        self.problem, self.backend, self.settings = problem, backend, settings

    @classmethod
    def build(cls, request: PlanRequest, settings: PlannerSettings,
              robot: Any) -> _CoarseMesh | None:
        """None when the settings ask for no coarse start or the mesh would be too small."""
        from traj_gen.optimize.backends import get_backend

        nodes = settings.coarse.nodes(request.nodes)
        if nodes is None or nodes >= request.nodes:
            return None
        built, _kept = built_problem(replace(request, nodes=nodes), robot,
                                     lambda: get_backend(request.backend))
        return cls(built.problem, built.backend, settings)

    def start(self, fine: Problem, seed: int, cfg: LadderConfig,
              gait: GaitSeed | None = None, *, should_stop: Callable[[], bool] | None,
              deadline: float | None,
              heartbeat: Callable[[Heartbeat], None] | None) -> dict[str, Any]:
        """Seed and solve the coarse ladder, and interpolate its point into ``fine`` if it
        succeeded (else ``fine`` keeps its own seeding). Returns what happened, for the
        trajectory's request record."""
        s = self.settings
        seed_problem(self.problem, seed, s.seeding, s.rate_range, gait)
        mesh = f"coarse N={self.problem.N}"
        beat = None if heartbeat is None else (
            lambda h: heartbeat(replace(h, mesh=mesh)))
        t0 = time.monotonic()
        result = run_ladder(self.problem, self.backend, with_final_eps(cfg, s.coarse.until_eps),
                            should_stop=should_stop, deadline=deadline, seed=seed,
                            heartbeat=beat)
        if result.success:
            interpolate_solution(fine, self.problem)
        # Nothing left to continue when the coarse ladder reached the final eps: restart.
        until = s.coarse.until_eps
        fine_ladder = s.coarse.fine_ladder if until > cfg.final_eps * (1 + 1e-9) else "restart"
        return {"nodes": self.problem.N, "until_eps": until, "fine_ladder": fine_ladder,
                "used": result.success, "message": result.message,
                "wall_time_s": time.monotonic() - t0,
                "iterations": sum(st.iterations for st in result.stages),
                "stages": [asdict(st) for st in result.stages]}


class _Laps:
    """Adds the time since the previous lap to ``timings[name]`` (phases repeat per seed)."""

    def __init__(self, timings: dict[str, float]) -> None:
        self.timings = timings
        self.last = time.perf_counter()

    def __call__(self, name: str) -> None:
        now = time.perf_counter()
        self.timings[name] = self.timings.get(name, 0.0) + now - self.last
        self.last = now


def add_task_checks(report: dict[str, Any], checks: dict[str, tuple[float, float]]) -> None:
    for name, (value, tol) in checks.items():
        report["checks"][name] = {"max": float(value), "tol": float(tol),
                                  "passed": bool(value <= tol)}
    report["passed"] = all(c["passed"] for c in report["checks"].values())
    report["failed"] = [k for k, c in report["checks"].items() if not c["passed"]]
