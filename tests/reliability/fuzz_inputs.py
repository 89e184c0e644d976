"""Hypothesis strategies for bad input on every interface of the graph, and a distinct-input tally.

Each ``bad_*`` strategy draws a message (or request/goal) that the receiving node MUST refuse:
a valid message with one (or more) fields broken — NaN, inf, huge or negative values, empty or
over-long arrays, wrong joint names, unknown ids, enum values and strings, wrong frames. The
``any_*`` strategies draw arbitrary messages (valid or not): for those the contract is only
"refused with a clear error, or accepted as a valid value" — never another exception.

``Tally`` counts distinct inputs per interface (by the message's repr), so a test can assert and
print how many different inputs it really tried (hypothesis repeats and shrinks examples).
"""

from __future__ import annotations

import math
from collections import defaultdict

from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import Point, Pose, Quaternion
from hrc_domain.panda import ARM_JOINT_NAMES, FINGER_JOINT_NAMES, Q_HOME
from hrc_domain.skeleton import BODY_18_NAMES, LAYOUT_BODY_18
from hypothesis import strategies as st
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_msgs.msg import Header
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from hrc_interfaces.action import ExecuteTask, StandBy
from hrc_interfaces.msg import (
    ArmCapsule,
    HumanArms,
    SimSafety,
    Skeleton,
    TaskObject,
    TaskObjectArray,
)
from hrc_interfaces.srv import GripperCommand, ResetEpisode

NAN, INF = math.nan, math.inf
HUGE = (1e300, -1e300, 1e20, -1e20, 1.7976931348623157e308, -1.7976931348623157e308)
# Never finite: what every numeric field must refuse.
non_finite = st.sampled_from((NAN, INF, -INF))
# Finite but absurd for a position, angle or duration.
huge = st.sampled_from(HUGE) | st.floats(1e6, 1e300) | st.floats(-1e300, -1e6)
negative = st.floats(-1e6, -1e-9)
# Any double, the specials well represented.
any_float = non_finite | huge | st.floats(allow_nan=True, allow_infinity=True) | st.floats(-2, 2)
wrong_names = st.text(alphabet="abcdefghijklmnopqrstuvwxyz_0123456789", max_size=24)


class Tally:
    """Distinct inputs tried, per interface name."""

    def __init__(self) -> None:
        self.seen: dict[str, set[str]] = defaultdict(set)

    def add(self, interface: str, value) -> None:
        self.seen[interface].add(repr(value))

    def count(self, interface: str) -> int:
        return len(self.seen[interface])

    def table(self) -> str:
        rows = [f"| `{name}` | {len(values)} |" for name, values in sorted(self.seen.items())]
        return "\n".join(["| interface | distinct inputs |", "|---|---|", *rows])


def _break_one(values: list[float], draw, bad=non_finite) -> list[float]:
    """``values`` with one entry replaced by a draw from ``bad``."""
    values = list(values)
    values[draw(st.integers(0, len(values) - 1))] = draw(bad)
    return values


def stamp(sec: int = 0, nanosec: int = 0) -> Time:
    return Time(sec=sec, nanosec=nanosec)


any_stamp = st.builds(Time, sec=st.integers(-2**31, 2**31 - 1), nanosec=st.integers(0, 2**32 - 1))


# ------------------------------------------------------------------------------ trajectory
def trajectory(positions: list[list[float]], times: list[float], names=ARM_JOINT_NAMES,
               velocities: list[list[float]] | None = None, header_stamp: Time | None = None
               ) -> JointTrajectory:
    points = []
    for k, (q, t) in enumerate(zip(positions, times)):
        ns = int(t * 1e9) if math.isfinite(t) and abs(t) < 2e9 else 0
        point = JointTrajectoryPoint(positions=[float(v) for v in q],
                                     time_from_start=Duration(sec=ns // 10**9,
                                                              nanosec=ns % 10**9))
        if velocities is not None:
            point.velocities = [float(v) for v in velocities[k]]
        points.append(point)
    msg = JointTrajectory(joint_names=list(names), points=points)
    if header_stamp is not None:
        msg.header.stamp = header_stamp
    return msg


