"""Our MCAP recordings read by an independent reader: rosbags (pure Python, its own CDR decoder
and its own ROS 2 Jazzy type store), not the mcap / mcap-ros2-support code that wrote them."""

from __future__ import annotations

from collections import Counter

import pytest
from helpers import fake_hop

from traj_gen.io.mcap_io import iter_raw, write_trajectory

rosbags = pytest.importorskip("rosbags", reason="rosbags is a test dependency (requirements.txt)")
from rosbags.highlevel import AnyReader  # noqa: E402
from rosbags.typesys import Stores, get_typestore  # noqa: E402

STAMP = 1_700_000_000_000_000_000


def test_rosbags_decodes_every_message_of_a_recording(tmp_path):
    traj = fake_hop(nodes=8)
    path = tmp_path / "hop.mcap"
    write_trajectory(path, traj, STAMP, "/planner", "0123456789abcdef")
    written = Counter(m.topic for m in iter_raw(path))

    decoded: Counter = Counter()
    # The file's own ros2msg schemas define traj_gen_msgs (unknown to rosbags); the Jazzy
    # store supplies nothing else: every type must decode from what the file carries.
    with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        for connection, log_time, raw in reader.messages():
            msg = reader.deserialize(raw, connection.msgtype)
            decoded[connection.topic] += 1
            if connection.topic == "/tf_static":
                assert [t.child_frame_id for t in msg.transforms] == ["foot"]
                assert log_time == STAMP
            if connection.topic == "/planner/joint_trajectory":
                assert list(msg.joint_names) == ["hip", "knee"]
                assert len(msg.points) == len(traj.t)
            if connection.topic == "/planner/ground_reaction_forces":
                assert [c.foot for c in msg.contacts] == ["foot"]

    assert decoded == written and sum(decoded.values()) > 50
    assert types["/tf"] == types["/tf_static"] == "tf2_msgs/msg/TFMessage"
    assert types["/planner/ground_reaction_forces"] == "traj_gen_msgs/msg/ContactStates"
    assert types["/planner/solve_stats"] == "traj_gen_msgs/msg/SolveStats"
