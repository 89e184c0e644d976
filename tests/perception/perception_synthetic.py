"""Synthetic camera images of marker-topped blocks, rendered with cv2 for exact ground truth.

Each block's top face (white square with the ArUco marker centred on it) is warped into the image
by the homography its four projected corners define; the visible side faces are painted flat.
An arm can be painted over as a thick line (the projected forearm capsule).
"""

from __future__ import annotations

import cv2
import numpy as np
from hrc_perception.core.camera import CameraModel
from hrc_perception.core.frames import make_transform
from hrc_perception.core.markers import aruco_dictionary

WIDTH, HEIGHT = 640, 480
K = np.array([[600.0, 0.0, 319.5], [0.0, 600.0, 239.5], [0.0, 0.0, 1.0]])


def look_at(eye, target, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """(4, 4) T_robot_camera of an optical frame (x right, y down, z forward) at eye."""
    eye, target = np.asarray(eye, float), np.asarray(target, float)
    z = target - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, up)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return make_transform(np.column_stack([x, y, z]), eye)


def default_camera(eye=(0.5, 0.0, 0.95), target=(0.5, 0.0, 0.0), up=(1.0, 0.0, 0.0),
                   distortion=()) -> CameraModel:
    """A 640x480 camera looking down at the workspace from 0.95 m."""
    return CameraModel(WIDTH, HEIGHT, K, np.asarray(distortion, float), look_at(eye, target, up))


def top_texture(marker_id: int, dictionary: str, marker_length: float, block_size: float,
                pixels: int = 250) -> np.ndarray:
    """(pixels, pixels) uint8 top face: the marker on a white square (texture row 0 = +y edge)."""
    marker_px = int(round(pixels * marker_length / block_size))
    marker = cv2.aruco.generateImageMarker(aruco_dictionary(dictionary), marker_id, marker_px)
    texture = np.full((pixels, pixels), 255, np.uint8)
    offset = (pixels - marker_px) // 2
    texture[offset:offset + marker_px, offset:offset + marker_px] = marker
    return texture


def block_corners(centre, yaw: float, size: float) -> np.ndarray:
    """(8, 3) cube corners (top four first, in texture order TL, TR, BR, BL)."""
    c, s = np.cos(yaw), np.sin(yaw)
    rotation = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    half = size / 2.0
    local = np.array([[-1, 1], [1, 1], [1, -1], [-1, -1]]) * half
    top = np.column_stack([local, np.full(4, half)])
    bottom = np.column_stack([local, np.full(4, -half)])
    return np.asarray(centre, float) + np.vstack([top, bottom]) @ rotation.T


def render(camera: CameraModel, blocks, dictionary="DICT_4X4_50", marker_length=0.04,
           block_size=0.05, arms=(), rng: np.random.Generator | None = None,
           noise_sigma: float = 2.0) -> np.ndarray:
    """(H, W, 3) uint8 BGR image.

    Args:
        blocks: iterable of (id, (3,) centre, yaw).
        arms: iterable of ((3,) start, (3,) end, radius) capsules painted over the blocks.
    """
    rng = rng or np.random.default_rng(0)
    image = np.full((camera.height, camera.width, 3), (150, 160, 170), np.float32)
    # Far blocks first so nearer ones paint over them.
    order = sorted(blocks, key=lambda b: -camera.project(np.asarray(b[1]))[1][0])
    for marker_id, centre, yaw in order:
        corners = block_corners(centre, yaw, block_size)
        pixels, _ = camera.project(corners)
        hull = cv2.convexHull(pixels.astype(np.float32)).reshape(-1, 2)
        cv2.fillConvexPoly(image, np.round(hull * 16).astype(np.int32), (60, 140, 60),
                           lineType=cv2.LINE_AA, shift=4)
        texture = top_texture(marker_id, dictionary, marker_length, block_size)
        n = texture.shape[0]
        source = np.array([[-0.5, -0.5], [n - 0.5, -0.5], [n - 0.5, n - 0.5], [-0.5, n - 0.5]],
                          np.float32)
        homography = cv2.getPerspectiveTransform(source, pixels[:4].astype(np.float32))
        size = (camera.width, camera.height)
        warped = cv2.warpPerspective(texture.astype(np.float32), homography, size,
                                     flags=cv2.INTER_AREA)
        mask = cv2.warpPerspective(np.ones_like(texture, np.float32), homography, size,
                                   flags=cv2.INTER_LINEAR)
        image = image * (1 - mask[..., None]) + warped[..., None] * mask[..., None]
    for start, end, radius in arms:
        ends, depth = camera.project(np.array([start, end]))
        thickness = int(round(2 * radius * camera.camera_matrix[0, 0] / depth.mean()))
        cv2.line(image, tuple(np.round(ends[0]).astype(int)), tuple(np.round(ends[1]).astype(int)),
                 (90, 120, 200), thickness)
    image += rng.normal(0.0, noise_sigma, image.shape)
    return np.clip(image, 0, 255).astype(np.uint8)
