"""The (3.40) hip limit's reference: ``hip_limit: absolute`` (as printed, the default) or ``body``.

One monopod derivation (a private cache), then its ``absolute`` twin loaded from the same
cache entry; rows, the optimizer's constraints and the verifier's check on hand-set poses.
No solve.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pyomo.environ as pe
import pytest

from traj_gen.errors import InvalidRequest
from traj_gen.io.robot_frames import urdf_joint_range
from traj_gen.model import load_robot, parse_description
from traj_gen.model.derivation import dynamics_signature
from traj_gen.model.description import load_description
from traj_gen.optimize.problem import Problem, ProblemSpec
from traj_gen.optimize.verify import failure_summary, verify_trajectory
from traj_gen.trajectory import Trajectory

REPO = Path(__file__).resolve().parents[1]
MONOPOD = (REPO / "config" / "robots" / "monopod.yaml").read_text()
ABSOLUTE = MONOPOD
BODY = MONOPOD.replace("hip_limit: absolute", "hip_limit: body")
LIMIT = math.radians(135.0)


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    """(body, absolute) monopods; the second must come from the first one's cache entry."""
    root = tmp_path_factory.mktemp("hip_limit")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("TRAJ_GEN_CACHE", str(root / "cache"))
        path = root / "monopod.yaml"  # same name, so the same cache file name
        path.write_text(BODY)
        body = load_robot(path)
        absolute = load_robot("monopod")
    return body, absolute


def pose(robot, theta_deg: float, hip_deg: float, knee_deg: float | None = None) -> np.ndarray:
    q = robot.q_rest.copy()
    c = {n: i for i, n in enumerate(robot.coordinates)}
    q[c["theta"]] = math.radians(theta_deg)
    q[c["theta_hip"]] = math.radians(hip_deg)
    q[c["theta_knee"]] = math.radians(hip_deg if knee_deg is None else knee_deg)
    return q


def violation(robot, q: np.ndarray) -> float:
    """Largest (3.40) violation (rad) of pose q, from the robot's rows."""
    return max(max(lo - row @ q, row @ q - hi, 0.0) for _, row, lo, hi in robot.joint_limits)


def test_config_files_use_the_thesis_reference_and_the_key_defaults_to_it():
    for name in ("monopod", "biped"):
        desc = load_description(REPO / "config" / "robots" / f"{name}.yaml")
        assert desc.hip_limit == "absolute"
    assert "hip_limit: absolute\n" in MONOPOD
    assert parse_description(MONOPOD.replace("hip_limit: absolute\n", "")).hip_limit == "absolute"


def test_unknown_reference_names_the_field_and_the_allowed_values():
    with pytest.raises(InvalidRequest) as exc:
        parse_description(MONOPOD.replace("hip_limit: absolute", "hip_limit: thigh"))
    assert exc.value.field == "robot"
    msg = str(exc.value)
    assert "hip_limit" in msg and "'body'" in msg and "'absolute'" in msg and "thigh" in msg


def test_only_the_hips_change_reference():
    desc = parse_description(ABSOLUTE)
    refs = {j.name: j.limit_reference for j in desc.joints}
    assert refs == {"hip": "absolute", "knee": "parent"}
    biped = (REPO / "config" / "robots" / "biped.yaml").read_text()
    refs = {j.name: j.limit_reference for j in
            parse_description(biped).joints}
    assert refs == {"left_hip": "absolute", "left_knee": "parent", "right_hip": "absolute",
                    "right_knee": "parent"}


def test_switching_reuses_the_derived_model(pair):
    body, absolute = pair
    assert not body.stats["from_cache"]
    assert absolute.stats["from_cache"]  # limits are not part of the dynamics
    assert (body.hip_limit, absolute.hip_limit) == ("body", "absolute")


def test_signature_ignores_limits_bounds_motor_and_comments():
    base = dynamics_signature(parse_description(MONOPOD))
    for old, new in (("hip_limit: absolute", "hip_limit: body"),
                     ("limit_deg: [0.0, 135.0]", "limit_deg: [-45.0, 135.0]"),
                     ("theta_deg: [0.0, 180.0]", "theta_deg: [10.0, 170.0]"),
                     ("stall_torque_Nm: 54.0", "stall_torque_Nm: 20.0"),
                     ("flexion_sign: -1", "flexion_sign: 1"),
                     ("schema_version: 1", "# a comment\nschema_version: 1")):
        assert old in MONOPOD, old
        assert dynamics_signature(parse_description(MONOPOD.replace(old, new, 1))) == base, new
    heavier = MONOPOD.replace("mass: 1.0", "mass: 1.5", 1)
    assert dynamics_signature(parse_description(heavier)) != base


