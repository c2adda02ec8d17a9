"""The epsilon ladder of 3.2.6: the schedule, the per-stage warm-start policy and the stage
success rule. The ladder never knows which backend runs (it only sees backends.base types).

Schedule: eps = eps_start (1000) with J_initialize, then J_time while eps > torque_switch_eps
(1), then J_torque with the time cap (3.39) once eps <= 1; eps divided by ``factor`` (10) per
stage down to ``final_eps`` (the last stage is exactly final_eps). The cap is
``time_cap_factor`` (2) times T_max, the duration of the previous stage's solution (the
thesis's "previous iteration", literally: ``time_cap_from: previous``), so the cap may grow
by the factor at every torque stage. ``time_cap_from: time_stage`` holds T_max at the last
minimum-time stage's duration instead, for every torque stage: a reading to test the
previous one against (docs/formulation.md, "Costs and the schedule").

Warm start: every stage starts from the previous stage's primal point. Multipliers are
passed too when the policy for that stage's objective says so (``warm_multipliers``; its
optional "final" entry decides for the last stage); if such a stage fails, it is
retried once from the same primal point with cold multipliers (the fallback), and with the
``fallback_options`` of its objective if it has any. An objective with fallback options is
retried even when its first solve was cold (stage 0: its options are the measured fast
ones, its fallback the robust ones; config/solver.yaml says which and why). An objective with
``rescue_options`` has a third solve, cold from the same primal point with those options,
when the retry failed or crawled: its retry is pace-guarded like a warm solve (a cold
retry can crawl too: MUMPS delaying pivots at lg(mu) 4.6, the 45 deg turn's stages 4 and 5
from the gait seed, seed 1, 448 and 606 iterations in 522 and 345 s).

Per-stage settings: ``stage_options`` give each kind of stage (its objective, and "final"
for the last one, "takeover" for the feasibility stage of a coarse start's continuation) its
own Ipopt options, over the ladder-wide ones: an intermediate stage only has to hand the next
one a good start, so it need not be solved to the final tol.

Pace guard: a multiplier warm start can make every iteration far more expensive (measured on
the biped turn's seed 1, stage 1, with the old 1e-9 bound pushes: 16.6 s per iteration
against 0.4-0.8 s in the stages around it, and 0.37 s for the cold retry of the same stage).
So a warm-multiplier solve whose pace exceeds ``slow_warm_factor`` times the median
s/iteration of the plan's earlier stages (_PaceGuard.after) is stopped and the stage falls
back to cold multipliers at once. Its pace is the median of its last ``slow_warm_window``
(10) iterations: the crawl sets in after a healthy stretch, and a mean since the start lagged
it by 30-150 s (biped N = 100; bench/findings.md, 2026-12-18). It judges a solve only
after 10 iterations and ``slow_warm_grace`` s (40): at biped N = 30 a stage of 0.8 s
iterations after one of 0.08 s tripped a factor of 10, and the cold retry took 1437
iterations, more than the warm solve could have cost. It needs a backend that calls the
iteration callback (casadi); the NL-file backends ignore it. A first solve with fallback
options has no previous stage to compare with: its own first 10 iterations are the
reference (``slow_start_factor``, ``slow_start_grace``; its pace is its mean). Measured on
the biped's stage 0 at N = 100: iterations of 0.23-0.29 s for the first 40, then 1.3-1.8 s
once the adaptive barrier update went degenerate (measured 2026-12-16 from
the iteration traces, optimize/iteration_profile.py).
Every pace and grace is the CPU time of the solving thread (time.thread_time; Ipopt and MUMPS
run in it): what the iterations cost, not the machine's load. Judged on wall time, the same
seed took other paths on a busier machine (the 2 m/s steady state's seed 1: J 10.13 one day,
14.39 the next; the 45 deg turn's seed 1 solved, then failed; bench/findings.md,
2026-12-19). Beside two CPU-bound jobs, the monopod's wall time per iteration rose
1.4-2.0x and its CPU time 0.94-1.24x (bench/findings.md, 2026-12-20).

Stage success rule (measured, docs/formulation.md): "solved" succeeds; "acceptable" succeeds
if the constraint violation is <= feasibility_tol; "max_iter" (or a per-stage iteration cap)
at a point with violation <= feasibility_tol succeeds on an *intermediate* stage (the next,
tighter stage starts from a feasible point and usually recovers) but not on the final stage.
A J_initialize stage succeeds at any point with violation <= feasibility_tol, whatever the
status: its objective is a constant, so a feasible point is an optimum (biped N = 50, hip
limit as printed, seed 1: the cold retry of stage 0 ended Ipopt's 'error' at violation 9e-9).
Everything else ("infeasible", "error", "time_limit", infeasible max_iter) fails the seed.

Resume: after every solved stage ``on_state`` gets the ladder's LadderState (its stages so
far, the warm start and T_max the next stage starts from); a run given that state back as
``resume``, on a problem whose variables hold that stage's point, runs only the stages after
it (the planner's stage checkpoints, optimize/checkpoint.py).
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import pyomo.environ as pe

from traj_gen.errors import Cancelled
from traj_gen.optimize.backends import SolveOptions, WarmStart
from traj_gen.optimize.costs import OBJECTIVES, WEIGHTS, objective_value
from traj_gen.optimize.iteration_profile import summarize
from traj_gen.trajectory import StageStats


@dataclass(frozen=True)
class Stage:
    index: int
    eps: float
    objective: str  # "initialize" | "time" | "torque"
    # Hand this stage's multipliers to the next one (when its objective's policy asks)?
    pass_multipliers: bool = True
    # A J_initialize stage that takes over another mesh's solution (continue_after): its
    # start is nearly feasible, so it may want other options ("takeover" in stage_options).
    takeover: bool = False
    # The first stage from a solved neighbour's point (enter_at): "neighbour" stage_options.
    neighbour: bool = False


@dataclass
class LadderConfig:
    eps_start: float = 1e3
    factor: float = 10.0
    final_eps: float = 1e-4
    torque_switch_eps: float = 1.0
    time_cap_factor: float = 2.0
    time_cap_from: str = "previous"  # T_max of (3.39): "previous" stage | last "time_stage"
    tol: float = 1e-6
    mu_strategy: str | None = "adaptive"
    max_iter_first: int = 3000
    max_iter: int = 1500
    feasibility_tol: float = 1e-6
    # per objective: pass the previous stage's multipliers? "final" (optional) decides for
    # the last stage, over its objective's entry.
    warm_multipliers: dict[str, bool] = field(
        default_factory=lambda: {"initialize": False, "time": True, "torque": False})
    warm_extra: dict[str, Any] = field(default_factory=lambda: {
        "warm_start_bound_push": 1e-6, "warm_start_mult_bound_push": 1e-6, "mu_init": 1e-4})
    ipopt_extra: dict[str, Any] = field(default_factory=dict)
    print_level: int = 0
    # Wall-time cap of each stage, s, its fallback solve included (None: only the request's
    # time_limit applies). A stage that hits it ends "time_limit" and fails the seed.
    stage_time_limit: float | None = None
    # Ask the solver for its timing statistics (StageStats.linear_algebra_time).
    timing_statistics: bool = False
    # The pace guard (module docstring); None turns it off. It judges a warm solve only
    # after slow_warm_grace s: on small problems a wrong trip costs more than it can save.
    slow_warm_factor: float | None = 4.0
    slow_warm_grace: float = 40.0  # s
    # The warm solve's pace: the median of its last this many iterations (None: its mean
    # since the start).
    slow_warm_window: int | None = 10
    # Raw Ipopt options per kind of stage, over everything above: STAGE_KINDS name the
    # stages of one objective, and "final" the last stage (applied after its objective's).
    stage_options: dict[str, dict[str, Any]] = field(default_factory=dict)
    # Per objective, Ipopt options of the retry of a failed first solve (cold, from the
    # same primal point). A kind listed here is retried even without warm multipliers, and
    # its first solve is pace-guarded against its own first iterations: stopped when its
    # mean s/iteration after them exceeds slow_start_factor x theirs, judged after
    # slow_start_grace s (None: off).
    fallback_options: dict[str, dict[str, Any]] = field(default_factory=dict)
    # Per objective, Ipopt options of a third solve (cold, from the same primal point) when
    # the retry failed, or slowed past the pace guard (judged like a warm solve): a kind
    # listed here has its retry guarded.
    rescue_options: dict[str, dict[str, Any]] = field(default_factory=dict)
    slow_start_factor: float | None = 3.0
    slow_start_grace: float = 30.0  # s
    # Keep every iteration's trace and summarize it per stage (StageStats.profile).
    trace_iterations: bool = True

    @classmethod
    def from_dict(cls, data: dict[str, Any] | None) -> LadderConfig:
        data = dict(data or {})
        known = {f for f in cls.__dataclass_fields__}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError(f"unknown ladder options {unknown}")
        if data.get("time_cap_from", "previous") not in TIME_CAP_FROM:
            raise ValueError(f"ladder.time_cap_from: allowed {list(TIME_CAP_FROM)}, got "
                             f"{data['time_cap_from']!r}")
        for key, allowed in (("stage_options", STAGE_KINDS), ("fallback_options", OBJECTIVES),
                             ("rescue_options", OBJECTIVES),
                             ("warm_multipliers", (*OBJECTIVES, "final"))):
            kinds = sorted(set(data.get(key) or {}) - set(allowed))
            if kinds:
                raise ValueError(f"ladder.{key}: unknown stage kinds {kinds}; allowed: "
                                 f"{list(allowed)}")
        # Raw Ipopt options: one without a value is a typo (YAML reads "name:value" with no
        # space as a key), which Ipopt would otherwise drop without a word.
        groups = {"ipopt_extra": data.get("ipopt_extra"), "warm_extra": data.get("warm_extra"),
                  **{f"{key}.{kind}": opts for key in ("stage_options", "fallback_options",
                                                       "rescue_options")
                     for kind, opts in (data.get(key) or {}).items()}}
        for where, opts in groups.items():
            empty = sorted(name for name, value in (opts or {}).items() if value is None)
            if empty:
                raise ValueError(f"ladder.{where}: Ipopt options without a value {empty} "
                                 "(YAML needs a space after the colon: 'name: value')")
        return cls(**data)

    def wants_multipliers(self, stage: Stage, final: bool) -> bool:
        """Does ``stage`` start from the previous stage's multipliers, where it has them?"""
        policy = "final" if final and "final" in self.warm_multipliers else stage.objective
        return bool(self.warm_multipliers.get(policy, False))

    def options_for(self, stage: Stage, final: bool, warm_multipliers: bool) -> dict[str, Any]:
        """The raw Ipopt options of one solve of ``stage``, over SolveOptions' named fields."""
        extra = dict(self.ipopt_extra)
        if warm_multipliers:
            extra.update(self.warm_extra)
        extra.update(self.stage_options.get(stage.objective) or {})
        if stage.takeover:
            extra.update(self.stage_options.get("takeover") or {})
        if stage.neighbour:
            extra.update(self.stage_options.get("neighbour") or {})
        if final:
            extra.update(self.stage_options.get("final") or {})
        return extra


