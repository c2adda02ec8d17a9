"""Neighbour starts (planning/neighbours.py, optimize/trajectory_start.py,
optimize/contact_modes.py): which solved problem is a neighbour, the steps towards a far one,
a solution written into another problem, fixed contact modes, and serve() starting a real
monopod hop from its neighbour, falling back to the seeds when that start fails."""

from __future__ import annotations

import os
from dataclasses import replace

import numpy as np
import pytest

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from traj_gen.errors import InvalidRequest, SolveFailed
from traj_gen.io.library import Library
from traj_gen.planning import neighbours
from traj_gen.planning.neighbours import Neighbour, NeighbourRule
from traj_gen.request import PlanRequest

RULE = NeighbourRule(max_distance=1.0, reach=4.0, other_side=2.0,
                     scales={"mu": 0.5, "nodes": 50, "speed": 0.5, "turn_deg": 15.0})
# In turn in this process: the starts first, the seeds only once every start has failed, so
# which job answers does not depend on the machine's load.
IN_TURN = {"processes": {"solver_process": "never"}}


def _hop(**kw) -> PlanRequest:
    fields = {"robot": "monopod", "task": "monopod-hop", "mu": 0.2, "nodes": 12, "seeds": [0],
              "max_seed_attempts": 1, "final_eps": 1e-2, "backend": "casadi", **kw}
    return PlanRequest(**fields)


def test_distance_weighs_each_number_on_its_scale_and_rejects_other_kinds():
    a = neighbours.describe(_hop(mu=0.2))
    assert neighbours.distance(a, neighbours.describe(_hop(mu=0.7)), RULE) == pytest.approx(1.0)
    both = neighbours.describe(_hop(mu=0.5, nodes=62))
    assert neighbours.distance(a, both, RULE) == pytest.approx(np.hypot(0.6, 1.0))
    # another friction model, or a number without a scale (the final eps), is no neighbour
    assert neighbours.distance(a, neighbours.describe(_hop(friction="pyramid")), RULE) is None
    assert neighbours.distance(a, neighbours.describe(_hop(final_eps=1e-3)), RULE) is None


def test_nearest_takes_the_closest_recorded_problem_within_reach(tmp_path):
    lib = Library(tmp_path)
    for tid, mu, objective in (("a" * 16, 0.5, 2.0), ("b" * 16, 0.6, 1.0), ("c" * 16, 3.0, 0.1)):
        (tmp_path / f"monopod-hop_{tid}.mcap").write_bytes(b"")
        lib.add(tid, tmp_path / f"monopod-hop_{tid}.mcap",
                {"problem": neighbours.describe(_hop(mu=mu)), "objective": objective})
    found = neighbours.nearest(lib, _hop(mu=0.4), RULE)
    assert found.trajectory_id == "a" * 16 and found.distance == pytest.approx(0.2)
    assert neighbours.nearest(lib, _hop(mu=0.4), RULE, exclude=("a" * 16, "b" * 16)) is None
    assert neighbours.nearest(lib, _hop(mu=0.4, friction="pyramid"), RULE) is None


def test_the_neighbour_across_is_the_nearest_on_the_requests_other_side(tmp_path):
    lib = Library(tmp_path)
    for tid, mu in (("a" * 16, 0.5), ("b" * 16, 0.55), ("c" * 16, 0.2), ("d" * 16, 1.9)):
        (tmp_path / f"monopod-hop_{tid}.mcap").write_bytes(b"")
        lib.add(tid, tmp_path / f"monopod-hop_{tid}.mcap",
                {"problem": neighbours.describe(_hop(mu=mu)), "objective": 1.0})
    request = _hop(mu=0.4)
    found = neighbours.nearest(lib, request, RULE)
    assert found.trajectory_id == "a" * 16
    # b is nearer than c but on a's side of the request; d is beyond other_side (2 * 0.5)
    across = neighbours.across(lib, request, RULE, found)
    assert across.trajectory_id == "c" * 16 and across.distance == pytest.approx(0.4)
    assert neighbours.across(lib, request, replace(RULE, other_side=0.0), found) is None
    assert neighbours.across(lib, _hop(mu=0.1), RULE, neighbours.nearest(
        lib, _hop(mu=0.1), RULE)) is None  # every solution is on one side
    with pytest.raises(ValueError, match="other_side"):
        NeighbourRule.load({"other_side": 9.0})


def test_a_far_neighbour_is_reached_in_equal_steps_ending_at_the_request():
    target = PlanRequest(robot="biped", task="turn", target_speed=2.0, turn_angle=90.0,
                         extras={"apex": {"q": [0.0] * 10, "dq": [0.0] * 10}})
    there = neighbours.describe(replace(target, turn_angle=45.0))
    found = Neighbour("d" * 16, None, 3.0, there)
    steps = neighbours.steps_towards(target, found, RULE)
    assert [s.turn_angle for s in steps] == [60.0, 75.0, 90.0]
    assert steps[-1] is target
    assert neighbours.steps_towards(target, replace(found, distance=0.8), RULE) == [target]


