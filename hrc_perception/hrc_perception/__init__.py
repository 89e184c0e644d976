"""ArUco block localisation and ZED skeleton to arm obstacles (paper section IV-B).

Public API (plain Python, no rclpy): ``hrc_perception.core``'s

- ``ArmModelConfig``, ``ArmTracker``, ``SkeletonObservation``, ``skeleton_to_arms``: body
  keypoints (ZED BODY_18) -> forearm cylinder + hand sphere per arm, robot frame;
- ``CameraModel``, ``MarkerConfig``, ``BlockLocator``: ArUco markers -> block poses;
- ``TaskList``, ``TaskListConfig``, ``TrackStatus``: seen / hidden / gone blocks;
- ``BlockPerception``: one frame through locator and task list;
- ``parse_transform``: 7- or 16-value transform parameters.

The ROS node is ``hrc_perception.ros.perception_node`` (executable ``perception_node``).
"""

from .core.arms import ArmModelConfig, ArmTracker, SkeletonObservation, skeleton_to_arms
from .core.camera import CameraModel
from .core.frames import parse_transform
from .core.markers import BlockLocator, MarkerConfig
from .core.pipeline import BlockPerception
from .core.tasks import TaskList, TaskListConfig, TrackStatus

__all__ = [
    "ArmModelConfig", "ArmTracker", "BlockLocator", "BlockPerception", "CameraModel",
    "MarkerConfig", "SkeletonObservation", "TaskList", "TaskListConfig", "TrackStatus",
    "parse_transform", "skeleton_to_arms",
]
