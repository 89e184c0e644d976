"""hrc_bringup.py as a process: the graph comes up and works, SIGTERM leaves no process and no
dead shared memory behind, a node configured to restart is restarted up to its limit."""

from __future__ import annotations

import os
import queue
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import yaml
from hrc_bringup import load_graph, parse_overrides

ROOT = Path(__file__).resolve().parents[2]
BRINGUP = ROOT / "launch_scripts" / "hrc_bringup.py"
GRAPH = ROOT / "launch_scripts" / "graph.yaml"
LEASE_PROFILE = ROOT / "launch_scripts" / "fastdds_lease.xml"


def test_profiles_of_the_shipped_graph():
    sim = [e["name"] for e in load_graph(GRAPH, "sim")]
    real = [e["name"] for e in load_graph(GRAPH, "real")]
    assert sim == ["sim_node", "perception_node", "motion_server", "task_planner"]
    assert real == ["perception_node", "motion_server", "task_planner"]
    (planner,) = [e for e in load_graph(GRAPH, "real") if e["name"] == "task_planner"]
    assert planner["params"]["source"] == "perception"
    # The sim stamps camera images and skeletons with /clock time: perception must use it
    # (else every skeleton is 'hours old' and the motion server holds for stale arms).
    (sim_perception,) = [e for e in load_graph(GRAPH, "sim") if e["name"] == "perception_node"]
    assert sim_perception["params"]["use_sim_time"] is True
    (real_perception,) = [e for e in load_graph(GRAPH, "real") if e["name"] == "perception_node"]
    assert "use_sim_time" not in real_perception.get("params", {})


def test_graph_file_errors_are_clear(tmp_path):
    path = tmp_path / "g.yaml"
    path.write_text(yaml.safe_dump({"nodes": [{"name": "a", "package": "p", "executable": "e",
                                               "restrat": True}]}))
    with pytest.raises(ValueError, match="unknown keys.*restrat"):
        load_graph(path, "sim")
    path.write_text(yaml.safe_dump({"nodes": [{"name": "a", "package": "p"}]}))
    with pytest.raises(ValueError, match="lacks.*executable"):
        load_graph(path, "sim")
    assert parse_overrides(["task_planner:episodes=3", "task_planner:strategy=random"],
                           "param") == {"task_planner": {"episodes": 3, "strategy": "random"}}
    with pytest.raises(ValueError, match="NODE:KEY=VALUE"):
        parse_overrides(["episodes=3"], "param")


class Bringup:
    """hrc_bringup.py in its own session, its stdout read line by line in a thread."""

    def __init__(self, args: list[str], domain_id: int) -> None:
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id))
        env.pop("FASTRTPS_DEFAULT_PROFILES_FILE")  # conftest's; bring-up as a user starts it
        self.popen = subprocess.Popen([sys.executable, str(BRINGUP), *args], env=env,
                                      stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                      text=True, start_new_session=True)
        self.lines: queue.Queue[str] = queue.Queue()
        self.output: list[str] = []
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for line in self.popen.stdout:
            self.lines.put(line)

    def expect(self, pattern: str, timeout: float) -> re.Match:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            try:
                line = self.lines.get(timeout=0.2)
            except queue.Empty:
                continue
            self.output.append(line)
            match = re.search(pattern, line)
            if match:
                return match
        raise AssertionError(f"no line matching {pattern!r} in {timeout} s:\n"
                             + "".join(self.output[-40:]))

    def children(self) -> set[int]:
        """pids of the bring-up's direct children (the node processes)."""
        pids = set()
        for stat in Path("/proc").glob("[0-9]*/stat"):
            try:
                fields = stat.read_text().rsplit(")", 1)[1].split()
            except (OSError, IndexError):
                continue
            if int(fields[1]) == self.popen.pid:
                pids.add(int(stat.parent.name))
        return pids

    def kill(self) -> None:
        if self.popen.poll() is None:
            os.killpg(self.popen.pid, signal.SIGKILL)
            self.popen.wait()


