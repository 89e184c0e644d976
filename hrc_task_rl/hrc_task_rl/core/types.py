"""Plain data and collaborator protocols of the task planner (no rclpy, no pybullet).

The task planner (Algorithm 2) is handed three collaborators, each a small protocol, so the same
core drives the in-process twin (hrc_sim World + hrc_motion executor called directly) and the
ROS environment (services, actions and topics):

- a :class:`TaskExecutor` that picks one block and drops it in the bin (re-RRT*),
- a :class:`GoalCheck` that says whether a block's grasp goal is occupied by a human arm,
- a :class:`TaskWorld` view of the scene: remaining blocks, human arms, reset by seed.

Frames: robot base frame (z up, table top at z = 0), metres.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
from hrc_domain.types import Block, HumanArmsState


@dataclass(frozen=True)
class TaskOutcome:
    """What executing one pick-and-drop task produced.

    Attributes:
        achieved: the block ended in the bin.
        goal_collision: the task failed because its goal was occupied by a human arm.
        replans: replanning requests counted by re-RRT* during the task.
        min_distance: smallest robot-to-human-arm distance during the task, metres
            (``inf`` when no arm was present).
        contacts: robot-human contacts during the task (simulation truth).
        duration: simulated seconds the task took.
        message: a human-readable reason when not achieved.
        fault: the executor (or the robot under it) raised an error: its state is not
            trustworthy until the next reset, so the env truncates the episode.
    """

    achieved: bool
    goal_collision: bool = False
    replans: int = 0
    min_distance: float = float("inf")
    contacts: int = 0
    duration: float = 0.0
    message: str = ""
    fault: bool = False

    def __post_init__(self) -> None:
        if self.replans < 0 or self.contacts < 0:
            raise ValueError("replans and contacts must be >= 0")
        if self.achieved and self.goal_collision:
            raise ValueError("a task cannot be both achieved and in goal collision")


@runtime_checkable
class TaskExecutor(Protocol):
    """Executes tasks on a robot (in-process or through ROS)."""

    def execute(self, block: Block) -> TaskOutcome:
        """Pick ``block`` and drop it in the bin; blocks until done or failed."""
        ...

    def hold(self, duration: float) -> bool:
        """Keep the robot still for ``duration`` simulated seconds while the human moves on.

        Used when a step's goal was occupied, so the scene still evolves between decisions as
        it does in real time. Returns False on an executor fault (see ``TaskOutcome.fault``).
        """
        ...


class GoalCheck(Protocol):
    """``goal_check(block, arms) -> True`` when the grasp goal of ``block`` is occupied by one
    of the human ``arms`` (Algorithm 2's Collision_Check of the action's goal).

    The action's goal is the grasp of the block the action snaps to: the robot never goes to
    the raw action point, so that is the pose whose accessibility matters.
    """

    def __call__(self, block: Block, arms: HumanArmsState) -> bool: ...


@runtime_checkable
class TaskWorld(Protocol):
    """The scene as the task planner sees it."""

    def reset(self, seed: int) -> None:
        """Start a new episode; same seed, same block layout and human motion."""
        ...

    def remaining_blocks(self) -> tuple[Block, ...]:
        """Blocks still on the table, in ascending id order."""
        ...

    def human_arms(self) -> HumanArmsState:
        """The human's arms now."""
        ...


@dataclass(frozen=True)
class Decision:
    """The task chosen for one action (Algorithm 2, lines 4-8).

    Attributes:
        action: (2,) the clipped action in [-1, 1].
        action_xy: (2,) the action's table-plane point, metres.
        nearest: the remaining block nearest to ``action_xy`` (None when none is left).
        distance: Euclidean distance action_xy → nearest block centre (xy), metres.
    """

    action: np.ndarray
    action_xy: np.ndarray
    nearest: Block | None
    distance: float


@dataclass(frozen=True)
class StepResult:
    """One environment step of the task planner.

    Attributes:
        task_id: the assigned task's block id, -1 when none was assigned (goal occupied).
        goal_collision: the action's goal, or the assigned task's goal during execution,
            was occupied by a human arm.
        achieved: the assigned block went into the bin.
        replans, min_distance, contacts: from the executor (0 / inf / 0 when nothing ran).
        distance: action point to nearest remaining block, metres.
        reward: eq. (1).
    """

    task_id: int
    goal_collision: bool
    achieved: bool
    replans: int
    min_distance: float
    contacts: int
    distance: float
    reward: float
