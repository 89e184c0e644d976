"""The compiled kernels (hrc_motion.core.kernels: FK, collision checks, clearances, arm sweeps,
waypoints) against their numpy references on 10 000 random inputs: the same bits (which keeps
seeded runs identical), so within 1e-9 m."""

from __future__ import annotations

import numpy as np
import pytest
from hrc_domain.panda import Q_MAX, Q_MIN
from hrc_domain.types import Capsule, HumanArmsState
from hrc_motion.core import arm_prediction, collision, kernels, kinematics, waypoints
from hrc_motion.core import obstacles as obstacles_module
from hrc_motion.core.collision import CollisionModel
from hrc_motion.core.obstacles import HumanObstacles

N = 10_000


def random_arms(rng, count: int = 12) -> HumanArmsState:
    capsules = []
    for i in range(count):
        start = rng.normal(size=3) * 0.25 + [0.5, 0.0, 0.25]
        end = start if i % 3 == 0 else start + rng.normal(size=3) * 0.15
        capsules.append(Capsule(i % 2, 1 if i % 3 == 0 else 0, start, end,
                                rng.uniform(0.04, 0.08)))
    return HumanArmsState(0.0, tuple(capsules))


@pytest.mark.parametrize("finger", [0.04, 0.0125])
def test_compiled_fk_segments_equal_numpy(finger):
    qs = np.random.default_rng(0).uniform(Q_MIN, Q_MAX, size=(N, 7))
    compiled = collision._segments_and_grasp(qs, finger)
    reference = collision._segments_and_grasp_numpy(qs, finger)
    for got, want in zip(compiled, reference, strict=True):
        assert np.max(np.abs(got - want)) <= 1e-9
        assert np.array_equal(got, want)
    one = collision._segments_and_grasp(qs[3], finger)[0]  # a (7,) configuration
    assert np.array_equal(one[0], reference[0][3])


@pytest.mark.parametrize("finger", [0.04, 0.0125])
def test_compiled_frames_equal_numpy(finger):
    """kinematics.forward_kinematics (one configuration, compiled) is the batch numpy FK."""
    qs = np.random.default_rng(8).uniform(Q_MIN, Q_MAX, size=(N, 7))
    reference = kinematics.forward_kinematics_batch(qs, finger)
    for q, want in zip(qs, reference, strict=True):
        assert np.array_equal(kinematics.forward_kinematics(q, finger), want)


@pytest.mark.parametrize("held", [None, 0.05])
def test_compiled_clearance_and_hits_equal_numpy(held):
    rng = np.random.default_rng(1)
    model = CollisionModel()
    model.set_human_arms(random_arms(rng))
    model.set_held_object(held)
    qs = rng.uniform(Q_MIN, Q_MAX, size=(N, 7))
    compiled, reference = model.min_distances(qs), model._min_distances_numpy(qs)
    assert np.max(np.abs(compiled - reference)) <= 1e-9
    assert np.array_equal(compiled, reference)
    segments = collision._segments_and_grasp(qs, model.finger_opening)[0]
    for inflation in (0.0, 0.02, 0.05):
        hits = model._human_hits(segments, inflation)
        assert np.array_equal(hits, model._human_hits_numpy(segments, inflation))
        assert 0.0 < hits.mean() < 1.0


def test_compiled_self_hits_equal_numpy():
    qs = np.random.default_rng(3).uniform(Q_MIN, Q_MAX, size=(N, 7))
    segments = collision._segments_and_grasp(qs, 0.04)[0]
    hits = collision._self_hits(segments)
    assert np.array_equal(hits, collision._self_hits_numpy(segments))
    assert 0.0 < hits.mean() < 1.0
    model = CollisionModel()
    model.set_human_arms(random_arms(np.random.default_rng(4)))
    clearance, self_hits = model.clearances_and_self_hits(qs[:200])
    assert np.array_equal(clearance, model.min_distances(qs[:200]))
    assert np.array_equal(self_hits, model.path_self_collision(qs[:200]))


@pytest.mark.parametrize("held", [None, 0.05])
def test_pruned_clearance_equals_numpy_among_near_twins(held):
    """The clearance kernel skips pairs whose bounding balls are farther than the best so
    far: the minimum stays numpy's, bit for bit, when primitives come in near-identical swept
    copies (1e-7 m apart: ties to the last bits) around configurations in the arms' reach."""
    rng = np.random.default_rng(11)
    model = CollisionModel()
    model.set_held_object(held)
    base = random_arms(rng, 4).capsules
    copies = [c.moved(d, d) for c in base for d in rng.normal(0.0, 1e-7, (5, 3))]
    arms = HumanArmsState(0.0, tuple(base) + tuple(copies))
    model.set_human_arms(arms)
    qs = rng.uniform(Q_MIN, Q_MAX, size=(N, 7))
    compiled, reference = model.min_distances(qs), model._min_distances_numpy(qs)
    assert np.array_equal(compiled, reference)
    assert (reference < 0.0).any() and (reference > 0.2).any()


