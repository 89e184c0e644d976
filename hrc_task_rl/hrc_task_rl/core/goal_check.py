"""Goal-collision checks (Algorithm 2's ``Collision_Check``): is a block's grasp goal occupied?

Two :class:`~hrc_task_rl.core.types.GoalCheck` implementations, both functions of the block and
a ``HumanArmsState`` only, so the in-process and the ROS environments evaluate them identically:

- :class:`MotionGoalCheck` (used by the in-process and ROS envs): the pick-and-drop's own goal
  configurations for the block (hrc_motion's IK: above the block and at the grasp) tested with
  hrc_motion's collision model — the same test the re-RRT* executor applies at every tick.
- :class:`GripperColumnCheck` (dependency-free default of ``HrcEnv``): the gripper as a vertical
  capsule over the block against the inflated arm capsules.

The executor's check during execution remains the authority (``TaskOutcome.goal_collision``).
"""

from __future__ import annotations

import numpy as np
from hrc_domain.geometry import segment_distance_one as segment_segment_distance
from hrc_domain.scene import SceneConfig, default_cell
from hrc_domain.types import Block, HumanArmsState

__all__ = ["GOAL_CHECKS", "GripperColumnCheck", "MotionGoalCheck", "make_goal_check",
           "segment_segment_distance"]


class GripperColumnCheck:
    """Goal check of a top-down grasp at a table point against the human-arm capsules.

    Args:
        scene: block size (grasp height) and geometry.
        gripper_radius: radius of the gripper column, metres (Panda hand ≈ 0.2 m wide across
            its fingers' travel; 0.06 covers the closed fingers and the hand body around the axis).
        column_height: length of the column above the block's top face, metres.
        inflation: safety margin added to every arm radius, metres.
    """

    def __init__(self, scene: SceneConfig | None = None, gripper_radius: float = 0.06,
                 column_height: float = 0.25, inflation: float = 0.02) -> None:
        if gripper_radius <= 0 or column_height <= 0 or inflation < 0:
            raise ValueError("gripper_radius and column_height must be > 0, inflation >= 0")
        self.scene = scene or default_cell()
        self.gripper_radius = float(gripper_radius)
        self.column_height = float(column_height)
        self.inflation = float(inflation)

    def __call__(self, block: Block, arms: HumanArmsState) -> bool:
        """True when the grasp column over ``block`` touches an inflated arm."""
        xy = np.asarray(block.position[:2], dtype=np.float64)
        bottom = np.array([xy[0], xy[1], self.scene.block_size])
        top = bottom + np.array([0.0, 0.0, self.column_height])
        for capsule in arms.capsules:
            gap = segment_segment_distance(bottom, top, capsule.start, capsule.end)
            if gap <= self.gripper_radius + capsule.radius + self.inflation:
                return True
        return False


class MotionGoalCheck:
    """The pick-and-drop's goal configurations of a block, checked by hrc_motion's model.

    The goal configurations (IK, arm-independent) are cached per block pose, so after the first
    query of a block only the collision test runs (≈50 µs).

    Args:
        scene: geometry (table, bin, block size).
        inflation: safety margin on the arm primitives, metres (the motion stack's default).
        phases: which pick-and-drop goals must be free (default: above the block and grasp).
        cache_size: block poses whose goals are kept.
    """

    def __init__(self, scene: SceneConfig | None = None, inflation: float = 0.02,
                 phases: tuple[str, ...] = ("approach", "descend"),
                 cache_size: int = 256) -> None:
        from hrc_domain.panda import Q_HOME
        from hrc_motion.core import kernels
        from hrc_motion.core.collision import CollisionModel
        from hrc_motion.core.pick_and_drop import PickAndDrop

        # The compiled kernels its IK and collision test call are loaded now, not in the
        # first check (a ROS env's process builds no motion stack, which would load them).
        kernels.warm_up()
        self.scene = scene or default_cell()
        self.model = CollisionModel(self.scene, inflation=inflation)
        self._goals_of = PickAndDrop(executor=None, scene=self.scene).joint_goals
        self._seed = np.asarray(Q_HOME, dtype=float)
        self.phases = tuple(phases)
        self.cache_size = int(cache_size)
        self._cache: dict[tuple, np.ndarray | None] = {}

    def goal_configurations(self, block: Block) -> np.ndarray | None:
        """(len(phases), 7) goal configurations of ``block`` (radians), None if unreachable."""
        key = (block.id, *np.round(block.position, 4), round(float(block.yaw), 4))
        if key not in self._cache:
            if len(self._cache) >= self.cache_size:
                self._cache.pop(next(iter(self._cache)))
            top = np.asarray(block.position, dtype=float) + [0.0, 0.0, self.scene.block_size / 2]
            goals, _ = self._goals_of(top, float(block.yaw), self._seed,
                                      transfer="transfer" in self.phases)
            self._cache[key] = (np.array([goals[p] for p in self.phases]) if goals else None)
        return self._cache[key]

    def __call__(self, block: Block, arms: HumanArmsState) -> bool:
        """True when a goal configuration of ``block`` touches an (inflated) human arm.

        An unreachable block is not "occupied": the executor reports it as a failed task.
        """
        configurations = self.goal_configurations(block)
        if configurations is None:
            return False
        self.model.set_human_arms(arms)
        return bool(np.any(self.model.path_in_collision(configurations)))


GOAL_CHECKS = ("motion", "column")


def make_goal_check(name: str, scene: SceneConfig | None = None, inflation: float = 0.02):
    """A goal check by name: ``"motion"`` (:class:`MotionGoalCheck`) or ``"column"``."""
    if name == "motion":
        return MotionGoalCheck(scene, inflation=inflation)
    if name == "column":
        return GripperColumnCheck(scene, inflation=inflation)
    raise ValueError(f"goal_check must be one of {GOAL_CHECKS}, got {name!r}")
