"""Message <-> core conversions of the perception node: pure functions, no node state.

Every ``*_from_msg`` validates and raises ValueError saying what is wrong, so the node can drop
the message with a throttled warning.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Pose, Quaternion
from hrc_domain.ros.conversions import stamp_seconds
from hrc_domain.types import BlockState, HumanArmsState
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Header

from hrc_interfaces.msg import ArmCapsule, HumanArms, Skeleton, TaskObject, TaskObjectArray

from ..core.arms import SkeletonObservation
from ..core.camera import CameraModel
from ..core.frames import parse_transform, yaw_quaternion
from ..core.tasks import TrackedBlock

# Supported sensor_msgs/Image encodings -> channels (8-bit only).
IMAGE_ENCODINGS: dict[str, int] = {
    "mono8": 1, "8UC1": 1, "bgr8": 3, "rgb8": 3, "8UC3": 3, "bgra8": 4, "rgba8": 4,
}


def seconds_stamp(seconds: float) -> Time:
    """Seconds (>= 0) -> builtin_interfaces/Time."""
    nanoseconds = int(round(seconds * 1e9))
    return Time(sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000)


def image_from_msg(msg: Image) -> np.ndarray:
    """(H, W) grey or (H, W, 3) BGR uint8 view of an Image. Raises ValueError."""
    channels = IMAGE_ENCODINGS.get(msg.encoding)
    if channels is None:
        raise ValueError(f"unsupported image encoding '{msg.encoding}' "
                         f"(supported: {', '.join(IMAGE_ENCODINGS)})")
    if msg.width == 0 or msg.height == 0:
        raise ValueError(f"empty image ({msg.width}x{msg.height})")
    row = msg.width * channels
    if msg.step < row or len(msg.data) != msg.step * msg.height:
        raise ValueError(f"image data size {len(msg.data)} does not match step {msg.step} x "
                         f"height {msg.height} (width {msg.width}, {channels} channels)")
    buffer = np.frombuffer(bytes(msg.data), dtype=np.uint8).reshape(msg.height, msg.step)
    pixels = buffer[:, :row].reshape(msg.height, msg.width, channels)
    if channels == 1:
        return pixels[:, :, 0]
    if msg.encoding.startswith("rgb"):
        return np.ascontiguousarray(pixels[:, :, 2::-1])
    return np.ascontiguousarray(pixels[:, :, :3])


def image_msg(image_bgr: np.ndarray, header: Header) -> Image:
    """(H, W, 3) BGR uint8 -> a bgr8 Image."""
    image_bgr = np.ascontiguousarray(image_bgr, dtype=np.uint8)
    height, width = image_bgr.shape[:2]
    return Image(header=header, height=height, width=width, encoding="bgr8", is_bigendian=0,
                 step=width * 3, data=image_bgr.tobytes())


def camera_from_info(msg: CameraInfo, robot_from_camera: np.ndarray) -> CameraModel:
    """CameraInfo + the camera's (4, 4) pose in the robot frame -> CameraModel. Raises ValueError.

    The image is taken as unrectified (K, D); a rectified stream has D all zero.
    """
    return CameraModel.from_camera_info(msg.width, msg.height, list(msg.k), list(msg.d),
                                        robot_from_camera, msg.distortion_model)


def skeleton_from_msg(msg: Skeleton) -> SkeletonObservation:
    """Skeleton -> SkeletonObservation (layout checked by the arm model). Raises ValueError."""
    if len(msg.keypoints) != len(msg.confidences):
        raise ValueError(f"skeleton has {len(msg.keypoints)} keypoints but "
                         f"{len(msg.confidences)} confidences")
    keypoints = np.array([[p.x, p.y, p.z] for p in msg.keypoints], dtype=float).reshape(-1, 3)
    return SkeletonObservation(stamp_seconds(msg.header.stamp), msg.layout, keypoints,
                               np.asarray(msg.confidences, dtype=float))


def transform_from_pose(pose: Pose, name: str = "pose") -> np.ndarray:
    """geometry_msgs/Pose -> (4, 4) transform. Raises ValueError (non-finite, non-unit q)."""
    q = pose.orientation
    return parse_transform([pose.position.x, pose.position.y, pose.position.z,
                            q.x, q.y, q.z, q.w], name)


def _point(values) -> Point:
    return Point(x=float(values[0]), y=float(values[1]), z=float(values[2]))


def human_arms_msg(state: HumanArmsState, frame_id: str, stamp: Time | None = None
                   ) -> HumanArms:
    """HumanArmsState -> HumanArms (source PERCEPTION).

    The header stamp is ``stamp`` if given (pass the source message's own stamp: a float
    round trip of epoch seconds loses ~0.2 us), else the state's stamp.
    """
    header = Header(stamp=stamp if stamp is not None else seconds_stamp(state.stamp),
                    frame_id=frame_id)
    capsules = [ArmCapsule(side=int(c.side), kind=int(c.kind), start=_point(c.start),
                           end=_point(c.end), radius=float(c.radius)) for c in state.capsules]
    return HumanArms(header=header, source=HumanArms.SOURCE_PERCEPTION, capsules=capsules)


def task_objects_msg(blocks: Iterable[TrackedBlock], stamp: Time, frame_id: str
                     ) -> TaskObjectArray:
    """The given blocks as ON_TABLE TaskObjects (cube centre, yaw about z)."""
    objects = []
    for block in blocks:
        qx, qy, qz, qw = yaw_quaternion(block.yaw)
        pose = Pose(position=_point(block.position),
                    orientation=Quaternion(x=qx, y=qy, z=qz, w=qw))
        objects.append(TaskObject(id=int(block.id), pose=pose, state=int(BlockState.ON_TABLE)))
    return TaskObjectArray(header=Header(stamp=stamp, frame_id=frame_id), objects=objects)
