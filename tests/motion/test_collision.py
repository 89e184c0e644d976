"""Collision model: capsules enclose the meshes, never miss a pybullet mesh contact, and the
fast (numpy / float) checkers agree with the exact FCL checker."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pybullet
import pybullet_data
import pytest
from hrc_domain.panda import Q_HOME, Q_MAX, Q_MIN
from hrc_domain.scene import default_cell
from hrc_domain.types import Capsule, CapsuleKind, HumanArmsState, Side
from hrc_motion.core import capsules, kinematics, scalar
from hrc_motion.core.collision import (
    ROBOT_RADII,
    SELF_PAIRS,
    CollisionModel,
    held_block_radius,
    robot_segments,
)

SCENE = default_cell()


def human_arm_near_robot(q, rng, gap_low=-0.02, gap_high=0.06) -> tuple[Capsule, Capsule]:
    """A forearm capsule + hand sphere whose hand sits about one radius off a random robot
    capsule surface (gap metres from U(gap_low, gap_high); negative = overlapping)."""
    segments = robot_segments(q)[0]
    link = rng.integers(len(segments))
    point = segments[link, 0] + rng.uniform() * (segments[link, 1] - segments[link, 0])
    direction = rng.normal(size=3)
    direction /= np.linalg.norm(direction)
    hand = point + direction * (
        ROBOT_RADII[link] + SCENE.hand_radius + rng.uniform(gap_low, gap_high)
    )
    forearm = rng.normal(size=3) * np.array([1.0, 1.0, 0.3])
    forearm /= np.linalg.norm(forearm)
    wrist = hand - 0.06 * forearm
    elbow = wrist - SCENE.forearm_length * forearm
    return (
        Capsule(Side.LEFT, CapsuleKind.CYLINDER, elbow, wrist, SCENE.forearm_radius),
        Capsule(Side.LEFT, CapsuleKind.SPHERE, hand, hand, SCENE.hand_radius),
    )


def mesh_vertices(mesh: str) -> np.ndarray:
    """(V, 3) vertices of pybullet_data's franka_panda/meshes/collision/<mesh>.obj, metres."""
    path = Path(pybullet_data.getDataPath()) / "franka_panda" / "meshes" / "collision"
    lines = (path / f"{mesh}.obj").read_text().splitlines()
    return np.array([[float(x) for x in line.split()[1:4]] for line in lines if line[:2] == "v "])


@pytest.mark.parametrize("capsule", capsules.PANDA_CAPSULES, ids=lambda c: str(c.frame))
def test_capsule_encloses_every_mesh_vertex_with_padding(capsule):
    vertices = mesh_vertices(capsule.mesh)
    if kinematics.FRAME_NAMES[capsule.frame] == "panda_rightfinger":
        vertices = vertices * np.array([-1.0, -1.0, 1.0])  # URDF turns this mesh by pi about z
    start, end = np.array(capsule.start), np.array(capsule.end)
    distances = capsules.segment_distance(vertices, vertices, start, end)
    assert distances.max() <= capsule.radius - 0.5 * capsules.MESH_PADDING


def test_fit_capsule_encloses_its_points():
    points = np.random.default_rng(0).normal(size=(200, 3)) * np.array([0.1, 0.03, 0.02])
    start, end, radius = capsules.fit_capsule(points, directions=60)
    assert capsules.segment_distance(points, points, start, end).max() <= radius + 1e-9
    assert abs((end - start) @ np.array([1.0, 0, 0])) > 0.1  # along the long axis


def test_segment_distances_match_dense_sampling():
    rng = np.random.default_rng(1)
    p0, p1, q0, q1 = (rng.normal(size=(150, 3)) * 0.3 for _ in range(4))
    q1[:50] = q0[:50]  # points (spheres)
    p1[50:100] = p0[50:100]
    p1[100:150] = p0[100:150] + 2.0 * (q1[100:150] - q0[100:150])  # parallel
    exact = capsules.segment_distance(p0, p1, q0, q1)
    t = np.linspace(0.0, 1.0, 201)
    on_p = p0[:, None] + t[None, :, None] * (p1 - p0)[:, None]
    on_q = q0[:, None] + t[None, :, None] * (q1 - q0)[:, None]
    sampled = np.linalg.norm(on_p[:, :, None] - on_q[:, None], axis=-1).min(axis=(1, 2))
    assert np.all(exact <= sampled + 1e-12)
    assert np.all(sampled - exact < 3e-3)
    for i in range(150):
        assert scalar.segment_distance(p0[i], p1[i], q0[i], q1[i]) == pytest.approx(exact[i])
    low, high = np.array([-0.1, -0.2, 0.0]), np.array([0.2, 0.1, 0.12])
    box = capsules.segment_box_distance(p0, p1, low, high)
    outside = np.maximum(np.maximum(low - on_p, on_p - high), 0.0)
    sampled_box = np.linalg.norm(outside, axis=-1).min(axis=1)
    assert np.all(box <= sampled_box + 1e-12)
    assert np.all(sampled_box - box < 3e-3)
    assert np.any(box == 0.0)