@st.composite
def bad_trajectory(draw) -> JointTrajectory:
    """A JointTrajectory that sim_node must drop (it never moves the arm)."""
    n = draw(st.integers(1, 4))
    q = [list(Q_HOME) for _ in range(n)]
    times = [0.1 * (k + 1) for k in range(n)]
    kind = draw(st.sampled_from(("non_finite", "huge", "limits", "names", "missing", "extra",
                                 "duplicate", "short", "long", "velocities", "order")))
    names = list(ARM_JOINT_NAMES)
    velocities = None
    if kind == "non_finite":
        q[draw(st.integers(0, n - 1))] = _break_one(q[0], draw)
    elif kind == "huge":
        q[draw(st.integers(0, n - 1))] = _break_one(q[0], draw, huge)
    elif kind == "limits":  # just past a joint limit (rad)
        q[0] = _break_one(q[0], draw, st.sampled_from((3.8, -3.1, 4.0, -7.0)))
    elif kind == "names":
        names[draw(st.integers(0, 6))] = draw(wrong_names.filter(
            lambda s: s not in ARM_JOINT_NAMES))
    elif kind == "missing":
        names = names[:draw(st.integers(0, 6))]
        q = [v[:len(names)] for v in q]
    elif kind == "extra":
        names = names + list(FINGER_JOINT_NAMES[:draw(st.integers(1, 2))])
        q = [v + [0.02] * (len(names) - 7) for v in q]
    elif kind == "duplicate":
        names[draw(st.integers(1, 6))] = names[0]
    elif kind == "short":
        q[0] = q[0][:draw(st.integers(0, 6))]
    elif kind == "long":
        q[0] = q[0] + [0.0] * draw(st.integers(1, 100))
    elif kind == "velocities":
        velocities = [[0.0] * 7 for _ in range(n)]
        velocities[0] = (_break_one(velocities[0], draw) if draw(st.booleans())
                         else [0.0] * draw(st.sampled_from((1, 3, 6, 8, 50))))
    elif kind == "order":  # time_from_start not strictly increasing
        times = [0.5] * n if n > 1 else [0.5]
        if n == 1:
            q, times = [q[0], q[0]], [0.5, 0.2]
    return trajectory(q, times, names, velocities)


# ------------------------------------------------------------------------------ joint state
@st.composite
def bad_joint_state(draw) -> JointState:
    """A JointState that motion_server must drop."""
    names = list(ARM_JOINT_NAMES + FINGER_JOINT_NAMES)
    positions = [*Q_HOME, 0.04, 0.04]
    kind = draw(st.sampled_from(("non_finite", "missing", "renamed", "sizes", "empty")))
    if kind == "non_finite":
        positions = _break_one(positions[:7], draw) + positions[7:]
    elif kind == "missing":
        drop = draw(st.integers(0, 6))
        del names[drop], positions[drop]
    elif kind == "renamed":
        names[draw(st.integers(0, 6))] = draw(wrong_names.filter(lambda s: s not in names))
    elif kind == "sizes":
        positions = positions[:draw(st.integers(0, 8))] if draw(st.booleans()) else (
            positions + [0.0] * draw(st.integers(1, 20)))
    else:
        names, positions = [], []
    msg = JointState(name=names, position=[float(v) for v in positions])
    msg.header.stamp = draw(st.builds(Time, sec=st.integers(0, 1000)))
    return msg


# ------------------------------------------------------------------------------ human arms
def arms_msg(capsules: list[ArmCapsule], frame_id: str = "world", sec: int = 0) -> HumanArms:
    return HumanArms(header=Header(stamp=stamp(sec), frame_id=frame_id),
                     source=HumanArms.SOURCE_GROUND_TRUTH, capsules=capsules)


def capsule(side: int = 0, kind: int = 0, start=(0.5, 0.1, 0.2), end=(0.6, 0.1, 0.2),
            radius: float = 0.05) -> ArmCapsule:
    return ArmCapsule(side=side, kind=kind, start=Point(x=start[0], y=start[1], z=start[2]),
                      end=Point(x=end[0], y=end[1], z=end[2]), radius=radius)


