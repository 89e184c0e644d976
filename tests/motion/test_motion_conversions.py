"""hrc_motion.ros.conversions on hand-built messages: values, frames and validation errors."""

from __future__ import annotations

import math

import numpy as np
import pytest
from geometry_msgs.msg import Point
from hrc_domain.panda import ARM_JOINT_NAMES, FINGER_JOINT_NAMES
from hrc_domain.ros.conversions import human_arms_from_msg
from hrc_domain.types import CapsuleKind, Side
from hrc_motion.core.pick_and_drop import TaskResult
from hrc_motion.ros import conversions
from sensor_msgs.msg import JointState
from visualization_msgs.msg import Marker

from hrc_interfaces.msg import ArmCapsule, HumanArms, TaskObject, TaskObjectArray


def joint_state(names, positions) -> JointState:
    return JointState(name=list(names), position=[float(v) for v in positions])


def test_joint_state_is_read_by_name_in_any_order():
    names = list(reversed(ARM_JOINT_NAMES)) + list(FINGER_JOINT_NAMES)
    q = conversions.arm_positions_from_joint_state(
        joint_state(names, [7, 6, 5, 4, 3, 2, 1, 0.04, 0.04]))
    np.testing.assert_array_equal(q, [1, 2, 3, 4, 5, 6, 7])


@pytest.mark.parametrize("names, positions, reason", [
    (ARM_JOINT_NAMES[:6], [0.0] * 6, "lacks"),
    (ARM_JOINT_NAMES, [0.0] * 6, "names but"),
    (ARM_JOINT_NAMES, [0.0] * 6 + [math.nan], "NaN"),
])
def test_bad_joint_states_raise(names, positions, reason):
    with pytest.raises(ValueError, match=reason):
        conversions.arm_positions_from_joint_state(joint_state(names, positions))


def arm_msg(radius=0.06, x=0.5) -> HumanArms:
    msg = HumanArms()
    msg.header.stamp.sec, msg.header.stamp.nanosec = 3, 500_000_000
    msg.capsules = [
        ArmCapsule(side=ArmCapsule.SIDE_LEFT, kind=ArmCapsule.KIND_CYLINDER,
                   start=Point(x=x + 0.3, y=0.0, z=0.1), end=Point(x=x, y=0.0, z=0.1),
                   radius=0.045),
        ArmCapsule(side=ArmCapsule.SIDE_LEFT, kind=ArmCapsule.KIND_SPHERE,
                   start=Point(x=x, y=0.0, z=0.1), end=Point(x=x, y=0.0, z=0.1), radius=radius),
    ]
    return msg


def test_human_arms_round_values():
    arms = human_arms_from_msg(arm_msg())
    assert arms.stamp == pytest.approx(3.5)
    assert [(c.side, c.kind) for c in arms.capsules] == [(Side.LEFT, CapsuleKind.CYLINDER),
                                                         (Side.LEFT, CapsuleKind.SPHERE)]
    np.testing.assert_allclose(arms.capsules[0].start, [0.8, 0.0, 0.1])
    assert arms.capsules[1].radius == pytest.approx(0.06)


@pytest.mark.parametrize("msg", [arm_msg(radius=-1.0), arm_msg(x=math.inf),
                                 arm_msg(radius=math.nan)])
def test_bad_human_arms_raise(msg):
    with pytest.raises(ValueError):
        human_arms_from_msg(msg)


def test_unknown_capsule_kind_raises():
    msg = arm_msg()
    msg.capsules[0].kind = 7
    with pytest.raises(ValueError, match="capsule 0"):
        human_arms_from_msg(msg)


def test_blocks_carry_yaw_from_the_quaternion():
    obj = TaskObject(id=4, state=TaskObject.STATE_ON_TABLE)
    obj.pose.position.x, obj.pose.position.y, obj.pose.position.z = 0.5, 0.1, 0.025
    obj.pose.orientation.z, obj.pose.orientation.w = math.sin(0.2), math.cos(0.2)
    blocks = conversions.blocks_from_msg(TaskObjectArray(objects=[obj]))
    assert list(blocks) == [4]
    assert blocks[4].yaw == pytest.approx(0.4)
    np.testing.assert_allclose(blocks[4].position, [0.5, 0.1, 0.025])


def test_trajectory_has_one_point_one_period_ahead():
    msg = conversions.trajectory_msg(np.arange(7.0), 1 / 30)
    assert list(msg.joint_names) == list(ARM_JOINT_NAMES)
    assert len(msg.points) == 1
    assert list(msg.points[0].positions) == list(np.arange(7.0))
    duration = msg.points[0].time_from_start
    assert duration.sec == 0 and duration.nanosec == pytest.approx(33_333_333, abs=1)
    assert msg.header.stamp.sec == 0 and msg.header.stamp.nanosec == 0  # start on receipt


def test_path_markers_line_strip_and_delete():
    stamp = JointState().header.stamp
    markers = conversions.path_markers(np.array([[0, 0, 0], [1, 0, 0.5]]), "world", stamp, False)
    assert markers.markers[0].type == Marker.LINE_STRIP
    assert [p.z for p in markers.markers[0].points] == [0.0, 0.5]
    empty = conversions.path_markers(np.empty((0, 3)), "world", stamp, False)
    assert empty.markers[0].action == Marker.DELETE


def test_result_message_fields():
    result = TaskResult(task_id=3, success=False, goal_collision=True, replans=4,
                        planning_failures=1, ee_path_length=1.25, duration=2.5,
                        min_distance=math.inf, contacts=0, failed_phase="approach",
                        message="approach: goal occupied by a human arm")
    msg = conversions.result_msg(result)
    assert (msg.success, msg.goal_collision, msg.replans, msg.contacts) == (False, True, 4, 0)
    assert msg.ee_path_length == 1.25 and msg.duration == 2.5
    assert math.isfinite(msg.min_distance)
    assert msg.message == "approach: goal occupied by a human arm"


def test_joint_state_reader_follows_a_change_of_names():
    reader = conversions.JointStateReader()
    names = list(ARM_JOINT_NAMES) + list(FINGER_JOINT_NAMES)
    values = [1, 2, 3, 4, 5, 6, 7, 0.04, 0.04]
    np.testing.assert_array_equal(reader.arm_positions(joint_state(names, values)), values[:7])
    np.testing.assert_array_equal(reader.arm_positions(joint_state(names[::-1], values[::-1])),
                                  values[:7])
    with pytest.raises(ValueError, match="lacks"):
        reader.arm_positions(joint_state(names[1:], values[1:]))
    np.testing.assert_array_equal(reader.arm_positions(joint_state(names, values)), values[:7])