def test_scalar_frames_equal_numpy_fk():
    for q in np.random.default_rng(2).uniform(Q_MIN, Q_MAX, (50, 7)):
        expected = kinematics.forward_kinematics(q, finger=0.03)
        for index, frame in enumerate(scalar.link_frames(q, 0.03)):
            if frame is not None:
                np.testing.assert_allclose(np.array(frame).T, expected[index, :3], atol=1e-12)


@pytest.mark.parametrize(
    "count", [2000, pytest.param(10_000, marks=pytest.mark.slow)], ids=["2000", "10000"]
)
def test_capsules_never_miss_a_pybullet_mesh_contact(count):
    client = pybullet.connect(pybullet.DIRECT)
    try:
        robot = pybullet.loadURDF(
            pybullet_data.getDataPath() + "/franka_panda/panda.urdf",
            useFixedBase=True,
            physicsClientId=client,
        )
        forearm_shape = pybullet.createCollisionShape(
            pybullet.GEOM_CAPSULE,
            radius=SCENE.forearm_radius,
            height=SCENE.forearm_length,
            physicsClientId=client,
        )
        hand_shape = pybullet.createCollisionShape(
            pybullet.GEOM_SPHERE, radius=SCENE.hand_radius, physicsClientId=client
        )
        forearm_body = pybullet.createMultiBody(0, forearm_shape, physicsClientId=client)
        hand_body = pybullet.createMultiBody(0, hand_shape, physicsClientId=client)
        model = CollisionModel(inflation=0.0)
        rng = np.random.default_rng(3)
        mesh_contacts = flagged = missed = 0
        for q in rng.uniform(Q_MIN, Q_MAX, (count, 7)):
            pybullet.resetJointStatesMultiDof(
                robot,
                [0, 1, 2, 3, 4, 5, 6, 9, 10],
                [[x] for x in q] + [[0.04], [0.04]],
                physicsClientId=client,
            )
            forearm, hand = human_arm_near_robot(q, rng)
            axis = (forearm.end - forearm.start) / np.linalg.norm(forearm.end - forearm.start)
            # quaternion taking +z (pybullet's capsule axis) to the forearm axis
            rotation = np.array([-axis[1], axis[0], 0.0, 1.0 + axis[2]])
            pybullet.resetBasePositionAndOrientation(
                forearm_body,
                0.5 * (forearm.start + forearm.end),
                rotation / np.linalg.norm(rotation),
                physicsClientId=client,
            )
            pybullet.resetBasePositionAndOrientation(
                hand_body, hand.start, (0, 0, 0, 1), physicsClientId=client
            )
            touching = any(
                point[8] < 0.0
                for body in (forearm_body, hand_body)
                for point in pybullet.getClosestPoints(robot, body, 0.0, physicsClientId=client)
            )
            model.set_human_arms((forearm, hand))
            ours = model.min_distance(q) < 0.0
            mesh_contacts += touching
            flagged += ours
            missed += touching and not ours
    finally:
        pybullet.disconnect(client)
    assert mesh_contacts > count // 5  # the sampler really puts the arms at the robot
    assert missed == 0
    assert flagged < count  # and the capsules are not simply "always in collision"


def random_scene_samples(count: int, seed: int):
    """(q, arms) pairs: configurations scattered around home with arms placed near them."""
    rng = np.random.default_rng(seed)
    for q in np.clip(Q_HOME + rng.normal(0.0, 0.9, (count, 7)), Q_MIN, Q_MAX):
        yield q, human_arm_near_robot(q, rng, -0.03, 0.3)