def test_the_rule_names_a_bad_setting():
    with pytest.raises(ValueError, match="max_distance"):
        NeighbourRule.load({"max_distance": 9.0, "reach": 4.0})
    with pytest.raises(ValueError, match="unknown settings"):
        NeighbourRule.load({"radius": 1.0})
    with pytest.raises(ValueError, match="scales: no scale above 0"):
        NeighbourRule.load({"scales": {}})
    with pytest.raises(ValueError, match="keep"):
        NeighbourRule.load({"keep": "best"})
    with pytest.raises(InvalidRequest, match="seeding"):
        from traj_gen.planning.serve import serve

        serve(_hop(), seeding="nearest")


# ----- a real monopod hop started from its neighbour (N = 12, to eps 1e-2) ---------------------


@pytest.fixture(scope="module")
def library_with_a_hop(tmp_path_factory):
    from traj_gen.planning.serve import serve

    lib = Library(tmp_path_factory.mktemp("library"))
    served = serve(_hop(mu=0.2), lib, seeding="random", log=lambda _text: None)
    assert served.trajectory.verification["passed"]
    return lib, served


def test_a_request_beside_a_solved_one_starts_from_it_and_verifies(library_with_a_hop):
    from traj_gen.planning.serve import serve

    lib, first = library_with_a_hop
    served = serve(_hop(mu=0.4), lib, log=lambda _text: None, solver_overrides=IN_TURN)
    traj = served.trajectory
    start = traj.request["start"]
    assert start["used"] and start["neighbour"] == first.trajectory_id
    assert start["distance"] == pytest.approx(0.2 / NeighbourRule.load().scales["mu"])
    # entered at the final eps: one stage, no J_initialize, no random seed
    assert [s.eps for s in traj.stages] == [1e-2]
    assert traj.request["seed_used"] is None and traj.verification["passed"]
    assert "started from the solved neighbour" in served.note
    cold = first.trajectory
    assert sum(s.iterations for s in traj.stages) < sum(s.iterations for s in cold.stages)
    # random seeding ignores the neighbour; it is recorded like any solve
    again = serve(_hop(mu=0.4, seeds=[1]), lib, seeding="random", log=lambda _text: None)
    assert "start" not in again.trajectory.request
    assert len(again.trajectory.stages) > 1


def test_a_request_between_two_solved_ones_starts_from_both_and_keeps_the_lower_j(
        library_with_a_hop):
    from traj_gen.planning.serve import serve

    lib, first = library_with_a_hop  # mu 0.2, and mu 0.4 from the test before
    served = serve(_hop(mu=0.32), lib, log=lambda _text: None,
                   neighbour_rule=replace(RULE, keep="lowest"))
    traj = served.trajectory
    start = traj.request["start"]
    candidates = start["candidates"]
    assert start["used"] and len(candidates) == 2
    assert {c["neighbour"] for c in candidates} >= {first.trajectory_id}
    assert [c["distance"] for c in candidates] == pytest.approx([0.16, 0.24])
    solved = [c["J"] for c in candidates if c.get("J") is not None]
    assert solved and traj.stages[-1].objective == pytest.approx(min(solved))
    assert start["neighbour"] == min(candidates, key=lambda c: c.get("J", np.inf))["neighbour"]
    assert traj.verification["passed"] and "the lower J kept" in served.note
    # keep: first, the starts in turn in this process: the first answer ends the search
    first = serve(_hop(mu=0.28), lib, log=lambda _text: None,
                  neighbour_rule=replace(RULE, keep="first"),
                  solver_overrides=IN_TURN).trajectory
    ends = first.request["start"]["candidates"]
    assert len(ends) == 2 and ends[0].get("J") == pytest.approx(first.stages[-1].objective)
    assert "answered first" in ends[1]["message"] and first.verification["passed"]


def test_a_far_request_is_reached_in_recorded_steps(library_with_a_hop):
    from traj_gen.planning.serve import serve

    lib, _first = library_with_a_hop
    before = set(lib.index())
    served = serve(_hop(mu=1.4), lib, log=lambda _text: None, solver_overrides=IN_TURN,
                   neighbour_rule=replace(RULE, max_distance=0.7))
    start = served.trajectory.request["start"]
    assert start["used"] and served.trajectory.verification["passed"]
    added = set(lib.index()) - before - {served.trajectory_id}
    # at least 1.2 from the nearest (mu 0.8 away on a scale of 0.5): the steps between are
    # solved and recorded, each within 0.7 of the one before
    assert len(start["steps"]) >= 1 and set(start["steps"]) == added
    assert start["distance"] <= 0.7
    assert f"through {len(added)} recorded step(s)" in served.note


