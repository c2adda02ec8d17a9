"""MCAP recording of a Trajectory: real files, decoded with mcap-ros2-support (no classes)."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest
from helpers import RADAU, fake_hop
from mcap.reader import make_reader

from traj_gen.io import messages
from traj_gen.io.library import Library, trajectory_id
from traj_gen.io.mcap_io import (
    McapReadError,
    iter_raw,
    read_metadata,
    read_records,
    read_trajectory,
    write_records,
    write_trajectory,
)
from traj_gen.io.schemas import SEPARATOR, msg_definition
from traj_gen.model import load_robot
from traj_gen.trajectory import Trajectory

STAMP = 1_700_000_000_123_456_789


def _assert_same(a, b):
    assert (a.robot, a.task, a.coordinates, a.joints, a.feet) == (
        b.robot, b.task, b.coordinates, b.joints, b.feet)
    for name in ("t", "q", "dq", "ddq", "node_times", "tau", "grf", "in_contact", "slipping"):
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype and np.array_equal(x, y), name
    assert a.request == b.request and a.stages == b.stages
    assert a.problem_size == b.problem_size and a.verification == b.verification
    assert sorted(a.extras) == sorted(b.extras)
    for k in a.extras:
        assert np.array_equal(a.extras[k], b.extras[k]), k


def test_schema_text_embeds_every_nested_definition():
    text = msg_definition("traj_gen_msgs/msg/ContactStates")
    assert text.startswith("# The contact state of every foot")
    for header in ("MSG: std_msgs/Header", "MSG: builtin_interfaces/Time",
                   "MSG: builtin_interfaces/Duration", "MSG: traj_gen_msgs/ContactState",
                   "MSG: geometry_msgs/Vector3", "MSG: geometry_msgs/Point"):
        assert f"{SEPARATOR}\n{header}\n" in text, header
    tf = msg_definition("tf2_msgs/msg/TFMessage")
    assert "MSG: geometry_msgs/TransformStamped" in tf and "MSG: geometry_msgs/Quaternion" in tf


def test_recording_round_trips_exactly(tmp_path):
    traj = fake_hop()
    path = write_trajectory(tmp_path / "hop.mcap", traj, STAMP, trajectory_id="abc")
    assert path.exists() and not (tmp_path / "hop.mcap.tmp").exists()
    _assert_same(read_trajectory(path), traj)
    meta = read_metadata(path)
    assert meta["trajectory_id"] == "abc" and meta["task"] == "monopod-hop"
    assert float(meta["duration"]) == traj.duration


def test_file_is_ros2_mcap_and_decodes_as_published(tmp_path):
    traj = fake_hop()
    records = messages.trajectory_records(traj, STAMP, "/planner", "abc")
    path = write_trajectory(tmp_path / "hop.mcap", traj, STAMP, records=records)
    with open(path, "rb") as f:
        reader = make_reader(f)
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
        assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
        names = {s.name for s in summary.schemas.values()}
    assert "trajectory_msgs/msg/JointTrajectory" in names and "tf2_msgs/msg/TFMessage" in names
    decoded = read_records(path)
    assert [(r.topic, r.log_time) for r in decoded] == [(r.topic, r.log_time) for r in records]
    for got, want in zip(decoded, records, strict=True):
        assert got.type_name == want.type_name
        _assert_contains(got.message, want.message, got.topic)


def _assert_contains(got, want, where):
    """Every field written is decoded back (float32 fields to float32 precision); fields the
    builder left out are the encoder's defaults."""
    if isinstance(want, dict):
        for k, v in want.items():
            _assert_contains(got[k], v, f"{where}.{k}")
    elif isinstance(want, list):
        assert len(got) == len(want), where
        for i, (g, w) in enumerate(zip(got, want, strict=True)):
            _assert_contains(g, w, f"{where}[{i}]")
    elif isinstance(want, float):
        assert got == pytest.approx(want, rel=1e-7, abs=1e-7), where
    else:
        assert got == want, where