@st.composite
def bad_human_arms(draw) -> HumanArms:
    """A HumanArms that motion_server / task_planner must drop."""
    capsules = [capsule(0, 0), capsule(0, 1, (0.6, 0.1, 0.2), (0.6, 0.1, 0.2)),
                capsule(1, 0, (0.5, -0.1, 0.2), (0.6, -0.1, 0.2)),
                capsule(1, 1, (0.6, -0.1, 0.2), (0.6, -0.1, 0.2))]
    k = draw(st.integers(0, 3))
    c = capsules[k]
    kind = draw(st.sampled_from(("point", "radius", "side", "kind")))
    if kind == "point":
        coords = _break_one([c.start.x, c.start.y, c.start.z, c.end.x, c.end.y, c.end.z], draw)
        c.start = Point(x=coords[0], y=coords[1], z=coords[2])
        c.end = Point(x=coords[3], y=coords[4], z=coords[5])
    elif kind == "radius":
        c.radius = draw(non_finite | negative | st.just(0.0))
    elif kind == "side":
        c.side = draw(st.integers(2, 255))
    else:
        c.kind = draw(st.integers(2, 255))
    extra = draw(st.integers(0, 40))  # over-long arrays: the bad capsule hides among good ones
    capsules = capsules + [capsule(k % 2, 0) for k in range(extra)]
    return arms_msg(capsules, sec=draw(st.integers(0, 1000)))


# ------------------------------------------------------------------------------ task lists
def task_object(block_id: int, x: float = 0.5, y: float = 0.0, z: float = 0.025,
                q=(0.0, 0.0, 0.0, 1.0), state: int = TaskObject.STATE_ON_TABLE) -> TaskObject:
    return TaskObject(id=block_id, state=state, pose=Pose(
        position=Point(x=x, y=y, z=z), orientation=Quaternion(x=q[0], y=q[1], z=q[2], w=q[3])))


@st.composite
def bad_task_list(draw, poison_id: int = 999) -> TaskObjectArray:
    """A TaskObjectArray with ``poison_id`` among its objects that every consumer must drop."""
    objects = [task_object(k, 0.4 + 0.05 * k, 0.1) for k in range(draw(st.integers(0, 30)))]
    kind = draw(st.sampled_from(("position", "orientation", "state", "duplicate")))
    if kind == "duplicate":  # an id twice: which pose is the block's?
        bad = task_object(poison_id)
        objects.insert(draw(st.integers(0, len(objects))), task_object(poison_id, 0.6, -0.1))
    elif kind == "position":
        xyz = _break_one([0.5, 0.0, 0.025], draw)
        bad = task_object(poison_id, *xyz)
    elif kind == "orientation":  # a non-finite or zero quaternion is no orientation
        q = (_break_one([0.0, 0.0, 0.0, 1.0], draw) if draw(st.booleans())
             else [0.0, 0.0, 0.0, 0.0])
        if draw(st.booleans()):  # inf where the yaw formula alone would still be finite
            q = [0.0, 0.0, -INF, INF]
        bad = task_object(poison_id, q=q)
    else:
        bad = task_object(poison_id, state=draw(st.integers(3, 255)))
    objects.insert(draw(st.integers(0, len(objects))), bad)
    return TaskObjectArray(header=Header(frame_id="world"), objects=objects)


# ------------------------------------------------------------------------------ sim safety
@st.composite
def bad_sim_safety(draw) -> SimSafety:
    """A SimSafety that motion_server must drop (NaN or -inf separation)."""
    return SimSafety(header=Header(stamp=stamp(draw(st.integers(0, 100)))),
                     tick_contacts=draw(st.integers(0, 2**32 - 1)),
                     tick_min_distance=draw(st.sampled_from((NAN, -INF))),
                     episode_min_distance=draw(any_float))


