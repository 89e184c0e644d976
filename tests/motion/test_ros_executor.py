"""hrc_motion.ros.executors.MultiThreadedExecutor: a task that waits for a pool thread is
submitted once (rclpy Jazzy's re-submits it on every spin, a busy loop that starved the motion
server's workers on an idle machine: docs/performance.md). Entity callbacks (timers,
subscriptions) run in the spinning thread; tasks (an action's execute callback, coroutines,
``create_task``) go to the pool."""

from __future__ import annotations

import threading
import time

import rclpy
from hrc_motion.ros.executors import MultiThreadedExecutor


def test_a_task_waiting_for_a_pool_thread_is_submitted_once():
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=201)
    node = rclpy.create_node("executor_test", context=context)
    executor = MultiThreadedExecutor(num_threads=1, context=context)
    submitted = []
    submit = executor._executor.submit

    def recording_submit(fn, *args, **kwargs):
        submitted.append(fn.__defaults__[0])  # the callback task the closure runs
        return submit(fn, *args, **kwargs)

    executor._executor.submit = recording_submit
    release = threading.Event()
    calls = []

    def blocking_callback():
        calls.append(time.monotonic())
        release.wait(1.0)  # holds the only pool thread

    executor.add_node(node)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    executor.create_task(blocking_callback)  # holds the only pool thread
    executor.create_task(blocking_callback)  # waits for it
    try:
        deadline = time.monotonic() + 10.0
        while len(submitted) < 2 and time.monotonic() < deadline:
            time.sleep(0.01)  # polling the test's own condition, not timing the executor
        assert len(submitted) >= 2, "the second task was never submitted"
        for _ in range(20):  # while the first holds the thread, the second only waits
            time.sleep(0.01)
        assert len(submitted) == len(set(map(id, submitted))), "a task was submitted twice"
    finally:
        release.set()
        executor.shutdown(timeout_sec=2.0)
        node.destroy_node()
        rclpy.try_shutdown(context=context)
        spinner.join(timeout=2.0)
    assert calls
