"""Pick-and-drop of one block in-process: hrc_sim World + the re-RRT* executor, every move
planned and checked; bad targets and occupied goals fail cleanly before anything moves."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hrc_domain.scene import default_cell
from hrc_domain.types import BlockState
from hrc_motion.core.kinematics import IKResult
from hrc_motion.core.pick_and_drop import PHASES, PickAndDrop
from hrc_motion.core.stack import build_inprocess_stack
from hrc_sim.core.world import World

SCENE = default_cell()
FAR_HANDS = [0.70, -0.34, 0.70, 0.34]  # both hands at the table's far corners


@pytest.fixture
def world():
    w = World(SCENE)
    yield w
    w.close()


def top_of(block) -> np.ndarray:
    return np.asarray(block.position) + np.array([0.0, 0.0, SCENE.block_size / 2])


def clear_blocks(blocks, hands=FAR_HANDS):
    """Blocks ordered by their distance from the nearer hand, farthest first."""
    hand_xy = np.reshape(hands, (2, 2))
    return sorted(blocks, key=lambda b: -np.min(np.linalg.norm(hand_xy - b.position[:2], axis=1)))


def stack_for(world, seed: int = 1, hands=FAR_HANDS):
    blocks = world.reset(seed, num_blocks=4, human_model="static", static_positions=hands)
    stack = build_inprocess_stack(world, scene=SCENE, planning_iterations=3000, seed=seed,
                                  latency_charge="fixed")
    return stack, blocks


def test_block_ends_in_the_bin(world):
    stack, blocks = stack_for(world)
    block = clear_blocks(blocks)[0]
    phases = []
    result = stack.pick_and_drop.run(block.id, top_of(block), yaw=block.yaw,
                                     on_phase=lambda phase, replans: phases.append(phase))
    assert result.success, result.message
    assert phases == list(PHASES)
    states = {b.id: b.state for b in world.all_blocks()}
    assert states[block.id] == BlockState.IN_BIN
    assert block.id not in [b.id for b in world.blocks()]
    assert world.held_block() is None
    assert result.replans == 0 and result.contacts == 0 and not result.goal_collision
    assert len(result.moves) == 4
    assert result.ee_path_length == pytest.approx(sum(m.ee_path_length for m in result.moves))
    assert result.duration >= sum(m.duration for m in result.moves) - 1e-9
    assert math.isfinite(result.min_distance) and result.min_distance > 0.0


def test_the_robot_is_at_rest_when_it_grasps_and_releases_so_the_block_lands_in_the_bin(world):
    # A move used to end as the arm passed through its goal (up to 1.3 rad/s): the block was
    # let go at ~1 m/s and flew out of the bin (it still counted as dropped).
    stack, blocks = stack_for(world)
    block = clear_blocks(blocks)[0]
    robot = stack.executor.robot
    speeds = []
    command = robot.gripper

    def gripper(close, width=0.0):
        speeds.append(float(np.max(np.abs(world.joint_velocities()))))
        return command(close, width)

    robot.gripper = gripper
    assert stack.pick_and_drop.run(block.id, top_of(block), yaw=block.yaw).success
    assert len(speeds) == 2 and max(speeds) < 0.1  # grasp, release (rad/s)
    for _ in range(30):  # a second for the block to fall and settle
        robot.hold()
        robot.tick()
    final = next(b for b in world.all_blocks() if b.id == block.id)
    offset = np.abs(final.position[:2] - np.asarray(SCENE.bin_center))
    assert np.all(offset <= np.asarray(SCENE.bin_size[:2]) / 2), final.position
    assert 0.0 < final.position[2] < SCENE.bin_size[2]


def test_two_tasks_in_a_row(world):
    stack, blocks = stack_for(world, seed=2)
    chosen = clear_blocks(blocks)[:2]
    for block in chosen:
        result = stack.pick_and_drop.run(block.id, top_of(block), yaw=block.yaw)
        assert result.success, result.message
    in_bin = {b.id for b in world.all_blocks() if b.state == BlockState.IN_BIN}
    assert in_bin == {b.id for b in chosen}


def test_occupied_grasp_fails_with_goal_collision(world):
    probe = World(SCENE)
    try:
        blocks = probe.reset(1, num_blocks=4)
    finally:
        probe.close()
    block = blocks[0]
    hands = [block.position[0], block.position[1], 0.70, 0.34]  # left hand on the block
    stack, blocks = stack_for(world, seed=1, hands=hands)
    result = stack.pick_and_drop.run(block.id, top_of(block), yaw=block.yaw)
    assert not result.success and result.goal_collision
    assert result.failed_phase == "approach"
    assert world.held_block() is None
    assert {b.id: b.state for b in world.all_blocks()}[block.id] == BlockState.ON_TABLE


@pytest.mark.parametrize("target, reason", [
    ((float("nan"), 0.0, 0.05), "NaN"),
    ((0.5, float("inf"), 0.05), "NaN or inf"),
    ((1.5, 0.0, 0.05), "outside the table workspace"),
    ((0.5, 0.0, 0.9), "height"),
])
def test_bad_targets_are_refused_before_moving(world, target, reason):
    stack, _ = stack_for(world)
    q_before = world.joint_positions()
    result = stack.pick_and_drop.run(7, target)
    assert not result.success and reason in result.message
    assert result.moves == ()
    np.testing.assert_allclose(world.joint_positions(), q_before, atol=1e-9)


def test_ik_failure_is_reported(world):
    stack, blocks = stack_for(world)

    def unreachable(position, yaw=None, q_seed=None):
        return IKResult(False, np.zeros(7), 1.0, 1.0, "unreachable: test")

    pick = PickAndDrop(stack.executor, SCENE, ik=unreachable)
    result = pick.run(blocks[0].id, top_of(blocks[0]), yaw=blocks[0].yaw)
    assert not result.success and "IK failed" in result.message
    assert result.moves == ()


def test_carried_block_is_part_of_the_collision_check():
    from hrc_motion.core.kinematics import solve_grasp_ik
    from hrc_motion.core.stack import make_checker
    from hrc_sim.core.arms import arms_state

    checker = make_checker()
    # Grasp target 11.5 cm above a hand sphere: the fingers clear it, a held cube would not.
    q = solve_grasp_ik((0.45, 0.0, 0.215), yaw=0.0).q
    checker.set_obstacles(arms_state(np.array([[0.45, 0.0], [0.70, 0.34]]), SCENE, 0.0))
    assert checker.config_valid(q)
    free_distance = checker.distance(q)
    checker.set_held_block(SCENE.block_size)
    assert not checker.config_valid(q)
    assert checker.distance(q) < free_distance
    checker.set_held_block(None)
    assert checker.config_valid(q)


def test_a_failed_grasp_leaves_the_gripper_open(world):
    # Closed on nothing, the fingers stayed closed, and the next task's descent pushed its
    # block away with them (logical seed 1000, deterministic motion: 14 grasps in a row failed).
    stack, blocks = stack_for(world)
    free = np.array([0.62, 0.0, SCENE.block_size])  # a table point no block is near
    assert min(np.linalg.norm(b.position[:2] - free[:2]) for b in blocks) > 0.08
    result = stack.pick_and_drop.run(99, free, yaw=0.0)
    assert not result.success and result.failed_phase == "grasp", result.message
    robot = stack.executor.robot
    for _ in range(15):
        robot.hold()
        robot.tick()
    assert world.finger_width() > 0.075 and world.held_block() is None
