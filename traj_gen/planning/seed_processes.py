"""solve_seeds(request): a request's seeds, side by side in solver processes, answered as
``plan`` would answer them one after another.

The rule of which result comes back is plan's: the first seed, in the request's order, whose
ladder succeeds and whose trajectory passes verification; none: SolveFailed with every
attempt. Each seed is its own one-seed ``plan`` (solver_process.SolverChild), up to
``processes.seed_workers`` at a time. The lowest seed still undecided is the one waited for:
once it succeeds the others are ended; once it fails, the next one is (it may be done
already). So a seed that crawls no longer holds the others up, and the answer is the one the
seeds would give in turn.

The caller sees what it would see in turn too: the stages (``progress``) and heartbeats of the
seed waited for as they come, a later seed's stages when its turn comes (they were kept),
none of a seed after the one returned.

The time limit and ``should_stop`` are looked at every POLL_S by this process, which ends
the children at once: a cancel is answered within about a second, a time limit at most
DEADLINE_GRACE_S + TERM_GRACE_S after it ran out (a child ends its own solve at the limit
between two Ipopt iterations; one iteration can take minutes). As in turn, the search ends
at a seed that ran out of time, and at one whose solver process died (a crash, the OOM
killer): SolveFailed says how it died.

Neighbour starts side by side (``starts``): one job per start, from the request's first seed
only. ``keep="lowest"``: the answer is the lowest final J of those whose ladder succeeds
and whose trajectory passes verification, once every start is decided (or the time limit
ends the rest); ``keep="first"``: the first such answer, the other starts ended then.
``traj.request["start"]["candidates"]`` lists each start and how it ended. A start with
steps ahead solves them in its job, and each solved step reaches ``on_step`` (the caller
records it) as it comes.

Seeds beside the starts (``seeds_beside``): the request's seeds are queued after the starts,
so a core that no start needs solves them from the beginning, and a core a failed start
leaves takes the next one. They are the fallback, started early. With "first" the answer is
the first that verifies, a start's or a seed's; with "lowest" it is the starts' lowest J
once every start is decided, a seed's only when no start answered, and no seed is begun
after a start has answered. In the caller's process (no children) the jobs run in turn,
starts first, so the seeds are then only tried once every start has failed.

Where there is nothing to gain from a child process the seeds are solved here, in turn
(``ProcessSettings.mode``): one seed without a time limit and without a stop (an
experiment's seed), or this process may not start children (a Dask worker is a daemonic
process). ``traj.request["solve_process"]`` says which, and why.

Stage checkpoints: with one seed to try, the caller's file; with more, one file per seed,
``<checkpoint>.seed<k>`` (seed_checkpoint), so that seeds solving side by side do not write
over each other's and each goes on from its own.
"""

from __future__ import annotations

import math
import multiprocessing as mp
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from multiprocessing.connection import wait
from pathlib import Path
from typing import Any

from traj_gen.errors import Cancelled, InvalidRequest, SolveFailed
from traj_gen.optimize.settings import solver_settings
from traj_gen.planning.solver_process import Outcome, SolverChild, cores, stop_all
from traj_gen.request import PlanRequest
from traj_gen.trajectory import StageStats, Trajectory

POLL_S = 0.2  # how often the stop and the time limit are looked at while children solve
DEADLINE_GRACE_S = 0.5  # after the time limit, the children's own answer is waited for this
CHILD_MODES = ("auto", "always", "never")
_ENDS_ALL = ("cancelled", "invalid", "error")  # an outcome that ends every job
KEEPS = ("lowest", "first")  # which of the neighbour starts' answers is returned


