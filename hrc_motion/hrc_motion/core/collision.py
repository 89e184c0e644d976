"""Collision model of the Panda against the human's arms, the table and the bin.

Geometry (robot base frame = world, metres):
- robot: the conservative link capsules of ``capsules.PANDA_CAPSULES`` (they enclose the URDF
  collision meshes; verified to never miss a pybullet mesh contact);
- human arms: ``hrc_sim.core.types.Capsule`` primitives (forearm capsule, hand sphere), their
  radius grown by ``inflation`` (the safety margin);
- table: everything below z = ``static_margin`` (the base link is exempt, it stands on it);
- bin: a solid box over ``scene.bin_center`` of ``scene.bin_size`` (floor to wall top) grown
  by ``static_margin`` — the gripper drops blocks from above its rim, never inside.

Two checkers answer the same question on the same geometry:
- fast, numpy: ``in_collision``, ``path_in_collision`` (batched over configurations, the
  planner's path), ``edge_valid`` (a whole straight joint-space edge in one call),
  ``min_distance``;
- exact, python-fcl (the paper's Collision_Check): ``in_collision_exact``,
  ``min_distance_exact``. (``fcl.distance`` with a Halfspace segfaults in 0.7.0.11, so the
  table is a large box here.)

API
---
``model = CollisionModel(scene=SceneConfig(), inflation=0.02, static_margin=0.0,
finger_opening=FINGER_MAX)``; ``model.set_human_arms(capsules_or_HumanArmsState)`` (an empty
sequence means no human); then
- ``model.in_collision(q (7,)) -> bool`` / ``model.in_collision_exact(q) -> bool``,
- ``model.path_in_collision(qs (N, 7)) -> (N,) bool``,
- ``model.edge_valid(q_a, q_b, resolution=0.02) -> bool`` (True when every configuration on
  the straight segment, sampled at most ``resolution`` rad apart in every joint, is free),
- ``model.min_distance(q) -> float``: metres of clearance between the robot capsules and the
  human primitives, inflation NOT subtracted (inf with no human; negative = penetration).
"""

from __future__ import annotations

from collections.abc import Iterable

import fcl
import numpy as np
from hrc_sim.core.panda import FINGER_MAX
from hrc_sim.core.scene import SceneConfig
from hrc_sim.core.types import Capsule, HumanArmsState

from hrc_motion.core.capsules import (
    BASE_CAPSULE_INDEX,
    PANDA_CAPSULES,
    segment_box_distance,
    segment_distance,
)
from hrc_motion.core.kinematics import forward_kinematics_batch

_FRAMES = np.array([c.frame for c in PANDA_CAPSULES])
_LOCAL = np.stack(
    [np.array([c.start, c.end], dtype=np.float64) for c in PANDA_CAPSULES]
)  # (L, 2, 3)
ROBOT_RADII = np.array([c.radius for c in PANDA_CAPSULES])
_STATIC = np.array([i != BASE_CAPSULE_INDEX for i in range(len(PANDA_CAPSULES))])
_TABLE_BOX_SIZE = 20.0  # metres, the table as a big box (FCL halfspace distance segfaults)


def robot_segments(qs, finger_opening: float = FINGER_MAX) -> np.ndarray:
    """(N, L, 2, 3) world end points of the L robot capsule axes for (N, 7) configurations."""
    frames = forward_kinematics_batch(qs, finger_opening)[:, _FRAMES]  # (N, L, 4, 4)
    rotated = np.einsum("nlij,lkj->nlki", frames[..., :3, :3], _LOCAL)
    return rotated + frames[:, :, None, :3, 3]


def _rotation_z_to(direction: np.ndarray) -> np.ndarray:
    """(3, 3) rotation taking +z to the unit vector ``direction``."""
    z = np.array([0.0, 0.0, 1.0])
    v, c = np.cross(z, direction), float(z @ direction)
    if c < -1.0 + 1e-12:
        return np.diag([1.0, -1.0, -1.0])
    skew = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + skew + skew @ skew / (1.0 + c)


