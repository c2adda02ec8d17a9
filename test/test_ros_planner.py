"""planner_node with real rclpy nodes in one process: publish + record, library, bad input.

Solving tests (a real monopod hop at tiny N) are in test_ros_solve.py; here the solutions are
hand-made fixtures (helpers.fake_hop) handed to the node's publish-and-record path.
"""

from __future__ import annotations

import threading
import time
from pathlib import Path

import pytest

rclpy = pytest.importorskip("rclpy", reason="rclpy is installed by scripts/bootstrap.sh")
from helpers import Graph, fake_hop, hop_request, record_and_deliver, wait_for  # noqa: E402
from rclpy.serialization import deserialize_message  # noqa: E402
from traj_gen_msgs.msg import ContactStates, SolveStats  # noqa: E402
from trajectory_msgs.msg import JointTrajectory, MultiDOFJointTrajectory  # noqa: E402

from traj_gen.io.library import trajectory_id  # noqa: E402
from traj_gen.io.mcap_io import iter_raw, read_records, read_trajectory  # noqa: E402
from traj_gen.ros import convert  # noqa: E402
from traj_gen.ros.publishing import GRF_QOS  # noqa: E402
from traj_gen.ros.solve_queue import Job  # noqa: E402


@pytest.fixture
def graph(tmp_path):
    g = Graph(tmp_path / "library")
    yield g
    g.close()


def test_published_solution_equals_the_recording(graph, tmp_path):
    traj = fake_hop()
    outcome = record_and_deliver(graph.planner, traj, "0123456789abcdef",
                                 tmp_path / "library" / "x.mcap")
    assert outcome.success
    joint = wait_for(graph.subscribe(JointTrajectory, "/planner/joint_trajectory"))
    base = wait_for(graph.subscribe(MultiDOFJointTrajectory, "/planner/base_trajectory"))
    grf = wait_for(graph.subscribe(ContactStates, "/planner/ground_reaction_forces", GRF_QOS),
                   traj.n_nodes)
    stats = wait_for(graph.subscribe(SolveStats, "/planner/solve_stats"))
    # late subscribers (created after publishing) still get the solution: transient local
    assert joint and base and stats and len(grf) == traj.n_nodes
    path = Path(outcome.mcap_path)
    raw = {m.topic: m for m in iter_raw(path)}
    assert deserialize_message(raw["/planner/joint_trajectory"].data, JointTrajectory) == joint[0]
    assert deserialize_message(raw["/planner/base_trajectory"].data,
                               MultiDOFJointTrajectory) == base[0]
    assert deserialize_message(raw["/planner/solve_stats"].data, SolveStats) == stats[0]
    decoded = read_records(path, topics=["/planner/joint_trajectory",
                                         "/planner/ground_reaction_forces"])
    assert decoded[0].message == convert.to_dict(joint[0])
    assert [r.message for r in decoded[1:]] == [convert.to_dict(m) for m in grf]
    assert len(joint[0].points) == len(traj.t) and list(joint[0].joint_names) == ["hip", "knee"]
    back = read_trajectory(path)
    assert (back.q == traj.q).all() and (back.grf == traj.grf).all()


def test_a_repeated_request_is_served_from_the_library(graph, tmp_path):
    req = hop_request()
    request = graph.planner.build_request(req.request)
    tid = trajectory_id(request.to_dict())
    path = graph.planner.library.path_for(request.task, tid)
    graph.planner.library.record(fake_hop(), tid, path)
    joint = graph.subscribe(JointTrajectory, "/planner/joint_trajectory")
    response = graph.call(graph.plan, req, timeout=20.0)
    assert response.success, response.message
    assert "served from the library" in response.message
    assert response.trajectory_id == tid and response.mcap_path == str(path)
    assert response.stats.verified and response.stats.stage_count == 4
    assert wait_for(joint, 1)


BAD = [
    ({"task": "moonwalk"}, "task", "monopod-hop"),
    ({"task": ""}, "task", "allowed"),
    ({"robot": "hexapod"}, "robot", "monopod"),
    ({"nodes": 2}, "nodes", "4..400"),
    ({"mu": -1.0}, "mu", "(0, 5]"),
    ({"target_speed": 50.0}, "target_speed", "0..10"),
    ({"turn_angle": 45.0}, "turn_angle", "allowed"),
    ({"friction": "velcro"}, "friction", "pyramid"),
    ({"extra_yaml": "{unclosed: ["}, "extra_yaml", "YAML"),
    ({"extra_yaml": "{bogus: 1}"}, "extras.bogus", "allowed"),
]


def test_bad_input_gets_a_clear_error_and_the_node_keeps_serving(graph):
    for fields, field, allowed in BAD:
        response = graph.call(graph.plan, hop_request(**fields), timeout=20.0)
        assert not response.success, fields
        assert field in response.message and allowed in response.message, response.message
    # still serving: a valid request (served from the library, so no solve is needed)
    req = hop_request()
    request = graph.planner.build_request(req.request)
    tid = trajectory_id(request.to_dict())
    graph.planner.library.record(fake_hop(), tid)
    assert graph.call(graph.plan, req, timeout=20.0).success


def _occupy(planner) -> threading.Event:
    """Keep the planner's queue busy (as a long solve would) until the event is set."""
    release = threading.Event()
    planner.queue.submit(Job(work=lambda: release.wait(60.0), label="a long solve"))
    return release


def test_a_service_request_waits_its_turn_within_its_time_limit(graph):
    # Ready in the library, so its turn takes no solve.
    req = hop_request()
    request = graph.planner.build_request(req.request)
    tid = trajectory_id(request.to_dict())
    graph.planner.library.record(fake_hop(), tid)

    release = _occupy(graph.planner)
    try:
        # Waits longer than its time limit: answered when the limit passes, nothing solved.
        asked = time.monotonic()
        late = graph.call(graph.plan, hop_request(time_limit=1.0), timeout=20.0)
        took = time.monotonic() - asked
        assert not late.success and late.message.startswith("time_limit: 1 s passed"), late.message
        assert "waited" in late.message and "nothing was solved" in late.message
        assert 1.0 <= took < 3.0
        # A bad field is named at once, not after the wait.
        bad = graph.call(graph.plan, hop_request(nodes=2), timeout=5.0)
        assert not bad.success and "nodes" in bad.message
        # Within its limit: it waits, gets its turn when the running one ends, and is served.
        future = graph.plan.call_async(hop_request(time_limit=30.0))
        time.sleep(1.0)
        assert not future.done()
    finally:
        release.set()
    deadline = time.monotonic() + 20.0
    while not future.done() and time.monotonic() < deadline:
        time.sleep(0.01)
    response = future.result()
    assert response.success, response.message
    assert "served from the library" in response.message and "waited" in response.message
    assert response.trajectory_id == tid
