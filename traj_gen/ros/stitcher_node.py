"""stitcher_node (node name ``stitcher``): concatenate recorded segments into one trajectory.

Service ~/stitch (traj_gen_msgs/srv/StitchTrajectories): each segment is a trajectory id from
the library or a path to an MCAP file; the segments are read back (traj_gen.io.mcap_io),
joined by traj_gen.stitch.stitch (which checks every join), and the result is published on
this node's topics (~/joint_trajectory, ... the same set as the planner's) and recorded to the
library. The node does not care which task produced a segment.
"""

from __future__ import annotations

import threading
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
from traj_gen.stitch import DEFAULT_JOIN_TOLERANCE, stitch
from traj_gen.trajectory import Trajectory

NODE_NAME = "stitcher"


class StitcherNode(Node):
    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        self.declare_parameter("library_folder", str(DEFAULT_FOLDER))
        self.declare_parameter("join_tolerance", DEFAULT_JOIN_TOLERANCE)
        self.declare_parameter("animate", True)
        self._busy = threading.Lock()
        self.publisher = SolutionPublisher(self)
        self.create_service(StitchTrajectories, "~/stitch", self._on_stitch,
                            callback_group=ReentrantCallbackGroup())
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

    def _on_stitch(self, request: Any, response: Any) -> Any:
        if not self._busy.acquire(blocking=False):
            response.success = False
            response.message = "busy: another stitch is in progress"
            return response
        try:
            return self._stitch(request, response)
        except InvalidRequest as exc:
            response.success = False
            response.message = f"invalid request: {exc}"
            return response
        except Exception as exc:
            self.get_logger().error(f"stitching failed unexpectedly: {exc!r}")
            response.success = False
            response.message = f"internal error: {type(exc).__name__}: {exc}"
            return response
        finally:
            self._busy.release()

    def _stitch(self, request: Any, response: Any) -> Any:
        if len(request.segments) < 1:
            raise InvalidRequest("segments", "at least one trajectory id or MCAP path")
        tolerance = float(request.join_tolerance) or float(
            self.get_parameter("join_tolerance").value)
        if tolerance < 0:
            raise InvalidRequest("join_tolerance", f"must be >= 0 (0 = default), got {tolerance}")
        resolved = [self.resolve(i, s) for i, s in enumerate(request.segments)]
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
        response.success = True
        response.message = (f"stitched {len(resolved)} segments: {traj.n_nodes} nodes, "
                            f"{traj.duration:.3f} s, largest join gap "
                            f"{max(gaps, default=0.0):.3g}")
        response.trajectory_id = tid
        response.mcap_path = str(path)
        response.duration = float(traj.duration)
        response.join_gaps = gaps
        self.get_logger().info(f"{response.message}; recorded at {path}")
        return response

    def shutdown(self) -> None:
        self.publisher.stop()


def main(args: list[str] | None = None) -> None:
    from traj_gen.ros.spin import run_node

    run_node(StitcherNode, threads=2, args=args)


if __name__ == "__main__":
    main()
