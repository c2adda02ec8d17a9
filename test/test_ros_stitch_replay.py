"""stitcher_node and replay with real rclpy nodes and real MCAP files (fixture segments)."""

from __future__ import annotations

import time

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy", reason="rclpy is installed by scripts/bootstrap.sh")
from helpers import STAMP, StitcherGraph, fake_hop, segments, wait_for  # noqa: E402
from rclpy.node import Node  # noqa: E402
from traj_gen_msgs.srv import StitchTrajectories  # noqa: E402
from trajectory_msgs.msg import JointTrajectory  # noqa: E402
from visualization_msgs.msg import MarkerArray  # noqa: E402

from traj_gen.io.library import Library  # noqa: E402
from traj_gen.io.mcap_io import read_trajectory, write_trajectory  # noqa: E402
from traj_gen.ros.publishing import LATCHED_QOS, STREAM_QOS  # noqa: E402
from traj_gen.ros.replay import replay_file  # noqa: E402


@pytest.fixture
def graph(tmp_path):
    g = StitcherGraph(tmp_path / "lib", threads=3)
    yield g.stitcher, g.client("stitch_client")
    g.close()


def call(client_node, request, timeout=30.0):
    client = client_node.create_client(StitchTrajectories, "/stitcher/stitch")
    assert client.wait_for_service(timeout_sec=10.0)
    future = client.call_async(request)
    deadline = time.monotonic() + timeout
    while not future.done() and time.monotonic() < deadline:
        time.sleep(0.01)
    return future.result()


def test_stitched_trajectory_is_published_and_recorded(graph, tmp_path):
    _, client = graph
    lib, ids = segments(tmp_path)
    request = StitchTrajectories.Request()
    request.segments = [ids[0], str(lib.find(ids[1])), ids[2]]  # by id and by path
    response = call(client, request)
    assert response.success, response.message
    assert len(response.join_gaps) == 2 and max(response.join_gaps) < 1e-9
    one = fake_hop(nodes=8)
    assert response.duration == pytest.approx(3 * one.duration)
    got: list = []
    client.create_subscription(JointTrajectory, "/stitcher/joint_trajectory", got.append,
                               LATCHED_QOS)
    assert wait_for(got) and len(got[0].points) == 1 + 3 * 24
    traj = read_trajectory(response.mcap_path)
    assert traj.task == "stitched" and traj.n_nodes == 24
    assert np.isclose(traj.q[-1, 0], 3 * one.q[-1, 0])  # three hops forward


def test_stitch_errors_name_the_segment_and_the_node_keeps_serving(graph, tmp_path):
    _, client = graph
    _, ids = segments(tmp_path)
    bad_file = tmp_path / "corrupt.mcap"
    bad_file.write_bytes(b"\x89MCAP0\r\n garbage")
    cases = [
        ([ids[0], str(tmp_path / "missing.mcap")], "segments[1]", "no such MCAP file"),
        ([str(bad_file)], "segments[0]", "MCAP"),
        (["ffffffffffffffff"], "segments[0]", "no trajectory"),
        ([], "segments", "at least one"),
    ]
    for segs, field, text in cases:
        request = StitchTrajectories.Request()
        request.segments = segs
        response = call(client, request)
        assert not response.success and field in response.message and text in response.message, \
            response.message
    # a join that does not meet: the second segment starts 5 cm higher
    high = fake_hop(nodes=8, task="steady-state")
    high.q[:, 2] += 0.05
    path = write_trajectory(tmp_path / "high.mcap", high, STAMP)
    request = StitchTrajectories.Request()
    request.segments = [ids[0], str(path)]
    response = call(client, request)
    assert not response.success
    assert "segment 0 (acceleration) and segment 1 (steady-state)" in response.message
    request.segments = ids
    assert call(client, request).success


def test_replay_republishes_with_timing(graph, tmp_path):
    _, client = graph
    traj = fake_hop(nodes=8)
    path = write_trajectory(tmp_path / "hop.mcap", traj, STAMP)
    joints: list = []
    markers: list = []
    client.create_subscription(JointTrajectory, "/planner/joint_trajectory", joints.append,
                               LATCHED_QOS)
    client.create_subscription(MarkerArray, "/planner/markers",
                               lambda m: markers.append((time.monotonic(), m)), STREAM_QOS)
    player = Node("replayer", context=client.context)
    executor = client.executor
    executor.add_node(player)
    time.sleep(0.5)
    rate = 0.25  # slowed down so that the schedule (~1.1 s) dwarfs delivery jitter under load
    count = replay_file(player, path, rate=rate)
    assert count > 0
    wait_for(markers, 1 + traj.n_nodes)
    assert joints and len(joints[0].points) == len(traj.t)
    assert len(markers) == 1 + traj.n_nodes  # foot paths, then one array per knot
    received = np.array([stamp for stamp, _ in markers])
    expected = np.diff(traj.node_times[:-1]) / rate
    # Paced, not dumped: the median gap between knots follows the file's clock at `rate`.
    # (The median, because one message delivered late on a loaded machine shifts two gaps.)
    assert np.median(np.diff(received[1:])) == pytest.approx(np.median(expected), rel=0.35)
    assert received[-1] - received[0] == pytest.approx(expected.sum(), abs=0.6)
    executor.remove_node(player)
    player.destroy_node()


def test_real_accel_steady_decel_is_stitched_published_and_recorded(graph, tmp_path, accel,
                                                                     steady, decel):
    """Solved biped segments (small N, shared session fixtures) through the stitcher node."""
    _, client = graph
    lib = Library(tmp_path / "lib")
    ids = []
    for k, segment in enumerate((accel, steady, decel)):
        tid = f"{k + 16:016x}"
        write_trajectory(lib.path_for(segment.task, tid), segment, STAMP, trajectory_id=tid)
        ids.append(tid)
    got: list = []
    client.create_subscription(JointTrajectory, "/stitcher/joint_trajectory", got.append,
                               LATCHED_QOS)
    request = StitchTrajectories.Request()
    request.segments = ids
    response = call(client, request, timeout=60.0)
    assert response.success, response.message
    assert len(response.join_gaps) == 2 and max(response.join_gaps) < 1e-3
    nodes = accel.n_nodes + steady.n_nodes + decel.n_nodes
    assert wait_for(got) and len(got[-1].points) == 1 + 3 * nodes
    recorded = read_trajectory(response.mcap_path)
    assert recorded.task == "stitched" and recorded.n_nodes == nodes
    assert response.duration == pytest.approx(accel.duration + steady.duration + decel.duration)
    assert np.all(np.diff(recorded.t) > 0)
    # It starts at rest and ends at rest, and it went forward.
    assert np.abs(recorded.dq[0]).max() < 1e-6 and np.abs(recorded.dq[-1]).max() < 1e-6
    assert recorded.q[-1, recorded.coordinates.index("x")] > 0.1
