"""sim_node through ROS: a real node process over DDS, driven by a test peer."""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from builtin_interfaces.msg import Duration
from hrc_domain.panda import ARM_JOINT_NAMES, Q_HOME
from hrc_sim.core.world import World
from hrc_sim.ros import conversions as cv
from hrc_sim.ros.sim_node import PARAMETERS
from rclpy.qos import DurabilityPolicy, QoSProfile
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_msgs.msg import Header
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
from visualization_msgs.msg import MarkerArray

from hrc_interfaces.msg import HumanArms, Skeleton, TaskObjectArray
from hrc_interfaces.srv import GripperCommand, ResetEpisode

pytestmark = pytest.mark.graph
CONFIG = Path(__file__).resolve().parents[2] / "hrc_sim" / "config" / "sim.yaml"
PERIOD = 1.0 / 30.0


def trajectory(q, seconds: float, names=ARM_JOINT_NAMES) -> JointTrajectory:
    point = JointTrajectoryPoint(
        positions=[float(v) for v in q],
        time_from_start=Duration(sec=int(seconds), nanosec=int(seconds % 1 * 1e9)))
    return JointTrajectory(joint_names=list(names), points=[point])


def arm(msg: JointState) -> np.ndarray:
    return np.array([msg.position[msg.name.index(n)] for n in ARM_JOINT_NAMES])


def stamp(msg) -> int:
    return cv.time_ns(msg.header.stamp)


def call(peer, client, request, attempts: int = 3, timeout: float = 8.0):
    """peer.call, retried: a request sent right after discovery can lose its response.

    (FastDDS may report the service available before the server's reply writer has matched
    this client's reader.) Only used for requests whose repetition is harmless.
    """
    for attempt in range(attempts):
        try:
            return peer.call(client, request, timeout=timeout)
        except AssertionError:
            if attempt == attempts - 1:
                raise
    raise AssertionError("unreachable")


def publish_until(peer, publisher, msg, predicate, timeout: float, what: str) -> None:
    """Publish msg every second until predicate() holds.

    A publisher that already sees the subscription may still be unknown to the subscriber for
    a moment (DDS discovery is not symmetric), so a first message can be lost.
    """
    deadline = [0.0]

    def done() -> bool:
        if predicate():
            return True
        if time.monotonic() > deadline[0]:
            publisher.publish(msg)
            deadline[0] = time.monotonic() + 1.0
        return False

    peer.wait_for(done, timeout, what)


def test_yaml_mirrors_the_declared_defaults():
    params = yaml.safe_load(CONFIG.read_text())["sim_node"]["ros__parameters"]

    def flat(tree, prefix=""):
        for key, value in tree.items():
            if isinstance(value, dict):
                yield from flat(value, f"{prefix}{key}.")
            else:
                yield f"{prefix}{key}", value

    from_yaml = dict(flat(params))
    assert set(from_yaml) == set(PARAMETERS)
    for name, default in PARAMETERS.items():
        assert from_yaml[name] == pytest.approx(default), name


