"""Mirror images (model/mirror.py) and mirrored neighbour starts (planning/neighbours.py): the
mirror of a solved motion satisfies the mirrored problem exactly, and a request whose library
holds only its mirror image starts from it."""

from __future__ import annotations

import os
from dataclasses import replace
from pathlib import Path

import numpy as np
import pyomo.environ as pe
import pytest

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from traj_gen.io.library import Library
from traj_gen.model import load_robot
from traj_gen.model.description import load_description, parse_description
from traj_gen.model.mirror import MirrorMap
from traj_gen.model.robot import resolve_robot_file
from traj_gen.optimize.trajectory_start import write_trajectory
from traj_gen.planning import neighbours
from traj_gen.planning.built_problems import build_problem
from traj_gen.planning.neighbours import NeighbourRule
from traj_gen.planning.planner import NeighbourStart, plan
from traj_gen.request import PlanRequest
from traj_gen.trajectory import Trajectory

ROOT = Path(__file__).resolve().parents[1]
RIGHT_90 = ROOT / "docs/results/chapter5-6_runs/biped_turn_right90_2ms/seed_1.npz"
IN_TURN = {"processes": {"solver_process": "never"}}


def _mirror(robot: str) -> MirrorMap:
    found = MirrorMap.of(load_description(resolve_robot_file(robot)))
    assert found is not None
    return found


def test_the_biped_mirror_swaps_its_legs_and_negates_y_roll_and_yaw():
    m = _mirror("biped")
    desc = load_description(resolve_robot_file("biped"))
    names = [desc.coordinates[i] for i in m.coordinates]
    assert names == ["x", "y", "z", "phi", "theta", "psi", "theta_right_hip",
                     "theta_right_knee", "theta_left_hip", "theta_left_knee"]
    assert [c for c, s in zip(desc.coordinates, m.signs, strict=True) if s < 0] == [
        "y", "phi", "psi"]
    assert m.feet == (1, 0) and _mirror("monopod").feet == (0,)


def test_a_robot_whose_legs_differ_has_no_mirror():
    text = resolve_robot_file("biped").read_text()
    # the right thigh heavier than the left: no longer its own mirror image
    lopsided = text.replace("      - name: right_thigh\n        coordinate: theta_right_hip\n"
                            "        joint: right_hip\n        mass: 0.75",
                            "      - name: right_thigh\n        coordinate: theta_right_hip\n"
                            "        joint: right_hip\n        mass: 0.9")
    assert lopsided != text
    assert MirrorMap.of(parse_description(lopsided)) is None


