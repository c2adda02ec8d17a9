"""One request's apex prerequisite (planning/prerequisites.py) and `traj-gen plan` using it.

No solve of its own: the session's steady-state gait (conftest.py) is what the library holds
or what a stand-in solver returns; the real node solve is in test_ros_prerequisites.py.
"""

from __future__ import annotations

import os
from dataclasses import replace

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import pytest
from helpers import FINAL_EPS, SEEDS, SPEED, N, request

from traj_gen.cli import main
from traj_gen.errors import InvalidRequest
from traj_gen.io.library import Library, trajectory_id
from traj_gen.planning.keys import request_key
from traj_gen.planning.prerequisites import pending, resolve
from traj_gen.tasks import get_task


def _apex_of(steady) -> tuple[list[float], list[float]]:
    return [float(v) for v in steady.q[0]], [float(v) for v in steady.dq[0]]


def test_pending_names_a_bad_field_before_any_solve():
    turn = request("turn", turn_angle=45.0)
    assert pending(turn) == get_task("turn").prerequisites(turn)
    (pre,) = pending(turn)
    assert (pre.task, pre.nodes, pre.final_eps, pre.seeds) == ("steady-state", N, FINAL_EPS, SEEDS)
    for bad, field in ((replace(turn, turn_angle=170.0), "turn_angle"),
                       (replace(turn, target_speed=50.0), "target_speed"),
                       (replace(turn, extras={"bogus": 1}), "extras.bogus"),
                       (replace(turn, extras={"apex_from": "/no/such.mcap"}), "extras.apex_from")):
        with pytest.raises(InvalidRequest, match=field):
            pending(bad)
    zeros = [0.0] * 10
    assert pending(replace(turn, extras={"apex": {"q": zeros, "dq": zeros}})) == []  # override
    assert pending(request("steady-state")) == []


def test_library_first_then_a_recorded_solve(steady, tmp_path):
    accel = request("acceleration")
    pres = pending(accel)
    solved: list = []

    def solve(pre):  # stands in for the solver: the session's gait is that solution
        solved.append(pre)
        return steady

    # The gait recorded as the node answers a steady-state request: other extras and seeds,
    # so another trajectory id, but the same problem (request_key).
    asked = replace(request("steady-state"), seeds=[7])
    lib = Library(tmp_path / "a")
    path = lib.record(steady, trajectory_id(asked.to_dict()), problem_key=request_key(asked))
    found = resolve(accel, pres, lib, solve, log=lambda _: None)
    assert not solved and found.note == f"apex from library file {path}"
    apex = found.request.extras["apex"]
    assert (apex["q"], apex["dq"]) == _apex_of(steady)
    assert apex["source"] == f"library:{path.name}"

    # Not in the library: solved once, recorded under the prerequisite's id, then found.
    lib = Library(tmp_path / "b")
    first = resolve(accel, pres, lib, solve, log=lambda _: None)
    assert solved == pres and "solved first" in first.note
    assert first.files == [lib.find(trajectory_id(pres[0].to_dict()))]
    again = resolve(accel, pres, lib, solve, log=lambda _: None)
    assert len(solved) == 1 and again.note.startswith("apex from library file")
    # the same apex source either way, so the same request id (served from the library)
    assert trajectory_id(again.request.to_dict()) == trajectory_id(first.request.to_dict())
    resolve(accel, pres, lib, solve, log=lambda _: None, use_library=False)
    assert len(solved) == 2


def test_cli_plan_resolves_the_apex_and_records_the_gait(steady, tmp_path, capsys, monkeypatch):
    import traj_gen.planning.serve as serving

    planned: list = []

    def fake_plan(req, progress=None, should_stop=None, **kw):  # no solve: the session's gait
        planned.append(req)
        return steady

    monkeypatch.setattr(serving, "solve_seeds", fake_plan)
    argv = ["plan", "deceleration", "--target-speed", str(SPEED), "--nodes", str(N),
            "--final-eps", str(FINAL_EPS), *[a for s in SEEDS for a in ("--seed", str(s))],
            "--max-seed-attempts", str(len(SEEDS)), "--backend", "casadi",
            "--library", str(tmp_path)]
    # An empty library: the gait is solved first, then the deceleration; both are recorded.
    assert main(argv) == 0, capsys.readouterr()
    out = capsys.readouterr().out
    gait, decel = planned
    assert gait.task == "steady-state" and gait == pending(request("deceleration"))[0]
    path = Library(tmp_path).find(trajectory_id(gait.to_dict()))
    assert f"recorded at {path}" in out
    assert (decel.extras["apex"]["q"], decel.extras["apex"]["dq"]) == _apex_of(steady)
    # Again: the apex from the library and the deceleration served from it, nothing solved.
    assert main(argv) == 0
    again = capsys.readouterr().out
    assert f"apex from library file {path}" in again and "served from the library" in again
    assert [r.task for r in planned] == ["steady-state", "deceleration"]
    # --no-lookup solves both again (and records them); `--set apex_from` still overrides.
    assert main([*argv, "--no-lookup"]) == 0
    assert [r.task for r in planned] == ["steady-state", "deceleration"] * 2
    assert main([*argv, "--set", f"apex_from={path}"]) == 0
    assert f"apex from extras.apex_from {path}" in capsys.readouterr().out
    assert planned[-1].extras == {"apex_from": str(path)}