def test_realtime_node_publishes_everything_and_follows_a_trajectory(start_sim):
    ros_peer = start_sim({"real_time_factor": 2.0, "camera_rate": 1.0, "human.model": "static"})
    node = ros_peer.node
    joints = ros_peer.collect(JointState, "/joint_states")
    arms = ros_peer.collect(HumanArms, "/sim/human_arms")
    skeletons = ros_peer.collect(Skeleton, "/human/skeleton")
    tasks = ros_peer.collect(TaskObjectArray, "/sim/tasks")
    markers = ros_peer.collect(MarkerArray, "/sim/markers")
    images = ros_peer.collect(Image, "/camera/image_raw")
    infos = ros_peer.collect(CameraInfo, "/camera/camera_info")
    topics = {"image": images, "camera_info": infos, "markers": markers, "tasks": tasks,
              "skeleton": skeletons, "human_arms": arms, "joint_states": joints}
    try:
        ros_peer.wait_for(lambda: all(topics.values()), 30, "every sim topic")
    except AssertionError as exc:
        missing = [name for name, received in topics.items() if not received]
        raise AssertionError(f"{exc}; nothing received on {missing}") from None
    assert (images[-1].width, images[-1].height, images[-1].encoding) == (640, 480, "rgb8")
    assert len(images[-1].data) == 640 * 480 * 3
    assert infos[-1].k[0] > 0 and infos[-1].header.stamp == images[-1].header.stamp
    # Rendered off-loop, an image shows an earlier tick: its stamp is that tick's.
    assert stamp(images[-1]) % round(PERIOD * 1e9) == 0
    assert stamp(images[-1]) <= stamp(joints[-1])
    assert len(tasks[-1].objects) == 12 and len(arms[-1].capsules) == 4
    assert skeletons[-1].layout == "ZED_BODY_18" and len(skeletons[-1].keypoints) == 18
    assert {m.ns for m in markers[-1].markers} >= {"table", "bin", "blocks", "arms"}
    stamps = [stamp(m) for m in list(joints)]
    assert all(b > a for a, b in zip(stamps, stamps[1:], strict=False))

    target = Q_HOME + np.array([0.3, 0.2, -0.2, 0.2, 0.1, -0.1, 0.3])
    shuffled = list(reversed(ARM_JOINT_NAMES))  # any joint order is accepted
    publisher = node.create_publisher(JointTrajectory, "/arm_controller/joint_trajectory", 10)
    ros_peer.wait_for(lambda: publisher.get_subscription_count() > 0, 10, "trajectory sub")
    publish_until(ros_peer, publisher, trajectory(target[::-1], 1.0, shuffled),
                  lambda: np.abs(arm(joints[-1]) - target).max() < 5e-3, 30,
                  "joint_states reaching the trajectory target")


def test_sync_mode_advances_only_when_acknowledged_and_is_reproducible(start_sim):
    ros_peer = start_sim({"clock_mode": "sync", "camera_rate": 1.0,
                          "sync.republish_period": 0.1})
    node = ros_peer.node
    joints = ros_peer.collect(JointState, "/joint_states")
    images = ros_peer.collect(Image, "/camera/image_raw")
    arms = ros_peer.collect(HumanArms, "/sim/human_arms")
    acks = node.create_publisher(Header, "/sim/tick_ack", 10)
    commands = node.create_publisher(JointTrajectory, "/arm_controller/joint_trajectory", 10)
    reset = node.create_client(ResetEpisode, "/sim/reset_episode")
    ros_peer.wait_for(lambda: len(joints) >= 3, 20, "re-published initial state")
    # Without an acknowledgement the state is only re-published, never advanced.
    assert len({stamp(m) for m in joints}) == 1
    # Handshake: each kind of acknowledgement advances the clock once the sim knows the peer.
    for publisher, kind in ((acks, "ack"), (commands, "trajectory")):
        ros_peer.wait_for(lambda p=publisher: p.get_subscription_count() > 0, 10, "ack sub")
        before = stamp(joints[-1])
        msg = (Header(stamp=joints[-1].header.stamp) if kind == "ack"
               else trajectory(Q_HOME, 0.5))
        publish_until(ros_peer, publisher, msg, lambda b=before: stamp(joints[-1]) > b, 20,
                      f"the first tick acknowledged by a {kind}")

    def run_episode(seed: int, ticks: int) -> tuple[np.ndarray, np.ndarray]:
        response = call(ros_peer, reset, ResetEpisode.Request(seed=seed, human_model="gaussian"))
        assert response.success, response.message
        ros_peer.wait_for(lambda: joints and stamp(joints[-1]) > 0, 10, "post-reset state")
        trace_q, trace_hands = [], []
        target = Q_HOME + 0.2
        for k in range(ticks):
            current = stamp(joints[-1])
            ros_peer.wait_for(lambda c=current: arms and stamp(arms[-1]) == c, 10, "arms")
            trace_q.append(arm(joints[-1]))
            trace_hands.append([c.start.x for c in arms[-1].capsules])
            if k % 2 == 0:  # alternate the two kinds of acknowledgement
                commands.publish(trajectory(target, 0.5))
            else:
                acks.publish(Header(stamp=joints[-1].header.stamp))
            ros_peer.wait_for(lambda c=current: stamp(joints[-1]) > c, 10, "next tick")
            assert stamp(joints[-1]) - current == round(PERIOD * 1e9)
        return np.array(trace_q), np.array(trace_hands)

    first_q, first_hands = run_episode(seed=11, ticks=20)
    second_q, second_hands = run_episode(seed=11, ticks=20)
    assert np.abs(first_q[-1] - first_q[0]).max() > 0.05  # the arm moved
    assert np.array_equal(first_q, second_q)
    assert np.array_equal(first_hands, second_hands)

    # Sync mode renders on the tick: every image carries the stamp of a published state.
    state_stamps = {stamp(m) for m in list(joints)}
    assert images and all(stamp(i) in state_stamps for i in list(images))

    # The in-process twin: the same World calls give the same bits as the ROS run.
    with World() as twin:
        twin.reset(11, human_model="gaussian")
        for k in range(20):
            assert np.array_equal(twin.joint_positions(), first_q[k]), k
            assert np.array_equal([c.start[0] for c in twin.human_arms().capsules],
                                  first_hands[k]), k
            if k % 2 == 0:
                twin.follow_trajectory([0.5], [Q_HOME + 0.2])
            twin.step_control_period()


