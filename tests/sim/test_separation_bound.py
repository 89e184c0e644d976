"""The safety truth's speed-up (core/safety.py) changes no result.

The World skips a physics step's contact query only when a bound proves no contact, and
narrows the separation query's horizon to a bound on the distance; both bounds rest on
`ReachBound` (robot points move at most sum R_i |dq_i|) and `points_shift`. The tests check the
bounds themselves on random motions and compare whole episodes, contacts included, with a
World that queries every physics step over the full horizon, and that the per-pair bounds do
leave pairs unqueried.
"""

from __future__ import annotations

import numpy as np
import pybullet as p
import pytest
from hrc_domain.panda import FINGER_MAX, Q_HOME, Q_MAX, Q_MIN
from hrc_sim.core import safety
from hrc_sim.core.arms import arm_points, arm_poses
from hrc_sim.core.safety import ReachBound, points_shift, rigid_displacement
from hrc_sim.core.world import ARM_JOINTS, FINGER_JOINTS, World

JOINTS = ARM_JOINTS + FINGER_JOINTS


def link_points(world: World) -> np.ndarray:
    """(L * 9, 3) points rigidly attached to every robot link: frame origin + 8 offsets."""
    offsets = np.array([[x, y, z] for x in (-0.1, 0.1) for y in (-0.1, 0.1)
                        for z in (-0.1, 0.1)])
    points = []
    for link in range(world.pb.getNumJoints(world.robot_id)):
        state = world.pb.getLinkState(world.robot_id, link, computeForwardKinematics=1)
        rotation = np.array(world.pb.getMatrixFromQuaternion(state[5])).reshape(3, 3)
        origin = np.array(state[4])
        points.append(origin)
        points.extend(origin + offsets @ rotation.T)
    return np.array(points)


def set_state(world: World, state: np.ndarray) -> None:
    for joint, value in zip(JOINTS, state, strict=True):
        world.pb.resetJointState(world.robot_id, joint, float(value))


def test_reach_bound_covers_every_point_of_random_motions(world):
    world.reset(0, num_blocks=0)
    reach = ReachBound(world.pb, world.robot_id, JOINTS)
    # The offsets above reach 0.17 m from a link frame: widen the bound by that much.
    extra = np.sqrt(3) * 0.1
    rng = np.random.default_rng(3)
    low, high = np.append(Q_MIN, [0, 0]), np.append(Q_MAX, [FINGER_MAX] * 2)
    worst = 0.0
    for _ in range(300):
        a = rng.uniform(low, high)
        b = np.clip(a + rng.normal(0.0, 0.3, 9) * rng.integers(0, 2, 9), low, high)
        set_state(world, a)
        points_a = link_points(world)
        set_state(world, b)
        points_b = link_points(world)
        moved = np.max(np.linalg.norm(points_b - points_a, axis=1))
        # Offset points also rotate: a rotation by dq moves them by at most extra * dq more.
        bound = reach.displacement(a, b) + extra * np.sum(np.abs(b - a)[:7])
        assert moved <= bound + 1e-9
        worst = max(worst, moved / max(bound, 1e-9))
    assert worst > 0.2  # the bound is not vacuous


def test_points_shift_and_rigid_displacement_bound_the_motion(world):
    scene = world.scene
    rng = np.random.default_rng(4)
    for _ in range(200):
        hands_a = rng.uniform(scene.workspace_low, scene.workspace_high, (2, 2))
        hands_b = hands_a + rng.normal(0.0, 0.05, (2, 2))
        poses_a, poses_b = arm_poses(hands_a, scene), arm_poses(hands_b, scene)
        shift = points_shift(arm_points(hands_a, scene), arm_points(hands_b, scene),
                             scene.forearm_length, scene.forearm_radius)
        for a, b in zip(poses_a, poses_b, strict=True):
            # Points on the forearm cylinder's rim at both ends move less than the bound.
            for pa, pb_ in ((a.elbow, b.elbow), (a.wrist, b.wrist), (a.hand, b.hand)):
                rim = np.array([0.0, 0.0, scene.forearm_radius])
                assert np.linalg.norm((pb_ + rim) - (pa + rim)) <= shift + 1e-9
    angle = 0.3
    quat = p.getQuaternionFromEuler((0.0, 0.0, angle))
    moved = rigid_displacement(((0, 0, 0), (0, 0, 0, 1)), ((0.1, 0, 0), quat), radius=0.05)
    assert moved == pytest.approx(0.1 + 0.05 * angle)



