"""A small monopod hop through the whole epsilon ladder, for both friction models, and the
independent verifier on the result (including deliberately corrupted copies)."""

from __future__ import annotations

import copy
import os
from dataclasses import replace

import numpy as np
import pytest

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from traj_gen.optimize.ladder import LadderConfig, schedule, stage_ok
from traj_gen.optimize.verify import verify_trajectory
from traj_gen.planning.planner import plan
from traj_gen.request import PlanRequest
from traj_gen.tasks.monopod_hop import MonopodHopParams

FINAL_EPS = 1e-2
N = 14


def _request(friction: str) -> PlanRequest:
    return PlanRequest(friction=friction, mu=0.2, nodes=N, seeds=[0, 1, 2],
                       max_seed_attempts=3, final_eps=FINAL_EPS, backend="casadi",
                       target_speed=1.0)


@pytest.fixture(scope="module")
def robot():
    from traj_gen.model import load_robot

    return load_robot("monopod")


@pytest.fixture(scope="module", params=["cone", "pyramid"])
def solved(request, robot):
    friction = request.param
    seen, beats = [], []
    traj = plan(_request(friction), progress=seen.append, robot=robot, heartbeat=beats.append)
    return friction, traj, (seen, beats)


def test_ladder_reaches_final_eps_and_verifies(solved, robot):
    friction, traj, (seen, _) = solved
    assert traj.success
    assert traj.verification["passed"], traj.verification["failed"]
    assert [s.eps for s in traj.stages][-1] == pytest.approx(FINAL_EPS)
    # Ipopt's own status is kept beside the mapped one
    assert {s.solver_status for s in traj.stages} <= {"Solve_Succeeded",
                                                       "Solved_To_Acceptable_Level"}
    assert [s.objective_name for s in traj.stages[:3]] == ["initialize", "time", "time"]
    assert all(s.objective_name == "torque" for s in traj.stages[3:])
    assert len(seen) >= len(traj.stages)  # progress called once per stage
    assert traj.problem_size["complementarities"] == (2 if friction == "cone" else 6) * N
    # the contact window carries >= 1 BW and the flight nodes carry ~0
    bw = robot.total_mass * robot.g
    first, last = MonopodHopParams().window(N)
    lz = traj.grf[:, 0, 2]
    flight = np.r_[0:first, last + 1:N]
    assert lz[first:last + 1].min() >= bw * (1 - 1e-6)
    assert lz[flight].max() <= FINAL_EPS * 1.01  # N
    assert traj.in_contact[first:last + 1, 0].all() and not traj.in_contact[flight, 0].any()
    # the slacks after every stage are kept, and the last snapshot is the returned solution
    history = traj.extras["stage_history__foot_height"]
    assert history.shape == (N, len(traj.stages), 1)
    np.testing.assert_allclose(history[:, -1], traj.extras["foot_height"])


def test_heartbeat_follows_every_iteration_of_every_stage(solved):
    _, traj, (_, beats) = solved
    assert beats, "no heartbeat"
    for st in traj.stages:
        mine = [b for b in beats if b.stage == st.index]
        assert mine and mine[0].eps == st.eps and mine[0].objective == st.objective_name
        counts = [b.iterations for b in mine]
        assert counts == sorted(counts) and counts[-1] >= st.iterations - st.solves
        assert all(0.0 <= b.elapsed <= st.wall_time + 1.0 for b in mine)


def test_heartbeat_printer_logs_once_a_minute_per_stage():
    from traj_gen.optimize.ladder import Heartbeat
    from traj_gen.planning.progress import heartbeat_printer

    lines: list[str] = []
    beat = heartbeat_printer("seed 3", lines.append, every_s=60.0)
    for t in (1.0, 30.0, 61.0, 90.0, 125.0):  # stage 0: lines at 61 s and 125 s
        beat(Heartbeat(0, 1000.0, "initialize", int(t), t, 1e-2))
    beat(Heartbeat(1, 100.0, "time", 3, 2.0, 1e-3))  # a new stage starts its own clock
    beat(Heartbeat(1, 100.0, "time", 70, 62.0, 1e-3))
    assert len(lines) == 3
    assert lines[0].startswith("[seed 3] stage 0") and "iter    61" in lines[0]
    assert "running" in lines[2] and "stage 1" in lines[2] and "62.0 s" in lines[2]


