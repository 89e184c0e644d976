"""Shared pytest fixtures: isolated ROS graphs of real node processes, and a test-side node.

`ros_graph` plays the role launch_testing plays on a full ROS install (not installable here):
it starts node executables from the install tree as separate process groups on a ROS domain of
their own (hrc_graph.claimed_domain), and always tears them down. `ros_peer` is an
hrc_graph.RosPeer: an rclpy node living in the test process on the same domain, spun in a
background thread, with event-based waiting helpers. The benches use the same two helpers.
"""

from __future__ import annotations

import os
import time

import pytest
from hrc_graph import (
    Graph,
    RosPeer,
    claimed_domain,
    dead_fastdds_segments,
    default_fastdds_profile,
    fastdds_segments,
)

# Before this process's first participant (any test's rclpy context): late-joining node
# processes are then discovered within a fraction of a second (fastdds_discovery.xml).
default_fastdds_profile(os.environ)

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


def pytest_collection_modifyitems(config, items):
    """Under pytest-xdist (`make test` runs `-n 2 --dist loadgroup`) a module's tests stay on
    one worker, so its module fixtures are built once; the tests marked ``ray`` share one
    group, so two Ray clusters of the suite never compete for the two cores."""
    for item in items:
        if item.get_closest_marker("xdist_group") is None:
            group = "ray" if item.get_closest_marker("ray") else item.nodeid.split("::")[0]
            item.add_marker(pytest.mark.xdist_group(group))


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    report = outcome.get_result()
    setattr(item, "rep_" + report.when, report)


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