def test_a_neighbour_start_that_fails_falls_back_to_the_seeds_beside_it_and_says_so(
        library_with_a_hop, tmp_path):
    from traj_gen.planning.serve import serve

    lib, _first = library_with_a_hop
    # One iteration cannot solve the last stage: the start fails as a real one does.
    ladder = {"stage_options": {"neighbour": {"max_iter": 1}}}
    told = []
    served = serve(_hop(mu=0.3), lib, log=lambda _text: None,
                   solver_overrides={"ladder": ladder},
                   progress=lambda stage, _label: told.append(stage))
    start = served.trajectory.request["start"]
    # the seed's stages reached the caller once the starts had failed
    assert [s.index for s in served.trajectory.stages] == [s.index for s in told[-len(
        served.trajectory.stages):]]
    assert not start["used"] and "max_iter" in start["message"]
    assert served.trajectory.request["seed_used"] == 0
    assert served.trajectory.verification["passed"]
    # the seed was a job of the same pool of solver processes as the two starts
    assert served.trajectory.request["solve_process"]["children"]
    ends = start["candidates"]
    assert [c.get("seed") for c in ends] == [None, None, 0] and "J" in ends[2], ends
    assert all("max_iter" in c["message"] for c in ends[:2])
    assert "seed 0, solved beside the start" in served.note
    with pytest.raises(SolveFailed, match="neighbour start failed"):
        serve(_hop(mu=0.25), lib, seeding="neighbour", log=lambda _text: None,
              solver_overrides={"ladder": ladder})
    with pytest.raises(SolveFailed, match="seeding 'neighbour'"):
        serve(_hop(mu=3.0), Library(tmp_path), seeding="neighbour", log=lambda _text: None)


def test_a_solution_written_into_its_own_problem_reads_back_and_another_n_keeps_its_times(
        library_with_a_hop):
    from traj_gen.optimize.trajectory_start import write_trajectory
    from traj_gen.planning.built_problems import build_problem

    _lib, first = library_with_a_hop
    traj = replace(first.trajectory, point=None)  # its samples alone
    problem, _task, _params = build_problem(_hop(mu=0.2))
    written = write_trajectory(problem, traj)
    assert written["nodes_from"] == written["nodes_to"] == 12
    assert written["written"] == "samples"
    nq = problem.nq
    np.testing.assert_allclose(problem.values(problem.m.q).reshape(12, 3, nq),
                               traj.q[1:].reshape(12, 3, nq), atol=1e-6)
    np.testing.assert_allclose(problem.values(problem.m.grf) * problem.bw, traj.grf, atol=1e-6)
    finer, _task, _params = build_problem(_hop(mu=0.2, nodes=24))
    write_trajectory(finer, traj)
    assert finer.duration() == pytest.approx(traj.duration, rel=1e-9)
    # every second fine node starts where a neighbour node starts
    np.testing.assert_allclose(finer.values(finer.m.tt0)[::2], traj.node_times[:-1], atol=1e-9)


def test_a_solution_keeps_its_solver_point_and_its_own_problem_restarts_from_it(
        library_with_a_hop, tmp_path):
    from traj_gen.planning.planner import NeighbourStart, plan

    lib, first = library_with_a_hop
    traj = first.trajectory
    kept = lib.point_of(first.path)  # recorded beside the MCAP file, read back whole
    assert kept is not None and kept.layout == traj.point.layout
    np.testing.assert_array_equal(kept.values, traj.point.values)
    np.testing.assert_array_equal(kept.lam_g, traj.point.lam_g)
    from_point = plan(_hop(mu=0.2), start=NeighbourStart(traj, "itself", multipliers=True))
    from_samples = plan(_hop(mu=0.2), start=NeighbourStart(replace(traj, point=None), "itself"))
    assert from_point.request["start"]["written"] == "solver point"
    assert from_point.request["start"]["multipliers"]
    assert from_samples.request["start"]["written"] == "samples"
    assert from_point.verification["passed"] and from_samples.verification["passed"]

    def iterations(t):
        return sum(s.iterations for s in t.stages)

    # the point and its multipliers are the solution itself: its own problem is solved again
    # where it stands, in fewer iterations than from the samples, which lose the multipliers
    assert iterations(from_point) < iterations(from_samples)
    assert from_point.stages[-1].objective == pytest.approx(traj.stages[-1].objective, rel=1e-5)
    # another problem's layout (another N) is not written from the point
    other = plan(_hop(mu=0.2, nodes=13), start=NeighbourStart(traj, "itself"))
    assert other.request["start"]["written"] == "samples"
    # a file recorded again without a point loses the old one: it belonged to another solution
    from traj_gen.planning.prerequisites import record

    fresh = Library(tmp_path)
    path = record(fresh, traj, _hop(mu=0.2))
    assert fresh.point_of(path) is not None
    record(fresh, replace(traj, point=None), _hop(mu=0.2))
    assert fresh.point_of(path) is None
