"""The World's per-tick fast paths give the general path's results bit for bit: a one-waypoint
command (`follow_waypoint`) moves the arm as `follow_trajectory` does and rejects the same bad
input; the kinematic tick's remembered joint state is what PyBullet reads back; the human
motion's plain-float step is the numpy one; a one-segment linear trajectory samples as the
general interpolation does, as arrays and as the motor command's plain floats; a tick whose
human motion was prepared ahead (`prepare_next_tick`) is the tick computed in one go."""

from __future__ import annotations

import contextlib
import math

import numpy as np
import pybullet as p
import pytest
from hrc_domain.panda import Q_HOME, Q_MAX, Q_MIN
from hrc_domain.scene import default_cell
from hrc_sim.core.human_motion import GaussianModel
from hrc_sim.core.trajectory import TrajectoryFollower
from hrc_sim.core.world import World


def tick_record(world: World) -> tuple:
    """Everything a tick shows the motion stack and the safety statistics."""
    return (world.time, world.joint_positions().tobytes(), world.joint_velocities().tobytes(),
            world.min_human_distance(), world.contacts_this_step(), world.held_block())


@contextlib.contextmanager
def two_worlds(physics: str, seed: int):
    """Two Worlds of one fidelity reset to the same episode (gaussian arms), closed after."""
    worlds = World(physics=physics), World(physics=physics)
    try:
        for world in worlds:
            world.reset(seed, human_model="gaussian")
        yield worlds
    finally:
        for world in worlds:
            world.close()


@pytest.mark.parametrize("physics", ["kinematic", "dynamic"])
def test_follow_waypoint_is_follow_trajectory_of_one_waypoint(physics):
    rng = np.random.default_rng(5)
    with two_worlds(physics, 11) as (fast, general):
        q = Q_HOME.copy()
        for tick in range(40 if physics == "kinematic" else 12):
            q = np.clip(q + rng.normal(0.0, 0.03, 7), Q_MIN, Q_MAX)
            duration = fast.control_period * (0.0 if tick == 5 else rng.choice([0.5, 1.0, 2.0]))
            fast.follow_waypoint(duration, q)
            general.follow_trajectory([duration], q[None])
            if tick == 20:  # the gripper changes the robot's body set mid-way
                for world in (fast, general):
                    world.gripper_close()
            fast.step_control_period()
            general.step_control_period()
            assert tick_record(fast) == tick_record(general)


def arms_record(world: World) -> tuple:
    """The arms a tick shows: capsules (stamp and arrays) and the placed bodies' poses."""
    arms = world.human_arms()
    bodies = tuple(world.pb.getBasePositionAndOrientation(body) for body in world._arm_bodies)
    return (arms.stamp, *(a.tobytes() for a in arms.arrays()), bodies,
            world.hand_positions().tobytes())


@pytest.mark.parametrize("physics", ["kinematic", "dynamic"])
def test_a_prepared_tick_is_the_tick_computed_at_once(physics):
    rng = np.random.default_rng(8)
    with two_worlds(physics, 4) as (prepared, plain):
        q = Q_HOME.copy()
        for tick in range(60 if physics == "kinematic" else 20):
            before = arms_record(prepared)
            prepared.prepare_next_tick()
            prepared.prepare_next_tick()  # a second call prepares nothing more
            assert arms_record(prepared) == before  # still this tick's until the step
            if tick % 7 == 0:
                q = np.clip(q + rng.normal(0.0, 0.05, 7), Q_MIN, Q_MAX)
                for world in (prepared, plain):
                    world.follow_waypoint(world.control_period * 2, q)
            if tick == 12:  # the body set changes between the preparation and the step
                for world in (prepared, plain):
                    world.gripper_close()
            prepared.step_control_period()
            plain.step_control_period()
            assert tick_record(prepared) == tick_record(plain)
            assert arms_record(prepared) == arms_record(plain)
        prepared.prepare_next_tick()  # discarded by the reset: the new episode starts afresh
        for world in (prepared, plain):
            world.reset(5, human_model="gaussian")
            world.step_control_period()
        assert arms_record(prepared) == arms_record(plain)


@pytest.fixture(scope="module")
def world():
    """A kinematic World shared by the tests that only need an episode."""
    sim = World(physics="kinematic")
    sim.reset(3)
    yield sim
    sim.close()


