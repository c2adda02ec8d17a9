"""Seeds side by side in solver processes (planning/seed_processes.py, solver_process.py):
the answer is the one the seeds give in turn; a time limit, a stop and a crashed solver
process end a solve at once; each seed goes on from its own stage checkpoint.

Tiny monopod hops (N = 12-14, final eps 1e-2 or 1) keep each solve to seconds.
"""

from __future__ import annotations

import os
import signal
import time

import pytest

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from traj_gen.errors import Cancelled, SolveFailed
from traj_gen.optimize.checkpoint import read_meta
from traj_gen.planning.planner import PlannerSettings, plan
from traj_gen.planning.seed_processes import (
    ProcessSettings,
    seed_checkpoint,
    solve_seeds,
)
from traj_gen.planning.solver_process import running_solvers
from traj_gen.request import PlanRequest

SIDE_BY_SIDE = ProcessSettings(seed_workers=2, solver_process="always")


def _hop(**kw) -> PlanRequest:
    fields = dict(robot="monopod", task="monopod-hop", nodes=12, seeds=[0, 1],
                  max_seed_attempts=2, final_eps=1e-2, backend="casadi")
    return PlanRequest(**{**fields, **kw})


def _stages(stages) -> list[tuple]:
    return [(s.index, s.status, s.iterations) for s in stages]


def test_seeds_side_by_side_return_what_the_seeds_in_turn_return():
    request = _hop()
    in_turn: list = []
    expected = plan(request, progress=in_turn.append)
    seen: list = []
    got = solve_seeds(request, progress=seen.append, processes=SIDE_BY_SIDE)
    assert got.request["seed_used"] == expected.request["seed_used"]
    assert got.stages[-1].objective == pytest.approx(expected.stages[-1].objective, rel=1e-9)
    assert _stages(got.stages) == _stages(expected.stages)
    # the caller saw the stages it would have seen in turn: seed 1's are not interleaved
    assert _stages(seen) == _stages(in_turn)
    assert got.request["solve_process"] == {"children": True, "workers": 2,
                                            "why": "processes.solver_process is 'always'"}


def test_every_seed_failing_is_the_same_solve_failed_as_in_turn():
    """Two iterations for stage 0: every seed fails there, the message lists them in order."""
    settings = PlannerSettings.load({"ladder": {"max_iter_first": 2}}, robot="monopod",
                                    task="monopod-hop")
    request = _hop()
    with pytest.raises(SolveFailed) as in_turn:
        plan(request, settings=settings)
    with pytest.raises(SolveFailed) as side_by_side:
        solve_seeds(request, settings=settings, processes=SIDE_BY_SIDE)
    assert str(side_by_side.value) == str(in_turn.value)
    assert str(in_turn.value).startswith("no seed succeeded (2 tried): seed 0: stage 0")
    assert [a.seed for a in side_by_side.value.attempts] == [0, 1]
    assert [_stages(a.stages) for a in side_by_side.value.attempts] == \
        [_stages(a.stages) for a in in_turn.value.attempts]


def test_a_time_limit_is_answered_within_two_seconds():
    """1 s: less than a solver process takes to reach its first stage, so the limit is
    held by ending the processes, not by the ladder's own check between iterations."""
    limit = 1.0
    t0 = time.monotonic()
    with pytest.raises(SolveFailed) as info:
        solve_seeds(_hop(nodes=50, final_eps=1e-4, time_limit=limit), processes=SIDE_BY_SIDE)
    assert time.monotonic() - t0 < limit + 2.0
    assert str(info.value).startswith("time_limit reached after "), str(info.value)
    assert "no seed succeeded" in str(info.value)
    # as the ladder records it: the seed's last stage ended "time_limit"
    assert info.value.attempts and info.value.attempts[0].stages[-1].status == "time_limit"
    assert not running_solvers()