@dataclass(frozen=True)
class ProcessSettings:
    """config/solver.yaml's ``processes`` section.

    seed_workers: seeds solved side by side, each in its own process; 0 = one per core
      this process may use; never more than the seeds to try. 1: one after another.
    solver_process: "auto": in a child process when that gains something (more than one seed
      to try, a time limit or a stop to honour); "always": whenever this process may start
      one; "never": in the caller's process, in turn (the time limit and a stop are then
      looked at only between Ipopt iterations).
    keep_solvers: a solver process that answered waits for the next solve, with the problems
      it built (up to one a core; solver_process.py); False: a new process for every solve.
    """

    seed_workers: int = 0
    solver_process: str = "auto"
    keep_solvers: bool = True

    @classmethod
    def load(cls, overrides: dict[str, Any] | None = None) -> ProcessSettings:
        data = dict(solver_settings().get("processes") or {})
        data.update((overrides or {}).get("processes") or {})
        unknown = sorted(set(data) - set(cls.__dataclass_fields__))
        if unknown:
            raise ValueError(f"processes: unknown settings {unknown}; allowed: "
                             f"{sorted(cls.__dataclass_fields__)}")
        workers = data.get("seed_workers", 0)
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 0:
            raise ValueError(f"processes.seed_workers: allowed 0 (one per core) or a whole "
                             f"number >= 1, got {workers!r}")
        child = data.get("solver_process", "auto")
        if child is True or child is False:  # YAML reads a bare yes/no as a bool
            child = "always" if child else "never"
        if child not in CHILD_MODES:
            raise ValueError(f"processes.solver_process: allowed {list(CHILD_MODES)}, got "
                             f"{child!r}")
        keep = data.get("keep_solvers", True)
        if not isinstance(keep, bool):
            raise ValueError(f"processes.keep_solvers: allowed true or false, got {keep!r}")
        return cls(seed_workers=workers, solver_process=child, keep_solvers=keep)

    def workers(self, n_seeds: int) -> int:
        return max(1, min(self.seed_workers or cores(), n_seeds))

    def mode(self, request: PlanRequest, stoppable: bool, n: int | None = None
             ) -> tuple[bool, str]:
        """(solve ``n`` jobs in child processes?, why); ``n``: default the seeds to try."""
        n = len(request.seeds[: request.max_seed_attempts]) if n is None else n
        if self.solver_process == "never":
            return False, "processes.solver_process is 'never'"
        if mp.current_process().daemon:
            return False, ("this process is daemonic (a Dask worker, a multiprocessing pool) "
                           "and may not start children")
        if self.solver_process == "always":
            return True, "processes.solver_process is 'always'"
        reasons = [why for why, holds in (
            (f"{n} seeds or starts", n > 1 and self.workers(n) > 1),
            ("a time limit", request.time_limit > 0), ("a stop to honour", stoppable)) if holds]
        if not reasons:
            return False, "one seed at a time, no time limit and no stop: nothing to gain"
        return True, ", ".join(reasons)


def seed_checkpoint(checkpoint: str | Path | None, seed: int, n_seeds: int) -> Path | None:
    """Seed ``seed``'s stage checkpoint file: ``checkpoint`` itself when it is the only seed
    to try, else ``<checkpoint>.seed<seed>``."""
    if checkpoint is None:
        return None
    path = Path(checkpoint)
    return path if n_seeds == 1 else path.with_name(f"{path.name}.seed{seed}")


def seed_checkpoints(checkpoint: str | Path | None, request: PlanRequest) -> list[Path]:
    """Every stage checkpoint file a solve of ``request`` may have left (to remove them)."""
    seeds = request.seeds[: request.max_seed_attempts]
    return [p for s in seeds if (p := seed_checkpoint(checkpoint, s, len(seeds))) is not None]


def remove_checkpoints(checkpoint: str | Path | None, request: PlanRequest) -> None:
    """Drop every stage checkpoint of ``request`` (its trajectory is recorded), with a
    half-written one a solver process ended in mid-write left behind."""
    for path in seed_checkpoints(checkpoint, request):
        path.unlink(missing_ok=True)
        path.with_name(f"{path.name}.tmp").unlink(missing_ok=True)


