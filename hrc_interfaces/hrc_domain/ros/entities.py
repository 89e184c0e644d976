"""Publishers and subscriptions for topics a node handles every control tick, and
subscriptions read only when asked (`PolledTopic`).

rclpy gives every publisher and subscription default QoS-event handlers (they log an
incompatible QoS or type), and each is one more waitable in the wait set that the executor
rebuilds on every spin: with a dozen of them an empty spin costs about twice as much
(``python bench/ros_spin_cost.py``). The per-tick topics of the graph all use the default
QoS (the task lists' transient-local publishers match any subscriber), so their handlers
would have nothing to report.
"""

from __future__ import annotations

import threading
import time

import rclpy
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.qos import QoSProfile
from rclpy.serialization import deserialize_message


def lean_publisher(node, msg_type, topic: str, qos, **kwargs):
    """``node.create_publisher`` without the default QoS-event handlers."""
    return node.create_publisher(
        msg_type, topic, qos,
        event_callbacks=PublisherEventCallbacks(use_default_callbacks=False), **kwargs)


def lean_subscription(node, msg_type, topic: str, callback, qos, **kwargs):
    """``node.create_subscription`` without the default QoS-event handlers."""
    return node.create_subscription(
        msg_type, topic, callback, qos,
        event_callbacks=SubscriptionEventCallbacks(use_default_callbacks=False), **kwargs)


class PolledTopic:
    """The newest message of a per-tick topic, read when its owner asks for it.

    A node that reads a topic only at its own moments (the env once per RL step, a hundred
    control ticks; the motion server a task list once per goal) would otherwise pay for every
    message a take, a deserialisation, a callback and a wait-set rebuild of its executor, for
    a value read once. The subscription (history ``depth``, default 1) belongs to a private node
    that no executor spins: DDS keeps the newest samples, and :meth:`take` / :meth:`take_all`
    take what arrived since the last call (``raw``: as serialized bytes). The topic is
    resolved (remapped) by ``node``, the owner.
    """

    def __init__(self, node, msg_type, topic: str, suffix: str, depth: int = 1,
                 raw: bool = False) -> None:
        self.topic = node.resolve_topic_name(topic)
        self._node = rclpy.create_node(
            f"{node.get_name()}_{suffix}", namespace=node.get_namespace(),
            context=node.context, use_global_arguments=False,
            start_parameter_services=False, enable_rosout=False)
        self._subscription = lean_subscription(self._node, msg_type, self.topic,
                                               lambda _: None, QoSProfile(depth=depth), raw=raw)
        self._msg_type, self._raw = msg_type, raw
        self._lock = threading.Lock()

    def take_newest(self, accept) -> bool:
        """Hand what arrived since the last call to ``accept`` newest first (deserialized when
        taken raw) until it returns True (the newest valid message: older ones are superseded,
        newer bad ones rejected by ``accept``); False when none was accepted."""
        for msg in reversed(self.take_all()):
            if accept(deserialize_message(msg, self._msg_type) if self._raw else msg):
                return True
        return False

    def take(self):
        """The newest message received since the last call, or None."""
        messages = self.take_all()
        return messages[-1] if messages else None

    def take_all(self) -> list:
        """Every message received since the last call (at most ``depth``), oldest first."""
        messages = []
        subscription = self._subscription
        with self._lock, subscription.handle:
            while (taken := subscription.handle.take_message(subscription.msg_type,
                                                             subscription.raw)) is not None:
                messages.append(taken[0])
        return messages

    def wait(self, timeout: float, poll_period: float = 0.002):
        """The first message arriving within ``timeout`` wall seconds, or None."""
        deadline = time.monotonic() + timeout
        while (msg := self.take()) is None and time.monotonic() < deadline:
            time.sleep(poll_period)
        return msg

    def destroy(self) -> None:
        self._node.destroy_node()
