"""motion_server's StandBy action through ROS, in separate processes with sim_node (sync clock
mode, so every control tick is exact): a stand-by holds the robot for ceil(duration / period)
ticks, bad durations are aborted with a message without a tick, a stand-by and a task exclude
each other (the one-goal gate), cancel works, and a standing robot retreats from an arm that
comes at it, tick for tick as the in-process executor's stand-by."""

from __future__ import annotations

import math
import threading

import numpy as np
import pytest
import yaml
from action_client import ActionTestClient
from action_msgs.msg import GoalStatus
from hrc_domain.panda import Q_HOME
from hrc_domain.types import Capsule, CapsuleKind, HumanArmsState, Side
from hrc_motion.core.kinematics import GRASP_FRAME, forward_kinematics_batch
from hrc_motion.core.robot_interface import InProcessRobot
from hrc_motion.core.stack import build_executor
from hrc_motion.ros.conversions import stack_config_from_parameters
from hrc_motion.ros.motion_server import PARAMETERS
from hrc_sim.core.world import World
from hrc_sim.ros.conversions import human_arms_msg
from sensor_msgs.msg import JointState
from test_motion_server import HANDS, MOTION_CONFIG, Client, top

from hrc_interfaces.action import StandBy
from hrc_interfaces.msg import HumanArms

pytestmark = pytest.mark.graph
PERIOD = 1.0 / PARAMETERS["control_rate"]  # s, the control period (the sim's default)
MAX_STAND_BY = PARAMETERS["max_stand_by"]
MOTION_OVERRIDES = {"planning_iterations": 3000, "latency_charge": "fixed"}


def start_graph(ros_graph, arms_topic: str = "/sim/human_arms") -> None:
    """motion_server (arms from ``arms_topic``) and a sync sim_node with static far hands."""
    ros_graph.start("hrc_motion", "motion_server", param_files=[str(MOTION_CONFIG)],
                    params=MOTION_OVERRIDES,
        remaps={"/perception/human_arms": arms_topic, "/perception/tasks": "/sim/tasks"})
    ros_graph.start("hrc_sim", "sim_node", params={
        "clock_mode": "sync", "camera_rate": 0.0, "markers_rate": 0.0, "seed": 4,
        "num_blocks": 4, "human.model": "static", "human.static_positions": HANDS})


class States:
    """Every new /joint_states on the test peer: (stamp s, (7,) arm positions), in order."""

    def __init__(self, peer) -> None:
        self.states: list[tuple[float, np.ndarray]] = []
        self.lock = threading.Lock()
        self.listeners: list = []  # called with (stamp s) on each new state
        peer.node.create_subscription(JointState, "/joint_states", self._on_state, 100)

    def _on_state(self, msg: JointState) -> None:
        stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        with self.lock:
            if self.states and stamp == self.states[-1][0]:
                return  # a sync sim re-publishing the state it waits on
            self.states.append((stamp, np.array(msg.position[:7], dtype=float)))
        for listener in self.listeners:
            listener(msg.header.stamp)

    def now(self) -> float:
        with self.lock:
            return self.states[-1][0] if self.states else -math.inf

    def since(self, t0: float) -> np.ndarray:
        """(n, 7) positions of the states stamped at t0 or later."""
        with self.lock:
            return np.array([q for t, q in self.states if t >= t0 - 1e-9])


@pytest.fixture
def stand_by(ros_peer):
    client = ActionTestClient(ros_peer, StandBy, "/motion/stand_by", "stand_by_test_client")
    yield client
    client.close()


@pytest.fixture
def task_client(ros_peer):
    client = Client(ros_peer)
    yield client
    client.close()


