"""rclpy's MultiThreadedExecutor without its busy loop on an idle machine (rclpy PR #1547).

The Jazzy executor yields every callback task that is "not executing and not done" on each
spin, and a task it handed to its thread pool is "not executing" until a pool thread starts
it. So while one waits for a thread, the spinning thread submits it again and again without
waiting on the wait set: measured here, motion_server spun 123 000 times and re-checked ~180
queued tasks per spin for six pick-and-drops, 242 CPU-seconds where 7 were needed, and the
spinning thread starved the workers of the GIL (12 ROS env steps took 245 s on an idle
machine and 14 s with two busy loops beside it, which take the CPU away from the spinner).
Fixed upstream after Jazzy; this subclass submits a task once and, while it still waits for a
pool thread, lets the workers run instead of re-submitting it.
"""

from __future__ import annotations

import time

from rclpy.executors import (
    ConditionReachedException,
    ExternalShutdownException,
    ShutdownException,
    TimeoutException,
)
from rclpy.executors import MultiThreadedExecutor as _RclpyMultiThreadedExecutor

# How long the spinning thread steps aside when the only ready work is a task that already
# waits for a pool thread (seconds): long enough to release the GIL to the workers.
_QUEUED_BACKOFF = 0.0005


class MultiThreadedExecutor(_RclpyMultiThreadedExecutor):
    """Drop-in for ``rclpy.executors.MultiThreadedExecutor`` (same arguments)."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._queued: set = set()  # tasks submitted to the pool that no thread started yet

    def _spin_once_impl(self, timeout_sec=None, wait_condition=lambda: False) -> None:
        try:
            handler, _, _ = self.wait_for_ready_callbacks(timeout_sec, None, wait_condition)
        except (ExternalShutdownException, ShutdownException, TimeoutException,
                ConditionReachedException):
            return
        if handler in self._queued:
            time.sleep(_QUEUED_BACKOFF)
            return
        self._queued.add(handler)

        def run(task=handler) -> None:
            self._queued.discard(task)
            task()

        self._executor.submit(run)
        self._futures.append(handler)
        for future in self._futures[:]:
            if future.done():
                self._futures.remove(future)
                future.result()  # raise any exceptions
