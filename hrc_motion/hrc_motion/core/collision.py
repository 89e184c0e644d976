"""Collision model of the Panda against the human's arms, the table and the bin.

Geometry (robot base frame = world, metres):
- robot: the conservative link capsules of ``capsules.PANDA_CAPSULES`` (they enclose the URDF
  collision meshes; verified to never miss a pybullet mesh contact);
- human arms: ``hrc_domain.types.Capsule`` primitives (forearm capsule, hand sphere), their
  radius grown by ``inflation`` (the safety margin);
- table: everything below z = ``static_margin`` (the base link is exempt, it stands on it);
- bin: a solid box over ``scene.bin_center`` of ``scene.bin_size`` (floor to wall top) grown
  by ``static_margin`` — the gripper drops blocks from above its rim, never inside.

Two checkers answer the same question on the same geometry:
- fast: ``in_collision`` (Python floats, one configuration), ``path_in_collision`` (batched
  over configurations, one compiled call: kernels.py), ``edge_valid`` (a whole straight
  joint-space edge in one call), ``min_distance``;
- exact, python-fcl (the paper's Collision_Check): ``in_collision_exact``,
  ``min_distance_exact``; its FCL objects are built lazily, on the first exact query after
  ``set_human_arms`` (the fast path never pays for them). (``fcl.distance`` with a Halfspace
  segfaults in 0.7.0.11, so the table is a large box here.)

API
---
``model = CollisionModel(scene=default_cell(), inflation=0.02, static_margin=0.0,
finger_opening=FINGER_MAX)``; ``model.set_human_arms(capsules_or_HumanArmsState)`` (or a
``obstacles.HumanObstacles``; an empty sequence means no human);
``model.set_finger_opening(metres)`` follows the gripper;
``model.set_held_object(held_block_radius(scene.block_size))``
while carrying a block (None after releasing it: a sphere about the grasp target, checked
against arms and bin); then
- ``model.in_collision(q (7,), margin=0.0) -> bool`` / ``model.in_collision_exact(q)``,
- ``model.path_in_collision(qs (N, 7), margin=0.0) -> (N,) bool``,
- ``model.edge_valid(q_a, q_b, resolution=0.02, margin=0.0) -> bool`` (True when every
  configuration on the straight segment, sampled at most ``resolution`` rad apart in every
  joint, is free); ``margin`` metres are demanded on top of ``inflation`` (human only),
- ``model.path_self_collision(qs (N, 7)) -> (N,) bool``: the arm's own capsules (links >= 3
  joints apart) overlap; not part of the checks above unless ``path_in_collision(...,
  self_collision=True)`` (the planner's edges),
- ``model.min_distance(q) -> float`` (batched: ``min_distances(qs) -> (N,)``): metres of
  clearance between the robot capsules and the human primitives, inflation NOT subtracted
  (inf with no human; negative = penetration).
The batched checks (``path_in_collision``, ``min_distances``, ``clearances_or_self_hit``) also
take ``obstacles=`` (a HumanObstacles) to check against other arms than the model's without
replacing them (the executor's predicted and swept arms, arms_view.py).
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
from hrc_domain.panda import FINGER_MAX
from hrc_domain.scene import SceneConfig, default_cell
from hrc_domain.types import Capsule, HumanArmsState

from hrc_motion.core import kernels, scalar
from hrc_motion.core.capsules import (
    BASE_CAPSULE_INDEX,
    PANDA_CAPSULES,
    segment_box_distance,
    segment_distance,
)
from hrc_motion.core.exact import FclScene
from hrc_motion.core.kinematics import (
    GRASP_FRAME,
    GRASP_OFFSET,
    HAND_FRAME,
    forward_kinematics_batch,
)
from hrc_motion.core.obstacles import HumanObstacles, as_obstacles

# HumanArmsStates whose HumanObstacles set_human_arms keeps.
_HUMAN_CACHE_SIZE = 4
_FRAMES = np.array([c.frame for c in PANDA_CAPSULES])
_LOCAL = np.stack(
    [np.array([c.start, c.end], dtype=np.float64) for c in PANDA_CAPSULES]
)  # (L, 2, 3)
_LOCAL_HOMOGENEOUS = np.concatenate(
    [np.swapaxes(_LOCAL, 1, 2), np.ones((len(PANDA_CAPSULES), 1, 2))], axis=1
)  # (L, 4, 2): the two end points as homogeneous columns
ROBOT_RADII = np.array([c.radius for c in PANDA_CAPSULES])
ROBOT_RADII_TUPLE = tuple(float(r) for r in ROBOT_RADII)
_BALLS = tuple(zip([c.frame for c in PANDA_CAPSULES], scalar.CAPSULE_BALL_RADII))
_STATIC = np.array([i != BASE_CAPSULE_INDEX for i in range(len(PANDA_CAPSULES))])
_STATIC_LINKS = np.flatnonzero(_STATIC)
# Self-collision: capsules whose links are >= 3 joints apart along the chain (the hand and
# fingers move with link 7). Nearer pairs overlap by construction (fat capsules at joints).
_CHAIN_INDEX = np.array([min(c.frame, 7) for c in PANDA_CAPSULES])
SELF_PAIRS = np.array(
    [
        (i, j)
        for i in range(len(PANDA_CAPSULES))
        for j in range(i + 1, len(PANDA_CAPSULES))
        if abs(_CHAIN_INDEX[i] - _CHAIN_INDEX[j]) >= 3
    ]
)


def _segments_and_grasp(qs, finger_opening: float) -> tuple[np.ndarray, np.ndarray]:
    """(N, L, 2, 3) capsule axis end points and (N, 3) grasp-target origins, one FK
    (compiled: kernels.py, bit-identical to `_segments_and_grasp_numpy`)."""
    return kernels.segments_and_grasp(qs, finger_opening)


def _segments_and_grasp_numpy(qs, finger_opening: float) -> tuple[np.ndarray, np.ndarray]:
    """The numpy form of `_segments_and_grasp` (the reference of the compiled kernel)."""
    frames = forward_kinematics_batch(qs, finger_opening)
    segments = np.swapaxes(frames[:, _FRAMES, :3, :] @ _LOCAL_HOMOGENEOUS, -1, -2)
    return segments, frames[:, GRASP_FRAME, :3, 3]


def robot_segments(qs, finger_opening: float = FINGER_MAX) -> np.ndarray:
    """(N, L, 2, 3) world end points of the L robot capsule axes for (N, 7) configurations."""
    return _segments_and_grasp(qs, finger_opening)[0]


def _self_hits(segments: np.ndarray) -> np.ndarray:
    """(N,) bool: some SELF_PAIRS capsule pair of the (N, L, 2, 3) axes overlaps (compiled:
    kernels.py, the same answer as `_self_hits_numpy`)."""
    return kernels.self_hits(segments, SELF_PAIRS)


def _self_hits_numpy(segments: np.ndarray) -> np.ndarray:
    """The numpy form of `_self_hits`: bounding spheres discard most pairs; only the rest get
    the exact distance."""
    first, second = SELF_PAIRS[:, 0], SELF_PAIRS[:, 1]
    centres = 0.5 * (segments[:, :, 0] + segments[:, :, 1])
    reach = 0.5 * np.linalg.norm(segments[:, :, 1] - segments[:, :, 0], axis=-1) + ROBOT_RADII
    gap = centres[:, first] - centres[:, second]  # (N, P, 3)
    n, pair = np.nonzero((gap * gap).sum(-1) < (reach[:, first] + reach[:, second]) ** 2)
    hits = np.zeros(len(segments), dtype=bool)
    if len(n):
        i, j = first[pair], second[pair]
        axis = segment_distance(
            segments[n, i, 0], segments[n, i, 1], segments[n, j, 0], segments[n, j, 1]
        )
        hits[n[axis < ROBOT_RADII[i] + ROBOT_RADII[j]]] = True
    return hits


def held_block_radius(block_size: float, slack: float = 0.01) -> float:
    """Radius (m) of a sphere about the grasp target enclosing a held cube of ``block_size``
    (half its space diagonal) plus ``slack`` for a block grasped off-centre."""
    return float(np.sqrt(3.0) / 2.0 * block_size + slack)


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
        self.scene = default_cell() if scene is None else scene
        for name, value in (("inflation", inflation), ("static_margin", static_margin)):
            if not np.isfinite(value) or value < 0:
                raise ValueError(f"{name} must be a finite distance >= 0 m, got {value}")
        self.inflation = float(inflation)
        self.static_margin = float(static_margin)
        self.finger_opening = FINGER_MAX
        cx, cy = self.scene.bin_center
        sx, sy, height = self.scene.bin_size
        margin = self.static_margin
        self.bin_low = np.array([cx - sx / 2 - margin, cy - sy / 2 - margin, -margin])
        self.bin_high = np.array([cx + sx / 2 + margin, cy + sy / 2 + margin, height + margin])
        self._bin_low_tuple, self._bin_high_tuple = tuple(self.bin_low), tuple(self.bin_high)
        self._exact = FclScene(self.bin_low, self.bin_high, margin, self.finger_opening)
        self.held_radius: float | None = None
        self.set_finger_opening(finger_opening)
        # id(arms) -> (arms, its HumanObstacles) of the last few HumanArmsStates.
        self._human_cache: dict[int, tuple[HumanArmsState, HumanObstacles]] = {}
        self.set_human_arms(())

    # ---------------------------------------------------------------- obstacles
    def set_human_arms(self, arms: Iterable[Capsule] | HumanArmsState | HumanObstacles) -> None:
        """Replace the human primitives (a HumanArmsState, Capsules or HumanObstacles; empty:
        no human).

        A HumanArmsState seen among the last few is restored from a cache instead of being
        re-derived (it is immutable): callers often set the same observation again."""
        if isinstance(arms, HumanArmsState):
            cached = self._human_cache.get(id(arms))
            if cached is not None and cached[0] is arms:
                self._set_obstacles(cached[1])
                return
        obstacles = as_obstacles(arms)
        if isinstance(arms, HumanArmsState):
            if len(self._human_cache) >= _HUMAN_CACHE_SIZE:
                self._human_cache.pop(next(iter(self._human_cache)))
            self._human_cache[id(arms)] = (arms, obstacles)
        self._set_obstacles(obstacles)

    def _set_obstacles(self, obstacles: HumanObstacles) -> None:
        self.obstacles = obstacles
        # The FCL scene is rebuilt only when the exact checker is next asked (building its
        # objects costs ~1 ms, and the executor replaces the arms every control tick).
        self._exact_stale = True

    @property
    def human_capsules(self) -> tuple:
        """The human primitives the model holds (Capsules, or `obstacles.Primitive`s)."""
        return self.obstacles.capsules

    def set_finger_opening(self, opening: float) -> None:
        """Place the finger capsules at ``opening`` m per finger (0 closed .. FINGER_MAX).

        A finger capsule covers its finger at this opening only: keep it equal to the
        gripper's state (open while moving empty, the measured opening when closed).
        """
        if not (np.isfinite(opening) and 0.0 <= opening <= FINGER_MAX):
            raise ValueError(f"finger opening must be in [0, {FINGER_MAX}] m, got {opening}")
        self.finger_opening = float(opening)
        self._exact.finger_opening = self.finger_opening

    def set_held_object(self, radius: float | None) -> None:
        """A held object as a sphere of ``radius`` m about the grasp target, or None.

        It is checked against the human arms and the bin, not the table (a grasped block
        rests on it). ``held_block_radius(scene.block_size)`` encloses a held cube.
        """
        if radius is not None and not (np.isfinite(radius) and radius > 0):
            raise ValueError(f"held object radius must be > 0 m or None, got {radius}")
        self.held_radius = None if radius is None else float(radius)
        self._exact.set_held_object(self.held_radius)

    # ---------------------------------------------------------------- fast path
    def _held_hits(self, grasp: np.ndarray, inflation: float,
                   obstacles: HumanObstacles) -> np.ndarray:
        """(N,) bool: the held sphere at the (N, 3) grasp points touches the bin or an arm."""
        radius = self.held_radius
        outside = np.maximum(np.maximum(self.bin_low - grasp, grasp - self.bin_high), 0.0)
        hit = (outside * outside).sum(-1) < radius * radius
        if len(obstacles):
            point = grasp[:, None]
            axis = segment_distance(point, point, obstacles.start, obstacles.end)
            hit |= np.any(axis < radius + obstacles.radius + inflation, axis=1)
        return hit

    def _human_clearance(self, segments: np.ndarray, obstacles: HumanObstacles) -> np.ndarray:
        """(N, L, H) surface distances robot capsule ↔ human primitive (no inflation)."""
        axis = segment_distance(
            segments[:, :, None, 0],
            segments[:, :, None, 1],
            obstacles.start[None, None],
            obstacles.end[None, None],
        )
        return axis - ROBOT_RADII[None, :, None] - obstacles.radius[None, None, :]

    def _human_hits(self, segments: np.ndarray, inflation: float,
                    obstacles: HumanObstacles | None = None) -> np.ndarray:
        """(N,) bool: some robot capsule is closer than ``inflation`` to a human primitive
        (compiled: kernels.py, the same answer as `_human_hits_numpy`)."""
        obstacles = self.obstacles if obstacles is None else obstacles
        return kernels.human_hits(segments, obstacles.start, obstacles.end, obstacles.radius,
                                  obstacles.centre, obstacles.reach, inflation)

    def _human_hits_numpy(self, segments: np.ndarray, inflation: float,
                          obstacles: HumanObstacles | None = None) -> np.ndarray:
        """The numpy form of `_human_hits`: bounding spheres discard far pairs first; only the
        rest get the exact distance."""
        obstacles = self.obstacles if obstacles is None else obstacles
        centres = 0.5 * (segments[:, :, 0] + segments[:, :, 1])  # (N, L, 3)
        reach = 0.5 * np.linalg.norm(segments[:, :, 1] - segments[:, :, 0], axis=-1)
        reach += ROBOT_RADII + inflation
        gap = centres[:, :, None] - obstacles.centre  # (N, L, H, 3)
        near = (gap * gap).sum(-1) < (reach[:, :, None] + obstacles.reach) ** 2
        n, link, human = np.nonzero(near)
        hits = np.zeros(len(segments), dtype=bool)
        if len(n):
            axis = segment_distance(
                segments[n, link, 0],
                segments[n, link, 1],
                obstacles.start[human],
                obstacles.end[human],
            )
            touching = axis < ROBOT_RADII[link] + obstacles.radius[human] + inflation
            hits[n[touching]] = True
        return hits

    def _bin_hits(self, segments: np.ndarray, n: np.ndarray, link: np.ndarray) -> np.ndarray:
        """(len(n),) bool: capsule ``link`` of configuration ``n`` (indices into the
        (N, L, 2, 3) axes) touches the bin box (the exact segment-box distance)."""
        distance = segment_box_distance(segments[n, link, 0], segments[n, link, 1],
                                        self.bin_low, self.bin_high)
        return distance < ROBOT_RADII[link]

    def _segments_in_collision(self, segments: np.ndarray, margin: float,
                               obstacles: HumanObstacles) -> np.ndarray:
        """(N,) bool for (N, L, 2, 3) robot capsule axes (numpy)."""
        start, end = segments[:, _STATIC, 0], segments[:, _STATIC, 1]  # (N, L', 3)
        radii = ROBOT_RADII[_STATIC]
        low = np.minimum(start, end) - radii[:, None]
        high = np.maximum(start, end) + radii[:, None]
        hit = np.any(low[..., 2] < self.static_margin, axis=1)
        # Bin: exact distances only where the capsule's bounding box overlaps the bin box.
        overlap = np.all((low < self.bin_high) & (high > self.bin_low), axis=-1)  # (N, L')
        n, link = np.nonzero(overlap)
        if len(n):
            hit[n[self._bin_hits(segments, n, _STATIC_LINKS[link])]] = True
        if len(obstacles):
            hit |= self._human_hits_numpy(segments, self.inflation + margin, obstacles)
        return hit

    def path_self_collision(self, qs) -> np.ndarray:
        """(N,) bool: robot capsules of links >= 3 joints apart overlap (``SELF_PAIRS``)."""
        qs = np.asarray(qs, dtype=np.float64).reshape(-1, 7)
        return _self_hits(robot_segments(qs, self.finger_opening))

    def clearances_and_self_hits(self, qs) -> tuple[np.ndarray, np.ndarray]:
        """(`min_distances`, `path_self_collision`) of the (N, 7) configurations from one FK."""
        qs = np.asarray(qs, dtype=np.float64).reshape(-1, 7)
        segments, grasp = _segments_and_grasp(qs, self.finger_opening)
        obstacles = self.obstacles
        if len(obstacles):
            clearance = kernels.clearances(segments, grasp, obstacles.start, obstacles.end,
                                           obstacles.radius, self.held_radius)
        else:
            clearance = np.full(len(qs), np.inf)
        return clearance, _self_hits(segments)

    def clearances_or_self_hit(self, qs, obstacles: HumanObstacles | None = None
                               ) -> np.ndarray:
        """(N,) `min_distances` of the (N, 7) configurations against ``obstacles`` (None:
        the model's), -inf where the arm collides with itself; one compiled call."""
        obstacles = self.obstacles if obstacles is None else obstacles
        return kernels.clearances_or_self_hit(qs, self.finger_opening, obstacles.start,
                                              obstacles.end, obstacles.radius,
                                              self.held_radius, SELF_PAIRS)

    def _clearances_or_self_hit_numpy(self, qs, obstacles: HumanObstacles | None = None
                                      ) -> np.ndarray:
        """The numpy form of `clearances_or_self_hit` (the reference of the compiled one)."""
        qs = np.asarray(qs, dtype=np.float64).reshape(-1, 7)
        clearance = self._min_distances_numpy(qs, obstacles)
        own = _self_hits_numpy(_segments_and_grasp_numpy(qs, self.finger_opening)[0])
        return np.where(own, -np.inf, clearance)

    def path_in_collision(
        self, qs, margin: float = 0.0, self_collision: bool = False,
        obstacles: HumanObstacles | None = None,
    ) -> np.ndarray:
        """(N,) bool: which of the (N, 7) configurations touch an obstacle (batched, compiled:
        kernels.py, the same answer as `_path_in_collision_numpy`).

        ``margin``: metres of clearance demanded from the human primitives on top of
        ``inflation`` (the planner plans with a little extra so that the executor's own
        checks of the interpolated path do not land in the inflated zone).
        ``self_collision``: also count the arm's own overlaps (``path_self_collision``).
        ``obstacles``: the human primitives to check against (None: the model's own).
        """
        obstacles = self.obstacles if obstacles is None else obstacles
        hits, overlap, segments = kernels.path_hits(
            qs, self.finger_opening, self.static_margin, self.bin_low, self.bin_high,
            obstacles.start, obstacles.end, obstacles.radius, self.inflation + margin,
            self.held_radius,
            SELF_PAIRS if self_collision else None)
        return self._with_bin_hits(hits, overlap, segments)

    def path_in_collision_and_clearances(
        self, qs, obstacles: HumanObstacles, rows: slice, other: HumanObstacles
    ) -> tuple[np.ndarray, np.ndarray]:
        """(`path_in_collision` of the (N, 7) configurations against ``obstacles``,
        `clearances_or_self_hit` of ``qs[rows]`` against ``other``) from one FK, each the
        same bits as its own call."""
        hits, overlap, segments, clearance = kernels.path_hits_and_clearances(
            qs, self.finger_opening, self.static_margin, self.bin_low, self.bin_high,
            obstacles.start, obstacles.end, obstacles.radius, self.inflation,
            self.held_radius, rows, other.start, other.end, other.radius, SELF_PAIRS)
        return self._with_bin_hits(hits, overlap, segments), clearance

    def _with_bin_hits(self, hits: np.ndarray, overlap: np.ndarray,
                       segments: np.ndarray) -> np.ndarray:
        """``hits`` of the compiled check with the bin's exact distance decided where a
        capsule's box overlaps the bin's (``overlap`` (N, L) of (N, L, 2, 3) ``segments``)."""
        n, link = np.nonzero(overlap)
        if len(n):
            hits[n[self._bin_hits(segments, n, link)]] = True
        return hits

    def _path_in_collision_numpy(
        self, qs, margin: float = 0.0, self_collision: bool = False,
        obstacles: HumanObstacles | None = None,
    ) -> np.ndarray:
        """The numpy form of `path_in_collision` (the reference of the compiled one)."""
        obstacles = self.obstacles if obstacles is None else obstacles
        qs = np.asarray(qs, dtype=np.float64).reshape(-1, 7)
        segments, grasp = _segments_and_grasp_numpy(qs, self.finger_opening)
        hit = self._segments_in_collision(segments, margin, obstacles)
        if self_collision:
            hit |= _self_hits_numpy(segments)
        if self.held_radius is not None:
            hit |= self._held_hits(grasp, self.inflation + margin, obstacles)
        return hit

    def in_collision(self, q, margin: float = 0.0) -> bool:
        """True when the (7,) configuration touches a human arm, the table or the bin.

        Same answer as ``path_in_collision`` (``margin`` likewise); float arithmetic instead
        of numpy (faster for one configuration).
        """
        frames = scalar.flat_frames(q, self.finger_opening)
        static_margin, inflation = self.static_margin, self.inflation + margin
        if self.held_radius is not None and self._held_in_collision(frames, inflation):
            return True
        bin_lx, bin_ly, bin_lz = self._bin_low_tuple
        bin_hx, bin_hy, bin_hz = self._bin_high_tuple
        obstacles = self.obstacles
        hum_lx, hum_ly, hum_lz, hum_hx, hum_hy, hum_hz = obstacles.box(self.inflation)
        if margin:
            hum_lx, hum_ly, hum_lz = hum_lx - margin, hum_ly - margin, hum_lz - margin
            hum_hx, hum_hy, hum_hz = hum_hx + margin, hum_hy + margin, hum_hz + margin
        for index, (frame_index, ball) in enumerate(_BALLS):
            # First a ball about the link origin that holds the capsule: when it is clear of
            # the table, the bin and the human box, so is the capsule (most links, mostly).
            origin = frames[frame_index]
            o0, o1, o2 = origin[9], origin[10], origin[11]
            static = index != BASE_CAPSULE_INDEX
            near_static = static and (
                o2 - ball < static_margin
                or (
                    o2 - ball < bin_hz
                    and o0 - ball < bin_hx
                    and o0 + ball > bin_lx
                    and o1 - ball < bin_hy
                    and o1 + ball > bin_ly
                )
            )
            near_human = (
                o2 - ball < hum_hz
                and o2 + ball > hum_lz
                and o0 - ball < hum_hx
                and o0 + ball > hum_lx
                and o1 - ball < hum_hy
                and o1 + ball > hum_ly
            )
            if not (near_static or near_human):
                continue
            start, end = scalar.capsule_segment(frames, index)
            radius = ROBOT_RADII_TUPLE[index]
            s0, s1, s2 = start
            e0, e1, e2 = end
            low_x, high_x = (s0 - radius, e0 + radius) if s0 < e0 else (e0 - radius, s0 + radius)
            low_y, high_y = (s1 - radius, e1 + radius) if s1 < e1 else (e1 - radius, s1 + radius)
            low_z, high_z = (s2 - radius, e2 + radius) if s2 < e2 else (e2 - radius, s2 + radius)
            if near_static:
                if low_z < static_margin:
                    return True
                if (
                    low_z < bin_hz
                    and low_x < bin_hx
                    and high_x > bin_lx
                    and low_y < bin_hy
                    and high_y > bin_ly
                    and high_z > bin_lz
                    and segment_box_distance(start, end, self.bin_low, self.bin_high) < radius
                ):
                    return True
            if (
                near_human
                and low_z < hum_hz
                and high_z > hum_lz
                and low_x < hum_hx
                and high_x > hum_lx
                and low_y < hum_hy
                and high_y > hum_ly
            ):
                for h_start, h_end, h_radius in obstacles.scalar:
                    axis = scalar.segment_distance(start, end, h_start, h_end)
                    if axis < radius + h_radius + inflation:
                        return True
        return False

    def _held_in_collision(self, frames: list, inflation: float) -> bool:
        """Float version of ``_held_hits`` for one configuration's ``flat_frames``."""
        hand = frames[HAND_FRAME]
        point = tuple(hand[9 + k] + GRASP_OFFSET * hand[6 + k] for k in range(3))
        radius = self.held_radius
        squared = 0.0
        for k in range(3):
            below, above = self._bin_low_tuple[k] - point[k], point[k] - self._bin_high_tuple[k]
            excess = below if below > 0 else (above if above > 0 else 0.0)
            squared += excess * excess
        if squared < radius * radius:
            return True
        return any(
            scalar.segment_distance(point, point, h_start, h_end) < radius + h_radius + inflation
            for h_start, h_end, h_radius in self.obstacles.scalar
        )

    def edge_valid(self, q_a, q_b, resolution: float = 0.02, margin: float = 0.0) -> bool:
        """True when the straight joint-space edge q_a→q_b (both ends included) is free.

        ``resolution``: radians, the largest per-joint step between checked configurations.
        """
        q_a, q_b = np.asarray(q_a, dtype=np.float64), np.asarray(q_b, dtype=np.float64)
        steps = max(1, int(np.ceil(np.abs(q_b - q_a).max() / resolution)))
        fractions = np.linspace(0.0, 1.0, steps + 1)[:, None]
        return not self.path_in_collision(q_a + fractions * (q_b - q_a), margin).any()

    def min_distance(self, q) -> float:
        """Metres of clearance between robot and human primitives (inflation not subtracted)."""
        return float(self.min_distances(q)[0])

    def min_distances(self, qs, obstacles: HumanObstacles | None = None) -> np.ndarray:
        """(N,) ``min_distance`` of the (N, 7) configurations, metres, one batched call
        (against ``obstacles``; None: the model's)."""
        obstacles = self.obstacles if obstacles is None else obstacles
        qs = np.asarray(qs, dtype=np.float64).reshape(-1, 7)
        if not len(obstacles):
            return np.full(len(qs), np.inf)
        segments, grasp = _segments_and_grasp(qs, self.finger_opening)
        return kernels.clearances(segments, grasp, obstacles.start, obstacles.end,
                                  obstacles.radius, self.held_radius)

    def _min_distances_numpy(self, qs, obstacles: HumanObstacles | None = None) -> np.ndarray:
        """The numpy form of `min_distances` (the reference of the compiled kernel)."""
        obstacles = self.obstacles if obstacles is None else obstacles
        qs = np.asarray(qs, dtype=np.float64).reshape(-1, 7)
        if not len(obstacles):
            return np.full(len(qs), np.inf)
        segments, grasp = _segments_and_grasp_numpy(qs, self.finger_opening)
        clearance = self._human_clearance(segments, obstacles).min(axis=(1, 2))
        if self.held_radius is not None:
            point = grasp[:, None]
            axis = segment_distance(point, point, obstacles.start, obstacles.end)
            held = (axis - obstacles.radius).min(axis=1) - self.held_radius
            clearance = np.minimum(clearance, held)
        return clearance

    # ---------------------------------------------------------------- exact path (FCL)
    def _exact_scene(self) -> FclScene:
        """The FCL scene with the current human primitives (built lazily, see set_human_arms)."""
        if self._exact_stale:
            self._exact.set_human_arms(self.human_capsules, self.inflation)
            self._exact_stale = False
        return self._exact

    def in_collision_exact(self, q) -> bool:
        """FCL answer for the (7,) configuration on the same geometry as ``in_collision``."""
        return self._exact_scene().in_collision(q)

    def min_distance_exact(self, q) -> float:
        """FCL clearance to the human primitives, metres (inflation not subtracted).

        FCL reports -1 for touching shapes, so this is -1 (not a depth) on contact.
        """
        return self._exact_scene().min_distance(q)