STAGE_KINDS = ("initialize", "time", "torque", "final", "takeover", "neighbour")
TIME_CAP_FROM = ("previous", "time_stage")


def schedule(cfg: LadderConfig) -> list[Stage]:
    """The stages from eps_start down to final_eps (inclusive)."""
    stages: list[Stage] = []
    eps = cfg.eps_start
    index = 0
    while True:
        if index == 0:
            obj = "initialize"
        elif eps > cfg.torque_switch_eps * (1 + 1e-9):
            obj = "time"
        else:
            obj = "torque"
        stages.append(Stage(index, eps, obj))
        if eps <= cfg.final_eps * (1 + 1e-9):
            break
        index += 1
        eps = max(eps / cfg.factor, cfg.final_eps)
    return stages


@dataclass(frozen=True)
class Heartbeat:
    """Where a running stage is: for people watching a long solve."""

    stage: int
    eps: float
    objective: str
    iterations: int  # callbacks so far in this stage (each solve's iteration 0 included)
    elapsed: float  # s since the stage began
    inf_pr: float  # the primal infeasibility of the last iteration
    mesh: str = ""  # which mesh solves, when a plan solves more than one ("coarse N=25")


@dataclass
class LadderState:
    """Where a ladder stands after its last solved stage: what the next stage starts from,
    besides the variables' values."""

    stages: list[StageStats]
    warm: WarmStart | None
    t_max: float | None
    fallbacks: int
    # CPU s/iteration of every solve so far: the pace guard's reference
    earlier: list[float] = field(default_factory=list)