def test_bad_input_is_rejected_and_the_node_keeps_working(start_sim):
    ros_peer = start_sim({"real_time_factor": 2.0, "camera_rate": 0.0})
    node = ros_peer.node
    joints = ros_peer.collect(JointState, "/joint_states")
    tasks = ros_peer.collect(TaskObjectArray, "/sim/tasks")
    reset = node.create_client(ResetEpisode, "/sim/reset_episode")
    gripper = node.create_client(GripperCommand, "/gripper/command")
    commands = node.create_publisher(JointTrajectory, "/arm_controller/joint_trajectory", 10)

    good = call(ros_peer, reset, ResetEpisode.Request(seed=4, num_blocks=8, num_to_pick=4))
    assert good.success and len(good.tasks) == 8
    layout = [(t.id, t.pose.position.x, t.pose.position.y) for t in good.tasks]
    bad_resets = [
        (ResetEpisode.Request(seed=-1), "seed"),
        (ResetEpisode.Request(seed=2**40), "seed"),
        (ResetEpisode.Request(seed=1, num_blocks=4, num_to_pick=5), "num_to_pick"),
        (ResetEpisode.Request(seed=1, num_blocks=60), "num_blocks"),
        (ResetEpisode.Request(seed=1, human_model="dancing"), "human model"),
        (ResetEpisode.Request(seed=1, sigma=math.nan), "sigma"),
        (ResetEpisode.Request(seed=1, human_model="static", static_positions=[0.5, 0.0]),
         "static"),
    ]
    for request, word in bad_resets:
        response = call(ros_peer, reset, request)
        assert not response.success and word in response.message, (word, response.message)
    ros_peer.wait_for(lambda: tasks and stamp(tasks[-1]) > 0, 10, "tasks")
    now = [(o.id, o.pose.position.x, o.pose.position.y) for o in tasks[-1].objects]
    assert [n[0] for n in now] == [lay[0] for lay in layout]  # same episode, settled blocks
    assert np.allclose([n[1:] for n in now], [lay[1:] for lay in layout], atol=1e-3)

    for request, word in [(GripperCommand.Request(command=7), "unknown command"),
                          (GripperCommand.Request(command=0, width=math.nan), "width"),
                          (GripperCommand.Request(command=0, width=0.5), "width")]:
        response = call(ros_peer, gripper, request)
        assert not response.success and word in response.message

    ros_peer.wait_for(lambda: commands.get_subscription_count() > 0, 10, "trajectory sub")
    before = arm(joints[-1])
    nan = Q_HOME.copy()
    nan[2] = math.nan
    beyond = Q_HOME.copy()
    beyond[3] = 0.5  # joint 4 must stay below -0.0698
    wrong_names = list(ARM_JOINT_NAMES[:6]) + ["panda_joint9"]
    for msg in (trajectory(nan, 1.0), trajectory(beyond, 1.0), trajectory(Q_HOME[:6], 1.0),
                trajectory(Q_HOME + 0.1, 1.0, wrong_names)):
        commands.publish(msg)
    # Still holding home a while later, and still answering.
    count = len(joints)
    ros_peer.wait_for(lambda: len(joints) > count + 30, 20, "a second of joint states")
    assert np.abs(arm(joints[-1]) - before).max() < 1e-3
    close = GripperCommand.Request(command=GripperCommand.Request.CLOSE)
    response = call(ros_peer, gripper, close)
    assert response.success and not response.holding and response.held_id == -1
    again = call(ros_peer, reset, ResetEpisode.Request(seed=5))
    assert again.success and len(again.tasks) == 12
    latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    from geometry_msgs.msg import PoseStamped

    poses = ros_peer.collect(PoseStamped, "/camera/pose", latched)
    ros_peer.wait_for(lambda: poses, 10, "latched camera pose")
    assert poses[-1].pose.position.z == pytest.approx(1.0)