@pytest.mark.parametrize(
    "count", [2000, pytest.param(10_000, marks=pytest.mark.slow)], ids=["2000", "10000"]
)
def test_fast_checkers_agree_with_fcl(count):
    model = CollisionModel(inflation=0.02, static_margin=0.01)
    exact, single, batched = [], [], []
    qs = []
    for index, (q, arms) in enumerate(random_scene_samples(count, seed=4)):
        model.set_human_arms(arms)
        # every other sample carries a block (a sphere at the grasp target)
        model.set_held_object(held_block_radius(SCENE.block_size) if index % 2 else None)
        qs.append(q)
        exact.append(model.in_collision_exact(q))
        single.append(model.in_collision(q))
        batched.append(model.path_in_collision(q)[0])
    exact, single, batched = np.array(exact), np.array(single), np.array(batched)
    assert 0.2 < exact.mean() < 0.8  # both outcomes are well represented
    assert np.array_equal(single, exact)
    assert np.array_equal(batched, exact)


def test_batched_path_agrees_with_single_checks_and_fcl_for_one_scene():
    model = CollisionModel(inflation=0.03)
    model.set_human_arms(arms_across_the_table())
    qs = np.random.default_rng(5).uniform(Q_MIN, Q_MAX, (2000, 7))
    batched = model.path_in_collision(qs)
    assert batched.shape == (2000,)
    assert np.array_equal(batched, [model.in_collision(q) for q in qs])
    assert np.array_equal(batched[:300], [model.in_collision_exact(q) for q in qs[:300]])


def test_min_distance_matches_fcl_when_apart():
    model = CollisionModel(inflation=0.0)
    checked = 0
    for index, (q, arms) in enumerate(random_scene_samples(300, seed=6)):
        model.set_human_arms(arms)
        model.set_held_object(0.05 if index % 2 else None)
        fast = model.min_distance(q)
        if fast > 1e-3:
            assert model.min_distance_exact(q) == pytest.approx(fast, abs=1e-5)
            checked += 1
    assert checked > 50


def test_batched_min_distances_equal_single_ones():
    model = CollisionModel(inflation=0.02)
    samples = list(random_scene_samples(200, seed=8))
    for index, (q, arms) in enumerate(samples[:40]):
        model.set_human_arms(arms)
        model.set_held_object(0.05 if index % 2 else None)
        qs = np.array([q] + [other for other, _ in samples[index + 1:index + 20]])
        batched = model.min_distances(qs)
        assert batched.shape == (len(qs),)
        np.testing.assert_allclose(batched, [model.min_distance(other) for other in qs])
    model.set_human_arms(())
    assert np.all(np.isinf(model.min_distances(np.array([Q_HOME, Q_HOME]))))


def test_exact_checker_follows_every_arms_update_although_built_lazily():
    # The FCL scene is only rebuilt on an exact query: interleave updates and queries, skip
    # queries for some updates, and demand the exact answer of the latest arms every time.
    model = CollisionModel(inflation=0.02)
    samples = list(random_scene_samples(400, seed=9))
    checked = 0
    for index, (q, arms) in enumerate(samples):
        model.set_human_arms(arms)
        if index % 3 == 0:
            continue  # an update no exact query sees
        assert model.in_collision_exact(q) == model.in_collision(q)
        fast = model.min_distance(q)
        if fast > 1e-3:
            assert model.min_distance_exact(q) == pytest.approx(fast, abs=1e-5)
        checked += 1
    model.set_human_arms(())
    assert model.min_distance_exact(Q_HOME) == float("inf")
    assert not model.in_collision_exact(Q_HOME)
    assert checked > 200


def test_swapping_back_to_an_earlier_arms_state_answers_as_for_a_fresh_one():
    # set_human_arms restores a recently seen HumanArmsState from a cache: every answer after a
    # swap back must equal a fresh model's, and an equal-looking new state is derived anew.
    samples = [HumanArmsState(float(i), arms)
               for i, (_, arms) in enumerate(random_scene_samples(12, seed=11))]
    qs = np.array([q for q, _ in random_scene_samples(30, seed=12)])
    model = CollisionModel(inflation=0.02)
    for index in [0, 1, 0, 2, 1, 3, 4, 5, 0, 5, 1, 6, 7, 2, 8, 0]:
        model.set_human_arms(samples[index])
        fresh = CollisionModel(inflation=0.02)
        fresh.set_human_arms(HumanArmsState(samples[index].stamp, samples[index].capsules))
        np.testing.assert_array_equal(model.min_distances(qs), fresh.min_distances(qs))
        np.testing.assert_array_equal(model.path_in_collision(qs), fresh.path_in_collision(qs))
        assert [model.in_collision(q) for q in qs] == [fresh.in_collision(q) for q in qs]
        assert model.human_capsules == samples[index].capsules


