"""Message <-> core conversions of the sim node, on hand-built messages."""

from __future__ import annotations

import math

import numpy as np
import pytest
from builtin_interfaces.msg import Duration, Time
from hrc_domain.panda import ARM_JOINT_NAMES, Q_HOME
from hrc_domain.ros.conversions import human_arms_from_msg
from hrc_domain.scene import default_cell
from hrc_domain.types import Block, BlockState
from hrc_sim.core.arms import arms_state
from hrc_sim.core.camera import CameraConfig
from hrc_sim.ros import conversions as cv
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
from visualization_msgs.msg import Marker


def point(q, seconds, velocities=()):
    return JointTrajectoryPoint(positions=list(map(float, q)), velocities=list(velocities),
                                time_from_start=Duration(sec=int(seconds),
                                                         nanosec=int(round(seconds % 1 * 1e9))))


def test_time_round_trip():
    for ns in (0, 1, 999_999_999, 1_000_000_000, 12_345_678_901_234):
        assert cv.time_ns(cv.time_msg(ns)) == ns
    assert cv.clock_msg(1_500_000_000).clock == Time(sec=1, nanosec=500_000_000)


def test_trajectory_is_reordered_to_panda_joint_order():
    names = list(reversed(ARM_JOINT_NAMES))
    msg = JointTrajectory(joint_names=names, points=[point(Q_HOME[::-1], 0.5),
                                                     point((Q_HOME + 0.1)[::-1], 1.25)])
    start, times, positions, velocities = cv.trajectory_from_msg(msg)
    assert start is None and velocities is None
    assert np.allclose(times, [0.5, 1.25])
    assert np.allclose(positions, [Q_HOME, Q_HOME + 0.1])


def test_trajectory_stamp_and_velocities():
    msg = JointTrajectory(joint_names=list(ARM_JOINT_NAMES),
                          points=[point(Q_HOME, 1.0, [0.1] * 7),
                                  point(Q_HOME + 0.1, 2.0, [0.0] * 7)])
    msg.header.stamp = Time(sec=3, nanosec=5)
    start, _, _, velocities = cv.trajectory_from_msg(msg)
    assert start == 3_000_000_005 and velocities.shape == (2, 7)
    # Velocities on only some points: interpolation falls back to linear.
    msg.points[1].velocities = []
    assert cv.trajectory_from_msg(msg)[3] is None


def test_empty_trajectory_means_stop():
    start, times, positions, _ = cv.trajectory_from_msg(
        JointTrajectory(joint_names=list(ARM_JOINT_NAMES)))
    assert start is None and len(times) == 0 and positions.shape == (0, 7)


BAD = [
    ("joint_names", dict(names=list(ARM_JOINT_NAMES[:6]))),
    ("joint_names", dict(names=list(ARM_JOINT_NAMES[:6]) + ["panda_finger_joint1"])),
    ("joint_names", dict(names=list(ARM_JOINT_NAMES[:6]) + [ARM_JOINT_NAMES[0]])),
    ("positions", dict(q=Q_HOME[:5])),
    ("finite", dict(q=np.full(7, math.nan))),
    ("finite", dict(q=np.full(7, math.inf))),
    ("limits", dict(q=Q_HOME + np.array([0, 0, 0, 3.0, 0, 0, 0]))),
    ("velocities", dict(velocities=[0.1] * 3)),
]


@pytest.mark.parametrize("word, change", BAD)
def test_bad_trajectories_raise(word, change):
    names = change.get("names", list(ARM_JOINT_NAMES))
    q = change.get("q", Q_HOME)
    msg = JointTrajectory(joint_names=names, points=[point(q, 1.0, change.get("velocities", []))])
    with pytest.raises(ValueError, match=word):
        cv.trajectory_from_msg(msg)


