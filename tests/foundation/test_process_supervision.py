"""Graph supervision: process groups always torn down, dead FastDDS segments cleaned."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
from hrc_graph import (
    DISCOVERY_PROFILE,
    PROFILES_VARIABLE,
    Graph,
    clean_dead_fastdds_segments,
    dead_fastdds_segments,
    default_fastdds_profile,
    fastdds_segments,
)

pytestmark = pytest.mark.graph

PEER = Path(__file__).with_name("interface_peer.py")
ROOT = Path(__file__).resolve().parents[2]
LEASE_PROFILE = ROOT / "launch_scripts" / "fastdds_lease.xml"


def wait_for_log(proc, text, timeout=60.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if text in proc.log_text():
            return
        assert proc.is_running(), f"{proc.label} died: {proc.log_text()[-2000:]}"
        time.sleep(0.05)
    raise AssertionError(f"{proc.label} never logged {text!r}")


def test_sigkilled_node_leaves_segments_that_the_graph_removes(tmp_path, domain_id):
    before = fastdds_segments()
    graph = Graph(tmp_path, domain_id=domain_id)
    proc = graph.start_command("peer", [sys.executable, str(PEER)])
    wait_for_log(proc, "interface peer ready")
    assert not dead_fastdds_segments(fastdds_segments() - before), "live segments taken as dead"
    proc.kill()
    leaked = dead_fastdds_segments(fastdds_segments() - before)
    assert leaked, "a SIGKILLed participant should leave its segment behind"
    removed = clean_dead_fastdds_segments(before)
    assert leaked <= set(removed)
    assert not dead_fastdds_segments(fastdds_segments() - before)


def test_stop_all_stops_the_whole_process_group(tmp_path):
    graph = Graph(tmp_path)
    # A parent that starts a child in the same group and ignores SIGINT: stop() must escalate.
    script = ("import signal, subprocess, sys, time; signal.signal(signal.SIGINT, signal.SIG_IGN);"
              "child = subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(600)']);"
              "print(child.pid, flush=True); time.sleep(600)")
    proc = graph.start_command("stubborn", [sys.executable, "-c", script])
    deadline = time.monotonic() + 30
    while not proc.log_text().strip() and time.monotonic() < deadline:
        time.sleep(0.05)
    child_pid = int(proc.log_text().split()[0])
    codes = graph.stop_all(timeout=1.0)
    assert codes["stubborn"] is not None and codes["stubborn"] != 0
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline:
        try:
            os.kill(child_pid, 0)
        except ProcessLookupError:
            break
        time.sleep(0.05)
    else:
        pytest.fail("child of the stopped node is still alive")


def test_nodes_end_with_a_sigkilled_supervisor(tmp_path):
    # A supervisor killed with SIGKILL runs no cleanup: its node (in a session of its own, out of
    # reach of a group kill) must still end, not run on as an orphan graph.
    launch_scripts = Path(__file__).resolve().parents[2] / "launch_scripts"
    script = (f"import sys, time; sys.path.insert(0, {str(launch_scripts)!r});"
              "from hrc_graph import Graph;"
              f"proc = Graph({str(tmp_path)!r}).start_command("
              "'sleeper', [sys.executable, '-c', 'import time; time.sleep(600)']);"
              "print(proc.pid, flush=True); time.sleep(600)")
    supervisor = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE,
                                  text=True)
    node_pid = int(supervisor.stdout.readline())
    os.kill(node_pid, 0)  # running
    supervisor.kill()
    supervisor.wait()
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        try:
            os.kill(node_pid, 0)
        except ProcessLookupError:
            return
        if Path(f"/proc/{node_pid}/stat").read_text().rsplit(")", 1)[1].split()[0] == "Z":
            return  # ended, waiting for init to reap it
        time.sleep(0.05)
    os.kill(node_pid, 9)
    pytest.fail("the node outlived its SIGKILLed supervisor")


@pytest.mark.parametrize("profile", [DISCOVERY_PROFILE, LEASE_PROFILE])
def test_shipped_fastdds_profiles_load_without_parse_errors(tmp_path, profile):
    """FastDDS only logs a bad profile (and goes on with its defaults), so check its log."""
    broken = tmp_path / "broken.xml"
    broken.write_text(profile.read_text().replace("nanosec>", "nanosecs>").replace(
        "sec>", "secs>"))
    create = "import rclpy; rclpy.init(); rclpy.create_node('profile_check'); print('created')"
    for path, parse_errors in ((profile, False), (broken, True)):
        env = {**os.environ, PROFILES_VARIABLE: str(path)}
        run = subprocess.run([sys.executable, "-c", create], env=env, capture_output=True,
                             text=True, timeout=60)
        assert run.returncode == 0 and "created" in run.stdout, run.stderr
        assert ("XMLPARSER" in run.stdout + run.stderr) is parse_errors, (path, run.stderr)


def test_graph_processes_get_a_fastdds_profile_unless_one_is_set(tmp_path, monkeypatch):
    env: dict[str, str] = {}
    default_fastdds_profile(env)
    assert env == {PROFILES_VARIABLE: str(DISCOVERY_PROFILE)}
    mine = {PROFILES_VARIABLE: "/my/profile.xml"}
    default_fastdds_profile(mine, LEASE_PROFILE)
    assert mine == {PROFILES_VARIABLE: "/my/profile.xml"}
    monkeypatch.delenv(PROFILES_VARIABLE, raising=False)  # conftest set it for this process
    assert Graph(tmp_path).env[PROFILES_VARIABLE] == str(DISCOVERY_PROFILE)
    assert Graph(tmp_path, fastdds_profile=LEASE_PROFILE).env[PROFILES_VARIABLE] == str(
        LEASE_PROFILE)
    monkeypatch.setenv(PROFILES_VARIABLE, "/my/profile.xml")
    assert Graph(tmp_path, fastdds_profile=LEASE_PROFILE).env[PROFILES_VARIABLE] == (
        "/my/profile.xml")