def test_verifier_flags_corrupted_state(solved, robot):
    friction, traj, _ = solved
    bad = copy.deepcopy(traj)
    bad.q[7, bad.coordinates.index("theta_hip")] += 0.05  # one collocation point
    rep = verify_trajectory(bad, robot, friction=friction, mu=0.2, eps=FINAL_EPS)
    assert not rep["passed"]
    assert "dynamics" in rep["failed"] and "collocation" in rep["failed"]


def test_verifier_flags_grf_outside_cone(solved, robot):
    friction, traj, _ = solved
    bad = copy.deepcopy(traj)
    n = int(np.argmax(bad.grf[:, 0, 2]))
    bad.grf[n, 0, 0] = 0.5 * bad.grf[n, 0, 2]  # |lambda_t| = 0.5 lambda_z > 0.2 lambda_z
    rep = verify_trajectory(bad, robot, friction=friction, mu=0.2, eps=FINAL_EPS)
    assert "friction_cone" in rep["failed"]


def test_schedule_follows_the_thesis():
    st = schedule(LadderConfig(final_eps=1e-4))
    assert [s.eps for s in st] == pytest.approx([1e3, 1e2, 10, 1, 0.1, 1e-2, 1e-3, 1e-4])
    assert [s.objective for s in st] == ["initialize", "time", "time"] + ["torque"] * 5


def test_stage_success_rule():
    cfg = LadderConfig()
    assert stage_ok("solved", 1.0, final=True, cfg=cfg)
    assert stage_ok("acceptable", 1e-8, final=True, cfg=cfg)
    assert not stage_ok("acceptable", 1e-2, final=False, cfg=cfg)
    assert stage_ok("max_iter", 1e-8, final=False, cfg=cfg)
    assert not stage_ok("max_iter", 1e-8, final=True, cfg=cfg)
    assert not stage_ok("infeasible", 0.0, final=False, cfg=cfg)
    assert not stage_ok("error", 1e-8, final=False, cfg=cfg, objective="time")
    # J_initialize is a constant: a feasible point is its optimum, whatever Ipopt said
    assert stage_ok("error", 1e-8, final=False, cfg=cfg, objective="initialize")
    assert stage_ok("max_iter", 1e-8, final=True, cfg=cfg, objective="initialize")
    assert not stage_ok("error", 1e-3, final=False, cfg=cfg, objective="initialize")


def test_stage_time_limit_fails_the_seed_and_timings_are_reported(robot):
    from traj_gen.errors import SolveFailed
    from traj_gen.planning import built_problems
    from traj_gen.planning.planner import PlannerSettings

    built_problems.forget_all()  # a build, so that its phases are timed
    base = PlannerSettings.load()
    tight = replace(base, ladder=replace(base.ladder, stage_time_limit=1e-3,
                                         timing_statistics=True))
    with pytest.raises(SolveFailed) as info:
        plan(replace(_request("cone"), seeds=[0], max_seed_attempts=1), settings=tight,
             robot=robot)
    [attempt] = info.value.attempts
    assert [s.status for s in attempt.stages] == ["time_limit"]
    assert attempt.stages[0].solver_status.startswith("Maximum_"), attempt.stages[0]
    assert "stage 0" in str(info.value)
    assert info.value.problem_size["variables"] > 0
    timings = info.value.timings
    assert {"build_problem_s", "prepare_s", "problem_size_s", "ladder_s"} <= set(timings)
    assert all(v >= 0.0 for v in timings.values())


