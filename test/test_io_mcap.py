"""MCAP recording of a Trajectory: real files, decoded with mcap-ros2-support (no classes)."""

from __future__ import annotations

import numpy as np
import pytest
from mcap.reader import make_reader
from test_io_fixtures import fake_hop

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
from traj_gen.io.robot_frames import RobotFrames, description
from traj_gen.io.schemas import SEPARATOR, msg_definition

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
            "/planner/solve_stats", "/planner/request", "/tf", "/robot_description",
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
    assert frames == ["body", "thigh", "shank", "foot"]
    stats = by_topic["/planner/solve_stats"][0].message
    assert stats["verified"] and stats["stage_count"] == 4 and stats["variables"] == 1234
    assert stats["iterations"] == sum(s.iterations for s in traj.stages)
    urdf = by_topic["/robot_description"][0].message["data"]
    assert '<joint name="hip" type="revolute">' in urdf and '<link name="shank">' in urdf


def test_frames_put_the_foot_on_the_ground_at_rest():
    frames = RobotFrames(description("monopod"))
    q = np.radians([0, 0, 0, 0, 90, 0, 90, 90])
    q[2] = 0.4
    assert np.allclose(frames.foot_positions(q), [[0.0, 0.0, 0.0]], atol=1e-12)
    traj = fake_hop()
    k = 20  # in flight: the foot rises with the body
    v = frames.foot_velocities(traj.q[k], traj.dq[k])
    h = 1e-7
    fd = (frames.foot_positions(traj.q[k] + h * traj.dq[k]) - frames.foot_positions(traj.q[k]))
    assert np.allclose(v, fd / h, atol=1e-5)


@pytest.mark.parametrize("name", ["monopod", "biped"])
def test_frames_match_the_model_kinematics(name):
    model = pytest.importorskip("traj_gen.model")
    if not hasattr(model, "load_robot"):
        pytest.skip("traj_gen.model.load_robot has not landed")
    robot = model.load_robot(name)
    frames = RobotFrames(description(name))
    legs = {ll.link.name: ll.link for leg in frames.desc.legs for ll in leg.links}
    rng = np.random.default_rng(1)
    for _ in range(3):
        q_rest = np.array(frames.desc.q_rest, float)
        q = q_rest + rng.normal(scale=0.3, size=q_rest.shape)
        dq = rng.normal(size=q.shape)
        ours = frames.foot_positions(q)
        assert np.allclose(ours, np.asarray(robot.foot_positions(q), float).reshape(ours.shape),
                           atol=1e-9)
        assert np.allclose(frames.foot_velocities(q, dq), np.asarray(
            robot.foot_velocities(q, dq), float).reshape(ours.shape), atol=1e-6)
        poses = frames.world_poses(q)
        for link in robot.link_frames(q):
            pos, rot = poses[link.name]
            assert np.allclose(rot, link.rotation, atol=1e-9), link.name
            if link.name in legs:  # the leg link frame sits at its proximal joint
                pos = pos + rot @ np.array([legs[link.name].length / 2, 0.0, 0.0])
            elif frames.desc.body_base_point == "end" and link.name == frames.base:
                pos = pos + rot @ np.array([-frames.desc.body.length / 2, 0.0, 0.0])
            assert np.allclose(pos, link.position, atol=1e-9), link.name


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
