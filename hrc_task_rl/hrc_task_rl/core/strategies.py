"""Task-picking strategies behind one interface: PPO and the paper's three baselines.

Every strategy answers an action in the env's action space (Box(2) in [-1, 1]), so the same
env, reward and records serve all of them; a baseline aims exactly at the block it picks, so
Algorithm 2's nearest-block assignment gives it that block.

- ``random``: any remaining block, uniformly (the system without a task planner).
- ``logical``: a block that is accessible now (its grasp goal is not occupied by an arm),
  uniformly among those; any remaining block when none is accessible.
- ``sequential``: the fixed order of ascending block id; a failed block is tried again.
- ``ppo``: a Stable-Baselines3 model acting on the env's observation (deterministic).

``learned`` (:mod:`hrc_task_rl.core.success_model`): the accessible block with the highest
learned probability that its pick-and-drop succeeds.

``contested`` and its variants (:data:`CONTESTED_NAMES`, :mod:`hrc_task_rl.core.contested`):
of the accessible blocks, the one the human's remembered working area contests most (keep the
blocks the human does not reach for the end of the episode).

Yardsticks (:data:`YARDSTICK_NAMES`, not for the live graph, :mod:`hrc_task_rl.core.oracle`):
``oracle`` knows the twin's future human motion; ``oracle_rollout`` tries every accessible
block in a copy of the twin and takes the best outcome.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np
from hrc_domain.types import Block, HumanArmsState

from .grid import ActionMap
from .types import GoalCheck

STRATEGY_NAMES = ("ppo", "random", "logical", "sequential")
# In-process only until the graph's task_planner loads them.
LEARNED_NAMES = ("learned",)
# In-process only until the graph's task_planner loads them; parameters per name in
# core.contested.CONTESTED_VARIANTS.
CONTESTED_NAMES = ("contested", "contested_nobar", "contested_memory", "contested_occupancy",
                   "contested_arms", "contested_occupancy_clear", "contested_need",
                   "contested_occupancy_wide", "contested_need_wide",
                   "contested_need_arms")
YARDSTICK_NAMES = ("oracle", "oracle_rollout")
ALL_NAMES = STRATEGY_NAMES + LEARNED_NAMES + CONTESTED_NAMES + YARDSTICK_NAMES


@dataclass(frozen=True)
class PlannerView:
    """What a strategy sees at one decision.

    Attributes:
        observation: (layers, 10, 10) float32, the env observation.
        blocks: remaining blocks, ascending id.
        arms: the human arms now.
        forecast: the twin's future human arms (a ``core.oracle.HumanForecast``), only
            in-process and only for the oracle yardsticks; None elsewhere.
        preview: ``action -> core.lookahead.StepPreview``, the twin's exact outcome of a step
            not taken; same availability as ``forecast``.
    """

    observation: np.ndarray
    blocks: tuple[Block, ...]
    arms: HumanArmsState
    forecast: object | None = None
    preview: Callable[[np.ndarray], object] | None = None


class Strategy(Protocol):
    """Chooses the next action."""

    name: str

    def reset(self, seed: int | None = None) -> None:
        """Start an episode (re-seeds a random strategy when ``seed`` is given)."""
        ...

    def act(self, view: PlannerView) -> np.ndarray:
        """(2,) float32 action in [-1, 1]."""
        ...


class RandomStrategy:
    """Any remaining block, uniformly at random."""

    name = "random"

    def __init__(self, actions: ActionMap, seed: int | None = None) -> None:
        self.actions = actions
        self.rng = np.random.default_rng(seed)

    def reset(self, seed: int | None = None) -> None:
        if seed is not None:
            self.rng = np.random.default_rng(seed)

    def act(self, view: PlannerView) -> np.ndarray:
        if not view.blocks:
            return np.zeros(2, dtype=np.float32)
        block = view.blocks[int(self.rng.integers(len(view.blocks)))]
        return self.actions.to_action(block.position[:2])


class LogicalStrategy(RandomStrategy):
    """A currently accessible block (goal check passes), uniformly among those."""

    name = "logical"

    def __init__(self, actions: ActionMap, goal_check: GoalCheck,
                 seed: int | None = None) -> None:
        super().__init__(actions, seed)
        self.goal_check = goal_check

    def act(self, view: PlannerView) -> np.ndarray:
        return super().act(PlannerView(view.observation, accessible_blocks(view, self.goal_check),
                                       view.arms))


def free_blocks(view: PlannerView, goal_check: GoalCheck) -> tuple[Block, ...]:
    """The view's blocks whose grasp goal ``goal_check`` finds free now (ascending id)."""
    return tuple(block for block in view.blocks if not goal_check(block, view.arms))


