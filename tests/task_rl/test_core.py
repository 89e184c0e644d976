"""Unit tests of the task-planner core: grid, action mapping, nearest task, reward, episode."""

from __future__ import annotations

import numpy as np
import pytest
from hrc_domain.scene import default_cell
from hrc_domain.types import Block, Capsule, CapsuleKind, HumanArmsState, Side
from hrc_task_rl.core.goal_check import GripperColumnCheck, segment_segment_distance
from hrc_task_rl.core.grid import ActionMap, WorkspaceGrid, segment_to_boxes_distance
from hrc_task_rl.core.task import PickTask, RewardWeights, nearest_block
from hrc_task_rl.core.types import TaskOutcome

SCENE = default_cell()  # workspace x 0.30..0.70, y -0.35..0.35: cells 0.04 × 0.07 m


def hand(side: Side, x: float, y: float, radius: float = 0.01) -> Capsule:
    return Capsule(side, CapsuleKind.SPHERE, (x, y, 0.1), (x, y, 0.1), radius)


def forearm(side: Side, p0, p1, radius: float) -> Capsule:
    return Capsule(side, CapsuleKind.CYLINDER, (*p0, 0.1), (*p1, 0.1), radius)


def block(block_id: int, x: float, y: float) -> Block:
    return Block(block_id, (x, y, 0.025))


NO_ARMS = HumanArmsState(0.0, ())


@pytest.mark.parametrize("xy, cell", [
    ((0.30, -0.35), (0, 0)),
    ((0.70, 0.35), (9, 9)),       # the high edge belongs to the last cell
    ((0.3399, -0.2801), (0, 0)),
    ((0.34, -0.28), (1, 1)),      # a border belongs to the higher cell
    ((0.51, 0.01), (5, 5)),
    ((0.69, -0.34), (9, 0)),
])
def test_cell_of_known_points(xy, cell):
    assert WorkspaceGrid(SCENE).cell_of(xy) == cell


@pytest.mark.parametrize("xy", [(0.29, 0.0), (0.71, 0.0), (0.5, 0.36), (np.nan, 0.0)])
def test_cell_of_outside_is_none(xy):
    assert WorkspaceGrid(SCENE).cell_of(xy) is None


def test_blocks_layer_marks_block_cells():
    grid = WorkspaceGrid(SCENE)
    blocks = [block(0, 0.31, -0.34), block(1, 0.51, 0.01), block(2, 0.52, 0.02),
              block(3, 0.9, 0.0)]  # two in one cell; one off the workspace
    obs = grid.encode(blocks, NO_ARMS)
    assert obs.shape == (3, 10, 10) and obs.dtype == np.float32
    expected = np.zeros((10, 10))
    expected[0, 0] = expected[5, 5] = 1.0
    np.testing.assert_array_equal(obs[0], expected)
    assert not obs[1:].any()


def test_hand_marking_is_one_hot_per_side():
    grid = WorkspaceGrid(SCENE, arm_marking="hand")
    arms = HumanArmsState(0.0, (hand(Side.LEFT, 0.45, -0.10, 0.06),
                                forearm(Side.LEFT, (0.45, -0.10), (0.75, -0.10), 0.045),
                                hand(Side.RIGHT, 0.61, 0.20)))
    obs = grid.encode([], arms)
    assert obs[1].sum() == -1 and obs[1][grid.cell_of((0.45, -0.10))] == -1
    assert obs[2].sum() == -1 and obs[2][grid.cell_of((0.61, 0.20))] == -1


def test_footprint_marks_cells_the_arm_covers():
    grid = WorkspaceGrid(SCENE)
    # A hand of radius 0.01 in the middle of cell (3, 4): only that cell.
    centre = grid.cell_centre(3, 4)
    obs = grid.encode([], HumanArmsState(0.0, (hand(Side.RIGHT, *centre),)))
    assert obs[2].sum() == -1 and obs[2, 3, 4] == -1 and not obs[1].any()
    # A forearm along x at the centre line of column 4, thin: exactly the cells of column 4
    # from its start row to the workspace edge.
    y = grid.cell_centre(0, 4)[1]
    arm = forearm(Side.LEFT, (0.45, y), (0.90, y), 0.005)
    mask = grid.arm_cells(HumanArmsState(0.0, (arm,)), Side.LEFT)
    expected = np.zeros((10, 10), dtype=bool)
    expected[grid.cell_of((0.45, y))[0]:, 4] = True
    np.testing.assert_array_equal(mask, expected)
    # A wide forearm reaches the neighbouring columns too (0.05 > half a cell width 0.035).
    wide = forearm(Side.LEFT, (0.45, y), (0.90, y), 0.05)
    mask = grid.arm_cells(HumanArmsState(0.0, (wide,)), Side.LEFT)
    assert mask[:, 3:6].sum() > mask[:, 4].sum() and not mask[:, :3].any()


