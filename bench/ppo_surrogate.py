"""A cheap surrogate of HrcTask-v0 for choosing a PPO setup, and its calibration.

The surrogate is the real :class:`~hrc_task_rl.core.env.HrcEnv` (same grid, ActionMap,
PickTask, eq. (1) reward, episode end, hold after an occupied goal) with two collaborators
replaced, no PyBullet:

- :class:`SurrogateWorld`: the blocks exactly as hrc_sim's World lays them out for a seed
  (``scatter_blocks`` on the same SeedSequence stream) and the same human motion model on the
  same stream, advanced by a clock instead of by physics ticks;
- :class:`SurrogateExecutor`: a pick-and-drop as a timeline of phases (approach, descend,
  lift, transfer, seconds from ``PHASE_SECONDS``, measured on the real stack 2026-12-13: median
  move durations of 30 real tasks) whose goal configurations (hrc_motion's IK, the env's
  MotionGoalCheck) are checked against the arms every control tick of the approach, descend
  and lift moves, as the re-RRT* executor does: occupied -> the task fails (goal collision).
  No planning, so no replans and no contacts: replans are 0 for every strategy here.

Usage::

    python bench/ppo_surrogate.py baselines --episodes 20 --seed 1000
    python bench/ppo_surrogate.py train --policy spatial --steps 4000 --seed 0 \
        --ppo-kwargs '{"gamma": 0.5}' --episodes 20
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np
from hrc_domain.scene import SceneConfig, default_cell
from hrc_domain.types import Block, BlockState, HumanArmsState
from hrc_sim.core.arms import arms_state
from hrc_sim.core.human_motion import make_human_model
from hrc_sim.core.layout import scatter_blocks
from hrc_task_rl.core.env import HrcEnv
from hrc_task_rl.core.goal_check import MotionGoalCheck
from hrc_task_rl.core.rollout import run_episode, summarise
from hrc_task_rl.core.strategies import make_strategy
from hrc_task_rl.core.types import TaskOutcome

TICK = 1.0 / 30.0  # seconds, hrc_sim's control period
# Median move durations (s) of 30 real pick-and-drops (in-process stack, gaussian arms).
PHASE_SECONDS = {"approach": 0.9, "descend": 0.6, "lift": 0.6, "transfer": 1.0}
# Which goal configuration (row of MotionGoalCheck.goal_configurations) each move checks.
PHASE_GOAL_ROW = {"approach": 0, "descend": 1, "lift": 0}


class SurrogateWorld:
    """Blocks and human arms of an hrc_sim episode, moved by a clock (a TaskWorld).

    Args:
        scene: geometry.
        num_blocks: blocks per episode.
        human_model: "gaussian" or "uniform" (hrc_sim.core.human_motion).
    """

    def __init__(self, scene: SceneConfig, num_blocks: int = 12,
                 human_model: str = "gaussian") -> None:
        self.scene = scene
        self.num_blocks = int(num_blocks)
        self.human_model = human_model
        self.time = 0.0
        self._blocks: dict[int, Block] = {}
        self._model = None
        self._hands = np.zeros((2, 2))

    def reset(self, seed: int) -> None:
        # The same two streams, in the same order, as hrc_sim World.reset.
        block_seq, human_seq = np.random.SeedSequence(int(seed)).spawn(2)
        centres, yaws = scatter_blocks(np.random.default_rng(block_seq), self.scene,
                                       self.num_blocks)
        z = self.scene.block_size / 2
        self._blocks = {i: Block(i, np.array([centres[i, 0], centres[i, 1], z]),
                                 float(yaws[i]), BlockState.ON_TABLE)
                        for i in range(self.num_blocks)}
        self._model = make_human_model(self.human_model, self.scene)
        self._hands = self._model.reset(np.random.default_rng(human_seq))
        self.time = 0.0

    def advance(self, seconds: float) -> None:
        """Move the human on by ``seconds`` (whole ticks)."""
        for _ in range(max(1, int(round(seconds / TICK)))):
            self._hands = self._model.advance(TICK)
            self.time += TICK

    def remove(self, block_id: int) -> None:
        self._blocks.pop(block_id, None)

    def remaining_blocks(self) -> tuple[Block, ...]:
        return tuple(self._blocks[i] for i in sorted(self._blocks))

    def human_arms(self) -> HumanArmsState:
        return arms_state(self._hands, self.scene, self.time)


class SurrogateExecutor:
    """Pick-and-drop as a timed sequence of goal checks (a TaskExecutor, see module doc)."""

    def __init__(self, world: SurrogateWorld, goal_check: MotionGoalCheck) -> None:
        self.world = world
        self.goal_check = goal_check

    def execute(self, block: Block) -> TaskOutcome:
        goals = self.goal_check.goal_configurations(block)
        if goals is None:
            self.world.advance(TICK)
            return TaskOutcome(achieved=False, message="unreachable")
        model = self.goal_check.model
        elapsed = 0.0
        for phase, seconds in PHASE_SECONDS.items():
            row = PHASE_GOAL_ROW.get(phase)
            for _ in range(int(round(seconds / TICK))):
                if row is not None:
                    model.set_human_arms(self.world.human_arms())
                    if model.in_collision(goals[row]):
                        return TaskOutcome(achieved=False, goal_collision=True,
                                           duration=elapsed, message=f"{phase}: goal occupied")
                self.world.advance(TICK)
                elapsed += TICK
        self.world.remove(block.id)
        return TaskOutcome(achieved=True, duration=elapsed)

    def hold(self, duration: float) -> bool:
        self.world.advance(duration)
        return True


def make_surrogate_env(human_model: str = "gaussian", **env_kwargs) -> HrcEnv:
    """HrcEnv over the surrogate world and executor, with the real env's MotionGoalCheck."""
    scene = default_cell()
    world = SurrogateWorld(scene, human_model=human_model)
    goal_check = MotionGoalCheck(scene)
    return HrcEnv(world=world, executor=SurrogateExecutor(world, goal_check),
                  goal_check=goal_check, scene=scene, **env_kwargs)


