"""The kinematic World (physics="kinematic"): exact trajectory following, rigid grasp, a drop
into the bin, resting blocks that stay put, and the same first contact as the dynamic World."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import run_until_idle
from hrc_domain.panda import Q_HOME
from hrc_domain.types import BlockState
from hrc_sim.core.trajectory import TrajectoryFollower
from hrc_sim.core.world import GRASP_TARGET_LINK, World


@pytest.fixture(scope="module")
def world():
    """A kinematic World shared by this module's tests (conftest's ``ik`` uses it too)."""
    sim = World(physics="kinematic")
    yield sim
    sim.close()


def test_bad_physics_is_rejected():
    with pytest.raises(ValueError, match="physics"):
        World(physics="quantum")


def test_the_arm_follows_the_trajectory_exactly(world):
    world.reset(1, human_model="static")
    times = np.array([0.4, 1.0, 1.3])
    positions = Q_HOME + np.array([[0.3, 0.2, -0.2, 0.3, 0.1, -0.2, 0.4],
                                   [-0.2, 0.1, 0.2, -0.1, 0.3, 0.2, -0.3],
                                   [0.0, 0.0, 0.1, 0.2, 0.0, 0.1, 0.0]])
    velocities = np.full((3, 7), 0.1)
    world.follow_trajectory(times, positions, velocities)
    reference = TrajectoryFollower(0.0, Q_HOME, times, positions, velocities)
    for _ in range(45):
        world.step_control_period()
        q, qd = reference.sample(world.time)
        assert np.allclose(world.joint_positions(), q, atol=1e-12, rtol=0)
        assert np.allclose(world.joint_velocities(), qd, atol=1e-12, rtol=0)
    assert not world.trajectory_active()
    assert np.allclose(world.joint_positions(), positions[-1], atol=1e-12, rtol=0)
    for _ in range(5):  # holds its last waypoint at rest
        world.step_control_period()
    assert np.allclose(world.joint_positions(), positions[-1], atol=1e-12, rtol=0)
    assert np.allclose(world.joint_velocities(), 0.0, atol=1e-12)


def pick(world, ik, block):
    above = ik(block.position + np.array([0.0, 0.0, 0.10]))
    at = ik(block.position, above)
    world.follow_trajectory([1.5, 2.5], [above, at])
    run_until_idle(world)
    return world.gripper_close(), above


def in_hand_frame(world, block_id: int) -> np.ndarray:
    """(7,) pose of the block in the grasp-target link's frame (position, quaternion)."""
    pb = world.pb
    link = pb.getLinkState(world.robot_id, GRASP_TARGET_LINK, computeForwardKinematics=1)
    body = pb.getBasePositionAndOrientation(world._block_bodies[block_id])
    position, orientation = pb.multiplyTransforms(*pb.invertTransform(link[4], link[5]), *body)
    return np.array([*position, *orientation]) * np.sign(orientation[3] or 1.0)


def test_a_grasped_block_moves_with_the_hand_and_lands_in_the_bin(world, ik):
    blocks = world.reset(3, human_model="static")
    resting = {b.id: b.position.copy() for b in blocks[1:]}
    held, above = pick(world, ik, blocks[0])
    assert held == blocks[0].id
    offset = None
    over_bin = ik(np.array([*world.scene.bin_center, 0.30]), above)
    world.follow_trajectory([1.5, 3.5], [above, over_bin])
    while world.trajectory_active():
        world.step_control_period()
        carried = next(b for b in world.all_blocks() if b.id == held)
        relative = in_hand_frame(world, held)
        if offset is None:
            offset = relative
        assert np.allclose(relative, offset, atol=1e-6)  # rigid with the hand (to PyBullet µm)
        assert carried.state == BlockState.HELD
    world.gripper_open()
    world.step_control_period()
    final = next(b for b in world.all_blocks() if b.id == held)
    assert final.state == BlockState.IN_BIN
    assert final.position[2] < world.scene.bin_size[2]
    # Let go where it was: straight down onto the bin's floor.
    assert np.allclose(final.position[:2], carried.position[:2], atol=1e-9)
    assert held not in [b.id for b in world.blocks()]
    for block in world.all_blocks():  # the others never moved
        if block.id in resting:
            assert np.array_equal(block.position, resting[block.id])
            assert block.state == BlockState.ON_TABLE


def test_release_over_the_table_puts_the_block_on_it(world, ik):
    blocks = world.reset(3, human_model="static")
    held, above = pick(world, ik, blocks[0])
    world.follow_trajectory([1.0], [above])
    run_until_idle(world)
    world.gripper_open()
    world.step_control_period()
    block = next(b for b in world.blocks() if b.id == held)
    assert block.state == BlockState.ON_TABLE
    assert block.position[2] == pytest.approx(world.scene.block_size / 2)


def first_contact_tick(world: World, target: np.ndarray, point) -> int | None:
    world.reset(2, num_blocks=0, human_model="static", static_positions=[*point, 0.9, 0.3])
    world.follow_trajectory([2.0], [target])
    for tick in range(80):
        world.step_control_period()
        if world.contacts_this_step():
            return tick
    return None


@pytest.mark.parametrize("point", [(0.5, 0.0), (0.45, 0.1), (0.55, -0.1)])
def test_kinematic_and_dynamic_see_the_first_contact_within_one_tick(world, ik, point):
    target = ik(np.array([*point, world.scene.arm_height]))
    dynamic = World()
    try:
        expected = first_contact_tick(dynamic, target, point)
    finally:
        dynamic.close()
    found = first_contact_tick(world, target, point)
    assert expected is not None and found is not None
    assert abs(found - expected) <= 1
    assert world.safety.contact_events >= 1 and world.min_human_distance() <= 0.0


def test_reset_keeps_the_static_bodies_and_repeats_the_episode(world):
    """A kinematic reset replaces only the blocks: the same seed gives the same episode as in
    a fresh World, and no body is left over from the episode before."""
    from test_world import assert_same_traces, episode_trace, fresh_trace

    first = episode_trace(world, seed=5)
    bodies = world.pb.getNumBodies()
    episode_trace(world, seed=6)
    world.reset(7, num_blocks=3)
    again = episode_trace(world, seed=5)
    assert world.pb.getNumBodies() == bodies
    assert_same_traces(first, again, fresh_trace(seed=5, physics="kinematic"))
