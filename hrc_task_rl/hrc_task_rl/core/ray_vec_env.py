"""`RayVecEnv`: an SB3 VecEnv whose environments are Ray actors, one env each.

The actors are spread over the Ray cluster's nodes (``SPREAD``); each holds the CPU only while
it runs (Ray's actor default), so more envs than CPUs still start. Semantics are those of
SB3's DummyVecEnv / SubprocVecEnv — auto-reset on done with ``terminal_observation`` and
``TimeLimit.truncated`` in the info, seeds and options used by the next ``reset()`` only — so
the same seed gives the same rollouts as the in-process DummyVecEnv.

An env whose actor dies (its process or node killed) is reported on stderr and replaced once
by a fresh actor: the running episode of that env ends there as truncated (info
``"actor_replaced": True``, ``terminal_observation`` the last observation seen) and the new
env starts an unseeded episode. A second death of the same env raises RuntimeError.
"""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import (
    VecEnv,
    VecEnvIndices,
    VecEnvObs,
    VecEnvStepReturn,
)
from stable_baselines3.common.vec_env.subproc_vec_env import _stack_obs


class EnvActor:
    """One gymnasium env in a Ray actor, speaking SB3's VecEnv worker protocol."""

    def __init__(self, env_fn: Callable[[], gym.Env]) -> None:
        from stable_baselines3.common.vec_env.patch_gym import _patch_env

        self.env = _patch_env(env_fn())

    def pid(self) -> int:
        import os

        return os.getpid()

    def spaces(self) -> tuple[gym.Space, gym.Space, str | None]:
        return self.env.observation_space, self.env.action_space, self.env.render_mode

    def step(self, action) -> tuple:
        observation, reward, terminated, truncated, info = self.env.step(action)
        done = terminated or truncated
        info["TimeLimit.truncated"] = truncated and not terminated
        reset_info: dict = {}
        if done:
            info["terminal_observation"] = observation
            observation, reset_info = self.env.reset()
        return observation, reward, done, info, reset_info

    def reset(self, seed: int | None, options: dict | None) -> tuple:
        return self.env.reset(seed=seed, **({"options": options} if options else {}))

    def render(self):
        return self.env.render()

    def env_method(self, name: str, args: tuple, kwargs: dict):
        return self.env.get_wrapper_attr(name)(*args, **kwargs)

    def get_attr(self, name: str):
        return self.env.get_wrapper_attr(name)

    def has_attr(self, name: str) -> bool:
        try:
            self.env.get_wrapper_attr(name)
        except AttributeError:
            return False
        return True

    def set_attr(self, name: str, value) -> None:
        setattr(self.env, name, value)

    def is_wrapped(self, wrapper_class: type) -> bool:
        from stable_baselines3.common.env_util import is_wrapped

        return is_wrapped(self.env, wrapper_class)

    def close(self) -> None:
        self.env.close()


