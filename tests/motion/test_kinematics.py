"""Panda FK against pybullet's link states, and verified grasp IK."""

from __future__ import annotations

import numpy as np
import pybullet
import pybullet_data
import pytest
from hrc_domain.panda import Q_HOME, Q_MAX, Q_MIN, within_limits
from hrc_motion.core import kinematics

# pybullet link index -> our frame index (link 11 is the grasp target).
PYBULLET_TO_FRAME = {
    0: 1,
    1: 2,
    2: 3,
    3: 4,
    4: 5,
    5: 6,
    6: 7,
    7: 8,
    8: 9,
    9: 11,
    10: 12,
    11: 10,
}


@pytest.fixture(scope="module")
def panda():
    client = pybullet.connect(pybullet.DIRECT)
    robot = pybullet.loadURDF(
        pybullet_data.getDataPath() + "/franka_panda/panda.urdf",
        useFixedBase=True,
        physicsClientId=client,
    )
    yield client, robot
    pybullet.disconnect(client)


def test_fk_matches_pybullet_on_1000_random_configurations(panda):
    client, robot = panda
    rng = np.random.default_rng(1)
    qs = rng.uniform(Q_MIN, Q_MAX, (1000, 7))
    fingers = rng.uniform(0.0, 0.04, 1000)
    worst_position = worst_rotation = 0.0
    for q, finger in zip(qs, fingers):
        frames = kinematics.forward_kinematics(q, finger=finger)
        pybullet.resetJointStatesMultiDof(
            robot,
            [0, 1, 2, 3, 4, 5, 6, 9, 10],
            [[x] for x in q] + [[finger], [finger]],
            physicsClientId=client,
        )
        states = pybullet.getLinkStates(
            robot, list(PYBULLET_TO_FRAME), computeForwardKinematics=True, physicsClientId=client
        )
        for frame_index, state in zip(PYBULLET_TO_FRAME.values(), states):
            rotation = np.array(pybullet.getMatrixFromQuaternion(state[5])).reshape(3, 3)
            frame = frames[frame_index]
            worst_position = max(worst_position, np.linalg.norm(frame[:3, 3] - state[4]))
            worst_rotation = max(worst_rotation, np.abs(frame[:3, :3] - rotation).max())
    assert worst_position < 1e-4
    assert worst_rotation < 1e-4


def test_batch_fk_equals_single_fk():
    rng = np.random.default_rng(2)
    qs = rng.uniform(Q_MIN, Q_MAX, (20, 7))
    batch = kinematics.forward_kinematics_batch(qs)
    assert batch.shape == (20, kinematics.N_FRAMES, 4, 4)
    for q, frames in zip(qs, batch):
        np.testing.assert_allclose(kinematics.forward_kinematics(q), frames, atol=1e-12)


def test_base_frame_is_identity_and_grasp_is_past_the_hand():
    frames = kinematics.forward_kinematics(Q_HOME)
    np.testing.assert_allclose(frames[0], np.eye(4))
    hand, grasp = frames[kinematics.HAND_FRAME], frames[kinematics.GRASP_FRAME]
    np.testing.assert_allclose(grasp[:3, 3] - hand[:3, 3], 0.105 * hand[:3, 2], atol=1e-12)


def _targets(rng, count):
    low = np.array([0.30, -0.35, 0.025])
    high = np.array([0.70, 0.35, 0.35])
    return rng.uniform(low, high, (count, 3))


@pytest.mark.parametrize("yaw_given", [False, True])
def test_ik_reaches_table_targets_pointing_down_within_limits(yaw_given):
    rng = np.random.default_rng(3)
    for target in _targets(rng, 25):
        yaw = float(rng.uniform(-np.pi / 2, np.pi / 2)) if yaw_given else None
        result = kinematics.solve_grasp_ik(target, yaw=yaw)
        assert result.success, (target, yaw, result.message)
        assert within_limits(result.q)
        pose = kinematics.grasp_pose(result.q)
        assert np.linalg.norm(pose[:3, 3] - target) < 1e-3
        assert pose[:3, 2] @ np.array([0.0, 0.0, -1.0]) > np.cos(0.01)
        if yaw_given:
            assert pose[:3, 0] @ np.array([np.cos(yaw), np.sin(yaw), 0.0]) > np.cos(0.01)


