"""PPO training of the task planner (SB3) with the paper's hyper-parameters.

Paper Table I: MlpPolicy, learning_rate 5e-4, n_steps 200, batch_size 50. The rest are SB3's
PPO defaults (n_epochs 10, gamma 0.99, gae_lambda 0.95, clip_range 0.2, ent_coef 0, vf_coef
0.5, max_grad_norm 0.5, a [64, 64] tanh MLP for policy and value) — the paper names no others.
``n_steps`` is the rollout of one policy update, as with the paper's single environment: with
``n_envs`` vectorised environments each collects ``n_steps // n_envs`` steps per update.
``policy`` selects the network: ``"mlp"`` (the paper's) or ``"spatial"`` (a conv soft-argmax
actor-critic, :mod:`hrc_task_rl.core.policy_net`); the PPO algorithm is the same for both.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from functools import partial
from pathlib import Path

import gymnasium as gym

PAPER_HYPERPARAMETERS = {"learning_rate": 5e-4, "n_steps": 200, "batch_size": 50}
# PPO arguments a TrainConfig sets itself (not through ppo_kwargs).
RESERVED_PPO_KWARGS = frozenset({"policy", "env", "learning_rate", "n_steps", "batch_size",
                                 "seed", "device", "tensorboard_log", "verbose"})
POLICIES = ("mlp", "spatial")
# inproc: SB3's DummyVecEnv, every env in this process; ray: one Ray actor per env
# (hrc_task_rl.core.ray_vec_env), on this machine or anywhere on a cluster.
VEC_ENVS = ("inproc", "ray")


def policy_spec(name: str) -> tuple[str | type, dict]:
    """The SB3 ``policy`` argument and default ``policy_kwargs`` of a network by name.

    ``"mlp"``: the paper's MlpPolicy (SB3 defaults). ``"spatial"``:
    :class:`~hrc_task_rl.core.policy_net.SpatialSoftArgmaxPolicy` (imported only then: it
    needs torch).
    """
    if name == "mlp":
        return "MlpPolicy", {}
    if name == "spatial":
        from .policy_net import SpatialSoftArgmaxPolicy

        return SpatialSoftArgmaxPolicy, {}
    raise ValueError(f"unknown policy {name!r}; choose one of {POLICIES}")


@dataclass(frozen=True)
class TrainConfig:
    """What one training run does.

    Attributes:
        out_dir: run folder: ``tb/`` (TensorBoard), ``checkpoints/``, ``episodes.csv``,
            ``config.json`` and the final ``model.zip``.
        env_id: a registered id (``hrc_task_rl.ENV_IDS``).
        env_kwargs: keyword arguments of the env (variants).
        n_envs: environments, stepped together (one vectorised env).
        vec: how they run (:data:`VEC_ENVS`); None: ``"ray"`` when ``n_envs`` > 1.
        ray_address: the Ray cluster of ``vec="ray"`` (None: ``$RAY_ADDRESS``, else an
            embedded local Ray).
        seed: seeds PPO, the env sequence (env ``i`` starts from seed + i) and torch.
        total_steps: environment steps to train for (on top of a resumed model's).
        learning_rate, n_steps, batch_size: paper Table I (``n_steps`` per update, all envs).
        checkpoint_every: save a checkpoint every this many env steps (0: never).
        resume: a model ``.zip`` to continue training from (its optimiser state too).
        progress_bar: show SB3's progress bar.
        torch_threads: torch intra-op threads (1 is fastest for this small MLP).
        ppo_kwargs: further PPO constructor arguments beyond Table I (e.g. ``gamma``,
            ``policy_kwargs``); empty = SB3's defaults. Ignored when resuming (the model
            keeps its own).
        policy: network name (:data:`POLICIES`); its default
            ``policy_kwargs`` are updated by ``ppo_kwargs["policy_kwargs"]``.
        max_wall_minutes: stop (and save) once this much wall time has passed, even before
            ``total_steps`` (0: no limit).
    """

    out_dir: Path
    env_id: str = "HrcTask-v0"
    env_kwargs: dict = field(default_factory=dict)
    n_envs: int = 1
    vec: str | None = None
    ray_address: str | None = None
    seed: int = 0
    total_steps: int = 2000
    learning_rate: float = PAPER_HYPERPARAMETERS["learning_rate"]
    n_steps: int = PAPER_HYPERPARAMETERS["n_steps"]
    batch_size: int = PAPER_HYPERPARAMETERS["batch_size"]
    checkpoint_every: int = 1000
    resume: Path | None = None
    progress_bar: bool = True
    torch_threads: int = 1
    ppo_kwargs: dict = field(default_factory=dict)
    policy: str = "mlp"
    max_wall_minutes: float = 0.0

    def __post_init__(self) -> None:
        if self.policy not in POLICIES:
            raise ValueError(f"policy must be one of {POLICIES}, got {self.policy!r}")
        if not (math.isfinite(self.max_wall_minutes) and self.max_wall_minutes >= 0):
            raise ValueError(f"max_wall_minutes must be >= 0, got {self.max_wall_minutes}")
        if self.n_envs < 1:
            raise ValueError(f"n_envs must be >= 1, got {self.n_envs}")
        if self.vec is not None and self.vec not in VEC_ENVS:
            raise ValueError(f"vec must be one of {VEC_ENVS} (or None), got {self.vec!r}")
        if self.total_steps < 1:
            raise ValueError(f"total_steps must be >= 1, got {self.total_steps}")
        if self.n_steps < self.n_envs or self.n_steps % self.n_envs:
            raise ValueError(f"n_steps ({self.n_steps}) must be a multiple of n_envs "
                             f"({self.n_envs}): it is the rollout of one update over all envs")
        if self.batch_size < 2 or self.batch_size > self.n_steps:
            raise ValueError(f"batch_size must be in [2, n_steps], got {self.batch_size}")
        if self.resume is not None and not Path(self.resume).is_file():
            raise ValueError(f"resume model {self.resume} does not exist")
        from .seeds import SEED_SETS

        first_seeds = set(range(self.seed, self.seed + self.n_envs))
        for name, seeds in SEED_SETS.items():
            if first_seeds & set(seeds):
                raise ValueError(f"seed {self.seed}: env i's first episode (seed + i) would be "
                                 f"one of the {name} seeds {seeds.start}-{seeds.stop - 1}")
        reserved = set(self.ppo_kwargs) & RESERVED_PPO_KWARGS
        if reserved:
            raise ValueError(f"ppo_kwargs may not set {sorted(reserved)}: they have their own "
                             "TrainConfig fields")


def make_registered_env(env_id: str, **kwargs) -> gym.Env:
    """``gym.make`` after importing the package that registers the hrc ids (for subprocesses)."""
    import hrc_task_rl  # noqa: F401  (registers the ids)

    return gym.make(env_id, **kwargs)


def vec_env_kind(config: TrainConfig) -> str:
    """The :data:`VEC_ENVS` entry a config runs with."""
    return config.vec or ("ray" if config.n_envs > 1 else "inproc")


def train(config: TrainConfig,
          env_factory: Callable[..., gym.Env] | None = None) -> Path:
    """Train (or resume) PPO; returns the path of the saved model zip.

    ``env_factory(**config.env_kwargs)`` builds one env; default: the registered ``env_id``.
    """
    import torch
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv

    from .parallel import ray_session

    torch.set_num_threads(config.torch_threads)
    out_dir = Path(config.out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "config.json").write_text(json.dumps(asdict(config), indent=2, default=str))
    factory = env_factory or partial(make_registered_env, config.env_id)
    if vec_env_kind(config) == "ray":
        from .ray_vec_env import RayVecEnv

        with ray_session(config.ray_address):
            return _learn(config, make_vec_env(
                factory, n_envs=config.n_envs, seed=config.seed, env_kwargs=config.env_kwargs,
                vec_env_cls=RayVecEnv), out_dir)
    return _learn(config, make_vec_env(factory, n_envs=config.n_envs, seed=config.seed,
                                       env_kwargs=config.env_kwargs, vec_env_cls=DummyVecEnv),
                  out_dir)


def _learn(config: TrainConfig, vec_env, out_dir: Path) -> Path:
    """PPO on ``vec_env`` (closed at the end): create or resume, learn, save."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback

    from .callbacks import EpisodeCsvCallback, EpisodeMetricsCallback, WallClockLimitCallback

    try:
        if config.resume is not None:
            model = PPO.load(str(config.resume), env=vec_env, device="cpu",
                             tensorboard_log=str(out_dir / "tb"))
        else:
            policy, policy_kwargs = policy_spec(config.policy)
            ppo_kwargs = dict(config.ppo_kwargs)
            ppo_kwargs["policy_kwargs"] = {**policy_kwargs, **ppo_kwargs.get("policy_kwargs", {})}
            model = PPO(policy, vec_env, learning_rate=config.learning_rate,
                        n_steps=config.n_steps // config.n_envs, batch_size=config.batch_size,
                        seed=config.seed, device="cpu", tensorboard_log=str(out_dir / "tb"),
                        verbose=0, **ppo_kwargs)
        callbacks = [EpisodeMetricsCallback(), EpisodeCsvCallback(out_dir / "episodes.csv")]
        if config.checkpoint_every > 0:
            callbacks.append(CheckpointCallback(
                save_freq=max(1, config.checkpoint_every // config.n_envs),
                save_path=str(out_dir / "checkpoints"), name_prefix="ppo_hrc"))
        if config.max_wall_minutes > 0:
            callbacks.append(WallClockLimitCallback(60.0 * config.max_wall_minutes))
        model.learn(total_timesteps=config.total_steps, callback=CallbackList(callbacks),
                    progress_bar=config.progress_bar, tb_log_name="ppo",
                    reset_num_timesteps=config.resume is None)
        path = out_dir / "model.zip"
        model.save(str(path))
        return path
    finally:
        vec_env.close()
