"""Pure message <-> core conversions for the sim node (no node, no side effects).

Stamps are integer nanoseconds of sim time (what the sim publishes on /clock). Poses and
points are in the frame ``frame_id`` (the robot base / world frame), metres.
"""

from __future__ import annotations

import array
import math

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Pose, PoseStamped
from hrc_domain.panda import ARM_JOINT_NAMES, FINGER_JOINT_NAMES, Q_MAX, Q_MIN
from hrc_domain.scene import SceneConfig
from hrc_domain.skeleton import LAYOUT_BODY_18
from hrc_domain.types import Block, BlockState, CapsuleKind, HumanArmsState
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_msgs.msg import ColorRGBA, Header
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import Marker, MarkerArray

from hrc_interfaces.msg import (
    ArmCapsule,
    HumanArms,
    SimSafety,
    Skeleton,
    TaskObject,
    TaskObjectArray,
)

from ..core.arms import segment_pose
from ..core.bodies import BIN_WALL
from ..core.safety import SafetyStats
from ..core.trajectory import validate_waypoints

NANO = 1_000_000_000


# ------------------------------------------------------------------------------------ time
def time_msg(stamp_ns: int) -> Time:
    return Time(sec=int(stamp_ns // NANO), nanosec=int(stamp_ns % NANO))


def time_ns(stamp: Time) -> int:
    return int(stamp.sec) * NANO + int(stamp.nanosec)


def header(stamp_ns: int, frame_id: str) -> Header:
    return Header(stamp=time_msg(stamp_ns), frame_id=frame_id)


def clock_msg(stamp_ns: int) -> Clock:
    return Clock(clock=time_msg(stamp_ns))


# ---------------------------------------------------------------------------------- robot
class JointStateBuffer:
    """One JointState of panda_joint1..7 and both fingers, refilled every tick (the names and
    the message are built once; rclpy copies the message when it is published)."""

    def __init__(self) -> None:
        self.msg = JointState(name=list(ARM_JOINT_NAMES + FINGER_JOINT_NAMES))
        self._position = np.zeros(9)
        self._velocity = np.zeros(9)

    def fill(self, stamp_ns: int, q, qd, fingers, finger_velocities) -> JointState:
        """The message for this tick (rad, rad/s; fingers m, m/s)."""
        self._position[:7], self._position[7:] = q, fingers
        self._velocity[:7], self._velocity[7:] = qd, finger_velocities
        msg = self.msg
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(stamp_ns), NANO)
        msg.position = array.array("d", self._position.tobytes())
        msg.velocity = array.array("d", self._velocity.tobytes())
        return msg


def trajectory_from_msg(msg: JointTrajectory, validate: bool = True):
    """Validated (start stamp ns or None, times (N,), positions (N, 7), velocities or None).

    Joint names must be the seven arm joints in any order (columns are reordered to
    panda_joint1..7). Velocities are used only when every point carries all seven. A zero
    header stamp means "start on receipt" (returned as None). Raises ValueError.
    ``validate=False`` leaves the waypoint checks (finite, increasing, within the limits) to
    ``World.follow_trajectory``, which runs the same ones before it changes anything.
    """
    names = list(msg.joint_names)
    if sorted(names) != sorted(ARM_JOINT_NAMES) or len(names) != len(set(names)):
        raise ValueError(f"joint_names must be the 7 arm joints {list(ARM_JOINT_NAMES)}, "
                         f"got {names}")
    order = [names.index(name) for name in ARM_JOINT_NAMES]
    times, positions, velocities = [], [], []
    for k, point in enumerate(msg.points):
        if len(point.positions) != 7:
            raise ValueError(f"point {k} has {len(point.positions)} positions, expected 7")
        if len(point.velocities) not in (0, 7):
            raise ValueError(f"point {k} has {len(point.velocities)} velocities, expected 0 or 7")
        times.append(time_ns(point.time_from_start) / NANO)
        positions.append(np.asarray(point.positions, dtype=float)[order])
        velocities.append(np.asarray(point.velocities, dtype=float)[order]
                          if len(point.velocities) == 7 else None)
    stamp = time_ns(msg.header.stamp)
    start = None if stamp == 0 else stamp
    if not times:
        return start, np.zeros(0), np.zeros((0, 7)), None
    velocities = velocities if all(v is not None for v in velocities) else None
    if not validate:
        return (start, np.array(times), np.array(positions),
                None if velocities is None else np.array(velocities))
    times_a, positions_a, velocities_a = validate_waypoints(
        times, positions, velocities, q_min=Q_MIN, q_max=Q_MAX)
    return start, times_a, positions_a, velocities_a


# --------------------------------------------------------------------------------- humans
class HumanArmsBuffer:
    """One HumanArms (ground truth), refilled every tick: the header, the capsules and their
    points are built once and their fields overwritten (building 4 capsules with 8 points per
    tick costs about ten times the refill; rclpy copies the message when it is published)."""

    def __init__(self, frame_id: str) -> None:
        self.msg = HumanArms(header=header(0, frame_id), source=HumanArms.SOURCE_GROUND_TRUTH)

    def fill(self, arms: HumanArmsState, stamp_ns: int) -> HumanArms:
        """The message of ``arms`` (metres) stamped ``stamp_ns``, from the state's `arrays`
        and `layout` (the World's per-tick state then builds no Capsules)."""
        msg = self.msg
        starts, ends, radii = arms.arrays()
        layout = arms.layout()
        if len(msg.capsules) != len(layout):
            msg.capsules = [ArmCapsule() for _ in layout]
        for out, (side, kind), (sx, sy, sz), (ex, ey, ez), radius in zip(
                msg.capsules, layout, starts.tolist(), ends.tolist(), radii.tolist(),
                strict=True):
            out.side, out.kind, out.radius = int(side), int(kind), radius
            start, end = out.start, out.end
            start.x, start.y, start.z = sx, sy, sz
            end.x, end.y, end.z = ex, ey, ez
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(stamp_ns), NANO)
        return msg


