"""Skeleton -> arm capsules with fixtures of known geometry."""

import numpy as np
import pytest
from hrc_domain.skeleton import ARM_KEYPOINTS, BODY_18_NAMES, LAYOUT_BODY_18
from hrc_domain.types import CapsuleKind, Side
from hrc_perception.core.arms import (
    ArmModelConfig,
    ArmTracker,
    SkeletonObservation,
    arm_capsules,
    skeleton_to_arms,
)
from hrc_perception.core.frames import parse_transform

N = len(BODY_18_NAMES)

# Forearms lying flat at 10 cm above the table, pointing from the human (+x) towards the robot.
ELBOW = {Side.LEFT: np.array([0.95, 0.20, 0.10]), Side.RIGHT: np.array([0.95, -0.20, 0.10])}
WRIST = {Side.LEFT: np.array([0.67, 0.20, 0.10]), Side.RIGHT: np.array([0.75, -0.00, 0.10])}


def body(elbows=ELBOW, wrists=WRIST, confidence=0.9, stamp=10.0) -> SkeletonObservation:
    keypoints = np.zeros((N, 3))
    keypoints[:, 0] = 1.3  # other joints somewhere behind the table edge
    for side in Side:
        shoulder, elbow, wrist = ARM_KEYPOINTS[side]
        keypoints[shoulder] = elbows[side] + [0.25, 0.0, 0.15]
        keypoints[elbow] = elbows[side]
        keypoints[wrist] = wrists[side]
    return SkeletonObservation(stamp, LAYOUT_BODY_18, keypoints, np.full(N, confidence))


def by_side_kind(capsules):
    return {(c.side, c.kind): c for c in capsules}


def test_known_geometry_in_robot_frame():
    config = ArmModelConfig(forearm_radius=0.045, hand_radius=0.06, hand_offset=0.08)
    arms = skeleton_to_arms(body(), config, np.eye(4))
    assert not arms.rejected
    cylinder, sphere = arms.arms[Side.LEFT]
    assert cylinder.kind == CapsuleKind.CYLINDER and sphere.kind == CapsuleKind.SPHERE
    assert np.allclose(cylinder.start, ELBOW[Side.LEFT]) and np.allclose(cylinder.end,
                                                                         WRIST[Side.LEFT])
    # 8 cm beyond the wrist along elbow->wrist (-x here).
    assert np.allclose(sphere.start, [0.59, 0.20, 0.10]) and np.allclose(sphere.end, sphere.start)
    assert cylinder.radius == pytest.approx(0.045) and sphere.radius == pytest.approx(0.06)
    # Right forearm is diagonal: unit direction (-0.2, 0.2)/|.|.
    _, right_sphere = arms.arms[Side.RIGHT]
    direction = np.array([-0.2, 0.2, 0.0]) / np.hypot(0.2, 0.2)
    assert np.allclose(right_sphere.start, WRIST[Side.RIGHT] + 0.08 * direction)


def test_inflation_adds_to_both_radii():
    config = ArmModelConfig(forearm_radius=0.04, hand_radius=0.05, inflation=0.01)
    cylinder, sphere = arm_capsules(Side.LEFT, ELBOW[Side.LEFT], WRIST[Side.LEFT], config)
    assert cylinder.radius == pytest.approx(0.05) and sphere.radius == pytest.approx(0.06)


def test_extrinsic_moves_camera_frame_keypoints_into_robot_frame():
    # A camera 1.5 m in front of the robot (x), 0.8 m up, looking back at it: rotation 180 deg
    # about z. Keypoints expressed in that frame must land at the robot-frame fixture.
    pose = [1.5, 0.0, 0.8, 0.0, 0.0, 1.0, 0.0]
    robot_from_camera = parse_transform(pose)
    camera_from_robot = np.linalg.inv(robot_from_camera)
    reference = body()
    in_camera = reference.keypoints @ camera_from_robot[:3, :3].T + camera_from_robot[:3, 3]
    observation = SkeletonObservation(10.0, LAYOUT_BODY_18, in_camera, reference.confidences)
    arms = skeleton_to_arms(observation, ArmModelConfig(), robot_from_camera)
    expected = skeleton_to_arms(reference, ArmModelConfig(), np.eye(4))
    for side in Side:
        for got, want in zip(arms.arms[side], expected.arms[side]):
            assert np.allclose(got.start, want.start) and np.allclose(got.end, want.end)


