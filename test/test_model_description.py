"""Robot files -> descriptions: masses, inertias, bounds, q_rest, joint maps, errors."""

import math
from pathlib import Path

import numpy as np
import pytest

from traj_gen.errors import InvalidRequest
from traj_gen.model import load_robot, parse_description
from traj_gen.model.robot import resolve_robot_file

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def robots(tmp_path_factory):
    """Both robots, derived once into a cache shared with the other test_model_* modules."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("TRAJ_GEN_CACHE", str(tmp_path_factory.getbasetemp() / "traj_gen_cache"))
        yield {name: load_robot(name) for name in ("monopod", "biped")}


def test_coordinates_joints_feet_names(robots):
    mono, bip = robots["monopod"], robots["biped"]
    assert mono.coordinates == ("x", "y", "z", "phi", "theta", "psi", "theta_hip", "theta_knee")
    assert bip.coordinates == ("x", "y", "z", "phi", "theta", "psi", "theta_left_hip",
                               "theta_left_knee", "theta_right_hip", "theta_right_knee")
    assert mono.joints == ("hip", "knee")
    assert bip.joints == ("left_hip", "left_knee", "right_hip", "right_knee")
    assert mono.feet == ("foot",)
    assert bip.feet == ("left_foot", "right_foot")


def test_total_mass(robots):
    assert robots["monopod"].total_mass == pytest.approx(2.5)  # body 1.0 + 2 x 0.75
    assert robots["biped"].total_mass == pytest.approx(4.75)  # body 1.0 + hip + 4 x 0.75


def test_cylinder_inertias_3_18_to_3_20(robots):
    frames = {f.name: f for f in robots["biped"].link_frames(robots["biped"].q_rest)}
    r, m, l_leg, l_body = 0.025, 0.75, 0.2, 0.4
    axial, trans = 0.5 * m * r**2, m * (3 * r**2 + l_leg**2) / 12
    np.testing.assert_allclose(frames["left_thigh"].inertia, [axial, trans, trans])
    np.testing.assert_allclose(frames["hip"].inertia, [trans, axial, trans])  # axis lateral
    np.testing.assert_allclose(frames["body"].inertia,
                               [0.5 * r**2, (3 * r**2 + l_body**2) / 12,
                                (3 * r**2 + l_body**2) / 12])


def test_bounds_in_si(robots):
    b = robots["biped"].bounds
    assert b["x"] == (-2.0, 2.0) and b["y"] == (-2.0, 2.0) and b["z"] == (0.0, 2.0)
    assert b["phi"] == pytest.approx((-math.pi / 4, math.pi / 4))
    assert b["theta"] == pytest.approx((0.0, math.pi))
    assert b["psi"] == pytest.approx((-math.pi / 2, math.pi / 2))
    assert set(b) == set(robots["biped"].coordinates)
    m = robots["monopod"].motor
    assert (m.stall_torque, m.no_load_speed) == (54.0, 47.1)


@pytest.mark.parametrize("name", ["monopod", "biped"])
def test_q_rest_links_vertical_feet_on_ground(robots, name):
    rob = robots[name]
    q = rob.q_rest
    np.testing.assert_allclose(rob.foot_positions(q)[:, 2], 0.0, atol=1e-12)
    for frame in rob.link_frames(q):
        if frame.name == "hip":  # the lateral hip link: its axis stays along world y
            np.testing.assert_allclose(frame.rotation[:, 1], [0, 1, 0], atol=1e-12)
        else:  # every other link's axis (local x) points straight down
            np.testing.assert_allclose(frame.rotation[:, 0], [0, 0, -1], atol=1e-12)
    for c, (lo, hi) in rob.bounds.items():
        assert lo <= q[rob.coordinates.index(c)] <= hi, c
    for name_, row, lo, hi in rob.joint_limits:
        assert lo - 1e-12 <= row @ q <= hi + 1e-12, name_


def test_torque_map_and_relative_rates(robots):
    bip = robots["biped"]
    c = {n: i for i, n in enumerate(bip.coordinates)}
    B = bip.B
    assert B.shape == (10, 4)
    hip, knee = B[:, bip.joints.index("left_hip")], B[:, bip.joints.index("left_knee")]
    assert hip[c["theta_left_hip"]] == 1 and hip[c["theta"]] == -1 and abs(hip).sum() == 2
    assert knee[c["theta_left_knee"]] == 1 and knee[c["theta_left_hip"]] == -1
    assert abs(knee).sum() == 2
    np.testing.assert_array_equal(bip.joint_relative_rates_matrix, B.T)
    sym_B = np.array(bip.symbolic.B, dtype=float)
    np.testing.assert_array_equal(sym_B, B)


def test_joint_limit_rows_absolute_hip_and_knee_flexion(robots):
    mono = robots["monopod"]
    limits = {jl.name: jl for jl in mono.joint_limits}
    c = {n: i for i, n in enumerate(mono.coordinates)}
    q = mono.q_rest.copy()
    q[c["theta"]] += 0.3  # the body's pitch does not enter the (3.40) hip row as printed
    q[c["theta_hip"]] -= 0.5  # thigh swung forward: its absolute pitch is 90 deg - 0.5
    q[c["theta_knee"]] += 0.2  # shank rotated backward of the thigh: knee flexion +0.7
    assert limits["hip"].row @ q == pytest.approx(math.pi / 2 - 0.5)
    assert (limits["hip"].lower, limits["hip"].upper) == pytest.approx((0, math.radians(135)))
    assert limits["knee"].row @ q == pytest.approx(0.7)
    assert (limits["knee"].lower, limits["knee"].upper) == pytest.approx((0, math.radians(135)))


def test_unknown_robot_name():
    with pytest.raises(InvalidRequest) as exc:
        load_robot("x")
    assert exc.value.field == "robot"
    msg = str(exc.value)
    assert msg.startswith("robot: unknown robot 'x'; known: ")
    assert "biped" in msg and "monopod" in msg


def test_missing_file_and_bad_contents(tmp_path):
    with pytest.raises(InvalidRequest, match="not found"):
        load_robot(tmp_path / "nope.yaml")
    text = (REPO / "config/robots/monopod.yaml").read_text()
    with pytest.raises(InvalidRequest, match="mass"):
        parse_description(text.replace("mass: 1.0", "mass: -1.0"))
    with pytest.raises(InvalidRequest, match="phi_deg"):
        parse_description(text.replace("phi_deg: [-45.0, 45.0]", "phi_deg: [45.0, -45.0]"))
    with pytest.raises(InvalidRequest, match="base_point"):
        parse_description(text.replace("base_point: center", "base_point: top"))


def test_name_resolves_to_repo_config():
    assert resolve_robot_file("biped") == REPO / "config" / "robots" / "biped.yaml"