def test_footprint_matches_sampled_geometry():
    """Cells marked == cells containing some point of the stadium (dense sampling check)."""
    rng = np.random.default_rng(3)
    grid = WorkspaceGrid(SCENE)
    for _ in range(20):
        p0, p1 = rng.uniform([0.2, -0.45], [0.8, 0.45], size=(2, 2))
        radius = rng.uniform(0.01, 0.08)
        mask = grid.arm_cells(HumanArmsState(0.0, (forearm(Side.LEFT, p0, p1, radius),)),
                              Side.LEFT)
        points = rng.uniform(grid.low, grid.high, size=(20000, 2))
        t = np.clip((points - p0) @ (p1 - p0) / ((p1 - p0) @ (p1 - p0)), 0, 1)
        inside = np.linalg.norm(points - (p0 + t[:, None] * (p1 - p0)), axis=1) < radius
        sampled = np.zeros((10, 10), dtype=bool)
        for point in points[inside]:
            sampled[grid.cell_of(point)] = True
        assert not (sampled & ~mask).any()  # no covered cell is missed
        # every marked cell holds footprint points: sample densely inside the cell itself
        for row, col in zip(*np.nonzero(mask & ~sampled)):
            low = grid.low + np.array([row, col]) * grid.cell_size
            cell_points = rng.uniform(low, low + grid.cell_size, size=(20000, 2))
            t = np.clip((cell_points - p0) @ (p1 - p0) / ((p1 - p0) @ (p1 - p0)), 0, 1)
            gap = np.linalg.norm(cell_points - (p0 + t[:, None] * (p1 - p0)), axis=1)
            assert gap.min() < radius + 1e-3


def test_segment_to_boxes_distance_cases():
    low, high = np.array([[0.0, 0.0]]), np.array([[1.0, 1.0]])
    assert segment_to_boxes_distance((0.5, -1), (0.5, 2), low, high)[0] == 0.0  # crosses
    assert segment_to_boxes_distance((2, 0.5), (3, 0.5), low, high)[0] == pytest.approx(1.0)
    assert segment_to_boxes_distance((2, 2), (2, 2), low, high)[0] == pytest.approx(np.sqrt(2))
    # Passing a corner diagonally: distance from corner (1, 1) to the line x + y = 3.
    assert segment_to_boxes_distance((3, 0), (0, 3), low, high)[0] == pytest.approx(
        1 / np.sqrt(2))


@pytest.mark.parametrize("action, xy", [
    ((-1, -1), (0.30, -0.35)), ((1, 1), (0.70, 0.35)), ((0, 0), (0.50, 0.0)),
    ((0.5, -0.5), (0.60, -0.175)),
])
def test_action_map_corners_and_centre(action, xy):
    actions = ActionMap(SCENE)
    np.testing.assert_allclose(actions.to_xy(action), xy)
    np.testing.assert_allclose(actions.to_action(xy), action, atol=1e-6)


@pytest.mark.parametrize("action", [(1.5, 0), (np.nan, 0), (0, np.inf)])
def test_action_map_rejects_out_of_range(action):
    with pytest.raises(ValueError):
        ActionMap(SCENE).to_xy(action)


def test_nearest_block_snapping_and_ties():
    blocks = [block(2, 0.40, 0.0), block(5, 0.60, 0.0), block(7, 0.50, 0.20)]
    chosen, distance = nearest_block((0.58, 0.01), blocks)
    assert chosen.id == 5 and distance == pytest.approx(np.hypot(0.02, 0.01))
    assert nearest_block((0.50, 0.0), blocks)[0].id == 2  # tie: lower id (first given)
    assert nearest_block((0.5, 0.5), []) == (None, 0.0)


def test_decide_clips_and_snaps():
    task = PickTask(ActionMap(SCENE))
    blocks = [block(1, 0.31, -0.34), block(4, 0.69, 0.34)]
    decision = task.decide((3.0, 3.0), blocks)
    np.testing.assert_allclose(decision.action, (1, 1))
    assert decision.nearest.id == 4
    with pytest.raises(ValueError):
        task.decide((np.nan, 0), blocks)


