"""hrc_domain.geometry: the compiled segment-distance twins agree with the numpy one, and the
packages that need the distance import this one implementation."""

from __future__ import annotations

import importlib
import inspect

import numpy as np
import pytest
from hrc_domain import geometry


def random_segments(n: int, seed: int) -> tuple[np.ndarray, ...]:
    rng = np.random.default_rng(seed)
    p0, p1, q0, q1 = (rng.normal(size=(n, 3)) * 0.3 for _ in range(4))
    k = n // 10
    q1[:k] = q0[:k]  # points (a hand sphere)
    p1[k:2 * k] = p0[k:2 * k]
    p1[2 * k:3 * k] = q1[2 * k:3 * k] = p0[2 * k:3 * k]  # two points, one place
    p1[3 * k:4 * k] = p0[3 * k:4 * k] + 1.7 * (q1[3 * k:4 * k] - q0[3 * k:4 * k])  # parallel
    q0[4 * k:5 * k] = p1[4 * k:5 * k]  # touching end to end
    return p0, p1, q0, q1


def test_compiled_kernels_equal_numpy_on_10000_random_inputs():
    p0, p1, q0, q1 = random_segments(10_000, seed=3)
    reference = geometry.segment_distance(p0, p1, q0, q1)
    batched = geometry.segment_distances(p0, p1, q0, q1)
    assert np.max(np.abs(batched - reference)) <= 1e-9
    one = np.array([geometry.segment_distance_one(a, b, c, d)
                    for a, b, c, d in zip(p0, p1, q0, q1, strict=True)])
    assert np.array_equal(one, batched)
    as_tuples = [geometry.segment_distance_one(tuple(a), tuple(b), tuple(c), tuple(d))
                 for a, b, c, d in zip(p0[:500], p1[:500], q0[:500], q1[:500], strict=True)]
    assert np.array_equal(as_tuples, batched[:500])


def test_the_numpy_kernel_is_the_exact_minimum():
    p0, p1, q0, q1 = random_segments(300, seed=4)
    t = np.linspace(0.0, 1.0, 401)
    on_p = p0[:, None] + t[None, :, None] * (p1 - p0)[:, None]
    on_q = q0[:, None] + t[None, :, None] * (q1 - q0)[:, None]
    sampled = np.linalg.norm(on_p[:, :, None] - on_q[:, None], axis=-1).min(axis=(1, 2))
    exact = geometry.segment_distance(p0, p1, q0, q1)
    assert np.all(exact <= sampled + 1e-12) and np.all(sampled - exact < 2e-3)


@pytest.mark.parametrize("module, name", [
    ("hrc_motion.core.capsules", "segment_distance"),
    ("hrc_motion.core.scalar", "segment_distance"),
    ("hrc_perception.core.visibility", "segment_distance"),
    ("hrc_task_rl.core.goal_check", "segment_segment_distance"),
])
def test_every_package_uses_the_one_implementation(module, name):
    function = getattr(importlib.import_module(module), name)
    assert function in (geometry.segment_distance, geometry.segment_distance_one)
    source = inspect.getsource(importlib.import_module(module))
    assert "def segment_distance" not in source and "def segment_segment_distance" not in source
