"""Builders of the static scene and task bodies in one PyBullet client.

Every function takes the BulletClient ``pb`` explicitly (no global connection) and returns body
ids. Frames: world, metres; the table top is z = 0 and the Panda base sits at the origin.
"""

from __future__ import annotations

import numpy as np
import pybullet as p
from hrc_domain.scene import SceneConfig

TABLE_RGBA = (0.80, 0.72, 0.60, 1.0)
BIN_RGBA = (0.55, 0.35, 0.18, 1.0)
ARM_RGBA = (0.20, 0.35, 0.90, 0.9)
BIN_WALL = 0.01  # metres, wall and floor thickness
BLOCK_MASS = 0.1  # kg


def make_table(pb, scene: SceneConfig) -> int:
    half = [s / 2 for s in scene.table_size]
    collision = pb.createCollisionShape(p.GEOM_BOX, halfExtents=half)
    visual = pb.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=TABLE_RGBA)
    return pb.createMultiBody(0, collision, visual, basePosition=scene.table_center)


def bin_inner_half_extents(scene: SceneConfig) -> np.ndarray:
    """(2,) half sizes of the bin's inner floor, metres."""
    return np.array(scene.bin_size[:2]) / 2 - BIN_WALL


def make_bin(pb, scene: SceneConfig) -> int:
    """An open box (floor + 4 walls) standing on the table at ``scene.bin_center``."""
    sx, sy, height = scene.bin_size
    t = BIN_WALL
    parts = [  # (half extents, centre offset from the bin floor centre)
        ((sx / 2, sy / 2, t / 2), (0, 0, t / 2)),
        ((t / 2, sy / 2, height / 2), (sx / 2 - t / 2, 0, height / 2)),
        ((t / 2, sy / 2, height / 2), (-sx / 2 + t / 2, 0, height / 2)),
        ((sx / 2, t / 2, height / 2), (0, sy / 2 - t / 2, height / 2)),
        ((sx / 2, t / 2, height / 2), (0, -sy / 2 + t / 2, height / 2)),
    ]
    halves = [list(h) for h, _ in parts]
    offsets = [list(o) for _, o in parts]
    collision = pb.createCollisionShapeArray([p.GEOM_BOX] * 5, halfExtents=halves,
                                             collisionFramePositions=offsets)
    visual = pb.createVisualShapeArray([p.GEOM_BOX] * 5, halfExtents=halves,
                                       visualFramePositions=offsets,
                                       rgbaColors=[BIN_RGBA] * 5)
    centre = (scene.bin_center[0], scene.bin_center[1], 0.0)
    return pb.createMultiBody(0, collision, visual, basePosition=centre)


def make_block(pb, scene: SceneConfig, position, yaw: float, obj_path: str,
               texture_id: int | None = None, shapes: dict | None = None) -> int:
    """A dynamic cube whose top face carries the marker texture ``texture_id`` (see
    core/markers.py; None: none yet, `changeVisualShape` puts it on later).

    ``shapes``: a dict the collision and visual shapes are kept in and taken from (blocks
    made with the same dict share them); None: new shapes for this block."""
    if shapes and shapes["key"] == (scene.block_size, str(obj_path)):
        collision, visual = shapes["collision"], shapes["visual"]
    else:
        half = scene.block_size / 2
        collision = pb.createCollisionShape(p.GEOM_BOX, halfExtents=[half] * 3)
        visual = pb.createVisualShape(p.GEOM_MESH, fileName=str(obj_path),
                                      meshScale=[scene.block_size] * 3, rgbaColor=(1, 1, 1, 1))
        if shapes is not None:
            shapes.update(key=(scene.block_size, str(obj_path)), collision=collision,
                          visual=visual)
    body = pb.createMultiBody(BLOCK_MASS, collision, visual, basePosition=list(position),
                              baseOrientation=pb.getQuaternionFromEuler((0, 0, yaw)))
    if texture_id is not None:
        pb.changeVisualShape(body, -1, textureUniqueId=texture_id)
    # Resting blocks may sleep (halves the physics step with 12 blocks); contact wakes them.
    pb.changeDynamics(body, -1, lateralFriction=1.0,
                      activationState=p.ACTIVATION_STATE_ENABLE_SLEEPING)
    return body


def make_arm_bodies(pb, scene: SceneConfig) -> tuple[int, int, int, int]:
    """(left forearm, left hand, right forearm, right hand) kinematic bodies.

    They take part in no physics (collision masks 0: a human arm pushes nothing and is pushed by
    nothing); robot contact with them is measured geometrically with getClosestPoints.
    """
    bodies = []
    for _ in range(2):
        cylinder = pb.createCollisionShape(p.GEOM_CYLINDER, radius=scene.forearm_radius,
                                           height=scene.forearm_length)
        cylinder_visual = pb.createVisualShape(p.GEOM_CYLINDER, radius=scene.forearm_radius,
                                               length=scene.forearm_length, rgbaColor=ARM_RGBA)
        sphere = pb.createCollisionShape(p.GEOM_SPHERE, radius=scene.hand_radius)
        sphere_visual = pb.createVisualShape(p.GEOM_SPHERE, radius=scene.hand_radius,
                                             rgbaColor=ARM_RGBA)
        for shape, visual in ((cylinder, cylinder_visual), (sphere, sphere_visual)):
            body = pb.createMultiBody(0, shape, visual, basePosition=(2.0, 0.0, 1.0))
            pb.setCollisionFilterGroupMask(body, -1, 0, 0)
            bodies.append(body)
    return tuple(bodies)
