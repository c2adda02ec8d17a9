"""planner_node finds the apex of acceleration, deceleration and turn itself (real rclpy nodes,
real solver): from its library, else by solving the steady-state gait first.

The long solve is shared, not added: the session fixture ``planned_turn`` (conftest.py) asks a
node for a 45 deg right turn *without* an apex, the session's steady gait being in its
library, and test_tasks_biped checks that same turn's physics, so the suite still solves one
turn. The gait-solve path (labelled feedback, cancel) runs at N = 8 with the first stage
capped at two iterations: it only has to start, not succeed.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

rclpy = pytest.importorskip("rclpy", reason="rclpy is installed by scripts/bootstrap.sh")

from action_msgs.msg import GoalStatus  # noqa: E402
from helpers import FINAL_EPS, SEEDS, SPEED, Graph, N, request, wait_for  # noqa: E402  # noqa: E402
from rclpy.action import ActionClient  # noqa: E402
from traj_gen_msgs.action import PlanTrajectory as PlanAction  # noqa: E402
from traj_gen_msgs.srv import PlanTrajectory  # noqa: E402

from traj_gen.io.library import Library, trajectory_id  # noqa: E402
from traj_gen.io.mcap_io import read_trajectory  # noqa: E402
from traj_gen.planning.keys import request_key  # noqa: E402

TURN_DEG = 45.0
# The node's answer matches helpers.request("turn", ...): as many attempts as seeds, no limit.
NODE_PARAMS = {"max_seed_attempts": len(SEEDS), "time_limit": 0.0}


def biped_request(task: str, **fields: Any) -> PlanTrajectory.Request:
    """A PlanTrajectory request as a user sends it: no robot (the task's), no apex."""
    req = PlanTrajectory.Request()
    req.request.task = task
    req.request.target_speed = SPEED
    req.request.nodes = N
    req.request.seeds = list(SEEDS)
    req.request.final_eps = FINAL_EPS
    req.request.backend = "casadi"
    for k, v in fields.items():
        setattr(req.request, k, v)
    return req


def _wait(future: Any, timeout: float) -> Any:
    deadline = time.monotonic() + timeout
    while not future.done() and time.monotonic() < deadline:
        time.sleep(0.02)
    assert future.done(), "no answer in time"
    return future.result()


@dataclass
class PlannedTurn:
    status: int
    result: Any  # PlanAction.Result
    feedback: list  # (solve, StageStats) per stage
    library: Path
    steady_file: Path
    trajectory: Any  # read back from the recording; None when the goal failed


def plan_turn_through_node(steady: Any, library: Path) -> PlannedTurn:
    """The session fixture's work: the steady gait recorded as the node would record its answer
    to a steady-state request (that request's id and problem key; the turn's prerequisite has
    other extras, so it is found by problem key), then a turn asked through the action."""
    asked = request("steady-state")
    steady_file = Library(library).record(steady, trajectory_id(asked.to_dict()),
                                          problem_key=request_key(asked))
    graph = Graph(library, **NODE_PARAMS)
    try:
        client = ActionClient(graph.client_node, PlanAction, "/planner/plan_trajectory")
        assert client.wait_for_server(timeout_sec=10.0)
        goal = PlanAction.Goal()
        goal.request = biped_request("turn", turn_angle=TURN_DEG).request
        feedback: list = []  # the solves' stages; the queue's own "queued" feedback aside
        handle = _wait(client.send_goal_async(goal, feedback_callback=lambda f: (
            feedback if f.feedback.solve != "queued" else []).append(
            (f.feedback.solve, f.feedback.stage))), 10.0)
        result = _wait(handle.get_result_async(), 3600.0)
    finally:
        graph.close()
    ok = result.result.success
    return PlannedTurn(result.status, result.result, feedback, library, steady_file,
                       read_trajectory(result.result.mcap_path) if ok else None)


def test_turn_without_an_apex_takes_the_gait_from_the_library(planned_turn, steady):
    turn = planned_turn
    assert turn.status == GoalStatus.STATUS_SUCCEEDED, turn.result.message
    assert turn.result.stats.verified and turn.trajectory.success
    assert f"apex from library file {turn.steady_file}" in turn.result.message
    # "queued" is the wait for the planner's queue (docs/ros.md); no gait solve
    assert turn.feedback and {solve for solve, _ in turn.feedback if solve != "queued"} \
        == {"turn"}
    apex = turn.trajectory.request["extras"]["apex"]
    assert apex["q"] == [float(v) for v in steady.q[0]]
    assert apex["dq"] == [float(v) for v in steady.dq[0]]
    assert apex["source"] == f"library:{turn.steady_file.name}"
    # Asked again (a fresh node, the same library): the same apex source, so the same id, and
    # the turn is served from the library.
    graph = Graph(turn.library, **NODE_PARAMS)
    try:
        again = graph.call(graph.plan, biped_request("turn", turn_angle=TURN_DEG), timeout=60.0)
    finally:
        graph.close()
    assert again.success, again.message
    assert "served from the library" in again.message and "apex from library file" in again.message
    assert again.trajectory_id == turn.result.trajectory_id


def test_gait_solve_is_streamed_labelled_and_cancellable(tmp_path):
    library = tmp_path / "library"
    graph = Graph(library, solver_overrides_yaml="{ladder: {max_iter_first: 2}}",
                  max_seed_attempts=100)
    try:
        # Bad fields are named before anything is solved.
        for fields, name in (({"turn_angle": 170.0}, "turn_angle"),
                             ({"target_speed": 50.0}, "target_speed"),
                             ({"extra_yaml": "{apex_from: /no/such.mcap}"}, "extras.apex_from")):
            response = graph.call(graph.plan, biped_request("turn", **fields), timeout=20.0)
            assert not response.success and name in response.message, response.message
        client = ActionClient(graph.client_node, PlanAction, "/planner/plan_trajectory")
        assert client.wait_for_server(timeout_sec=10.0)
        goal = PlanAction.Goal()
        goal.request = biped_request("deceleration", nodes=8, seeds=list(range(100))).request
        feedback: list = []  # the solves' stages; the queue's own "queued" feedback aside
        handle = _wait(client.send_goal_async(goal, feedback_callback=lambda f: (
            feedback if f.feedback.solve != "queued" else []).append(
            (f.feedback.solve, f.feedback.stage))), 10.0)
        assert handle.accepted
        assert wait_for(feedback, 1, timeout=240.0), "no stage of the gait finished"
        assert feedback[0][0] == "prerequisite steady-state" and feedback[0][1].stage == 0
        # the node is busy with the gait: a second request waits its turn (never interleaved)
        # and, its time limit passed while waiting, says so
        late = graph.call(graph.plan, biped_request("turn", turn_angle=TURN_DEG, time_limit=1.0),
                          timeout=20.0)
        assert late.message.startswith("time_limit: 1 s passed"), late.message
        asked = time.monotonic()
        _wait(handle.cancel_goal_async(), 10.0)
        result = _wait(handle.get_result_async(), 60.0)
        assert result.status == GoalStatus.STATUS_CANCELED, result.result.message
        assert result.result.message == "canceled" and time.monotonic() - asked < 10.0
        assert {solve for solve, _ in feedback} == {"prerequisite steady-state"}
        assert not list(library.glob("*.mcap"))  # nothing half-solved is recorded
        # and the node serves again
        after = graph.call(graph.plan, biped_request("turn", turn_angle=170.0), timeout=20.0)
        assert "turn_angle" in after.message, after.message
    finally:
        graph.close()
