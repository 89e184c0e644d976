"""The compiled collision kernels (hrc_motion.core.kernels) against their numpy references on
10 000 random inputs: the same bits (which keeps seeded runs identical), so within 1e-9 m."""

from __future__ import annotations

import numpy as np
import pytest
from hrc_domain.panda import Q_MAX, Q_MIN
from hrc_domain.types import Capsule, HumanArmsState
from hrc_motion.core import collision
from hrc_motion.core.collision import CollisionModel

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


def test_no_human_means_infinite_clearance_and_no_hit():
    model = CollisionModel()
    qs = np.random.default_rng(2).uniform(Q_MIN, Q_MAX, size=(50, 7))
    assert np.all(np.isinf(model.min_distances(qs)))
    segments = collision._segments_and_grasp(qs, model.finger_opening)[0]
    assert not model._human_hits(segments, 0.02).any()