def arms_across_the_table() -> tuple[Capsule, ...]:
    """Both forearms lying along x at y = ±0.1 over the workspace, hands towards the robot."""
    arms = []
    for side, y in ((Side.LEFT, -0.1), (Side.RIGHT, 0.1)):
        hand = np.array([0.45, y, SCENE.arm_height])
        wrist, elbow = hand + [0.06, 0, 0], hand + [0.34, 0, 0]
        arms.append(Capsule(side, CapsuleKind.CYLINDER, elbow, wrist, SCENE.forearm_radius))
        arms.append(Capsule(side, CapsuleKind.SPHERE, hand, hand, SCENE.hand_radius))
    return tuple(arms)


def grasp_configuration(position, yaw=0.0) -> np.ndarray:
    result = kinematics.solve_grasp_ik(position, yaw=yaw)
    assert result.success, result.message
    return result.q


def test_inflation_decides_at_the_clearance():
    model = CollisionModel(inflation=0.0)
    q = grasp_configuration((0.5, 0.0, 0.25))
    model.set_human_arms(arms_across_the_table())
    clearance = model.min_distance(q)
    assert 0.01 < clearance < 0.2
    for inflation, expected in ((clearance - 0.005, False), (clearance + 0.005, True)):
        inflated = CollisionModel(inflation=inflation)
        inflated.set_human_arms(arms_across_the_table())
        assert inflated.in_collision(q) is expected
        assert inflated.in_collision_exact(q) is expected


def test_grasping_a_block_on_the_table_is_free_but_going_through_it_is_not():
    model = CollisionModel()
    at_block = grasp_configuration((0.5, 0.1, SCENE.block_size / 2))
    assert not model.in_collision(at_block)
    assert not model.in_collision_exact(at_block)
    through = grasp_configuration((0.5, 0.1, -0.01))
    assert model.in_collision(through)
    assert model.in_collision_exact(through)


def test_bin_blocks_descending_into_it_but_not_dropping_from_above():
    model = CollisionModel()
    bin_x, bin_y = SCENE.bin_center
    above = grasp_configuration((bin_x + 0.05, bin_y, SCENE.bin_size[2] + 0.15), yaw=np.pi / 2)
    inside = grasp_configuration((bin_x + 0.05, bin_y, 0.06), yaw=np.pi / 2)
    assert not model.in_collision(above) and not model.in_collision_exact(above)
    assert model.in_collision(inside) and model.in_collision_exact(inside)


def test_edge_through_an_arm_is_invalid_although_its_ends_are_free():
    model = CollisionModel()
    model.set_human_arms(arms_across_the_table())
    left = grasp_configuration((0.45, -0.3, 0.1))
    right = grasp_configuration((0.45, 0.3, 0.1))
    assert not model.in_collision(left) and not model.in_collision(right)
    assert not model.edge_valid(left, right, resolution=0.02)
    model.set_human_arms(())
    assert model.edge_valid(left, right, resolution=0.02)


def test_human_state_and_empty_arms():
    model = CollisionModel()
    state = HumanArmsState(stamp=1.0, capsules=arms_across_the_table())
    model.set_human_arms(state)
    assert len(model.human_capsules) == 4
    model.set_human_arms(())
    assert model.min_distance(Q_HOME) == float("inf")
    assert not model.in_collision(Q_HOME)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"inflation": -0.01},
        {"inflation": float("nan")},
        {"static_margin": -1.0},
        {"finger_opening": 0.5},
    ],
)
def test_bad_configuration_is_rejected(kwargs):
    with pytest.raises(ValueError):
        CollisionModel(**kwargs)


def test_non_capsule_arms_are_rejected():
    with pytest.raises(TypeError):
        CollisionModel().set_human_arms([(0.1, 0.2, 0.3)])


