"""Queued goals with the real solver: three clients at once, a full queue, a canceled waiter.

The planner solves one request at a time. Here three clients (three nodes) send a goal each
within a second, to a planner with ``max_queue: 2``: all three are solved, one after another
in the order they came, and each client gets its own trajectory. A fourth goal while two wait
is refused with a reason, and a goal canceled while it waits leaves the line unsolved. Tiny
monopod hops (N = 12, final eps 1e-2) keep each solve to seconds.
"""

from __future__ import annotations

import time

import pytest

rclpy = pytest.importorskip("rclpy", reason="rclpy is installed by scripts/bootstrap.sh")
from action_msgs.msg import GoalStatus  # noqa: E402
from helpers import Graph, hop_request  # noqa: E402
from rclpy.action import ActionClient  # noqa: E402
from rclpy.node import Node  # noqa: E402
from traj_gen_msgs.action import PlanTrajectory as PlanAction  # noqa: E402

from traj_gen.io.mcap_io import read_trajectory  # noqa: E402

N, EPS = 12, 1e-2
MUS = (0.6, 0.8, 1.0)  # one problem per client, so three different trajectories
SOLVE = 1800.0  # s: at most per solve (seconds on an idle machine; not what is tested here)


def _wait(future, timeout: float):
    deadline = time.monotonic() + timeout
    while not future.done() and time.monotonic() < deadline:
        time.sleep(0.01)
    assert future.done(), "no answer in time"
    return future.result()


def _until(check, timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while not check() and time.monotonic() < deadline:
        time.sleep(0.02)
    assert check(), "timed out"


class Client:
    """One user of the planner: a node of its own with an action client."""

    def __init__(self, graph: Graph, name: str) -> None:
        self.node = Node(name, context=graph.context)
        graph.executor.add_node(self.node)
        self.action = ActionClient(self.node, PlanAction, "/planner/plan_trajectory")
        assert self.action.wait_for_server(timeout_sec=10.0)
        self.feedback: list = []  # (queue_position, solve, stage index)

    def send(self, mu: float, seeds: tuple[int, ...] = (0, 1, 2)):
        goal = PlanAction.Goal()
        goal.request = hop_request(nodes=N, final_eps=EPS, mu=mu, seeds=list(seeds),
                                   time_limit=SOLVE).request  # a goal's limit: its own solve
        handle = _wait(self.action.send_goal_async(goal, feedback_callback=lambda f: (
            self.feedback.append((f.feedback.queue_position, f.feedback.solve,
                                  f.feedback.stage.stage)))), 10.0)
        assert handle.accepted
        return handle

    def places(self) -> list[int]:
        return [place for place, solve, _ in self.feedback if solve == "queued"]


@pytest.fixture
def graph(tmp_path):
    g = Graph(tmp_path / "library", max_queue=2)
    yield g
    for node in list(g.executor.get_nodes()):
        if node not in (g.planner, g.client_node):  # the clients' nodes
            g.executor.remove_node(node)
            node.destroy_node()
    g.close()


def test_three_clients_are_solved_in_order_a_fourth_is_refused_a_waiter_canceled(graph):
    clients = [Client(graph, f"user_{i}") for i in range(3)]
    handles = []
    for n, (client, mu) in enumerate(zip(clients, MUS, strict=True), start=1):
        handles.append(client.send(mu))  # at once: all three within a second or so
        # only so that the order is known: the next is sent once this one is in the line
        _until(lambda n=n: len(graph.planner.queue) == n, 10.0)
    results = [h.get_result_async() for h in handles]
    finished: dict[int, float] = {}
    for i, result in enumerate(results):
        result.add_done_callback(lambda _f, i=i: finished.setdefault(i, time.monotonic()))
    _until(lambda: clients[2].places() == [2], 10.0)
    assert clients[1].places() == [1] and not results[0].done()

    # A fourth while two wait behind the running one: refused at once, with the reason.
    extra = Client(graph, "user_3")
    refused = _wait(extra.send(0.5).get_result_async(), 10.0)
    assert refused.status == GoalStatus.STATUS_ABORTED
    assert refused.result.message.startswith("queue full:"), refused.result.message
    assert "max_queue = 2" in refused.result.message

    # When the first is done, a new goal waits (place 2, behind the third); canceled, it
    # leaves the line without being solved.
    first = _wait(results[0], SOLVE)
    _until(lambda: 1 in clients[2].places()[1:], 10.0)
    waiter = extra.send(0.4)
    _until(lambda: extra.places() == [2], 10.0)
    _wait(waiter.cancel_goal_async(), 10.0)
    canceled = _wait(waiter.get_result_async(), 10.0)
    assert canceled.status == GoalStatus.STATUS_CANCELED
    assert canceled.result.message.startswith("canceled while waiting in the queue")
    assert not [s for _, solve, s in extra.feedback if solve != "queued"]  # no stage ran

    rest = [_wait(r, SOLVE) for r in results[1:]]
    done = [first, *rest]
    for result, mu in zip(done, MUS, strict=True):
        assert result.status == GoalStatus.STATUS_SUCCEEDED, result.result.message
        assert read_trajectory(result.result.mcap_path).request["mu"] == mu  # its own problem
    assert len({r.result.trajectory_id for r in done}) == 3
    # rclpy runs a future's done callbacks as executor tasks, after done() is already true:
    # under load the last one can still be pending here (seen on a fresh clone, 2026-12-18).
    _until(lambda: len(finished) == 3, 10.0)
    assert finished[0] < finished[1] < finished[2]
    # in order: each waited while the ones before it were solved (its places counted down)
    assert clients[0].places() in ([], [1])
    assert clients[1].places() == [1] and clients[2].places() == [2, 1]
    assert "waited" in done[2].result.message
    for client in clients:  # stage feedback only after the waiting, never interleaved
        solving = [i for i, (_, solve, _) in enumerate(client.feedback) if solve != "queued"]
        assert solving and solving[0] == len(client.places())
