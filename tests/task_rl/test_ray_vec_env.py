"""RayVecEnv: SB3's VecEnv over Ray actors gives the in-process DummyVecEnv's rollouts, trains
PPO to the same model, and replaces an env whose actor process was killed."""

from __future__ import annotations

import os
import signal

import numpy as np
import pytest
import ray
import task_rl_scripted
from hrc_task_rl.core.parallel import ray_session
from hrc_task_rl.core.training import TrainConfig, train
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv
from task_rl_scripted import make_scripted_env

pytestmark = pytest.mark.ray


@pytest.fixture(scope="module")
def local_ray():
    """An embedded Ray (2 CPUs, 200 MB object store, no dashboard) for the module; the
    scripted test env is shipped to the actors by value (tests/ is not on their path)."""
    ray.cloudpickle.register_pickle_by_value(task_rl_scripted)
    with ray_session(workers=2):
        yield
    ray.cloudpickle.unregister_pickle_by_value(task_rl_scripted)


def rollout(vec_env, steps: int, seed: int) -> list[tuple]:
    """(observations, rewards, dones, terminal observations) of seeded random actions."""
    rng = np.random.default_rng(seed)
    trace = [(vec_env.reset(), None, None, None)]
    for _ in range(steps):
        actions = rng.uniform(-1, 1, size=(vec_env.num_envs, *vec_env.action_space.shape))
        obs, rewards, dones, infos = vec_env.step(actions.astype(np.float32))
        trace.append((obs, rewards, dones,
                      [info.get("terminal_observation") for info in infos]))
    return trace


def test_same_rollouts_as_the_in_process_vec_env_and_a_killed_actor_is_replaced(local_ray,
                                                                                capfd):
    """Same seed: observations, rewards, dones and terminal observations of 400 steps of 2 envs
    equal DummyVecEnv's. Then one actor process is killed: that env's episode ends truncated,
    a new actor takes over, both envs keep stepping."""
    from hrc_task_rl.core.ray_vec_env import RayVecEnv

    local_env = make_vec_env(make_scripted_env, n_envs=2, seed=21, vec_env_cls=DummyVecEnv)
    try:
        local = rollout(local_env, 400, seed=4)
    finally:
        local_env.close()
    vec_env = make_vec_env(make_scripted_env, n_envs=2, seed=21, vec_env_cls=RayVecEnv)
    try:
        remote = rollout(vec_env, 400, seed=4)
        episodes = 0
        for (o1, r1, d1, t1), (o2, r2, d2, t2) in zip(local, remote, strict=True):
            np.testing.assert_array_equal(o1, o2)
            if r1 is not None:
                np.testing.assert_array_equal(r1, r2)
                np.testing.assert_array_equal(d1, d2)
                for a, b in zip(t1, t2, strict=True):
                    assert (a is None) == (b is None)
                    if a is not None:
                        np.testing.assert_array_equal(a, b)
                episodes += int(d1.sum())
        assert episodes >= 4, "the rollouts span several episodes (auto-reset exercised)"

        action = np.zeros((2, *vec_env.action_space.shape), dtype=np.float32)
        old = vec_env.actor_pids()
        os.kill(old[1], signal.SIGKILL)
        _, _, dones, infos = vec_env.step(action)
        assert dones[1] and infos[1]["actor_replaced"] and infos[1]["TimeLimit.truncated"]
        assert "terminal_observation" in infos[1]
        assert "env 1: its actor died" in capfd.readouterr().err
        new = vec_env.actor_pids()
        assert new[0] == old[0] and new[1] != old[1]
        for _ in range(3):
            obs, _, _, _ = vec_env.step(action)
        assert obs.shape[0] == 2
    finally:
        vec_env.close()


def test_ppo_on_ray_actors_trains_the_same_model(local_ray, tmp_path):
    import torch
    from stable_baselines3 import PPO

    params = {}
    for vec in ("inproc", "ray"):
        config = TrainConfig(out_dir=tmp_path / vec, n_envs=2, vec=vec, total_steps=80,
                             n_steps=40, batch_size=20, checkpoint_every=0,
                             progress_bar=False, seed=9)
        params[vec] = PPO.load(str(train(config, env_factory=make_scripted_env))).policy
    for (name, a), (_, b) in zip(params["inproc"].state_dict().items(),
                                 params["ray"].state_dict().items(), strict=True):
        assert torch.equal(a, b), name