@pytest.mark.parametrize("corrupt, reason", [
    (lambda kp, cf, i: kp.__setitem__(i, np.nan), "non-finite"),
    (lambda kp, cf, i: kp.__setitem__(i, np.inf), "non-finite"),
    (lambda kp, cf, i: cf.__setitem__(i, 0.2), "confidence"),
    (lambda kp, cf, i: cf.__setitem__(i, np.nan), "confidence"),
])
def test_bad_keypoint_rejects_only_that_arm(corrupt, reason):
    observation = body()
    _, _, wrist = ARM_KEYPOINTS[Side.RIGHT]
    corrupt(observation.keypoints, observation.confidences, wrist)
    arms = skeleton_to_arms(observation, ArmModelConfig(), np.eye(4))
    assert set(arms.arms) == {Side.LEFT}
    assert reason in arms.rejected[Side.RIGHT]


def test_implausible_forearm_length_is_rejected():
    wrists = dict(WRIST)
    wrists[Side.LEFT] = ELBOW[Side.LEFT] + [0.0, 0.0, 0.001]  # elbow and wrist coincide
    arms = skeleton_to_arms(body(wrists=wrists), ArmModelConfig(), np.eye(4))
    assert "forearm length" in arms.rejected[Side.LEFT]


@pytest.mark.parametrize("observation, fragment", [
    (SkeletonObservation(1.0, "ZED_BODY_34", np.zeros((34, 3)), np.ones(34)), "unknown"),
    (SkeletonObservation(1.0, LAYOUT_BODY_18, np.zeros((17, 3)), np.ones(17)), "18 keypoints"),
    (SkeletonObservation(1.0, LAYOUT_BODY_18, np.zeros((18, 3)), np.ones(5)), "confidences"),
    (SkeletonObservation(1.0, LAYOUT_BODY_18, np.zeros((18, 3)), np.full(18, 90.0)), "100"),
])
def test_unusable_observations_raise(observation, fragment):
    with pytest.raises(ValueError, match=fragment):
        skeleton_to_arms(observation, ArmModelConfig(), np.eye(4))


@pytest.mark.parametrize("kwargs", [
    {"forearm_radius": 0.0}, {"hand_radius": float("nan")}, {"inflation": -0.01},
    {"min_confidence": 1.5}, {"forearm_length_range": (0.3, 0.1)}, {"stale_after": 0.0},
])
def test_config_validation(kwargs):
    with pytest.raises(ValueError):
        ArmModelConfig(**kwargs)


def test_tracker_publishes_both_arms_with_the_observation_stamp():
    tracker = ArmTracker(ArmModelConfig(stale_after=0.5), np.eye(4))
    update = tracker.update(body(stamp=3.0), now=3.05)
    assert update.state is not None and update.state.stamp == 3.0
    assert len(update.state.capsules) == 4
    assert set(by_side_kind(update.state.capsules)) == {
        (s, k) for s in Side for k in CapsuleKind}


def test_tracker_holds_over_a_briefly_missing_arm_then_goes_stale():
    tracker = ArmTracker(ArmModelConfig(stale_after=0.5), np.eye(4))
    tracker.update(body(stamp=1.0))
    missing = body(stamp=1.3)
    missing.confidences[ARM_KEYPOINTS[Side.LEFT][1]] = 0.0
    update = tracker.update(missing)
    assert update.reused == (Side.LEFT,) and Side.LEFT in update.rejected
    # The state is as old as its oldest part: the left arm seen at 1.0.
    assert update.state is not None and update.state.stamp == 1.0
    later = body(stamp=1.6)
    later.confidences[ARM_KEYPOINTS[Side.LEFT][2]] = 0.0
    assert tracker.update(later).state is None
    assert tracker.is_stale(1.6)
    # A good observation restores it.
    assert tracker.update(body(stamp=1.7)).state.stamp == 1.7


def test_tracker_rejects_old_and_malformed_observations():
    tracker = ArmTracker(ArmModelConfig(stale_after=0.5), np.eye(4))
    update = tracker.update(body(stamp=1.0), now=2.0)
    assert update.state is None and "old" in update.error
    bad = SkeletonObservation(2.0, "COCO", np.zeros((18, 3)), np.ones(18))
    assert "unknown skeleton layout" in tracker.update(bad).error
    assert tracker.current(2.0) is None


def test_tracker_resets_when_the_clock_jumps_back():
    tracker = ArmTracker(ArmModelConfig(stale_after=0.5), np.eye(4))
    tracker.update(body(stamp=100.0))
    one_arm = body(stamp=0.1)
    one_arm.confidences[ARM_KEYPOINTS[Side.LEFT][1]] = 0.0
    # Old capsules from t=100 must not be mixed into the new episode's estimate.
    assert tracker.update(one_arm).state is None