def test_stand_by_holds_its_ticks_and_aborts_bad_durations(ros_graph, ros_peer, stand_by):
    states = States(ros_peer)
    start_graph(ros_graph)
    stand_by.wait_server()
    ros_peer.wait_for(lambda: states.states, 60, "/joint_states")
    t0 = states.now()
    for duration, reason in ((math.nan, "finite"), (math.inf, "finite"), (-math.inf, "finite"),
                             (-1.0, "max_stand_by"), (MAX_STAND_BY + 0.5, "max_stand_by")):
        status, result = stand_by.run(StandBy.Goal(duration=duration))
        assert status == GoalStatus.STATUS_ABORTED, (duration, result.message)
        assert not result.success and not result.fault and result.ticks == 0
        assert reason in result.message, result.message
    assert states.now() == t0, "the sim ticked for a bad stand-by"

    duration = 1.0
    feedback: list = []
    status, result = stand_by.run(StandBy.Goal(duration=duration), feedback)
    assert status == GoalStatus.STATUS_SUCCEEDED and result.success, result.message
    ticks = math.ceil(duration / PERIOD - 1e-9)
    assert result.ticks == ticks and result.retreat_ticks == 0 and result.contacts == 0
    assert 0.0 < result.min_distance < 1e9  # the sim's truth of far hands
    done = [f.ticks_done for f in feedback]
    assert done and done == sorted(set(done)) and done[0] >= 1 and done[-1] <= ticks, done
    # One sim tick per stand-by tick, and none after: the sync sim waits again.
    ros_peer.wait_for(lambda: states.now() >= t0 + ticks * PERIOD - 1e-6, 30, "the last tick")
    assert states.now() == pytest.approx(t0 + ticks * PERIOD, abs=1e-6)
    q = states.since(t0)
    assert len(q) == ticks + 1
    assert np.max(np.abs(q - q[0])) < 1e-3, "the robot moved while standing by"


def test_stand_by_and_task_exclude_each_other_and_cancel(ros_graph, task_client, stand_by):
    start_graph(ros_graph)
    task_client.wait_ready()
    stand_by.wait_server()
    block = task_client.clear_block()
    feedback: list = []
    running = task_client.send(block.id, top(block), feedback)
    assert running.accepted
    task_client.spin_until(lambda: feedback, 30, "task feedback")
    assert not stand_by.send(StandBy.Goal(duration=1.0)).accepted, \
        "a stand-by must be rejected while a task runs"
    cancel = running.cancel_goal_async()
    task_client.spin_until(cancel.done, 30, "task cancel response")
    status, _ = task_client.result(running)
    assert status == GoalStatus.STATUS_CANCELED

    ticks_done: list = []
    standing = stand_by.send(StandBy.Goal(duration=30.0), ticks_done)
    assert standing.accepted
    stand_by.spin_until(lambda: ticks_done, 30, "stand-by feedback")
    assert not task_client.send(block.id, top(block)).accepted, \
        "a task must be rejected while a stand-by runs"
    cancel = standing.cancel_goal_async()
    stand_by.spin_until(cancel.done, 30, "stand-by cancel response")
    status, result = stand_by.result(standing)
    assert status == GoalStatus.STATUS_CANCELED and "cancelled" in result.message
    assert not result.success and 0 < result.ticks < 30.0 / PERIOD
    # Still serving both actions.
    status, result = stand_by.run(StandBy.Goal(duration=0.5))
    assert status == GoalStatus.STATUS_SUCCEEDED and result.ticks == 15, result.message
    status, result = task_client.run(block.id, top(block))
    assert status == GoalStatus.STATUS_SUCCEEDED, result.message


GRASP_HOME = forward_kinematics_batch(Q_HOME[None])[0, GRASP_FRAME, :3, 3]
HAND_FROM, HAND_TO = GRASP_HOME + [0.40, 0.0, 0.0], GRASP_HOME + [0.10, 0.0, 0.0]
HAND_ARRIVES = 1.0  # s after the stand-by starts: the hand stops 10 cm before the gripper