def solve_seeds(request: PlanRequest, progress: Callable[[StageStats], None] | None = None,
                should_stop: Callable[[], bool] | None = None, *, settings: Any = None,
                heartbeat: Callable[[Any], None] | None = None,
                gait: Trajectory | None = None, checkpoint: str | Path | None = None,
                processes: ProcessSettings | None = None, starts: list[Any] | None = None,
                keep: str = "first", seeds_beside: bool = False,
                on_step: Callable[[PlanRequest, Trajectory], None] | None = None,
                **plan_options: Any) -> Trajectory:
    """``plan(request, ...)``'s answer (module docstring): the same arguments, the same
    errors. ``processes``: default config/solver.yaml's. ``starts``: NeighbourStarts to solve
    side by side instead of the seeds, keeping the lowest J or the first answer (``keep``:
    KEEPS), with the request's seeds queued after them when ``seeds_beside``.
    ``plan_options``: more of plan's
    keyword arguments, handed to every seed's plan as they are (picklable: a solver process
    gets a copy)."""
    request.validate()  # before it is split: no seed to try is a bad request, not a failure
    if keep not in KEEPS:
        raise ValueError(f"keep: allowed {list(KEEPS)}, got {keep!r}")
    processes = processes or ProcessSettings.load()
    seeds = list(request.seeds[: request.max_seed_attempts])
    jobs = [_Job(k, replace(request, seeds=[s], max_seed_attempts=1),
                 seed_checkpoint(checkpoint, s, len(seeds))) for k, s in enumerate(seeds)]
    if starts:
        one = replace(request, seeds=request.seeds[:1], max_seed_attempts=1)
        jobs = [_Job(k, one, None, {"start": st}) for k, st in enumerate(starts)] + [
            replace(job, index=len(starts) + job.index) for job in jobs if seeds_beside]
    in_children, why = processes.mode(request, should_stop is not None, len(jobs))
    workers = processes.workers(len(jobs)) if in_children else 1
    t0 = time.monotonic()
    deadline = t0 + request.time_limit if request.time_limit > 0 else None
    turn = _Turn(jobs, progress, heartbeat, keep=keep if starts else None,
                 on_step=on_step)
    if in_children:
        _run_children(turn, workers, should_stop, deadline,
                      dict(plan_options, settings=settings, gait=gait),
                      keep=processes.keep_solvers)
    else:
        _run_here(turn, should_stop, deadline, dict(plan_options, settings=settings, gait=gait))
    traj = turn.answer(t0)
    traj.request["solve_process"] = {
        "children": in_children, "workers": workers, "why": why}
    return traj


@dataclass
class _Job:
    index: int
    request: PlanRequest
    checkpoint: Path | None
    options: dict[str, Any] = field(default_factory=dict)  # its own plan options (a start)
    outcome: Outcome | None = None
    began: bool = False  # its solve was started (a job still queued at the answer was not)

    @property
    def seed(self) -> int:
        return self.request.seeds[0]

    @property
    def start(self) -> Any:
        """Its NeighbourStart, or None: a seed's job."""
        return self.options.get("start")

    @property
    def answered(self) -> bool:
        return self.outcome is not None and self.outcome.kind == "trajectory"


