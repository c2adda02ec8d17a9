"""stitcher_node (node name ``stitcher``): concatenate recorded segments into one trajectory.

Service ~/stitch (traj_gen_msgs/srv/StitchTrajectories): each segment is a trajectory id from
the library or a path to an MCAP file; the segments are read back (traj_gen.io.mcap_io),
joined by traj_gen.stitch.stitch (which checks every join), and the result is published on
this node's topics (~/joint_trajectory, ... the same set as the planner's) and recorded to the
library. The node does not care which task produced a segment.

Requests are stitched one at a time, first come first served, in a queue of the planner's
kind (traj_gen.ros.solve_queue): a request with a bad field is answered at once; every other
one waits its turn in a FIFO queue of at most ``max_queue`` requests behind the running one
(a further one is refused, "queue full: ... (max_queue = N) ..."). The stitches run in the
queue's worker thread; the service callback is a coroutine that waits for its job without
holding an executor thread, as the planner's do.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node
from traj_gen_msgs.srv import StitchTrajectories

from traj_gen.errors import InvalidRequest
from traj_gen.io.library import DEFAULT_FOLDER, Library, is_id, trajectory_id
from traj_gen.io.mcap_io import McapReadError, read_trajectory_with_info, write_trajectory
from traj_gen.ros import convert
from traj_gen.ros.publishing import SolutionPublisher
from traj_gen.ros.solve_queue import TICK, Job, NextWakeup, QueueFull, SolveQueue
from traj_gen.stitch import DEFAULT_JOIN_TOLERANCE, stitch
from traj_gen.trajectory import Trajectory

NODE_NAME = "stitcher"


def _answer(success: bool, message: str) -> Any:
    response = StitchTrajectories.Response()
    response.success = success
    response.message = message
    return response


class StitcherNode(Node):
    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        self.declare_parameter("library_folder", str(DEFAULT_FOLDER))
        self.declare_parameter("join_tolerance", DEFAULT_JOIN_TOLERANCE)
        self.declare_parameter("animate", True)
        self.declare_parameter("max_queue", 4)  # requests that may wait behind the running one
        max_queue = int(self.get_parameter("max_queue").value)
        if max_queue < 0:
            raise InvalidRequest("max_queue", f"must be >= 0 (requests waiting behind the "
                                 f"running one), got {max_queue}")
        group = ReentrantCallbackGroup()
        self.publisher = SolutionPublisher(self)
        # Wakes the executor whenever the line changes, so a waiting callback sees it at once
        # (the tick timer: at the latest, should a wake-up come while the callback runs).
        self._wake = self.create_guard_condition(lambda: None, callback_group=group)
        self._tick = self.create_timer(TICK, lambda: None, callback_group=group)
        self.queue = SolveQueue(max_queue, on_change=self._wake_up, name="stitch-queue")
        self.create_service(StitchTrajectories, "~/stitch", self._on_stitch,
                            callback_group=group)
        self.get_logger().info("stitcher ready")

    @property
    def library(self) -> Library:
        return Library(self.get_parameter("library_folder").value)

    def resolve(self, index: int, segment: str) -> tuple[Trajectory, str]:
        """(trajectory, its id) of one segment given by id or MCAP path."""
        where = f"segments[{index}]"
        text = segment.strip()
        if not text:
            raise InvalidRequest(where, "empty: give a trajectory id or an MCAP file path")
        path = self.library.find(text) if is_id(text) else None
        if path is None:
            path = Path(text).expanduser()
            if is_id(text) and not path.exists():
                raise InvalidRequest(where, f"no trajectory {text} in the library "
                                     f"{self.library.folder}")
        try:
            traj, info = read_trajectory_with_info(path)
        except McapReadError as exc:
            raise InvalidRequest(where, str(exc)) from None
        return traj, str(info.get("trajectory_id") or path.stem)

    def _wake_up(self) -> None:
        try:
            self._wake.trigger()
        except Exception:  # the node is being destroyed: nobody is waiting any more
            pass

    async def _on_stitch(self, request: Any, response: Any) -> Any:
        """The service: a bad field is answered at once; otherwise wait for the turn, stitch."""
        try:
            tolerance = self._check(request)
        except InvalidRequest as exc:
            return _answer(False, f"invalid request: {exc}")
        segments = list(request.segments)
        job = Job(work=lambda: self.run(segments, tolerance), label=f"{len(segments)} segments")
        try:
            self.queue.submit(job)
        except (QueueFull, RuntimeError) as exc:
            self.get_logger().warning(f"stitch refused: {exc}")
            return _answer(False, str(exc))
        while not job.finished:
            await NextWakeup()
        answer = job.outcome
        if isinstance(answer, BaseException):  # run() answers its own errors: a last resort
            answer = _answer(False, f"internal error: {type(answer).__name__}: {answer}")
        if answer.success and job.waited >= 0.5:
            answer.message += f"; waited {job.waited:.1f} s in the queue"
        return answer

    def _check(self, request: Any) -> float:
        """The request's fields (InvalidRequest naming a bad one); its join tolerance."""
        if len(request.segments) < 1:
            raise InvalidRequest("segments", "at least one trajectory id or MCAP path")
        for index, segment in enumerate(request.segments):
            if not segment.strip():
                raise InvalidRequest(f"segments[{index}]",
                                     "empty: give a trajectory id or an MCAP file path")
        tolerance = float(request.join_tolerance) or float(
            self.get_parameter("join_tolerance").value)
        if tolerance < 0:
            raise InvalidRequest("join_tolerance", f"must be >= 0 (0 = default), got {tolerance}")
        return tolerance

    def run(self, segments: list[str], tolerance: float) -> Any:
        """Stitch now (the queue's worker calls this): a filled StitchTrajectories.Response."""
        try:
            return self._stitch(segments, tolerance)
        except InvalidRequest as exc:
            return _answer(False, f"invalid request: {exc}")
        except Exception as exc:
            self.get_logger().error(f"stitching failed unexpectedly: {exc!r}")
            return _answer(False, f"internal error: {type(exc).__name__}: {exc}")

    def _stitch(self, segments: list[str], tolerance: float) -> Any:
        resolved = [self.resolve(i, s) for i, s in enumerate(segments)]
        traj = stitch([t for t, _ in resolved], tolerance)
        tid = trajectory_id({"stitch": [i for _, i in resolved], "join_tolerance": tolerance})
        path = self.library.path_for("stitched", tid)
        stamp_ns = time.time_ns()
        ns = self.get_fully_qualified_name()
        records = convert.trajectory_messages(traj, stamp_ns, ns, tid)
        write_trajectory(path, traj, stamp_ns, ns, tid, records=records)
        self.library.add(tid, path, {"task": traj.task, "robot": traj.robot,
                                     "duration": traj.duration, "segments":
                                     [i for _, i in resolved]})
        self.publisher.publish(records, animate=bool(self.get_parameter("animate").value))
        gaps = [float(g) for g in traj.verification.get("join_gaps", [])]
        response = _answer(True, f"stitched {len(resolved)} segments: {traj.n_nodes} nodes, "
                                 f"{traj.duration:.3f} s, largest join gap "
                                 f"{max(gaps, default=0.0):.3g}")
        response.trajectory_id = tid
        response.mcap_path = str(path)
        response.duration = float(traj.duration)
        response.join_gaps = gaps
        self.get_logger().info(f"{response.message}; recorded at {path}")
        return response

    def shutdown(self) -> None:
        self.queue.stop(_answer(False, "canceled: the stitcher is shutting down"))
        self.publisher.stop()


def main(args: list[str] | None = None) -> None:
    from traj_gen.ros.spin import run_node

    run_node(StitcherNode, threads=2, args=args)


if __name__ == "__main__":
    main()