def test_ik_from_nearby_seed_stays_near_the_seed():
    seed = np.array(Q_HOME)
    target = kinematics.grasp_pose(seed)[:3, 3] + np.array([0.02, -0.01, -0.03])
    result = kinematics.solve_grasp_ik(target, yaw=0.0, q_seed=seed)
    assert result.success
    assert np.abs(result.q - seed).max() < 0.3


@pytest.mark.parametrize("target", [(1.5, 0.0, 0.1), (0.0, 0.0, -0.5), (0.05, 0.0, 0.2)])
def test_ik_reports_unreachable_targets(target):
    result = kinematics.solve_grasp_ik(target, max_restarts=3)
    assert not result.success
    assert "unreachable" in result.message
    assert within_limits(result.q)


@pytest.mark.parametrize("target,yaw", [((np.nan, 0.0, 0.1), None), ((0.5, 0.0, 0.1), np.inf)])
def test_ik_rejects_non_finite_input(target, yaw):
    result = kinematics.solve_grasp_ik(target, yaw=yaw)
    assert not result.success
    assert "finite" in result.message


def test_ik_is_deterministic():
    first = kinematics.solve_grasp_ik((0.55, 0.2, 0.05), rng=np.random.default_rng(5))
    second = kinematics.solve_grasp_ik((0.55, 0.2, 0.05), rng=np.random.default_rng(5))
    np.testing.assert_array_equal(first.q, second.q)


def test_cartesian_directions_move_the_grasp_point_along_each_direction():
    # The retreat's lift candidates: a small step along each joint direction moves the
    # grasp point (nearly) along the asked Cartesian direction.
    rng = np.random.default_rng(3)
    wanted = np.array([[0, 0, 1], [1, 0, 1], [0, -1, 1]], float)
    for _ in range(20):
        # Where the retreat needs it: the gripper down over the table (random configurations
        # include near-singular ones, where the damping bends the direction by up to ~25 deg).
        target = (rng.uniform(0.3, 0.7), rng.uniform(-0.35, 0.35), rng.uniform(0.02, 0.2))
        q = kinematics.solve_grasp_ik(target, yaw=rng.uniform(-1, 1)).q
        directions = kinematics.cartesian_directions(q, wanted)
        assert directions.shape == (3, 7)
        before = kinematics.grasp_pose(q)[:3, 3]
        for dq, axis in zip(directions, wanted):
            step = 1e-4 * dq / np.max(np.abs(dq))
            moved = kinematics.grasp_pose(q + step)[:3, 3] - before
            cosine = moved @ axis / (np.linalg.norm(moved) * np.linalg.norm(axis))
            assert cosine > 0.99


def test_ik_iteration_pieces_equal_their_numpy_forms():
    """The pose error (plain floats) and the Jacobian (compiled) IK runs every iteration give
    the bits of their numpy forms, on 10 000 random configurations and targets, yaw given
    and free: seeded IK answers stay identical."""
    rng = np.random.default_rng(3)
    for _ in range(10_000):
        frames = kinematics.forward_kinematics(rng.uniform(Q_MIN, Q_MAX))
        position = rng.normal(size=3) * 0.3 + [0.5, 0.0, 0.2]
        rotation = kinematics.down_rotation(float(rng.uniform(-3.0, 3.0)))
        for yaw_free in (False, True):
            error, position_error, angle = kinematics._pose_error(frames, position, rotation,
                                                                  yaw_free)
            want = kinematics._pose_error_numpy(frames, position, rotation, yaw_free)
            assert error.tobytes() == want[0].tobytes()
            assert (position_error, angle) == want[1:]
        point = frames[kinematics.GRASP_FRAME, :3, 3]
        assert (kinematics._jacobian(frames, point).tobytes()
                == kinematics._jacobian_numpy(frames, point).tobytes())
