"""The traj_gen_msgs interfaces import and work across a real ROS graph (two rclpy nodes)."""

import threading
import time

import pytest

rclpy = pytest.importorskip("rclpy", reason="rclpy is installed by scripts/bootstrap.sh")
from rclpy.action import ActionClient, ActionServer  # noqa: E402
from rclpy.executors import MultiThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from traj_gen_msgs.action import PlanTrajectory as PlanAction  # noqa: E402
from traj_gen_msgs.msg import ContactState, ContactStates, PlanRequest  # noqa: E402
from traj_gen_msgs.srv import PlanTrajectory, StitchTrajectories  # noqa: E402


@pytest.fixture
def graph():
    rclpy.init()
    executor = MultiThreadedExecutor(num_threads=4)
    nodes: list[Node] = []

    def add(name: str) -> Node:
        node = Node(name)
        nodes.append(node)
        executor.add_node(node)
        return node

    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    yield add
    executor.shutdown()
    for node in nodes:
        node.destroy_node()
    rclpy.shutdown()
    spinner.join(timeout=5)


def test_interfaces_have_the_documented_fields():
    req = PlanRequest()
    assert PlanRequest.TASK_MONOPOD_HOP == "monopod-hop"
    assert PlanRequest.FRICTION_PYRAMID == "pyramid"
    for field in ("robot", "task", "target_speed", "turn_angle", "friction", "mu", "nodes",
                  "seeds", "final_eps", "time_limit", "backend"):
        assert hasattr(req, field), field
    response = PlanTrajectory.Response()
    for field in ("success", "message", "trajectory_id", "mcap_path", "stats"):
        assert hasattr(response, field), field
    assert hasattr(response.stats, "stages") and hasattr(response.stats, "variables")
    assert hasattr(PlanAction.Feedback().stage, "constraint_violation")
    assert hasattr(StitchTrajectories.Request(), "segments")
    states = ContactStates(contacts=[ContactState(foot="left_foot", in_contact=True)])
    assert states.contacts[0].foot == "left_foot"


def test_service_round_trip_between_two_nodes(graph):
    server, client_node = graph("fake_planner"), graph("caller")

    def answer(request, response):
        response.success = request.request.task == PlanRequest.TASK_MONOPOD_HOP
        seeds = len(request.request.seeds)
        response.message = f"planned {request.request.robot} with {seeds} seeds"
        response.stats.iterations = 42
        return response

    server.create_service(PlanTrajectory, "plan", answer)
    client = client_node.create_client(PlanTrajectory, "plan")
    assert client.wait_for_service(timeout_sec=10.0)
    request = PlanTrajectory.Request()
    request.request.robot = "monopod"
    request.request.task = PlanRequest.TASK_MONOPOD_HOP
    request.request.seeds = [1, 2, 3]
    future = client.call_async(request)
    deadline = time.monotonic() + 10.0
    while not future.done() and time.monotonic() < deadline:
        time.sleep(0.01)
    result = future.result()
    assert result.success
    assert result.message == "planned monopod with 3 seeds"
    assert result.stats.iterations == 42


def test_action_round_trip_with_feedback(graph):
    server_node, client_node = graph("fake_action_planner"), graph("action_caller")
    stages = 3

    def execute(goal_handle):
        for index in range(stages):
            feedback = PlanAction.Feedback()
            feedback.stage.stage = index
            feedback.stage.eps = 1000.0 / 10**index
            goal_handle.publish_feedback(feedback)
            time.sleep(0.05)
        goal_handle.succeed()
        result = PlanAction.Result()
        result.success = True
        result.stats.stages_solved = stages
        return result

    ActionServer(server_node, PlanAction, "plan_trajectory", execute)
    client = ActionClient(client_node, PlanAction, "plan_trajectory")
    assert client.wait_for_server(timeout_sec=10.0)
    received: list[float] = []
    goal = PlanAction.Goal()
    goal.request.task = PlanRequest.TASK_MONOPOD_HOP
    send = client.send_goal_async(
        goal, feedback_callback=lambda f: received.append(f.feedback.stage.eps)
    )
    deadline = time.monotonic() + 10.0
    while not send.done() and time.monotonic() < deadline:
        time.sleep(0.01)
    handle = send.result()
    assert handle.accepted
    result_future = handle.get_result_async()
    while not result_future.done() and time.monotonic() < deadline:
        time.sleep(0.01)
    result = result_future.result().result
    assert result.success and result.stats.stages_solved == stages
    assert received == [1000.0, 100.0, 10.0]