# ------------------------------------------------------------------------------ services
@st.composite
def bad_gripper(draw) -> GripperCommand.Request:
    """A GripperCommand request sim_node must refuse (unknown command, bad OPEN width)."""
    if draw(st.booleans()):
        return GripperCommand.Request(command=draw(st.integers(2, 255)), width=draw(any_float))
    width = draw(non_finite | negative | st.floats(0.0801, 1e300) | huge)
    return GripperCommand.Request(command=GripperCommand.Request.OPEN, width=width)


@st.composite
def bad_reset(draw) -> ResetEpisode.Request:
    """A ResetEpisode request sim_node must refuse (the running episode stays untouched)."""
    request = ResetEpisode.Request(seed=draw(st.integers(0, 2**32 - 1)), num_blocks=0,
                                   num_to_pick=0, human_model="", sigma=0.0,
                                   resample_period=0.0)
    kind = draw(st.sampled_from(("seed", "blocks", "pick", "model", "sigma", "period", "static",
                                 "tiny_period")))
    if kind == "seed":
        request.seed = draw(st.integers(-2**63, -1) | st.integers(2**32, 2**63 - 1))
    elif kind == "blocks":  # more than the 50 ArUco ids the sim can print
        request.num_blocks = draw(st.integers(51, 2**32 - 1))
    elif kind == "pick":
        request.num_blocks = draw(st.integers(1, 12))
        request.num_to_pick = draw(st.integers(request.num_blocks + 1, 2**32 - 1))
    elif kind == "model":
        request.human_model = draw(st.text(max_size=30).filter(
            lambda s: s not in ("", "gaussian", "uniform", "static")))
    elif kind == "sigma":
        request.sigma = draw(non_finite | negative | st.floats(10.0, 1e300, exclude_min=True))
    elif kind == "period":
        request.resample_period = draw(non_finite | negative
                                       | st.floats(1e4, 1e300, exclude_min=True))
    elif kind == "tiny_period":  # would resample the arm targets millions of times a tick
        request.resample_period = draw(st.floats(1e-300, 1e-3, exclude_max=True))
    else:
        request.human_model = "static"
        count = draw(st.sampled_from((1, 2, 3, 5, 8, 100)))
        values = [0.5] * count
        if draw(st.booleans()):
            values = _break_one([0.5, -0.2, 0.5, 0.2], draw)
        request.static_positions = values
    return request


@st.composite
def bad_goal(draw, known_ids=(0,)) -> ExecuteTask.Goal:
    """An ExecuteTask goal motion_server must abort before moving the robot."""
    goal = ExecuteTask.Goal(task_id=known_ids[0], target=Point(x=0.5, y=0.0, z=0.05))
    kind = draw(st.sampled_from(("non_finite", "huge", "outside", "height", "unknown_id")))
    if kind in ("non_finite", "huge"):
        xyz = _break_one([0.5, 0.0, 0.05], draw, non_finite if kind == "non_finite" else huge)
        goal.target = Point(x=xyz[0], y=xyz[1], z=xyz[2])
    elif kind == "outside":  # off the table workspace (x 0.3..0.7, y -0.35..0.35)
        goal.target = Point(x=draw(st.sampled_from((0.0, 0.2, 0.75, 1.5, -0.5))),
                            y=draw(st.floats(-1.0, 1.0)), z=0.05)
    elif kind == "height":
        goal.target.z = draw(st.floats(-10.0, -1e-3) | st.floats(0.5, 100.0))
    else:
        goal.task_id = draw(st.integers(-2**31, 2**31 - 1).filter(lambda i: i not in known_ids))
    return goal


def bad_stand_by(max_stand_by: float = 60.0) -> st.SearchStrategy:
    """A StandBy goal motion_server must abort before the robot stands (its duration not
    finite, negative or over ``max_stand_by`` s)."""
    over = st.floats(max_stand_by, 1e300, exclude_min=True) | huge.filter(lambda d: d > 0)
    return st.builds(StandBy.Goal, duration=non_finite | negative | over)


