"""ZED BODY_18 keypoint layout and the arm geometry convention shared by sim and perception.

The ZED SDK's BODY_18 format (OpenPose-like) has no hand keypoints: an arm is shoulder, elbow,
wrist. The arm obstacle model is a forearm cylinder elbow→wrist and a hand sphere centred
``hand_offset`` metres beyond the wrist along the forearm direction. The sim builds its arms in
exactly this way, publishes the keypoints, and perception inverts it (hrc_perception).
"""

from __future__ import annotations

import numpy as np

from .types import Side

LAYOUT_BODY_18 = "ZED_BODY_18"

BODY_18_NAMES: tuple[str, ...] = (
    "nose", "neck",
    "right_shoulder", "right_elbow", "right_wrist",
    "left_shoulder", "left_elbow", "left_wrist",
    "right_hip", "right_knee", "right_ankle",
    "left_hip", "left_knee", "left_ankle",
    "right_eye", "left_eye", "right_ear", "left_ear",
)
BODY_18_INDEX: dict[str, int] = {name: i for i, name in enumerate(BODY_18_NAMES)}

# Per side: (shoulder, elbow, wrist) keypoint indices.
ARM_KEYPOINTS: dict[Side, tuple[int, int, int]] = {
    Side.LEFT: (BODY_18_INDEX["left_shoulder"], BODY_18_INDEX["left_elbow"],
                BODY_18_INDEX["left_wrist"]),
    Side.RIGHT: (BODY_18_INDEX["right_shoulder"], BODY_18_INDEX["right_elbow"],
                 BODY_18_INDEX["right_wrist"]),
}

# Metres from the wrist keypoint to the hand-sphere centre, along elbow→wrist.
DEFAULT_HAND_OFFSET = 0.08


def hand_centre(elbow: np.ndarray, wrist: np.ndarray, hand_offset: float) -> np.ndarray:
    """(3,) hand-sphere centre from (3,) elbow and wrist positions (metres)."""
    axis = np.asarray(wrist, float) - np.asarray(elbow, float)
    length = float(np.linalg.norm(axis))
    if not np.isfinite(length) or length < 1e-6:
        raise ValueError("elbow and wrist coincide: forearm direction undefined")
    return np.asarray(wrist, float) + hand_offset * axis / length
