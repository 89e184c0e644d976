"""Shared pieces of the fault and hold tests through the ROS graph (real node processes).

Each test starts motion_server and sim_node with `start_motion` / `start_sim` on the test's
`ros_graph`, drives tasks with an HrcRosEnv on the test peer's node (the env is what the
task planner runs) and observes the robot on the peer: `/joint_states` (what the robot did)
and `/arm_controller/joint_trajectory` (what it was told).
"""

from __future__ import annotations

import threading
from pathlib import Path

import numpy as np
from hrc_task_rl.ros.ros_env import HrcRosEnv
from sensor_msgs.msg import JointState
from std_msgs.msg import Header
from trajectory_msgs.msg import JointTrajectory

from hrc_interfaces.msg import HumanArms

HERE = Path(__file__).resolve().parent
SHORT_LEASE_PROFILE = HERE / "fastdds_short_lease.xml"
HANDS_CLEAR = [0.70, -0.34, 0.70, 0.34]  # static hands at the far corners of the table
TRAJECTORY_TOPIC = "/arm_controller/joint_trajectory"
MOTION_DEFAULTS = {"planner": "RRTConnect", "planning_iterations": 2000,
                   "latency_charge": "fixed"}
# A graph where nothing moves is still a graph whose robot gets commands: one per tick.
MOVING = 20  # commanded ticks after which a task is surely under way


def use_short_lease(graph) -> None:
    """Nodes started from now on announce a 2 s DDS lease (see fastdds_short_lease.xml)."""
    graph.env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(SHORT_LEASE_PROFILE)


def start_motion(graph, label: str = "motion_server", arms_topic: str = "/sim/human_arms",
                 **params):
    """motion_server on ground-truth tasks and the given arms topic."""
    return graph.start("hrc_motion", "motion_server", label=label,
                       params={**MOTION_DEFAULTS, **params},
                       remaps={"/perception/human_arms": arms_topic,
                               "/perception/tasks": "/sim/tasks"})


def start_sim(graph, clock_mode: str = "sync", label: str = "sim_node",
              hands=HANDS_CLEAR, **params):
    """sim_node without camera or markers; static human hands at ``hands`` (m, table plane)."""
    return graph.start("hrc_sim", "sim_node", label=label, params={
        "clock_mode": clock_mode, "camera_rate": 0.0, "markers_rate": 0.0, "num_blocks": 4,
        "human.model": "static", "human.static_positions": list(hands), **params})


def make_env(node, hands=HANDS_CLEAR, **kwargs) -> HrcRosEnv:
    """An HrcRosEnv over the graph whose episodes use the static ``hands``."""
    kwargs = {"goal_check": "column", "num_blocks": 4, "num_to_pick": 2, "max_steps": 4,
              "timeout": 30.0, **kwargs}
    return HrcRosEnv(node, human_model="static",
                     human_params={"static_positions": list(hands)}, **kwargs)


def clear_block(env: HrcRosEnv, hands=HANDS_CLEAR):
    """The remaining block farthest from both hands."""
    hands = np.reshape(hands, (2, 2))
    return max(env.world.remaining_blocks(),
               key=lambda b: np.min(np.linalg.norm(hands - b.position[:2], axis=1)))


def action_for(env: HrcRosEnv, block) -> np.ndarray:
    return env.task.actions.to_action(block.position[:2])


class RobotRecorder:
    """Every /joint_states (stamp s, (7,) arm positions) and commanded (7,) target, in order;
    ``command_stamps``: the latest state's stamp when each command arrived (sim s).

    A tick acknowledged on /sim/tick_ack after a trajectory (the motion server sends one only
    when its waypoint changes) commands that trajectory's target again: it is recorded as such,
    so ``commands`` has one entry per commanded tick."""

    def __init__(self, peer) -> None:
        self.states: list[tuple[float, np.ndarray]] = []
        self.commands: list[np.ndarray] = []
        self.command_stamps: list[float] = []
        peer.node.create_subscription(JointState, "/joint_states", self._on_state, 100)
        peer.node.create_subscription(JointTrajectory, TRAJECTORY_TOPIC, self._on_command, 100)
        peer.node.create_subscription(Header, "/sim/tick_ack", self._on_ack, 100)

    def _on_state(self, msg: JointState) -> None:
        stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        if self.states and stamp == self.states[-1][0]:
            return  # a sync sim re-publishing the state it waits on
        self.states.append((stamp, np.array(msg.position[:7], dtype=float)))

    def _on_command(self, msg: JointTrajectory) -> None:
        self.command_stamps.append(self.now())
        self.commands.append(np.array(msg.points[-1].positions, dtype=float))

    def _on_ack(self, _msg: Header) -> None:
        if self.commands:  # (before the first trajectory there is no commanded target)
            self.command_stamps.append(self.now())
            self.commands.append(self.commands[-1].copy())

    def now(self) -> float:
        return self.states[-1][0] if self.states else -np.inf

    def new_targets(self, start: int, stop: int) -> list[bool]:
        """For each command in ``commands[start:stop]``: does its target differ from the
        previous command's? (A hold re-sends the previous target exactly.)"""
        targets = self.commands[max(start - 1, 0):stop]
        flags = [bool(np.any(b != a)) for a, b in zip(targets, targets[1:], strict=False)]
        return ([True] if start == 0 else []) + flags

    def motion_between(self, t0: float, t1: float) -> float:
        """Largest joint displacement (rad) of a state stamped in [t0, t1] from the first one."""
        window = np.array([q for t, q in self.states if t0 - 1e-9 <= t <= t1 + 1e-9])
        assert len(window) >= 2, f"fewer than two states in [{t0:.3f}, {t1:.3f}] s"
        return float(np.max(np.abs(window - window[0])))



class ArmsRelay:
    """Republishes the sim's ground-truth arms on ``topic`` while ``on``: a perception node
    the test can silence. ``last_stamp`` is the stamp of the last arms passed on (sim s)."""

    def __init__(self, peer, topic: str = "/test/human_arms") -> None:
        self.on = True
        self.last_stamp = -np.inf
        self._lock = threading.Lock()
        self._pub = peer.node.create_publisher(HumanArms, topic, 10)
        peer.node.create_subscription(HumanArms, "/sim/human_arms", self._relay, 10)

    def _relay(self, msg: HumanArms) -> None:
        with self._lock:
            if not self.on:
                return
            self.last_stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
            self._pub.publish(msg)

    def stop(self) -> float:
        """Stop relaying; the stamp of the last arms passed on."""
        with self._lock:
            self.on = False
            return self.last_stamp

    def resume(self) -> None:
        with self._lock:
            self.on = True