@pytest.mark.parametrize("params, word", [
    ({"clock_mode": "warp"}, "clock_mode"),
    ({"control_period": 0.01}, "control_period"),
    ({"real_time_factor": 0.0}, "real_time_factor"),
    ({"physics": "quantum"}, "physics"),
])
def test_bad_parameters_exit_with_a_clear_message(ros_graph, params, word):
    process = ros_graph.start("hrc_sim", "sim_node", param_files=[str(CONFIG)], params=params)
    assert process.popen.wait(timeout=60) == 2
    assert "bad configuration" in process.log_text() and word in process.log_text()


def test_pick_and_drop_through_ros(start_sim, ik, world):
    ros_peer = start_sim({"real_time_factor": 3.0, "camera_rate": 0.0, "human.model": "static"})
    node = ros_peer.node
    joints = ros_peer.collect(JointState, "/joint_states")
    tasks = ros_peer.collect(TaskObjectArray, "/sim/tasks")
    reset = node.create_client(ResetEpisode, "/sim/reset_episode")
    gripper = node.create_client(GripperCommand, "/gripper/command")
    commands = node.create_publisher(JointTrajectory, "/arm_controller/joint_trajectory", 10)
    response = call(ros_peer, reset, ResetEpisode.Request(seed=3, human_model="static"))
    assert response.success
    # The in-process twin of the episode gives the block positions and the IK solutions.
    block = world.reset(3, human_model="static")[0]
    assert response.tasks[0].pose.position.x == pytest.approx(block.position[0], abs=1e-6)
    above = ik(block.position + [0.0, 0.0, 0.15])
    at = ik(block.position, above)
    over_bin = ik(np.array([*world.scene.bin_center, 0.30]), above)

    def go(q, seconds):
        publish_until(ros_peer, commands, trajectory(q, seconds),
                      lambda: np.abs(arm(joints[-1]) - q).max() < 2e-3, 30, "reaching a pose")

    go(above, 1.5)
    go(at, 1.0)
    closed = call(ros_peer, gripper, GripperCommand.Request(command=GripperCommand.Request.CLOSE))
    assert closed.success and closed.holding and closed.held_id == block.id
    go(above, 1.0)
    go(over_bin, 2.0)
    opened = call(ros_peer, gripper, GripperCommand.Request(command=GripperCommand.Request.OPEN))
    assert opened.success and not opened.holding and opened.held_id == -1

    def in_bin() -> bool:
        state = {o.id: o.state for o in tasks[-1].objects}
        return state[block.id] == tasks[-1].objects[0].STATE_IN_BIN

    ros_peer.wait_for(in_bin, 10, "the block in the bin on /sim/tasks")


