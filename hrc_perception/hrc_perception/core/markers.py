"""ArUco marker detection and block localisation on the table (paper section IV-B).

Each block is a cube of edge ``block_size`` with ArUco marker ``id`` (= block id) centred on its
top face; ``marker_length`` is the side of the marker's black square (inside its white margin).
Before detection the grey image is smoothed by a small Gaussian (``prefilter_sigma``): sensor
noise otherwise breaks the adaptive threshold into thousands of tiny contours, each a candidate
the detector has to reject. On a noisy frame the Gaussian is wider: the frame's noise is
estimated (``noise_sigma``, ~0.2 ms) and the pre-filter leaves about ``prefilter_noise_target``
grey levels of it (up to ``prefilter_sigma_max``); noiseless frames (renders, blur, JPEG, which
removes fine noise) keep ``prefilter_sigma`` and are detected exactly as with a fixed filter.
Bits are read from the centre of each cell (``bit_cell_margin``) at
``bit_pixels_per_cell``, and up to ``error_correction_rate`` x the dictionary's correctable bits
are repaired: blur smears neighbouring cells into each other. Because a repaired code can be
another marker's, every detection is verified on the image: the ring half a cell outside its
black border must be clearly brighter than the border (``min_contrast``: a white quiet zone, as
on every block top), and soft bits read at the cell centres must fit its id at least
``min_bit_margin`` bits better than any other id of the dictionary in any rotation.

Heavy blur (a defocus disk or motion of about two cells) leaves the detector a marker's outline
but bits it cannot read, or reads ambiguously. Given the camera, the candidates it rejected and
the detections that fail verification whose corners project onto the block-top plane as a
marker-sized square (the checks of the next paragraph) are read a second time on an
unsharp-masked crop around them (``sharpen_sigma``, ``sharpen_amount``): sharpening restores the
cells' contrast, and over the whole frame it would also amplify sensor noise into many more
candidates, while noise and the edges of other things almost never make such squares. What
this second reading finds is verified and located like any other detection.

With ``snap_to_table`` (default) the four corners' viewing rays are intersected with the plane
of the block tops and centre and yaw are taken from those points: this removes monocular depth
error (tens of mm for a 4 cm marker seen at ~30 px) and PnP's yaw jitter. The same plane points
decide whether the marker lies flat at the block-top height: a marker parallel to that plane at
height h above it, seen from a camera H above it, projects to a square of side
``marker_length * H / (H - h)``, so the projected side gives the height error; a marker that is
tilted, or a corner set that is not a marker's, projects to something that is not a square (RMS
distance of the four points from the best-fitting square, at most ``max_shape_error`` x
its side). Both stay valid under blur, which moves the corners by a pixel or two;
solvePnP's tilt and depth from a 30 px square do not (blur of 5 px turns a flat marker's PnP tilt
into 10-30 degrees).

Without snapping the pose is solvePnP's (IPPE_SQUARE, both solutions kept; the one whose normal is
closer to the table normal wins, blocks lie flat); the block centre is the marker centre minus half
a block along the table normal, and the markers tilted more than ``max_tilt`` or with PnP depth
more than ``max_height_error`` off the block-top plane are rejected.

Table frame: ``robot_from_table`` T_robot_table, z up along the table normal, z = 0 the table
top (identity in the sim). Positions are reported in the robot frame, yaw about the table normal
from the table x axis to the marker's x axis (the marker image's left→right direction).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from .camera import CameraModel
from .frames import invert_transform, transform_points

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
        max_tilt: radians; without snapping, markers whose PnP pose is tilted more than this from
            the table normal are rejected (with snapping the shape check replaces it).
        max_height_error: metres; reject when the marker's height is this far off the block-top
            plane (from the plane-projected size with snapping, from PnP's depth without).
        max_shape_error: with snapping, reject when the plane-projected corners are farther than
            this fraction of its side (RMS) from the best-fitting square.
        max_shrink: with snapping, fraction by which the plane-projected square may be smaller
            than ``marker_length``: blur thins the thresholded black border, so a blurred marker
            looks smaller (never larger); ``max_height_error`` bounds the other side.
        min_contrast: reject markers whose ``MarkerDetection.contrast`` is below this (no white
            quiet zone around a dark border: not a marker on a block top).
        min_bit_margin: reject markers whose ``MarkerDetection.bit_margin`` is below this: blur
            can make the detector's corrected bits another marker's id.
        prefilter_sigma: pixels, Gaussian smoothing before detection; 0 disables it.
        prefilter_noise_target: grey levels; on a frame whose estimated noise (``noise_sigma``)
            is n the pre-filter is n / (2 sqrt(pi) x this) px when that exceeds
            ``prefilter_sigma``; 0 keeps ``prefilter_sigma`` on every frame.
        prefilter_sigma_max: pixels, the widest pre-filter the noise makes (``prefilter_sigma``
            if larger): a wider one loses small markers (~4 px cells) under heavy noise.
        threshold_window_min, threshold_window_max: pixels, the smallest and largest window of
            the detector's adaptive thresholds (one every 10 px from the smallest). Under sensor
            noise the smallest window makes most of the candidate contours; it finds few markers
            the larger ones miss (docs/perception.md).
        sharpen_sigma: pixels, Gaussian of the unsharp mask of the second reading (``detect``).
        sharpen_amount: gain of that unsharp mask (image + amount x (image - Gaussian));
            0 disables the second reading.
        bit_pixels_per_cell: pixels per marker cell of the rectified candidate bits are read from.
        bit_cell_margin: fraction of each cell's side ignored at its border when reading its bit.
        error_correction_rate: 0..1, fraction of the dictionary's correctable bits repaired.
        robot_from_table: (4, 4) T_robot_table.
    """

    dictionary: str = "DICT_4X4_50"
    marker_length: float = 0.04
    block_size: float = 0.05
    corner_refinement: str = "subpix"
    snap_to_table: bool = True
    max_tilt: float = np.deg2rad(25.0)
    max_height_error: float = 0.06
    max_shape_error: float = 0.12
    max_shrink: float = 0.12
    min_contrast: float = 0.2
    min_bit_margin: float = 1.0
    prefilter_sigma: float = 0.8
    prefilter_noise_target: float = 2.5
    prefilter_sigma_max: float = 1.5
    threshold_window_min: int = 3
    threshold_window_max: int = 23
    sharpen_sigma: float = 4.0
    sharpen_amount: float = 3.0
    bit_pixels_per_cell: int = 8
    bit_cell_margin: float = 0.3
    error_correction_rate: float = 1.0
    robot_from_table: np.ndarray = field(default_factory=lambda: np.eye(4))

    def __post_init__(self) -> None:
        aruco_dictionary(self.dictionary)
        for name in ("marker_length", "block_size", "max_tilt", "max_height_error",
                     "max_shape_error", "max_shrink", "min_contrast", "min_bit_margin"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be finite and > 0, got {value}")
        if self.max_shrink >= 1 or self.min_contrast >= 1:
            raise ValueError("max_shrink and min_contrast must be < 1")
        if not (np.isfinite(self.prefilter_sigma) and 0 <= self.prefilter_sigma <= 5):
            raise ValueError(f"prefilter_sigma must be in [0, 5] px, got {self.prefilter_sigma}")
        if not (np.isfinite(self.prefilter_sigma_max) and 0 <= self.prefilter_sigma_max <= 5):
            raise ValueError(f"prefilter_sigma_max must be in [0, 5] px, got "
                             f"{self.prefilter_sigma_max}")
        if not (np.isfinite(self.prefilter_noise_target) and self.prefilter_noise_target >= 0):
            raise ValueError(f"prefilter_noise_target must be finite and >= 0 (0 = off), got "
                             f"{self.prefilter_noise_target}")
        if not (np.isfinite(self.sharpen_sigma) and 0 < self.sharpen_sigma <= 20):
            raise ValueError(f"sharpen_sigma must be in (0, 20] px, got {self.sharpen_sigma}")
        if not (np.isfinite(self.sharpen_amount) and 0 <= self.sharpen_amount <= 10):
            raise ValueError(f"sharpen_amount must be in [0, 10] (0 = off), got "
                             f"{self.sharpen_amount}")
        for name, low, high in (("bit_pixels_per_cell", 1, 32), ("threshold_window_min", 3, 255),
                                ("threshold_window_max", 3, 255)):
            value = getattr(self, name)
            if isinstance(value, bool) or int(value) != value or not low <= value <= high:
                raise ValueError(f"{name} must be an integer in {low}..{high}, got {value}")
            object.__setattr__(self, name, int(value))
        if self.threshold_window_min > self.threshold_window_max:
            raise ValueError(f"threshold_window_min {self.threshold_window_min} exceeds "
                             f"threshold_window_max {self.threshold_window_max}")
        if not (np.isfinite(self.bit_cell_margin) and 0 <= self.bit_cell_margin < 0.5):
            raise ValueError(f"bit_cell_margin must be in [0, 0.5), got {self.bit_cell_margin}")
        if not (np.isfinite(self.error_correction_rate) and 0 <= self.error_correction_rate <= 1):
            raise ValueError(f"error_correction_rate must be in [0, 1], got "
                             f"{self.error_correction_rate}")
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
    """One marker found in an image.

    Attributes:
        id: marker id.
        corners: (4, 2) pixels, ArUco order: top-left, top-right, bottom-right, bottom-left of
            the marker image.
        contrast: Michelson contrast (q - b) / (q + b) of the median grey levels half a cell
            outside (q, the white quiet zone) and half a cell inside (b, the black border) the
            marker's outline; nan when not measured (corners from elsewhere).
        bit_margin: how much better the bits read at the cell centres fit this id than any other
            id of the dictionary in any rotation: the second-best code's summed soft-bit
            distance minus this id's, in bits (0 when another code fits as well or better);
            nan when not measured.
    """

    id: int
    corners: np.ndarray
    contrast: float = float("nan")
    bit_margin: float = float("nan")


@dataclass(frozen=True)
class BlockObservation:
    """One block located from its marker in one image.

    Attributes:
        id: marker / block id.
        position: (3,) cube centre, robot frame, metres.
        yaw: radians about the table normal, in (-pi, pi].
        tilt: radians between the marker normal (PnP) and the table normal.
        height_error: metres, the marker's height minus the block-top plane's (from the
            plane-projected size with snapping, from PnP's depth without).
        reprojection_error: RMS pixels of the chosen PnP solution.
        corners: (4, 2) pixels.
        shape_error: RMS distance of the plane-projected corners from the best-fitting square,
            fraction of that square's side (nan without snapping).
    """

    id: int
    position: np.ndarray
    yaw: float
    tilt: float
    height_error: float
    reprojection_error: float
    corners: np.ndarray
    shape_error: float = float("nan")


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
        parameters.perspectiveRemovePixelPerCell = config.bit_pixels_per_cell
        parameters.perspectiveRemoveIgnoredMarginPerCell = config.bit_cell_margin
        parameters.errorCorrectionRate = config.error_correction_rate
        parameters.adaptiveThreshWinSizeMin = config.threshold_window_min
        parameters.adaptiveThreshWinSizeMax = config.threshold_window_max
        dictionary = aruco_dictionary(config.dictionary)
        self._detector = cv2.aruco.ArucoDetector(dictionary, parameters)
        # Marker side in cells: the bits plus the black border on both sides.
        self._cells = dictionary.markerSize + 2 * parameters.markerBorderBits
        # (ids, 4 rotations, bits) every code's bits (1 = white) in reading order, rotation r
        # being the marker image turned by r x 90 degrees.
        self._codes = np.array([[np.rot90(cv2.aruco.Dictionary.getBitsFromByteList(
            dictionary.bytesList[i:i + 1], dictionary.markerSize), -r).ravel()
            for r in range(4)] for i in range(dictionary.bytesList.shape[0])], float)
        # Where _verify_all samples, in cells from the marker's first corner: two rings of
        # 0.5-cell steps half a cell outside (quiet zone) and inside (black border) the
        # outline, then each inner cell's centre (3 x 3 points over its middle 40 %), row by
        # row from the first corner.
        cells = self._cells
        self._cell_corners = np.array([[0, 0], [cells, 0], [cells, cells], [0, cells]],
                                      np.float32)
        rings = []
        for inset in (-0.5, 0.5):
            t = np.arange(inset, cells - inset + 1e-9, 0.5)
            a, b = np.full_like(t, inset), np.full_like(t, cells - inset)
            rings.append(np.concatenate([np.column_stack(side) for side in (
                (t, a), (b, t), (t[::-1], b), (a, t[::-1]))]))
        self._ring_ends = tuple(int(end) for end in np.cumsum([len(r) for r in rings]))
        offsets = (-0.2, 0.0, 0.2)
        bits = [(1.5 + col + du, 1.5 + row + dv) for row in range(cells - 2)
                for col in range(cells - 2) for dv in offsets for du in offsets]
        self._samples = np.concatenate(rings + [np.array(bits)]).reshape(-1, 1, 2).astype(
            np.float32)
        half = config.marker_length / 2.0
        # IPPE_SQUARE's required object-point order, in the marker frame (z out of the face).
        self._object_points = np.array([[-half, half, 0.0], [half, half, 0.0],
                                        [half, -half, 0.0], [-half, -half, 0.0]])
        self._table_from_robot = invert_transform(config.robot_from_table)

    def detect(self, image: np.ndarray, camera: CameraModel | None = None
               ) -> list[MarkerDetection]:
        """Markers in a (H, W) grey or (H, W, 3) BGR uint8 image.

        With ``camera`` (and ``sharpen_amount`` > 0), the candidates the detector could not
        read and the markers that fail verification are read again on a sharpened crop when
        their corners project to a marker-sized square on the block-top plane; a failed marker
        is replaced by what that reading finds over it.
        """
        if image.ndim == 3:
            image = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
        image = self.prefilter(image)
        detections, unread = self._read(image, np.zeros(2))
        if camera is None or self.config.sharpen_amount == 0:
            return detections
        failed = [d for d in detections if self._unverified(d)]
        verified = [d for d in detections if not self._unverified(d)]
        recovered = self._read_sharpened(image, unread + [d.corners for d in failed], verified,
                                         camera)
        replaced = _Footprints([r.corners for r in recovered])
        failed = [d for d in failed
                  if not replaced.overlap(d.corners.mean(axis=0), _longest_side(d.corners))]
        return verified + failed + recovered

    def prefilter(self, grey: np.ndarray) -> np.ndarray:
        """The (H, W) grey frame smoothed by its Gaussian pre-filter (``prefilter_sigma``)."""
        sigma = self.prefilter_sigma(noise_sigma(grey))
        if sigma == 0:
            return grey
        # Taps out to 2.5 sigma: OpenCV's default for uint8 (3 sigma) adds taps that weigh
        # < 0.1 % (the same output on the bench's frames) and costs ~70 % more at 0.8 px.
        size = 2 * math.ceil(2.5 * sigma) + 1
        return cv2.GaussianBlur(grey, (size, size), sigma)

    def prefilter_sigma(self, noise: float) -> float:
        """Pixels, the Gaussian pre-filter of a frame whose noise (``noise_sigma``) is
        ``noise`` grey levels: ``prefilter_sigma``, or more, so that the noise left is about
        ``prefilter_noise_target`` grey levels (at most ``prefilter_sigma_max``)."""
        config = self.config
        if config.prefilter_noise_target == 0:
            return config.prefilter_sigma
        # A Gaussian of sigma s divides white noise's standard deviation by 2 sqrt(pi) s.
        wanted = noise / (2.0 * np.sqrt(np.pi) * config.prefilter_noise_target)
        return float(max(config.prefilter_sigma, min(wanted, config.prefilter_sigma_max)))

    def _unverified(self, detection: MarkerDetection) -> str:
        """Why the image does not confirm ``detection`` (quiet zone, bits); "" when it does
        or when it was not measured (nan)."""
        if detection.contrast < self.config.min_contrast:
            return (f"no white quiet zone around the marker (contrast {detection.contrast:.2f}"
                    f" < {self.config.min_contrast})")
        if detection.bit_margin < self.config.min_bit_margin:
            return (f"marker bits fit id {detection.id} only {detection.bit_margin:.2f} bits "
                    f"better than another id (< {self.config.min_bit_margin}): ambiguous")
        return ""

    def _read(self, grey: np.ndarray, offset: np.ndarray
              ) -> tuple[list[MarkerDetection], list[np.ndarray]]:
        """(markers, (4, 2) corners of unread candidates) the detector finds in ``grey``, in
        pixels of an image of which ``grey`` is the crop starting at ``offset`` (u, v)."""
        corners, ids, rejected = self._detector.detectMarkers(grey)
        ids = [] if ids is None else [int(i) for i in ids.ravel()]
        corners = [c.reshape(4, 2).astype(float) for c in corners]
        detections = [MarkerDetection(i, c + offset, *measured) for i, c, measured in zip(
            ids, corners, self._verify_all(grey, ids, corners))]
        return detections, [c.reshape(4, 2).astype(float) + offset for c in rejected]

    def _read_sharpened(self, grey: np.ndarray, candidates: list[np.ndarray],
                        found: list[MarkerDetection], camera: CameraModel
                        ) -> list[MarkerDetection]:
        """Verified markers read on unsharp-masked crops around the candidates that lie on the
        block-top plane as a marker would, except ids found and candidates over found markers."""
        table_from_camera = self._table_from_robot @ camera.robot_from_camera
        taken = _Footprints([d.corners for d in found])
        ids = {d.id for d in found}
        pad = 3.0 * self.config.sharpen_sigma  # the crop's border does not reach the marker
        recovered = []
        for quad in candidates:
            centre, side = quad.mean(axis=0), _longest_side(quad)
            if taken.overlap(centre, side) or isinstance(
                    self._square_on_top_plane(quad, camera, table_from_camera), str):
                continue
            low = np.maximum(np.floor(centre - side - pad), 0).astype(int)
            high = np.minimum(np.ceil(centre + side + pad),
                              [grey.shape[1], grey.shape[0]]).astype(int)
            crop = grey[low[1]:high[1], low[0]:high[0]]
            smooth = cv2.GaussianBlur(crop, (0, 0), self.config.sharpen_sigma)
            sharp = cv2.addWeighted(crop, 1.0 + self.config.sharpen_amount, smooth,
                                    -self.config.sharpen_amount, 0.0)
            for detection in self._read(sharp, low.astype(float))[0]:
                if (detection.id in ids or self._unverified(detection)
                        or np.linalg.norm(detection.corners.mean(axis=0) - centre) > side / 2):
                    continue
                recovered.append(detection)
                ids.add(detection.id)
                taken.add(detection.corners)
        return recovered

    def _verify_all(self, grey: np.ndarray, marker_ids: list[int],
                    corners: list[np.ndarray]) -> list[tuple[float, float]]:
        """(MarkerDetection.contrast, MarkerDetection.bit_margin) of each marker
        ``marker_ids[i]`` with corners ``corners[i]`` in ``grey``, their samples read in one
        remap."""
        if not marker_ids:
            return []
        pixels = np.concatenate([cv2.perspectiveTransform(
            self._samples, cv2.getPerspectiveTransform(self._cell_corners, c.astype(np.float32)))
            for c in corners]).reshape(1, -1, 2)
        values = cv2.remap(grey, pixels, None, cv2.INTER_LINEAR,
                           borderMode=cv2.BORDER_REPLICATE).reshape(len(corners), -1).astype(float)
        quiet_end, border_end = self._ring_ends
        quiet, border = _medians(values[:, :quiet_end]), _medians(values[:, quiet_end:border_end])
        contrast = (quiet - border) / np.maximum(quiet + border, 1.0)
        bits = self._codes.shape[2]
        levels = values[:, border_end:].reshape(len(corners), bits, -1).mean(axis=2)
        soft = np.clip((levels - border[:, None]) / np.maximum(quiet - border, 1.0)[:, None],
                       0.0, 1.0)
        distances = np.abs(self._codes - soft[:, None, None, :]).sum(axis=3)  # (n, ids, 4)
        rows = np.arange(len(marker_ids))
        own = distances[rows, marker_ids, 0]
        distances[rows, marker_ids] = np.inf
        margin = np.maximum(distances.min(axis=(1, 2)) - own, 0.0)
        return list(zip(contrast.tolist(), margin.tolist()))

    def locate(self, detection: MarkerDetection, camera: CameraModel
               ) -> BlockObservation | str:
        """The block under one marker, or a string saying why it was rejected."""
        unverified = self._unverified(detection)
        if unverified:
            return unverified
        count, rotations, translations, errors = cv2.solvePnPGeneric(
            self._object_points, detection.corners, camera.camera_matrix, camera.distortion,
            flags=cv2.SOLVEPNP_IPPE_SQUARE)
        if count == 0:
            return "solvePnP found no pose"
        table_from_camera = self._table_from_robot @ camera.robot_from_camera
        table_normal = table_from_camera[2, :3]  # in the camera frame
        best = None
        for rvec, tvec, error in zip(rotations, translations, np.ravel(errors)):
            camera_from_marker = cv2.Rodrigues(rvec)[0]
            cos_tilt = float(table_normal @ camera_from_marker[:, 2])
            tilt = math.acos(min(max(cos_tilt, -1.0), 1.0))
            if best is None or tilt < best[0]:
                best = (tilt, camera_from_marker, tvec.ravel(), float(error))
        tilt, camera_from_marker, marker_in_camera, error = best
        if self.config.snap_to_table:
            square = self._square_on_top_plane(detection.corners, camera, table_from_camera)
            if isinstance(square, str):
                return square
            on_plane, shape_error, height_error = square
            centre = on_plane.mean(axis=0)
            # Marker x axis from both x-running edges plus both y-running edges turned by -90.
            tl, tr, br, bl = on_plane[:, :2]
            x_dir = (tr - tl) + (br - bl)
            y_dir = (tl - bl) + (tr - br)
            direction = x_dir + np.array([y_dir[1], -y_dir[0]])
            yaw_table = float(np.arctan2(direction[1], direction[0]))
        else:
            if tilt > self.config.max_tilt:
                return f"marker tilted {np.rad2deg(tilt):.0f} deg from the table normal"
            centre = transform_points(table_from_camera, marker_in_camera)
            height_error = float(centre[2] - self.config.block_size)
            if abs(height_error) > self.config.max_height_error:
                return (f"marker {height_error * 100:+.1f} cm off the block-top plane "
                        f"(not on table)")
            shape_error = float("nan")
            rotation = table_from_camera[:3, :3] @ camera_from_marker
            yaw_table = float(np.arctan2(rotation[1, 0], rotation[0, 0]))
        centre_table = centre - np.array([0.0, 0.0, self.config.block_size / 2.0])
        robot_from_table = self.config.robot_from_table
        position = robot_from_table[:3, :3] @ centre_table + robot_from_table[:3, 3]
        # Yaw of the block's x axis (cos, sin, 0) in the table frame, seen in the robot frame.
        (r00, r01, _), (r10, r11, _) = robot_from_table[:2, :3].tolist()
        c, s = math.cos(yaw_table), math.sin(yaw_table)
        yaw = math.atan2(r10 * c + r11 * s, r00 * c + r01 * s)
        return BlockObservation(detection.id, position, yaw, tilt, height_error, error,
                                detection.corners, shape_error)

    def _square_on_top_plane(self, corners: np.ndarray, camera: CameraModel,
                             table_from_camera: np.ndarray
                             ) -> tuple[np.ndarray, float, float] | str:
        """(on_plane, shape_error, height_error) of four corners whose plane projection is a
        marker-sized square on the block-top plane, or a string saying why they are not."""
        on_plane = self._corners_on_top_plane(corners, camera, table_from_camera)
        if on_plane is None:
            return "viewing ray parallel to or away from the block-top plane"
        side, shape_error = _square_fit(on_plane[:, :2])
        # Central projection between parallel planes scales by the ratio of their distances
        # to the camera, so the projected side tells the marker's height.
        camera_height = table_from_camera[2, 3] - self.config.block_size
        height_error = float(camera_height * (1.0 - self.config.marker_length / side))
        if shape_error > self.config.max_shape_error:
            return (f"marker corners {shape_error * 100:.0f} % of its side off a square on "
                    f"the block-top plane (tilted, or not a marker)")
        if height_error > self.config.max_height_error:
            return (f"marker {height_error * 100:+.1f} cm off the block-top plane "
                    f"(not on table)")
        if side < self.config.marker_length * (1.0 - self.config.max_shrink):
            return (f"marker {100 * (1 - side / self.config.marker_length):.0f} % smaller "
                    f"than expected on the block-top plane ({height_error * 100:+.1f} cm off "
                    f"it: not on table, or not a marker)")
        return on_plane, shape_error, height_error

    def _corners_on_top_plane(self, corners: np.ndarray, camera: CameraModel,
                              table_from_camera: np.ndarray) -> np.ndarray | None:
        """(4, 3) table-frame points where the corners' viewing rays meet the block-top plane."""
        normalised = cv2.undistortPoints(corners.reshape(-1, 1, 2), camera.camera_matrix,
                                         camera.distortion).reshape(-1, 2)
        rays = table_from_camera[:3, :2] @ normalised.T + table_from_camera[:3, 2:3]
        origin = table_from_camera[:3, 3]
        rise = self.config.block_size - origin[2]
        if not np.all(rays[2] * rise > 0):  # every ray reaches the plane in front
            return None
        return origin + (rays * (rise / rays[2])).T

    def process(self, image: np.ndarray, camera: CameraModel) -> FrameResult:
        """Detect, drop duplicated ids, and locate every remaining marker."""
        detections = self.detect(image, camera)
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


# Immerkaer's mask: the difference of two Laplacians, blind to intensity planes and ramps;
# on white noise of standard deviation s its response has standard deviation 6 s.
_NOISE_MASK = np.array([[1, -2, 1], [-2, 4, -2], [1, -2, 1]], np.float32)


def noise_sigma(grey: np.ndarray, step: int = 4) -> float:
    """Grey levels, the standard deviation of a (H, W) uint8 image's white sensor noise.

    Median absolute response of Immerkaer's mask on every ``step``-th pixel of every
    ``step``-th row (subsampled white noise is still white), divided by 0.6745 x 6: edges
    and texture make large responses on a minority of pixels, which the median ignores; a
    noiseless render's flat faces give 0. Resolution 0.25 grey levels (integer responses).
    """
    response = cv2.filter2D(grey[::step, ::step], cv2.CV_16S, _NOISE_MASK)[1:-1, 1:-1]
    magnitude = cv2.convertScaleAbs(response)  # |response|, saturated at 255
    histogram = cv2.calcHist([magnitude], [0], None, [256], [0, 256]).ravel()
    median = float(np.searchsorted(np.cumsum(histogram), 0.5 * magnitude.size))
    return median / (0.6745 * 6.0)


_UNIT_SQUARE = ((-1 + 1j) / 2, (1 + 1j) / 2, (1 - 1j) / 2, (-1 - 1j) / 2)  # ArUco corner order


def _square_fit(points: np.ndarray) -> tuple[float, float]:
    """(side, RMS residual / side) of the square (any size, position, rotation) closest in least
    squares to four (4, 2) points in ArUco corner order."""
    # Plain complex scalars: four points are too few for numpy's per-call cost to pay.
    z = [complex(u, v) for u, v in points.tolist()]
    mean = sum(z) / 4.0
    z = [p - mean for p in z]
    # complex: side * e^(i yaw); the unit square's squared norm is 2.
    scale = sum(m.conjugate() * p for m, p in zip(_UNIT_SQUARE, z)) / 2.0
    side = abs(scale)
    if side == 0:
        return 0.0, float("inf")
    residual = math.sqrt(sum(abs(p - scale * m) ** 2 for m, p in zip(_UNIT_SQUARE, z)) / 4.0)
    return float(side), float(residual / side)


def _medians(values: np.ndarray) -> np.ndarray:
    """np.median of each row of a short (n, m) array, without its per-call overhead."""
    ordered = np.sort(values, axis=1)
    m = values.shape[1]
    return 0.5 * (ordered[:, (m - 1) // 2] + ordered[:, m // 2])


class _Footprints:
    """Centres and longest sides of quadrilaterals, for overlap tests: two overlap when their
    centres are closer than the longer one's side."""

    def __init__(self, quads: list[np.ndarray]) -> None:
        self.centres = [q.mean(axis=0) for q in quads]
        self.sides = [_longest_side(q) for q in quads]

    def add(self, quad: np.ndarray) -> None:
        self.centres.append(quad.mean(axis=0))
        self.sides.append(_longest_side(quad))

    def overlap(self, centre: np.ndarray, side: float) -> bool:
        if not self.centres:
            return False
        distance = np.hypot(*(np.asarray(self.centres) - centre).T)
        return bool(np.any(distance < np.maximum(self.sides, side)))


def _longest_side(corners: np.ndarray) -> float:
    """Pixels, the longest side of a (4, 2) quadrilateral."""
    return float(np.hypot(*(corners[[1, 2, 3, 0]] - corners).T).max())

