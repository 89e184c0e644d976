"""Blocking waits of the ROS env's calling thread on events its node's callbacks set.

The env is spun by an executor in another thread; these helpers block the caller (never an
executor thread) with a timeout, and can give up early when the server being waited on has
left the ROS graph.
"""

from __future__ import annotations

import threading
import time

from hrc_domain.ros.entities import PolledTopic

__all__ = ["Latest", "PolledTopic", "ServerLost", "wait_future"]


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