def test_a_pair_that_cannot_hold_the_minimum_is_not_queried(world, monkeypatch):
    """`SafetyMonitor.distance`: once every pair's distance is known, a drift of 0 leaves
    only the closest pair to query, and a drift d every pair within d of it (within 2 d of
    it the pairs may hold the minimum; queried nearest first, the closest pair's distance
    rules out the rest); each time the same distance as querying every pair."""
    world.reset(3, num_blocks=4, human_model="gaussian")
    monitor, bodies = world._monitor, world._safety_bodies()
    queried = []
    closest_points = p.getClosestPoints

    def counted(body_a, body_b, distance, **kwargs):
        queried.append((body_a, body_b))
        return closest_points(body_a, body_b, distance, **kwargs)

    pairs = [(body, arm) for body in bodies for arm in monitor.arm_bodies]
    every = {}
    for body, arm in pairs:
        found = [point[8] for point in p.getClosestPoints(
            body, arm, safety.DISTANCE_HORIZON, physicsClientId=world.client_id)]
        every[body, arm] = min(found, default=np.inf)
    nearest = min(every.values())
    monkeypatch.setattr(p, "getClosestPoints", counted)
    assert monitor.distance(bodies, None) == nearest  # unknown: every pair
    assert sorted(queried) == sorted(pairs)
    for drift in (0.0, 0.05):
        queried.clear()
        assert monitor.distance(bodies, drift) == nearest
        within = [pair for pair, d in every.items() if d - drift <= nearest]
        assert sorted(queried) == sorted(within)
    assert len(within) < len(pairs)  # the arms are not all as near: some pair was left out

def waypoints(world: World, ik, seed: int) -> dict:
    """Joint targets of the scenario (IK on the fixture World; the human motion is the
    episode's own, so the hand position at tick 80 is known in advance)."""
    scene = world.scene
    block = world.reset(seed, num_blocks=4, human_model="gaussian")[0]
    above = ik(block.position + [0.0, 0.0, 0.15], Q_HOME)
    at = ik(block.position, above)
    for _ in range(80):
        world.step_control_period()
    hand = world.hand_positions()[0]
    return {"above": above, "at": at,
            "through_arm": ik(np.array([*hand, scene.arm_height]), above),
            "over_bin": ik(np.array([*scene.bin_center, 0.30]), above)}


def safety_ticks(world: World, ticks: int) -> list:
    """Per tick of ``ticks`` World ticks: contacts (set), separation and episode stats."""
    trace = []
    for _ in range(ticks):
        world.step_control_period()
        stats = world.safety
        trace.append((frozenset(world._monitor.tick_contacts), world.min_human_distance(),
                      stats.contact_ticks, stats.contact_events, stats.min_distance))
    return trace


def approach_trace(world: World, seed: int, targets: dict) -> list:
    """`safety_ticks` of an episode's start: the gripper moves onto the first block."""
    world.reset(seed, num_blocks=4, human_model="gaussian")
    world.follow_trajectory([1.5, 2.5], [targets["above"], targets["at"]])
    return safety_ticks(world, 80)


def safety_trace(world: World, seed: int, targets: dict) -> list:
    """Per tick: contacts (set), separation and episode stats, while the gripper picks a
    block, carries it through where a hand is and on over the bin, drops it, goes home."""
    trace = approach_trace(world, seed, targets)
    world.gripper_close()
    world.follow_trajectory([1.0, 2.0, 3.0],
                            [targets["through_arm"], targets["above"], targets["over_bin"]])
    trace += safety_ticks(world, 100)
    world.gripper_open()
    world.follow_trajectory([1.0], [Q_HOME])
    return trace + safety_ticks(world, 40)


