"""The spatial soft-argmax policy: cell geometry, the extractor's point, SB3 integration."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from gymnasium import spaces
from hrc_task_rl.core.grid import ActionMap, WorkspaceGrid
from hrc_task_rl.core.policy_net import SoftArgmaxExtractor, SpatialSoftArgmaxPolicy, cell_centres
from hrc_task_rl.core.strategies import PpoStrategy
from hrc_task_rl.core.training import TrainConfig, policy_spec, train
from task_rl_scripted import make_scripted_env

SPACE = spaces.Box(-1.0, 1.0, (3, 10, 10), dtype=np.float32)


def test_cell_centres_are_the_action_images_of_the_grid_cells():
    grid, actions = WorkspaceGrid(), ActionMap()
    centres = cell_centres(10, 10).numpy()
    for row in range(10):
        for col in range(10):
            expected = actions.to_action(grid.cell_centre(row, col))
            np.testing.assert_allclose(centres[row * 10 + col], expected, atol=1e-6)


def test_extractor_points_at_the_only_block_when_the_block_prior_dominates():
    extractor = SoftArgmaxExtractor(SPACE, channels=8, block_bias=50.0)
    grid = torch.zeros(2, 3, 10, 10)
    grid[0, 0, 2, 7] = 1.0
    grid[1, 0, 9, 0] = 1.0
    grid[1, 1, 4:6, 4:6] = -1.0  # an arm elsewhere changes nothing about the prior
    with torch.no_grad():
        features = extractor(grid)
    assert features.shape == (2, 2 + 2 * 8)
    centres = cell_centres(10, 10)
    np.testing.assert_allclose(features[0, :2], centres[2 * 10 + 7], atol=1e-3)
    np.testing.assert_allclose(features[1, :2], centres[9 * 10 + 0], atol=1e-3)


def test_extractor_rejects_a_flat_observation_space():
    with pytest.raises(ValueError):
        SoftArgmaxExtractor(spaces.Box(-1.0, 1.0, (300,), dtype=np.float32))


def test_policy_action_mean_starts_as_the_soft_argmax_point():
    from stable_baselines3 import PPO

    model = PPO(SpatialSoftArgmaxPolicy, make_scripted_env(), n_steps=40, batch_size=20,
                device="cpu", seed=0)
    env = make_scripted_env()
    obs, _ = env.reset(seed=0)
    tensor = torch.as_tensor(obs)[None]
    with torch.no_grad():
        point = model.policy.features_extractor(tensor)[0, :2].numpy()
    action, _ = model.predict(obs, deterministic=True)
    np.testing.assert_allclose(action, np.clip(point, -1, 1), atol=1e-5)


def test_spatial_run_saves_and_the_strategy_reloads_it(tmp_path):
    config = TrainConfig(out_dir=tmp_path / "run", total_steps=80, n_steps=40, batch_size=20,
                         checkpoint_every=0, progress_bar=False, seed=1, policy="spatial",
                         ppo_kwargs={"gamma": 0.5, "policy_kwargs": {"log_std_init": -1.0}})
    path = train(config, env_factory=make_scripted_env)
    strategy = PpoStrategy(path)
    assert isinstance(strategy.model.policy, SpatialSoftArgmaxPolicy)
    assert np.allclose(strategy.model.policy.log_std.detach().numpy(), -1.0, atol=0.1)
    env = make_scripted_env()
    env.reset(seed=0)
    first = strategy.act(env.planner_view())
    assert first.shape == (2,) and np.all(np.abs(first) <= 1)
    np.testing.assert_array_equal(strategy.act(env.planner_view()), first)


def test_policy_names(tmp_path):
    assert policy_spec("mlp") == ("MlpPolicy", {})
    assert policy_spec("spatial")[0] is SpatialSoftArgmaxPolicy
    with pytest.raises(ValueError):
        policy_spec("cnn")
    with pytest.raises(ValueError):
        TrainConfig(out_dir=tmp_path, policy="cnn")


def test_wall_clock_limit_stops_training_early_and_still_saves(tmp_path):
    from stable_baselines3 import PPO

    config = TrainConfig(out_dir=tmp_path / "run", total_steps=400, n_steps=40, batch_size=20,
                         checkpoint_every=0, progress_bar=False, max_wall_minutes=1e-9)
    model = PPO.load(str(train(config, env_factory=make_scripted_env)))
    assert 1 <= model.num_timesteps < 400
    with pytest.raises(ValueError):
        TrainConfig(out_dir=tmp_path, max_wall_minutes=-1.0)


def test_spatial_policy_reads_extra_layers():
    space = spaces.Box(-1.0, 1.0, (5, 10, 10), dtype=np.float32)
    extractor = SoftArgmaxExtractor(space)
    features = extractor(torch.zeros((2, 5, 10, 10)))
    assert features.shape == (2, extractor.features_dim)
    with pytest.raises(ValueError, match="layers"):
        SoftArgmaxExtractor(spaces.Box(-1.0, 1.0, (2, 10, 10), dtype=np.float32))
