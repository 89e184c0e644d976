"""Message <-> core conversions of the motion server: pure functions, no node state.

Every ``*_from_msg`` validates and raises ValueError with a message saying what is wrong, so a
node can drop the message with a throttled warning (topics) or reject the goal (actions).
"""

from __future__ import annotations

import array
import math

import numpy as np
from builtin_interfaces.msg import Duration
from geometry_msgs.msg import Point
from hrc_domain.panda import ARM_JOINT_NAMES
from hrc_domain.types import Block, BlockState
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
from visualization_msgs.msg import Marker, MarkerArray

from hrc_interfaces.action import ExecuteTask, StandBy
from hrc_interfaces.msg import TaskObjectArray

from ..core.executor import ExecutorConfig, MoveResult
from ..core.pick_and_drop import TaskResult
from ..core.stack import MotionStackConfig

BLOCK_STATES = frozenset(int(s) for s in BlockState)


def stack_config_from_parameters(value: dict) -> MotionStackConfig:
    """The motion server's parameter values (name -> value) -> its motion stack config."""
    executor_config = ExecutorConfig(
        strategy=value["strategy"], lookahead=int(value["lookahead"]),
        replan_period=int(value["replan_period"]),
        max_obstacle_age=float(value["max_obstacle_age"]),
        max_duration=float(value["max_duration"]), speed_scale=float(value["speed_scale"]),
        latency_charge=value["latency_charge"], fixed_latency=float(value["fixed_latency"]),
        retreat=bool(value["retreat"]), retreat_margin=float(value["retreat_margin"]),
        retreat_horizon=float(value["retreat_horizon"]),
        rejoin_patience=int(value["rejoin_patience"]),
        predict_arms=bool(value["predict_arms"]),
        max_human_speed=float(value["max_human_speed"]))
    return MotionStackConfig(
        planner=value["planner"], planning_time=float(value["planning_time"]),
        planning_iterations=int(value["planning_iterations"]),
        inflation=float(value["inflation"]), seed=int(value["seed"]),
        executor=executor_config)


def duration_msg(seconds: float) -> Duration:
    """Seconds (>= 0) -> builtin_interfaces/Duration."""
    nanoseconds = int(round(seconds * 1e9))
    return Duration(sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000)


def _vec(point) -> np.ndarray:
    return np.array([point.x, point.y, point.z], dtype=float)


def check_frame(frame_id: str, expected: str, what: str) -> None:
    """Raise ValueError when ``frame_id`` is set and is not ``expected`` (empty = unset)."""
    if frame_id and frame_id != expected:
        raise ValueError(f"{what} in frame '{frame_id}', expected '{expected}' (the robot "
                         "base frame: transform them first)")


def arm_positions_from_joint_state(msg: JointState) -> np.ndarray:
    """(7,) panda_joint1..7 positions (radians) from a JointState, by name.

    Raises ValueError when a joint is missing, sizes disagree or a value is not finite.
    """
    return JointStateReader().arm_positions(msg)


class JointStateReader:
    """`arm_positions_from_joint_state` for a stream of JointStates: the column of each arm
    joint is looked up again only when the names differ from the previous message's (a
    driver sends the same names every time)."""

    def __init__(self) -> None:
        self._names: list[str] | None = None
        self._columns: list[int] = []

    def arm_positions(self, msg: JointState) -> np.ndarray:
        names = msg.name
        if len(names) != len(msg.position):
            raise ValueError(f"JointState has {len(names)} names but {len(msg.position)} "
                             "positions")
        if names != self._names:
            index = {name: i for i, name in enumerate(names)}
            missing = [name for name in ARM_JOINT_NAMES if name not in index]
            if missing:
                raise ValueError(f"JointState lacks joints {missing}")
            self._names, self._columns = list(names), [index[name] for name in ARM_JOINT_NAMES]
        q = np.asarray(msg.position, dtype=float)[self._columns]
        if not np.isfinite(q).all():
            raise ValueError("JointState arm positions contain NaN or inf")
        return q


def blocks_from_msg(msg: TaskObjectArray) -> dict[int, Block]:
    """TaskObjectArray -> {id: Block} (yaw from the pose quaternion). Raises ValueError."""
    blocks: dict[int, Block] = {}
    for obj in msg.objects:
        position = _vec(obj.pose.position)
        q = obj.pose.orientation
        quaternion = np.array([q.x, q.y, q.z, q.w], dtype=float)
        if not (np.all(np.isfinite(position)) and np.all(np.isfinite(quaternion))):
            raise ValueError(f"task object {obj.id} has a non-finite pose")
        # The yaw formula takes the quaternion as given (publishers send unit ones); a zero
        # quaternion is no rotation at all.
        if not np.linalg.norm(quaternion) > 1e-6:
            raise ValueError(f"task object {obj.id} has a zero orientation quaternion")
        yaw = math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))
        if not math.isfinite(yaw):  # huge components overflow to NaN
            raise ValueError(f"task object {obj.id} has a non-finite pose")
        if int(obj.id) in blocks:
            raise ValueError(f"task id {obj.id} appears more than once")
        if obj.state not in BLOCK_STATES:
            raise ValueError(f"task object {obj.id} has unknown state {obj.state} "
                             f"(ON_TABLE=0, HELD=1, IN_BIN=2)")
        blocks[int(obj.id)] = Block(int(obj.id), position, yaw, obj.state)
    return blocks