def human_arms_msg(arms: HumanArmsState, stamp_ns: int, frame_id: str) -> HumanArms:
    """HumanArms (ground truth) from the core state; the stamp is passed explicitly."""
    return HumanArmsBuffer(frame_id).fill(arms, stamp_ns)


def skeleton_msg(keypoints: np.ndarray, confidences: np.ndarray, stamp_ns: int,
                 frame_id: str) -> Skeleton:
    """ZED BODY_18 Skeleton from (18, 3) keypoints (m) and (18,) confidences in [0, 1]."""
    return Skeleton(header=header(stamp_ns, frame_id), layout=LAYOUT_BODY_18,
                    keypoints=[_point(k) for k in keypoints],
                    confidences=[float(c) for c in confidences])


# --------------------------------------------------------------------------------- safety
def sim_safety_msg(tick_contacts: int, tick_min_distance: float, episode: SafetyStats,
                   stamp_ns: int, frame_id: str) -> SimSafety:
    """SimSafety of one tick: ``World.contacts_this_step()``, ``World.min_human_distance()``
    (metres, inf beyond the horizon) and the episode's ``World.safety`` accumulators."""
    return SimSafetyBuffer(frame_id).fill(tick_contacts, tick_min_distance, episode, stamp_ns)


class SimSafetyBuffer:
    """One SimSafety refilled in place every tick (header and message built once)."""

    def __init__(self, frame_id: str) -> None:
        self.msg = SimSafety(header=header(0, frame_id))

    def fill(self, tick_contacts: int, tick_min_distance: float, episode: SafetyStats,
             stamp_ns: int) -> SimSafety:
        msg = self.msg
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(stamp_ns), NANO)
        msg.tick_contacts = int(tick_contacts)
        msg.episode_contacts = int(episode.contact_events)
        msg.episode_contact_ticks = int(episode.contact_ticks)
        msg.tick_min_distance = float(tick_min_distance)
        msg.episode_min_distance = float(episode.min_distance)
        return msg


