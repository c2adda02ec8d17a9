"""/tf and /tf_static live from the planner node, and tf2_msgs' Jazzy type hash is upstream's.

tf2_msgs is not among the PyPI wheels: scripts/bootstrap.sh (and the colcon build) build it from
third_party/tf2_msgs with the same rosidl path as traj_gen_msgs. RViz, Foxglove and tf2
listeners of a full ROS 2 Jazzy install only match our /tf if its type hash equals upstream's.
"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

import pytest

rclpy = pytest.importorskip("rclpy", reason="rclpy is installed by scripts/bootstrap.sh")
pytest.importorskip("tf2_msgs.msg", reason="tf2_msgs is built by scripts/bootstrap.sh")
from helpers import Graph, fake_hop, record_and_deliver, wait_for  # noqa: E402
from tf2_msgs.msg import TFMessage  # noqa: E402

from traj_gen.ros.publishing import LATCHED_QOS, STREAM_QOS  # noqa: E402

# Upstream ROS 2 Jazzy's RIHS01 type hashes. Source: rosbags 0.11.9, which ships the Jazzy
# message definitions and computes the hash from them:
#   get_typestore(Stores.ROS2_JAZZY).hash_rihs01('tf2_msgs/msg/TFMessage')
UPSTREAM_HASH = {
    "tf2_msgs/msg/TFMessage":
        "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087",
    "tf2_msgs/msg/TF2Error":
        "RIHS01_db2485e7d6a0ec75bf087e058ee45df682acc3a621ca7780503d10aac141809a",
}


def built_hashes(type_name: str) -> dict[str, str]:
    """The hashes rosidl computed for the installed type (its type description file, on
    AMENT_PREFIX_PATH or in the venv's prefix, where scripts/bootstrap.sh installs it)."""
    pkg, _, name = type_name.split("/")
    prefixes = [*os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep), sys.prefix]
    path = next(p for p in (Path(x) / "share" / pkg / "msg" / f"{name}.json" for x in prefixes
                            if x) if p.exists())
    return {h["type_name"]: h["hash_string"] for h in json.loads(path.read_text())["type_hashes"]}


@pytest.mark.parametrize("type_name", sorted(UPSTREAM_HASH))
def test_built_tf2_msgs_hash_equals_upstream_jazzy(type_name):
    assert built_hashes(type_name)[type_name] == UPSTREAM_HASH[type_name]


@pytest.fixture
def graph(tmp_path):
    g = Graph(tmp_path / "library", animate=True)  # TF played in real time, as for rviz2
    yield g
    g.close()


def test_subscriber_receives_tf_live_from_the_planner(graph, tmp_path):
    node = graph.client_node
    tf: list = []
    node.create_subscription(TFMessage, "/tf", tf.append, STREAM_QOS)
    # The planner offers /tf from its start, so a live view is matched before a solution.
    deadline = time.monotonic() + 10.0
    while not node.get_publishers_info_by_topic("/tf") and time.monotonic() < deadline:
        time.sleep(0.05)
    (endpoint,) = node.get_publishers_info_by_topic("/tf")
    assert str(endpoint.topic_type_hash) == UPSTREAM_HASH["tf2_msgs/msg/TFMessage"]
    time.sleep(0.5)  # let the subscription match (volatile: nothing is resent)

    traj = fake_hop()
    outcome = record_and_deliver(graph.planner, traj, "0123456789abcdef",
                                 tmp_path / "library" / "x.mcap")
    assert outcome.success
    wait_for(tf, len(traj.t), timeout=15.0)
    assert len(tf) == len(traj.t)  # one per sample, played at the trajectory's pace
    assert [t.child_frame_id for t in tf[0].transforms] == ["body", "thigh", "shank"]
    stamps = [t.transforms[0].header.stamp.sec * 10**9 + t.transforms[0].header.stamp.nanosec
              for t in tf]
    assert stamps == sorted(stamps) and stamps[-1] - stamps[0] == round(traj.duration * 1e9)
    # The fixed frames on /tf_static: latched, so a subscriber that joins later gets them.
    static: list = []
    node.create_subscription(TFMessage, "/tf_static", static.append, LATCHED_QOS)
    wait_for(static, 1)
    assert [(t.header.frame_id, t.child_frame_id) for t in static[0].transforms] == [
        ("shank", "foot")]
