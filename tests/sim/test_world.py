"""World behaviour: reproducible episodes, trajectory following, grasp/drop, safety truth."""

from __future__ import annotations

import numpy as np
import pybullet as p
import pytest
from conftest import run_until_idle
from hrc_domain.panda import Q_HOME, Q_MAX
from hrc_domain.scene import SceneConfig
from hrc_domain.types import BlockState, CapsuleKind
from hrc_sim.core.arms import SIDES
from hrc_sim.core.world import World


def episode_trace(world: World, seed: int, ticks: int = 45) -> dict:
    """Everything observable of a short episode with a moving arm and moving human."""
    world.reset(seed, human_model="gaussian")
    target = Q_HOME + np.array([0.3, 0.2, -0.2, 0.3, 0.1, -0.2, 0.4])
    world.follow_trajectory([1.0], [target])
    joints, hands, distances = [], [], []
    for _ in range(ticks):
        world.step_control_period()
        joints.append(world.joint_positions())
        hands.append(world.hand_positions())
        distances.append(world.min_human_distance())
    return {
        "joints": np.array(joints), "hands": np.array(hands), "distances": np.array(distances),
        "blocks": np.array([np.append(b.position, b.yaw) for b in world.all_blocks()]),
    }


def fresh_trace(seed: int, **world_kwargs) -> dict:
    """``episode_trace`` of a World built for it (and closed after)."""
    fresh_world = World(**world_kwargs)
    try:
        return episode_trace(fresh_world, seed=seed)
    finally:
        fresh_world.close()


def assert_same_traces(first: dict, *others: dict) -> None:
    for key, value in first.items():
        for other in others:
            assert np.array_equal(value, other[key]), key


def busy_episode(world: World, ik) -> None:
    """An episode that leaves all it can behind: a block dropped into the bin, another held
    by a robot still moving when the next reset comes."""
    blocks = world.reset(6, human_model="static")
    held, above = pick(world, ik, blocks[0])
    assert held == blocks[0].id
    world.follow_trajectory([2.0], [ik(np.array([*world.scene.bin_center, 0.30]), above)])
    run_until_idle(world)
    world.gripper_open()
    for _ in range(30):
        world.step_control_period()
    assert world.all_blocks()[0].state == BlockState.IN_BIN
    held, _ = pick(world, ik, blocks[1])
    assert held == blocks[1].id
    world.follow_trajectory([1.0], [Q_HOME])
    for _ in range(10):
        world.step_control_period()
    assert np.abs(world.joint_velocities()).max() > 0.1


def test_same_seed_gives_a_bit_identical_episode(world, ik):
    """Same seed, same episode, whatever the World ran before (a reset keeps the static
    bodies and replaces the blocks): the same as in a World built for it."""
    first = episode_trace(world, seed=5)
    busy_episode(world, ik)
    again = episode_trace(world, seed=5)
    assert_same_traces(first, again, fresh_trace(seed=5))
    other = episode_trace(world, seed=6)
    assert not np.array_equal(first["blocks"], other["blocks"])
    assert not np.array_equal(first["hands"], other["hands"])


def test_reset_scatters_non_overlapping_blocks_in_the_workspace(world):
    scene = world.scene
    for seed in range(5):
        blocks = world.reset(seed, num_blocks=12)
        assert [b.id for b in blocks] == list(range(12))
        xy = np.array([b.position[:2] for b in blocks])
        assert all(scene.in_workspace(p) for p in xy)
        gaps = np.linalg.norm(xy[:, None] - xy[None], axis=-1) + np.eye(12)
        assert gaps.min() >= scene.block_size * np.sqrt(2)
        assert all(b.state == BlockState.ON_TABLE for b in blocks)
        assert np.allclose([b.position[2] for b in blocks], scene.block_size / 2, atol=1e-3)


@pytest.mark.parametrize("kwargs, match", [
    ({"seed": -1}, "seed"), ({"seed": 2**32}, "seed"), ({"seed": 1.5}, "seed"),
    ({"seed": 0, "num_blocks": 51}, "num_blocks"),
    ({"seed": 0, "human_model": "teleporting"}, "unknown human model"),
    ({"seed": 0, "human_model": "gaussian", "sigma": 0.0}, "sigma"),
])
def test_bad_reset_is_rejected_and_keeps_the_episode(world, kwargs, match):
    blocks = world.reset(3, num_blocks=4)
    with pytest.raises(ValueError, match=match):
        world.reset(**kwargs)
    assert [b.id for b in world.blocks()] == [b.id for b in blocks]
    world.step_control_period()  # the old episode still runs