def test_stages_carry_the_time_split(solved):
    _friction, traj, _seen = solved
    for s in traj.stages:
        assert s.solves >= 1 and s.eval_time is not None and s.solver_time is not None
        assert 0.0 <= s.eval_time <= s.solver_time + 1e-3 <= s.wall_time + 1e-2
    assert traj.request["timings"]["ladder_s"] >= sum(s.wall_time for s in traj.stages) - 1e-6


def _one_seed(robot, **ladder):
    from traj_gen.planning.planner import PlannerSettings

    base = PlannerSettings.load()
    settings = replace(base, ladder=replace(base.ladder, **ladder))
    return settings, replace(_request("cone"), seeds=[0], max_seed_attempts=1)


def test_pace_guard_drops_slow_warm_starts_for_the_cold_retry(robot):
    from traj_gen.optimize.ladder import _PaceGuard

    # A limit no iteration can meet: every warm-multiplier solve that needs more than the
    # guard's window is stopped by the guard and its stage is solved cold.
    settings, request = _one_seed(robot, slow_warm_factor=1e-9, slow_warm_grace=0.0)
    # Down to eps 10: stages 1 and 2 are the warm ones (J_time), which is all the guard
    # needs. Two seeds: whether one seed's cold retries converge depends on round-off (seed
    # 0's stage 3, at eps 1, ended max_iter with the templated converter).
    request = replace(request, seeds=[0, 1], max_seed_attempts=2)
    traj = plan(replace(request, final_eps=10.0), settings=settings, robot=robot)
    assert traj.success and traj.verification["passed"], traj.verification["failed"]
    warm = [s for s in traj.stages[1:] if settings.ladder.warm_multipliers[s.objective_name]]
    dropped = [s for s in warm if s.solves == 2]
    assert dropped, [(s.index, s.iterations) for s in warm]
    for s in dropped:
        assert s.fallback_reason.startswith("warm solve slowed to"), s.fallback_reason
        assert s.iterations >= _PaceGuard.MIN_ITERATIONS + 1  # the warm part, then cold


def _spin(cpu_seconds):
    """Burn this thread's CPU for ``cpu_seconds``: what the pace guard measures."""
    import time

    end = time.thread_time() + cpu_seconds
    while time.thread_time() < end:
        pass


def test_pace_guard_limit_grace_and_off_switch():
    from traj_gen.optimize.ladder import _PaceGuard
    from traj_gen.trajectory import StageStats

    previous = StageStats(2, 10.0, "time", "solved", True, 100, 20.0, 1.0, 0.0)
    guard = _PaceGuard.after(previous, LadderConfig())
    assert guard.limit == pytest.approx(0.8) and guard.grace == 40.0  # 4 x 0.2 s
    assert guard.window == 10
    assert _PaceGuard.after(previous, LadderConfig(slow_warm_factor=10.0)).limit == \
        pytest.approx(2.0)
    assert _PaceGuard.after(previous, LadderConfig(slow_warm_factor=None)) is None
    assert _PaceGuard.after(replace(previous, iterations=0), LadderConfig()) is None
    # A previous stage slowed by its own degenerate stretch: its median iteration, not its
    # mean, sets the limit (4 x 0.05 s, not 4 x 0.2 s).
    slowed = replace(previous, profile={"cpu_ms_per_iteration": 50.0})
    assert _PaceGuard.after(slowed, LadderConfig()).limit == pytest.approx(0.2)
    # With the earlier stages' iteration times, their median: a stage whose cold retry
    # crawled (its own median 2 s) does not loosen the limit for the next one.
    crawled = replace(previous, profile={"cpu_ms_per_iteration": 2000.0})
    earlier = [0.1] * 300 + [4.0] * 100
    pooled = _PaceGuard.after(crawled, LadderConfig(), earlier)
    assert pooled.limit == pytest.approx(0.4) and pooled.reference_from == "the earlier stages"
    for grace, trips in ((0.0, True), (1e9, False)):  # every iteration is over a 0 s limit
        guard = _PaceGuard(0.0, 0.2, "stage 2", grace=grace)
        ticks = []
        for _ in range(_PaceGuard.MIN_ITERATIONS + 1):
            _spin(1e-3)
            ticks.append(guard.tick())
        assert ticks[-1] is trips and not any(ticks[:-1])


