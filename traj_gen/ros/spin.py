"""Running a traj_gen node as a process: spin until Ctrl-C or shutdown, then clean up."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import rclpy
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor


def run_node(make_node: Callable[[], Any], threads: int, args: list[str] | None = None) -> None:
    """Create the node after rclpy.init, spin it on ``threads`` threads, shut down cleanly.

    The node's own ``shutdown()`` runs first so that a solve in progress is told to stop and
    publishers are released before the executor and the context go away.
    """
    rclpy.init(args=args)
    node = make_node()
    executor = MultiThreadedExecutor(num_threads=threads)
    executor.add_node(node)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.shutdown()
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
