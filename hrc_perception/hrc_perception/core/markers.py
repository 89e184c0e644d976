"""ArUco marker detection and block localisation on the table (paper section IV-B).

Each block is a cube of edge ``block_size`` with ArUco marker ``id`` (= block id) centred on its
top face; ``marker_length`` is the side of the marker's black square (inside its white margin).
Per detected marker: solvePnP (IPPE_SQUARE, both solutions kept) gives the marker pose in the
camera frame; the camera pose turns it into the table frame. IPPE's two solutions differ in tilt:
the one whose normal is closer to the table normal wins (blocks lie flat). The block centre is
the marker centre minus half a block along the table normal. With ``snap_to_table`` (default) the
four corners' viewing rays are intersected with the plane of the block tops instead, and centre
and yaw are taken from those points: this removes monocular depth error (tens of mm for a 4 cm
marker seen at ~30 px) and PnP's yaw jitter. Markers whose PnP depth disagrees with that plane by
more than ``max_height_error`` are not on the table (e.g. a held, lifted block) and are rejected.

Table frame: ``robot_from_table`` T_robot_table, z up along the table normal, z = 0 the table
top (identity in the sim). Positions are reported in the robot frame, yaw about the table normal
from the table x axis to the marker's x axis (the marker image's left→right direction).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from .camera import CameraModel
from .frames import invert_transform, make_transform, transform_points

CORNER_REFINEMENT = {
    "none": cv2.aruco.CORNER_REFINE_NONE,
    "subpix": cv2.aruco.CORNER_REFINE_SUBPIX,
    "contour": cv2.aruco.CORNER_REFINE_CONTOUR,
    "apriltag": cv2.aruco.CORNER_REFINE_APRILTAG,
}


def aruco_dictionary(name: str) -> cv2.aruco.Dictionary:
    """The predefined OpenCV dictionary called ``name`` (e.g. "DICT_4X4_50")."""
    value = getattr(cv2.aruco, name, None) if name.startswith("DICT_") else None
    if not isinstance(value, int):
        known = sorted(n for n in dir(cv2.aruco) if n.startswith("DICT_"))
        raise ValueError(f"unknown ArUco dictionary '{name}' (known: {', '.join(known)})")
    return cv2.aruco.getPredefinedDictionary(value)


@dataclass(frozen=True)
class MarkerConfig:
    """Marker detection and block geometry.

    Attributes:
        dictionary: OpenCV predefined dictionary name.
        marker_length: side of the marker's black square, metres.
        block_size: cube edge, metres.
        corner_refinement: one of CORNER_REFINEMENT's keys.
        snap_to_table: put the marker centre on the block-top plane along its viewing ray.
        max_tilt: radians; markers tilted more than this from the table normal are rejected.
        max_height_error: metres; reject when PnP's top-face height is this far off the plane.
        robot_from_table: (4, 4) T_robot_table.
    """

    dictionary: str = "DICT_4X4_50"
    marker_length: float = 0.04
    block_size: float = 0.05
    corner_refinement: str = "subpix"
    snap_to_table: bool = True
    max_tilt: float = np.deg2rad(25.0)
    max_height_error: float = 0.06
    robot_from_table: np.ndarray = field(default_factory=lambda: np.eye(4))

    def __post_init__(self) -> None:
        aruco_dictionary(self.dictionary)
        for name in ("marker_length", "block_size", "max_tilt", "max_height_error"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be finite and > 0, got {value}")
        if self.marker_length > self.block_size:
            raise ValueError(f"marker_length {self.marker_length} m cannot exceed block_size "
                             f"{self.block_size} m")
        if self.corner_refinement not in CORNER_REFINEMENT:
            raise ValueError(f"corner_refinement must be one of {sorted(CORNER_REFINEMENT)}")
        pose = np.asarray(self.robot_from_table, dtype=float)
        if pose.shape != (4, 4):
            raise ValueError("robot_from_table must be a 4x4 transform")
        object.__setattr__(self, "robot_from_table", pose)


@dataclass(frozen=True)
class MarkerDetection:
    """One marker found in an image: id and (4, 2) corners in pixels (ArUco order: top-left,
    top-right, bottom-right, bottom-left of the marker image)."""

    id: int
    corners: np.ndarray


@dataclass(frozen=True)
class BlockObservation:
    """One block located from its marker in one image.

    Attributes:
        id: marker / block id.
        position: (3,) cube centre, robot frame, metres.
        yaw: radians about the table normal, in (-pi, pi].
        tilt: radians between the marker normal (PnP) and the table normal.
        height_error: metres, PnP top-face height minus the block-top plane's height.
        reprojection_error: RMS pixels of the chosen PnP solution.
        corners: (4, 2) pixels.
    """

    id: int
    position: np.ndarray
    yaw: float
    tilt: float
    height_error: float
    reprojection_error: float
    corners: np.ndarray


@dataclass(frozen=True)
class FrameResult:
    """Everything found in one image.

    Attributes:
        blocks: accepted observations, at most one per id.
        duplicate_ids: ids seen more than once (none of their detections is used).
        rejected: (id, reason) of detections that gave no usable block.
    """

    blocks: tuple[BlockObservation, ...] = ()
    duplicate_ids: tuple[int, ...] = ()
    rejected: tuple[tuple[int, str], ...] = ()


class BlockLocator:
    """Detects markers and locates their blocks (stateless between frames).

    Args:
        config: dictionary, sizes and thresholds.
    """

    def __init__(self, config: MarkerConfig) -> None:
        self.config = config
        parameters = cv2.aruco.DetectorParameters()
        parameters.cornerRefinementMethod = CORNER_REFINEMENT[config.corner_refinement]
        self._detector = cv2.aruco.ArucoDetector(aruco_dictionary(config.dictionary), parameters)
        half = config.marker_length / 2.0
        # IPPE_SQUARE's required object-point order, in the marker frame (z out of the face).
        self._object_points = np.array([[-half, half, 0.0], [half, half, 0.0],
                                        [half, -half, 0.0], [-half, -half, 0.0]])
        self._table_from_robot = invert_transform(config.robot_from_table)

    def detect(self, image: np.ndarray) -> list[MarkerDetection]:
        """Markers in a (H, W) grey or (H, W, 3) BGR uint8 image."""
        if image.ndim == 3:
            image = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
        corners, ids, _ = self._detector.detectMarkers(image)
        if ids is None:
            return []
        return [MarkerDetection(int(i), c.reshape(4, 2).astype(float))
                for i, c in zip(ids.ravel(), corners)]

    def locate(self, detection: MarkerDetection, camera: CameraModel
               ) -> BlockObservation | str:
        """The block under one marker, or a string saying why it was rejected."""
        count, rotations, translations, errors = cv2.solvePnPGeneric(
            self._object_points, detection.corners, camera.camera_matrix, camera.distortion,
            flags=cv2.SOLVEPNP_IPPE_SQUARE)
        if count == 0:
            return "solvePnP found no pose"
        table_from_camera = self._table_from_robot @ camera.robot_from_camera
        best = None
        for rvec, tvec, error in zip(rotations, translations, np.ravel(errors)):
            rotation = table_from_camera[:3, :3] @ cv2.Rodrigues(rvec)[0]
            tilt = float(np.arccos(np.clip(rotation[2, 2], -1.0, 1.0)))
            if best is None or tilt < best[0]:
                best = (tilt, rotation, tvec.ravel(), float(error))
        tilt, rotation, marker_in_camera, error = best
        if tilt > self.config.max_tilt:
            return f"marker tilted {np.rad2deg(tilt):.0f} deg from the table normal"
        top_height = self.config.block_size
        centre = transform_points(table_from_camera, marker_in_camera)
        height_error = float(centre[2] - top_height)
        if abs(height_error) > self.config.max_height_error:
            return f"marker {height_error * 100:+.1f} cm off the block-top plane (not on table)"
        if self.config.snap_to_table:
            on_plane = self._corners_on_top_plane(detection.corners, camera, table_from_camera)
            if on_plane is None:
                return "viewing ray parallel to or away from the block-top plane"
            centre = on_plane.mean(axis=0)
            # Marker x axis from both x-running edges plus both y-running edges turned by -90.
            tl, tr, br, bl = on_plane[:, :2]
            x_dir = (tr - tl) + (br - bl)
            y_dir = (tl - bl) + (tr - br)
            direction = x_dir + np.array([y_dir[1], -y_dir[0]])
            yaw_table = float(np.arctan2(direction[1], direction[0]))
        else:
            yaw_table = float(np.arctan2(rotation[1, 0], rotation[0, 0]))
        centre_table = centre - np.array([0.0, 0.0, self.config.block_size / 2.0])
        robot_from_block = self.config.robot_from_table @ make_transform(
            _yaw_matrix(yaw_table), centre_table)
        yaw = float(np.arctan2(robot_from_block[1, 0], robot_from_block[0, 0]))
        return BlockObservation(detection.id, robot_from_block[:3, 3], yaw, tilt, height_error,
                                error, detection.corners)

    def _corners_on_top_plane(self, corners: np.ndarray, camera: CameraModel,
                              table_from_camera: np.ndarray) -> np.ndarray | None:
        """(4, 3) table-frame points where the corners' viewing rays meet the block-top plane."""
        normalised = cv2.undistortPoints(corners.reshape(-1, 1, 2), camera.camera_matrix,
                                         camera.distortion).reshape(-1, 2)
        rays = table_from_camera[:3, :3] @ np.column_stack([normalised, np.ones(4)]).T
        origin = table_from_camera[:3, 3]
        with np.errstate(divide="ignore", invalid="ignore"):
            scale = (self.config.block_size - origin[2]) / rays[2]
        if not np.all(np.isfinite(scale)) or np.any(scale <= 0):
            return None
        return origin + (rays * scale).T

    def process(self, image: np.ndarray, camera: CameraModel) -> FrameResult:
        """Detect, drop duplicated ids, and locate every remaining marker."""
        detections = self.detect(image)
        ids = [d.id for d in detections]
        duplicates = tuple(sorted({i for i in ids if ids.count(i) > 1}))
        blocks, rejected = [], []
        for detection in detections:
            if detection.id in duplicates:
                continue
            located = self.locate(detection, camera)
            if isinstance(located, str):
                rejected.append((detection.id, located))
            else:
                blocks.append(located)
        return FrameResult(tuple(blocks), duplicates, tuple(rejected))


def _yaw_matrix(yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