class _Turn:
    """The seeds in order; the one whose turn it is gets its stages to the caller live.
    ``keep`` (neighbour starts, not seeds): the answer is the lowest J of the starts
    ("lowest"; a seed beside them only when no start answered) or the first that answers
    ("first", a start or a seed), not the first in order that succeeds (module docstring)."""

    def __init__(self, jobs: list[_Job], progress: Callable[[StageStats], None] | None,
                 heartbeat: Callable[[Any], None] | None, keep: str | None = None,
                 on_step: Callable[[PlanRequest, Trajectory], None] | None = None) -> None:
        self.jobs, self.progress, self.heartbeat = jobs, progress, heartbeat
        self.keep, self.on_step = keep, on_step
        self.at = 0  # index of the seed whose outcome decides next
        self.kept: dict[int, list[StageStats]] = {j.index: [] for j in jobs}
        self.seen: dict[int, list[StageStats]] = {j.index: [] for j in jobs}
        self.last_beat: dict[int, Any] = {}

    def stage(self, job: _Job, stage: StageStats) -> None:
        self.seen[job.index].append(stage)
        if job.index == self.at:
            self._tell(stage)
        else:
            self.kept[job.index].append(stage)

    def beat(self, job: _Job, beat: Any) -> None:
        self.last_beat[job.index] = beat
        if job.index == self.at and self.heartbeat is not None:
            self.heartbeat(beat)

    def step(self, _job: _Job, solved: tuple[PlanRequest, Trajectory]) -> None:
        if self.on_step is not None:
            self.on_step(*solved)

    def _tell(self, stage: StageStats) -> None:
        if self.progress is not None:
            self.progress(stage)

    def settle(self) -> bool:
        """Move past every decided failure; True once the answer is known: a success, an
        error to raise, a seed that ran out of time (as plan, the search ends there), or
        every seed failed."""
        if self.keep is not None:
            return self._settled_keeping()
        while self.at < len(self.jobs):
            job = self.jobs[self.at]
            if job.outcome is None:
                return False
            if job.outcome.kind != "failed" or _ran_out_of_time(job.outcome):
                return True
            self._pass_turn()
        return True

    def _pass_turn(self) -> None:
        """The next job's turn: the stages it has solved so far go to the caller now."""
        self.at += 1
        if self.at < len(self.jobs):
            for stage in self.kept[self.at]:
                self._tell(stage)
            self.kept[self.at].clear()

    def wanted(self, job: _Job) -> bool:
        """Is ``job`` still worth beginning? A seed beside the starts is not once a start has
        answered: that answer is kept before any seed's."""
        return job.start is not None or self.keep is None or not any(
            j.answered for j in self.jobs if j.start is not None)

    def _settled_keeping(self) -> bool:
        """settle() for the neighbour starts (``keep``) and the seeds beside them. The turn
        (whose stages the caller sees live) passes on from a job that failed, so the stages
        of a seed that answers after the starts failed reach the caller too."""
        if any(j.outcome is not None and j.outcome.kind in _ENDS_ALL for j in self.jobs):
            return True
        while self.at < len(self.jobs) - 1 and self.jobs[self.at].outcome is not None \
                and not self.jobs[self.at].answered:
            self._pass_turn()
        starts_decided = all(j.outcome is not None for j in self.jobs if j.start is not None)
        if any(j.answered for j in self.jobs) and (self.keep == "first" or starts_decided):
            return True
        if all(j.outcome is not None for j in self.jobs):
            self.at = len(self.jobs) - 1  # every attempt goes into the failure
            return True
        return False

    def answer(self, t0: float) -> Trajectory:
        """The decided seed's trajectory, or the error: SolveFailed with the attempts of
        every seed up to the decided one, in order."""
        if self.keep is not None:
            best = self._kept()
            if best is not None:
                return best
        out_of_time = False
        attempts: list[Any] = []
        timings: dict[str, float] = {}
        size: dict[str, int] = {}
        for job in self.jobs[: self.at + 1]:
            out = job.outcome
            if out is None:
                break
            if out.kind == "trajectory":
                return out.value
            if out.kind == "cancelled":
                raise Cancelled(out.value)
            if out.kind == "invalid":
                field, message = out.value
                raise InvalidRequest(field, message.split(": ", 1)[-1])
            if out.kind == "error":
                raise RuntimeError(f"seed {job.seed}: the solver process raised {out.value}")
            who = f"seed {job.seed}" if job.start is None else f"start {job.start.source}"
            if out.kind == "died":
                attempts.append(_attempt(job.seed, self.seen[job.index],
                                         f"{who}: {out.message}"))
                if self.keep is not None:
                    continue
                break  # as a crash in this process would: no seed after it
            message, tried, took, problem_size = out.value
            attempts += tried or [_attempt(job.seed, [], f"{who}: {message}")]
            for k, v in (took or {}).items():
                timings[k] = timings.get(k, 0.0) + v
            size = size or dict(problem_size or {})
            if _ran_out_of_time(out):
                out_of_time = True
                if self.keep is None:
                    break
        tried = ", ".join(a.message for a in attempts) or "no seed tried"
        text = f"no seed succeeded ({len(attempts)} tried): {tried}"
        if any(j.start is not None for j in self.jobs):
            text = f"no start or seed succeeded ({len(attempts)} tried): {tried}"
        if out_of_time:
            text = f"time_limit reached after {time.monotonic() - t0:.1f} s: {text}"
        raise SolveFailed(text, attempts, timings=timings, problem_size=size)

    def _kept(self) -> Trajectory | None:
        """The kept trajectory of the neighbour starts (the lowest J of those that answered;
        with keep "first", the one that did), else of the first seed beside them that
        answered, recording every start's and every begun seed's end."""
        starts = [j for j in self.jobs if j.start is not None and j.answered]
        seeds = [j for j in self.jobs if j.start is None and j.answered]
        if not starts and not seeds:
            return None
        best = min(starts, key=lambda j: float(j.outcome.value.stages[-1].objective)) \
            if starts else seeds[0]
        winner = "another start" if best.start is not None else f"seed {best.seed}"
        candidates = []
        for job in self.jobs:
            if job.start is None and not job.began:
                continue
            entry: dict[str, Any] = {"seed": job.seed} if job.start is None else {
                "neighbour": job.start.source,
                "distance": job.start.distance * (len(job.start.ahead) + 1),
                "steps_ahead": len(job.start.ahead)}
            out = job.outcome
            if job.answered:
                traj = out.value
                entry.update(J=float(traj.stages[-1].objective),
                             iterations=sum(int(s.iterations) for s in traj.stages),
                             wall_time_s=(traj.request.get("start") or {}).get(
                                 "wall_time_s", traj.request.get("elapsed_s")))
            else:
                entry["message"] = _ended(out, "a start" if job.start is None and
                                          best.start is not None else winner)
            candidates.append(entry)
        traj = best.outcome.value
        if best.start is not None:
            traj.request["start"] = {**(traj.request.get("start") or {}), "keep": self.keep,
                                     "candidates": candidates}
            return traj
        tried = [j.start for j in self.jobs if j.start is not None]
        why = "; ".join(f"{c['neighbour']}: {c['message']}" for c in candidates
                        if "neighbour" in c)
        traj.request["start"] = {**tried[0].record(), "used": False, "message": why,
                                 "tried": [st.source for st in tried], "keep": self.keep,
                                 "candidates": candidates}
        return traj

    def running(self, job: _Job) -> Any:
        """The heartbeat of the stage ``job`` is in, or None (none yet; between stages)."""
        beat, done = self.last_beat.get(job.index), self.seen[job.index]
        return None if beat is None or (done and done[-1].index >= beat.stage) else beat

    def out_of_time(self, job: _Job) -> None:
        """``job`` was ended at the time limit: its attempt, as the ladder records one."""
        beat = self.running(job)
        done = self.seen[job.index]
        if beat is None and done and not done[-1].success:
            # Its ladder had ended at that stage; the child was ended before it answered.
            last = done[-1]
            job.outcome = Outcome("failed", (
                "", [_attempt(job.seed, [*done],
                              f"seed {job.seed}: stage {last.index} ended '{last.status}'; "
                              "its solver process was ended at the time limit")], {}, {}))
            return
        index = beat.stage if beat is not None else (done[-1].index + 1 if done else 0)
        eps = beat.eps if beat is not None else math.nan
        where = f"during stage {index}" + ("" if beat is None else f" (eps = {eps:g})")
        stage = StageStats(index, eps, beat.objective if beat is not None else "",
                           "time_limit", False, beat.iterations if beat is not None else 0,
                           beat.elapsed if beat is not None else 0.0, math.nan, math.nan,
                           solves=0)
        self.stage(job, stage)
        job.outcome = Outcome("failed", (
            "", [_attempt(job.seed, [*done],
                          f"seed {job.seed}: time_limit reached {where}; its solver process "
                          "was ended")], {}, {}))


