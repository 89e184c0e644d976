"""`compare`: in-process evaluation of PPO against the random / logical / sequential baselines.

Every strategy runs the same seeded episodes (episode k: seed + k) on the in-process twin and
the paper's indicators are printed per strategy (mean ± std of task failures and replanning
requests, plus picks, contacts, min separation); ``--csv`` writes one row per episode.

    python -m hrc_task_rl.compare --episodes 20 --seed 1000 --jobs 2
"""

from __future__ import annotations

import argparse
import csv
import json
import multiprocessing
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from .core.rollout import EpisodeSummary, run_episode, summarise
from .core.strategies import STRATEGY_NAMES, make_strategy
from .policies import default_policy_path


def evaluate_strategy(name: str, seeds: list[int], env_kwargs: dict,
                      model: str | None = None) -> list[EpisodeSummary]:
    """Run strategy ``name`` on a fresh in-process env for each seed."""
    from .core.inproc import make_inproc_env

    env = make_inproc_env(**env_kwargs)
    try:
        strategy = make_strategy(name, env.task.actions, env.goal_check,
                                 seed=seeds[0] if seeds else 0, model=model)
        return [run_episode(env, strategy, seed) for seed in seeds]
    finally:
        env.close()


def worker_pool(workers: int) -> ProcessPoolExecutor:
    """A process pool whose workers are spawned, not forked.

    A worker forked from a process that already ran torch (or rclpy) inherits thread state
    without its threads: seen here, a forked evaluation worker spun forever in MKL's OpenMP
    thread team inside torch's QR (building a policy) after the parent had built one. Spawned
    workers start clean (each imports the modules again, a few seconds)."""
    return ProcessPoolExecutor(max_workers=workers,
                               mp_context=multiprocessing.get_context("spawn"))


def format_table(rows: list[dict]) -> str:
    """A fixed-width table of :func:`~hrc_task_rl.core.rollout.summarise` rows."""
    header = (f"{'strategy':<11}{'episodes':>9}{'failures':>15}{'replans':>15}"
              f"{'picked':>9}{'contacts':>10}{'min sep [m]':>13}{'faulted':>9}")
    lines = [header, "-" * len(header)]
    for r in rows:
        lines.append(
            f"{r['strategy']:<11}{r['episodes']:>9}"
            f"{r['failures_mean']:>8.2f} ±{r['failures_std']:>5.2f}"
            f"{r['replans_mean']:>8.2f} ±{r['replans_std']:>5.2f}"
            f"{r['picked_mean']:>9.2f}{r['contacts_mean']:>10.2f}{r['min_separation']:>13.3f}"
            f"{r['faulted_episodes']:>9}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="compare", description=__doc__.split("\n")[0])
    parser.add_argument("--strategies", nargs="+", choices=STRATEGY_NAMES,
                        default=list(STRATEGY_NAMES))
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--seed", type=int, default=1000)
    parser.add_argument("--model", default=str(default_policy_path()), help="PPO zip")
    parser.add_argument("--env-kwargs", type=json.loads, default={},
                        help="in-process env keywords as JSON")
    parser.add_argument("--jobs", type=int, default=1, help="strategies evaluated in parallel")
    parser.add_argument("--csv", type=Path, default=None, help="per-episode rows")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error("--episodes must be >= 1")
    seeds = [args.seed + k for k in range(args.episodes)]
    jobs = [(name, seeds, args.env_kwargs, args.model if name == "ppo" else None)
            for name in args.strategies]
    if args.jobs > 1:
        with worker_pool(args.jobs) as pool:
            results = list(pool.map(evaluate_strategy, *zip(*jobs)))
    else:
        results = [evaluate_strategy(*job) for job in jobs]
    if args.csv is not None:
        args.csv.parent.mkdir(parents=True, exist_ok=True)
        with args.csv.open("w", newline="") as handle:
            writer = csv.DictWriter(handle, fieldnames=list(results[0][0].as_row()))
            writer.writeheader()
            for episodes in results:
                writer.writerows(e.as_row() for e in episodes)
    print(format_table([summarise(episodes) for episodes in results]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
