"""motion_server through ROS, in separate processes with sim_node over real DDS: an ExecuteTask
goal completes with feedback in both sim clock modes, bad goals are refused with a clear
message, a second goal is rejected while one runs, cancel works, the server keeps answering."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from action_client import ActionTestClient
from action_msgs.msg import GoalStatus
from hrc_motion.core.pick_and_drop import PHASES
from hrc_motion.ros.motion_server import PARAMETERS
from visualization_msgs.msg import MarkerArray

from hrc_interfaces.action import ExecuteTask
from hrc_interfaces.msg import TaskObject, TaskObjectArray

pytestmark = pytest.mark.graph
ROOT = Path(__file__).resolve().parents[2]
MOTION_CONFIG = ROOT / "hrc_motion" / "config" / "motion.yaml"
HANDS = [0.70, -0.34, 0.70, 0.34]  # static hands at the far corners of the table
BLOCK = 0.05


def test_yaml_mirrors_the_declared_defaults():
    params = yaml.safe_load(MOTION_CONFIG.read_text())["motion_server"]["ros__parameters"]
    assert set(params) == set(PARAMETERS)
    for name, default in PARAMETERS.items():
        assert params[name] == default, name


def start_graph(ros_graph, clock_mode: str) -> None:
    # The motion server first: its subscriptions then exist when the sim publishes its first
    # state (a sync-mode sim publishes each state once, then only re-publishes while waiting).
    ros_graph.start("hrc_motion", "motion_server", param_files=[str(MOTION_CONFIG)], params={
        "planning_iterations": 3000, "latency_charge": "fixed"},
        remaps={"/perception/human_arms": "/sim/human_arms", "/perception/tasks": "/sim/tasks"})
    ros_graph.start("hrc_sim", "sim_node", params={
        "clock_mode": clock_mode, "real_time_factor": 1.0, "camera_rate": 0.0,
        "markers_rate": 0.0, "seed": 4, "num_blocks": 4, "human.model": "static",
        "human.static_positions": HANDS})


class Client(ActionTestClient):
    """ExecuteTask client (tests/action_client.py), plus the task list and path markers seen
    (on the test peer). Created before the graph starts, so its subscriptions are known to the
    sim from its first state on (a sync-mode sim publishes a state once, then only
    re-publishes while it waits).
    """

    def __init__(self, peer) -> None:
        self.peer = peer
        self.tasks = peer.collect(TaskObjectArray, "/sim/tasks")
        self.markers = peer.collect(MarkerArray, "/motion/path_markers")
        super().__init__(peer, ExecuteTask, "/motion/execute_task", "motion_test_client")

    def wait_ready(self) -> Client:
        self.wait_server()
        self.peer.wait_for(lambda: self.tasks, 60, "/sim/tasks")
        return self

    def clear_block(self) -> TaskObject:
        """The block on the table farthest from both hands."""
        hands = np.reshape(HANDS, (2, 2))
        on_table = [o for o in self.tasks[-1].objects if o.state == TaskObject.STATE_ON_TABLE]
        return max(on_table, key=lambda o: np.min(np.linalg.norm(
            hands - [o.pose.position.x, o.pose.position.y], axis=1)))

    def send(self, task_id: int, target, feedback: list | None = None):
        goal = ExecuteTask.Goal(task_id=int(task_id))
        goal.target.x, goal.target.y, goal.target.z = (float(v) for v in target)
        return super().send(goal, feedback)

    def run(self, task_id: int, target, feedback: list | None = None):
        handle = self.send(task_id, target, feedback)
        assert handle.accepted
        return self.result(handle)


@pytest.fixture
def client(ros_peer):
    motion_client = Client(ros_peer)
    yield motion_client
    motion_client.close()


def top(obj: TaskObject):
    p = obj.pose.position
    return (p.x, p.y, p.z + BLOCK / 2)


@pytest.mark.slow
@pytest.mark.parametrize("clock_mode", ["realtime", "sync"])
def test_task_completes_with_feedback(ros_graph, ros_peer, client, clock_mode):
    start_graph(ros_graph, clock_mode)
    client.wait_ready()
    block = client.clear_block()
    feedback = []
    status, result = client.run(block.id, top(block), feedback)
    assert status == GoalStatus.STATUS_SUCCEEDED, result.message
    assert result.success and not result.goal_collision
    assert result.replans == 0 and result.ee_path_length > 0.3 and result.duration > 1.0
    phases = [f.phase for f in feedback]
    # "done" is published right before the result; rclpy's client drops feedback of a goal
    # whose result it already has, so that last one may or may not be seen.
    assert phases in (list(PHASES), list(PHASES[:-1])), phases
    assert [f.replans for f in feedback] == [0] * len(feedback)
    ros_peer.wait_for(lambda: any(
        o.id == block.id and o.state == TaskObject.STATE_IN_BIN
        for o in client.tasks[-1].objects), 10, "block in the bin on /sim/tasks")
    assert client.markers, "no path markers published"


@pytest.mark.slow
def test_bad_goals_are_refused_and_the_server_still_serves(ros_graph, client):
    start_graph(ros_graph, "sync")
    client.wait_ready()
    block = client.clear_block()
    bad = [(block.id, (math.nan, 0.0, 0.05), "NaN"),
           (block.id, (0.5, math.inf, 0.05), "NaN or inf"),
           (block.id, (1.4, 0.0, 0.05), "outside the table workspace"),
           (97, top(block), "unknown task id 97")]
    for task_id, target, reason in bad:
        status, result = client.run(task_id, target)
        assert status == GoalStatus.STATUS_ABORTED
        assert not result.success and reason in result.message, result.message
    status, result = client.run(block.id, top(block))
    assert status == GoalStatus.STATUS_SUCCEEDED and result.success, result.message


@pytest.mark.slow
def test_second_goal_is_rejected_and_cancel_stops_the_task(ros_graph, ros_peer, client):
    start_graph(ros_graph, "sync")
    client.wait_ready()
    block = client.clear_block()
    feedback = []
    running = client.send(block.id, top(block), feedback)
    assert running.accepted
    client.spin_until(lambda: feedback, 30, "first feedback")
    second = client.send(block.id, top(block))
    assert not second.accepted, "a second goal must be rejected while one runs"
    cancel = running.cancel_goal_async()
    client.spin_until(cancel.done, 30, "cancel response")
    status, result = client.result(running)
    assert status == GoalStatus.STATUS_CANCELED
    assert not result.success and "cancelled" in result.message
    # The block was not dropped: a cancelled task never reaches release.
    ros_peer.wait_for(lambda: client.tasks and all(
        o.state != TaskObject.STATE_IN_BIN for o in client.tasks[-1].objects), 10, "tasks")
    status, result = client.run(block.id, top(block))
    assert status == GoalStatus.STATUS_SUCCEEDED, result.message


@pytest.mark.slow
def test_sync_mode_matches_the_in_process_run(ros_graph, client):
    """Same seed and goal: the ROS run in sync mode and the in-process run agree tick for tick."""
    from hrc_motion.core.stack import build_inprocess_stack
    from hrc_sim.core.world import World

    start_graph(ros_graph, "sync")
    client.wait_ready()
    block = client.clear_block()
    status, over_ros = client.run(block.id, top(block))
    assert status == GoalStatus.STATUS_SUCCEEDED, over_ros.message

    params = yaml.safe_load(MOTION_CONFIG.read_text())["motion_server"]["ros__parameters"]
    world = World(control_period=1.0 / params["control_rate"])
    try:
        blocks = world.reset(4, 4, "static", static_positions=HANDS)
        stack = build_inprocess_stack(
            world, planner=params["planner"], planning_time=params["planning_time"],
            planning_iterations=3000, inflation=params["inflation"], seed=params["seed"],
            strategy=params["strategy"], lookahead=params["lookahead"],
            replan_period=params["replan_period"], max_obstacle_age=params["max_obstacle_age"],
            latency_charge="fixed", fixed_latency=params["fixed_latency"],
            max_duration=params["max_duration"], speed_scale=params["speed_scale"])
        local = next(b for b in blocks if b.id == block.id)
        in_process = stack.pick_and_drop.run(local.id, top_of_block(local), yaw=local.yaw)
    finally:
        world.close()
    assert in_process.success
    assert over_ros.replans == in_process.replans
    assert over_ros.duration == pytest.approx(in_process.duration, abs=1e-6)
    assert over_ros.ee_path_length == pytest.approx(in_process.ee_path_length, abs=1e-6)
    # Safety truth: /sim/safety over ROS, the World in-process, on the same ticks (seen to
    # differ in the last bit, like the durations above).
    assert over_ros.min_distance == pytest.approx(in_process.min_distance, abs=1e-9)
    assert over_ros.contacts == in_process.contacts


def top_of_block(block):
    return np.asarray(block.position) + np.array([0.0, 0.0, BLOCK / 2])


def test_sync_result_reports_the_sim_safety_truth(ros_graph, ros_peer, client):
    """Over ROS the result's contacts and min_distance are the sim's /sim/safety truth of the
    task's ticks, not the motion server's capsule model."""
    from sensor_msgs.msg import JointState

    from hrc_interfaces.msg import SimSafety

    # Deep queues: a loaded test process taking messages late must not lose ticks (depth 10
    # lost three /sim/safety messages once, under load 4-6).
    safety = ros_peer.collect(SimSafety, "/sim/safety", qos=1000)
    joints = ros_peer.collect(JointState, "/joint_states", qos=1000)
    start_graph(ros_graph, "sync")
    client.wait_ready()
    block = client.clear_block()

    def stamp(msg) -> int:
        return msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec

    def safety_up_to_latest_state() -> bool:
        return bool(joints) and any(stamp(m) == stamp(joints[-1]) for m in list(safety))

    # A sync sim waits on its current state until the task's first command: that is t_start.
    ros_peer.wait_for(safety_up_to_latest_state, 30, "safety truth of the initial state")
    t_start = stamp(joints[-1])
    status, result = client.run(block.id, top(block))
    assert status == GoalStatus.STATUS_SUCCEEDED, result.message
    # The result can arrive before the final state does: wait for the sim to re-publish the
    # state it waits at (every sync.republish_period), then take that one.
    ros_peer.wait_for(lambda: len(joints) >= 2 and stamp(joints[-1]) == stamp(joints[-2])
                      and safety_up_to_latest_state(), 30, "the sim waiting at its final state")
    t_end = stamp(joints[-1])
    task = {stamp(m): m for m in list(safety) if t_start < stamp(m) <= t_end}
    period_ns = round(1e9 / PARAMETERS["control_rate"])
    assert sorted(task) == list(range(t_start + period_ns, t_end + 1, period_ns)), \
        "a /sim/safety tick of the task is missing"
    assert result.duration == pytest.approx(len(task) / PARAMETERS["control_rate"], abs=1e-6)
    truth_min = min(m.tick_min_distance for m in task.values())
    assert math.isfinite(truth_min) and truth_min > 0.0
    assert result.min_distance == truth_min  # bit-identical: the sim's number, not the model's
    in_contact = [m.tick_contacts > 0 for m in sorted(task.values(), key=stamp)]
    rising_edges = sum(now and not before for before, now in zip([False] + in_contact[:-1],
                                                                  in_contact, strict=True))
    assert result.contacts == rising_edges == 0
    last = task[t_end]
    assert last.episode_contacts == 0 and last.episode_min_distance <= truth_min


class _SimReplyingToAcks:
    """Stands in for the ack publisher of a RosRobot: each acknowledgement is answered, in the
    same thread, with the next sim ticks' /sim/safety messages (delivered only when the
    robot's node subscribes to /sim/safety, as DDS would) and then their joint state."""

    def __init__(self, robot, node, period_ns: int) -> None:
        self.robot, self.period_ns, self.now_ns = robot, period_ns, 0
        self.subscribed = "/sim/safety" in robot.subscribed_topics
        self.replies: list = []  # per ack: [(tick_contacts, tick_min_distance), ...]

    def publish(self, _msg) -> None:
        for contacts, distance in self.replies.pop(0):
            self.now_ns += self.period_ns
            if distance is not None and self.subscribed:
                self.robot._on_sim_safety(self.safety(self.now_ns, contacts, distance))
        self.robot._on_joint_state(self.joint_state(self.now_ns))

    @staticmethod
    def time(ns: int):
        from builtin_interfaces.msg import Time

        return Time(sec=ns // 10**9, nanosec=ns % 10**9)

    def safety(self, ns: int, contacts: int, distance: float):
        from hrc_interfaces.msg import SimSafety

        msg = SimSafety(tick_contacts=contacts, tick_min_distance=distance)
        msg.header.stamp = self.time(ns)
        return msg

    def joint_state(self, ns: int):
        from hrc_domain.panda import ARM_JOINT_NAMES, Q_HOME
        from sensor_msgs.msg import JointState

        msg = JointState(name=list(ARM_JOINT_NAMES), position=[float(v) for v in Q_HOME])
        msg.header.stamp = self.time(ns)
        return msg


@pytest.mark.parametrize("safety_topic", [None, "/sim/safety", ""])  # None: default
def test_ros_robot_tick_safety_from_sim_truth(ros_peer, safety_topic):
    """Per tick: every sim tick since the last report (realtime may step several), a re-
    published tick once, None for a tick without truth or with the topic off ("")."""
    import rclpy
    from hrc_motion.ros.ros_robot import RosRobot

    node = rclpy.create_node("ros_robot_safety_test", context=ros_peer.context)
    try:
        robot = RosRobot(node, 1.0 / 30.0, state_timeout=1.0, arms_wait=0.0,
                         safety_topic=safety_topic)
        sim = _SimReplyingToAcks(robot, node, round(1e9 / 30.0))
        robot._ack_pub = sim
        robot._on_joint_state(sim.joint_state(0))
        robot.forget_command()  # a move starts at t = 0
        sim.replies = [[(0, 0.30)], [(2, -0.01), (0, 0.05)], [(0, 0.20)], [(0, None)]]
        samples = []
        for _ in range(4):
            robot.tick()
            samples.append(robot.tick_safety())
            if len(samples) == 3 and sim.subscribed:  # a sync sim re-publishing its state
                robot._on_sim_safety(sim.safety(sim.now_ns, 1, 0.0))
        got = [None if s is None else (s.min_distance, s.in_contact) for s in samples]
        if safety_topic != "":
            assert sim.subscribed and robot.safety_topic == "/sim/safety"
            assert got == [(0.30, False), (-0.01, True), (0.20, False), None]
        else:  # off (a real robot): no subscription, no truth; the executor uses its model
            assert not sim.subscribed and got == [None] * 4
    finally:
        node.destroy_node()


def test_ros_robot_starts_a_task_from_a_state_it_has_not_answered(ros_peer):
    """`RosRobot.synchronise`: the state a tick's answer brought (the one a sync sim now waits
    on) is where a task starts, with no newer state to wait for; a state from a clock that
    went back behind what it answered may have a successor on the way: that one is waited
    for (and none comes here)."""
    import rclpy
    from hrc_motion.ros.ros_robot import RosRobot

    node = rclpy.create_node("ros_robot_synchronise_test", context=ros_peer.context)
    try:
        robot = RosRobot(node, 1.0 / 30.0, state_timeout=1.0, arms_wait=0.0, safety_topic="")
        sim = _SimReplyingToAcks(robot, node, round(1e9 / 30.0))
        robot._ack_pub = sim
        robot._on_joint_state(sim.joint_state(0))
        assert robot.synchronise(timeout=30.0)  # nothing answered yet: the first state
        sim.replies = [[(0, None)], [(0, None)]]
        robot.tick()
        robot.tick()
        held = robot.now()
        # The sim waits on the reply to the second answer; it sends nothing before the next.
        assert robot.synchronise(timeout=30.0)
        assert robot.now() == held == 2 * sim.period_ns / 1e9
        robot._on_joint_state(sim.joint_state(0))  # a restarted sim's first state
        assert not robot.synchronise(timeout=0.2)  # waited for a newer one: none came
        assert robot.now() == 0.0
    finally:
        node.destroy_node()