def test_trajectory_following_reaches_its_waypoints(world):
    world.reset(1, human_model="static")
    via = Q_HOME + np.array([0.4, 0.1, 0.0, 0.2, 0.0, 0.1, 0.0])
    goal = Q_HOME + np.array([-0.3, 0.2, 0.1, 0.4, -0.2, -0.3, 0.5])
    world.follow_trajectory([1.0, 2.0], [via, goal])
    reached_via = False
    while world.trajectory_active():
        world.step_control_period()
        if abs(world.time - 1.0) < 1e-6:
            reached_via = np.abs(world.joint_positions() - via).max() < 0.02
    assert reached_via
    run_until_idle(world)
    assert np.abs(world.joint_positions() - goal).max() < 2e-3


def test_new_trajectory_replaces_the_running_one(world):
    world.reset(1, human_model="static")
    first = Q_HOME + np.array([0.8, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    second = Q_HOME + np.array([-0.5, 0.0, 0.0, 0.3, 0.0, 0.0, 0.0])
    world.follow_trajectory([2.0], [first])
    for _ in range(15):
        world.step_control_period()
    world.follow_trajectory([1.0], [second])
    run_until_idle(world)
    assert np.abs(world.joint_positions() - second).max() < 2e-3


def test_cubic_trajectory_with_velocities(world):
    world.reset(1, human_model="static")
    mid = Q_HOME + 0.2
    end = Q_HOME + 0.4
    velocity = np.full(7, 0.2)
    world.follow_trajectory([1.0, 2.0], [mid, end], velocities=[velocity, np.zeros(7)])
    run_until_idle(world)
    assert np.abs(world.joint_positions() - end).max() < 2e-3


@pytest.mark.parametrize("times, positions", [
    ([1.0], [Q_HOME[:6]]),
    ([1.0], [np.full(7, np.nan)]),
    ([1.0, 0.5], [Q_HOME, Q_HOME]),
    ([1.0], [Q_MAX + 0.1]),
])
def test_bad_trajectories_are_rejected(world, times, positions):
    world.reset(1, human_model="static")
    with pytest.raises(ValueError):
        world.follow_trajectory(times, positions)
    world.step_control_period()
    assert np.abs(world.joint_positions() - Q_HOME).max() < 1e-3


def pick(world, ik, block):
    """Move the grasp target onto the block (from above) and close; returns the held id."""
    above = ik(block.position + [0.0, 0.0, 0.15], world.joint_positions())
    at = ik(block.position, above)
    world.follow_trajectory([1.5, 2.5], [above, at])
    run_until_idle(world)
    return world.gripper_close(), above


def test_grasp_and_drop_into_the_bin_removes_the_block(world, ik):
    blocks = world.reset(3, human_model="static")
    block = blocks[0]
    held, above = pick(world, ik, block)
    assert held == block.id
    assert world.held_block() == block.id
    over_bin = ik(np.array([*world.scene.bin_center, 0.30]), above)
    world.follow_trajectory([1.5, 3.5], [above, over_bin])
    run_until_idle(world)
    carried = next(b for b in world.all_blocks() if b.id == block.id)
    assert carried.state == BlockState.HELD and carried.position[2] > 0.2
    world.gripper_open()
    for _ in range(30):
        world.step_control_period()
    final = next(b for b in world.all_blocks() if b.id == block.id)
    assert final.state == BlockState.IN_BIN
    assert final.position[2] < world.scene.bin_size[2]
    assert block.id not in [b.id for b in world.blocks()]
    assert len(world.blocks()) == len(blocks) - 1


def test_closing_away_from_blocks_grasps_nothing(world, ik):
    blocks = world.reset(3, human_model="static")
    free = blocks[0].position + np.array([0.0, 0.0, 0.12])  # well above the block
    world.follow_trajectory([2.0], [ik(free)])
    run_until_idle(world)
    assert world.gripper_close() is None
    for _ in range(20):
        world.step_control_period()
    assert world.finger_width() < 0.005
    assert all(b.state == BlockState.ON_TABLE for b in world.all_blocks())


def test_release_over_the_table_puts_the_block_back(world, ik):
    blocks = world.reset(3, human_model="static")
    held, above = pick(world, ik, blocks[0])
    assert held == blocks[0].id
    world.follow_trajectory([1.0], [above])
    run_until_idle(world)
    world.gripper_open()
    for _ in range(30):
        world.step_control_period()
    block = next(b for b in world.blocks() if b.id == blocks[0].id)
    assert block.state == BlockState.ON_TABLE
    assert block.position[2] < 0.05


def test_a_forced_contact_is_counted(world, ik):
    # Hands far away first: no contact, positive distance.
    world.reset(2, num_blocks=0, human_model="static", static_positions=[0.9, -0.3, 0.9, 0.3])
    world.step_control_period()
    assert world.contacts_this_step() == 0 and world.min_human_distance() > 0.1
    # Left hand right where the gripper goes.
    point = np.array([0.5, 0.0])
    world.reset(2, num_blocks=0, human_model="static", static_positions=[*point, 0.9, 0.3])
    world.follow_trajectory([2.0], [ik(np.array([*point, world.scene.arm_height]))])
    contact_ticks = 0
    for _ in range(80):
        world.step_control_period()
        contact_ticks += world.contacts_this_step() > 0
    assert contact_ticks > 0
    assert world.safety.contact_ticks == contact_ticks
    assert world.safety.contact_events >= 1
    assert world.min_human_distance() <= 0.0
    assert world.safety.min_distance <= 0.0


def test_human_arms_follow_the_skeleton_convention(world):
    world.reset(4, human_model="gaussian")
    world.step_control_period()
    arms = world.human_arms()
    assert arms.stamp == pytest.approx(world.time)
    scene: SceneConfig = world.scene
    for side, hand_xy in zip(SIDES, world.hand_positions(), strict=True):
        mine = {c.kind: c for c in arms.capsules if c.side == side}
        cylinder, sphere = mine[CapsuleKind.CYLINDER], mine[CapsuleKind.SPHERE]
        assert np.allclose(sphere.start[:2], hand_xy) and sphere.radius == scene.hand_radius
        assert np.linalg.norm(cylinder.end - cylinder.start) == pytest.approx(scene.forearm_length)
        assert np.linalg.norm(sphere.start - cylinder.end) == pytest.approx(world.hand_offset)
        assert cylinder.start[0] > cylinder.end[0]  # arms enter from +x (the human's side)
        assert np.allclose([cylinder.start[2], sphere.start[2]], scene.arm_height)


def test_a_block_that_comes_to_lie_in_the_bin_is_in_the_bin(world):
    """Blocks thrown about near the bin (not released by the gripper): after every tick each
    block's state is what the rule gives when every block's centre is read (over the bin's
    inner floor and below its rim: IN_BIN, for good); some land in the bin, some do not."""
    world.reset(4, num_blocks=12, human_model="static")
    rng = np.random.default_rng(2)
    (x_centre, y_centre), (x_half, y_half) = world._bin_centre_half
    top = world.scene.bin_size[2]
    client = world.client_id
    for body in world._block_bodies.values():
        start = (x_centre + rng.uniform(-0.25, 0.25), y_centre + rng.uniform(-0.25, 0.25),
                 rng.uniform(0.05, 0.4))
        p.resetBasePositionAndOrientation(body, start, (0, 0, 0, 1), physicsClientId=client)
        p.resetBaseVelocity(body, rng.normal(0.0, 0.8, 3).tolist(), [0, 0, 0],
                            physicsClientId=client)
    expected = dict(world._block_states)
    for _ in range(90):
        world.step_control_period()
        for block_id, body in world._block_bodies.items():
            x, y, z = p.getBasePositionAndOrientation(body, physicsClientId=client)[0]
            if (expected[block_id] == BlockState.ON_TABLE and abs(x - x_centre) <= x_half
                    and abs(y - y_centre) <= y_half and z < top):
                expected[block_id] = BlockState.IN_BIN
        assert world._block_states == expected
    assert set(expected.values()) == {BlockState.ON_TABLE, BlockState.IN_BIN}
