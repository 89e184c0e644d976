"""`train`: PPO training of the task planner (console script and ``python -m``).

Examples::

    python -m hrc_task_rl.train --out runs/ppo --total-steps 2000 --n-envs 2 --seed 0
    python -m hrc_task_rl.train --out runs/ppo --vec ray --n-envs 8 --ray-address HEAD:6379
    python -m hrc_task_rl.train --out runs/ppo2 --resume runs/ppo/model.zip --total-steps 1000
    python -m hrc_task_rl.train --out runs/ppo3 --physics dynamic   # train on full dynamics
    tensorboard --logdir runs/ppo/tb     # hrc/episode_failures, hrc/episode_replans, ...
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from .core.training import PAPER_HYPERPARAMETERS, POLICIES, VEC_ENVS, TrainConfig, train

BACKENDS = ("inproc", "ros")
PHYSICS = ("kinematic", "dynamic")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="train", description=__doc__.split("\n")[0],
                                     formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    parser.add_argument("--out", type=Path, required=True, help="run folder")
    parser.add_argument("--backend", choices=BACKENDS, default="inproc",
                        help="inproc: hrc_sim World + hrc_motion executor in this process "
                             "(or one Ray actor per env: --vec); ros: HrcRosEnv against a "
                             "running graph")
    parser.add_argument("--env-id", default=None,
                        help="registered env id (default HrcTask-v0 / HrcTaskRos-v0)")
    parser.add_argument("--env-kwargs", type=json.loads, default={},
                        help='env keyword arguments as JSON, e.g. \'{"human_model": "uniform"}\'')
    parser.add_argument("--physics", choices=PHYSICS, default="kinematic",
                        help="inproc: the World's fidelity (kinematic: the commanded trajectory "
                             "followed exactly, fast; dynamic: PyBullet dynamics, what evaluation "
                             "runs; docs/results/physics/); an env-kwargs 'physics' wins")
    parser.add_argument("--n-envs", type=int, default=1)
    parser.add_argument("--vec", choices=VEC_ENVS, default=None,
                        help="inproc: every env in this process; ray: one Ray actor per env "
                             "(default: ray when --n-envs > 1)")
    parser.add_argument("--ray-address", default=None,
                        help="the Ray cluster of --vec ray (default $RAY_ADDRESS, else an "
                             "embedded local Ray)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--total-steps", type=int, default=2000)
    parser.add_argument("--learning-rate", type=float,
                        default=PAPER_HYPERPARAMETERS["learning_rate"])
    parser.add_argument("--n-steps", type=int, default=PAPER_HYPERPARAMETERS["n_steps"],
                        help="env steps per policy update, over all envs")
    parser.add_argument("--batch-size", type=int, default=PAPER_HYPERPARAMETERS["batch_size"])
    parser.add_argument("--policy", choices=POLICIES, default="mlp",
                        help="mlp: the paper's MlpPolicy; spatial: conv score map whose "
                             "soft-argmax is the action mean (hrc_task_rl.core.policy_net)")
    parser.add_argument("--ppo-kwargs", type=json.loads, default={},
                        help='further PPO arguments as JSON, e.g. \'{"gamma": 0.5}\'')
    parser.add_argument("--checkpoint-every", type=int, default=1000,
                        help="env steps between checkpoints (0: none)")
    parser.add_argument("--max-wall-minutes", type=float, default=0.0,
                        help="stop and save after this much wall time (0: no limit)")
    parser.add_argument("--resume", type=Path, default=None, help="model zip to continue")
    parser.add_argument("--no-progress-bar", action="store_true")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    env_id = args.env_id or ("HrcTask-v0" if args.backend == "inproc" else "HrcTaskRos-v0")
    env_kwargs = dict(args.env_kwargs)
    if args.backend == "inproc":
        env_kwargs.setdefault("physics", args.physics)
    config = TrainConfig(
        out_dir=args.out, env_id=env_id, env_kwargs=env_kwargs, n_envs=args.n_envs,
        vec=args.vec, ray_address=args.ray_address,
        seed=args.seed, total_steps=args.total_steps, learning_rate=args.learning_rate,
        n_steps=args.n_steps, batch_size=args.batch_size,
        checkpoint_every=args.checkpoint_every, resume=args.resume, ppo_kwargs=args.ppo_kwargs,
        progress_bar=not args.no_progress_bar, policy=args.policy,
        max_wall_minutes=args.max_wall_minutes)
    if args.backend == "ros":
        from .ros.ros_training import train_over_ros

        path = train_over_ros(config)
    else:
        path = train(config)
    print(f"saved {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