def test_a_stop_mid_solve_is_answered_within_two_seconds():
    asked: list[float] = []

    def progress(_stage) -> None:
        asked.append(time.monotonic())  # stop at the first finished stage

    with pytest.raises(Cancelled) as info:
        solve_seeds(_hop(final_eps=1e-4), progress=progress,
                    should_stop=lambda: bool(asked), processes=SIDE_BY_SIDE)
    assert time.monotonic() - asked[0] < 2.0
    assert "of seed 0; its solver process was ended" in str(info.value)
    assert not running_solvers()


def test_a_killed_solver_process_is_a_clear_failure_and_the_next_request_solves():
    def kill_it(_stage) -> None:  # stands in for the OOM killer, mid-solve
        for pid in running_solvers():
            os.kill(pid, signal.SIGKILL)

    request = _hop(seeds=[0], max_seed_attempts=1, time_limit=600.0)
    with pytest.raises(SolveFailed) as info:
        solve_seeds(request, progress=kill_it, processes=SIDE_BY_SIDE)
    assert "the solver process died: killed by signal 9 (SIGKILL" in str(info.value)
    assert info.value.attempts[0].seed == 0 and info.value.attempts[0].stages  # seen so far
    traj = solve_seeds(request, processes=SIDE_BY_SIDE)
    assert traj.success and traj.request["seed_used"] == 0


def test_each_seed_goes_on_from_its_own_checkpoint_and_serve_removes_them(tmp_path):
    from traj_gen.io.library import Library, trajectory_id
    from traj_gen.planning.serve import serve

    library = Library(tmp_path / "library")
    request = _hop(nodes=14, final_eps=1.0, target_speed=1.0)  # four stages per seed
    checkpoint = library.checkpoint_path(request.task, trajectory_id(request.to_dict()))
    done: list = []
    with pytest.raises(Cancelled):
        serve(request, library, progress=lambda s, _solve: done.append(s),
              should_stop=lambda: len(done) >= 2, log=lambda _t: None)
    mine = seed_checkpoint(checkpoint, 0, 2)
    assert mine.name == f"{checkpoint.name}.seed0" and not checkpoint.exists()
    # a stage is reported once saved: at least the two the stop came after are in it
    saved = [s["index"] for s in read_meta(mine)["stages"]]
    assert saved[:2] == [0, 1]
    again: list = []
    served = serve(request, library, progress=lambda s, _solve: again.append(s),
                   log=lambda _t: None)
    assert served.trajectory.request["seed_used"] == 0
    assert served.trajectory.request["checkpoint"]["resumed_after_stage"] == saved[-1]
    assert again[0].index == saved[-1] + 1  # no saved stage was solved again
    assert f"went on after stage {saved[-1]}" in served.note
    assert not list(checkpoint.parent.glob(f"{checkpoint.name}*"))  # seed 1's too


def test_bad_process_settings_name_the_field_and_the_allowed_values():
    with pytest.raises(ValueError, match=r"processes.seed_workers: allowed 0 \(one per core\)"):
        ProcessSettings.load({"processes": {"seed_workers": -1}})
    with pytest.raises(ValueError, match=r"processes.solver_process: allowed \['auto'"):
        ProcessSettings.load({"processes": {"solver_process": "sometimes"}})
    with pytest.raises(ValueError, match="unknown settings"):
        ProcessSettings.load({"processes": {"workers": 2}})


def test_in_process_where_a_child_gains_nothing():
    auto = ProcessSettings()
    assert auto.mode(_hop(seeds=[0], max_seed_attempts=1), stoppable=False) == (
        False, "one seed at a time, no time limit and no stop: nothing to gain")
    assert auto.mode(_hop(seeds=[0], max_seed_attempts=1, time_limit=5.0), False)[0]
    assert auto.mode(_hop(seeds=[0], max_seed_attempts=1), stoppable=True)[0]
    assert ProcessSettings(seed_workers=1).mode(_hop(), False)[0] is False
    assert ProcessSettings(seed_workers=3).workers(2) == 2
