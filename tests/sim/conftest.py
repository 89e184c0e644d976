"""Fixtures for the hrc_sim tests: one shared World and a small IK helper."""

from __future__ import annotations

import numpy as np
import pytest
from hrc_sim.core.panda import Q_HOME, Q_MAX, Q_MIN
from hrc_sim.core.world import GRASP_TARGET_LINK, World


@pytest.fixture(scope="module")
def world():
    """A World shared by a module's tests; every test calls reset(seed) itself."""
    sim = World()
    yield sim
    sim.close()


@pytest.fixture
def ik(world):
    """ik(position (3,), seed_q (7,)) -> q (7,): grasp target at position, gripper down.

    Uses PyBullet's IK from the seed, iterated and clipped to the official limits; restores the
    robot's configuration afterwards.
    """

    def solve(position, seed_q=Q_HOME) -> np.ndarray:
        pb = world.pb
        saved = world.joint_positions()
        down = pb.getQuaternionFromEuler((np.pi, 0.0, 0.0))
        q = np.array(seed_q, dtype=float)
        for _ in range(5):
            world.set_joint_positions(q)
            solution = pb.calculateInverseKinematics(
                world.robot_id, GRASP_TARGET_LINK, list(position), down,
                lowerLimits=list(Q_MIN) + [0.0, 0.0], upperLimits=list(Q_MAX) + [0.04, 0.04],
                jointRanges=list(Q_MAX - Q_MIN) + [0.04, 0.04],
                restPoses=list(Q_HOME) + [0.04, 0.04], maxNumIterations=200)
            q = np.clip(np.array(solution[:7]), Q_MIN, Q_MAX)
        world.set_joint_positions(saved)
        return q

    return solve


def run_until_idle(world, extra_ticks: int = 10, max_ticks: int = 2000) -> None:
    """Step until the running trajectory finished, then a few settling ticks."""
    for _ in range(max_ticks):
        if not world.trajectory_active():
            break
        world.step_control_period()
    for _ in range(extra_ticks):
        world.step_control_period()
