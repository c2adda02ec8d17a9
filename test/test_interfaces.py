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


def _constants(msg_class, prefix: str) -> set[str]:
    return {getattr(msg_class, n) for n in dir(msg_class) if n.startswith(prefix)}


def test_message_constants_are_the_core_registries():
    # A task or friction model added to the core without its constant (or the reverse) fails.
    from traj_gen.request import FRICTION_NAMES
    from traj_gen.tasks import TASKS

    assert _constants(PlanRequest, "TASK_") == set(TASKS)
    assert _constants(PlanRequest, "FRICTION_") == set(FRICTION_NAMES)


def test_a_request_message_reaches_the_core_request_field_by_field():
    from traj_gen.request import PlanRequest as CoreRequest
    from traj_gen.ros.convert import request_from_message

    msg = PlanRequest(robot="biped", task=PlanRequest.TASK_TURN, target_speed=2.0,
                      turn_angle=-45.0, friction=PlanRequest.FRICTION_PYRAMID, mu=1.0,
                      nodes=30, seeds=[3, 4], final_eps=1e-3, time_limit=60.0,
                      backend="casadi", extra_yaml="{final_velocity: heading}")
    core = CoreRequest.from_dict(request_from_message(msg))
    assert core == CoreRequest(robot="biped", task="turn", target_speed=2.0, turn_angle=-45.0,
                               friction="pyramid", mu=1.0, nodes=30, seeds=[3, 4],
                               final_eps=1e-3, time_limit=60.0, backend="casadi",
                               extras={"final_velocity": "heading"})
    states = ContactStates(contacts=[ContactState(foot="left_foot", in_contact=True)])
    assert states.contacts[0].foot == "left_foot" and states.contacts[0].in_contact
    assert StitchTrajectories.Request().segments == []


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
