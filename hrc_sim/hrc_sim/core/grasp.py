"""Grasping in the sim: which block a closing gripper takes, and holding it rigidly.

The grasp is a fixed constraint from the Panda hand to the block (robot-block collisions off
while held), not a friction grasp: reliable, deterministic, and enough for pick-and-drop.
"""

from __future__ import annotations

import numpy as np
import pybullet as p


def select_block(target, centres: dict[int, np.ndarray], block_size: float,
                 tolerance_xy: float, tolerance_z: float) -> int | None:
    """Id of the block a gripper closing at ``target`` (3,) takes, or None.

    A candidate's centre lies within ``tolerance_xy`` horizontally of the target and the target
    lies between the block's bottom face and ``tolerance_z`` above its top face (metres);
    the horizontally nearest candidate wins.
    """
    target = np.asarray(target, dtype=float)
    half = block_size / 2
    best, best_distance = None, np.inf
    for block_id, centre in centres.items():
        horizontal = float(np.linalg.norm(target[:2] - centre[:2]))
        vertical_ok = centre[2] - half <= target[2] <= centre[2] + half + tolerance_z
        if vertical_ok and horizontal <= min(tolerance_xy, best_distance):
            best, best_distance = block_id, horizontal
    return best


class HeldBlock:
    """A block fixed to a robot link from the moment of construction until ``release``.

    Args:
        pb: BulletClient; robot, link: the holding body and link index; body: the block;
        robot_links: every link index of the robot (collisions with the block are disabled).
    """

    def __init__(self, pb, robot: int, link: int, body: int, block_id: int,
                 robot_links) -> None:
        self.pb, self.robot, self.link, self.body, self.block_id = pb, robot, link, body, block_id
        self._robot_links = tuple(robot_links)
        link_pos, link_orn = self._link_pose()
        block_pos, block_orn = pb.getBasePositionAndOrientation(body)
        inv_pos, inv_orn = pb.invertTransform(link_pos, link_orn)
        self.offset = pb.multiplyTransforms(inv_pos, inv_orn, block_pos, block_orn)
        self.constraint = pb.createConstraint(
            robot, link, body, -1, p.JOINT_FIXED, (0, 0, 0), parentFramePosition=self.offset[0],
            childFramePosition=(0, 0, 0), parentFrameOrientation=self.offset[1])
        pb.changeConstraint(self.constraint, maxForce=200.0)
        pb.changeDynamics(body, -1, activationState=p.ACTIVATION_STATE_DISABLE_SLEEPING)
        self._set_robot_collisions(False)

    def _link_pose(self):
        # createConstraint's parent frame is the link's inertial (centre-of-mass) frame, not
        # its URDF frame: the offset must be taken in that frame, or the held block sits off
        # by the link's inertial offset (the Panda hand: 4 cm lower than grasped).
        return p.getLinkState(self.robot, self.link, computeForwardKinematics=1,
                              physicsClientId=self.pb._client)[0:2]

    def _set_robot_collisions(self, enabled: bool) -> None:
        for link in self._robot_links:
            self.pb.setCollisionFilterPair(self.robot, self.body, link, -1, int(enabled))

    def carry(self) -> None:
        """Teleport the block to its held pose (after the robot itself was teleported)."""
        client = self.pb._client  # (direct calls: the kinematic World carries every tick)
        link_pos, link_orn = self._link_pose()
        pos, orn = p.multiplyTransforms(link_pos, link_orn, *self.offset,
                                        physicsClientId=client)
        p.resetBasePositionAndOrientation(self.body, pos, orn, physicsClientId=client)

    def release(self) -> np.ndarray:
        """Let go; returns the block centre (3,) at release."""
        self.pb.removeConstraint(self.constraint)
        self._set_robot_collisions(True)
        self.pb.changeDynamics(self.body, -1, activationState=p.ACTIVATION_STATE_ENABLE_SLEEPING)
        self.pb.changeDynamics(self.body, -1, activationState=p.ACTIVATION_STATE_WAKE_UP)
        return np.array(self.pb.getBasePositionAndOrientation(self.body)[0])
