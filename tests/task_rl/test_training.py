"""The PPO training pipeline over a scripted env: completes, logs, checkpoints, saves, resumes."""

from __future__ import annotations

import csv

import numpy as np
import pytest
from hrc_task_rl.core.strategies import PpoStrategy
from hrc_task_rl.core.training import TrainConfig, train
from hrc_task_rl.train import build_parser
from task_rl_scripted import make_scripted_env


def test_short_run_saves_reloads_acts_and_resumes(tmp_path):
    config = TrainConfig(out_dir=tmp_path / "run", total_steps=120, n_steps=40, batch_size=20,
                         checkpoint_every=60, progress_bar=False, seed=3)
    path = train(config, env_factory=make_scripted_env)
    assert path.is_file()
    assert sorted(p.name for p in (tmp_path / "run" / "checkpoints").iterdir())
    events = sorted((tmp_path / "run" / "tb").rglob("events.out.tfevents.*"))
    assert events
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    tags = EventAccumulator(str(events[0].parent)).Reload().Tags()["scalars"]
    for name in ("failures", "replans", "goal_collisions", "picked"):
        assert f"hrc/episode_{name}" in tags, tags
    with (tmp_path / "run" / "episodes.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert rows and all(int(r["steps"]) >= 1 for r in rows)
    assert all(float(r["wall_s"]) >= 0 for r in rows)

    env = make_scripted_env()
    obs, _ = env.reset(seed=0)
    strategy = PpoStrategy(path)
    action = strategy.act(env.planner_view())
    assert action.shape == (2,) and np.all(np.abs(action) <= 1)
    assert env.step(action)[4]["episode_steps"] == 1

    resumed = train(TrainConfig(out_dir=tmp_path / "resumed", total_steps=40, n_steps=40,
                                batch_size=20, checkpoint_every=0, progress_bar=False,
                                resume=path), env_factory=make_scripted_env)
    from stable_baselines3 import PPO

    assert PPO.load(str(resumed)).num_timesteps == 160


def test_ppo_kwargs_reach_the_model(tmp_path):
    config = TrainConfig(out_dir=tmp_path / "run", total_steps=40, n_steps=40, batch_size=20,
                         checkpoint_every=0, progress_bar=False,
                         ppo_kwargs={"gamma": 0.5, "policy_kwargs": {"log_std_init": -1.0}})
    from stable_baselines3 import PPO

    model = PPO.load(str(train(config, env_factory=make_scripted_env)))
    assert model.gamma == 0.5
    assert np.allclose(model.policy.log_std.detach().numpy(), -1.0, atol=0.1)


@pytest.mark.parametrize("kwargs", [dict(n_envs=0), dict(n_steps=201, n_envs=2),
                                    dict(batch_size=500), dict(total_steps=0),
                                    dict(ppo_kwargs={"learning_rate": 1e-3}), dict(vec="subproc")])
def test_bad_config_is_rejected(tmp_path, kwargs):
    with pytest.raises(ValueError):
        TrainConfig(out_dir=tmp_path, **kwargs)


def test_cli_defaults_are_the_paper_hyperparameters():
    args = build_parser().parse_args(["--out", "x"])
    assert (args.learning_rate, args.n_steps, args.batch_size) == (5e-4, 200, 50)
    assert args.backend == "inproc" and args.n_envs == 1


def test_learning_curves_from_episodes_csv(tmp_path):
    from hrc_task_rl.curves import load_episodes, moving_average, plot, strategy_means

    path = tmp_path / "episodes.csv"
    path.write_text("timesteps,env,episode_seed,steps,picked,failures,goal_collisions,replans,"
                    "contacts,min_separation\n20,1,5,10,6,4,4,2,0,0.1\n"
                    "10,0,3,8,6,2,2,1,0,inf\n")
    columns = load_episodes(path)
    np.testing.assert_array_equal(columns["failures"], [2, 4])  # sorted by timesteps
    np.testing.assert_allclose(moving_average(np.array([1.0, 3.0, 5.0]), 2), [1, 2, 4])
    plot(columns, tmp_path / "curves.png")
    assert (tmp_path / "curves.png").stat().st_size > 1000
    evaluation = tmp_path / "eval.csv"
    evaluation.write_text("strategy,seed,failures,replans\nlogical,1,2,0\nlogical,2,4,1\n"
                          "random,1,9,0\n")
    means = strategy_means(evaluation)
    assert means == {"logical": {"failures": 3.0, "replans": 0.5},
                     "random": {"failures": 9.0, "replans": 0.0}}
    plot(columns, tmp_path / "with_baselines.png", baselines=means)
    assert (tmp_path / "with_baselines.png").stat().st_size > 1000


def test_shipped_policy_loads_and_acts_on_the_observation_space():
    from hrc_task_rl.policies import default_policy_path

    env = make_scripted_env()
    env.reset(seed=0)
    strategy = PpoStrategy(default_policy_path())
    assert strategy.model.observation_space == env.observation_space
    assert strategy.model.action_space == env.action_space
    first = strategy.act(env.planner_view())
    assert first.shape == (2,) and np.all(np.abs(first) <= 1)
    np.testing.assert_array_equal(strategy.act(env.planner_view()), first)  # deterministic