def test_sim_safety_reports_a_forced_contact_like_the_in_process_world(start_sim, ik, world):
    """/sim/safety every tick of a sync run, equal to the in-process World's truth; a
    trajectory driven into the right hand is a contact."""
    from hrc_interfaces.msg import SimSafety

    ros_peer = start_sim({"clock_mode": "sync", "camera_rate": 0.0, "markers_rate": 0.0,
                          "sync.republish_period": 0.1})
    node = ros_peer.node
    joints = ros_peer.collect(JointState, "/joint_states")
    safety = ros_peer.collect(SimSafety, "/sim/safety")
    acks = node.create_publisher(Header, "/sim/tick_ack", 10)
    commands = node.create_publisher(JointTrajectory, "/arm_controller/joint_trajectory", 10)
    reset = node.create_client(ResetEpisode, "/sim/reset_episode")
    hands = [0.9, -0.2, 0.5, 0.0]  # right hand sphere at (0.5, 0, 0.1)
    response = call(ros_peer, reset, ResetEpisode.Request(seed=3, human_model="static",
                                                          static_positions=hands))
    assert response.success, response.message
    world.reset(3, human_model="static", static_positions=hands)
    q_contact = ik(np.array([0.5, 0.0, 0.1]))
    for publisher in (acks, commands):
        ros_peer.wait_for(lambda p=publisher: p.get_subscription_count() > 0, 10, "ack sub")

    def tick_truth(stamp_ns: int):
        return next((m for m in reversed(safety) if stamp(m) == stamp_ns), None)

    ros_peer.wait_for(lambda: joints and stamp(joints[-1]) > 0 and tick_truth(stamp(joints[-1])),
                      10, "post-reset state and its safety truth")
    trace = []
    for k in range(60):
        current = stamp(joints[-1])
        ros_peer.wait_for(lambda c=current: tick_truth(c), 10, f"safety of tick {k}")
        m = tick_truth(current)
        trace.append((m.tick_contacts, m.tick_min_distance, m.episode_contacts,
                      m.episode_contact_ticks, m.episode_min_distance))
        message = trajectory(q_contact, 1.5) if k == 0 else Header(stamp=joints[-1].header.stamp)
        publish_until(ros_peer, commands if k == 0 else acks, message,
                      lambda c=current: stamp(joints[-1]) > c, 10, f"tick {k + 1}")
    assert any(t[0] > 0 for t in trace), "the arm never touched the hand"
    assert trace[-1][2] >= 1 and trace[-1][3] >= 1 and trace[-1][4] <= 0.0

    with World() as twin:
        twin.reset(3, human_model="static", static_positions=hands)
        for k in range(60):
            truth = twin.safety
            assert trace[k] == (twin.contacts_this_step(), twin.min_human_distance(),
                                truth.contact_events, truth.contact_ticks,
                                truth.min_distance), k
            if k == 0:
                twin.follow_trajectory([1.5], [q_contact])
            twin.step_control_period()


def test_sim_safety_every_tick_in_realtime_mode(start_sim):
    from hrc_interfaces.msg import SimSafety

    ros_peer = start_sim({"real_time_factor": 2.0, "camera_rate": 0.0})
    joints = ros_peer.collect(JointState, "/joint_states")
    safety = ros_peer.collect(SimSafety, "/sim/safety")
    ros_peer.wait_for(lambda: len(safety) >= 30
                      and sum(stamp(m) >= stamp(safety[0]) for m in list(joints)) >= 30,
                      30, "30 ticks on both topics")
    safety_stamps = {stamp(m) for m in list(safety)}
    # Each subscription matches the sim's publisher on its own discovery schedule, so the first
    # ticks may reach only one of them; compare from the first tick both could have received
    # (the newest 5 joint states may still have their safety message in flight).
    first_shared = min(safety_stamps)
    joint_stamps = [stamp(m) for m in list(joints)[:-5] if stamp(m) >= first_shared]
    assert len(joint_stamps) >= 20, joint_stamps
    assert set(joint_stamps) <= safety_stamps
    assert all(math.isinf(m.episode_min_distance) or m.episode_min_distance <= m.tick_min_distance
               for m in list(safety))