def test_topics_and_timing(tmp_path):
    traj = fake_hop(nodes=8)
    recs = messages.trajectory_records(traj, STAMP, "/planner")
    by_topic: dict[str, list] = {}
    for r in recs:
        by_topic.setdefault(r.topic, []).append(r)
    assert {"/planner/joint_trajectory", "/planner/base_trajectory",
            "/planner/ground_reaction_forces", "/planner/wrench/foot", "/planner/markers",
            "/planner/solve_stats", "/planner/request", "/tf", "/tf_static", "/robot_description",
            "/traj_gen/trajectory_data"} == set(by_topic)
    jt = by_topic["/planner/joint_trajectory"][0].message
    assert jt["joint_names"] == ["hip", "knee"] and len(jt["points"]) == len(traj.t)
    assert jt["points"][5]["effort"] == traj.tau[traj.sample_node[5]].tolist()
    # every GRF/TF message is logged at stamp + its time on the trajectory
    grf_times = [r.log_time - STAMP for r in by_topic["/planner/ground_reaction_forces"]]
    assert grf_times == [round(t * 1e9) for t in traj.node_times[:-1]]
    tf = by_topic["/tf"]
    assert len(tf) == len(traj.t) and tf[-1].log_time - STAMP == round(traj.duration * 1e9)
    frames = [x["child_frame_id"] for x in tf[0].message["transforms"]]
    assert frames == ["body", "thigh", "shank"]  # the moving frames
    # the fixed ones once, at the start, on the latched /tf_static (as tf2 expects them)
    (static,) = by_topic["/tf_static"]
    assert static.log_time == STAMP
    assert [(x["header"]["frame_id"], x["child_frame_id"])
            for x in static.message["transforms"]] == [("shank", "foot")]
    stats = by_topic["/planner/solve_stats"][0].message
    assert stats["verified"] and stats["stage_count"] == 4 and stats["variables"] == 1234
    assert stats["iterations"] == sum(s.iterations for s in traj.stages)
    urdf = by_topic["/robot_description"][0].message["data"]
    assert '<joint name="hip" type="revolute">' in urdf and '<link name="shank">' in urdf


def _random_trajectory(robot, seed: int, nodes: int = 3) -> Trajectory:
    """States scattered around the rest pose; forces and flags random (only shapes matter)."""
    rng = np.random.default_rng(seed)
    h = 0.03
    node_times = np.arange(nodes + 1) * h
    t = np.concatenate([[0.0], (node_times[:-1, None] + RADAU[None, :] * h).ravel()])
    m, nf = len(t), robot.n_feet
    return Trajectory(
        robot=robot.name, task="test", coordinates=robot.coordinates, joints=robot.joints,
        feet=robot.feet, t=t, q=robot.q_rest + rng.normal(scale=0.4, size=(m, robot.nq)),
        dq=rng.normal(size=(m, robot.nq)), ddq=rng.normal(size=(m, robot.nq)),
        node_times=node_times, tau=rng.normal(size=(nodes, robot.n_joints)),
        grf=rng.normal(scale=10.0, size=(nodes, nf, 3)), in_contact=np.ones((nodes, nf), bool),
        slipping=np.zeros((nodes, nf), bool), request={"mu": 0.7})


def _xyz(element, key: str = "xyz") -> np.ndarray:
    return np.array([float(v) for v in element.get(key).split()])