def target_from_goal(goal: ExecuteTask.Goal) -> np.ndarray:
    """(3,) grasp target of an ExecuteTask goal, metres (may be non-finite: caller checks)."""
    return _vec(goal.target)


def trajectory_msg(q_target: np.ndarray, time_from_start: float) -> JointTrajectory:
    """One-point JointTrajectory reaching the (7,) target after ``time_from_start`` seconds.

    The header stamp stays zero: JointTrajectoryController semantics then start it on receipt.
    """
    point = JointTrajectoryPoint(positions=[float(v) for v in q_target],
                                 time_from_start=duration_msg(time_from_start))
    return JointTrajectory(joint_names=list(ARM_JOINT_NAMES), points=[point])


class TrajectoryBuffer:
    """`trajectory_msg` for a fixed ``time_from_start``, refilled per command: the joint names,
    the point and the Duration are built once (rclpy copies the message when publishing)."""

    def __init__(self, time_from_start: float) -> None:
        self.msg = trajectory_msg(np.zeros(7), time_from_start)
        self._point = self.msg.points[0]

    def fill(self, q_target: np.ndarray) -> JointTrajectory:
        self._point.positions = array.array("d", np.asarray(q_target, dtype=float).tobytes())
        return self.msg


def path_markers(ee_points: np.ndarray, frame_id: str, stamp, replanned: bool) -> MarkerArray:
    """The (N, 3) end-effector path (metres) as one LINE_STRIP marker (ns "motion_path").

    Green while following, orange right after a replan; an empty path deletes the marker.
    """
    marker = Marker()
    marker.header.frame_id = frame_id
    marker.header.stamp = stamp
    marker.ns = "motion_path"
    marker.id = 0
    if len(ee_points) < 2:
        marker.action = Marker.DELETE
        return MarkerArray(markers=[marker])
    marker.type = Marker.LINE_STRIP
    marker.action = Marker.ADD
    marker.pose.orientation.w = 1.0
    marker.scale.x = 0.01
    marker.color.a = 1.0
    marker.color.r, marker.color.g, marker.color.b = (1.0, 0.5, 0.0) if replanned else (
        0.1, 0.9, 0.2)
    marker.points = [Point(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in ee_points]
    return MarkerArray(markers=[marker])


def result_msg(result: TaskResult) -> ExecuteTask.Result:
    """TaskResult -> ExecuteTask.Result (min_distance inf is sent as a large finite 1e9)."""
    min_distance = result.min_distance if math.isfinite(result.min_distance) else 1e9
    return ExecuteTask.Result(
        success=result.success, goal_collision=result.goal_collision,
        replans=int(result.replans), ee_path_length=float(result.ee_path_length),
        duration=float(result.duration), min_distance=float(min_distance),
        contacts=int(result.contacts), message=result.message)


# Message prefix of a result aborted because the robot (driver or sim) stopped answering (for
# people reading logs; clients look at the result's ``fault`` flag).
ROBOT_FAULT_PREFIX = "robot not responding"


def robot_fault_msg(reason: str) -> ExecuteTask.Result:
    """The result of a task aborted because the robot stopped answering (``fault`` set)."""
    result = rejection_msg(f"{ROBOT_FAULT_PREFIX}: {reason}")
    result.fault = True
    return result


def is_robot_fault(result: ExecuteTask.Result) -> bool:
    """True for a failed result whose ``fault`` flag says the robot stopped answering."""
    return not result.success and bool(result.fault)


def rejection_msg(message: str) -> ExecuteTask.Result:
    """An ExecuteTask.Result for a goal refused before the robot moved."""
    return ExecuteTask.Result(success=False, goal_collision=False, replans=0,
                              ee_path_length=0.0, duration=0.0, min_distance=1e9, contacts=0,
                              message=message)


def stand_by_duration_error(duration: float, max_duration: float) -> str:
    """Why a StandBy goal's ``duration`` (robot s) cannot be stood ("" if it can)."""
    if not math.isfinite(duration):
        return f"stand-by duration must be finite, got {duration}"
    if not 0.0 <= duration <= max_duration:
        return (f"stand-by duration must be in [0, {max_duration:g}] s (max_stand_by), "
                f"got {duration:g}")
    return ""


def stand_by_result_msg(result: MoveResult) -> StandBy.Result:
    """The executor's stand-by MoveResult -> StandBy.Result (min_distance inf is sent as 1e9,
    as in ExecuteTask results)."""
    min_distance = result.min_distance if math.isfinite(result.min_distance) else 1e9
    return StandBy.Result(
        success=bool(result.success), fault=False, message=result.message,
        ticks=int(result.ticks), retreat_ticks=int(result.retreat_ticks),
        min_distance=float(min_distance), contacts=int(result.contacts))


def stand_by_rejection_msg(message: str, fault: bool = False) -> StandBy.Result:
    """A StandBy.Result for a goal refused before the robot stood (``fault``: because the
    robot stopped answering; the message then starts with ROBOT_FAULT_PREFIX)."""
    if fault:
        message = f"{ROBOT_FAULT_PREFIX}: {message}"
    return StandBy.Result(success=False, fault=fault, message=message, ticks=0,
                          retreat_ticks=0, min_distance=1e9, contacts=0)