def approaching_arm(t: float, t_start: float) -> HumanArmsState:
    """The left arm (forearm + hand) observed at ``t`` (sim s), its hand moving from HAND_FROM
    to HAND_TO over HAND_ARRIVES s from ``t_start``."""
    progress = min(1.0, max(0.0, (t - t_start) / HAND_ARRIVES))
    hand = HAND_FROM + progress * (HAND_TO - HAND_FROM)
    elbow = hand + [0.25, 0.0, 0.0]
    return HumanArmsState(t, (Capsule(Side.LEFT, CapsuleKind.CYLINDER, elbow, hand, 0.04),
                              Capsule(Side.LEFT, CapsuleKind.SPHERE, hand, hand, 0.05)))


class ApproachedRobot(InProcessRobot):
    """The in-process robot seeing the approaching arm instead of the World's human."""

    def __init__(self, world) -> None:
        super().__init__(world)
        self.t_start = world.time

    def human_arms(self) -> HumanArmsState:
        return approaching_arm(self.now(), self.t_start)


def in_process_stand_by(duration: float):
    """The same stand-by in-process: (MoveResult, final (7,) joint positions)."""
    params = {**PARAMETERS, **yaml.safe_load(MOTION_CONFIG.read_text())["motion_server"][
        "ros__parameters"], **MOTION_OVERRIDES}
    world = World(control_period=PERIOD)
    try:
        world.reset(4, 4, "static", static_positions=HANDS)
        robot = ApproachedRobot(world)
        executor = build_executor(robot, stack_config_from_parameters(params))
        return executor.stand_by(duration), robot.joint_positions()
    finally:
        world.close()


def test_stand_by_retreats_from_an_arm_coming_at_the_robot_as_in_process(ros_graph, ros_peer,
                                                                         stand_by):
    """The motion server sees a perceived arm (published by the test at each sim state, like
    perception) walking at the gripper of the standing robot: it retreats instead of holding,
    tick for tick as the in-process executor does. The sim's own human stays far (its truth:
    no contact)."""
    states = States(ros_peer)
    arms_pub = ros_peer.node.create_publisher(HumanArms, "/test/human_arms", 10)
    t_start = [math.inf]  # the arm stays at HAND_FROM until the stand-by starts

    def publish_arms(stamp) -> None:
        t = stamp.sec + 1e-9 * stamp.nanosec
        arms_pub.publish(human_arms_msg(approaching_arm(t, t_start[0]),
                                        stamp.sec * 10**9 + stamp.nanosec, "world"))

    states.listeners.append(publish_arms)
    start_graph(ros_graph, arms_topic="/test/human_arms")
    stand_by.wait_server()
    ros_peer.wait_for(lambda: states.states, 60, "/joint_states")
    t_start[0] = t0 = states.now()
    duration = 2.0
    status, result = stand_by.run(StandBy.Goal(duration=duration))
    assert status == GoalStatus.STATUS_SUCCEEDED and result.success, result.message
    assert result.ticks == math.ceil(duration / PERIOD - 1e-9)
    assert result.retreat_ticks > 0, "the robot held while an arm came at it"
    assert result.contacts == 0
    ros_peer.wait_for(lambda: states.now() >= t0 + result.ticks * PERIOD - 1e-6, 30,
                      "the last tick")
    q = states.since(t0)
    grasp = forward_kinematics_batch(q[[0, -1]])[:, GRASP_FRAME, :3, 3]
    assert np.linalg.norm(grasp[1] - HAND_TO) > np.linalg.norm(grasp[0] - HAND_TO) + 0.02, \
        "the gripper did not get away from the arm"

    local, q_local = in_process_stand_by(duration)
    assert (result.ticks, result.retreat_ticks, result.contacts) == (
        local.ticks, local.retreat_ticks, local.contacts)
    assert result.min_distance == pytest.approx(local.min_distance, abs=1e-6)
    np.testing.assert_allclose(q[-1], q_local, atol=1e-6)
    away = np.linalg.norm(grasp - HAND_TO, axis=1)
    print(f"\nstand-by with an arm coming at the robot: {result.ticks} ticks, "
          f"{result.retreat_ticks} retreating (in-process {local.retreat_ticks}), gripper "
          f"{away[0]:.3f} -> {away[1]:.3f} m from the hand's stop")
