"""python-fcl scene of the robot capsules, human primitives, table and bin (the exact checker).

Used through ``CollisionModel.in_collision_exact`` / ``min_distance_exact``; the geometry is
the same as the fast checkers' (see collision.py). FCL capsules are centred on their local
origin with the axis along z, so each primitive is placed from its axis end points. The
table is a 20 m box under z = margin (``fcl.distance`` with a Halfspace segfaults in
python-fcl 0.7.0.11).
"""

from __future__ import annotations

from math import sqrt

import fcl
import numpy as np

from hrc_motion.core import scalar
from hrc_motion.core.capsules import BASE_CAPSULE_INDEX, PANDA_CAPSULES
from hrc_motion.core.kinematics import GRASP_FRAME, forward_kinematics_batch

_TABLE_BOX_SIZE = 20.0  # metres


def _axis_transform(start, end) -> fcl.Transform:
    """FCL pose of a primitive whose axis runs start→end (3-sequences of floats)."""
    ux, uy, uz = end[0] - start[0], end[1] - start[1], end[2] - start[2]
    length = sqrt(ux * ux + uy * uy + uz * uz)
    centre = ((start[0] + end[0]) * 0.5, (start[1] + end[1]) * 0.5, (start[2] + end[2]) * 0.5)
    if length < 1e-12:
        return fcl.Transform(np.array(centre))
    ux, uy, uz = ux / length, uy / length, uz / length
    # Shortest-arc quaternion (w, x, y, z) taking +z to u; u = -z needs a half turn about x.
    w = 1.0 + uz
    if w < 1e-9:
        return fcl.Transform(np.array([0.0, 1.0, 0.0, 0.0]), np.array(centre))
    norm = sqrt(w * w + uy * uy + ux * ux)
    return fcl.Transform(np.array([w / norm, -uy / norm, ux / norm, 0.0]), np.array(centre))


def _primitive(radius: float, start, end) -> fcl.CollisionObject:
    length = float(np.linalg.norm(np.subtract(end, start)))
    shape = fcl.Capsule(radius, length) if length > 1e-9 else fcl.Sphere(radius)
    return fcl.CollisionObject(shape, _axis_transform(start, end))


class FclScene:
    """Robot capsules vs inflated human primitives, table and bin in python-fcl.

    Args:
        bin_low, bin_high: (3,) metres, corners of the bin box (margin already included).
        static_margin: metres, the table box top sits at z = static_margin.
        finger_opening: metres per finger.
    """

    def __init__(self, bin_low, bin_high, static_margin: float, finger_opening: float) -> None:
        self.finger_opening = finger_opening
        bin_low, bin_high = np.asarray(bin_low, float), np.asarray(bin_high, float)
        half = _TABLE_BOX_SIZE / 2
        table = fcl.CollisionObject(
            fcl.Box(_TABLE_BOX_SIZE, _TABLE_BOX_SIZE, _TABLE_BOX_SIZE),
            fcl.Transform(np.array([0.0, 0.0, static_margin - half])),
        )
        bin_box = fcl.CollisionObject(
            fcl.Box(*(bin_high - bin_low)), fcl.Transform(0.5 * (bin_low + bin_high))
        )
        self._static = [table, bin_box]
        # Rigid per link: built once at their true lengths, only moved per query.
        self._robot = [
            fcl.CollisionObject(
                fcl.Capsule(c.radius, float(np.linalg.norm(np.subtract(c.end, c.start))))
            )
            for c in PANDA_CAPSULES
        ]
        self._moving = fcl.DynamicAABBTreeCollisionManager()  # every link but the base
        self._moving.registerObjects(
            [obj for i, obj in enumerate(self._robot) if i != BASE_CAPSULE_INDEX]
        )
        self._moving.setup()
        self._held: fcl.CollisionObject | None = None
        self.set_human_arms((), 0.0)

    def set_human_arms(self, capsules, inflation: float) -> None:
        """Human primitives (hrc_sim Capsules), radius grown by ``inflation`` metres."""
        self._human = [_primitive(c.radius + inflation, c.start, c.end) for c in capsules]
        # Uninflated copies for distances (FCL answers -1, not a depth, on contact).
        self._human_bare = [_primitive(c.radius, c.start, c.end) for c in capsules]
        self._obstacles = fcl.DynamicAABBTreeCollisionManager()
        self._obstacles.registerObjects(self._human + self._static)
        self._obstacles.setup()

    def set_held_object(self, radius: float | None) -> None:
        """A sphere of ``radius`` m at the grasp target (vs arms and bin), or None."""
        self._held = None if radius is None else fcl.CollisionObject(fcl.Sphere(radius))

    def _place_robot(self, q) -> None:
        for obj, (start, end, _) in zip(
            self._robot, scalar.capsule_segments(q, self.finger_opening)
        ):
            obj.setTransform(_axis_transform(start, end))
        self._moving.update()
        if self._held is not None:
            grasp = forward_kinematics_batch(q, self.finger_opening)[0, GRASP_FRAME, :3, 3]
            self._held.setTransform(fcl.Transform(grasp))

    def in_collision(self, q) -> bool:
        """True when the robot at (7,) q touches a human primitive, the table or the bin."""
        self._place_robot(q)
        data = fcl.CollisionData()
        self._moving.collide(self._obstacles, data, fcl.defaultCollisionCallback)
        if data.result.is_collision:
            return True
        request = fcl.CollisionRequest()
        checks = [(self._robot[BASE_CAPSULE_INDEX], h) for h in self._human]
        if self._held is not None:  # the held object vs arms and bin, not the table
            checks += [(self._held, other) for other in self._human + self._static[1:]]
        return any(fcl.collide(a, b, request, fcl.CollisionResult()) for a, b in checks)

    def min_distance(self, q) -> float:
        """Metres between robot capsules and (uninflated) human primitives; -1 on contact."""
        if not self._human_bare:
            return float("inf")
        self._place_robot(q)
        request = fcl.DistanceRequest()
        robot = self._robot + ([self._held] if self._held is not None else [])
        return min(
            fcl.distance(link, human, request, fcl.DistanceResult())
            for link in robot
            for human in self._human_bare
        )