def _matrix(quat: dict) -> np.ndarray:
    x, y, z, w = (quat[k] for k in "xyzw")
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def _about(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues: rotation by ``angle`` about the unit ``axis``."""
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


@pytest.mark.parametrize("name", ["monopod", "biped"])
def test_published_tf_through_the_urdf_is_the_model_kinematics(name):
    """Do what rviz does -- chain /tf through /robot_description's joints -- and compare the
    world poses with the model's link COMs and feet (the equations of motion's kinematics).
    Catches a wrong URDF joint or inertial origin, joint axis, joint angle or base pose."""
    robot = load_robot(name)
    traj = _random_trajectory(robot, seed=1)
    recs = messages.trajectory_records(traj, STAMP)
    urdf = ET.fromstring(next(r for r in recs if r.topic == "/robot_description")
                         .message["data"])
    joint_of = {j.find("child").get("link"): j for j in urdf.iter("joint")}

    def depth(link: str) -> int:  # joints from the URDF root (the base) down to ``link``
        joint = joint_of.get(link)
        return 0 if joint is None else 1 + depth(joint.find("parent").get("link"))

    com_in_link = {lk.get("name"): _xyz(lk.find("inertial/origin")) for lk in urdf.iter("link")
                   if lk.find("inertial") is not None}
    jt = next(r for r in recs if r.topic == "/planner/joint_trajectory").message
    column = {n: i for i, n in enumerate(jt["joint_names"])}
    tfs = [r for r in recs if r.topic == "/tf"]
    (static,) = [r.message["transforms"] for r in recs if r.topic == "/tf_static"]
    assert len(tfs) == len(traj.t)
    poses_at: dict[int, dict] = {}
    for k, rec in enumerate(tfs):
        poses: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        # a TF consumer joins the fixed frames (/tf_static) to each instant's tree, parents
        # first: the fixed ones hang below moving ones (feet) or the base (a hip link)
        for tf in sorted(rec.message["transforms"] + static,
                         key=lambda tf: depth(tf["child_frame_id"])):
            parent, child = tf["header"]["frame_id"], tf["child_frame_id"]
            trans = np.array([tf["transform"]["translation"][a] for a in "xyz"])
            rot = _matrix(tf["transform"]["rotation"])
            if parent == "world":
                poses[child] = (trans, rot)
                continue
            joint = joint_of[child]
            assert joint.find("parent").get("link") == parent
            np.testing.assert_allclose(trans, _xyz(joint.find("origin")), atol=1e-9)
            if joint.get("type") == "revolute":  # by the published joint angle
                angle = jt["points"][k]["positions"][column[joint.get("name")]]
                np.testing.assert_allclose(rot, _about(_xyz(joint.find("axis")), angle),
                                           atol=1e-9)
            else:
                np.testing.assert_allclose(rot, np.eye(3), atol=1e-12)
            p_pos, p_rot = poses[parent]
            poses[child] = (p_pos + p_rot @ trans, p_rot @ rot)
        q = traj.q[k]
        assert set(poses) == set(robot.links) | set(robot.feet)
        for link in robot.link_frames(q):
            pos, rot = poses[link.name]
            np.testing.assert_allclose(rot, link.rotation, atol=1e-9, err_msg=link.name)
            np.testing.assert_allclose(pos + rot @ com_in_link[link.name], link.position,
                                       atol=1e-9, err_msg=link.name)
        np.testing.assert_allclose([poses[f][0] for f in robot.feet], robot.foot_positions(q),
                                   atol=1e-9)
        poses_at[rec.log_time] = poses
    # A wrench is in its foot's TF frame: turned back to the world it is the node's GRF.
    for n in range(traj.n_nodes):
        for f, foot in enumerate(robot.feet):
            rec = next(r for r in recs if r.topic == f"/planner/wrench/{foot}"
                       and r.log_time == STAMP + round(traj.node_times[n] * 1e9))
            local = np.array([rec.message["wrench"]["force"][a] for a in "xyz"])
            rot = poses_at[rec.log_time][foot][1]
            np.testing.assert_allclose(rot @ local, traj.grf[n, f], atol=1e-9)


def test_a_crash_while_writing_leaves_no_file(tmp_path):
    records = messages.trajectory_records(fake_hop(), STAMP)

    def crashing():
        yield from records[:5]
        raise RuntimeError("disk on fire")

    target = tmp_path / "x.mcap"
    with pytest.raises(RuntimeError):
        write_records(target, crashing())
    assert not target.exists() and not list(tmp_path.iterdir())


def test_missing_and_corrupt_files_raise_a_clear_error(tmp_path):
    with pytest.raises(McapReadError, match="no such MCAP file"):
        read_trajectory(tmp_path / "nope.mcap")
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"definitely not mcap")
    with pytest.raises(McapReadError):
        read_trajectory(bad)
    good = write_trajectory(tmp_path / "good.mcap", fake_hop(), STAMP)
    truncated = tmp_path / "cut.mcap"
    truncated.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    with pytest.raises(McapReadError):
        read_trajectory(truncated)
    assert len(list(iter_raw(good))) > 10


def test_library_ids_are_stable_and_ignore_the_time_limit(tmp_path):
    a = {"robot": "monopod", "task": "monopod-hop", "seeds": [1], "mu": 0.8, "time_limit": 10}
    b = {"time_limit": 99.0, "mu": 0.8, "seeds": [1], "task": "monopod-hop", "robot": "monopod"}
    assert trajectory_id(a) == trajectory_id(b)
    assert trajectory_id(a) != trajectory_id({**a, "seeds": [2]})
    lib = Library(tmp_path / "lib")
    tid = trajectory_id(a)
    assert lib.find(tid) is None
    path = write_trajectory(lib.path_for("monopod-hop", tid), fake_hop(), STAMP)
    lib.add(tid, path, {"task": "monopod-hop"})
    assert lib.find(tid) == path and lib.index()[tid]["file"] == path.name


def test_fake_hop_follows_the_sampling_convention():
    traj = fake_hop()
    assert traj.q.shape == (1 + 3 * 12, 8)
    assert np.all(np.diff(traj.t) > 0)
    assert traj.t[3] == traj.node_times[1]
    assert traj.in_contact[0, 0] and not traj.in_contact[6, 0]
    assert traj.success