def test_a_held_block_is_checked_against_the_arms_but_not_the_table():
    model = CollisionModel()
    model.set_human_arms(arms_across_the_table())
    # Grasp target 11 cm above the left hand's centre: fingers clear of the inflated hand,
    # a held 5 cm cube (sphere r ~5.3 cm) not.
    above_hand = grasp_configuration((0.45, -0.1, SCENE.arm_height + 0.11))
    assert not model.in_collision(above_hand) and not model.in_collision_exact(above_hand)
    model.set_held_object(held_block_radius(SCENE.block_size))
    assert model.in_collision(above_hand)
    assert model.in_collision_exact(above_hand)
    assert model.path_in_collision(np.stack([above_hand, Q_HOME])).tolist() == [True, False]
    assert model.min_distance(above_hand) < model.inflation
    model.set_human_arms(())
    at_block = grasp_configuration((0.5, 0.1, SCENE.block_size / 2))
    assert not model.in_collision(at_block) and not model.in_collision_exact(at_block)
    model.set_held_object(None)
    model.set_human_arms(arms_across_the_table())
    assert not model.in_collision(above_hand)


def test_finger_capsules_follow_the_finger_opening():
    model = CollisionModel(inflation=0.0)
    q = grasp_configuration((0.5, 0.0, 0.2))
    grasp = kinematics.grasp_pose(q)
    # a 5 mm ball just beside the grasp point, 2 cm along the fingers' closing axis: the open
    # fingers (4 cm out) are clear of it, the closed ones are not
    point = grasp[:3, 3] + 0.02 * grasp[:3, 1] - 0.01 * grasp[:3, 2]
    ball = Capsule(Side.RIGHT, CapsuleKind.SPHERE, point, point, 0.005)
    model.set_human_arms([ball])
    model.set_finger_opening(0.04)
    open_hit = model.in_collision(q), model.in_collision_exact(q)
    model.set_finger_opening(0.0)
    closed_hit = model.in_collision(q), model.in_collision_exact(q), model.path_in_collision(q)[0]
    assert open_hit == (False, False)
    assert closed_hit == (True, True, True)
    with pytest.raises(ValueError):
        model.set_finger_opening(0.05)


@pytest.mark.parametrize("radius", [0.0, -0.1, float("inf")])
def test_bad_held_object_is_rejected(radius):
    with pytest.raises(ValueError):
        CollisionModel().set_held_object(radius)


def test_self_collision_pairs_match_brute_force_and_fcl():
    import fcl

    model = CollisionModel()
    qs = np.random.default_rng(8).uniform(Q_MIN, Q_MAX, (2000, 7))
    fast = model.path_self_collision(qs)
    segments = robot_segments(qs)
    first, second = segments[:, SELF_PAIRS[:, 0]], segments[:, SELF_PAIRS[:, 1]]
    axis = capsules.segment_distance(
        first[..., 0, :], first[..., 1, :], second[..., 0, :], second[..., 1, :]
    )
    radii = ROBOT_RADII[SELF_PAIRS[:, 0]] + ROBOT_RADII[SELF_PAIRS[:, 1]]
    np.testing.assert_array_equal(fast, np.any(axis < radii, axis=1))
    assert 0.01 < fast.mean() < 0.3  # folded arms exist, most random poses are fine
    assert not model.path_self_collision(Q_HOME)[0]
    assert model.path_in_collision(qs, self_collision=True)[fast].all()
    request = fcl.CollisionRequest()
    for q_segments, expected in zip(segments[:200], fast[:200]):
        objects = [
            fcl.CollisionObject(
                fcl.Capsule(ROBOT_RADII[k], float(np.linalg.norm(end - start))),
                fcl.Transform(_rotation_taking_z_to(end - start), 0.5 * (start + end)),
            )
            for k, (start, end) in enumerate(q_segments)
        ]
        touching = any(
            fcl.collide(objects[i], objects[j], request, fcl.CollisionResult())
            for i, j in SELF_PAIRS
        )
        assert touching == expected


def _rotation_taking_z_to(axis: np.ndarray) -> np.ndarray:
    axis = axis / np.linalg.norm(axis)
    v, c = np.cross([0.0, 0.0, 1.0], axis), axis[2]
    if c < -1 + 1e-12:
        return np.diag([1.0, -1.0, -1.0])
    skew = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + skew + skew @ skew / (1.0 + c)
