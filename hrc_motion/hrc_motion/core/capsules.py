"""The Panda's conservative link capsules and the batched distance geometry used to check them.

``PANDA_CAPSULES`` holds one capsule per collision mesh of the pybullet_data Panda URDF
(link0..link7, hand, two fingers), each enclosing every vertex of its mesh (hence its convex
hull, which is what pybullet collides) plus ``MESH_PADDING``. They were fitted with
``fit_capsule`` (minimum-volume search over axis directions) on the meshes' vertices;
tests/motion/test_collision.py re-checks enclosure and that they never miss a pybullet mesh
contact.

Distances here are between segments (capsule axes: ``segment_distance``, hrc_domain.geometry's,
re-exported) or a segment and an axis-aligned box; a capsule pair collides when the axis
distance is below the sum of radii. All functions
broadcast over leading dimensions: points are (..., 3) float64 metres.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from hrc_domain.geometry import segment_distance  # noqa: F401 (re-exported)

from hrc_motion.core.kinematics import FRAME_INDEX

MESH_PADDING = 0.002  # metres added to every fitted radius (pybullet's contact margin)


class LinkCapsule(NamedTuple):
    """A capsule fixed to one link frame.

    Attributes:
        frame: index into kinematics.FRAME_NAMES.
        start, end: (3,) metres, axis end points in that link's frame.
        radius: metres (fitted radius + MESH_PADDING).
        mesh: the collision mesh file stem it encloses.
    """

    frame: int
    start: tuple[float, float, float]
    end: tuple[float, float, float]
    radius: float
    mesh: str


def _capsule(frame: str, start, end, fitted_radius: float, mesh: str) -> LinkCapsule:
    return LinkCapsule(FRAME_INDEX[frame], start, end, fitted_radius + MESH_PADDING, mesh)


# Fitted by fit_capsule on the mesh's vertices; the right finger's mesh is turned by pi about
# z in the URDF, so its capsule is the left one's with x and y negated.
PANDA_CAPSULES: tuple[LinkCapsule, ...] = (
    _capsule("panda_link0", (-0.0002, 0.0, 0.0511), (-0.0569, -0.0001, 0.0177), 0.1047, "link0"),
    _capsule("panda_link1", (0.0, -0.0538, 0.0028), (-0.0001, -0.0006, -0.1405), 0.0760, "link1"),
    _capsule(
        "panda_link2", (-0.0001, 0.0027, 0.0538), (-0.0012, -0.1436, 0.0012), 0.0759, "link2"
    ),
    _capsule("panda_link3", (0.0832, 0.0427, 0.0007), (0.0008, 0.0009, -0.0811), 0.0692, "link3"),
    _capsule("panda_link4", (0.0001, -0.0001, 0.0425), (-0.0814, 0.0835, 0.0004), 0.0694, "link4"),
    _capsule("panda_link5", (0.0, 0.0639, 0.0023), (0.0004, 0.0103, -0.2425), 0.0675, "link5"),
    _capsule("panda_link6", (0.0882, 0.0083, -0.0001), (0.0208, 0.0109, 0.0051), 0.0745, "link6"),
    _capsule("panda_link7", (-0.0051, -0.0050, 0.0734), (0.0330, 0.0331, 0.0801), 0.0493, "link7"),
    _capsule("panda_hand", (0.0, -0.0839, 0.0198), (0.0001, 0.0618, 0.0309), 0.0485, "hand"),
    _capsule(
        "panda_leftfinger", (0.0001, 0.0106, 0.0427), (0.0, 0.0144, 0.0042), 0.0163, "finger"
    ),
    _capsule(
        "panda_rightfinger", (-0.0001, -0.0106, 0.0427), (0.0, -0.0144, 0.0042), 0.0163, "finger"
    ),
)
# The base sits on the table: it is checked against the human arms only.
BASE_CAPSULE_INDEX = 0


def _fit_along(
    vertices: np.ndarray, axis: np.ndarray
) -> tuple[float, np.ndarray, np.ndarray, float]:
    """Smallest capsule with the given axis direction enclosing the vertices (volume first)."""
    axis = axis / np.linalg.norm(axis)
    helper = np.array([1.0, 0, 0]) if abs(axis[0]) < 0.9 else np.array([0, 1.0, 0])
    e1 = np.cross(axis, helper)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis, e1)
    along = vertices @ axis
    plane = np.stack([vertices @ e1, vertices @ e2], axis=1)
    centre = plane.mean(axis=0)
    for step in range(400):  # Badoiu–Clarkson approximation of the minimum enclosing circle
        far = plane[np.argmax(np.linalg.norm(plane - centre, axis=1))]
        centre = centre + (far - centre) / (step + 2)
    rho = np.linalg.norm(plane - centre, axis=1)
    best = None
    for radius in np.linspace(rho.max(), 1.6 * rho.max(), 40):
        half_chord = np.sqrt(np.maximum(radius**2 - rho**2, 0.0))
        top, bottom = (along - half_chord).max(), (along + half_chord).min()
        top = max(top, bottom)
        volume = np.pi * radius**2 * (top - bottom) + 4.0 / 3.0 * np.pi * radius**3
        if best is None or volume < best[0]:
            base = centre[0] * e1 + centre[1] * e2
            best = (volume, base + bottom * axis, base + top * axis, float(radius))
    return best


def fit_capsule(
    vertices: np.ndarray, seed: int = 0, directions: int = 600
) -> tuple[np.ndarray, np.ndarray, float]:
    """Enclosing capsule (start (3,), end (3,), radius) of (V, 3) vertices, near minimum volume.

    Searches ``directions`` random axis directions (plus the principal and coordinate axes),
    then refines around the best three times with ``directions // 3`` perturbations each.
    """
    rng = np.random.default_rng(seed)
    refinements = max(1, directions // 3)
    directions = rng.normal(size=(directions, 3))
    principal = np.linalg.svd(vertices - vertices.mean(axis=0))[2][0]
    directions = np.vstack([principal, np.eye(3), directions])
    best = min((_fit_along(vertices, d) for d in directions), key=lambda fit: fit[0])
    for spread in (0.1, 0.03, 0.01):
        axis = best[2] - best[1]
        if np.linalg.norm(axis) < 1e-9:
            break
        candidates = axis / np.linalg.norm(axis) + spread * rng.normal(size=(refinements, 3))
        refined = min((_fit_along(vertices, d) for d in candidates), key=lambda fit: fit[0])
        best = min(best, refined, key=lambda fit: fit[0])
    return best[1], best[2], best[3]


def segment_box_distance(p0, p1, box_low, box_high) -> np.ndarray:
    """Distance from segments p0–p1 (..., 3) to the axis-aligned box [low, high] (3,), exact.

    The squared distance along the segment is a convex piecewise quadratic in the segment
    parameter; its pieces change where a coordinate crosses a box face, so the minimum is at
    the clipped stationary point of one piece. 0 when the segment touches or enters the box.
    """
    p0 = np.asarray(p0, dtype=np.float64)
    direction = np.asarray(p1, dtype=np.float64) - p0
    low, high = np.asarray(box_low, dtype=np.float64), np.asarray(box_high, dtype=np.float64)
    safe = np.where(np.abs(direction) > 1e-12, direction, 1e-12)
    crossings = np.concatenate([(low - p0) / safe, (high - p0) / safe], axis=-1)
    knots = np.sort(np.clip(crossings, 0.0, 1.0), axis=-1)
    zeros, ones = np.zeros(knots.shape[:-1] + (1,)), np.ones(knots.shape[:-1] + (1,))
    knots = np.concatenate([zeros, knots, ones], axis=-1)  # (..., 8)
    start, stop = knots[..., :-1], knots[..., 1:]  # 7 pieces
    middle = 0.5 * (start + stop)
    at_middle = p0[..., None, :] + middle[..., None] * direction[..., None, :]  # (..., 7, 3)
    bound = np.where(at_middle < low, low, np.where(at_middle > high, high, np.nan))
    active = ~np.isnan(bound)
    offset = np.where(active, p0[..., None, :] - np.nan_to_num(bound), 0.0)
    slope = np.where(active, direction[..., None, :], 0.0)
    numerator = -(offset * slope).sum(-1)
    curvature = (slope * slope).sum(-1)
    stationary = np.where(
        curvature > 1e-18, numerator / np.where(curvature > 1e-18, curvature, 1), middle
    )
    candidates = np.concatenate([np.clip(stationary, start, stop), knots], axis=-1)
    points = p0[..., None, :] + candidates[..., None] * direction[..., None, :]
    excess = np.maximum(np.maximum(low - points, points - high), 0.0)
    return np.sqrt((excess * excess).sum(-1).min(-1))
