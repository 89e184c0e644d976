"""The task/reward core of Algorithm 2, shared by the in-process and the ROS environments.

One step: the action is mapped to a table point, the nearest remaining block becomes the
candidate task, the action's goal is checked for a human arm, and if it is free the task is
executed by re-RRT*; eq. (1) scores the result. :class:`PickTask` holds no scene and calls no
robot: the environment hands it the blocks, the goal-check verdict and the executor's outcome.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from hrc_domain.types import Block

from .grid import ActionMap
from .types import Decision, StepResult, TaskOutcome


@dataclass(frozen=True)
class RewardWeights:
    """The α weights of eq. (1): r = α0·achieved − α1·collision − α2·replans − α3·distance.

    The paper gives no values; the defaults and their reasons:
        achieved = 1.0: a block in the bin is the unit of reward.
        goal_collision = 1.0: choosing an occupied goal wastes a step and a human interaction;
            it costs as much as a success earns, so gambling on a blocked block never pays.
        replan = 0.1 per replanning request: re-RRT* typically needs 0-3 per task, so replans
            rank achievable tasks against each other without making a success with a few
            replans worth less than a failure (break-even at 10 replans).
        distance = 1.0 per metre of action-point-to-task distance (Euclidean, in the table
            plane): a shaping term that pulls actions onto blocks; a cell is 4 × 7 cm, so aiming
            within a cell costs ≤ 0.04, and even the workspace diagonal (0.81 m) costs less
            than a failure.
    """

    achieved: float = 1.0
    goal_collision: float = 1.0
    replan: float = 0.1
    distance: float = 1.0

    def __post_init__(self) -> None:
        for name in ("achieved", "goal_collision", "replan", "distance"):
            value = getattr(self, name)
            if not np.isfinite(value) or value < 0:
                raise ValueError(f"reward weight {name} must be finite and >= 0, got {value}")

    def reward(self, achieved: bool, goal_collision: bool, replans: int,
               distance: float) -> float:
        """Eq. (1) for one step (``distance`` in metres)."""
        return float(self.achieved * bool(achieved) - self.goal_collision * bool(goal_collision)
                     - self.replan * replans - self.distance * distance)


def nearest_block(xy, blocks: Sequence[Block]) -> tuple[Block | None, float]:
    """The block whose centre is nearest to table point ``xy`` in the plane, and that distance.

    Ties go to the lower id (blocks are compared in the given order, ascending id). Returns
    (None, 0.0) when ``blocks`` is empty.
    """
    if not blocks:
        return None, 0.0
    centres = np.array([block.position[:2] for block in blocks])
    distances = np.linalg.norm(centres - np.asarray(xy, dtype=np.float64).reshape(2), axis=1)
    index = int(np.argmin(distances))
    return blocks[index], float(distances[index])


@dataclass
class EpisodeStats:
    """Counters of one episode (what the paper's evaluation reports).

    ``failures`` counts steps whose task was not achieved (the paper's task failure count);
    ``goal_collisions`` the subset that failed on an occupied goal; ``min_separation`` the
    smallest robot-human distance over the episode, metres.
    """

    steps: int = 0
    picked: int = 0
    failures: int = 0
    goal_collisions: int = 0
    replans: int = 0
    contacts: int = 0
    min_separation: float = float("inf")
    picked_ids: list[int] = field(default_factory=list)

    def add(self, result: StepResult) -> None:
        self.steps += 1
        self.picked += int(result.achieved)
        self.failures += int(not result.achieved)
        self.goal_collisions += int(result.goal_collision)
        self.replans += result.replans
        self.contacts += result.contacts
        self.min_separation = min(self.min_separation, result.min_distance)
        if result.achieved:
            self.picked_ids.append(result.task_id)


class PickTask:
    """Decision, reward and episode end of the pick-and-drop task planner.

    Args:
        actions: action ↔ table mapping.
        num_to_pick: blocks to put in the bin for the episode to end (paper: 6 of 12).
        max_steps: steps after which the episode is truncated.
        weights: eq. (1) weights.
    """

    def __init__(self, actions: ActionMap | None = None, num_to_pick: int = 6,
                 max_steps: int = 20, weights: RewardWeights | None = None) -> None:
        if num_to_pick < 1:
            raise ValueError(f"num_to_pick must be >= 1, got {num_to_pick}")
        if max_steps < num_to_pick:
            raise ValueError(f"max_steps ({max_steps}) must be >= num_to_pick ({num_to_pick})")
        self.actions = actions or ActionMap()
        self.num_to_pick = int(num_to_pick)
        self.max_steps = int(max_steps)
        self.weights = weights or RewardWeights()
        self.stats = EpisodeStats()

    def start(self) -> None:
        """Forget the previous episode."""
        self.stats = EpisodeStats()

    def decide(self, action, blocks: Sequence[Block]) -> Decision:
        """Map ``action`` (clipped to [-1, 1]) to its point and nearest remaining block."""
        action = np.asarray(action, dtype=np.float64).reshape(2)
        if not np.all(np.isfinite(action)):
            raise ValueError(f"action must be finite, got {action}")
        action = np.clip(action, -1.0, 1.0)
        xy = self.actions.to_xy(action)
        block, distance = nearest_block(xy, blocks)
        return Decision(action=action, action_xy=xy, nearest=block, distance=distance)

    def score(self, decision: Decision, goal_occupied: bool,
              outcome: TaskOutcome | None) -> StepResult:
        """Score one step and add it to the episode.

        Args:
            decision: from :meth:`decide`.
            goal_occupied: the goal check's verdict on the action point; when True nothing
                was executed and ``outcome`` must be None.
            outcome: the executor's outcome for ``decision.nearest``.
        """
        if goal_occupied and outcome is not None:
            raise ValueError("an occupied goal executes nothing: outcome must be None")
        if outcome is None:
            outcome = TaskOutcome(achieved=False, goal_collision=goal_occupied)
            task_id = -1
        else:
            task_id = decision.nearest.id if decision.nearest is not None else -1
        collision = goal_occupied or outcome.goal_collision
        result = StepResult(
            task_id=task_id, goal_collision=collision, achieved=outcome.achieved,
            replans=int(outcome.replans), min_distance=float(outcome.min_distance),
            contacts=int(outcome.contacts), distance=decision.distance,
            reward=self.weights.reward(outcome.achieved, collision, outcome.replans,
                                       decision.distance))
        self.stats.add(result)
        return result

    def terminated(self, remaining: int) -> bool:
        """Episode over: enough blocks picked, or none left."""
        return self.stats.picked >= self.num_to_pick or remaining == 0

    def truncated(self) -> bool:
        """Step limit reached (and not terminated)."""
        return self.stats.steps >= self.max_steps

    def info(self, result: StepResult | None = None) -> dict:
        """The step's ``info`` dict: this step's outcome and the episode's counters so far."""
        stats = self.stats
        info = {
            "episode_steps": stats.steps, "picked": stats.picked, "failures": stats.failures,
            "goal_collisions": stats.goal_collisions, "replans_total": stats.replans,
            "contacts_total": stats.contacts, "min_separation": stats.min_separation,
        }
        if result is not None:
            info.update(task_id=result.task_id, goal_collision=result.goal_collision,
                        achieved=result.achieved, replans=result.replans,
                        min_distance=result.min_distance, contacts=result.contacts,
                        distance=result.distance)
        return info