# --------------------------------------------------------------------------------- blocks
def task_object(block: Block) -> TaskObject:
    return TaskObject(id=int(block.id), pose=_pose(block.position, _yaw_quaternion(block.yaw)),
                      state=int(block.state))


def task_list_key(blocks: list[Block]) -> tuple:
    """What a task list says that its consumers act on: every block's id and state, and the
    pose of each block on the table (a held block moves with the hand and a dropped one falls
    into the bin: their poses are not the task list's news). Equal keys, same news."""
    return tuple((b.id, int(b.state), tuple(b.position.tolist()), b.yaw)
                 if b.state == BlockState.ON_TABLE else (b.id, int(b.state)) for b in blocks)


def block_poses_key(poses) -> tuple:
    """`task_list_key` of ``World.block_poses()`` (raw poses, quaternions for yaws): equal
    raw keys mean equal task list keys (a yaw is a function of its quaternion), so a tick
    whose raw key is unchanged needs no Blocks built to know its task list is not news."""
    return tuple((block_id, int(state), position, orientation)
                 if state == BlockState.ON_TABLE else (block_id, int(state))
                 for block_id, state, position, orientation in poses)


def tasks_msg(blocks: list[Block], stamp_ns: int, frame_id: str) -> TaskObjectArray:
    return TasksBuffer(frame_id).fill(blocks, stamp_ns)


class TasksBuffer:
    """One TaskObjectArray refilled in place: its objects (a pose each) are built once per
    number of blocks and overwritten (building a dozen poses costs about five times the
    refill; rclpy copies the message when it is published)."""

    def __init__(self, frame_id: str) -> None:
        self.msg = TaskObjectArray(header=header(0, frame_id))

    def fill(self, blocks: list[Block], stamp_ns: int) -> TaskObjectArray:
        msg = self.msg
        if len(msg.objects) != len(blocks):
            msg.objects = [TaskObject() for _ in blocks]
        for out, block in zip(msg.objects, blocks):
            out.id, out.state = int(block.id), int(block.state)
            position, orientation = out.pose.position, out.pose.orientation
            position.x, position.y, position.z = block.position.tolist()
            orientation.x, orientation.y, orientation.z, orientation.w = _yaw_quaternion(
                block.yaw)
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(stamp_ns), NANO)
        return msg


# --------------------------------------------------------------------------------- camera
def image_msg(rgb: np.ndarray, stamp_ns: int, frame_id: str) -> Image:
    """sensor_msgs/Image, encoding rgb8, from an (H, W, 3) uint8 array."""
    height, width = rgb.shape[:2]
    return Image(header=header(stamp_ns, frame_id), height=height, width=width,
                 encoding="rgb8", is_bigendian=0, step=3 * width,
                 data=np.ascontiguousarray(rgb, dtype=np.uint8).tobytes())