class RayVecEnv(VecEnv):
    """SB3 VecEnv over Ray actors (Ray must be running: :func:`~.parallel.ray_session`)."""

    def __init__(self, env_fns: Sequence[Callable[[], gym.Env]]) -> None:
        import ray

        if not ray.is_initialized():
            raise RuntimeError("RayVecEnv needs a running Ray (hrc_task_rl.core.parallel)")
        self._ray = ray
        self._actor_cls = ray.remote(scheduling_strategy="SPREAD", max_restarts=0)(EnvActor)
        self._env_fns = list(env_fns)
        self._actors = [self._actor_cls.remote(fn) for fn in self._env_fns]
        self._replaced = [False] * len(self._actors)
        self._pending: list | None = None
        self.closed = False
        observation_space, action_space, self.render_mode = ray.get(
            self._actors[0].spaces.remote())
        super().__init__(len(self._actors), observation_space, action_space)
        self._last_obs: list[Any] = [None] * self.num_envs

    # ------------------------------------------------------------------ stepping
    def step_async(self, actions: np.ndarray) -> None:
        self._pending = [a.step.remote(action) for a, action in zip(self._actors, actions)]

    def step_wait(self) -> VecEnvStepReturn:
        results = []
        for i, ref in enumerate(self._pending):
            try:
                results.append(self._ray.get(ref))
            except self._ray.exceptions.RayActorError as error:
                results.append(self._replace(i, error))
        self._pending = None
        obs, rewards, dones, infos, self.reset_infos = zip(*results)
        self._last_obs = list(obs)
        # float32 rewards and bool dones, as DummyVecEnv's buffers hold them
        return (_stack_obs(obs, self.observation_space), np.array(rewards, dtype=np.float32),
                np.array(dones, dtype=bool), infos)

    def reset(self) -> VecEnvObs:
        refs = [a.reset.remote(self._seeds[i], self._options[i])
                for i, a in enumerate(self._actors)]
        results = []
        for i, ref in enumerate(refs):
            try:
                results.append(self._ray.get(ref))
            except self._ray.exceptions.RayActorError as error:
                observation, _, _, _, reset_info = self._replace(i, error)
                results.append((observation, reset_info))
        obs, self.reset_infos = zip(*results)
        self._last_obs = list(obs)
        self._reset_seeds()
        self._reset_options()
        return _stack_obs(obs, self.observation_space)

    def _replace(self, i: int, error: Exception) -> tuple:
        """A fresh actor for env ``i`` (once): its episode ends as truncated."""
        reason = str(error).strip().splitlines()[0] if str(error).strip() else ""
        if self._replaced[i]:
            raise RuntimeError(f"RayVecEnv: the actor of env {i} died twice "
                               f"({type(error).__name__}: {reason})") from error
        print(f"[ray] env {i}: its actor died ({type(error).__name__}: {reason}); the episode "
              "ends truncated and a new actor takes over", file=sys.stderr)
        self._replaced[i] = True
        self._actors[i] = self._actor_cls.remote(self._env_fns[i])
        observation, reset_info = self._ray.get(self._actors[i].reset.remote(None, None))
        info = {"TimeLimit.truncated": True, "actor_replaced": True,
                "terminal_observation": self._last_obs[i]}
        return observation, 0.0, True, info, reset_info

    # ------------------------------------------------------------------ the rest of VecEnv
    def close(self) -> None:
        if self.closed:
            return
        self.closed = True
        refs = [a.close.remote() for a in self._actors]
        for actor, ref in zip(self._actors, refs):
            with contextlib.suppress(self._ray.exceptions.RayActorError):  # already gone
                self._ray.get(ref)
            self._ray.kill(actor)

    def get_images(self) -> Sequence[np.ndarray | None]:
        return self._ray.get([a.render.remote() for a in self._actors])

    def _targets(self, indices: VecEnvIndices) -> list:
        return [self._actors[i] for i in self._get_indices(indices)]

    def has_attr(self, attr_name: str) -> bool:
        return all(self._ray.get([a.has_attr.remote(attr_name) for a in self._actors]))

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return self._ray.get([a.get_attr.remote(attr_name) for a in self._targets(indices)])

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        self._ray.get([a.set_attr.remote(attr_name, value) for a in self._targets(indices)])

    def env_method(self, method_name: str, *method_args, indices: VecEnvIndices = None,
                   **method_kwargs) -> list[Any]:
        return self._ray.get([a.env_method.remote(method_name, method_args, method_kwargs)
                              for a in self._targets(indices)])

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper],
                       indices: VecEnvIndices = None) -> list[bool]:
        return self._ray.get([a.is_wrapped.remote(wrapper_class)
                              for a in self._targets(indices)])

    def actor_pids(self) -> list[int]:
        """The process id of every env's actor (to watch or stop one)."""
        return self._ray.get([a.pid.remote() for a in self._actors])