@dataclass
class LadderResult:
    stages: list[StageStats]
    success: bool
    message: str = ""
    fallbacks: int = 0
    # The last successful stage's primal-dual point: where a further stage would start.
    warm: WarmStart | None = None


def stage_ok(status: str, violation: float, final: bool, cfg: LadderConfig,
             objective: str = "") -> bool:
    """The stage success rule (module docstring)."""
    feasible = violation <= cfg.feasibility_tol
    if objective == "initialize" and feasible:
        return True
    if status == "solved":
        return True
    if status == "acceptable":
        return feasible
    if status == "max_iter":
        return feasible and not final
    return False


def _snapshot(model: pe.ConcreteModel) -> list[tuple[Any, Any]]:
    return [(v, v.value) for v in model.component_data_objects(pe.Var, descend_into=True)]


def _restore(snap: list[tuple[Any, Any]]) -> None:
    for v, val in snap:
        v.set_value(val, skip_validation=True)


def run_ladder(problem: Any, backend: Any, cfg: LadderConfig, *,
               progress: Callable[[StageStats], None] | None = None,
               should_stop: Callable[[], bool] | None = None,
               deadline: float | None = None, seed: int | None = None,
               heartbeat: Callable[[Heartbeat], None] | None = None,
               stages: list[Stage] | None = None, resume: LadderState | None = None,
               on_state: Callable[[LadderState], None] | None = None) -> LadderResult:
    """Run ``stages`` (default: schedule(cfg)) on an already seeded and prepared problem.
    Raises Cancelled.

    ``heartbeat`` is called after every Ipopt iteration (backends with an iteration
    callback): the caller throttles it (planning.progress.heartbeat_printer). A J_initialize
    stage, wherever it is in ``stages``, gets stage 0's iteration cap, options and fallback
    (continue_after builds such a list). ``resume`` and ``on_state``: the module docstring.
    """
    stages = list(stages) if stages is not None else schedule(cfg)
    if not stages:
        raise ValueError("run_ladder: no stages to run")
    start = resume or LadderState([], None, None, 0)
    if start.stages:
        stages = [st for st in stages if st.index > start.stages[-1].index]
        if not stages:  # saved after its final stage: solved, only its result was lost
            return LadderResult(list(start.stages), True, "", start.fallbacks, start.warm)
    stats: list[StageStats] = list(start.stages)
    warm: WarmStart | None = start.warm
    t_max: float | None = start.t_max
    fallbacks = start.fallbacks
    name = getattr(backend, "name", "")
    stop = should_stop or (lambda: False)

    pace: _PaceGuard | None = None  # the guard of the solve running now, if any
    earlier: list[float] = list(start.earlier)  # CPU s/iteration: the guard's reference
    running: dict[str, Any] = {}  # the stage now solving, its start and iterations so far

    def callback(_it: int, _obj: float, inf: float) -> bool:
        if heartbeat is not None:
            st, running["count"] = running["stage"], running["count"] + 1
            heartbeat(Heartbeat(st.index, st.eps, st.objective, running["count"],
                                time.monotonic() - running["t0"], inf))
        return bool(stop()) or (pace is not None and pace.tick())

    for st in stages:
        if stop():
            raise Cancelled(f"stopped before stage {st.index} (eps = {st.eps:g})")
        w_time, w_torque = WEIGHTS[st.objective]
        cap = 1e6
        if st.objective == "torque":
            cap = cfg.time_cap_factor * (t_max if t_max is not None else problem.duration())
        problem.set_stage(st.eps, w_time, w_torque, cap)
        final = st is stages[-1]
        use_mult = cfg.wants_multipliers(st, final) and warm is not None \
            and warm.has_multipliers
        snap = _snapshot(problem.m)
        fallback = dict(cfg.fallback_options.get(st.objective) or {})
        rescue = dict(cfg.rescue_options.get(st.objective) or {})
        # (warm multipliers?, options over the stage's) per solve: a failed first solve is
        # retried once, cold and with the stage kind's fallback options; a failed or paced
        # out retry, once more with its rescue options, where the kind has them.
        attempts: list[tuple[bool, dict[str, Any]]] = [(use_mult, {})]
        if use_mult or fallback:
            attempts.append((False, fallback))
            if rescue:
                attempts.append((False, rescue))
        results: list[Any] = []
        failures: list[str] = []  # why each solve before the last failed
        stage_t0 = time.monotonic()
        running.update(stage=st, t0=stage_t0, count=0)  # a retry counts on
        for attempt, (mult, over) in enumerate(attempts):
            remaining = None if deadline is None else deadline - time.monotonic()
            stage_left = None if cfg.stage_time_limit is None else (
                cfg.stage_time_limit - (time.monotonic() - stage_t0))
            if attempt and stage_left is not None and stage_left <= 0:
                break  # the warm attempt used the stage's time: its failure stands
            if attempt:
                _restore(snap)
                fallbacks += 1
            cap_s = _min_or_none(remaining, stage_left)
            if remaining is not None and remaining <= 0:
                stats.append(StageStats(st.index, st.eps, st.objective, "time_limit", False, 0,
                                        0.0, math.nan, math.nan, name, solves=0))
                if progress is not None:  # the caller sees which stage the deadline ended
                    progress(stats[-1])
                return LadderResult(stats, False, f"seed {seed}: time limit reached before "
                                    f"stage {st.index} (eps = {st.eps:g})", fallbacks)
            extra = cfg.options_for(st, final, mult)
            extra.update(over)
            retry_guarded = attempt == 1 and len(attempts) == 3  # a rescue follows it
            if stats and (mult or retry_guarded):
                pace = _PaceGuard.after(stats[-1], cfg, earlier,
                                        "warm solve" if mult else "cold retry")
            elif (attempt == 0 and fallback) or retry_guarded:
                pace = _PaceGuard.self_paced(cfg)
            else:
                pace = None
            opts = SolveOptions(
                tol=cfg.tol,
                max_iter=cfg.max_iter_first if st.objective == "initialize" else cfg.max_iter,
                max_wall_time=cap_s, mu_strategy=cfg.mu_strategy,
                print_level=cfg.print_level, extra=extra, warm_start_multipliers=mult,
                iteration_callback=None if should_stop is None and pace is None
                and heartbeat is None else callback,
                timing_statistics=cfg.timing_statistics, trace_iterations=cfg.trace_iterations)
            res = backend.solve(problem.m, opts, warm if mult else None)
            results.append(res)
            if stop():
                raise Cancelled(f"stopped during stage {st.index} (eps = {st.eps:g})")
            cv = float(max(res.constraint_violation, res.bound_violation))
            ok = stage_ok(res.status, cv, final, cfg, st.objective) and np.isfinite(cv)
            if not ok and attempt < len(attempts) - 1:
                kind = ("warm" if mult else "first") if attempt == 0 else "cold retry"
                failures.append(pace.describe() if pace is not None and pace.tripped
                                else f"{kind} solve ended '{res.status}'")
            s = StageStats(
                index=st.index, eps=st.eps, objective_name=st.objective, status=res.status,
                success=ok, iterations=sum(int(r.iterations or 0) for r in results),
                wall_time=sum(float(r.wall_time) for r in results),
                objective=objective_value(problem, st.objective), constraint_violation=cv,
                backend=res.backend or name, solves=len(results),
                eval_time=_sum_or_none(r.eval_time for r in results),
                solver_time=_sum_or_none(r.solver_time for r in results),
                linear_algebra_time=_sum_or_none(r.linear_algebra_time for r in results),
                fallback_reason="; then ".join(failures[:len(results) - 1]),
                solver_status=str(res.raw_status or ""),
                profile=summarize(r.trace for r in results if r.trace))
            # Out of time is not a bad warm start: a cold retry would only spend more of it.
            if ok or attempt == len(attempts) - 1 or res.status == "time_limit":
                break
        stats.append(s)
        for r in results:  # iteration 0's time is the setup before it
            earlier.extend(t for t in (r.trace or {}).get("cpu_time", [])[1:]
                           if math.isfinite(t))
        if progress is not None:
            progress(s)
        if not s.success:
            # "error" is many things; the solver's own name says which (backends differ)
            said = f" ({s.solver_status})" if s.status == "error" and s.solver_status else ""
            msg = (f"seed {seed}: stage {st.index} (eps = {st.eps:g}, {st.objective}) "
                   f"ended '{s.status}'{said} with violation {cv:.2e}")
            return LadderResult(stats, False, msg, fallbacks)
        warm = res.warm if st.pass_multipliers else None
        if cfg.time_cap_from == "previous" or st.objective != "torque":
            t_max = problem.duration()
        if on_state is not None:
            on_state(LadderState(list(stats), warm, t_max, fallbacks, list(earlier)))
    return LadderResult(stats, True, "", fallbacks, warm)


