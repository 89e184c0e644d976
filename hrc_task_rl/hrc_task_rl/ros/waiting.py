"""Blocking waits of the ROS env's calling thread on events its node's callbacks set.

The env is spun by an executor in another thread; these helpers block the caller (never an
executor thread) with a timeout, and can give up early when the server being waited on has
left the ROS graph.
"""

from __future__ import annotations

import threading
import time

import rclpy
from hrc_domain.ros.entities import lean_subscription
from rclpy.qos import QoSProfile


class ServerLost(RuntimeError):
    """The action server left the ROS graph while a request to it was pending."""


def wait_future(future, timeout: float, what: str, server_alive=None,
                 check_period: float = 0.25):
    """Block this (non-executor) thread until ``future`` is done; its result.

    With ``server_alive`` (a callable), it is polled every ``check_period`` wall seconds and
    ServerLost is raised once it has been False on two polls in a row: a killed server never
    answers, and the graph forgets it after its DDS lease (FastDDS default 20 s).
    """
    done = threading.Event()
    future.add_done_callback(lambda _: done.set())
    deadline = time.monotonic() + timeout
    missing_polls = 0
    while not done.wait(max(0.0, min(check_period, deadline - time.monotonic()))):
        if time.monotonic() >= deadline:
            raise TimeoutError(f"no answer from {what} within {timeout:.1f} s")
        if server_alive is not None:
            missing_polls = 0 if server_alive() else missing_polls + 1
            if missing_polls >= 2:
                raise ServerLost(f"the server left the ROS graph while waiting for {what}")
    return future.result()


class Latest:
    """The latest message of a topic, with a counter to wait for a newer one."""

    def __init__(self) -> None:
        self.condition = threading.Condition()
        self.value = None
        self.count = 0

    def put(self, value) -> None:
        with self.condition:
            self.value, self.count = value, self.count + 1
            self.condition.notify_all()

    def wait_newer(self, count: int, timeout: float) -> bool:
        with self.condition:
            return self.condition.wait_for(lambda: self.count > count, timeout)


class PolledTopic:
    """The newest message of a per-tick topic, read when the env asks for it.

    The env decides once per RL step (a hundred control ticks), so waking its executor for
    every tick's message would cost it a take, a callback and a wait-set rebuild per tick for
    a value read once. The subscription (history depth 1) belongs to a private node that no
    executor spins: DDS keeps the newest sample, and :meth:`take` takes what arrived since the
    last call. The topic is resolved (remapped) by ``node``, the owner.
    """

    def __init__(self, node, msg_type, topic: str, suffix: str) -> None:
        self.topic = node.resolve_topic_name(topic)
        self._node = rclpy.create_node(
            f"{node.get_name()}_{suffix}", namespace=node.get_namespace(),
            context=node.context, use_global_arguments=False,
            start_parameter_services=False, enable_rosout=False)
        self._subscription = lean_subscription(self._node, msg_type, self.topic,
                                               lambda _: None, QoSProfile(depth=1))
        self._lock = threading.Lock()

    def take(self):
        """The newest message received since the last call, or None."""
        latest = None
        subscription = self._subscription
        with self._lock, subscription.handle:
            while (taken := subscription.handle.take_message(subscription.msg_type,
                                                             subscription.raw)) is not None:
                latest = taken[0]
        return latest

    def wait(self, timeout: float, poll_period: float = 0.002):
        """The first message arriving within ``timeout`` wall seconds, or None."""
        deadline = time.monotonic() + timeout
        while (msg := self.take()) is None and time.monotonic() < deadline:
            time.sleep(poll_period)
        return msg

    def destroy(self) -> None:
        self._node.destroy_node()
