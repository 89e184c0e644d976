"""rclpy's MultiThreadedExecutor without its per-message thread hand-off and without its busy
loop on an idle machine (rclpy PR #1547).

Two costs of the Jazzy executor, measured on the motion server:

- It hands every ready callback to its thread pool, so each message wakes a pool thread
  (and contends for the GIL with the spinning one) even when the callback only stores the
  message. Here a callback of a ready entity — a subscription, service, client, timer, guard
  condition or waitable (an action server's or client's requests and responses) — runs in the
  spinning thread; only tasks (entity None: an action's execute callback, future done
  callbacks, coroutines) go to the pool. Entity callbacks must therefore not block (the
  project's never do: they store, validate, answer or hand over).
- It yields every task that is "not executing and not done" on each spin, and a task handed
  to the pool is "not executing" until a pool thread starts it. So while one waits for a thread,
  the spinning thread submits it again and again without waiting on the wait set (its cost on
  the motion server: docs/performance.md). Fixed upstream after Jazzy; here a task
  is submitted once and, while it still waits for a pool thread, the spinning thread steps aside.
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
            handler, entity, _ = self.wait_for_ready_callbacks(timeout_sec, None,
                                                               wait_condition)
        except (ExternalShutdownException, ShutdownException, TimeoutException,
                ConditionReachedException):
            return
        if entity is not None:
            handler()
            if handler.done():
                handler.result()  # raise any exceptions
                return
            self._futures.append(handler)  # a coroutine that awaits: resumed like a task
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
