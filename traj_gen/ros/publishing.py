"""Publishers for a solution's topics, shared by the planner, the stitcher and replay.

QoS: the trajectory topics (see traj_gen.io.messages.LATCHED) are reliable and
transient-local, so a subscriber that joins late still gets the last solution; the per-knot
ground reaction forces keep the last ``GRF_DEPTH`` knots (all knots of one solution share
``header.stamp``). The fixed frames on /tf_static are latched too (as tf2's static broadcaster
does: depth 1, transient local). TF, wrenches and markers describe one instant each: reliable,
volatile.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Sequence
from typing import Any

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from traj_gen.io import messages as layout
from traj_gen.io.messages import Record
from traj_gen.ros.convert import available, message_class, record_message

GRF_DEPTH = 1000

LATCHED_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL,
                         history=HistoryPolicy.KEEP_LAST)
GRF_QOS = QoSProfile(depth=GRF_DEPTH, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL, history=HistoryPolicy.KEEP_LAST)
STREAM_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE, history=HistoryPolicy.KEEP_LAST)


def qos_for(topic: str) -> QoSProfile:
    suffix = topic.rsplit("/", 1)[-1]
    if topic.endswith("/" + layout.GRF):
        return GRF_QOS
    if topic in layout.LATCHED or suffix in layout.LATCHED:  # global topics by their name
        return LATCHED_QOS
    return STREAM_QOS


def is_timed(topic: str) -> bool:
    """Topics that describe one instant (played with their timing when animating)."""
    return topic == layout.TF_TOPIC or "/wrench/" in topic or topic.endswith("/" + layout.MARKERS)


class TopicPublisher:
    """Creates publishers on demand (type and QoS from the topic) and publishes records."""

    def __init__(self, node: Node) -> None:
        self.node = node
        self._pubs: dict[str, Any] = {}
        self._missing: set[str] = set()
        self._lock = threading.Lock()

    def publisher(self, topic: str, type_name: str) -> Any | None:
        with self._lock:
            pub = self._pubs.get(topic)
            if pub is None:
                if not available(type_name):
                    if type_name not in self._missing:
                        self._missing.add(type_name)
                        self.node.get_logger().warning(
                            f"{type_name} is not installed: not publishing {topic} "
                            "(it is still recorded in the MCAP file)")
                    return None
                pub = self.node.create_publisher(message_class(type_name), topic,
                                                 qos_for(topic))
                self._pubs[topic] = pub
            return pub

    def publish(self, record: Record) -> bool:
        pub = self.publisher(record.topic, record.type_name)
        if pub is None:
            return False
        pub.publish(record_message(record))
        return True

    def publish_raw(self, topic: str, type_name: str, data: bytes) -> bool:
        pub = self.publisher(topic, type_name)
        if pub is None:
            return False
        pub.publish(data)  # rclpy publishes serialized bytes as they are
        return True

    def destroy(self) -> None:
        with self._lock:
            for pub in self._pubs.values():
                self.node.destroy_publisher(pub)
            self._pubs.clear()


class SolutionPublisher:
    """Publish a solution: the latched topics now, the timed ones now or played in real time."""

    def __init__(self, node: Node) -> None:
        self.topics = TopicPublisher(node)
        self._player: threading.Thread | None = None
        self._stop = threading.Event()

    def publish(self, records: Sequence[Record], animate: bool = False, rate: float = 1.0
                ) -> None:
        self.stop()
        timed = [r for r in records if is_timed(r.topic)]
        for record in records:
            if not is_timed(record.topic):
                self.topics.publish(record)
        if not animate:
            for record in timed:  # the markers and TF in one burst: the last instant wins
                self.topics.publish(record)
            return
        self._stop = threading.Event()
        self._player = threading.Thread(target=self._play, args=(timed, rate, self._stop),
                                        daemon=True)
        self._player.start()

    def _play(self, records: Sequence[Record], rate: float, stop: threading.Event) -> None:
        if not records:
            return
        t0, start = records[0].log_time, time.monotonic()
        for record in records:
            wait = (record.log_time - t0) / 1e9 / rate - (time.monotonic() - start)
            if wait > 0 and stop.wait(wait):
                return
            if stop.is_set():
                return
            try:
                self.topics.publish(record)
            except Exception:  # the node is shutting down under the player
                return

    def stop(self) -> None:
        self._stop.set()
        if self._player is not None:
            self._player.join(timeout=2.0)
            self._player = None
