"""Human-arm obstacles from body-tracking keypoints (paper section IV-B, ZED 2 skeleton).

Input: one body's keypoints in the ZED BODY_18 layout (``hrc_domain.skeleton``), metres, in the
skeleton's frame, with per-keypoint confidences in [0, 1]. Output, per arm: a forearm cylinder
elbow→wrist and a hand sphere centred ``hand_offset`` beyond the wrist along the forearm (the
shared convention of ``hrc_domain.skeleton.hand_centre``), in the robot base frame.

Mapping a ZED 2 body-tracking output onto this (ZED SDK 3.x/4.x, ``BODY_FORMAT.BODY_18``):

- ``sl.BodyData.keypoint`` is an (18, 3) array in the order of ``BODY_18_NAMES``: index 2/3/4 =
  right shoulder/elbow/wrist, 5/6/7 = left shoulder/elbow/wrist (the person's own left/right).
  Only elbow and wrist are used (BODY_18 has no hand keypoints; the hand is extrapolated).
- ``sl.BodyData.keypoint_confidence`` is 0..100 (NaN for undetected keypoints): divide by 100
  (the Skeleton message carries 0..1); NaN keypoints/confidences are rejected here anyway.
- Set ``RuntimeParameters.measure3D_reference_frame = REFERENCE_FRAME.CAMERA`` and
  ``InitParameters.coordinate_units = UNIT.METER``; the keypoints are then in the ZED left-camera
  frame in the chosen ``coordinate_system`` (``RIGHT_HANDED_Z_UP_X_FWD`` matches ROS REP 103).
  ``T_robot_skeleton`` (the ``skeleton.extrinsic`` parameter) is that camera frame's pose in the
  robot base frame, e.g. from a hand-eye calibration; identity when the source already publishes
  in the robot frame (the sim does).
- ``sl.Bodies.timestamp`` is the image time: use it as the Skeleton header stamp.

Rejection and staleness: an arm whose elbow or wrist is non-finite, below ``min_confidence``, or
gives a forearm length outside ``forearm_length_range`` is rejected for that observation. The
tracker then reuses that arm's last good capsules while they are younger than ``stale_after``
seconds (a single dropped keypoint does not make the arm vanish); older than that, no arms state
is produced at all, so consumers see their data age and hold (never a missing arm taken as
"no arm there").
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from hrc_domain.scene import default_cell
from hrc_domain.skeleton import (
    ARM_KEYPOINTS,
    BODY_18_NAMES,
    DEFAULT_HAND_OFFSET,
    LAYOUT_BODY_18,
    hand_centre,
)
from hrc_domain.types import Capsule, CapsuleKind, HumanArmsState, Side

from .frames import transform_points

_SCENE = default_cell()
SUPPORTED_LAYOUTS: dict[str, int] = {LAYOUT_BODY_18: len(BODY_18_NAMES)}


@dataclass(frozen=True)
class SkeletonObservation:
    """One body's keypoints as a body tracker reports them.

    Attributes:
        stamp: observation time, seconds (the image time of the tracker).
        layout: keypoint layout name, e.g. "ZED_BODY_18".
        keypoints: (N, 3) float64, metres, in the skeleton source's frame.
        confidences: (N,) float64 in [0, 1]; 0 means not detected.
    """

    stamp: float
    layout: str
    keypoints: np.ndarray
    confidences: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "keypoints", np.asarray(self.keypoints, dtype=float))
        object.__setattr__(self, "confidences", np.asarray(self.confidences, dtype=float))


@dataclass(frozen=True)
class ArmModelConfig:
    """Arm obstacle model and rejection thresholds.

    Attributes:
        forearm_radius, hand_radius: metres (default: the scene's arm model).
        hand_offset: metres from the wrist to the hand-sphere centre along elbow→wrist.
        inflation: metres added to both radii to cover keypoint error (not the consumer's safety
            margin, which ArmCapsule.radius excludes by contract; 0 by default).
        min_confidence: keypoints below this confidence (0..1) are rejected.
        forearm_length_range: (min, max) metres of a plausible elbow→wrist distance.
        stale_after: seconds after which an arm's last good capsules may no longer be reused,
            and after which an observation is too old to be turned into arms.
    """

    forearm_radius: float = _SCENE.forearm_radius
    hand_radius: float = _SCENE.hand_radius
    hand_offset: float = DEFAULT_HAND_OFFSET
    inflation: float = 0.0
    min_confidence: float = 0.5
    forearm_length_range: tuple[float, float] = (0.05, 0.60)
    stale_after: float = 0.5

    def __post_init__(self) -> None:
        for name in ("forearm_radius", "hand_radius", "stale_after"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be finite and > 0, got {value}")
        for name in ("hand_offset", "inflation"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be finite and >= 0, got {value}")
        if not 0.0 <= self.min_confidence <= 1.0:
            raise ValueError(f"min_confidence must lie in [0, 1], got {self.min_confidence}")
        low, high = (float(v) for v in self.forearm_length_range)
        if not 0.0 < low < high:
            raise ValueError(f"forearm_length_range must be 0 < min < max, got ({low}, {high})")


def validate_observation(observation: SkeletonObservation) -> None:
    """Raise ValueError when a whole observation is unusable (layout, sizes, confidence range)."""
    expected = SUPPORTED_LAYOUTS.get(observation.layout)
    if expected is None:
        raise ValueError(f"unknown skeleton layout '{observation.layout}' "
                         f"(supported: {', '.join(SUPPORTED_LAYOUTS)})")
    if observation.keypoints.shape != (expected, 3):
        raise ValueError(f"layout {observation.layout} needs {expected} keypoints, got array of "
                         f"shape {observation.keypoints.shape}")
    if observation.confidences.shape != (expected,):
        raise ValueError(f"layout {observation.layout} needs {expected} confidences, got "
                         f"{observation.confidences.size}")
    finite = observation.confidences[np.isfinite(observation.confidences)]
    if finite.size and (finite.min() < 0.0 or finite.max() > 1.0):
        raise ValueError("confidences must lie in [0, 1] (a ZED SDK reports 0..100: divide by "
                         f"100), got range [{finite.min():g}, {finite.max():g}]")
    if not np.isfinite(observation.stamp):
        raise ValueError(f"observation stamp must be finite, got {observation.stamp}")


def arm_capsules(side: Side, elbow: np.ndarray, wrist: np.ndarray,
                 config: ArmModelConfig) -> tuple[Capsule, Capsule]:
    """(forearm cylinder, hand sphere) of one arm from (3,) elbow and wrist points (metres)."""
    elbow, wrist = np.asarray(elbow, float), np.asarray(wrist, float)
    hand = hand_centre(elbow, wrist, config.hand_offset)
    cylinder = Capsule(side, CapsuleKind.CYLINDER, elbow, wrist,
                       config.forearm_radius + config.inflation)
    sphere = Capsule(side, CapsuleKind.SPHERE, hand, hand, config.hand_radius + config.inflation)
    return cylinder, sphere


@dataclass(frozen=True)
class ArmsFromSkeleton:
    """What one observation says about each arm.

    Attributes:
        arms: per accepted side, its (cylinder, sphere) in the robot frame.
        rejected: per rejected side, why (human-readable).
    """

    arms: dict[Side, tuple[Capsule, Capsule]] = field(default_factory=dict)
    rejected: dict[Side, str] = field(default_factory=dict)


def skeleton_to_arms(observation: SkeletonObservation, config: ArmModelConfig,
                     robot_from_skeleton: np.ndarray) -> ArmsFromSkeleton:
    """Build each arm's capsules, in the robot frame, from one observation.

    Args:
        observation: the keypoints (validated here: see ``validate_observation``).
        config: radii, offsets and rejection thresholds.
        robot_from_skeleton: (4, 4) transform T_robot_skeleton.

    Raises:
        ValueError: the observation as a whole is unusable.
    """
    validate_observation(observation)
    result = ArmsFromSkeleton()
    for side in Side:
        _, elbow_index, wrist_index = ARM_KEYPOINTS[side]
        indices = [elbow_index, wrist_index]
        points = observation.keypoints[indices]
        confidences = observation.confidences[indices]
        if not np.all(np.isfinite(points)):
            result.rejected[side] = "non-finite elbow/wrist keypoint"
            continue
        if not np.all(confidences >= config.min_confidence):  # NaN compares False: rejected
            result.rejected[side] = (f"elbow/wrist confidence {np.round(confidences, 2).tolist()}"
                                     f" below {config.min_confidence}")
            continue
        elbow, wrist = transform_points(robot_from_skeleton, points)
        length = float(np.linalg.norm(wrist - elbow))
        low, high = config.forearm_length_range
        if not low <= length <= high:
            result.rejected[side] = (f"forearm length {length:.3f} m outside "
                                     f"[{low}, {high}] m")
            continue
        result.arms[side] = arm_capsules(side, elbow, wrist, config)
    return result


@dataclass(frozen=True)
class ArmsUpdate:
    """Outcome of feeding one observation to the tracker.

    Attributes:
        state: both arms (stamp = the oldest observation contributing), or None when no
            up-to-date estimate of both arms exists (consumers must then hold).
        rejected: per side, why this observation's keypoints were not used.
        reused: sides whose capsules were carried over from an earlier observation.
        error: set when the whole observation was unusable (then state is None or reused).
    """

    state: HumanArmsState | None
    rejected: dict[Side, str] = field(default_factory=dict)
    reused: tuple[Side, ...] = ()
    error: str = ""


class ArmTracker:
    """Keeps each arm's last good capsules and decides what may be published as current.

    Args:
        config: arm model and thresholds.
        robot_from_skeleton: (4, 4) T_robot_skeleton, the skeleton frame's pose in the robot frame.
    """

    def __init__(self, config: ArmModelConfig, robot_from_skeleton: np.ndarray) -> None:
        self.config = config
        self.robot_from_skeleton = np.asarray(robot_from_skeleton, dtype=float)
        if self.robot_from_skeleton.shape != (4, 4):
            raise ValueError("robot_from_skeleton must be a 4x4 transform")
        self._last: dict[Side, tuple[float, tuple[Capsule, Capsule]]] = {}

    def reset(self) -> None:
        """Forget every arm (e.g. after a time jump)."""
        self._last.clear()

    def update(self, observation: SkeletonObservation, now: float | None = None) -> ArmsUpdate:
        """Fold in one observation; ``now`` (seconds, same clock as stamps) rejects old data."""
        if now is not None and now - observation.stamp > self.config.stale_after:
            return ArmsUpdate(None, error=f"skeleton is {now - observation.stamp:.3f} s old "
                                          f"(stale_after {self.config.stale_after} s)")
        if self._last and observation.stamp < max(t for t, _ in self._last.values()):
            self.reset()  # the clock jumped back (e.g. a sim reset): older capsules are void
        try:
            observed = skeleton_to_arms(observation, self.config, self.robot_from_skeleton)
        except ValueError as exc:
            return ArmsUpdate(None, error=str(exc))
        for side, capsules in observed.arms.items():
            self._last[side] = (observation.stamp, capsules)
        return ArmsUpdate(self.current(observation.stamp), observed.rejected,
                          tuple(side for side in Side if side not in observed.arms
                                and side in self._last))

    def current(self, now: float) -> HumanArmsState | None:
        """Both arms if each was seen within ``stale_after`` of ``now`` (seconds), else None."""
        if any(side not in self._last for side in Side):
            return None
        stamps = [self._last[side][0] for side in Side]
        if now - min(stamps) > self.config.stale_after:
            return None
        capsules = tuple(c for side in Side for c in self._last[side][1])
        return HumanArmsState(stamp=min(stamps), capsules=capsules)

    def is_stale(self, now: float) -> bool:
        """True when no current estimate of both arms exists at ``now`` (seconds)."""
        return self.current(now) is None