def regrasp_trace(world: World, seed: int, targets: dict) -> list:
    """`safety_trace` of a block let go on the table while the robot is away and the arms
    move, then grasped again and carried through where a hand is: a body leaves the robot's
    set and comes back in a new place."""
    trace = approach_trace(world, seed, targets)
    assert world.gripper_close() is not None
    world.follow_trajectory([1.0], [targets["through_arm"]])
    trace += safety_ticks(world, 30)
    world.gripper_open()  # over the table, under a hand: the block drops there
    world.follow_trajectory([1.0], [Q_HOME])
    trace += safety_ticks(world, 60)
    block = world.blocks()[0]
    above = targets["ik"](block.position + [0.0, 0.0, 0.15], Q_HOME)
    world.follow_trajectory([1.5, 2.5], [above, targets["ik"](block.position, above)])
    trace += safety_ticks(world, 80)
    assert world.gripper_close() == block.id
    world.follow_trajectory([1.0, 2.0], [targets["through_arm"], targets["over_bin"]])
    return trace + safety_ticks(world, 70)


@pytest.mark.parametrize("physics", ["dynamic", "kinematic"])
@pytest.mark.parametrize("seed", [1, 7])
def test_bounded_safety_truth_equals_querying_every_step(world, ik, seed, physics,
                                                         monkeypatch):
    targets = waypoints(world, ik, seed)
    reference = World(separation_bound=False, physics=physics)
    bounded = World(physics=physics)
    separation_queries = []
    closest_points = p.getClosestPoints

    def counted(body_a, body_b, distance, **kwargs):
        if distance > 0.0:  # (contact queries look no farther than 0)
            separation_queries[-1] += 1
        return closest_points(body_a, body_b, distance, **kwargs)

    monkeypatch.setattr(p, "getClosestPoints", counted)
    try:
        separation_queries.append(0)
        expected = safety_trace(reference, seed, targets)
        separation_queries.append(0)
        got = safety_trace(bounded, seed, targets)
    finally:
        reference.close()
        bounded.close()
    assert got == expected
    assert any(contacts for contacts, *_ in expected)  # the scenario does touch an arm
    # The per-pair bounds leave pairs out: fewer separation queries than every pair every tick.
    every_pair, per_pair = separation_queries
    assert 0 < per_pair < every_pair, separation_queries


@pytest.mark.parametrize("physics", ["dynamic", "kinematic"])
def test_a_block_grasped_again_is_bounded_afresh(world, ik, physics):
    """A block let go leaves the robot's bodies; grasped again elsewhere, its old bounds
    would be stale: the trace equals the World querying every step."""
    targets = dict(waypoints(world, ik, 7), ik=ik)
    reference = World(separation_bound=False, physics=physics)
    bounded = World(physics=physics)
    try:
        expected = regrasp_trace(reference, 7, targets)
        got = regrasp_trace(bounded, 7, targets)
    finally:
        reference.close()
        bounded.close()
    assert got == expected


def test_a_body_that_left_the_robot_comes_back_without_its_old_bounds(world):
    """A block the robot let go can move unseen (it falls, it is pushed) before it is
    grasped again: its pairs' bounds from before are void, and the distance stays exact."""
    world.reset(3, num_blocks=4, human_model="static", static_positions=[0.55, -0.3, 0.55, 0.3])
    monitor, robot, client = world._monitor, world.robot_id, world.client_id
    block = world._block_bodies[0]
    hand = p.getBasePositionAndOrientation(monitor.arm_bodies[1], physicsClientId=client)[0]

    def exact(bodies) -> float:
        return min((point[8] for body in bodies for arm in monitor.arm_bodies
                    for point in p.getClosestPoints(body, arm, safety.DISTANCE_HORIZON,
                                                    physicsClientId=client)), default=np.inf)

    p.resetBasePositionAndOrientation(block, (0.3, 0.0, 0.6), (0, 0, 0, 1),
                                      physicsClientId=client)  # far from both arms
    assert monitor.distance([robot, block], None) == exact([robot, block])
    assert monitor.distance([robot], 0.0) == exact([robot])
    # Let go, it lands next to the left hand; then it is held again.
    p.resetBasePositionAndOrientation(block, (hand[0] - 0.07, hand[1], hand[2]), (0, 0, 0, 1),
                                      physicsClientId=client)
    assert monitor.distance([robot], 0.0) == exact([robot])
    near = exact([robot, block])
    assert near < exact([robot])
    assert monitor.distance([robot, block], 0.0) == near
