"""``traj-gen replay FILE.mcap [--rate R]``: republish a recorded file's topics with their timing.

The stand-in for ``ros2 bag play`` where no ros2cli exists: every message is published as the
CDR bytes stored in the file (no re-encoding), on its recorded topic, with the QoS the live
node uses (transient local for the trajectory topics), at ``log_time / rate``. Topics whose
message package is not installed here are skipped with a warning.

Hook into the CLI (traj_gen/cli.py)::

    from traj_gen.ros.replay import add_replay_subparser
    add_replay_subparser(subparsers)     # sets func=run_replay on the subcommand
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any


def add_replay_subparser(subparsers: Any) -> argparse.ArgumentParser:
    parser = subparsers.add_parser(
        "replay", help="republish a recorded MCAP file's topics with their timing",
        description="Republish every topic of a traj_gen MCAP recording in real time "
                    "(the stand-in for `ros2 bag play`).")
    parser.add_argument("file", type=Path, help="the .mcap file")
    parser.add_argument("--rate", type=float, default=1.0, help="playback rate (default 1.0)")
    parser.add_argument("--loop", action="store_true", help="play again and again")
    parser.add_argument("--topics", nargs="*", default=None, help="only these topics")
    parser.add_argument("--wait", type=float, default=1.0,
                        help="seconds to wait for subscribers before playing (default 1)")
    parser.set_defaults(func=run_replay)
    return parser


def replay_file(node: Any, path: Path, rate: float = 1.0, topics: list[str] | None = None,
                should_stop: Any = None) -> int:
    """Publish the file's messages through ``node`` with their timing; returns the count."""
    from traj_gen.io.mcap_io import iter_raw
    from traj_gen.ros.publishing import TopicPublisher

    if not rate > 0:
        raise ValueError(f"--rate must be > 0, got {rate}")
    publisher = TopicPublisher(node)
    stop = should_stop or (lambda: False)
    messages = [m for m in iter_raw(path) if topics is None or m.topic in topics]
    if not messages:
        return 0
    for m in messages:  # create every publisher before the first message goes out
        publisher.publisher(m.topic, m.type_name)
    time.sleep(0.2)
    t0, start, count = messages[0].log_time, time.monotonic(), 0
    for m in messages:
        wait = (m.log_time - t0) / 1e9 / rate - (time.monotonic() - start)
        if wait > 0:
            time.sleep(wait)
        if stop():
            break
        if publisher.publish_raw(m.topic, m.type_name, m.data):
            count += 1
    return count


def run_replay(args: argparse.Namespace) -> int:
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.node import Node

    from traj_gen.io.mcap_io import McapReadError, read_metadata

    try:
        meta = read_metadata(args.file)
    except McapReadError as exc:
        print(f"replay: {exc}", file=sys.stderr)
        return 2
    if not args.rate > 0:
        print(f"replay: --rate must be > 0, got {args.rate}", file=sys.stderr)
        return 2
    rclpy.init()
    node = Node("traj_gen_replay")
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        time.sleep(max(0.0, float(args.wait)))
        while True:
            count = replay_file(node, args.file, args.rate, args.topics)
            print(f"replayed {count} messages of {args.file} "
                  f"({meta.get('task', '?')}, {float(meta.get('duration', 0)):.3f} s)")
            if not args.loop:
                break
        executor.spin_once(timeout_sec=0.5)  # let reliable transport flush
        return 0
    except (KeyboardInterrupt, ExternalShutdownException):
        return 130
    except McapReadError as exc:
        print(f"replay: {exc}", file=sys.stderr)
        return 2
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def main(argv: list[str] | None = None) -> int:
    """Standalone entry point (``python -m traj_gen.ros.replay FILE``)."""
    parser = argparse.ArgumentParser(prog="traj-gen")
    sub = parser.add_subparsers(dest="command", required=True)
    add_replay_subparser(sub)
    args = parser.parse_args(["replay", *(sys.argv[1:] if argv is None else argv)])
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
