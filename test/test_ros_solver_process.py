"""planner_node with its solve in a solver process (planning/solver_process.py): a cancel
is answered within 2 s, and a solver process killed outright (as the OOM killer does) is a
failed request, not a dead node: the next request is served."""

from __future__ import annotations

import os
import signal
import time

import pytest

rclpy = pytest.importorskip("rclpy", reason="rclpy is installed by scripts/bootstrap.sh")
from action_msgs.msg import GoalStatus  # noqa: E402
from helpers import Graph, hop_request  # noqa: E402
from rclpy.action import ActionClient  # noqa: E402
from traj_gen_msgs.action import PlanTrajectory as PlanAction  # noqa: E402

from traj_gen.planning.solver_process import running_solvers  # noqa: E402

N = 12


@pytest.fixture
def graph(tmp_path):
    g = Graph(tmp_path / "library")
    yield g
    g.close()


def _wait(check, timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while not check() and time.monotonic() < deadline:
        time.sleep(0.01)
    assert check(), "timed out"


def _goal(client: ActionClient, feedback: list, **fields):
    goal = PlanAction.Goal()
    goal.request = hop_request(nodes=N, **fields).request
    future = client.send_goal_async(goal, feedback_callback=lambda f: feedback.append(
        f.feedback.stage))
    _wait(future.done, 10.0)
    assert future.result().accepted
    return future.result()


def _result(handle, timeout: float):
    future = handle.get_result_async()
    _wait(future.done, timeout)
    return future.result()


def test_a_cancel_is_answered_within_two_seconds_and_a_killed_solver_is_a_failure(graph):
    client = ActionClient(graph.client_node, PlanAction, "/planner/plan_trajectory")
    assert client.wait_for_server(timeout_sec=10.0)

    # Cancel once the first stage has come back: answered within 2 s, whatever the stage.
    feedback: list = []
    handle = _goal(client, feedback, final_eps=1e-4, seeds=[4, 5])
    _wait(lambda: any(s.stage_count for s in feedback), 120.0)
    asked = time.monotonic()
    cancel = handle.cancel_goal_async()
    result = _result(handle, 10.0)
    took = time.monotonic() - asked
    _wait(cancel.done, 5.0)
    assert result.status == GoalStatus.STATUS_CANCELED, result.result.message
    assert took < 2.0, took
    _wait(lambda: not running_solvers(), 5.0)

    # The solver process killed mid-solve: that request fails and says so ...
    feedback.clear()
    handle = _goal(client, feedback, final_eps=1e-4, seeds=[6])
    _wait(lambda: any(s.stage_count for s in feedback) and bool(running_solvers()), 120.0)
    for pid in running_solvers():
        os.kill(pid, signal.SIGKILL)
    result = _result(handle, 10.0)
    assert result.status == GoalStatus.STATUS_ABORTED, result.result.message
    assert "the solver process died: killed by signal 9 (SIGKILL" in result.result.message

    # ... and the node serves the next one.
    response = graph.call(graph.plan, hop_request(nodes=N, final_eps=1e-2, seeds=[0]),
                          timeout=150.0)
    assert response.success, response.message