def camera_info_msg(K: np.ndarray, width: int, height: int, stamp_ns: int,
                    frame_id: str) -> CameraInfo:
    """Ideal pinhole CameraInfo (no distortion) for the (3, 3) intrinsics K."""
    K = np.asarray(K, dtype=float)
    projection = np.hstack([K, np.zeros((3, 1))])
    return CameraInfo(header=header(stamp_ns, frame_id), width=int(width), height=int(height),
                      distortion_model="plumb_bob", d=[0.0] * 5,
                      k=[float(v) for v in K.ravel()],
                      r=[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
                      p=[float(v) for v in projection.ravel()])


def camera_pose_msg(T_world_camera: np.ndarray, stamp_ns: int, frame_id: str) -> PoseStamped:
    """The camera's optical frame (OpenCV: x right, y down, z forward) in ``frame_id``."""
    T = np.asarray(T_world_camera, dtype=float)
    return PoseStamped(header=header(stamp_ns, frame_id),
                       pose=_pose(T[:3, 3], _matrix_quaternion(T[:3, :3])))


# -------------------------------------------------------------------------------- markers
_COLOURS = {
    "table": (0.80, 0.72, 0.60, 1.0), "bin": (0.55, 0.35, 0.18, 1.0),
    "arm": (0.20, 0.35, 0.90, 0.8), BlockState.ON_TABLE: (0.24, 0.67, 0.27, 1.0),
    BlockState.HELD: (0.95, 0.75, 0.10, 1.0), BlockState.IN_BIN: (0.5, 0.5, 0.5, 1.0),
}


def scene_markers(scene: SceneConfig, blocks: list[Block], arms: HumanArmsState,
                  stamp_ns: int, frame_id: str, clear_first: bool = False) -> MarkerArray:
    """RViz markers: table, bin walls, blocks (colour by state), arms (cylinder + sphere)."""
    markers: list[Marker] = []
    head = header(stamp_ns, frame_id)
    if clear_first:
        markers.append(Marker(header=head, action=Marker.DELETEALL))

    def add(ns, marker_id, kind, position, orientation, scale, colour):
        markers.append(Marker(
            header=head, ns=ns, id=marker_id, type=kind, action=Marker.ADD,
            pose=_pose(position, orientation), scale=_vector3(scale),
            color=ColorRGBA(r=colour[0], g=colour[1], b=colour[2], a=colour[3])))

    identity = (0.0, 0.0, 0.0, 1.0)
    add("table", 0, Marker.CUBE, scene.table_center, identity, scene.table_size,
        _COLOURS["table"])
    sx, sy, height = scene.bin_size
    bx, by = scene.bin_center
    t = BIN_WALL
    walls = [((bx, by, t / 2), (sx, sy, t)),
             ((bx + sx / 2 - t / 2, by, height / 2), (t, sy, height)),
             ((bx - sx / 2 + t / 2, by, height / 2), (t, sy, height)),
             ((bx, by + sy / 2 - t / 2, height / 2), (sx, t, height)),
             ((bx, by - sy / 2 + t / 2, height / 2), (sx, t, height))]
    for k, (centre, size) in enumerate(walls):
        add("bin", k, Marker.CUBE, centre, identity, size, _COLOURS["bin"])
    for block in blocks:
        add("blocks", block.id, Marker.CUBE, block.position, _yaw_quaternion(block.yaw),
            (scene.block_size,) * 3, _COLOURS[block.state])
    for k, capsule in enumerate(arms.capsules):
        diameter = 2 * capsule.radius
        if capsule.kind == CapsuleKind.CYLINDER:
            centre, quaternion = segment_pose(capsule.start, capsule.end)
            length = float(np.linalg.norm(capsule.end - capsule.start))
            add("arms", k, Marker.CYLINDER, centre, quaternion, (diameter, diameter, length),
                _COLOURS["arm"])
        else:
            add("arms", k, Marker.SPHERE, capsule.start, identity, (diameter,) * 3,
                _COLOURS["arm"])
    return MarkerArray(markers=markers)


# -------------------------------------------------------------------------------- helpers
def _point(v) -> Point:
    return Point(x=float(v[0]), y=float(v[1]), z=float(v[2]))


def _vector3(v):
    from geometry_msgs.msg import Vector3

    return Vector3(x=float(v[0]), y=float(v[1]), z=float(v[2]))


def _pose(position, quaternion) -> Pose:
    pose = Pose()
    pose.position = _point(position)
    pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w = (
        float(q) for q in quaternion)
    return pose


def _yaw_quaternion(yaw: float) -> tuple[float, float, float, float]:
    return (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))


def _matrix_quaternion(R: np.ndarray) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a rotation matrix (Shepperd's method, numerically stable)."""
    trace = np.trace(R)
    if trace > 0:
        s = 2.0 * math.sqrt(trace + 1.0)
        return ((R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s,
                0.25 * s)
    i = int(np.argmax(np.diag(R)))
    j, k = (i + 1) % 3, (i + 2) % 3
    s = 2.0 * math.sqrt(1.0 + R[i, i] - R[j, j] - R[k, k])
    q = [0.0, 0.0, 0.0]
    q[i] = 0.25 * s
    q[j] = (R[j, i] + R[i, j]) / s
    q[k] = (R[k, i] + R[i, k]) / s
    return (q[0], q[1], q[2], (R[k, j] - R[j, k]) / s)
