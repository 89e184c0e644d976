"""Why a known block's marker can be missing from a frame: out of view, or under a human arm.

A block's top face is sampled at its centre and four corners (robot frame, table assumed level
with z up); the marker counts as occluded when the line of sight from the optical centre to any
sample passes within ``radius + margin`` of a human-arm capsule's axis.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from hrc_domain.geometry import segment_distance_one as segment_distance
from hrc_domain.types import Capsule

from .camera import CameraModel
from .tasks import MissExplainer, TrackedBlock

__all__ = ["miss_explainer", "segment_distance", "top_face_samples"]


def top_face_samples(position: np.ndarray, yaw: float, block_size: float) -> np.ndarray:
    """(5, 3) top-face centre and corners of a level block centred at ``position``."""
    c, s = np.cos(yaw), np.sin(yaw)
    half = block_size / 2.0
    local = np.array([[0, 0], [1, 1], [1, -1], [-1, 1], [-1, -1]]) * half
    xy = local @ np.array([[c, s], [-s, c]])
    return np.column_stack([position[0] + xy[:, 0], position[1] + xy[:, 1],
                            np.full(5, position[2] + half)])


def miss_explainer(camera: CameraModel, arms: Sequence[Capsule], block_size: float,
                   margin: float = 0.01, image_margin_px: float = 4.0) -> MissExplainer:
    """A MissExplainer for one frame: the camera that took it and the arms at that time."""

    def explain(block: TrackedBlock) -> str:
        samples = top_face_samples(block.position, block.yaw, block_size)
        if not np.all(camera.in_view(samples, image_margin_px)):
            return "out of view"
        eye = camera.position
        for capsule in arms:
            for sample in samples:
                distance = segment_distance(eye, sample, capsule.start, capsule.end)
                if distance < capsule.radius + margin:
                    return f"under the {capsule.side.name.lower()} arm"
        return ""

    return explain