def _attempt(seed: int, stages: list[StageStats], message: str) -> Any:
    from traj_gen.planning.planner import SeedAttempt

    return SeedAttempt(seed, list(stages), message)


def _run_here(turn: _Turn, should_stop: Callable[[], bool] | None, deadline: float | None,
              options: dict[str, Any]) -> None:
    """The seeds in turn, in this process (plan's own time limit and stop checks)."""
    from traj_gen.planning.planner import load_robot_model, plan

    robot = options.pop("robot", None)
    for job in turn.jobs:
        robot = robot if robot is not None else load_robot_model(job.request.robot)
        request = job.request if deadline is None else replace(
            job.request, time_limit=max(deadline - time.monotonic(), 1e-9))
        job.began = True
        try:
            traj = plan(request, progress=lambda s, job=job: turn.stage(job, s),
                        should_stop=should_stop, robot=robot,
                        heartbeat=None if turn.heartbeat is None
                        else lambda h, job=job: turn.beat(job, h),
                        checkpoint=job.checkpoint,
                        on_step=lambda r, t, job=job: turn.step(job, (r, t)),
                        **options, **job.options)
            job.outcome = Outcome("trajectory", traj)
        except SolveFailed as exc:
            job.outcome = Outcome("failed", (str(exc), exc.attempts, exc.timings,
                                             exc.problem_size))
        if turn.settle():
            return