def _fcl_transform(start: np.ndarray, end: np.ndarray) -> fcl.Transform:
    axis = end - start
    length = float(np.linalg.norm(axis))
    rotation = _rotation_z_to(axis / length) if length > 1e-12 else np.eye(3)
    return fcl.Transform(rotation, 0.5 * (start + end))


def _fcl_capsule(radius: float, start: np.ndarray, end: np.ndarray) -> fcl.CollisionObject:
    length = float(np.linalg.norm(end - start))
    shape = fcl.Capsule(radius, length) if length > 1e-9 else fcl.Sphere(radius)
    return fcl.CollisionObject(shape, _fcl_transform(start, end))


class CollisionModel:
    """Robot-capsule collision checks against human arms, table and bin (see module doc).

    Args:
        scene: table and bin geometry.
        inflation: metres added to every human primitive's radius (safety margin), >= 0.
        static_margin: metres of clearance required from the table top and the bin, >= 0.
        finger_opening: metres per finger (0..FINGER_MAX) the finger capsules are placed at.
    """

    def __init__(
        self,
        scene: SceneConfig | None = None,
        inflation: float = 0.02,
        static_margin: float = 0.0,
        finger_opening: float = FINGER_MAX,
    ) -> None:
        self.scene = SceneConfig() if scene is None else scene
        for name, value in (("inflation", inflation), ("static_margin", static_margin)):
            if not np.isfinite(value) or value < 0:
                raise ValueError(f"{name} must be a finite distance >= 0 m, got {value}")
        if not 0.0 <= finger_opening <= FINGER_MAX:
            raise ValueError(f"finger_opening must be in [0, {FINGER_MAX}] m")
        self.inflation = float(inflation)
        self.static_margin = float(static_margin)
        self.finger_opening = float(finger_opening)
        cx, cy = self.scene.bin_center
        sx, sy, height = self.scene.bin_size
        margin = self.static_margin
        self.bin_low = np.array([cx - sx / 2 - margin, cy - sy / 2 - margin, -margin])
        self.bin_high = np.array([cx + sx / 2 + margin, cy + sy / 2 + margin, height + margin])
        self._request = fcl.CollisionRequest()
        half = _TABLE_BOX_SIZE / 2
        self._static_objects = [
            fcl.CollisionObject(
                fcl.Box(_TABLE_BOX_SIZE, _TABLE_BOX_SIZE, _TABLE_BOX_SIZE),
                fcl.Transform(np.array([0.0, 0.0, self.static_margin - half])),
            ),
            fcl.CollisionObject(
                fcl.Box(*(self.bin_high - self.bin_low)),
                fcl.Transform(0.5 * (self.bin_low + self.bin_high)),
            ),
        ]
        self.set_human_arms(())

    # ---------------------------------------------------------------- obstacles
    def set_human_arms(self, arms: Iterable[Capsule] | HumanArmsState) -> None:
        """Replace the human primitives (a HumanArmsState or Capsules; empty: no human)."""
        capsules = tuple(arms.capsules if isinstance(arms, HumanArmsState) else arms)
        for capsule in capsules:
            if not isinstance(capsule, Capsule):
                raise TypeError(f"expected hrc_sim Capsule, got {type(capsule).__name__}")
        self.human_capsules = capsules
        if capsules:
            self._human_start = np.stack([c.start for c in capsules])  # (H, 3)
            self._human_end = np.stack([c.end for c in capsules])
            self._human_radius = np.array([c.radius for c in capsules])
        else:
            self._human_start = self._human_end = np.zeros((0, 3))
            self._human_radius = np.zeros(0)
        self._human_objects = [
            _fcl_capsule(c.radius + self.inflation, c.start, c.end) for c in capsules
        ]
        # Uninflated copies for distances: FCL answers -1 instead of a depth on contact.
        self._human_objects_bare = [_fcl_capsule(c.radius, c.start, c.end) for c in capsules]

    # ---------------------------------------------------------------- fast path
    def _human_clearance(self, segments: np.ndarray) -> np.ndarray:
        """(N, L, H) surface distances robot capsule ↔ human primitive (no inflation)."""
        axis = segment_distance(
            segments[:, :, None, 0],
            segments[:, :, None, 1],
            self._human_start[None, None],
            self._human_end[None, None],
        )
        return axis - ROBOT_RADII[None, :, None] - self._human_radius[None, None, :]

    def _segments_in_collision(self, segments: np.ndarray) -> np.ndarray:
        """(N,) bool for (N, L, 2, 3) robot capsule axes."""
        static = segments[:, _STATIC]
        radii = ROBOT_RADII[_STATIC]
        lowest = static[..., 2].min(axis=-1)  # (N, L')
        hit = np.any(lowest - radii < self.static_margin, axis=1)
        bin_distance = segment_box_distance(
            static[:, :, 0], static[:, :, 1], self.bin_low, self.bin_high
        )
        hit |= np.any(bin_distance < radii, axis=1)
        if len(self.human_capsules):
            hit |= np.any(self._human_clearance(segments) < self.inflation, axis=(1, 2))
        return hit

    def path_in_collision(self, qs) -> np.ndarray:
        """(N,) bool: which of the (N, 7) configurations touch an obstacle (batched, numpy)."""
        qs = np.asarray(qs, dtype=np.float64).reshape(-1, 7)
        return self._segments_in_collision(robot_segments(qs, self.finger_opening))

    def in_collision(self, q) -> bool:
        """True when the (7,) configuration touches a human arm, the table or the bin."""
        return bool(self.path_in_collision(q)[0])

    def edge_valid(self, q_a, q_b, resolution: float = 0.02) -> bool:
        """True when the straight joint-space edge q_a→q_b (both ends included) is free.

        ``resolution``: radians, the largest per-joint step between checked configurations.
        """
        q_a, q_b = np.asarray(q_a, dtype=np.float64), np.asarray(q_b, dtype=np.float64)
        steps = max(1, int(np.ceil(np.abs(q_b - q_a).max() / resolution)))
        fractions = np.linspace(0.0, 1.0, steps + 1)[:, None]
        return not self.path_in_collision(q_a + fractions * (q_b - q_a)).any()

    def min_distance(self, q) -> float:
        """Metres of clearance between robot and human primitives (inflation not subtracted)."""
        if not self.human_capsules:
            return float("inf")
        segments = robot_segments(np.asarray(q, dtype=np.float64), self.finger_opening)
        return float(self._human_clearance(segments).min())

    # ---------------------------------------------------------------- exact path (FCL)
    def _robot_shapes(self, q) -> list[fcl.CollisionObject]:
        """FCL objects of the robot capsules at q (their true lengths; built per call)."""
        segments = robot_segments(np.asarray(q, dtype=np.float64), self.finger_opening)[0]
        return [
            _fcl_capsule(c.radius, start, end) for c, (start, end) in zip(PANDA_CAPSULES, segments)
        ]

    def in_collision_exact(self, q) -> bool:
        """FCL answer for the (7,) configuration on the same geometry as ``in_collision``."""
        robot = self._robot_shapes(q)
        for index, link in enumerate(robot):
            obstacles = self._human_objects
            if _STATIC[index]:
                obstacles = obstacles + self._static_objects
            for obstacle in obstacles:
                if fcl.collide(link, obstacle, self._request, fcl.CollisionResult()):
                    return True
        return False

    def min_distance_exact(self, q) -> float:
        """FCL clearance to the human primitives, metres (inflation not subtracted).

        FCL reports -1 for touching shapes, so this is -1 (not a depth) on contact.
        """
        if not self.human_capsules:
            return float("inf")
        request = fcl.DistanceRequest()
        best = float("inf")
        for link in self._robot_shapes(q):
            for obstacle in self._human_objects_bare:
                result = fcl.DistanceResult()
                best = min(best, fcl.distance(link, obstacle, request, result))
        return best
