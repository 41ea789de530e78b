"""Recording topics into a rosbag2 MCAP bag (``rosbags`` writes it; ``ros2 bag play`` and
Foxglove read it), and reading one back.

The recorder subscribes with ``raw=True``: the CDR bytes DDS delivered go to the bag as they
are, stamped with the recorder's clock (simulated time when ``use_sim_time``). Each topic's
QoS, as its publisher offers it (``interface.py``), goes into the bag's metadata
(``offered_qos_profiles``, rosbag2's format), so that ``ros2 bag play`` replays the latched
plan transient local and a late subscriber still gets it.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
)
from rclpy.serialization import deserialize_message
from rosbags.interfaces import (
    Connection,
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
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
            conn = self.writer.add_connection(name, type_name(msg_type), typestore=store,
                                              offered_qos_profiles=[bag_qos(qos)])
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


# rmw's "infinite" duration, as rosbag2 writes it for the default (unset) deadline, lifespan
# and liveliness lease
INFINITE = QosTime(9223372036, 854775807)
_HISTORY = {HistoryPolicy.KEEP_LAST: QosHistory.KEEP_LAST,
            HistoryPolicy.KEEP_ALL: QosHistory.KEEP_ALL,
            HistoryPolicy.SYSTEM_DEFAULT: QosHistory.SYSTEM_DEFAULT}
_RELIABILITY = {ReliabilityPolicy.RELIABLE: QosReliability.RELIABLE,
                ReliabilityPolicy.BEST_EFFORT: QosReliability.BEST_EFFORT,
                ReliabilityPolicy.SYSTEM_DEFAULT: QosReliability.SYSTEM_DEFAULT}
_DURABILITY = {DurabilityPolicy.TRANSIENT_LOCAL: QosDurability.TRANSIENT_LOCAL,
               DurabilityPolicy.VOLATILE: QosDurability.VOLATILE,
               DurabilityPolicy.SYSTEM_DEFAULT: QosDurability.SYSTEM_DEFAULT}
_LIVELINESS = {LivelinessPolicy.AUTOMATIC: QosLiveliness.AUTOMATIC,
               LivelinessPolicy.MANUAL_BY_TOPIC: QosLiveliness.MANUAL_BY_TOPIC,
               LivelinessPolicy.SYSTEM_DEFAULT: QosLiveliness.AUTOMATIC}  # as rmw resolves it


def _time(d: Duration) -> QosTime:
    ns = d.nanoseconds
    return INFINITE if ns == 0 else QosTime(*divmod(ns, 1_000_000_000))


def bag_qos(qos: QoSProfile) -> Qos:
    """An rclpy QoS profile as rosbags' ``Qos`` (the metadata's ``offered_qos_profiles``);
    an unset duration is written as rmw's infinite and the default liveliness as automatic,
    as rosbag2 records a publisher's."""
    return Qos(history=_HISTORY[qos.history], depth=qos.depth,
               reliability=_RELIABILITY[qos.reliability], durability=_DURABILITY[qos.durability],
               deadline=_time(qos.deadline), lifespan=_time(qos.lifespan),
               liveliness=_LIVELINESS[qos.liveliness],
               liveliness_lease_duration=_time(qos.liveliness_lease_duration),
               avoid_ros_namespace_conventions=bool(qos.avoid_ros_namespace_conventions))


def read_bag(path: Path, types: dict[str, type]) -> Iterator[tuple[str, int, Any]]:
    """(topic, log time [ns], message) of the topics in ``types`` (name -> message class)."""
    with Reader(path) as reader:
        conns = [c for c in reader.connections if c.topic in types]
        for conn, stamp, raw in reader.messages(connections=conns):
            yield conn.topic, stamp, deserialize_message(raw, types[conn.topic])


def bag_qos_profiles(path: Path) -> dict[str, list[Qos]]:
    """Topic -> the offered QoS profiles the bag's metadata records."""
    with Reader(path) as reader:
        return {c.topic: list(c.ext.offered_qos_profiles) for c in reader.connections}


def bag_counts(path: Path) -> dict[str, int]:
    """Messages per topic, from the bag's metadata."""
    with Reader(path) as reader:
        return {c.topic: c.msgcount for c in reader.connections}
