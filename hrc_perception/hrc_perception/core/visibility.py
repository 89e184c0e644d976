"""Why a known block's marker can be missing from a frame: out of view, or under a human arm.

A block's top face is sampled at its centre and four corners (robot frame, table assumed level
with z up); the marker counts as occluded when the line of sight from the optical centre to any
sample passes within ``radius + margin`` of a human-arm capsule's axis.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from hrc_domain.types import Capsule

from .camera import CameraModel
from .tasks import MissExplainer, TrackedBlock


def segment_distance(p0: np.ndarray, p1: np.ndarray, q0: np.ndarray, q1: np.ndarray) -> float:
    """Shortest distance in metres between segments p0-p1 and q0-q1 ((3,) each)."""
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a, e, f = float(d1 @ d1), float(d2 @ d2), float(d2 @ r)
    if a < 1e-12 and e < 1e-12:
        return float(np.linalg.norm(r))
    if a < 1e-12:
        s, t = 0.0, np.clip(f / e, 0.0, 1.0)
    else:
        c = float(d1 @ r)
        if e < 1e-12:
            s, t = np.clip(-c / a, 0.0, 1.0), 0.0
        else:
            b = float(d1 @ d2)
            denominator = a * e - b * b
            s = np.clip((b * f - c * e) / denominator, 0.0, 1.0) if denominator > 1e-12 else 0.0
            t = (b * s + f) / e
            if t < 0.0:
                s, t = np.clip(-c / a, 0.0, 1.0), 0.0
            elif t > 1.0:
                s, t = np.clip((b - c) / a, 0.0, 1.0), 1.0
    return float(np.linalg.norm(p0 + d1 * s - (q0 + d2 * t)))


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