def test_the_mirror_of_a_solved_turn_satisfies_the_equations_of_motion():
    traj = Trajectory.load(RIGHT_90)
    m = _mirror("biped")
    robot = load_robot("biped")
    back = m.trajectory(m.trajectory(traj, ("turn_angle",)), ("turn_angle",))
    np.testing.assert_array_equal(back.q, traj.q)
    np.testing.assert_array_equal(back.grf, traj.grf)
    assert back.request["turn_angle"] == traj.request["turn_angle"]
    left = m.trajectory(traj, ("turn_angle",))
    assert left.request["turn_angle"] == -90.0 and left.point is None
    worst = {}
    for name, t in (("solved", traj), ("mirrored", left)):
        # each collocation point's sample against its node's torques and forces
        worst[name] = max(
            float(np.max(np.abs(robot.eom_residual(t.q[i], t.dq[i], t.ddq[i],
                                                   t.tau[(i - 1) // 3], t.grf[(i - 1) // 3]))))
            for i in range(1, len(t.t)))
    assert worst["solved"] < 1e-3
    assert worst["mirrored"] == pytest.approx(worst["solved"], rel=1e-6, abs=1e-9)
    # and the lateral forces of the two feet traded places
    np.testing.assert_allclose(left.grf[:, 0, 1], -traj.grf[:, 1, 1])


def _hop(**kw) -> PlanRequest:
    fields = {"robot": "monopod", "task": "monopod-hop", "mu": 0.2, "nodes": 12, "seeds": [0],
              "max_seed_attempts": 1, "final_eps": 1e-2, "backend": "casadi", **kw}
    return PlanRequest(**fields)


def _broken(request: PlanRequest, traj: Trajectory) -> dict[str, float]:
    """Each constraint block ``traj`` written into ``request``'s last stage breaks by more
    than 1e-6, with its worst violation."""
    problem, _task, _params = build_problem(request)
    duration = float(traj.node_times[-1] - traj.node_times[0])
    problem.set_stage(request.final_eps, 0.0, 1.0, 2.0 * duration)
    write_trajectory(problem, traj)
    broken: dict[str, float] = {}
    for con in problem.m.component_data_objects(pe.Constraint, active=True):
        body = pe.value(con.body)
        worst = max(pe.value(con.lower) - body if con.has_lb() else 0.0,
                    body - pe.value(con.upper) if con.has_ub() else 0.0)
        if worst > 1e-6:
            name = con.parent_component().name
            broken[name] = max(broken.get(name, 0.0), worst)
    return broken


@pytest.fixture(scope="module")
def library_with_a_hop(tmp_path_factory):
    from traj_gen.planning.serve import serve

    lib = Library(tmp_path_factory.mktemp("library"))
    served = serve(_hop(), lib, seeding="random", log=lambda _text: None)
    assert served.trajectory.verification["passed"] and served.trajectory.point is not None
    return lib, served


def test_a_hop_mirrored_breaks_nothing_in_the_mirrored_hop(library_with_a_hop):
    _lib, first = library_with_a_hop
    away = _hop(extras={"heading_deg": -45.0})
    mirrored = _mirror("monopod").trajectory(first.trajectory, ("heading_deg",))
    assert mirrored.point is not None and mirrored.point.mirror is not None
    assert _broken(away, mirrored) == {}  # written from its mirrored solver point
    assert _broken(away, replace(mirrored, point=None)) == {}  # and from its samples
    # the same motion unmirrored breaks the heading it starts along (4.11)
    assert _broken(away, replace(first.trajectory, point=None))


def test_a_pyramid_hops_mirrored_solver_point_breaks_nothing():
    from traj_gen.planning.serve import serve

    here = _hop(friction="pyramid")
    solved = serve(here, None, seeding="random", log=lambda _text: None).trajectory
    mirrored = _mirror("monopod").trajectory(solved, ("heading_deg",))
    # the pyramid's y+ and y- edges trade places; written wrong, the slip directions break
    assert _broken(replace(here, extras={"heading_deg": -45.0}), mirrored) == {}


def test_a_request_whose_library_holds_its_mirror_image_starts_from_it(library_with_a_hop):
    from traj_gen.planning.serve import serve

    lib, first = library_with_a_hop
    away = _hop(extras={"heading_deg": -45.0})
    # 90 deg of heading is out of reach unmirrored
    off = NeighbourRule.load({"mirror": 0.0})
    assert neighbours.nearest(lib, away, off) is None
    rule = NeighbourRule.load({"mirror": 1.0})
    found = neighbours.nearest(lib, away, rule)
    assert found.mirrored and found.distance == 0.0 and found.rank == 1.0
    assert neighbours.steps_towards(away, found, rule) == [away]
    served = serve(away, lib, log=lambda _text: None, solver_overrides=IN_TURN,
                   neighbour_rule=rule)
    traj = served.trajectory
    start = traj.request["start"]
    assert start["used"] and start["mirrored"] and start["neighbour"] == first.trajectory_id
    assert "started from the mirror image of the solved neighbour" in served.note
    assert start["written"] == "mirrored solver point"
    assert traj.verification["passed"] and traj.request["seed_used"] is None
    # the mirrored point is the mirrored problem's solution: the stage goes as the hop's
    # own problem restarted from its own point does
    itself = plan(_hop(), start=NeighbourStart(first.trajectory, "itself",
                                                enter_eps=rule.enter_eps))
    assert [s.iterations for s in traj.stages] == [s.iterations for s in itself.stages]
    assert traj.stages[-1].objective == pytest.approx(itself.stages[-1].objective, rel=1e-6)
    # the unmirrored solution, when it is nearer than the penalty, is preferred
    near = replace(away, extras={"heading_deg": 40.0})
    assert not neighbours.nearest(lib, near, rule).mirrored


def test_a_mirror_is_never_the_second_start_on_the_other_side(tmp_path):
    lib = Library(tmp_path)
    for tid, heading in (("a" * 16, 45.0), ("b" * 16, 60.0)):
        (tmp_path / f"monopod-hop_{tid}.mcap").write_bytes(b"")
        lib.add(tid, tmp_path / f"monopod-hop_{tid}.mcap",
                {"problem": neighbours.describe(_hop(extras={"heading_deg": heading})),
                 "objective": 1.0})
    scales = {**NeighbourRule.load().scales, "heading_deg": 50.0}
    rule = NeighbourRule.load({"mirror": 0.1, "scales": scales})
    # along 10 deg: a (+45) is 0.7 away, b (+60) 1.0 on the same side, b's mirror (-60)
    # 1.4 + 0.1 on the other side
    request = _hop(extras={"heading_deg": 10.0})
    found = neighbours.nearest(lib, request, rule)
    assert found.trajectory_id == "a" * 16 and not found.mirrored
    assert neighbours.across(lib, request, rule, found) is None


def test_the_rule_names_a_bad_mirror_distance():
    with pytest.raises(ValueError, match=r"neighbours\.mirror"):
        NeighbourRule.load({"mirror": -1.0})