def test_non_increasing_times_raise():
    msg = JointTrajectory(joint_names=list(ARM_JOINT_NAMES),
                          points=[point(Q_HOME, 1.0), point(Q_HOME, 1.0)])
    with pytest.raises(ValueError, match="increasing"):
        cv.trajectory_from_msg(msg)


def test_human_arms_round_trip():
    state = arms_state(np.array([[0.4, -0.1], [0.6, 0.2]]), default_cell(), stamp=2.5)
    msg = cv.human_arms_msg(state, 2_500_000_000, "world")
    assert msg.header.frame_id == "world" and msg.source == msg.SOURCE_GROUND_TRUTH
    back = human_arms_from_msg(msg)  # the consumers' parser (hrc_domain.ros)
    assert back.stamp == pytest.approx(2.5)
    for a, b in zip(state.capsules, back.capsules, strict=True):
        assert (a.side, a.kind, a.radius) == (b.side, b.kind, b.radius)
        assert np.allclose(a.start, b.start) and np.allclose(a.end, b.end)


def test_tasks_and_markers():
    blocks = [Block(3, [0.5, 0.1, 0.025], yaw=0.3),
              Block(4, [0.0, -0.55, 0.035], state=BlockState.IN_BIN)]
    msg = cv.tasks_msg(blocks, 10, "world")
    assert [o.id for o in msg.objects] == [3, 4]
    assert msg.objects[1].state == msg.objects[1].STATE_IN_BIN
    q = msg.objects[0].pose.orientation
    assert 2 * math.atan2(q.z, q.w) == pytest.approx(0.3)
    scene = default_cell()
    arms = arms_state(np.array([[0.4, -0.1], [0.6, 0.2]]), scene, 0.0)
    markers = cv.scene_markers(scene, blocks, arms, 10, "world", clear_first=True).markers
    assert markers[0].action == Marker.DELETEALL
    kinds = {(m.ns, m.type) for m in markers[1:]}
    assert ("arms", Marker.CYLINDER) in kinds and ("arms", Marker.SPHERE) in kinds
    assert sum(m.ns == "blocks" for m in markers) == 2 and sum(m.ns == "bin" for m in markers) == 5
    cylinder = next(m for m in markers if m.type == Marker.CYLINDER)
    assert cylinder.scale.z == pytest.approx(scene.forearm_length)


def test_camera_messages():
    camera = CameraConfig()
    rgb = np.zeros((camera.height, camera.width, 3), np.uint8)
    rgb[0, 0] = (1, 2, 3)
    image = cv.image_msg(rgb, 7, "camera_optical")
    assert image.encoding == "rgb8" and image.step == 3 * camera.width
    assert bytes(image.data[:3]) == b"\x01\x02\x03"
    K = camera.intrinsics()
    info = cv.camera_info_msg(K, camera.width, camera.height, 7, "camera_optical")
    assert np.allclose(np.reshape(info.k, (3, 3)), K) and info.p[3] == 0.0
    T = camera.world_from_camera()
    pose = cv.camera_pose_msg(T, 0, "world").pose
    # The optical axis (camera z) points straight down: quaternion of a 180 deg turn about x'.
    qx, qy, qz, qw = (pose.orientation.x, pose.orientation.y, pose.orientation.z,
                      pose.orientation.w)
    R = np.array([[1 - 2 * (qy**2 + qz**2), 2 * (qx * qy - qz * qw), 2 * (qx * qz + qy * qw)],
                  [2 * (qx * qy + qz * qw), 1 - 2 * (qx**2 + qz**2), 2 * (qy * qz - qx * qw)],
                  [2 * (qx * qz - qy * qw), 2 * (qy * qz + qx * qw), 1 - 2 * (qx**2 + qy**2)]])
    assert np.allclose(R, T[:3, :3], atol=1e-9)


