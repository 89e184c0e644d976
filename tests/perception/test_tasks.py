"""Task list over frames: seen, hidden under an arm (kept with age), gone after real misses."""

import numpy as np
import pytest
from hrc_domain.types import Capsule, CapsuleKind, Side
from hrc_perception.core.markers import BlockLocator, BlockObservation, MarkerConfig
from hrc_perception.core.tasks import TaskList, TaskListConfig, TrackStatus
from hrc_perception.core.visibility import miss_explainer, segment_distance
from perception_synthetic import default_camera, render

CONFIG = MarkerConfig(marker_length=0.0375)
BLOCKS = [(0, (0.40, 0.10, 0.025), 0.3), (1, (0.60, -0.12, 0.025), -0.5),
          (2, (0.52, 0.25, 0.025), 1.2)]
# A left forearm lying over block 1 (10 cm above the table, radius 4.5 cm).
ARM_OVER_1 = (Capsule(Side.LEFT, CapsuleKind.CYLINDER, (0.85, -0.12, 0.10), (0.60, -0.12, 0.10),
                      0.045),)


def observation(block_id, position, yaw=0.0):
    return BlockObservation(block_id, np.asarray(position, float), yaw, 0.0, 0.0, 0.1,
                            np.zeros((4, 2)))


def frame(tasks, camera, blocks, stamp, arms=()):
    painted = [(c.start, c.end, c.radius) for c in arms]
    image = render(camera, blocks, marker_length=0.0375, arms=painted,
                   rng=np.random.default_rng(int(stamp * 10)))
    result = BlockLocator(CONFIG).process(image, camera)
    explain = miss_explainer(camera, arms, CONFIG.block_size)
    tracked = tasks.update(stamp, result.blocks, explain, result.duplicate_ids)
    return {b.id: b for b in tracked}


def test_partially_occluded_block_is_kept_hidden_with_its_age():
    camera = default_camera()
    tasks = TaskList(TaskListConfig(gone_after=0.5, gone_after_frames=3))
    first = frame(tasks, camera, BLOCKS, 0.0)
    assert all(b.status == TrackStatus.SEEN for b in first.values()) and len(first) == 3
    for k in range(1, 20):  # two seconds under the arm
        tracked = frame(tasks, camera, BLOCKS, 0.1 * k, ARM_OVER_1)
    assert tracked[1].status == TrackStatus.HIDDEN
    assert tracked[1].hidden_reason == "under the left arm"
    assert tracked[1].age(1.9) == pytest.approx(1.9)
    assert np.linalg.norm(tracked[1].position - BLOCKS[1][1]) < 0.003
    assert tracked[0].status == tracked[2].status == TrackStatus.SEEN
    # The arm leaves: the block is seen again.
    assert frame(tasks, camera, BLOCKS, 2.0)[1].status == TrackStatus.SEEN


def test_picked_block_goes_after_enough_unexplained_misses():
    camera = default_camera()
    tasks = TaskList(TaskListConfig(gone_after=0.25, gone_after_frames=3))
    frame(tasks, camera, BLOCKS, 0.0)
    without_2 = BLOCKS[:2]
    statuses = [frame(tasks, camera, without_2, 0.1 * k)[2].status for k in range(1, 6)]
    # Misses at 0.1, 0.2 (hidden: not detected), 0.3 (3 frames but only 0.2 s), then gone.
    assert statuses[:3] == [TrackStatus.HIDDEN] * 3
    assert statuses[3:] == [TrackStatus.GONE] * 2
    assert [b.id for b in tasks.remaining()] == [0, 1]
    # Put back, it is seen again.
    assert frame(tasks, camera, BLOCKS, 0.6)[2].status == TrackStatus.SEEN


def test_out_of_view_blocks_are_hidden_not_gone():
    camera = default_camera()
    tasks = TaskList(TaskListConfig(gone_after=0.0, gone_after_frames=1))
    tasks.update(0.0, [observation(5, (2.0, 0.0, 0.025))])  # far outside the image
    tracked = tasks.update(1.0, [], miss_explainer(camera, (), 0.05))
    assert tracked[0].status == TrackStatus.HIDDEN and tracked[0].hidden_reason == "out of view"


def test_hidden_max_age_eventually_drops_a_hidden_block():
    tasks = TaskList(TaskListConfig(hidden_max_age=1.0))
    tasks.update(0.0, [observation(5, (0.5, 0.0, 0.025))])
    def always_hidden(block):
        return "under the left arm"
    assert tasks.update(0.9, [], always_hidden)[0].status == TrackStatus.HIDDEN
    assert tasks.update(1.1, [], always_hidden)[0].status == TrackStatus.GONE


def test_ambiguous_frame_leaves_the_block_unchanged():
    tasks = TaskList(TaskListConfig(gone_after=0.0, gone_after_frames=1))
    tasks.update(0.0, [observation(5, (0.5, 0.0, 0.025))])
    tracked = tasks.update(0.1, [], None, ambiguous_ids=[5])
    assert tracked[0].status == TrackStatus.SEEN and tracked[0].last_seen == 0.0


def test_clock_jumping_back_resets_the_list():
    tasks = TaskList()
    tasks.update(10.0, [observation(5, (0.5, 0.0, 0.025))])
    assert tasks.update(0.0, [observation(6, (0.4, 0.0, 0.025))])[0].id == 6
    assert [b.id for b in tasks.blocks()] == [6]


@pytest.mark.parametrize("kwargs", [{"gone_after": -1.0}, {"gone_after_frames": 0},
                                    {"hidden_max_age": 0.0}])
def test_task_list_config_validation(kwargs):
    with pytest.raises(ValueError):
        TaskListConfig(**kwargs)


@pytest.mark.parametrize("seed", range(20))
def test_segment_distance_matches_dense_sampling(seed):
    rng = np.random.default_rng(seed)
    p0, p1, q0, q1 = rng.normal(size=(4, 3))
    if seed % 5 == 0:
        q1 = q0.copy()  # degenerate second segment (a sphere)
    s = np.linspace(0, 1, 801)[:, None]
    a, b = p0 + s * (p1 - p0), q0 + s * (q1 - q0)
    brute = np.min(np.linalg.norm(a[:, None] - b[None], axis=2))
    assert segment_distance(p0, p1, q0, q1) == pytest.approx(brute, abs=5e-3)
    assert segment_distance(p0, p1, q0, q1) <= brute + 1e-9