class _PaceGuard:
    """Trips when the attempt's pace, after at least MIN_ITERATIONS and ``grace`` s, exceeds
    ``limit`` s per iteration, all in the solving thread's CPU time (module docstring: the
    load of the machine must not choose the path). The pace is the median of the last
    ``window`` iterations, or with ``window`` None the mean since the first. The grace keeps
    a short window from tripping on the monopod's slow stretches: a warm torque stage there
    had 10x slower iterations for a while and still converged (a 5-iteration window without
    a grace tripped there, and the cold retry then hit max_iter)."""

    MIN_ITERATIONS = 10

    def __init__(self, limit: float | None, reference: float | None, reference_from: str,
                 grace: float = 0.0, factor: float | None = None,
                 window: int | None = None, label: str = "warm solve") -> None:
        self.limit, self.reference, self.reference_from = limit, reference, reference_from
        self.label = label  # which solve it judges, for describe()
        self.grace = grace
        self.factor = factor  # self-paced: limit = factor x this solve's first iterations
        self.window = window
        self.recent: deque[float] = deque(maxlen=window or 1)
        self.first: float | None = None
        self.last = 0.0
        self.count = 0
        self.tripped: float | None = None  # the CPU s per iteration that tripped it

    @classmethod
    def after(cls, previous: StageStats, cfg: LadderConfig,
              earlier: list[float] | None = None,
              label: str = "warm solve") -> _PaceGuard | None:
        """The guard for a warm solve following ``previous`` (None: off, or no reference).

        The reference is the median CPU s/iteration over every iteration of the earlier
        stages (``earlier``, from the iteration traces), else the previous stage's median
        where its profile has one, else its mean wall time per iteration (no trace). A
        stage that was itself slowed by a crawl would otherwise set a limit that lets the
        next one crawl unchecked: biped N = 100, seed 0, stage 5's mean was 2.1 s/iteration
        and its median 0.33 s; the 90 deg turn's stage 4 crawled in its cold retry (361
        iterations in 1459 s), and its median then let stage 5's warm solve run at 4.6 s per
        iteration; with this reference that solve tripped and the stage took 87 s
        (bench/findings.md, 2026-12-18: the pace guard's reference)."""
        if cfg.slow_warm_factor is None or previous.iterations <= 0:
            return None
        median_ms = (previous.profile or {}).get("cpu_ms_per_iteration")
        if earlier:
            reference, where = float(np.median(earlier)), "the earlier stages"
        elif median_ms:
            reference, where = 1e-3 * median_ms, f"stage {previous.index}"
        else:
            reference, where = previous.wall_time / previous.iterations, f"stage {previous.index}"
        return cls(cfg.slow_warm_factor * reference, reference, where,
                   cfg.slow_warm_grace, window=cfg.slow_warm_window, label=label)

    @classmethod
    def self_paced(cls, cfg: LadderConfig) -> _PaceGuard | None:
        """The guard of a solve with nothing before it to compare with (stage 0): its own
        first MIN_ITERATIONS set the reference (None: off)."""
        if cfg.slow_start_factor is None:
            return None
        return cls(None, None, "", cfg.slow_start_grace, cfg.slow_start_factor)

    def tick(self) -> bool:
        """Called once per iteration (the first call is iteration 0); True stops the solve."""
        now = time.thread_time()
        if self.first is None:
            self.first = now
        else:
            self.count += 1
            self.recent.append(now - self.last)
        self.last = now
        if self.limit is None and self.count == self.MIN_ITERATIONS:
            assert self.factor is not None
            self.reference = (now - self.first) / self.count
            self.limit = self.factor * self.reference
            self.first, self.count = now, 0  # judge what comes after the reference
            return False
        if self.limit is not None and self.tripped is None \
                and self.count >= self.MIN_ITERATIONS and now - self.first >= self.grace:
            pace = float(np.median(self.recent)) if self.window \
                else (now - self.first) / self.count
            if pace > self.limit:
                self.tripped = pace
        return self.tripped is not None

    def describe(self) -> str:
        if self.factor is not None:
            return (f"solve slowed to {self.tripped:.3g} CPU s per iteration (limit "
                    f"{self.limit:.3g} s: {self.factor:g}x its first {self.MIN_ITERATIONS} "
                    f"iterations, {self.reference:.3g} s)")
        pace = f"the median of its last {self.window}" if self.window else "its mean"
        return (f"{self.label} slowed to {self.tripped:.3g} CPU s per iteration ({pace}; limit "
                f"{self.limit:.3g} s; {self.reference_from}: {self.reference:.3g} s)")


