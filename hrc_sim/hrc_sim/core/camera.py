"""Pinhole camera over the table: PyBullet matrices, OpenCV intrinsics and extrinsics.

Frames: T_world_camera is the camera pose in the world in the OpenCV convention (x right,
y down, z along the optical axis). K is the OpenCV intrinsic matrix with pixel centres at
integer coordinates.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from hrc_domain.scene import OVERHEAD_CAMERA_HEIGHT, SceneConfig


@dataclass(frozen=True)
class CameraConfig:
    """A camera looking from ``eye`` at ``target`` (metres, world frame).

    ``up`` is the world direction that appears at the top of the image; ``fov_y`` the vertical
    field of view in degrees. Defaults: 1 m above the workspace centre, image top towards the
    human (+x), 640x480 covering about 0.6 m (x) by 0.8 m (y) of the table.
    """

    width: int = 640
    height: int = 480
    fov_y: float = 33.4
    eye: tuple[float, float, float] = (0.5, 0.0, 1.0)
    target: tuple[float, float, float] = (0.5, 0.0, 0.0)
    up: tuple[float, float, float] = (1.0, 0.0, 0.0)
    near: float = 0.05
    far: float = 3.0

    def __post_init__(self) -> None:
        if self.width <= 0 or self.height <= 0:
            raise ValueError("camera width and height must be > 0 pixels")
        if not 1.0 < self.fov_y < 170.0:
            raise ValueError(f"camera fov_y {self.fov_y} must be in (1, 170) degrees")
        if not 0 < self.near < self.far:
            raise ValueError("camera needs 0 < near < far")

    @classmethod
    def overhead(cls, scene: SceneConfig, **kwargs) -> CameraConfig:
        """The cell's overhead camera (hrc_domain.scene.overhead_camera_pose): above the
        workspace centre, image top towards +x."""
        x, y = scene.workspace_center
        return cls(eye=(x, y, OVERHEAD_CAMERA_HEIGHT), target=(x, y, 0.0), up=(1.0, 0.0, 0.0),
                   **kwargs)

    def intrinsics(self) -> np.ndarray:
        """(3, 3) K in pixels."""
        fy = 0.5 * self.height / np.tan(np.radians(self.fov_y) / 2)
        return np.array([[fy, 0.0, (self.width - 1) / 2],
                         [0.0, fy, (self.height - 1) / 2],
                         [0.0, 0.0, 1.0]])

    def world_from_camera(self) -> np.ndarray:
        """(4, 4) T_world_camera, OpenCV optical frame."""
        eye, target, up = (np.asarray(v, dtype=float) for v in (self.eye, self.target, self.up))
        forward = target - eye
        forward /= np.linalg.norm(forward)
        right = np.cross(forward, up)
        norm = np.linalg.norm(right)
        if norm < 1e-9:
            raise ValueError("camera up vector is parallel to the viewing direction")
        right /= norm
        down = np.cross(forward, right)
        transform = np.eye(4)
        transform[:3, 0], transform[:3, 1], transform[:3, 2], transform[:3, 3] = (
            right, down, forward, eye)
        return transform

    def pybullet_matrices(self, client) -> tuple[list, list]:
        """(view, projection) matrices for ``getCameraImage`` via the pybullet module."""
        view = client.computeViewMatrix(self.eye, self.target, self.up)
        projection = client.computeProjectionMatrixFOV(
            self.fov_y, self.width / self.height, self.near, self.far)
        return view, projection
