"""Recording topics into a rosbag2 MCAP bag (``rosbags`` writes it; ``ros2 bag play`` and
Foxglove read it), and reading one back.

The recorder subscribes with ``raw=True``: the CDR bytes DDS delivered go to the bag as they
are, stamped with the recorder's clock (simulated time when ``use_sim_time``).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.serialization import deserialize_message
from rosbags.interfaces import Connection
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from .interface import QUIET_SUBSCRIPTION, type_name


class BagRecorder(Node):
    """Writes every message of ``topics`` [(name, type, QoS)] to an MCAP bag at ``path``."""

    def __init__(self, path: Path, topics: Sequence[tuple[str, type, QoSProfile]],
                 node_name: str = 'bag_recorder', now_ns: Callable[[], int] | None = None,
                 **kwargs: Any) -> None:
        """``now_ns`` gives the log time of a message (default: the node's clock)."""
        super().__init__(node_name, **kwargs)
        self.now_ns = now_ns or (lambda: self.get_clock().now().nanoseconds)
        self.path = Path(path)
        self.writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        self.writer.open()
        store = get_typestore(Stores.ROS2_JAZZY)
        self.counts: dict[str, int] = {}
        for name, msg_type, qos in topics:
            conn = self.writer.add_connection(name, type_name(msg_type), typestore=store)
            self.counts[name] = 0
            self.create_subscription(msg_type, name, self._writer_for(name, conn), qos, raw=True,
                                     event_callbacks=QUIET_SUBSCRIPTION)

    def _writer_for(self, name: str, conn: Connection) -> Callable[[bytes], None]:
        def write(data: bytes) -> None:
            self.writer.write(conn, self.now_ns(), data)
            self.counts[name] += 1
        return write

    def close(self) -> None:
        self.writer.close()


def read_bag(path: Path, types: dict[str, type]) -> Iterator[tuple[str, int, Any]]:
    """(topic, log time [ns], message) of the topics in ``types`` (name -> message class)."""
    with Reader(path) as reader:
        conns = [c for c in reader.connections if c.topic in types]
        for conn, stamp, raw in reader.messages(connections=conns):
            yield conn.topic, stamp, deserialize_message(raw, types[conn.topic])


def bag_counts(path: Path) -> dict[str, int]:
    """Messages per topic, from the bag's metadata."""
    with Reader(path) as reader:
        return {c.topic: c.msgcount for c in reader.connections}
