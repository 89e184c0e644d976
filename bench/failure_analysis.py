"""Why a strategy fails tasks, and what a policy that sees only the observation grid could do.

    python bench/failure_analysis.py --seed 2000 --episodes 20
    python bench/failure_analysis.py --strategies ppo --model runs/x/model.zip --seed 1000

For every strategy, over the same in-process episodes (gaussian arms), the task failures per
episode split by kind — ``occupied``: the goal check found the chosen block's goal occupied
before executing; ``during``: the executor found it occupied on the way — how many failures
repeat the previous step's failed block, the failed block's distance (Chebyshev, in grid
cells) to the nearest arm cell of the observation it was chosen on, and replans per episode.

Besides the shipped strategies, two rules bound what the observation allows:
- ``grid_far``: the remaining block whose cell is farthest from every arm cell of the 3×10×10
  observation (ties: lowest id) — a rule on exactly what the PPO policy sees;
- ``logical_far``: logical's accessible blocks (the exact goal check), farthest from the arms
  as ``grid_far`` — logical plus the grid's one extra hint.
"""

from __future__ import annotations

import argparse
import time
from collections import Counter

import numpy as np

EXTRA_RULES = ("grid_far", "logical_far")


class FarthestFromArms:
    """The block whose grid cell is farthest (Chebyshev) from every arm cell of the
    observation; with ``goal_check``, only among blocks the check calls accessible (all
    blocks when none is)."""

    def __init__(self, name, actions, grid, goal_check=None) -> None:
        self.name, self.actions, self.grid, self.goal_check = name, actions, grid, goal_check

    def reset(self, seed=None) -> None:
        pass

    def act(self, view):
        from hrc_task_rl.core.strategies import accessible_blocks

        if not view.blocks:
            return np.zeros(2, dtype=np.float32)
        blocks = (view.blocks if self.goal_check is None
                  else accessible_blocks(view, self.goal_check))
        return self.actions.to_action(max(blocks, key=lambda b: (
            arm_cell_distance(self.grid, view.observation, b), -b.id)).position[:2])


def arm_cell_distance(grid, observation: np.ndarray, block) -> int:
    """Chebyshev cells from ``block``'s cell to the nearest arm cell (layers 1, 2 of the (3,
    rows, cols) ``observation``); rows + cols when no arm is marked or the block is outside."""
    far = grid.rows + grid.cols
    cell = grid.cell_of(block.position[:2])
    arms = np.argwhere((observation[1] < 0) | (observation[2] < 0))
    if cell is None or not len(arms):
        return far
    return int(np.abs(arms - np.asarray(cell)).max(axis=1).min())


def analyse(name: str, seeds: range, model: str | None) -> dict:
    from hrc_task_rl.core.inproc import make_inproc_env
    from hrc_task_rl.core.strategies import make_strategy

    env = make_inproc_env()
    try:
        if name in EXTRA_RULES:
            strategy = FarthestFromArms(name, env.task.actions, env.grid,
                                        env.goal_check if name == "logical_far" else None)
        else:
            strategy = make_strategy(name, env.task.actions, env.goal_check,
                                     seed=seeds[0], model=model)
        kinds, distances = Counter(), Counter()
        for seed in seeds:
            env.reset(seed=seed)
            strategy.reset(seed)
            done, previous_failure = False, None
            while not done:
                view = env.planner_view()
                action = strategy.act(view)
                chosen = env.task.decide(action, view.blocks).nearest
                _, _, terminated, truncated, info = env.step(action)
                done = terminated or truncated
                if info["achieved"]:
                    previous_failure = None
                    continue
                kinds["failures"] += 1
                kinds["occupied" if info["task_id"] < 0 else
                      "during" if info["goal_collision"] else "other"] += 1
                if chosen is not None:
                    kinds["repeats"] += int(chosen.id == previous_failure)
                    distances[arm_cell_distance(env.grid, view.observation, chosen)] += 1
                    previous_failure = chosen.id
            kinds["replans"] += info["replans_total"]
        return {"kinds": kinds, "distances": distances}
    finally:
        env.close()


def main() -> None:
    from hrc_task_rl.core.strategies import STRATEGY_NAMES
    from hrc_task_rl.policies import default_policy_path

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--strategies", nargs="+", choices=(*STRATEGY_NAMES, *EXTRA_RULES),
                        default=["logical", "ppo", "grid_far", "logical_far"])
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--seed", type=int, default=2000)
    parser.add_argument("--model", default=str(default_policy_path()), help="PPO zip")
    args = parser.parse_args()
    seeds = range(args.seed, args.seed + args.episodes)
    print(f"seeds {seeds.start}-{seeds.stop - 1}, gaussian arms, per episode "
          "(distance: failed block to the nearest arm cell, cells: count)")
    print(f"{'strategy':<12}{'failures':>9}{'occupied':>9}{'during':>8}{'repeats':>8}"
          f"{'replans':>8}  distance histogram   wall s")
    for name in args.strategies:
        started = time.perf_counter()
        result = analyse(name, seeds, args.model)
        kinds, n = result["kinds"], args.episodes
        histogram = " ".join(f"{d}:{c}" for d, c in sorted(result["distances"].items()))
        wall = time.perf_counter() - started
        print(f"{name:<12}{kinds['failures'] / n:>9.2f}{kinds['occupied'] / n:>9.2f}"
              f"{kinds['during'] / n:>8.2f}{kinds['repeats'] / n:>8.2f}"
              f"{kinds['replans'] / n:>8.2f}  {histogram:<20} {wall:6.0f}",
              flush=True)


if __name__ == "__main__":
    main()
