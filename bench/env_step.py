"""Env steps per second of the task-planning env (each step a full pick-and-drop with re-RRT*).

    python bench/env_step.py            # --quick: 12 steps of the in-process env
    python bench/env_step.py --full     # 60 steps, plus a cProfile breakdown
    python bench/env_step.py --env-kwargs '{"motion": {"planner": "RRTConnect"}}'

Prints a table: steps, wall seconds, steps/s, step time percentiles, reset time, and (with
--profile or --full) where the time goes by function (cumulative seconds).
"""

from __future__ import annotations

import argparse
import cProfile
import io
import json
import pstats
import time

import numpy as np


def run(env_id: str, env_kwargs: dict, steps: int, seed: int, strategy_name: str):
    import gymnasium as gym
    from hrc_task_rl.core.strategies import make_strategy

    import hrc_task_rl  # noqa: F401  (registers the ids)

    env = gym.make(env_id, **env_kwargs).unwrapped
    strategy = make_strategy(strategy_name, env.task.actions, env.goal_check, seed=seed)
    step_times, reset_times, executed = [], [], 0
    t0 = time.perf_counter()
    episode_seed = seed
    try:
        t = time.perf_counter()
        env.reset(seed=episode_seed)
        reset_times.append(time.perf_counter() - t)
        for _ in range(steps):
            action = strategy.act(env.planner_view())
            t = time.perf_counter()
            _, _, terminated, truncated, info = env.step(action)
            step_times.append(time.perf_counter() - t)
            executed += int(info["task_id"] >= 0)
            if terminated or truncated:
                episode_seed += 1
                t = time.perf_counter()
                env.reset(seed=episode_seed)
                reset_times.append(time.perf_counter() - t)
    finally:
        env.close()
    return time.perf_counter() - t0, np.array(step_times), np.array(reset_times), executed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    size = parser.add_mutually_exclusive_group()
    size.add_argument("--quick", action="store_true", help="12 steps (default)")
    size.add_argument("--full", action="store_true", help="60 steps + profile")
    parser.add_argument("--steps", type=int, default=None)
    parser.add_argument("--env-id", default="HrcTask-v0")
    parser.add_argument("--env-kwargs", type=json.loads, default={})
    parser.add_argument("--strategy", default="random")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--profile", action="store_true")
    args = parser.parse_args()
    steps = args.steps or (60 if args.full else 12)
    profile = args.profile or args.full

    profiler = cProfile.Profile() if profile else None
    if profiler:
        profiler.enable()
    wall, step_times, reset_times, executed = run(args.env_id, args.env_kwargs, steps,
                                                  args.seed, args.strategy)
    if profiler:
        profiler.disable()

    print(f"env {args.env_id} {args.env_kwargs or ''}  strategy {args.strategy}  seed {args.seed}")
    print(f"{'steps':>8}{'executed':>10}{'wall s':>9}{'steps/s':>9}{'step p50 s':>12}"
          f"{'step p90 s':>12}{'step max s':>12}{'reset s':>9}")
    print(f"{len(step_times):>8}{executed:>10}{wall:>9.2f}{len(step_times) / wall:>9.2f}"
          f"{np.percentile(step_times, 50):>12.3f}{np.percentile(step_times, 90):>12.3f}"
          f"{step_times.max():>12.3f}{reset_times.mean():>9.3f}")
    if profiler:
        stream = io.StringIO()
        stats = pstats.Stats(profiler, stream=stream).sort_stats("cumulative")
        stats.print_stats(r"hrc_|ompl|pybullet|fcl", 25)
        print("\nwhere the time goes (cumulative seconds, top 25 of the project's functions):")
        print("\n".join(line for line in stream.getvalue().splitlines()
                        if line.strip() and not line.startswith(("   Ordered", "   List"))))


if __name__ == "__main__":
    main()