def alive_in_groups(groups: set[int]) -> list[int]:
    """pids of live (non-zombie) processes whose process group is one of `groups`."""
    alive = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except (OSError, IndexError):
            continue
        if fields[0] != "Z" and int(fields[3]) in groups:
            alive.append(int(stat.parent.name))
    return alive


@pytest.mark.graph
@pytest.mark.slow
def test_sim_graph_comes_up_works_and_sigterm_leaves_nothing(shm_guard, domain_id, ros_peer,
                                                             tmp_path):
    from hrc_interfaces.msg import HumanArms, StepRecord, TaskObjectArray

    steps = ros_peer.collect(StepRecord, "/task_planner/steps")
    tasks = ros_peer.collect(TaskObjectArray, "/perception/tasks")
    arms = ros_peer.collect(HumanArms, "/perception/human_arms")
    bringup = Bringup(["--log-dir", str(tmp_path / "logs"),
                       "--param", "task_planner:strategy=random",
                       "--param", "task_planner:num_to_pick=1",
                       "--param", "task_planner:max_steps=3"], domain_id)
    try:
        bringup.expect(r"4 nodes up", 60)
        nodes = bringup.children()
        assert len(nodes) == 4, bringup.output
        # Every node runs with the bring-up's short DDS lease profile (a crash is noticed soon).
        for pid in nodes:
            environ = Path(f"/proc/{pid}/environ").read_bytes().split(b"\0")
            assert f"FASTRTPS_DEFAULT_PROFILES_FILE={LEASE_PROFILE}".encode() in environ
        # The whole chain works: camera + skeleton -> perception, and a step of the planner
        # through the motion server.
        ros_peer.wait_for(lambda: len(tasks) > 0, 90, "tasks from perception_node")
        # The motion server's obstacle input: without it every move holds (stale arms).
        ros_peer.wait_for(lambda: len(arms) > 0, 90, "human arms from perception_node")
        ros_peer.wait_for(lambda: len(steps) > 0, 120, "a StepRecord from the task planner")
        assert steps[0].strategy == "random"
        bringup.popen.send_signal(signal.SIGTERM)
        code = bringup.popen.wait(timeout=90)
        bringup.expect(r"SIGTERM: stopping the graph", 5)
        assert code == 0, "".join(bringup.output)
        assert alive_in_groups(nodes) == [], "orphan node processes"
        logs = "".join(path.read_text(errors="replace")
                       for path in (tmp_path / "logs").glob("*.log"))
        assert "XMLPARSER" not in logs and "Error parsing" not in logs, logs[-2000:]
    finally:
        bringup.kill()


@pytest.mark.graph
def test_node_with_restart_is_restarted_up_to_its_limit(shm_guard, domain_id, tmp_path):
    graph = tmp_path / "graph.yaml"
    graph.write_text(yaml.safe_dump({"nodes": [{
        "name": "sim_node", "package": "hrc_sim", "executable": "sim_node",
        "config": ["sim.yaml"], "params": {"camera_rate": 0.0, "markers_rate": 0.0},
        "restart": True, "max_restarts": 1}]}))
    bringup = Bringup(["--graph", str(graph), "--log-dir", str(tmp_path / "logs")], domain_id)
    try:
        first = int(bringup.expect(r"started sim_node \(pid (\d+)\)", 60).group(1))
        os.killpg(first, signal.SIGKILL)
        bringup.expect(r"sim_node exited with code -9; restarting \(1/1\)", 30)
        second = int(bringup.expect(r"restarted sim_node \(pid (\d+)\)", 30).group(1))
        assert second != first
        os.killpg(second, signal.SIGKILL)
        bringup.expect(r"sim_node exited with code -9 \(restart limit reached\)", 30)
        assert bringup.popen.wait(timeout=30) == 1
        assert alive_in_groups({first, second}) == []
    finally:
        bringup.kill()