def test_sim_safety_message_carries_tick_and_episode_truth():
    from hrc_sim.core.safety import SafetyStats

    episode = SafetyStats(contact_ticks=5, contact_events=2, min_distance=-0.004)
    msg = cv.sim_safety_msg(3, 0.125, episode, 2_533_333_333, "world")
    assert msg.header.stamp == Time(sec=2, nanosec=533_333_333)
    assert msg.header.frame_id == "world"
    assert (msg.tick_contacts, msg.episode_contacts, msg.episode_contact_ticks) == (3, 2, 5)
    assert msg.tick_min_distance == 0.125 and msg.episode_min_distance == -0.004
    # Nothing within the distance horizon, and no tick yet: inf travels as inf.
    far = cv.sim_safety_msg(0, math.inf, SafetyStats(), 0, "world")
    assert far.tick_contacts == far.episode_contacts == far.episode_contact_ticks == 0
    assert math.isinf(far.tick_min_distance) and math.isinf(far.episode_min_distance)


def test_refilled_messages_equal_messages_built_anew():
    from geometry_msgs.msg import Pose, Quaternion

    from hrc_interfaces.msg import ArmCapsule, HumanArms, TaskObject, TaskObjectArray

    scene = default_cell()
    arms_buffer, tasks_buffer = cv.HumanArmsBuffer("world"), cv.TasksBuffer("world")
    for k, hands in enumerate(([[0.4, -0.1], [0.6, 0.2]], [[0.7, -0.3], [0.5, 0.0]])):
        state = arms_state(np.array(hands), scene, stamp=k)
        expected = HumanArms(header=cv.header(k * 10**9 + 7, "world"), source=0, capsules=[
            ArmCapsule(side=int(c.side), kind=int(c.kind), start=cv._point(c.start),
                       end=cv._point(c.end), radius=float(c.radius)) for c in state.capsules])
        assert arms_buffer.fill(state, k * 10**9 + 7) == expected
    for blocks in ([Block(3, [0.5, 0.1, 0.025], yaw=0.3), Block(4, [0.0, -0.55, 0.035],
                                                               state=BlockState.IN_BIN)],
                   [Block(9, [0.45, -0.2, 0.025], yaw=-1.2, state=BlockState.HELD)], []):
        expected = TaskObjectArray(header=cv.header(10, "world"), objects=[
            TaskObject(id=b.id, state=int(b.state), pose=Pose(
                position=cv._point(b.position),
                orientation=Quaternion(z=math.sin(b.yaw / 2), w=math.cos(b.yaw / 2))))
            for b in blocks])
        assert tasks_buffer.fill(blocks, 10) == expected


def test_raw_pose_key_changes_whenever_the_task_list_key_does():
    from hrc_sim.core.world import World

    with World() as world:
        world.reset(5)  # the blocks settle for the first ticks
        previous = None
        changes = 0
        for _ in range(45):
            world.step_control_period()
            poses, blocks = world.block_poses(), world.all_blocks()
            assert [(i, s, tuple(p)) for i, s, p, _ in poses] == [
                (b.id, b.state, tuple(b.position)) for b in blocks]
            keys = (cv.block_poses_key(poses), cv.task_list_key(blocks))
            if previous is not None and keys[0] == previous[0]:
                assert keys[1] == previous[1]
            changes += previous is not None and keys[1] != previous[1]
            previous = keys
        assert changes > 0  # settling blocks: the test saw task list changes


def test_unchecked_trajectory_parse_gives_the_checked_arrays():
    msg = JointTrajectory(joint_names=list(reversed(ARM_JOINT_NAMES)),
                          points=[point(Q_HOME[::-1], 0.5, [0.1] * 7),
                                  point(Q_HOME[::-1] + 0.1, 1.0, [0.0] * 7)])
    checked, unchecked = cv.trajectory_from_msg(msg), cv.trajectory_from_msg(msg, False)
    assert checked[0] == unchecked[0]
    for a, b in zip(checked[1:], unchecked[1:], strict=True):
        np.testing.assert_array_equal(a, b)