def test_no_human_means_infinite_clearance_and_no_hit():
    model = CollisionModel()
    qs = np.random.default_rng(2).uniform(Q_MIN, Q_MAX, size=(50, 7))
    assert np.all(np.isinf(model.min_distances(qs)))
    segments = collision._segments_and_grasp(qs, model.finger_opening)[0]
    assert not model._human_hits(segments, 0.02).any()


@pytest.mark.parametrize("held", [None, 0.05])
def test_compiled_path_check_equals_numpy(held):
    """The one-call check (FK, table, bin, arms, held sphere, self-collision) against its
    numpy form, with the obstacles held by the model and passed as an argument."""
    rng = np.random.default_rng(5)
    model = CollisionModel()
    arms = random_arms(rng, 6)
    model.set_held_object(held)
    qs = rng.uniform(Q_MIN, Q_MAX, size=(N, 7))
    obstacles = HumanObstacles.from_capsules(arms)
    # The bounding spheres the compiled check derives are the obstacles' own, bitwise.
    for sample in [obstacles] + [HumanObstacles.from_capsules(random_arms(rng))
                                 for _ in range(500)]:
        centre, reach = kernels.human_balls(sample.start, sample.end, sample.radius)
        assert centre.tobytes() == sample.centre.tobytes()
        assert reach.tobytes() == sample.reach.tobytes()
    for margin in (0.0, 0.03):
        for self_collision in (False, True):
            compiled = model.path_in_collision(qs, margin, self_collision, obstacles)
            reference = model._path_in_collision_numpy(qs, margin, self_collision, obstacles)
            assert np.array_equal(compiled, reference)
            assert 0.0 < compiled.mean() < 1.0
    model.set_human_arms(arms)
    assert np.array_equal(model.path_in_collision(qs), model.path_in_collision(qs, 0.0, False,
                                                                               obstacles))
    # The bin's exact distance decides some of them (a capsule box overlapping the bin's).
    segments = collision._segments_and_grasp(qs, model.finger_opening)[0]
    static = collision._STATIC_LINKS
    low = np.minimum(segments[:, static, 0], segments[:, static, 1]) - \
        collision.ROBOT_RADII[static, None]
    high = np.maximum(segments[:, static, 0], segments[:, static, 1]) + \
        collision.ROBOT_RADII[static, None]
    assert np.all((low < model.bin_high) & (high > model.bin_low), axis=-1).any()


@pytest.mark.parametrize("held", [None, 0.05])
def test_compiled_clearance_or_self_hit_equals_numpy(held):
    rng = np.random.default_rng(6)
    model = CollisionModel()
    model.set_held_object(held)
    obstacles = HumanObstacles.from_capsules(random_arms(rng))
    qs = rng.uniform(Q_MIN, Q_MAX, size=(N, 7))
    compiled = model.clearances_or_self_hit(qs, obstacles)
    reference = model._clearances_or_self_hit_numpy(qs, obstacles)
    finite = np.isfinite(reference)
    assert np.array_equal(np.isfinite(compiled), finite) and 0.0 < finite.mean() < 1.0
    assert np.max(np.abs(compiled[finite] - reference[finite])) <= 1e-9
    assert np.array_equal(compiled, reference)
    assert np.all(np.isinf(model.clearances_or_self_hit(qs[:20], obstacles_module.EMPTY))
                  | np.isneginf(reference[:20]))


@pytest.mark.parametrize("held", [None, 0.05])
def test_one_call_checks_and_clearances_equal_their_own_calls(held):
    """`path_in_collision_and_clearances`: the path check of every row and the clearance of
    some rows against other primitives, from one FK: the same bits as the two calls."""
    rng = np.random.default_rng(7)
    model = CollisionModel()
    model.set_held_object(held)
    obstacles = HumanObstacles.from_capsules(random_arms(rng, 4))
    other = HumanObstacles.from_capsules(random_arms(rng, 16))
    qs = rng.uniform(Q_MIN, Q_MAX, size=(N, 7))
    hits_seen = set()
    for rows in (slice(1, 3), slice(0, N), slice(5, 6), slice(N - 2, N + 5)):
        hits, clearance = model.path_in_collision_and_clearances(qs, obstacles, rows, other)
        assert np.array_equal(hits, model.path_in_collision(qs, obstacles=obstacles))
        assert clearance.tobytes() == model.clearances_or_self_hit(qs[rows], other).tobytes()
        hits_seen.update(hits.tolist())
    assert hits_seen == {True, False}


