"""Camera images carry detectable markers at the right pixels; pure-geometry helpers."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest
from hrc_domain.scene import default_cell
from hrc_domain.skeleton import ARM_KEYPOINTS, DEFAULT_HAND_OFFSET, hand_centre
from hrc_domain.types import Capsule, CapsuleKind, HumanArmsState
from hrc_sim.core import arms as arms_module
from hrc_sim.core.arms import SIDES, arm_poses, arms_state_from_points, body18_keypoints
from hrc_sim.core.markers import marker_side, marker_texture
from hrc_sim.core.trajectory import TrajectoryFollower


def test_rendered_markers_are_detected_with_their_ids_where_projected(world):
    # Hands parked off the workspace so nothing occludes the blocks.
    world.reset(8, num_blocks=12, human_model="static", static_positions=[0.95, -0.3, 0.95, 0.3])
    rgb, K, T_world_camera = world.render_camera()
    assert rgb.shape == (world.camera.height, world.camera.width, 3) and rgb.dtype == np.uint8
    detector = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50),
                                       cv2.aruco.DetectorParameters())
    corners, ids, _ = detector.detectMarkers(np.ascontiguousarray(rgb[:, :, ::-1]))
    assert ids is not None
    detected = {int(i): c[0] for i, c in zip(ids.ravel(), corners, strict=True)}
    assert set(detected) == set(range(12))
    camera_from_world = np.linalg.inv(T_world_camera)
    half = marker_side(world.scene.block_size) / 2
    for block in world.all_blocks():
        # Marker corners in the block frame: top-left, top-right, bottom-right, bottom-left
        # (marker x = block +x, marker y = block +y).
        local = np.array([[-half, half], [half, half], [half, -half], [-half, -half]])
        c, s = np.cos(block.yaw), np.sin(block.yaw)
        rotated = local @ np.array([[c, s], [-s, c]])
        top = block.position[2] + world.scene.block_size / 2
        points = np.column_stack([block.position[:2] + rotated, np.full(4, top), np.ones(4)])
        in_camera = (camera_from_world @ points.T)[:3]
        pixels = (K @ in_camera)[:2] / in_camera[2]
        assert np.abs(pixels.T - detected[block.id]).max() < 2.0, block.id


def test_marker_texture_decodes_to_its_id():
    detector = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50),
                                       cv2.aruco.DetectorParameters())
    for marker_id in (0, 17, 49):
        texture = marker_texture(marker_id)
        face = texture[:, : texture.shape[0]]
        _, ids, _ = detector.detectMarkers(np.ascontiguousarray(face))
        assert ids is not None and ids.ravel().tolist() == [marker_id]
    with pytest.raises(ValueError):
        marker_texture(50)


def test_skeleton_keypoints_invert_to_the_hand_sphere():
    scene = default_cell()
    hands = np.array([[0.45, -0.2], [0.6, 0.25]])
    poses = arm_poses(hands, scene)
    keypoints, confidences = body18_keypoints(poses)
    for side, hand in zip(SIDES, hands, strict=True):
        shoulder, elbow, wrist = (keypoints[i] for i in ARM_KEYPOINTS[side])
        assert np.all(confidences[list(ARM_KEYPOINTS[side])] == 1.0)
        centre = hand_centre(elbow, wrist, DEFAULT_HAND_OFFSET)
        assert np.allclose(centre, [*hand, scene.arm_height])
        assert shoulder[0] > scene.human_side_x  # the human stands beyond the table edge
    assert np.allclose(keypoints[confidences == 0], 0.0)
    # The human faces -x, so the left shoulder is at -y.
    assert keypoints[ARM_KEYPOINTS[SIDES[0]][0]][1] < 0 < keypoints[ARM_KEYPOINTS[SIDES[1]][0]][1]


def test_trajectory_follower_interpolates_like_jtc():
    start = np.zeros(2)
    linear = TrajectoryFollower(10.0, start, [1.0, 3.0], [[1.0, 2.0], [3.0, 2.0]])
    assert np.allclose(linear.sample(10.5)[0], [0.5, 1.0])  # implicit segment from the start
    assert np.allclose(linear.sample(12.0)[0], [2.0, 2.0])
    assert np.allclose(linear.sample(99.0)[0], [3.0, 2.0])
    assert linear.end_time == pytest.approx(13.0)
    cubic = TrajectoryFollower(0.0, start, [1.0, 2.0], [[1.0, 1.0], [2.0, 0.0]],
                               velocities=[[1.0, 0.0], [0.0, 0.0]])
    q, qd = cubic.sample(1.0)
    assert np.allclose(q, [1.0, 1.0]) and np.allclose(qd, [1.0, 0.0])
    assert np.allclose(cubic.sample(2.0)[0], [2.0, 0.0])


def test_every_episode_renders_its_markers_in_either_fidelity(world):
    """The marker textures go on when a frame is rendered: a World that kept its textures
    from the last episode (kinematic) and one rebuilt at each reset (dynamic) render the
    same markers, for a second episode with other blocks too."""
    from hrc_sim.core.world import World

    detector = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50),
                                       cv2.aruco.DetectorParameters())
    parked = dict(human_model="static", static_positions=[0.95, -0.3, 0.95, 0.3])
    with World(physics="kinematic") as kinematic:
        for seed, blocks in ((8, 12), (9, 10)):
            kinematic.reset(seed, num_blocks=blocks, **parked)
            world.reset(seed, num_blocks=blocks, **parked)
            rgb = kinematic.render_camera()[0]
            assert np.array_equal(rgb, world.render_camera()[0])
            _, ids, _ = detector.detectMarkers(np.ascontiguousarray(rgb[:, :, ::-1]))
            assert sorted(ids.ravel().tolist()) == list(range(blocks))


def test_camera_worker_renders_what_the_world_renders(world):
    from hrc_sim.core.render_worker import CameraWorker

    world.reset(6, human_model="gaussian")
    for _ in range(20):
        world.step_control_period()
    worker = CameraWorker({})
    try:
        worker.reset({"seed": 6, "human_model": "gaussian"})
        assert worker.request(world.visual_state(), tag=42)
        assert not worker.request(world.visual_state(), tag=43)  # one frame at a time
        tag, rgb = worker.wait(timeout=60)
    finally:
        worker.close()
    assert tag == 42
    assert np.array_equal(rgb, world.render_camera()[0])


def test_the_per_tick_arm_points_are_the_poses_keypoints_bit_for_bit():
    """arm_points (floats, the World's per tick path) holds exactly the keypoints of
    arm_poses, on random hands and on a hand right under its shoulder."""
    scene = default_cell()
    rng = np.random.default_rng(7)
    low, high = np.asarray(scene.workspace_low), np.asarray(scene.workspace_high)
    under = arms_module.shoulder_position(scene, SIDES[0])[:2]
    hands = [rng.uniform(low, high, size=(2, 2)) for _ in range(200)]
    hands.append(np.array([under, [0.6, 0.25]]))
    for hand_xy in hands:
        points = arms_module.arm_points(hand_xy, scene)
        poses = arm_poses(hand_xy, scene)
        for pose, (elbow, wrist, hand) in zip(poses, points, strict=True):
            assert (pose.elbow.tolist(), pose.wrist.tolist(), pose.hand.tolist()) == (
                list(elbow), list(wrist), list(hand))


def test_arms_state_from_points_equals_validated_capsules_and_rejects_non_finite_points():
    """arms_state_from_points builds its Capsules without re-validating each
    (Capsule.from_trusted), after one check of the points: the same values as validated
    Capsules of the poses' keypoints, read-only; its arrays are the ones a state of those
    Capsules builds."""
    scene = default_cell()
    hands = np.array([[0.5, -0.2], [0.6, 0.25]])
    points = arms_module.arm_points(hands, scene)
    state = arms_state_from_points(2.5, points, scene)
    expected = []
    for pose in arm_poses(hands, scene):
        expected.append(Capsule(pose.side, CapsuleKind.CYLINDER, pose.elbow, pose.wrist,
                                scene.forearm_radius))
        expected.append(Capsule(pose.side, CapsuleKind.SPHERE, pose.hand, pose.hand,
                                scene.hand_radius))
    assert state.stamp == 2.5
    for capsule, validated in zip(state.capsules, expected, strict=True):
        assert np.array_equal(validated.start, capsule.start)
        assert np.array_equal(validated.end, capsule.end)
        assert (validated.side, validated.kind, validated.radius) == (
            capsule.side, capsule.kind, capsule.radius)
        assert type(capsule.side) is type(validated.side)
        assert type(capsule.radius) is float
        assert not capsule.start.flags.writeable and not capsule.end.flags.writeable
    reference = HumanArmsState(2.5, tuple(expected))
    for got, want in zip(state.arrays(), reference.arrays(), strict=True):
        assert got.tobytes() == want.tobytes() and got.shape == want.shape
        assert not got.flags.writeable
    assert state.layout() == reference.layout()
    elbow, _, hand = points[0]
    with pytest.raises(ValueError, match="finite"):
        arms_state_from_points(0.0, ((elbow, (math.nan, 0.0, 0.1), hand), points[1]), scene)
