"""Human arm geometry from hand positions: capsules (what planners avoid) and BODY_18 keypoints.

Convention (core/skeleton.py): a forearm is a cylinder elbow -> wrist of ``forearm_length``, the
hand a sphere centred ``hand_offset`` beyond the wrist along the forearm. The human stands at
+x facing the robot (-x), so the human's left shoulder is at -y. Each forearm lies in the
horizontal plane z = ``scene.arm_height`` and points from its shoulder towards its hand.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from hrc_domain.scene import SceneConfig
from hrc_domain.skeleton import ARM_KEYPOINTS, BODY_18_INDEX, BODY_18_NAMES, DEFAULT_HAND_OFFSET
from hrc_domain.types import CapsuleKind, HumanArmsState, Side

SIDES: tuple[Side, Side] = (Side.LEFT, Side.RIGHT)  # row order of (2, 2) hand arrays

SHOULDER_HALF_WIDTH = 0.20  # metres, |y| of each shoulder
SHOULDER_BEHIND_EDGE = 0.15  # metres, shoulders this far beyond the table edge (+x)
SHOULDER_ABOVE_ARM = 0.30  # metres, shoulder height above the forearm plane


@dataclass(frozen=True)
class ArmPose:
    """One arm's keypoints, (3,) float64 metres world frame each."""

    side: Side
    shoulder: np.ndarray
    elbow: np.ndarray
    wrist: np.ndarray
    hand: np.ndarray


def shoulder_position(scene: SceneConfig, side: Side) -> np.ndarray:
    """(3,) shoulder keypoint of ``side``, metres."""
    return np.array([*_shoulder_xy(scene, side), scene.arm_height + SHOULDER_ABOVE_ARM])


Point = tuple[float, float, float]
ArmPoints = tuple[Point, Point, Point]  # elbow, wrist, hand-sphere centre; metres


def arm_points(hands_xy: np.ndarray, scene: SceneConfig,
               hand_offset: float = DEFAULT_HAND_OFFSET) -> tuple[ArmPoints, ArmPoints]:
    """Elbow, wrist and hand-sphere centre of both arms (SIDES order) from (2, 2) hand-sphere
    centres (left, right), as plain floats: what `arm_poses` holds, for the per-tick path
    (the World places the arm bodies and builds their capsules from these every tick)."""
    hands_xy = np.asarray(hands_xy, dtype=float).reshape(2, 2)
    height, forearm = float(scene.arm_height), float(scene.forearm_length)
    points = []
    for side, (hand_x, hand_y) in zip(SIDES, hands_xy.tolist(), strict=True):
        shoulder_x, shoulder_y = _shoulder_xy(scene, side)
        dx, dy = hand_x - shoulder_x, hand_y - shoulder_y
        norm = math.hypot(dx, dy)
        # A hand right under its shoulder has no forearm direction: point it at the robot.
        ux, uy = (dx / norm, dy / norm) if norm > 1e-6 else (-1.0, 0.0)
        wrist_x, wrist_y = hand_x - hand_offset * ux, hand_y - hand_offset * uy
        points.append(((wrist_x - forearm * ux, wrist_y - forearm * uy, height),
                       (wrist_x, wrist_y, height), (hand_x, hand_y, height)))
    return points[0], points[1]


def _shoulder_xy(scene: SceneConfig, side: Side) -> tuple[float, float]:
    """x and y of ``side``'s shoulder keypoint, metres, as floats (the per-tick path)."""
    y = -SHOULDER_HALF_WIDTH if side == Side.LEFT else SHOULDER_HALF_WIDTH
    return float(scene.human_side_x + SHOULDER_BEHIND_EDGE), float(y)


def poses_from_points(points, scene: SceneConfig) -> tuple[ArmPose, ArmPose]:
    """The ArmPoses (shoulder included) of `arm_points` output."""
    left, right = (ArmPose(side, shoulder_position(scene, side), np.array(elbow),
                           np.array(wrist), np.array(hand))
                   for side, (elbow, wrist, hand) in zip(SIDES, points, strict=True))
    return left, right


def arm_poses(hands_xy: np.ndarray, scene: SceneConfig,
              hand_offset: float = DEFAULT_HAND_OFFSET) -> tuple[ArmPose, ArmPose]:
    """Keypoints of both arms from (2, 2) hand-sphere centres (left, right), metres."""
    return poses_from_points(arm_points(hands_xy, scene, hand_offset), scene)