def evaluate(env: HrcEnv, names, seeds, model=None) -> list[dict]:
    rows = []
    for name in names:
        strategy = make_strategy(name, env.task.actions, env.goal_check, seed=seeds[0],
                                 model=model)
        rows.append(summarise([run_episode(env, strategy, s) for s in seeds]))
    return rows


def print_rows(rows: list[dict], extra: str = "") -> None:
    for r in rows:
        print(f"{r['strategy']:<11}{extra:>14} failures {r['failures_mean']:6.2f} ± "
              f"{r['failures_std']:5.2f}  picked {r['picked_mean']:4.2f}  "
              f"reward {r['reward_mean']:6.2f}", flush=True)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("mode", choices=("baselines", "train"))
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--seed", type=int, default=1000, help="first evaluation seed")
    parser.add_argument("--policy", default="mlp", help="hrc_task_rl policy name")
    parser.add_argument("--steps", type=int, default=4000)
    parser.add_argument("--eval-every", type=int, default=1000)
    parser.add_argument("--train-seed", type=int, default=0)
    parser.add_argument("--n-envs", type=int, default=1)
    parser.add_argument("--learning-rate", type=float, default=None, help="default: Table I")
    parser.add_argument("--ppo-kwargs", type=json.loads, default={})
    args = parser.parse_args(argv)
    seeds = [args.seed + k for k in range(args.episodes)]
    env = make_surrogate_env()
    if args.mode == "baselines":
        t0 = time.perf_counter()
        print_rows(evaluate(env, ("random", "logical", "sequential"), seeds))
        print(f"({time.perf_counter() - t0:.1f} s)")
        return 0

    import torch
    from hrc_task_rl.core.training import PAPER_HYPERPARAMETERS, policy_spec
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env

    torch.set_num_threads(1)
    policy, policy_kwargs = policy_spec(args.policy)
    kwargs = dict(args.ppo_kwargs)
    kwargs["policy_kwargs"] = {**policy_kwargs, **kwargs.get("policy_kwargs", {})}
    vec = make_vec_env(make_surrogate_env, n_envs=args.n_envs, seed=args.train_seed)
    learning_rate = args.learning_rate or PAPER_HYPERPARAMETERS["learning_rate"]
    model = PPO(policy, vec, learning_rate=learning_rate,
                n_steps=PAPER_HYPERPARAMETERS["n_steps"] // args.n_envs,
                batch_size=PAPER_HYPERPARAMETERS["batch_size"], seed=args.train_seed,
                device="cpu", verbose=0, **kwargs)
    t0 = time.perf_counter()
    done = 0
    while done < args.steps:
        model.learn(args.eval_every, reset_num_timesteps=False)
        done += args.eval_every
        rows = evaluate(env, ("ppo",), seeds, model=model)
        print_rows(rows, f"{done} steps")
    print(f"({time.perf_counter() - t0:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