def test_compiled_sweeps_equal_numpy():
    """swept_obstacles / obstacles_after (compiled) against their numpy forms on 10 000
    random primitives (still, below the stillness bound, slow and capped motions)."""
    rng = np.random.default_rng(7)
    before = random_arms(rng, N)
    scales = np.array([0.0, 1e-8, 0.01, 0.3])[np.arange(N) % 4]
    after = HumanArmsState(1 / 30, tuple(
        c.moved(rng.normal(size=3) * scale, rng.normal(size=3) * scale)
        for c, scale in zip(before.capsules, scales, strict=True)))
    now = HumanObstacles.from_capsules(after)
    for horizon, copies in ((1 / 30, 1), (0.3, 9)):
        swept = arm_prediction.swept_obstacles(before, after, now, horizon, 0.3, copies)
        assert len(now) < len(swept) < len(now) * (1 + copies)
        for compiled, reference in (
                (swept, arm_prediction._swept_obstacles_numpy(before, after, now, horizon,
                                                              0.3, copies)),
                (arm_prediction.obstacles_after(before, after, now, horizon, 0.3),
                 arm_prediction._obstacles_after_numpy(before, after, now, horizon, 0.3))):
            for field in ("start", "end", "radius"):
                got, want = getattr(compiled, field), getattr(reference, field)
                assert got.shape == want.shape
                assert np.max(np.abs(got - want)) <= 1e-9
                assert np.array_equal(got, want)


def test_compiled_per_tick_waypoints_equal_numpy():
    """10 000 random paths (2..6 points, some segments of zero length or along one joint):
    the compiled time parametrisation gives the numpy one's waypoints bit for bit."""
    rng = np.random.default_rng(7)
    max_step = np.full(7, 0.05) * rng.uniform(0.5, 2.0, size=7)
    lengths = 0
    for case in range(N):
        path = rng.uniform(Q_MIN, Q_MAX, size=(rng.integers(2, 7), 7))
        path[1:] = path[:1] + (path[1:] - path[:1]) * rng.uniform(0.0, 0.3)
        if case % 5 == 0:
            path[1] = path[0]  # a segment that does not move
        if case % 7 == 0:
            path[-1] = path[-2]
            path[-1, case % 7] += 0.05 * rng.integers(1, 4)  # whole steps along one joint
        compiled = waypoints.per_tick_waypoints(path, max_step)
        reference = waypoints._per_tick_waypoints_numpy(path, max_step)
        assert compiled.shape == reference.shape
        assert np.array_equal(compiled, reference)
        lengths += len(reference)
    assert lengths > N  # most paths take several ticks
    still = np.zeros((3, 7))
    assert waypoints.per_tick_waypoints(still, max_step).shape == (0, 7)
    assert waypoints.per_tick_waypoints(still[:1], max_step).shape == (0, 7)


def test_compiled_motion_rows_equal_the_stacked_numpy_rows():
    """The executor's per-tick rows in one compiled call (kernels.motion_rows): goal and
    current configuration (or neither), the window, then the motion through it; the same
    rows as stacking them around the numpy time parametrisation, bit for bit."""
    rng = np.random.default_rng(8)
    resolution = np.full(7, 0.02)
    for case in range(2000):
        q_now, q_goal = rng.uniform(Q_MIN, Q_MAX, size=(2, 7))
        window = q_now + np.cumsum(rng.normal(0.0, 0.03, size=(rng.integers(1, 11), 7)), 0)
        if case % 9 == 0:
            window[0] = q_now  # a first waypoint where the robot is
        between = waypoints._per_tick_waypoints_numpy(np.vstack([q_now, window]), resolution)
        for goal in (q_goal, None):
            head = [] if goal is None else [goal[None], q_now[None]]
            rows, samples = kernels.motion_rows(goal, q_now, window, resolution)
            assert samples == len(between)
            assert rows.tobytes() == np.vstack([*head, window, between]).tobytes()
    window[0, 3] = np.nan
    assert kernels.motion_rows(None, q_now, window, resolution)[1] == -1


_SIGNATURES_AFTER_WARM_UP = """
import json, numba
import gymnasium as gym
import hrc_task_rl  # noqa: F401  (registers the ids)
from hrc_domain import geometry
from hrc_motion.core import kernels
from hrc_task_rl.core.strategies import make_strategy

def signatures():
    return {f"{module.__name__}.{name}": [str(s) for s in kernel.signatures]
            for module in (kernels, geometry) for name, kernel in vars(module).items()
            if isinstance(kernel, numba.core.registry.CPUDispatcher)}

env = gym.make("HrcTask-v0", physics="kinematic").unwrapped  # builds the stack: warm_up
warm = signatures()
strategy = make_strategy("random", env.task.actions, env.goal_check, seed=0)
env.reset(seed=0)
executed = 0
for _ in range(3):
    _, _, _, _, info = env.step(strategy.act(env.planner_view()))
    executed += int(info["task_id"] >= 0)
env.close()
print(json.dumps({"executed": executed, "new": {
    name: [s for s in sigs if s not in warm.get(name, [])]
    for name, sigs in signatures().items() if set(sigs) - set(warm.get(name, []))}}))
"""


def test_warm_up_loads_every_signature_the_ticks_call():
    """A compiled kernel is loaded once per argument type (read-only arrays are a type of
    their own): after the stack's warm_up, pick-and-drops call no signature it did not load,
    so no process loads or compiles kernels inside its control ticks."""
    import json
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-c", _SIGNATURES_AFTER_WARM_UP], check=True,
                         capture_output=True, text=True, timeout=600).stdout
    report = json.loads(out.strip().splitlines()[-1])
    assert report["executed"] >= 1
    assert report["new"] == {}