_LAYOUT_SIDES = (Side.LEFT, Side.LEFT, Side.RIGHT, Side.RIGHT)
_LAYOUT_KINDS = (CapsuleKind.CYLINDER, CapsuleKind.SPHERE) * 2


def arms_state_from_points(stamp: float, points, scene: SceneConfig) -> HumanArmsState:
    """HumanArmsState at ``stamp`` (seconds) of `arm_points` output ((elbow, wrist,
    hand-sphere centre) float triples per arm): per arm a forearm cylinder (elbow -> wrist)
    and a hand sphere, in SIDES order, its `arrays` built from the points directly."""
    forearm, hand = float(scene.forearm_radius), float(scene.hand_radius)
    if not (math.isfinite(forearm) and forearm > 0 and math.isfinite(hand) and hand > 0):
        raise ValueError(f"arm radii must be finite and > 0, got {forearm}, {hand}")
    (left_elbow, left_wrist, left_hand), (right_elbow, right_wrist, right_hand) = points
    # Validated here once (finite floats), not again per Capsule (every tick).
    if not all(map(math.isfinite, (*left_elbow, *left_wrist, *left_hand, *right_elbow,
                                   *right_wrist, *right_hand))):
        raise ValueError("arm keypoints must be finite")
    starts = np.array((left_elbow, left_hand, right_elbow, right_hand), dtype=np.float64)
    ends = np.array((left_wrist, left_hand, right_wrist, right_hand), dtype=np.float64)
    radii = np.array((forearm, hand, forearm, hand))
    return HumanArmsState.of_arrays(stamp, _LAYOUT_SIDES, _LAYOUT_KINDS, starts, ends, radii)


def arms_state(hands_xy: np.ndarray, scene: SceneConfig, stamp: float,
               hand_offset: float = DEFAULT_HAND_OFFSET) -> HumanArmsState:
    """HumanArmsState (4 capsules) for (2, 2) hand positions at time ``stamp`` (seconds)."""
    return arms_state_from_points(stamp, arm_points(hands_xy, scene, hand_offset), scene)


def body18_keypoints(poses) -> tuple[np.ndarray, np.ndarray]:
    """ZED BODY_18 keypoints (18, 3) metres and confidences (18,) in [0, 1].

    Shoulders, elbows, wrists, neck and nose are given (confidence 1); the rest (hips, legs,
    eyes, ears: hidden by the table or irrelevant) are zeros with confidence 0.
    """
    keypoints = np.zeros((len(BODY_18_NAMES), 3))
    confidences = np.zeros(len(BODY_18_NAMES), dtype=np.float32)
    for pose in poses:
        for index, point in zip(ARM_KEYPOINTS[pose.side], (pose.shoulder, pose.elbow, pose.wrist),
                                strict=True):
            keypoints[index] = point
            confidences[index] = 1.0
    neck = 0.5 * (poses[0].shoulder + poses[1].shoulder)
    keypoints[BODY_18_INDEX["neck"]] = neck
    keypoints[BODY_18_INDEX["nose"]] = neck + np.array([-0.08, 0.0, 0.20])
    confidences[BODY_18_INDEX["neck"]] = confidences[BODY_18_INDEX["nose"]] = 1.0
    return keypoints, confidences


def segment_pose(start, end) -> tuple[list, list]:
    """Midpoint (3,) and quaternion (x, y, z, w) turning local +z onto start -> end.

    The pose of a cylinder primitive (PyBullet bodies, RViz markers) along a segment.
    """
    (x0, y0, z0), (x1, y1, z1) = (float(v) for v in start), (float(v) for v in end)
    length = math.dist((x0, y0, z0), (x1, y1, z1))
    ax, ay, az = (x1 - x0) / length, (y1 - y0) / length, (z1 - z0) / length
    # cross(z, axis) = (-ay, ax, 0); its norm is the sine of the turning angle.
    sin, cos = math.hypot(ax, ay), az
    if sin < 1e-9:
        quat = [0.0, 0.0, 0.0, 1.0] if cos > 0 else [1.0, 0.0, 0.0, 0.0]
    else:
        half = math.atan2(sin, cos) / 2
        scale = math.sin(half) / sin
        quat = [-ay * scale, ax * scale, 0.0, math.cos(half)]
    return [(x0 + x1) / 2, (y0 + y1) / 2, (z0 + z1) / 2], quat