def accessible_blocks(view: PlannerView, goal_check: GoalCheck) -> tuple[Block, ...]:
    """The view's blocks whose grasp goal ``goal_check`` finds free now; all of them when none
    is (logical's choice set)."""
    return free_blocks(view, goal_check) or view.blocks


class SequentialStrategy:
    """The remaining block with the lowest id (a fixed, hard-coded sequence)."""

    name = "sequential"

    def __init__(self, actions: ActionMap) -> None:
        self.actions = actions

    def reset(self, seed: int | None = None) -> None:
        pass

    def act(self, view: PlannerView) -> np.ndarray:
        if not view.blocks:
            return np.zeros(2, dtype=np.float32)
        block = min(view.blocks, key=lambda b: b.id)
        return self.actions.to_action(block.position[:2])


class PpoStrategy:
    """A trained Stable-Baselines3 policy, acting deterministically.

    Args:
        model: an SB3 model with ``predict``, or a path to its saved ``.zip``.
    """

    name = "ppo"

    def __init__(self, model) -> None:
        if isinstance(model, str | Path):
            from stable_baselines3 import PPO

            path = Path(model)
            if not path.is_file():
                raise FileNotFoundError(f"no PPO model at {path}")
            model = PPO.load(str(path), device="cpu")
        self.model = model

    def reset(self, seed: int | None = None) -> None:
        pass

    def act(self, view: PlannerView) -> np.ndarray:
        action, _ = self.model.predict(view.observation, deterministic=True)
        return np.clip(np.asarray(action, dtype=np.float32).reshape(2), -1.0, 1.0)


def make_strategy(name: str, actions: ActionMap, goal_check: GoalCheck,
                  seed: int | None = None, model=None, max_steps: int = 20,
                  num_to_pick: int = 6) -> Strategy:
    """Build a strategy by name (:data:`STRATEGY_NAMES`, :data:`LEARNED_NAMES`,
    :data:`CONTESTED_NAMES` or :data:`YARDSTICK_NAMES`); ``model`` for ``ppo`` and ``learned``,
    ``max_steps`` (the episode's step budget) for ``learned`` and ``contested*``,
    ``num_to_pick`` (the blocks that end it) for ``contested*``."""
    if name == "random":
        return RandomStrategy(actions, seed)
    if name == "logical":
        return LogicalStrategy(actions, goal_check, seed)
    if name == "sequential":
        return SequentialStrategy(actions)
    if name == "ppo":
        if model is None:
            raise ValueError("strategy 'ppo' needs a model (an SB3 model or a .zip path)")
        return PpoStrategy(model)
    if name == "learned":
        if model is None:
            raise ValueError("strategy 'learned' needs a model (a SuccessModel or its JSON)")
        from .block_features import BlockFeatures
        from .success_model import LearnedStrategy

        return LearnedStrategy(actions, goal_check, model, BlockFeatures(actions.scene,
                                                                         max_steps))
    if name in CONTESTED_NAMES:
        from .contested import CONTESTED_VARIANTS, ContestedStrategy

        return ContestedStrategy(actions, goal_check, CONTESTED_VARIANTS[name], max_steps,
                                 num_to_pick, name)
    if name == "oracle":
        from .oracle import OracleStrategy

        return OracleStrategy(actions, goal_check)
    if name == "oracle_rollout":
        from .oracle import RolloutOracleStrategy

        return RolloutOracleStrategy(actions, goal_check)
    raise ValueError(f"unknown strategy {name!r}; choose one of "
                     f"{ALL_NAMES}")