def test_reward_terms_each_change_as_specified():
    weights = RewardWeights(achieved=2.0, goal_collision=3.0, replan=0.5, distance=4.0)
    base = weights.reward(False, False, 0, 0.0)
    assert base == 0.0
    assert weights.reward(True, False, 0, 0.0) - base == pytest.approx(2.0)
    assert weights.reward(False, True, 0, 0.0) - base == pytest.approx(-3.0)
    assert weights.reward(False, False, 3, 0.0) - base == pytest.approx(-1.5)
    assert weights.reward(False, False, 0, 0.25) - base == pytest.approx(-1.0)
    with pytest.raises(ValueError):
        RewardWeights(replan=-1.0)


def test_score_occupied_goal_assigns_no_task():
    task = PickTask(ActionMap(SCENE))
    decision = task.decide((0, 0), [block(3, 0.5, 0.01)])
    result = task.score(decision, goal_occupied=True, outcome=None)
    assert result.task_id == -1 and result.goal_collision and not result.achieved
    assert result.reward == pytest.approx(-1.0 - 0.01)
    with pytest.raises(ValueError):
        task.score(decision, goal_occupied=True, outcome=TaskOutcome(achieved=False))


def test_score_executed_task_and_episode_counters():
    task = PickTask(ActionMap(SCENE), num_to_pick=2, max_steps=3)
    blocks = [block(3, 0.5, 0.0), block(8, 0.4, 0.2)]
    first = task.score(task.decide((0, 0), blocks),
                       False, TaskOutcome(True, replans=2, min_distance=0.3, contacts=0))
    assert first.task_id == 3 and first.achieved and first.reward == pytest.approx(1 - 0.2)
    assert not task.terminated(remaining=1) and not task.truncated()
    second = task.score(task.decide((0, 0), blocks[1:]),
                        False, TaskOutcome(False, goal_collision=True, replans=1,
                                           min_distance=0.1, contacts=1))
    assert second.task_id == 8 and second.goal_collision and not second.achieved
    info = task.info(second)
    assert info["failures"] == 1 and info["goal_collisions"] == 1 and info["replans_total"] == 3
    assert info["contacts_total"] == 1 and info["min_separation"] == pytest.approx(0.1)
    assert info["picked"] == 1 and info["task_id"] == 8
    task.score(task.decide((0, 0), blocks[1:]), False, TaskOutcome(True))
    assert task.terminated(remaining=0) and task.stats.picked_ids == [3, 8]
    task.start()
    assert task.stats.steps == 0


def test_truncation_at_step_limit():
    task = PickTask(ActionMap(SCENE), num_to_pick=1, max_steps=2)
    blocks = [block(0, 0.5, 0.0)]
    for _ in range(2):
        task.score(task.decide((0, 0), blocks), True, None)
    assert task.truncated() and not task.terminated(remaining=1)
    with pytest.raises(ValueError):
        PickTask(num_to_pick=6, max_steps=3)


def test_goal_check_column_against_arms():
    check = GripperColumnCheck(SCENE, gripper_radius=0.06, inflation=0.02)
    arm = forearm(Side.LEFT, (0.5, 0.0), (0.9, 0.0), 0.045)
    arms = HumanArmsState(0.0, (arm, hand(Side.LEFT, 0.5, 0.0, 0.06)))
    assert check(block(0, 0.55, 0.0), arms)            # under the forearm
    assert check(block(0, 0.5, 0.10), arms)            # within hand + gripper + margin
    assert not check(block(0, 0.5, 0.15), arms)        # 0.15 > 0.06 + 0.06 + 0.02
    assert not check(block(0, 0.35, 0.0), arms)
    assert not check(block(0, 0.5, 0.0), NO_ARMS)


def test_segment_segment_distance_known_cases():
    assert segment_segment_distance((0, 0, 0), (1, 0, 0), (0, 1, 0), (1, 1, 0)) == \
        pytest.approx(1.0)
    assert segment_segment_distance((0, 0, 0), (1, 0, 0), (0.5, -1, 1), (0.5, 1, 1)) == \
        pytest.approx(1.0)
    assert segment_segment_distance((0, 0, 0), (0, 0, 0), (3, 4, 0), (3, 4, 0)) == \
        pytest.approx(5.0)
    assert segment_segment_distance((0, 0, 0), (1, 0, 0), (2, 0, 0), (3, 0, 0)) == \
        pytest.approx(1.0)
