"""Pinhole camera model (a CameraInfo's K, D, size) plus the camera's pose in the robot frame.

Camera frame: the OpenCV / ROS optical frame (x right, y down, z forward along the optical axis),
metres. Pixels: (u, v) as OpenCV uses them (u right, v down, pixel centres at integers).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from .frames import invert_transform, transform_points

# Distortion models of sensor_msgs/CameraInfo that OpenCV's (k1 k2 p1 p2 [k3 [k4 k5 k6]]) covers.
SUPPORTED_DISTORTION_MODELS = ("plumb_bob", "rational_polynomial", "")
_DISTORTION_SIZES = (0, 4, 5, 8, 12, 14)


@dataclass(frozen=True)
class CameraModel:
    """Intrinsics and extrinsics of one calibrated camera.

    Attributes:
        width, height: image size, pixels.
        camera_matrix: (3, 3) K, pixels.
        distortion: (n,) OpenCV distortion coefficients, n in {0, 4, 5, 8, 12, 14}.
        robot_from_camera: (4, 4) T_robot_camera, the optical frame's pose in the robot frame.
    """

    width: int
    height: int
    camera_matrix: np.ndarray
    distortion: np.ndarray
    robot_from_camera: np.ndarray

    def __post_init__(self) -> None:
        k = np.asarray(self.camera_matrix, dtype=float).reshape(3, 3)
        d = np.asarray(self.distortion, dtype=float).ravel()
        pose = np.asarray(self.robot_from_camera, dtype=float).reshape(4, 4)
        if int(self.width) <= 0 or int(self.height) <= 0:
            raise ValueError(f"image size must be positive, got {self.width}x{self.height}")
        if not (np.all(np.isfinite(k)) and np.all(np.isfinite(d)) and np.all(np.isfinite(pose))):
            raise ValueError("camera matrix, distortion and pose must be finite")
        if k[0, 0] <= 0 or k[1, 1] <= 0 or not np.allclose(k[2], [0, 0, 1]) or k[1, 0] != 0:
            raise ValueError(f"K must be [fx s cx; 0 fy cy; 0 0 1] with fx, fy > 0, got "
                             f"{k.ravel().tolist()} (an all-zero K means uncalibrated)")
        if d.size not in _DISTORTION_SIZES:
            raise ValueError(f"distortion must have one of {_DISTORTION_SIZES} coefficients, "
                             f"got {d.size}")
        object.__setattr__(self, "width", int(self.width))
        object.__setattr__(self, "height", int(self.height))
        object.__setattr__(self, "camera_matrix", k)
        object.__setattr__(self, "distortion", d)
        object.__setattr__(self, "robot_from_camera", pose)

    @classmethod
    def from_camera_info(cls, width: int, height: int, k: Sequence[float], d: Sequence[float],
                         robot_from_camera: np.ndarray,
                         distortion_model: str = "plumb_bob") -> CameraModel:
        """Build from CameraInfo fields (k row-major 9 values, d coefficients)."""
        if distortion_model not in SUPPORTED_DISTORTION_MODELS:
            raise ValueError(f"unsupported distortion model '{distortion_model}' "
                             f"(supported: plumb_bob, rational_polynomial)")
        if len(k) != 9:
            raise ValueError(f"K needs 9 values, got {len(k)}")
        return cls(width, height, np.asarray(k, float).reshape(3, 3), np.asarray(d, float),
                   robot_from_camera)

    @property
    def camera_from_robot(self) -> np.ndarray:
        """(4, 4) T_camera_robot."""
        return invert_transform(self.robot_from_camera)

    @property
    def position(self) -> np.ndarray:
        """(3,) optical centre in the robot frame, metres."""
        return self.robot_from_camera[:3, 3].copy()

    def project(self, points_robot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Project (N, 3) robot-frame points: ((N, 2) pixels, (N,) depth along the optical axis).

        Pixels of points behind the camera (depth <= 0) are meaningless.
        """
        points = np.atleast_2d(np.asarray(points_robot, dtype=float))
        in_camera = transform_points(self.camera_from_robot, points)
        pixels, _ = cv2.projectPoints(in_camera.reshape(-1, 1, 3), np.zeros(3), np.zeros(3),
                                      self.camera_matrix, self.distortion)
        return pixels.reshape(-1, 2), in_camera[:, 2]

    def in_view(self, points_robot: np.ndarray, margin_px: float = 0.0) -> np.ndarray:
        """(N,) bool: in front of the camera and inside the image shrunk by ``margin_px``."""
        pixels, depth = self.project(points_robot)
        return ((depth > 0)
                & (pixels[:, 0] >= margin_px) & (pixels[:, 0] <= self.width - margin_px)
                & (pixels[:, 1] >= margin_px) & (pixels[:, 1] <= self.height - margin_px))
