"""rosbag2 recording and reading for the hrc graph (rosbag2 itself is not installable here).

Bags are real rosbag2 folders (metadata.yaml v9, MCAP storage) written with the `rosbags`
library: messages are recorded as the serialized CDR bytes DDS delivered (rclpy raw
subscriptions), each topic's connection carries the QoS profiles its publishers offer, and the
message definitions are embedded, so `ros2 bag info/play` on a full ROS install reads them.

Record:  python launch_scripts/hrc_bag.py record OUT_DIR [--duration S] [--topics T ...]
Info:    python launch_scripts/hrc_bag.py info BAG_DIR
"""

from __future__ import annotations

import argparse
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

# topic -> message type recorded by default (`record` mode of the evaluation).
DEFAULT_TOPICS: dict[str, str] = {
    "/joint_states": "sensor_msgs/msg/JointState",
    "/arm_controller/joint_trajectory": "trajectory_msgs/msg/JointTrajectory",
    "/perception/human_arms": "hrc_interfaces/msg/HumanArms",
    "/sim/human_arms": "hrc_interfaces/msg/HumanArms",
    "/perception/tasks": "hrc_interfaces/msg/TaskObjectArray",
    "/sim/tasks": "hrc_interfaces/msg/TaskObjectArray",
    "/sim/safety": "hrc_interfaces/msg/SimSafety",
    "/task_planner/steps": "hrc_interfaces/msg/StepRecord",
}


def message_class(msgtype: str):
    """The rclpy message class of "pkg/msg/Type" (rosidl_runtime_py is not installable here)."""
    import importlib

    package, kind, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{package}.{kind}"), name)


def hrc_typestore():
    """A rosbags Typestore with ROS 2 Jazzy's types plus hrc_interfaces' messages."""
    from ament_index_python.packages import get_package_share_directory
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    msg_dir = Path(get_package_share_directory("hrc_interfaces")) / "msg"
    types = {}
    for path in sorted(msg_dir.glob("*.msg")):
        types.update(get_types_from_msg(path.read_text(), f"hrc_interfaces/msg/{path.stem}"))
    store.register(types)
    return store


def rosbags_qos(profile):
    """Convert an rclpy QoSProfile into the rosbags metadata Qos record."""
    from rosbags.rosbag2.metadata import (
        Qos,
        QosDurability,
        QosHistory,
        QosLiveliness,
        QosReliability,
        QosTime,
    )

    def qtime(duration) -> QosTime:
        ns = duration.nanoseconds
        return QosTime(sec=ns // 10**9, nsec=ns % 10**9)

    return Qos(
        history=QosHistory(int(profile.history)), depth=int(profile.depth),
        reliability=QosReliability(int(profile.reliability)),
        durability=QosDurability(int(profile.durability)),
        deadline=qtime(profile.deadline), lifespan=qtime(profile.lifespan),
        liveliness=QosLiveliness(int(profile.liveliness)),
        liveliness_lease_duration=qtime(profile.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions))


class BagRecorder:
    """Records topics of a live graph into an MCAP rosbag2 folder.

    Args:
        node: an rclpy Node the caller spins; the recorder only adds raw subscriptions.
        path: bag folder to create (must not exist).
        topics: topic -> message type string ("pkg/msg/Type").
    """

    def __init__(self, node, path: str | Path, topics: dict[str, str] | None = None) -> None:
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from rosbags.rosbag2 import StoragePlugin, Writer

        self.node = node
        self.path = Path(path)
        self.topics = dict(topics or DEFAULT_TOPICS)
        self.typestore = hrc_typestore()
        self.writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        self.writer.open()
        self.counts = dict.fromkeys(self.topics, 0)
        self._connections = {}
        self._lock = threading.Lock()
        self._closed = False
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        for topic, msgtype in self.topics.items():
            node.create_subscription(message_class(msgtype), topic,
                                     lambda raw, t=topic: self._on_message(t, raw), qos, raw=True)

    def _connection(self, topic: str):
        if topic not in self._connections:
            offered = [rosbags_qos(info.qos_profile)
                       for info in self.node.get_publishers_info_by_topic(topic)]
            self._connections[topic] = self.writer.add_connection(
                topic, self.topics[topic], typestore=self.typestore,
                offered_qos_profiles=offered)
        return self._connections[topic]

    def _on_message(self, topic: str, raw: bytes) -> None:
        with self._lock:
            if self._closed:
                return
            self.writer.write(self._connection(topic), time.time_ns(), raw)
            self.counts[topic] += 1

    def close(self) -> None:
        with self._lock:
            if not self._closed:
                self._closed = True
                self.writer.close()


def read_messages(path: str | Path, topics: list[str] | None = None) -> Iterator[tuple]:
    """Yield (topic, timestamp_ns, message) from a bag, messages deserialized by rosbags."""
    from rosbags.rosbag2 import Reader

    store = hrc_typestore()
    with Reader(Path(path)) as reader:
        connections = [c for c in reader.connections if topics is None or c.topic in topics]
        for connection, timestamp, raw in reader.messages(connections=connections):
            yield connection.topic, timestamp, store.deserialize_cdr(raw, connection.msgtype)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    record = sub.add_parser("record")
    record.add_argument("out", type=Path)
    record.add_argument("--duration", type=float, default=0.0, help="0 = until Ctrl-C")
    record.add_argument("--topics", nargs="*", default=None,
                        help="topics of DEFAULT_TOPICS to record (default: all)")
    info = sub.add_parser("info")
    info.add_argument("bag", type=Path)
    options = parser.parse_args(argv)

    if options.command == "info":
        from rosbags.rosbag2 import Reader

        with Reader(options.bag) as reader:
            print(f"bag {options.bag}: {reader.message_count} messages, "
                  f"{reader.duration / 1e9:.2f} s")
            for connection in reader.connections:
                print(f"  {connection.topic:36s} {connection.msgtype:40s} "
                      f"{connection.msgcount} msgs")
        return 0

    import rclpy
    from rclpy.executors import ExternalShutdownException

    topics = DEFAULT_TOPICS if not options.topics else {
        t: DEFAULT_TOPICS[t] for t in options.topics}
    rclpy.init()
    node = rclpy.create_node("hrc_bag_recorder")
    recorder = BagRecorder(node, options.out, topics)
    deadline = time.monotonic() + options.duration if options.duration else None
    try:
        while rclpy.ok() and (deadline is None or time.monotonic() < deadline):
            rclpy.spin_once(node, timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        recorder.close()
        node.destroy_node()
        rclpy.try_shutdown()
    print(f"recorded {sum(recorder.counts.values())} messages to {options.out}: {recorder.counts}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
