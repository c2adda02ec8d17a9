"""planner_node with the real solver: ~/plan and ~/plan_trajectory for a tiny monopod hop."""

from __future__ import annotations

import time

import pytest

rclpy = pytest.importorskip("rclpy", reason="rclpy is installed by scripts/bootstrap.sh")
model = pytest.importorskip("traj_gen.model")
if not hasattr(model, "load_robot"):
    pytest.skip("traj_gen.model.load_robot has not landed", allow_module_level=True)

from action_msgs.msg import GoalStatus  # noqa: E402
from helpers import Graph, hop_request, wait_for  # noqa: E402
from rclpy.action import ActionClient  # noqa: E402
from rclpy.serialization import deserialize_message  # noqa: E402
from traj_gen_msgs.action import PlanTrajectory as PlanAction  # noqa: E402
from trajectory_msgs.msg import JointTrajectory  # noqa: E402

from traj_gen.io.mcap_io import iter_raw, read_records, read_trajectory  # noqa: E402
from traj_gen.optimize.checkpoint import read_meta  # noqa: E402
from traj_gen.ros import convert  # noqa: E402

N, EPS = 12, 1e-2


@pytest.fixture
def graph(tmp_path):
    g = Graph(tmp_path / "library")
    yield g
    g.close()


def _wait(future, timeout):
    deadline = time.monotonic() + timeout
    while not future.done() and time.monotonic() < deadline:
        time.sleep(0.01)
    assert future.done(), "no answer in time"
    return future.result()


def test_plan_service_solves_publishes_and_records(graph):
    joint = graph.subscribe(JointTrajectory, "/planner/joint_trajectory")
    response = graph.call(graph.plan, hop_request(nodes=N, final_eps=EPS, seeds=[0, 1, 2]),
                          timeout=150.0)
    assert response.success, response.message
    assert response.stats.verified and response.stats.iterations > 0
    assert wait_for(joint)
    raw = next(m for m in iter_raw(response.mcap_path) if m.topic == "/planner/joint_trajectory")
    assert deserialize_message(raw.data, JointTrajectory) == joint[0]
    decoded = read_records(response.mcap_path, topics=["/planner/joint_trajectory"])
    assert decoded[0].message == convert.to_dict(joint[0])
    traj = read_trajectory(response.mcap_path)
    assert traj.n_nodes == N and traj.success
    # the same request again: served from the library, no solve
    start = time.monotonic()
    again = graph.call(graph.plan, hop_request(nodes=N, final_eps=EPS, seeds=[0, 1, 2]))
    assert again.success and "library" in again.message and time.monotonic() - start < 10


def test_action_feedback_per_stage_and_cancel(graph):
    client = ActionClient(graph.client_node, PlanAction, "/planner/plan_trajectory")
    assert client.wait_for_server(timeout_sec=10.0)
    goal = PlanAction.Goal()
    goal.request = hop_request(nodes=N, final_eps=EPS, seeds=[0]).request
    feedback: list = []
    handle = _wait(client.send_goal_async(goal, feedback_callback=lambda f: feedback.append(
        (time.monotonic(), f.feedback.stage))), 10.0)
    assert handle.accepted
    result = _wait(handle.get_result_async(), 150.0)
    assert result.status == GoalStatus.STATUS_SUCCEEDED, result.result.message
    count = result.result.stats.stage_count
    assert count >= 2 and len(feedback) >= count  # one feedback per stage (per seed tried)
    assert [s.stage for _, s in feedback[-count:]] == list(range(count))
    assert all(s.stage_count == count and s.seed == 0 for _, s in feedback[-count:])
    assert result.result.mcap_path and result.result.stats.verified

    # cancel mid-solve: a fresh request (different seed, so not served from the library)
    goal.request = hop_request(nodes=N, final_eps=1e-4, seeds=[4]).request
    feedback.clear()
    handle = _wait(client.send_goal_async(goal, feedback_callback=lambda f: feedback.append(
        (time.monotonic(), f.feedback.stage))), 10.0)
    deadline = time.monotonic() + 120.0  # a stage's feedback, not the queue's
    while not any(s.stage_count for _, s in feedback) and time.monotonic() < deadline:
        time.sleep(0.01)
    assert any(s.stage_count for _, s in feedback), "no stage finished"
    slowest = max(s.wall_time for _, s in feedback)
    asked = time.monotonic()
    _wait(handle.cancel_goal_async(), 10.0)
    result = _wait(handle.get_result_async(), 120.0)
    assert result.status == GoalStatus.STATUS_CANCELED, result.result.message
    assert result.result.message == "canceled"
    assert time.monotonic() - asked < max(5.0, 2 * slowest + 2.0)

    # the same request again goes on after the canceled solve's last solved stage
    library = graph.planner.library.folder
    [checkpoint] = (library / "checkpoints").glob("monopod-hop_*.checkpoint")
    saved = read_meta(checkpoint)["stages"][-1]["index"]
    feedback.clear()
    handle = _wait(client.send_goal_async(goal, feedback_callback=lambda f: feedback.append(
        (time.monotonic(), f.feedback.stage))), 10.0)
    result = _wait(handle.get_result_async(), 150.0)
    assert result.status == GoalStatus.STATUS_SUCCEEDED, result.result.message
    assert f"went on after stage {saved}" in result.result.message
    stages = [s.stage for _, s in feedback if s.stage_count]  # not the queue's feedback
    assert stages[0] == saved + 1  # no stage before it was solved again
    assert result.result.stats.verified and not checkpoint.exists()