def _ended(outcome: Outcome | None, winner: str = "another start") -> str:
    if outcome is None or outcome.kind == "stopped":  # the answer came from another job
        return f"not finished: {winner} answered first"
    if outcome.kind == "failed":
        return str(outcome.value[0] or (outcome.value[1][0].message if outcome.value[1]
                                        else "failed"))
    return outcome.message or str(outcome.value or outcome.kind)


def _ran_out_of_time(outcome: Outcome) -> bool:
    _message, attempts, _timings, _size = outcome.value
    return any(s.status == "time_limit" for a in attempts for s in a.stages)


def _run_children(turn: _Turn, workers: int, should_stop: Callable[[], bool] | None,
                  deadline: float | None, options: dict[str, Any], keep: bool = True) -> None:
    """Up to ``workers`` seeds at a time in solver processes, until ``turn`` is settled."""
    children: dict[int, SolverChild] = {}
    pending = list(turn.jobs)
    try:
        while True:
            while pending and len(children) < workers:
                job = pending.pop(0)
                if not turn.wanted(job):
                    continue
                job.began = True
                children[job.index] = SolverChild(
                    job.request, {**options, **job.options}, checkpoint=job.checkpoint,
                    deadline=deadline, heartbeats=turn.heartbeat is not None, keep=keep)
            wait([w for c in children.values() for w in c.waitables], timeout=POLL_S)
            for index, child in list(children.items()):
                job = turn.jobs[index]
                for kind, value in child.messages():
                    {"stage": turn.stage, "beat": turn.beat, "step": turn.step}[kind](job, value)
                if child.outcome is not None:
                    job.outcome = children.pop(index).outcome
            if turn.settle():
                return
            if should_stop is not None and should_stop():
                raise Cancelled(_where(turn, "stopped"))
            if deadline is not None and time.monotonic() >= deadline + DEADLINE_GRACE_S:
                _time_up(turn, children)
                return
    finally:
        stop_all(list(children.values()))


def _time_up(turn: _Turn, children: dict[int, SolverChild]) -> None:
    """The time limit has passed: the running seeds are ended, each an attempt that ran out
    of time; the search ends at the one whose turn it was."""
    stop_all(list(children.values()))
    for index in sorted(children):
        turn.out_of_time(turn.jobs[index])
    children.clear()
    turn.settle()


def _where(turn: _Turn, what: str) -> str:
    job = turn.jobs[min(turn.at, len(turn.jobs) - 1)]
    beat = turn.running(job)
    done = turn.seen[job.index]
    if beat is not None:
        mesh = f", {beat.mesh}" if beat.mesh else ""
        stage = f"during stage {beat.stage} (eps = {beat.eps:g}{mesh})"
    else:
        stage = f"after stage {done[-1].index}" if done else "before its first stage"
    return f"{what} {stage} of seed {job.seed}; its solver process was ended"