@pytest.mark.parametrize("bad", [
    ("duration", math.nan), ("duration", -0.1), ("position", np.full(7, np.nan)),
    ("position", Q_MIN - 0.01), ("position", Q_MAX + 0.01), ("position", np.zeros(6))])
def test_follow_waypoint_rejects_what_follow_trajectory_rejects(world, bad):
    what, value = bad
    duration, position = (value, Q_HOME) if what == "duration" else (0.1, value)
    with pytest.raises(ValueError) as general:
        world.follow_trajectory([duration], np.asarray(position)[None])
    with pytest.raises(ValueError) as fast:
        world.follow_waypoint(duration, position)
    assert str(fast.value) == str(general.value)


def test_follow_waypoint_accepts_and_rejects_at_the_limit_tolerance_as_follow_trajectory(
        world):
    """Within validate_waypoints' 1e-6 rad of a limit both accept; beyond, both reject with
    the same message, also when one joint is below and a later one above its limit."""
    above_and_below = Q_MIN - 1e-3
    above_and_below[5] = Q_MAX[5] + 1e-3
    cases = [Q_MIN - 0.5e-6, Q_MAX + 0.5e-6, Q_MIN - 2e-6, Q_MAX + 2e-6, above_and_below,
             np.where(np.arange(7) == 3, np.inf, Q_HOME)]
    for position in cases:
        outcomes = []
        for command in (lambda q=position: world.follow_trajectory([0.1], q[None]),
                        lambda q=position: world.follow_waypoint(0.1, q)):
            try:
                command()
                outcomes.append("accepted")
            except ValueError as error:
                outcomes.append(str(error))
        assert outcomes[0] == outcomes[1], (position, outcomes)
    world.set_joint_positions(Q_HOME)


def test_kinematic_tick_remembers_what_pybullet_reads_back(world):
    rng = np.random.default_rng(2)
    for _ in range(30):
        world.follow_waypoint(world.control_period,
                              np.clip(world.joint_positions() + rng.normal(0, 0.05, 7),
                                      Q_MIN, Q_MAX))
        world.step_control_period()
        states = p.getJointStates(world.robot_id, (*range(7), 9, 10),
                                  physicsClientId=world.client_id)
        assert world._kinematic_joints == [s[0] for s in states]
        assert world.joint_positions().tolist() == [s[0] for s in states[:7]]
        assert world.joint_velocities().tolist() == [s[1] for s in states[:7]]
        assert world.finger_positions().tolist() == [s[0] for s in states[7:]]
        assert world.finger_velocities().tolist() == [s[1] for s in states[7:]]


def test_human_motion_step_is_the_numpy_step():
    model = GaussianModel(default_cell(), resample_period=0.4)
    model.reset(np.random.default_rng(9))
    for _ in range(600):
        positions = model._positions.copy()
        got = model.advance(1 / 30)
        offset = model.targets - positions  # the targets of this step (resampled or not)
        distance = np.linalg.norm(offset, axis=1, keepdims=True)
        max_step = model.speed / 30
        scale = np.where(distance > max_step, max_step / np.maximum(distance, 1e-12), 1.0)
        assert np.array_equal(got, positions + offset * scale)


def test_a_one_segment_trajectory_samples_as_the_general_interpolation():
    """The follower's precomputed linear segment (the World samples it every physics step)
    gives the general path's positions and velocities bit for bit, before, inside and after
    the segment, for one_waypoint and for the constructor's implicit first segment."""
    rng = np.random.default_rng(3)
    for _ in range(200):
        start_time, duration = rng.uniform(0.0, 100.0), rng.uniform(1e-3, 0.5)
        start, goal = rng.uniform(Q_MIN, Q_MAX), rng.uniform(Q_MIN, Q_MAX)
        for follower in (TrajectoryFollower.one_waypoint(start_time, start, duration, goal),
                         TrajectoryFollower(start_time, start, [duration], [goal])):
            general = TrajectoryFollower.one_waypoint(start_time, start, duration, goal)
            general._segment = None
            for t in [start_time - 0.1, start_time, start_time + duration,
                      start_time + duration + 0.1, *(start_time + rng.uniform(0, duration, 5))]:
                (q, qd), (q_ref, qd_ref) = follower.sample(t), general.sample(t)
                assert q.tobytes() == q_ref.tobytes() and qd.tobytes() == qd_ref.tobytes()
                # The motor command's plain floats: the same values, both paths.
                for floats in (follower.sample_floats(t), general.sample_floats(t)):
                    assert floats == (q_ref.tolist(), qd_ref.tolist())
