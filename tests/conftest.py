"""Shared pytest fixtures: isolated ROS graphs of real node processes, and a test-side node.

`ros_graph` plays the role launch_testing plays on a full ROS install (not installable here):
it starts node executables from the install tree as separate process groups on a ROS domain of
their own, and always tears them down. `ros_peer` is an rclpy node living in the test process
on the same domain, spun in a background thread, with event-based waiting helpers.
"""

from __future__ import annotations

import itertools
import os
import threading
import time
from collections.abc import Callable

import pytest
from hrc_graph import Graph, fastdds_segments

# Each test graph gets its own ROS_DOMAIN_ID so concurrently running graphs never meet.
# Domains 100..199 for tests; the pid spreads parallel pytest sessions apart.
_domains = itertools.count((os.getpid() * 7) % 50)


def next_domain_id() -> int:
    return 100 + next(_domains) % 100


@pytest.fixture
def domain_id() -> int:
    return next_domain_id()


@pytest.fixture
def ros_graph(tmp_path, domain_id, request):
    """A Graph on a fresh domain; prints the node logs of a failed test."""
    graph = Graph(tmp_path / "logs", domain_id=domain_id)
    try:
        yield graph
    finally:
        codes = graph.stop_all()
        failed = getattr(request.node, "rep_call", None)
        if failed is not None and failed.failed:
            for proc in graph.processes:
                print(f"----- {proc.label} (exit {codes.get(proc.label)}) -----")
                print(proc.log_text()[-4000:])


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    report = outcome.get_result()
    setattr(item, "rep_" + report.when, report)


class RosPeer:
    """An rclpy node in the test process, spun in a background thread."""

    def __init__(self, domain_id: int, name: str = "test_peer") -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while not self._stop.is_set() and self.context.ok():
            self.executor.spin_once(timeout_sec=0.05)

    def wait_for(self, predicate: Callable[[], bool], timeout: float, what: str = "") -> None:
        """Block until predicate() is true; fail the test with `what` after timeout seconds."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate():
                return
            time.sleep(0.01)
        raise AssertionError(f"timed out after {timeout:.0f} s waiting for {what or predicate}")

    def collect(self, msg_type, topic: str, qos=10) -> list:
        """Subscribe and return the (growing) list of received messages."""
        received: list = []
        self.node.create_subscription(msg_type, topic, received.append, qos)
        return received

    def call(self, client, request, timeout: float = 15.0):
        """Call a service (waiting for it first) and return the response."""
        if not client.wait_for_service(timeout_sec=timeout):
            raise AssertionError(f"service {client.srv_name} not available after {timeout} s")
        future = client.call_async(request)
        self.wait_for(future.done, timeout, f"response of {client.srv_name}")
        return future.result()

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5)
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()


@pytest.fixture
def ros_peer(domain_id):
    peer = RosPeer(domain_id)
    try:
        yield peer
    finally:
        peer.close()


@pytest.fixture
def shm_guard():
    """Asserts that a test leaves no FastDDS shared-memory segment behind."""
    before = fastdds_segments()
    yield
    deadline = time.monotonic() + 5.0
    while time.monotonic() < deadline and fastdds_segments() - before:
        time.sleep(0.1)
    leftover = fastdds_segments() - before
    assert not leftover, f"FastDDS shared memory left behind: {sorted(leftover)}"
