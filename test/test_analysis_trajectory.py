"""Trajectory-level analysis: summarize, the PNG writers and the GIF, on a hand-made hop.

The hop is a monopod with a straight vertical leg, so its foot is exactly 0.4 m below the base
and moves with it: known contact, flight and slip times. Foot kinematics and the drawn
skeleton are the model layer's (load_robot); the skeleton tests check it is a jointed chain of
the described links ending at the feet of the equations of motion.
"""

from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from traj_gen.analysis import summarize
from traj_gen.analysis.animation import animate, frame_times
from traj_gen.analysis.contact import trajectory_phases
from traj_gen.analysis.kinematics import foot_kinematics, leg_length, skeleton
from traj_gen.analysis.plots import plot_all
from traj_gen.model import load_robot
from traj_gen.model.description import load_description
from traj_gen.trajectory import Trajectory

ROOT = Path(__file__).resolve().parents[1]
RADAU = np.array([(4 - np.sqrt(6)) / 10, (4 + np.sqrt(6)) / 10, 1.0])
G = 9.81


@pytest.fixture(scope="module")
def monopod():
    return load_robot("monopod")


SLIDE = 0.3  # m/s: the foot slides forward with the base during stance
ARC_START, ARC_END = -0.1, 0.7  # s: the flight arcs would leave/meet the ground here


def hop(turn_deg: float = 0.0) -> Trajectory:
    """Flight - stance - flight along x with variable node steps (Radau sample times).

    The stance runs between the node times nearest 0.2 s and 0.35 s, so the loaded nodes
    cover it exactly; the base follows ballistic arcs (g = 9.81) that meet z = 0.4 (foot on
    the ground) at the stance's ends.
    """
    desc = load_description(ROOT / "config" / "robots" / "monopod.yaml")
    coords = desc.coordinates
    rng = np.random.default_rng(0)
    node_times = np.concatenate([[0.0], np.cumsum(rng.uniform(0.01, 0.02, 60))])
    node_times = node_times[node_times <= 0.6]
    node_times[-1] = 0.6
    n = len(node_times) - 1
    h = np.diff(node_times)
    t = np.concatenate([[0.0], (node_times[:-1, None] + h[:, None] * RADAU).ravel()])
    t_a, t_b = stance_of(node_times)
    before, after = t < t_a, t > t_b
    z = np.full_like(t, 0.4)
    dz = np.zeros_like(t)
    z[before] = 0.4 + 0.5 * G * (t_a - t[before]) * (t[before] - ARC_START)
    dz[before] = 0.5 * G * (t_a + ARC_START - 2 * t[before])
    z[after] = 0.4 + 0.5 * G * (t[after] - t_b) * (ARC_END - t[after])
    dz[after] = 0.5 * G * (t_b + ARC_END - 2 * t[after])
    q = np.zeros((t.size, len(coords)))
    dq = np.zeros_like(q)
    idx = {c: i for i, c in enumerate(coords)}
    q[:, idx["x"]], dq[:, idx["x"]] = SLIDE * t, SLIDE
    q[:, idx["z"]], dq[:, idx["z"]] = z, dz
    for name in ("theta", "theta_hip", "theta_knee"):
        q[:, idx[name]] = np.pi / 2  # body upright, leg straight down
    s = t / t[-1]
    turn = np.deg2rad(turn_deg)
    q[:, idx["psi"]] = turn * (3 * s**2 - 2 * s**3)
    dq[:, idx["psi"]] = turn * (6 * s - 6 * s**2) / t[-1]
    mid = 0.5 * (node_times[:-1] + node_times[1:])
    grf = np.zeros((n, 1, 3))
    stance = (mid > t_a) & (mid < t_b)
    weight = desc.total_mass * G
    grf[stance, 0, 2] = 2.0 * weight
    grf[stance, 0, 0] = -0.2 * 2.0 * weight  # friction opposes the forward slide: on the cone
    return Trajectory(
        robot="monopod", task="monopod-hop", coordinates=coords, joints=("hip", "knee"),
        feet=("foot",), t=t, q=q, dq=dq, ddq=np.zeros_like(q), node_times=node_times,
        tau=np.zeros((n, 2)), grf=grf, in_contact=grf[..., 2] > 0.01 * weight,
        slipping=grf[..., 2] > 0.01 * weight, request={"mu": 0.2, "turn_angle": turn_deg},
    )


def stance_of(node_times: np.ndarray) -> tuple[float, float]:
    return tuple(float(node_times[np.argmin(np.abs(node_times - c))]) for c in (0.2, 0.35))


def within_1cm(t_stance: float, arc_end: float) -> float:
    """How long before/after the stance a ballistic arc is below 1 cm: d (D - d) = 0.01/(g/2)
    with D the arc's duration, solved for the small root d."""
    span = abs(arc_end - t_stance)
    return (span - np.sqrt(span**2 - 4 * 0.01 / (0.5 * G))) / 2


def test_skeleton_rest_pose_feet_on_the_ground(monopod, biped):
    sk = skeleton(monopod, monopod.q_rest)
    assert np.allclose(sk.feet[0], [[0.0, 0.0, 0.0]], atol=1e-12)
    assert leg_length(monopod) == pytest.approx(0.4)
    sk = skeleton(biped, biped.q_rest)
    assert np.allclose(sk.feet[0], [[0.0, 0.1, 0.0], [0.0, -0.1, 0.0]], atol=1e-12)
    assert sk.segments[0, 0, 1, 2] == pytest.approx(0.8)  # the body protrudes up from the hip


