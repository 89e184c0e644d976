"""The human motion models match their distributions, move smoothly and are seeded."""

from __future__ import annotations

import numpy as np
import pytest
from hrc_domain.scene import default_cell
from hrc_sim.core.human_motion import (
    GaussianModel,
    ReplayModel,
    StaticModel,
    UniformModel,
    make_human_model,
)

SCENE = default_cell()
LOW, HIGH = np.array(SCENE.workspace_low), np.array(SCENE.workspace_high)


def sampled_targets(model, rng, count):
    """Targets drawn at each resample instant (advance by exactly one period)."""
    model.reset(rng)
    targets = []
    for _ in range(count):
        model.advance(model.resample_period)
        targets.append(model.targets)
    return np.array(targets)  # (count, 2, 2)


def test_gaussian_targets_have_the_episode_mean_and_sigma():
    sigma = 0.03  # small against the workspace: clipping changes the moments negligibly
    model = GaussianModel(SCENE, sigma=sigma)
    rng = np.random.default_rng(7)
    model.reset(rng)
    # Keep the mean away from the edges for a clean moment test.
    model.mean = np.array([0.5, 0.0])
    targets = []
    for _ in range(4000):
        model.advance(model.resample_period)
        targets.append(model.targets)
    samples = np.array(targets).reshape(-1, 2)
    standard_error = sigma / np.sqrt(len(samples))
    assert np.all(np.abs(samples.mean(axis=0) - model.mean) < 5 * standard_error)
    assert np.all(np.abs(samples.std(axis=0) - sigma) < 0.05 * sigma)


def test_gaussian_episode_means_are_uniform_over_the_workspace():
    model = GaussianModel(SCENE, sigma=0.05)
    means = []
    for seed in range(2000):
        model.reset(np.random.default_rng(seed))
        means.append(model.mean)
    means = np.array(means)
    assert np.all(means >= LOW) and np.all(means <= HIGH)
    # U(a, b): mean (a + b) / 2, std (b - a) / sqrt(12).
    assert np.allclose(means.mean(axis=0), (LOW + HIGH) / 2, atol=0.02)
    assert np.allclose(means.std(axis=0), (HIGH - LOW) / np.sqrt(12), rtol=0.06)


def test_gaussian_targets_are_clipped_to_the_workspace():
    model = GaussianModel(SCENE, sigma=0.5)
    samples = sampled_targets(model, np.random.default_rng(3), 500).reshape(-1, 2)
    assert np.all(samples >= LOW) and np.all(samples <= HIGH)


def test_uniform_targets_cover_the_workspace():
    model = UniformModel(SCENE)
    samples = sampled_targets(model, np.random.default_rng(11), 3000).reshape(-1, 2)
    assert np.all(samples >= LOW) and np.all(samples <= HIGH)
    cells = np.floor((samples - LOW) / (HIGH - LOW) * 10).clip(0, 9).astype(int)
    counts = np.zeros((10, 10), int)
    np.add.at(counts, (cells[:, 0], cells[:, 1]), 1)
    # 6000 samples over 100 cells: every cell is visited, none wildly over-visited.
    assert counts.min() > 20 and counts.max() < 110
    assert np.allclose(samples.mean(axis=0), (LOW + HIGH) / 2, atol=0.01)


@pytest.mark.parametrize("name", ["gaussian", "uniform"])
def test_hands_move_smoothly_at_bounded_speed(name):
    speed, dt = 0.3, 1 / 30
    model = make_human_model(name, SCENE, speed=speed, resample_period=1.0)
    previous = model.reset(np.random.default_rng(5))
    moved = 0.0
    for _ in range(600):
        current = model.advance(dt)
        step = np.linalg.norm(current - previous, axis=1)
        assert np.all(step <= speed * dt + 1e-12)
        assert np.all(current >= LOW - 1e-12) and np.all(current <= HIGH + 1e-12)
        moved += step.sum()
        previous = current
    assert moved > 1.0  # the hands really do move (20 s, several resamples)


@pytest.mark.parametrize("name", ["gaussian", "uniform"])
def test_same_seed_same_motion(name):
    runs = []
    for _ in range(2):
        model = make_human_model(name, SCENE)
        start = model.reset(np.random.default_rng(42))
        runs.append(np.array([start] + [model.advance(0.05) for _ in range(200)]))
    assert np.array_equal(runs[0], runs[1])
    other = make_human_model(name, SCENE)
    other_start = other.reset(np.random.default_rng(43))
    assert not np.array_equal(other_start, runs[0][0])


def test_static_and_replay_models():
    static = make_human_model("static", SCENE, static_positions=[0.4, -0.1, 0.6, 0.2])
    assert isinstance(static, StaticModel)
    assert np.array_equal(static.reset(np.random.default_rng(0)), [[0.4, -0.1], [0.6, 0.2]])
    assert np.array_equal(static.advance(3.0), [[0.4, -0.1], [0.6, 0.2]])
    replay = ReplayModel([0.0, 1.0], [[[0.4, 0.0], [0.5, 0.0]], [[0.6, 0.2], [0.5, 0.0]]])
    replay.reset(np.random.default_rng(0))
    assert np.allclose(replay.advance(0.5), [[0.5, 0.1], [0.5, 0.0]])
    assert np.allclose(replay.advance(5.0), [[0.6, 0.2], [0.5, 0.0]])


@pytest.mark.parametrize("kwargs, match", [
    ({"name": "brownian"}, "unknown human model"),
    ({"name": "gaussian", "sigma": -1.0}, "sigma"),
    ({"name": "gaussian", "sigma": float("nan")}, "sigma"),
    ({"name": "uniform", "resample_period": 0.0}, "resample_period"),
    ({"name": "static", "static_positions": [0.4, 0.0, float("inf"), 0.0]}, "static"),
    ({"name": "static", "static_positions": [0.4, 0.0]}, "static"),
])
def test_bad_model_arguments_are_rejected(kwargs, match):
    name = kwargs.pop("name")
    with pytest.raises(ValueError, match=match):
        make_human_model(name, SCENE, **kwargs)
