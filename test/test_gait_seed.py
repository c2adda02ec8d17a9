"""The turn's gait seed (optimize/seeding.py, strategy ``gait``): the committed 2 m/s gait
repeated over a turn problem at N = 12, its heading turned. No solve: the seed's boundary
states, its dynamics residual against the random line's, the fallback without a gait, and
that the gait file is provenance, not problem (the request key).
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from traj_gen.errors import InvalidRequest
from traj_gen.optimize.seeding import seed_problem
from traj_gen.planning.built_problems import build_problem
from traj_gen.planning.keys import request_key
from traj_gen.request import PlanRequest
from traj_gen.tasks import validate_request
from traj_gen.tasks.apex import apex_state
from traj_gen.tasks.turn import Turn
from traj_gen.trajectory import Trajectory

GAIT = (Path(__file__).resolve().parents[1] / "docs" / "results" / "chapter5-6_runs"
        / "biped_steady_2ms" / "seed_0.npz")
N = 12


def turn_request(**extras) -> PlanRequest:
    return PlanRequest(robot="biped", task="turn", turn_angle=45.0, nodes=N, backend="casadi",
                       extras={"horizon": 1.0, "final_velocity": "rotated", **extras})


@pytest.fixture(scope="module")
def gait():
    return Trajectory.load(GAIT)


def _values(problem):
    m, nq = problem.m, problem.nq
    q = np.array([[[m.q[n, j, i].value for i in range(nq)] for j in (1, 2, 3)]
                  for n in range(N)])
    dq = np.array([[[m.dq[n, j, i].value for i in range(nq)] for j in (1, 2, 3)]
                   for n in range(N)])
    ddq = np.array([[[m.ddq[n, j, i].value for i in range(nq)] for j in (1, 2, 3)]
                    for n in range(N)])
    tau = np.array([[m.taus[n, k].value for k in range(problem.n_joints)] for n in range(N)])
    grf = np.array([[[m.grf[n, f, a].value for a in range(3)] for f in range(problem.n_feet)]
                    for n in range(N)])
    return q, dq, ddq, tau * problem.tau_max, grf * problem.bw


def _residual(problem) -> float:
    """The median |EOM residual| / BW over the seed's collocation points."""
    q, dq, ddq, tau, grf = _values(problem)
    fns = problem.robot.functions("numpy")
    res = [np.max(np.abs(np.asarray(fns.eom(q[n, j], dq[n, j], ddq[n, j], tau[n],
                                               grf[n].reshape(-1)), dtype=float)))
           for n in range(N) for j in range(3)]
    return float(np.median(res)) / problem.bw


def test_the_seed_runs_from_the_apex_to_the_turned_apex(biped, gait):
    problem, task, params = build_problem(turn_request(apex_from=str(GAIT)), biped)
    assert params.apex_gait == str(GAIT)
    seed = task.gait_seed(params)
    assert seed.heading_change == pytest.approx(-math.pi / 4)
    record = seed_problem(problem, 0, "gait", gait=seed)
    period = gait.node_times[-1] - gait.node_times[0]
    assert record["strategy"] == "gait" and record["periods"] == round(1.0 / period)
    assert record["step_s"] * N == pytest.approx(record["periods"] * period)
    a, b = record["heading_window_s"]
    assert 0 <= a <= 0.3 * N * record["step_s"] <= 0.7 * N * record["step_s"] <= b

    m, coords = problem.m, list(problem.robot.coordinates)
    apex = params.apex
    end_q = np.array([m.q[N - 1, 3, i].value for i in range(len(coords))])
    end_dq = np.array([m.dq[N - 1, 3, i].value for i in range(len(coords))])
    for i, c in enumerate(coords):
        if c in ("x", "y"):
            continue
        want = apex.value(c) + (params.delta if c == "psi" else 0.0)
        assert end_q[i] == pytest.approx(want, abs=1e-4), c
    vx, vy = params.final_velocity_xy()
    assert end_dq[coords.index("x")] == pytest.approx(vx, abs=1e-4)
    assert end_dq[coords.index("y")] == pytest.approx(vy, abs=1e-4)
    # it moves forward like the gait, along the turning path
    assert end_q[coords.index("x")] > 0.5 * apex.speed * N * record["step_s"]


def test_the_gait_seed_nearly_satisfies_the_dynamics_where_the_line_does_not(biped, gait):
    problem, task, params = build_problem(turn_request(apex_from=str(GAIT)), biped)
    seed_problem(problem, 0, "gait", gait=task.gait_seed(params))
    from_gait = _residual(problem)
    seed_problem(problem, 0, "consistent")
    from_line = _residual(problem)
    # measured: 0.18 BW against 0.99 (0.10 at N = 24, 0.065 at N = 100)
    assert from_gait < 0.25 * from_line, (from_gait, from_line)