@pytest.mark.parametrize("name", ["monopod", "biped"])
def test_skeleton_is_a_chain_of_the_described_links(name):
    """Segments come from the model's link frames, feet from its foot_positions (separate
    generated code): the links must have their lengths, join end to end, hang from the body
    at the described offsets and end at the feet."""
    robot = load_robot(name)
    desc = robot.description
    rng = np.random.default_rng(1)
    q = robot.q_rest + rng.uniform(-0.5, 0.5, (5, robot.nq))
    sk = skeleton(robot, q)
    assert sk.names == robot.links
    lengths = [lk.length for lk in desc.links]
    assert np.allclose(np.linalg.norm(sk.segments[:, :, 1] - sk.segments[:, :, 0], axis=-1),
                       lengths, atol=1e-12)
    seg = {n: sk.segments[:, i] for i, n in enumerate(sk.names)}
    base = q[:, :3]
    body = np.array([robot.link_frames(qk)[0].rotation for qk in q])
    # the base point: the centre of a centre-based body, the lower end of an end-based one
    at_base = seg[desc.body.name].mean(axis=1) if desc.body_base_point == "center" \
        else seg[desc.body.name][:, 0]
    assert np.allclose(at_base, base, atol=1e-12)
    if desc.hip_link is not None:
        assert np.allclose(seg[desc.hip_link.name].mean(axis=1), base, atol=1e-12)
    for f, leg in enumerate(desc.legs):
        hip = base + body @ np.array([0.0, leg.lateral_offset, 0.0])
        assert np.allclose(sk.hips[:, f], hip, atol=1e-12)
        joint = hip
        for ll in leg.links:
            assert np.allclose(seg[ll.link.name][:, 0], joint, atol=1e-12), ll.link.name
            joint = seg[ll.link.name][:, 1]
        assert np.allclose(joint, sk.feet[:, f], atol=1e-12)
    assert np.allclose(sk.feet, [robot.foot_positions(qk) for qk in q], atol=0)


def test_phases_of_the_hop(monopod):
    traj, robot = hop(), monopod
    kin = foot_kinematics(traj, robot)
    assert np.allclose(kin.tangential_speeds, SLIDE)
    t_a, t_b = stance_of(traj.node_times)
    phases = trajectory_phases(traj, robot)
    # Loaded exactly on the stance, sliding at 0.3 m/s all along: slip = stance.
    assert phases.slip_time == pytest.approx(t_b - t_a, abs=1e-12)
    # Contact also counts the few ms either side when the foot is within 1 cm of the ground.
    d_a, d_b = within_1cm(t_a, ARC_START), within_1cm(t_b, ARC_END)
    assert 0.005 < d_a < 0.01 and 0.005 < d_b < 0.01
    assert np.allclose(phases.contact, [[t_a - d_a, t_b + d_b]], atol=1e-4, rtol=0)
    assert phases.air_time == pytest.approx(0.6 - (t_b - t_a) - d_a - d_b, abs=2e-4)
    assert phases.slip_share == pytest.approx((t_b - t_a) / (t_b - t_a + d_a + d_b), abs=1e-3)


def test_summary_numbers(monopod):
    traj, robot = hop(turn_deg=-30.0), monopod
    s = summarize(traj, robot)
    assert s["gait"] == "run"
    assert s["average_velocity"] == pytest.approx(SLIDE)
    assert s["froude"] == pytest.approx(SLIDE**2 / (G * 0.4))
    assert s["effective_friction_during_slip"] == pytest.approx(1.0)
    assert "turn" in s["sections"] and "periodicity" not in s["sections"]
    assert s["turn_system"]["turn_angle_deg"] == pytest.approx(30.0)
    assert s["turn_system"]["overshoot"] == pytest.approx(0.0, abs=1e-9)
    assert s["solver_flags"]["foot"]["slip_time"] == pytest.approx(s["slip_time"])
    forced = summarize(traj, robot, sections={"periodicity", "sliding_mass"})
    assert forced["periodicity"]["worst_q"] == "psi"
    assert forced["periodicity"]["q_gap"] == pytest.approx(np.deg2rad(30.0))
    # The hop's horizontal speed is constant: the fit is exact but R^2 is undefined.
    assert forced["sliding_mass"]["rmse"] < 1e-9
    assert np.isnan(forced["sliding_mass"]["r_squared"])


def _check_outputs(traj, robot, tmp_path):
    pngs = plot_all(traj, robot, tmp_path / "png")
    assert set(pngs) == {"foot_contact", "heading", "speed", "phase_portraits",
                         "effective_friction"}
    for p in pngs.values():
        assert p.stat().st_size > 5000
        with Image.open(p) as img:
            assert img.format == "PNG" and img.size[0] > 300
    gif = animate(traj, robot, tmp_path / "hop.gif", max_frames=12)
    expected = len(frame_times(traj.t[0], traj.t[-1], max_frames=12))
    assert expected == 12
    with Image.open(gif) as img:
        assert img.format == "GIF" and img.n_frames == expected


def test_plots_and_animation_are_written(tmp_path, monopod):
    _check_outputs(hop(turn_deg=-30.0), monopod, tmp_path)
