"""stitcher_node queues its requests as the planner does: three clients at once, a full queue.

Three clients (three nodes) ask for a stitch each while the first one is held, to a stitcher
with ``max_queue: 2``: all three are stitched, one after another in the order they came, and
each gets its own trajectory. A fourth while two wait is refused with a reason naming the
limit. A stitch takes milliseconds, so the first is held at a gate (the node's stitch function,
wrapped) until the line is full; nothing else is stubbed: real nodes, real MCAP segments.
"""

from __future__ import annotations

import threading
import time

import pytest

rclpy = pytest.importorskip("rclpy", reason="rclpy is installed by scripts/bootstrap.sh")
from helpers import StitcherGraph, segments  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from traj_gen_msgs.srv import StitchTrajectories  # noqa: E402

from traj_gen.io.mcap_io import read_trajectory  # noqa: E402
from traj_gen.ros import stitcher_node  # noqa: E402
from traj_gen.ros.stitcher_node import StitcherNode  # noqa: E402


def _until(check, timeout: float = 10.0) -> None:
    deadline = time.monotonic() + timeout
    while not check() and time.monotonic() < deadline:
        time.sleep(0.01)
    assert check(), "timed out"


class Gate:
    """The node's stitch(), held until ``open()``: the first stitch is running (in the queue's
    worker) for as long as the test needs."""

    def __init__(self, monkeypatch) -> None:
        self.entered = threading.Event()
        self._open = threading.Event()
        real = stitcher_node.stitch

        def held(*args, **kwargs):
            self.entered.set()
            assert self._open.wait(60.0), "the gate was never opened"
            return real(*args, **kwargs)

        monkeypatch.setattr(stitcher_node, "stitch", held)

    def open(self) -> None:
        self._open.set()


@pytest.fixture
def graph(tmp_path):
    # Two threads, as `stitcher_node` spins: waiting requests must not hold them.
    g = StitcherGraph(tmp_path / "lib", threads=2, max_queue=2)

    def client(name: str):
        service = g.client(name).create_client(StitchTrajectories, "/stitcher/stitch")
        assert service.wait_for_service(timeout_sec=10.0)
        return service

    yield g.stitcher, client
    g.close()


def _request(segs: list[str]) -> StitchTrajectories.Request:
    request = StitchTrajectories.Request()
    request.segments = segs
    return request


def test_three_concurrent_stitches_are_served_in_order_a_fourth_is_refused(graph, tmp_path,
                                                                          monkeypatch):
    stitcher, client = graph
    _, ids = segments(tmp_path)
    gate = Gate(monkeypatch)
    # One problem per client (1, 2 and 3 segments), so three different trajectories.
    asks = [ids[:1], ids[:2], ids]
    services = [client(f"user_{i}") for i in range(3)]
    futures = []
    finished: list[int] = []
    for n, (service, segs) in enumerate(zip(services, asks, strict=True), start=1):
        future = service.call_async(_request(segs))
        future.add_done_callback(lambda _f, i=n - 1: finished.append(i))
        futures.append(future)
        # only so that the order is known: the next is sent once this one is in the line
        _until(lambda n=n: len(stitcher.queue) == n)
        if n == 1:
            assert gate.entered.wait(10.0)  # the first is being stitched (and held)
    assert stitcher.queue.waiting() == 2 and not any(f.done() for f in futures)

    # A fourth while two wait behind the running one: refused at once, with the reason.
    extra = client("user_3")
    refused = extra.call_async(_request(ids))
    _until(refused.done)
    answer = refused.result()
    assert not answer.success
    assert answer.message.startswith("queue full:"), answer.message
    assert "max_queue = 2" in answer.message
    # A bad field is not queued: it is answered at once, even with the line full.
    bad = extra.call_async(_request([ids[0], "  "]))
    _until(bad.done)
    assert "invalid request: segments[1]" in bad.result().message
    assert not any(f.done() for f in futures)

    time.sleep(0.6)  # so that the two behind it wait long enough to be told how long
    gate.open()
    for future in futures:
        _until(future.done, 30.0)
    answers = [f.result() for f in futures]
    for answer, segs in zip(answers, asks, strict=True):
        assert answer.success, answer.message
        assert answer.message.startswith(f"stitched {len(segs)} segments")
        assert len(answer.join_gaps) == len(segs) - 1
        assert read_trajectory(answer.mcap_path).n_nodes == 8 * len(segs)  # its own stitch
    assert len({a.trajectory_id for a in answers}) == 3
    # rclpy runs a future's done callbacks as executor tasks, after done() is already true.
    _until(lambda: len(finished) == 3)
    assert finished == [0, 1, 2]  # first come, first served
    assert "waited" in answers[1].message and "waited" in answers[2].message
    assert len(stitcher.queue) == 0
    # and the node keeps serving
    again = extra.call_async(_request(ids[:2]))
    _until(again.done, 30.0)
    assert again.result().success and "waited" not in again.result().message


def test_waiting_stitches_are_answered_when_the_node_shuts_down(graph, tmp_path, monkeypatch):
    stitcher, client = graph
    _, ids = segments(tmp_path)
    gate = Gate(monkeypatch)
    service = client("user")
    running = service.call_async(_request(ids))
    assert gate.entered.wait(10.0)
    waiting = service.call_async(_request(ids[:2]))
    _until(lambda: stitcher.queue.waiting() == 1)
    threading.Timer(0.5, gate.open).start()  # the running one finishes while the node stops
    stitcher.shutdown()  # as on Ctrl-C (the fixture's shutdown after it changes nothing)
    _until(waiting.done)
    assert waiting.result().message == "canceled: the stitcher is shutting down"
    _until(running.done)
    assert running.result().success, running.result().message


def test_max_queue_must_not_be_negative(tmp_path):
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        with pytest.raises(ValueError, match="max_queue: must be >= 0"):
            StitcherNode(context=context, parameter_overrides=[
                Parameter("library_folder", value=str(tmp_path)),
                Parameter("max_queue", value=-1)])
    finally:
        rclpy.shutdown(context=context)