def test_rows_body_relative_versus_absolute(pair):
    body, absolute = pair
    rows = {jl.name: jl for jl in absolute.joint_limits}
    c = {n: i for i, n in enumerate(absolute.coordinates)}
    expected = np.zeros(absolute.nq)
    expected[c["theta_hip"]] = 1.0  # theta_hip itself: the thesis's absolute angle
    np.testing.assert_array_equal(rows["hip"].row, expected)
    assert (rows["hip"].lower, rows["hip"].upper) == pytest.approx((0.0, LIMIT))
    knee_b = {jl.name: jl for jl in body.joint_limits}["knee"]
    np.testing.assert_array_equal(rows["knee"].row, knee_b.row)  # the knee stays relative
    assert violation(absolute, absolute.q_rest) == 0.0 and violation(body, body.q_rest) == 0.0

    upright_extended = pose(body, 90.0, 120.0)  # trunk upright, thigh 30 deg behind vertical
    assert violation(body, upright_extended) == pytest.approx(math.radians(30.0))
    assert violation(absolute, upright_extended) == 0.0
    leaning = pose(body, 130.0, 120.0)  # what `body` needs for that thigh: a leaning trunk
    assert violation(body, leaning) == 0.0 and violation(absolute, leaning) == 0.0
    too_far = pose(body, 150.0, 140.0)  # 50 deg behind vertical: past the thesis's 135 deg
    assert violation(body, too_far) == 0.0
    assert violation(absolute, too_far) == pytest.approx(math.radians(5.0))


def test_problem_constraints_are_the_robot_rows(pair):
    _, absolute = pair
    problem = Problem(absolute, ProblemSpec(nodes=4, horizon=0.4))
    m = problem.m
    q = pose(absolute, 100.0, 125.0, 160.0)
    for n in m.N:
        for i in m.Q:
            m.q0[n, i].set_value(float(q[i]))
            for j in m.J:
                m.q[n, j, i].set_value(float(q[i]))
    for l_idx, (_, row, lo, hi) in enumerate(absolute.joint_limits):
        for con in (m.joint_limits[0, 2, l_idx], m.joint_limits_start[l_idx]):
            assert pe.value(con.body) == pytest.approx(row @ q)
            assert (pe.value(con.lower), pe.value(con.upper)) == pytest.approx((lo, hi))


def static_trajectory(robot, q: np.ndarray, request: dict | None = None) -> Trajectory:
    n = 2
    t = np.linspace(0.0, 0.2, 1 + 3 * n)
    qs = np.tile(q, (t.size, 1))
    return Trajectory(
        robot=robot.name, task="monopod-hop", coordinates=robot.coordinates,
        joints=robot.joints, feet=robot.feet, t=t, q=qs, dq=np.zeros_like(qs),
        ddq=np.zeros_like(qs), node_times=np.linspace(0.0, 0.2, n + 1),
        tau=np.zeros((n, robot.n_joints)), grf=np.zeros((n, robot.n_feet, 3)),
        in_contact=np.zeros((n, robot.n_feet), bool), slipping=np.zeros((n, robot.n_feet), bool),
        request=request or {})


def test_verifier_checks_the_robot_reference(pair):
    body, absolute = pair
    traj = static_trajectory(body, pose(body, 90.0, 120.0))  # thigh behind an upright trunk
    rep_b = verify_trajectory(traj, body, friction="cone", mu=0.2, eps=1e-4)
    rep_a = verify_trajectory(traj, absolute, friction="cone", mu=0.2, eps=1e-4)
    assert rep_b["checks"]["bounds"]["max"] == pytest.approx(math.radians(30.0))
    assert not rep_b["checks"]["bounds"]["passed"]
    assert "bounds 0.52 > 1e-06" in failure_summary(rep_b)  # what a failed plan's message says
    assert rep_a["checks"]["bounds"]["passed"]
    assert (rep_b["hip_limit"], rep_a["hip_limit"]) == ("body", "absolute")
    assert "hip_limit_reference" not in rep_a["checks"]

    solved_absolute = static_trajectory(body, body.q_rest, {"hip_limit": "absolute"})
    rep = verify_trajectory(solved_absolute, body, friction="cone", mu=0.2, eps=1e-4)
    assert "hip_limit_reference" in rep["failed"]
    rep = verify_trajectory(solved_absolute, absolute, friction="cone", mu=0.2, eps=1e-4)
    assert "hip_limit_reference" not in rep["checks"]


def test_urdf_range_of_an_absolute_hip():
    desc = parse_description(ABSOLUTE)
    hip, knee = desc.joints
    # child - parent with theta_hip in [0, 135] deg and theta in (0, 180) deg
    assert urdf_joint_range(desc, hip) == pytest.approx((-math.pi, LIMIT))
    assert urdf_joint_range(desc, knee) == pytest.approx((0.0, LIMIT))
    body_hip = parse_description(BODY).joints[0]
    assert urdf_joint_range(parse_description(BODY), body_hip) == pytest.approx((-LIMIT, 0.0))


def test_request_key_sees_the_reference_only_when_absolute(tmp_path):
    from traj_gen.planning.keys import robot_hip_limit

    path = tmp_path / "monopod.yaml"
    path.write_text(BODY)
    # "body" is left out of the key (the keys solved before the option stay); "absolute" in.
    assert (robot_hip_limit("monopod"), robot_hip_limit(str(path))) == ("absolute", "body")