def test_pace_guard_judges_cpu_time_not_the_wait_for_a_busy_machine():
    """An iteration that waits (another job has the core) costs wall time, not CPU time:
    the guard lets it pass, so a seed's ladder path does not depend on the machine's load.
    The same iterations spending that time on the CPU trip it."""
    import time

    from traj_gen.optimize.ladder import _PaceGuard

    for work, trips in ((time.sleep, False), (_spin, True)):
        guard = _PaceGuard(5e-3, 1e-3, "stage 2", grace=0.0)
        ticks = [guard.tick()]
        for _ in range(_PaceGuard.MIN_ITERATIONS):
            work(0.02)
            ticks.append(guard.tick())
        assert ticks[-1] is trips and not any(ticks[:-1]), work


class _Recording:
    """The real backend; remembers each solve's options and (warm?, status)."""

    def __init__(self, backend):
        self.inner, self.name, self.options, self.calls = backend, backend.name, [], []

    def __getattr__(self, attr):
        return getattr(self.inner, attr)

    def solve(self, model, options, warm=None):
        self.options.append(options)
        result = self.inner.solve(model, options, warm)
        self.calls.append((options.warm_start_multipliers, result.status))
        return result


class _WarmRunsOutOfTime(_Recording):
    """The real backend, but a multiplier-warm-started solve gets 1 ms: it ends time_limit."""

    def solve(self, model, options, warm=None):
        if options.warm_start_multipliers:
            options = replace(options, max_wall_time=1e-3)
        return super().solve(model, options, warm)


def test_a_warm_solve_out_of_time_is_not_retried_cold(robot):
    from traj_gen.errors import SolveFailed
    from traj_gen.optimize.backends import get_backend

    settings, request = _one_seed(robot)
    backend = _WarmRunsOutOfTime(get_backend("casadi"))
    with pytest.raises(SolveFailed) as info:
        plan(request, settings=settings, robot=robot, backend=backend)
    # stage 0 cold and solved, stage 1 warm and out of time, then nothing
    assert backend.calls == [(False, "solved"), (True, "time_limit")]
    [attempt] = info.value.attempts
    assert [s.status for s in attempt.stages] == ["solved", "time_limit"]
    assert attempt.stages[1].solves == 1 and attempt.stages[1].fallback_reason == ""


def test_a_first_solve_that_slows_down_is_retried_with_its_fallback_options(robot):
    from traj_gen.optimize.backends import get_backend

    # A limit no iteration can meet: stage 0 is stopped right after its reference
    # iterations and solved again, cold, with the fallback options of its kind.
    settings, request = _one_seed(robot, slow_start_factor=1e-9, slow_start_grace=0.0,
                                  fallback_options={"initialize": {"mu_strategy": "monotone"}})
    backend = _Recording(get_backend("casadi"))
    traj = plan(replace(request, final_eps=10.0), settings=settings, robot=robot,
                backend=backend)
    assert traj.success and traj.verification["passed"], traj.verification["failed"]
    first = traj.stages[0]
    assert first.solves == 2 and "its first 10 iterations" in first.fallback_reason
    guarded, retry = backend.options[:2]
    assert guarded.extra.get("mu_strategy") != "monotone"
    assert retry.extra["mu_strategy"] == "monotone" and not retry.warm_start_multipliers
    assert all(s.solves == 1 for s in traj.stages[1:])  # time stages have no fallback options