def test_without_a_gait_it_falls_back_to_the_line_and_says_why(biped, gait):
    apex = apex_state(gait, source="steady-state:test")
    bare = {k: v for k, v in apex.as_extras().items() if k != "gait"}
    problem, task, params = build_problem(turn_request(apex=bare), biped)
    assert params.apex_gait == "" and task.gait_seed(params) is None
    record = seed_problem(problem, 0, "gait", gait=None)
    assert record["strategy"] == "consistent" and record["asked"] == "gait"
    assert "extras.apex.gait" in record["why"]
    gone = turn_request(apex={**bare, "gait": "/nonexistent/gait.npz"})
    assert Turn().gait_seed(Turn().params(gone)) is None


def test_the_gait_file_is_provenance_not_problem(gait):
    apex = apex_state(gait, source="steady-state:test")
    assert apex.gait == str(GAIT)  # Trajectory.load remembers its file
    extras = apex.as_extras()
    bare = {k: v for k, v in extras.items() if k != "gait"}
    assert request_key(turn_request(apex=extras)) == request_key(turn_request(apex=bare))
    with pytest.raises(InvalidRequest) as exc:
        validate_request(replace(turn_request(apex={**bare, "gait": 3}), extras={
            "apex": {**bare, "gait": 3}}))
    assert exc.value.field == "extras.apex.gait"


def test_the_gait_seeds_ladder_is_checked_when_the_settings_load():
    from traj_gen.planning.planner import PlannerSettings

    turn = PlannerSettings.load(robot="biped", task="turn")
    assert turn.seeding == "gait" and turn.seeded_ladder  # the turn's defaults
    assert PlannerSettings.load(robot="biped", task="steady-state").seeded_ladder == {}
    with pytest.raises(ValueError, match="bogus"):
        PlannerSettings.load({"seeding": {"strategy": "gait", "ladder": {"bogus": 1}}})


def test_a_gait_held_in_memory_seeds_the_turn_without_a_file(biped, gait):
    """A grid's prerequisite solved in the same run reaches the turn's seeds as a Trajectory
    with no file (grid.seed_task): the planner takes the gait from memory, not the line."""
    from traj_gen.planning.planner import PlannerSettings, gait_seed_for
    from traj_gen.planning.prerequisites import attach_prerequisites

    fresh = Trajectory.load(GAIT)
    fresh.source_path = ""  # as solved on a worker, never saved
    request = attach_prerequisites(turn_request(), [fresh], ["steady-state:in-run"])
    problem, task, params = build_problem(request, biped)
    assert params.apex_gait == ""
    settings = PlannerSettings.load(robot="biped", task="turn")
    assert gait_seed_for(task, params, settings) is None  # no file: the line, before
    seed = gait_seed_for(task, params, settings, fresh)
    assert seed.gait is fresh and seed.heading_change == pytest.approx(-math.pi / 4)
    record = seed_problem(problem, 0, "gait", gait=seed)
    assert record["strategy"] == "gait" and "memory" in record["gait"]


@pytest.mark.parametrize("task", ["acceleration", "deceleration"])
def test_the_ramps_run_from_rest_into_the_gait_and_out_of_it(biped, task):
    """Acceleration's seed ends at the apex, deceleration's at rest (x free in both: the
    end's equality constraints; the start is fixed by bounds). Both are much nearer the
    dynamics than the line."""
    request = PlanRequest(robot="biped", task=task, nodes=N, backend="casadi",
                          extras={"horizon": 1.0, "apex_from": str(GAIT)})
    problem, task_obj, params = build_problem(request, biped)
    record = seed_problem(problem, 0, "gait", gait=task_obj.gait_seed(params))
    accel = task == "acceleration"
    assert record["ramp"] == ("in" if accel else "out")
    m, nq = problem.m, problem.nq
    end_q = np.array([m.q[N - 1, 3, i].value for i in range(nq)])
    end_dq = np.array([m.dq[N - 1, 3, i].value for i in range(nq)])
    want_q = np.asarray(params.apex.q if accel else biped.q_rest, dtype=float)
    want_dq = np.asarray(params.apex.dq) if accel else np.zeros(nq)
    x, y = (list(biped.coordinates).index(c) for c in ("x", "y"))
    others = [i for i in range(nq) if i not in (x, y)]
    assert np.abs(end_q[others] - want_q[others]).max() < 1e-6
    assert np.abs(end_dq - want_dq).max() < 1e-6
    # the path is the ramped velocity integrated: forward, less far than the gait's 2 m/s,
    # with the gait's sideways drift (8 mm)
    assert 0.2 < end_q[x] < 0.9 * 2.0 * N * record["step_s"] and abs(end_q[y]) < 0.02
    from_gait = _residual(problem)
    seed_problem(problem, 0, "consistent")
    assert from_gait < 0.4 * _residual(problem)  # measured at N = 12: 0.29/0.33 vs 0.99 BW
