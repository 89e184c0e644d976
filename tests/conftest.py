"""Shared pytest fixtures: isolated ROS graphs of real node processes, and a test-side node.

`ros_graph` plays the role launch_testing plays on a full ROS install (not installable here):
it starts node executables from the install tree as separate process groups on a ROS domain of
their own, and always tears them down. `ros_peer` is an rclpy node living in the test process
on the same domain, spun in a background thread, with event-based waiting helpers.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import pytest
from hrc_graph import (
    Graph,
    SpinningNode,
    dead_fastdds_segments,
    default_fastdds_profile,
    fastdds_segments,
)

# Before this process's first participant (any test's rclpy context): late-joining node
# processes are then discovered within ~0.8 s, not up to 3 s (fastdds_discovery.xml).
default_fastdds_profile(os.environ)

# Each test graph gets a ROS_DOMAIN_ID of its own, claimed with an exclusive lock file so that
# concurrently running pytest sessions never share one (two graphs on one domain exchange
# messages). FastDDS uses UDP ports 7400 + 250 * domain and up; domains above 101 reach into
# Linux's ephemeral port range (32768+), where other sockets can take those ports and break
# discovery, so tests use 50..101 (not 42, the workspace default, nor 77, the benches').
TEST_DOMAINS = tuple(d for d in range(50, 102) if d not in (42, 77))
_LOCK_DIR = Path(tempfile.gettempdir()) / "hrc_ros_domains"
_UDP_TABLES = (Path("/proc/net/udp"), Path("/proc/net/udp6"))


def domain_in_use(domain: int) -> bool:
    """True while a UDP port of the domain's FastDDS range (7400 + 250 * domain, + 250) is bound:
    a graph no lock file knows of (another tool, an orphan) is running there."""
    base = 7400 + 250 * domain
    for table in _UDP_TABLES:
        if table.exists():
            for line in table.read_text().splitlines()[1:]:
                if base <= int(line.split()[1].rsplit(":", 1)[1], 16) < base + 250:
                    return True
    return False


@contextlib.contextmanager
def claimed_domain(timeout: float = 120.0):
    """Hold an exclusive claim on a free test domain for the duration of the block."""
    _LOCK_DIR.mkdir(exist_ok=True)
    start = os.getpid() % len(TEST_DOMAINS)
    deadline = time.monotonic() + timeout
    while True:
        for k in range(len(TEST_DOMAINS)):
            domain = TEST_DOMAINS[(start + k) % len(TEST_DOMAINS)]
            handle = open(_LOCK_DIR / f"{domain}.lock", "w")  # noqa: SIM115 - held below
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                handle.close()
                continue
            if domain_in_use(domain):
                fcntl.flock(handle, fcntl.LOCK_UN)
                handle.close()
                continue
            try:
                yield domain
            finally:
                fcntl.flock(handle, fcntl.LOCK_UN)
                handle.close()
            return
        if time.monotonic() > deadline:
            raise RuntimeError(f"no free ROS test domain among {TEST_DOMAINS} for {timeout} s")
        time.sleep(0.5)


@pytest.fixture
def domain_id():
    with claimed_domain() as domain:
        yield domain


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


class RosPeer(SpinningNode):
    """An rclpy node in the test process on the test's domain, spun in a background thread."""

    def __init__(self, domain_id: int, name: str = "test_peer") -> None:
        super().__init__(name, domain_id)

    def wait_for(self, predicate: Callable[[], bool], timeout: float, what: str = "") -> None:
        """Block until predicate() is true; fail the test with `what` after timeout seconds.

        `what` is formatted after the timeout, so an f-string there shows the state at failure
        only if it is passed as a callable returning the text.
        """
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate():
                return
            time.sleep(0.01)
        text = what() if callable(what) else what
        raise AssertionError(f"timed out after {timeout:.0f} s waiting for {text or predicate}")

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


@pytest.fixture
def ros_peer(domain_id):
    peer = RosPeer(domain_id)
    try:
        yield peer
    finally:
        peer.close()


@pytest.fixture
def shm_guard():
    """Asserts that a test leaves no dead FastDDS shared-memory segment behind.

    Segments of live processes (other pytest sessions, a developer's graph) are not ours to
    judge; a segment that appeared during the test and that no live process holds is a leak.
    """
    before = fastdds_segments()
    yield
    deadline = time.monotonic() + 5.0
    while time.monotonic() < deadline and dead_fastdds_segments(fastdds_segments() - before):
        time.sleep(0.1)
    leftover = dead_fastdds_segments(fastdds_segments() - before)
    assert not leftover, f"FastDDS shared memory left behind: {sorted(leftover)}"
