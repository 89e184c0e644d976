"""Block localisation and the task list on images rendered by hrc_sim's PyBullet World."""

import numpy as np
import pytest
from hrc_perception.core.camera import CameraModel
from hrc_perception.core.markers import BlockLocator, MarkerConfig
from hrc_perception.core.tasks import TaskList, TrackStatus
from hrc_perception.core.visibility import miss_explainer

World = pytest.importorskip("hrc_sim.core.world").World

# The sim's marker: a 6-cell black square on an 8-cell top face of a 5 cm block.
CONFIG = MarkerConfig(marker_length=0.05 * 6 / 8)


@pytest.fixture(scope="module")
def world():
    with World() as sim_world:
        yield sim_world


def snapshot(world):
    rgb, k, world_from_camera = world.render_camera()
    camera = CameraModel(rgb.shape[1], rgb.shape[0], k, [], world_from_camera)
    return rgb, camera


@pytest.mark.parametrize("seed", [0, 1])
def test_unoccluded_blocks_are_all_found_within_millimetres(world, seed):
    truth = {b.id: b for b in world.reset(seed, num_blocks=12, human_model="static")}
    rgb, camera = snapshot(world)
    result = BlockLocator(CONFIG).process(rgb, camera)
    found = {b.id: b for b in result.blocks}
    assert sorted(found) == sorted(truth)
    for block_id, block in truth.items():
        error = np.linalg.norm(found[block_id].position - block.position)
        assert error < 0.003, f"block {block_id}: {error * 1000:.1f} mm"
        # Sim yaws are within +-45 deg and the marker frame is the block frame.
        assert abs(found[block_id].yaw - block.yaw) < np.deg2rad(3)


def test_block_under_an_arm_stays_in_the_task_list(world):
    seed = 3
    truth = {b.id: b for b in world.reset(seed, num_blocks=8, human_model="static")}
    tasks = TaskList()
    rgb, camera = snapshot(world)
    result = BlockLocator(CONFIG).process(rgb, camera)
    tasks.update(0.0, result.blocks)
    assert all(b.status == TrackStatus.SEEN for b in tasks.blocks()) and len(tasks.blocks()) == 8

    # Same layout, the left hand now resting over block 0.
    target = truth[0].position[:2]
    world.reset(seed, num_blocks=8, human_model="static",
                static_positions=[target[0], target[1], 1.0, 0.2])
    rgb, camera = snapshot(world)
    result = BlockLocator(CONFIG).process(rgb, camera)
    assert 0 not in {b.id for b in result.blocks}
    explain = miss_explainer(camera, world.human_arms().capsules, CONFIG.block_size)
    tracked = {b.id: b for b in tasks.update(0.5, result.blocks, explain)}
    assert tracked[0].status == TrackStatus.HIDDEN
    assert tracked[0].hidden_reason == "under the left arm"
    assert tracked[0].age(0.5) == pytest.approx(0.5)
    assert np.linalg.norm(tracked[0].position - truth[0].position) < 0.003
    # Every block the render lost is explained by the arm, none is dropped.
    assert len(tasks.remaining()) == 8
    for block in tracked.values():
        if block.status == TrackStatus.HIDDEN:
            assert block.hidden_reason.startswith("under the")