# ------------------------------------------------------------------------------ perception
@st.composite
def bad_image(draw) -> Image:
    """An Image perception_node must drop (encoding, sizes, data length)."""
    width, height = draw(st.integers(0, 64)), draw(st.integers(0, 64))
    encoding = draw(st.sampled_from(("rgb8", "bgr8", "mono8", "rgba8", "16UC1", "32FC1", "",
                                     "yuv422", "jpeg", "RGB8")))
    channels = {"rgb8": 3, "bgr8": 3, "mono8": 1, "rgba8": 4}.get(encoding, 2)
    step = width * channels + draw(st.sampled_from((0, 0, 1, -1, 7)))
    length = max(0, step * height) + draw(st.sampled_from((-1, 1, 5, -(max(0, step) * height))))
    if encoding in ("rgb8", "bgr8", "mono8", "rgba8") and width and height and length == (
            step * height) and step >= width * channels:
        length += 1  # stays invalid
    return Image(header=Header(frame_id="camera_optical"), width=width, height=height,
                 encoding=encoding, step=max(0, step), data=bytes(max(0, length)))


@st.composite
def bad_camera_info(draw) -> CameraInfo:
    """A CameraInfo perception_node must refuse (then it ignores images until a valid one)."""
    k = [500.0, 0.0, 320.0, 0.0, 500.0, 240.0, 0.0, 0.0, 1.0]
    d = [0.0] * 5
    msg = CameraInfo(width=640, height=480, distortion_model="plumb_bob", k=k, d=d)
    kind = draw(st.sampled_from(("k", "d", "model", "size", "focal")))
    if kind == "k":
        msg.k = _break_one(k, draw)
    elif kind == "d":
        msg.d = _break_one(d, draw) if draw(st.booleans()) else [0.0] * draw(
            st.sampled_from((1, 2, 3, 6, 7, 9, 100)))
    elif kind == "model":
        msg.distortion_model = draw(st.text(max_size=20).filter(
            lambda s: s not in ("plumb_bob", "rational_polynomial", "")))
    elif kind == "size":
        msg.width, msg.height = draw(st.sampled_from(((0, 480), (640, 0), (0, 0))))
    else:
        msg.k = [draw(st.sampled_from((0.0, -500.0))), 0.0, 320.0, 0.0, 500.0, 240.0,
                 0.0, 0.0, 1.0]
    return msg


def skeleton(keypoints, confidences, sec: int = 100, layout: str = LAYOUT_BODY_18,
             frame_id: str = "world", nanosec: int = 0) -> Skeleton:
    return Skeleton(header=Header(stamp=stamp(sec, nanosec), frame_id=frame_id), layout=layout,
                    keypoints=[Point(x=float(p[0]), y=float(p[1]), z=float(p[2]))
                               for p in keypoints],
                    confidences=[float(c) for c in confidences])


@st.composite
def bad_skeleton(draw, sec: int = 100, nanosec: int = 0) -> Skeleton:
    """A Skeleton that perception_node must not turn into human arms (whole or both arms bad)."""
    n = len(BODY_18_NAMES)
    keypoints = [[0.6, 0.0, 0.3]] * n
    confidences = [1.0] * n
    layout = LAYOUT_BODY_18
    kind = draw(st.sampled_from(("layout", "count", "mismatch", "elbows", "confidence")))
    if kind == "layout":
        layout = draw(st.text(max_size=20).filter(lambda s: s != LAYOUT_BODY_18))
    elif kind == "count":
        size = draw(st.integers(0, 60).filter(lambda v: v != n))
        keypoints, confidences = [[0.6, 0.0, 0.3]] * size, [1.0] * size
    elif kind == "mismatch":
        confidences = [1.0] * draw(st.integers(0, 40).filter(lambda v: v != n))
    elif kind == "elbows":  # both arms' elbow keypoints broken
        keypoints = [list(p) for p in keypoints]
        for index in (3, 6):
            keypoints[index] = _break_one(keypoints[index], draw, non_finite | huge)
    else:
        confidences = list(confidences)
        for index in (3, 6):
            confidences[index] = draw(st.sampled_from((NAN, -1.0, 0.0, 0.1)))
    return skeleton(keypoints, confidences, sec, layout, nanosec=nanosec)