def _min_or_none(*values: float | None) -> float | None:
    known = [v for v in values if v is not None]
    return min(known) if known else None


def _sum_or_none(values: Any) -> float | None:
    known = [float(v) for v in values if v is not None]
    return sum(known) if known else None


def continue_after(cfg: LadderConfig, eps: float) -> list[Stage]:
    """The stages of a ladder taken over at ``eps`` from another mesh's solution (a coarse
    start): a J_initialize stage at ``eps`` first, which makes the interpolated point
    feasible on this mesh with stage 0's machinery, then the schedule's stages below
    ``eps``. Its index is that of the schedule's stage at ``eps``. The stage after it starts
    with cold multipliers: biped 2 m/s steady state, N = 100, seed 0, the first torque stage
    took 18 iterations cold from the interpolated point and 157 warm from the feasibility
    stage's multipliers (bench/findings.md, 2026-12-18: a coarse start for the steady
    state and the monopod)."""
    full = schedule(cfg)
    below = [st for st in full if st.eps < eps * (1 - 1e-9)]
    if not below:
        raise ValueError(f"continue_after: no stage of the ladder below eps {eps:g}")
    return [Stage(below[0].index - 1, eps, "initialize", pass_multipliers=False, takeover=True),
            *below]


def enter_at(cfg: LadderConfig, eps: float) -> list[Stage]:
    """The stages of a ladder entered at ``eps`` from a solved neighbour's point (a neighbour
    start, trajectory_start.py): the schedule's stages from ``eps`` down, J_torque only (a
    neighbour is already a minimum-torque solution, and its duration is the time cap's
    T_max). The first has the "neighbour" stage_options."""
    stages = [replace(st, objective="torque") for st in schedule(cfg)
              if st.eps <= eps * (1 + 1e-9) and st.index > 0]
    if not stages:
        raise ValueError(f"enter_at: no stage of the ladder at or below eps {eps:g}")
    stages[0] = replace(stages[0], neighbour=True)
    return stages


def with_final_eps(cfg: LadderConfig, final_eps: float) -> LadderConfig:
    return replace(cfg, final_eps=final_eps)
