"""Run task-planner episodes through the live ROS graph and record them in a rosbag2 bag.

`GraphRun` is what the evaluation, `make run` and the bag tests share: it starts `sim_node`
(sync clock: deterministic for a seed) and `motion_server` as separate processes on one ROS
domain, records DEFAULT_TOPICS with a BagRecorder from an rclpy node of its own (a private
Context, spun in a thread), and runs one `task_planner` process per (strategy, human model)
with ``episodes:=N`` until it exits. Metrics are then recomputed from the bag alone
(`bag_episodes`). The StepRecords the recorder's node received live are kept too
(`live_records`), so a test can compare both.

Ground truth is the default source (task_planner ``source:=sim``, motion_server's arm input
remapped to ``/sim/human_arms``); ``perception=True`` adds perception_node and uses its output.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from pathlib import Path

from hrc_bag import DEFAULT_TOPICS, BagRecorder, read_messages
from hrc_graph import Graph, SpinningNode
from hrc_metrics import EpisodeMetrics, episode_metrics

STEPS_TOPIC = "/task_planner/steps"
# Planner settings that make graph runs repeatable for a seed (an iteration budget, latency
# charged as a fixed sim time instead of the measured wall time).
DETERMINISTIC_MOTION = {"planning_iterations": 3000, "latency_charge": "fixed"}
# Over ROS also: a sync tick waits long enough for the arms of its own instant that a loaded
# machine does not change the run (waiting only holds the robot; the sim waits for the tick).
DETERMINISTIC_MOTION_SERVER = {**DETERMINISTIC_MOTION, "arms_wait": 5.0}
FAST_SIM = {"clock_mode": "sync", "camera_rate": 0.0, "markers_rate": 0.0}


def package_config(package: str, name: str) -> list[str]:
    """The installed share/<package>/config/<name>, as a one-element list (empty if absent)."""
    from ament_index_python.packages import get_package_share_directory

    path = Path(get_package_share_directory(package)) / "config" / name
    return [str(path)] if path.exists() else []


class GraphRun:
    """Task-planner runs through the live graph, all recorded into one bag; a context manager.

    Each `run_planner` call brings up a fresh graph: the task_planner first (it waits for the
    sim and the motion server), then, once the recorder has matched the planner's StepRecord
    publisher (a volatile publisher does not replay what a late subscriber missed), sim_node,
    motion_server (and perception_node); everything is stopped when the planner exits.

    Args:
        out_dir: gets ``bag/`` (the rosbag2 folder) and ``logs/`` (one log per process).
        domain_id: ROS_DOMAIN_ID of every process and of the recorder (None: the environment's).
        sim_params, motion_params: ``-p`` overrides on top of each package's config YAML.
        sim_remaps, sim_name, sim_namespace: how the sim is started (the swap test starts it
            as a third-party driver); the rest of the graph only sees standard topic names.
        motion_remaps, planner_remaps: extra remaps of motion_server and task_planner (e.g.
            the standard topics onto a driver's names).
        perception: run perception_node and feed the planner/motion server from it.
        topics: recorded topics (default hrc_bag.DEFAULT_TOPICS).
    """

    def __init__(self, out_dir: str | Path, domain_id: int | None = None,
                 sim_params: dict | None = None, motion_params: dict | None = None,
                 sim_remaps: dict[str, str] | None = None, sim_name: str = "sim_node",
                 sim_namespace: str | None = None, motion_remaps: dict[str, str] | None = None,
                 planner_remaps: dict[str, str] | None = None, perception: bool = False,
                 topics: dict[str, str] | None = None) -> None:
        self.out_dir = Path(out_dir)
        self.bag_path = self.out_dir / "bag"
        self.perception = perception
        ground_truth = {} if perception else {"/perception/human_arms": "/sim/human_arms",
                                              "/perception/tasks": "/sim/tasks"}
        self.motion_remaps = {**ground_truth, **(motion_remaps or {})}
        self.planner_remaps = dict(planner_remaps or {})
        self.sim = {"name": sim_name, "namespace": sim_namespace, "remaps": sim_remaps,
                    "params": {**FAST_SIM, **(sim_params or {})}}
        self.motion_params = {**DETERMINISTIC_MOTION_SERVER, **(motion_params or {})}
        self.graph = Graph(self.out_dir / "logs", domain_id=domain_id)
        self._listener = SpinningNode("hrc_evaluation_recorder", domain_id)
        self.live_records: list = []
        self._lock = threading.Lock()
        self._on_record: Callable | None = None
        self._runs = 0
        try:
            self.recorder = BagRecorder(self._listener.node, self.bag_path, topics)
            from rclpy.qos import QoSProfile, ReliabilityPolicy

            from hrc_interfaces.msg import StepRecord

            self._listener.node.create_subscription(
                StepRecord, STEPS_TOPIC, self._record,
                QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
        except BaseException:
            self.close()
            raise

    def _record(self, message) -> None:
        with self._lock:
            self.live_records.append(message)
            hook = self._on_record
        if hook is not None:
            hook(message)

    def _start_graph(self, suffix: str) -> None:
        self.graph.start("hrc_sim", "sim_node", name=self.sim["name"],
                         namespace=self.sim["namespace"], remaps=self.sim["remaps"],
                         param_files=package_config("hrc_sim", "sim.yaml"),
                         params=self.sim["params"], label=f"sim_node{suffix}")
        self.graph.start("hrc_motion", "motion_server", remaps=self.motion_remaps,
                         param_files=package_config("hrc_motion", "motion.yaml"),
                         params=self.motion_params, label=f"motion_server{suffix}")
        if self.perception:
            self.graph.start("hrc_perception", "perception_node",
                             param_files=package_config("hrc_perception", "perception.yaml"),
                             label=f"perception_node{suffix}")

    def run_planner(self, strategy: str, human_model: str, episodes: int, seed: int,
                    params: dict | None = None, timeout: float = 3600.0,
                    on_record: Callable | None = None) -> int:
        """Run one task_planner process (and a fresh graph) to its end; its exit code.

        Raises RuntimeError with the log tail when another node of the graph died meanwhile
        or the planner did not finish within `timeout` wall seconds.
        """
        import time

        planner_params = {"strategy": strategy, "human_model": human_model,
                          "episodes": int(episodes), "seed": int(seed),
                          "source": "perception" if self.perception else "sim",
                          **(params or {})}
        self._runs += 1
        suffix = f"_{self._runs}_{strategy}_{human_model}"
        with self._lock:
            self._on_record = on_record
        planner = self.graph.start(
            "hrc_task_rl", "task_planner", label=f"task_planner{suffix}",
            param_files=package_config("hrc_task_rl", "task_planner.yaml"), params=planner_params,
            remaps=self.planner_remaps)
        try:
            deadline = time.monotonic() + 120.0
            node = self._listener.node
            while node.count_publishers(STEPS_TOPIC) < 1 and planner.is_running():
                if time.monotonic() > deadline:
                    raise RuntimeError("the recorder never discovered the task_planner")
                time.sleep(0.05)
            self._start_graph(suffix)
            exited = self.graph.wait_any_exit(timeout)
            if exited is None:
                raise RuntimeError(f"{planner.label} did not finish within {timeout:.0f} s:\n"
                                   + planner.log_text()[-3000:])
            if exited is not planner:
                raise RuntimeError(f"{exited.label} died (exit {exited.poll()}):\n"
                                   + exited.log_text()[-3000:])
            return planner.poll()
        finally:
            for proc in reversed(self.graph.processes):
                proc.stop()
            self.graph.processes.clear()
            with self._lock:
                self._on_record = None

    def wait_recorded(self, count: int, timeout: float = 10.0) -> bool:
        """Wait until the bag holds `count` step records (they come over DDS, asynchronously)."""
        import time

        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.recorder.counts.get(STEPS_TOPIC, 0) >= count:
                return True
            time.sleep(0.05)
        return False

    def close(self) -> None:
        """Stop every process, close the bag and the recorder's node."""
        self.graph.stop_all()
        recorder = getattr(self, "recorder", None)
        if recorder is not None:
            recorder.close()
        self._listener.close()

    def __enter__(self) -> GraphRun:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def bag_step_records(bag_path: str | Path) -> list:
    """The StepRecords of a bag, in recording order."""
    return [message for _, _, message in read_messages(bag_path, [STEPS_TOPIC])]


def bag_episodes(bag_path: str | Path) -> list[EpisodeMetrics]:
    """Episode metrics recomputed from a bag alone (its /task_planner/steps)."""
    return episode_metrics(bag_step_records(bag_path))


__all__ = ["DEFAULT_TOPICS", "DETERMINISTIC_MOTION", "DETERMINISTIC_MOTION_SERVER", "FAST_SIM",
           "GraphRun", "STEPS_TOPIC", "bag_episodes", "bag_step_records", "package_config"]
