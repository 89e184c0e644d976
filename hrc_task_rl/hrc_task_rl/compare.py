"""`compare`: in-process evaluation of PPO against the random / logical / sequential baselines.

Every strategy runs the same seeded episodes (episode k: seed + k) on the in-process twin and
the paper's indicators are printed per strategy (mean ± std of task failures and replanning
requests, plus picks, contacts, min separation); ``--csv`` writes one row per episode.
The (strategy, seed chunk) pieces run as Ray tasks (:mod:`hrc_task_rl.core.parallel`):
on this machine's CPUs by default, ``--workers 1`` serially in this process, ``--ray-address``
on a cluster. The output does not depend on how the work was spread.

    python -m hrc_task_rl.compare --episodes 20 --seed 1000 --workers 2
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path

from .core.parallel import map_chunks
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
                                 seed=seeds[0] if seeds else 0, model=model,
                                 max_steps=env.task.max_steps,
                                 num_to_pick=env.task.num_to_pick)
        return [run_episode(env, strategy, seed) for seed in seeds]
    finally:
        env.close()


def seed_chunks(seeds: list[int], size: int) -> list[list[int]]:
    """Consecutive runs of at most ``size`` seeds: the unit of parallel work (one env each)."""
    if size < 1:
        raise ValueError(f"chunk size must be >= 1, got {size}")
    return [seeds[k:k + size] for k in range(0, len(seeds), size)]


def add_parallel_arguments(parser: argparse.ArgumentParser, chunk: int = 5) -> None:
    """``--workers``, ``--ray-address`` and ``--chunk``: the options of every parallel CLI."""
    parser.add_argument("--workers", type=int, default=None,
                        help="tasks at once (default: every CPU of this machine / the "
                             "cluster); 1 without --ray-address: serially in this process")
    parser.add_argument("--ray-address", default=None,
                        help="a running Ray cluster (host:port of its head; default "
                             "$RAY_ADDRESS, else an embedded local Ray)")
    parser.add_argument("--chunk", type=int, default=chunk,
                        help="seeds per task (one env each)")


def check_parallel_arguments(parser: argparse.ArgumentParser, args) -> None:
    if args.workers is not None and args.workers < 1:
        parser.error("--workers must be >= 1")
    if args.chunk < 1:
        parser.error("--chunk must be >= 1")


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
    parser.add_argument("--csv", type=Path, default=None, help="per-episode rows")
    add_parallel_arguments(parser)
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error("--episodes must be >= 1")
    check_parallel_arguments(parser, args)
    seeds = [args.seed + k for k in range(args.episodes)]
    chunks = [(name, part, args.env_kwargs, args.model if name == "ppo" else None)
              for name in args.strategies for part in seed_chunks(seeds, args.chunk)]
    done = map_chunks(evaluate_strategy, chunks, workers=args.workers, address=args.ray_address,
                      progress=not args.no_progress,
                      labels=[f"{c[0]} seeds {c[1][0]}..{c[1][-1]}" for c in chunks])
    results = [[e for chunk, part in zip(chunks, done) if chunk[0] == name for e in part]
               for name in args.strategies]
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