def test_self_paced_guard_judges_against_its_own_first_iterations():
    from traj_gen.optimize.ladder import _PaceGuard

    assert _PaceGuard.self_paced(LadderConfig(slow_start_factor=None)) is None
    n = _PaceGuard.MIN_ITERATIONS
    for later, trips in ((8e-3, True), (1e-3, False)):
        guard = _PaceGuard.self_paced(LadderConfig(slow_start_factor=3.0, slow_start_grace=0.0))
        ticks = [guard.tick()]  # iteration 0
        for k in range(2 * n):
            _spin(1e-3 if k < n else later)
            ticks.append(guard.tick())
        assert guard.reference is not None and guard.limit == pytest.approx(3 * guard.reference)
        assert ticks[-1] is trips and not any(ticks[:n + 1])


def test_pace_guard_window_sees_a_crawl_the_mean_still_hides(monkeypatch):
    """A solve healthy for 100 iterations (0.1 s each), then crawling at 1 s per
    iteration: with a 0.45 s limit the median of the last 10 trips on the 5th slow
    iteration; the mean since the start stays under the limit until the 64th."""
    from traj_gen.optimize import ladder

    clock = [0.0]
    monkeypatch.setattr(ladder.time, "thread_time", lambda: clock[0])

    def slow_iteration_that_trips(window):
        guard = ladder._PaceGuard(0.45, 0.1, "stage 2", grace=0.0, window=window)
        guard.tick()  # iteration 0
        for _ in range(100):
            clock[0] += 0.1
            assert not guard.tick()
        for k in range(1, 200):
            clock[0] += 1.0
            if guard.tick():
                return k, guard.describe()
        return None, ""

    k, why = slow_iteration_that_trips(10)
    assert k == 5 and "the median of its last 10" in why, (k, why)
    k, why = slow_iteration_that_trips(None)
    assert k == 64 and "its mean" in why, (k, why)


def test_a_retry_that_slows_down_is_rescued_with_its_rescue_options(robot):
    from traj_gen.optimize.backends import get_backend

    # A limit no iteration can meet: every warm J_time solve and its cold retry are stopped
    # by the pace guard, and the stage is solved a third time with the rescue options.
    rescue = {"mu_strategy": "monotone", "mu_init": 0.01}
    settings, request = _one_seed(robot, slow_warm_factor=1e-9, slow_warm_grace=0.0,
                                  rescue_options={"time": rescue})
    backend = _Recording(get_backend("casadi"))
    traj = plan(replace(request, final_eps=10.0), settings=settings, robot=robot,
                backend=backend)
    assert traj.success and traj.verification["passed"], traj.verification["failed"]
    rescued = [s for s in traj.stages if s.solves == 3]
    assert rescued and all(s.objective_name == "time" for s in rescued)
    for s in rescued:
        warm, retry = s.fallback_reason.split("; then ")
        assert warm.startswith("warm solve slowed to") and retry.startswith("cold retry slowed")
    third = [o for o in backend.options if o.extra.get("mu_init") == 0.01]
    assert len(third) == len(rescued)
    assert all(not o.warm_start_multipliers and o.extra["mu_strategy"] == "monotone"
               for o in third)
    with pytest.raises(ValueError, match="rescue_options"):
        LadderConfig.from_dict({"rescue_options": {"warm": {}}})


def test_settings_overrides_change_only_the_settings_they_name():
    from traj_gen.planning.planner import PlannerSettings

    base = PlannerSettings.load(robot="monopod")
    tight = PlannerSettings.load({"ladder": {"tol": 1e-8,
                                             "stage_options": {"final": {"tol": 1e-9}}}},
                                 robot="monopod")
    assert tight.ladder.tol == 1e-8 and tight.ladder.stage_options["final"]["tol"] == 1e-9
    # the rest of the ladder is the configured one, not a default
    assert tight.ladder.ipopt_extra == base.ladder.ipopt_extra
    assert tight.ladder.stage_options["neighbour"] == base.ladder.stage_options["neighbour"]
    assert tight.ladder.max_iter_first == base.ladder.max_iter_first
