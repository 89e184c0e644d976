"""Wiring of the motion stack: collision model + planner + kinematics -> Executor -> PickAndDrop.

One place builds the executor the same way for the motion_server node (over `RosRobot`), the
in-process Gym env and the benches (over `InProcessRobot`):

    stack = build_inprocess_stack(world, planning_iterations=3000, latency_charge="fixed")
    result = stack.pick_and_drop.run(block.id, block_top_xyz, yaw=block.yaw)

The thin `CheckerAdapter` maps the collision model onto the executor's `CollisionChecker`
protocol; `plan_function` maps the OMPL planner onto its `PlanFunction`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np
from hrc_domain.panda import FINGER_MAX
from hrc_domain.scene import SceneConfig, default_cell
from hrc_domain.types import HumanArmsState

from . import kernels
from .collision import CollisionModel, held_block_radius
from .executor import Executor, ExecutorConfig, PlanOutcome
from .kinematics import cartesian_directions, grasp_jacobian
from .obstacles import HumanObstacles
from .pick_and_drop import PickAndDrop, PickAndDropConfig
from .planner import Planner, PlannerConfig
from .robot_interface import InProcessRobot, RobotInterface


@dataclass(frozen=True)
class MotionStackConfig:
    """Everything that parametrises the motion stack.

    Attributes:
        planner: OMPL planner name (see planner.py's table; the paper's default RRT*).
        planning_time: seconds of planning budget per request (when no iteration budget).
        planning_iterations: > 0 -> an iteration budget instead of time (deterministic runs).
        inflation: metres added to the human-arm primitives (safety margin).
        seed: planner random seed (>= 1; OMPL ignores 0), set before every request.
        executor: the executor's parameters (strategy, m, k, staleness, latency charge...).
        pick_and_drop: heights of the pick-and-drop waypoints.
    """

    planner: str = "RRTstar"
    planning_time: float = 0.5
    planning_iterations: int = 0
    inflation: float = 0.02
    seed: int = 1
    executor: ExecutorConfig = field(default_factory=ExecutorConfig)
    pick_and_drop: PickAndDropConfig = field(default_factory=PickAndDropConfig)

    def __post_init__(self) -> None:
        if self.planning_iterations < 0:
            raise ValueError(f"planning_iterations must be >= 0, got {self.planning_iterations}")
        if self.seed < 1:
            raise ValueError(f"seed must be >= 1 (OMPL ignores 0), got {self.seed}")
        if not (np.isfinite(self.planning_time) and self.planning_time > 0):
            raise ValueError(f"planning_time must be finite and > 0 s, got {self.planning_time}")


# Metres added to the held cube's enclosing sphere: the sim's grasp is a constraint of finite
# force, and the block trails the hand in the fastest moves (docs/safety.md, "Joint limits and
# the carried block").
HELD_BLOCK_SLACK = 0.02
# Hand directions (base frame) every retreat also tries: up, and up at 45 degrees each way
# (the human arms move over the table; see retreat.py).
LIFT_DIRECTIONS = np.array([[0, 0, 1], [1, 0, 1], [-1, 0, 1], [0, 1, 1], [0, -1, 1]], float)

_EXECUTOR_FIELDS = {f.name for f in fields(ExecutorConfig)}
_STACK_FIELDS = {f.name for f in fields(MotionStackConfig)} - {"executor", "pick_and_drop"}


def stack_config(**kwargs: Any) -> MotionStackConfig:
    """MotionStackConfig from flat keyword arguments (stack and executor field names mixed).

    ``stack_config(planner="RRTstar", lookahead=10, strategy="fixed-k", replan_period=5)``;
    unknown names raise ValueError listing the accepted ones.
    """
    unknown = set(kwargs) - _EXECUTOR_FIELDS - _STACK_FIELDS
    if unknown:
        raise ValueError(
            f"unknown motion parameters {sorted(unknown)}; accepted: "
            f"{sorted(_EXECUTOR_FIELDS | _STACK_FIELDS)}"
        )
    executor = ExecutorConfig(**{k: v for k, v in kwargs.items() if k in _EXECUTOR_FIELDS})
    return MotionStackConfig(
        executor=executor, **{k: v for k, v in kwargs.items() if k in _STACK_FIELDS}
    )


class CheckerAdapter:
    """The collision model seen through the executor's `CollisionChecker` protocol, plus the
    gripper state (`set_held_block`) the pick-and-drop reports to it."""

    def __init__(self, model: CollisionModel) -> None:
        self.model = model

    def set_held_block(self, block_size: float | None) -> None:
        """A cube of ``block_size`` metres is held (its enclosing sphere at the grasp target is
        checked, the finger capsules close on it), or None: nothing held, fingers open."""
        if block_size is None:
            self.model.set_held_object(None)
            self.model.set_finger_opening(FINGER_MAX)
        else:
            self.model.set_held_object(held_block_radius(block_size, HELD_BLOCK_SLACK))
            self.model.set_finger_opening(min(block_size / 2, FINGER_MAX))

    def set_obstacles(self, arms: HumanArmsState | HumanObstacles) -> None:
        self.model.set_human_arms(arms)

    def config_valid(self, q: np.ndarray, obstacles: HumanObstacles | None = None) -> bool:
        """The (7,) configuration is free (against ``obstacles``; None: the model's own);
        the batched compiled check of one configuration."""
        return not self.model.path_in_collision(q, obstacles=obstacles)[0]

    def configs_valid(self, qs: np.ndarray,
                      obstacles: HumanObstacles | None = None) -> np.ndarray:
        return ~self.model.path_in_collision(qs, obstacles=obstacles)

    def configs_valid_and_clearances(self, qs: np.ndarray, obstacles: HumanObstacles,
                                     rows: slice, other: HumanObstacles
                                     ) -> tuple[np.ndarray, np.ndarray]:
        """(`configs_valid` of the (N, 7) configurations against ``obstacles``, `clearances`
        of ``qs[rows]`` against ``other``) from one FK: the executor's per-tick checks and
        the evasion clearance of the robot's state and next waypoint in one call."""
        hits, clearance = self.model.path_in_collision_and_clearances(qs, obstacles, rows,
                                                                      other)
        return ~hits, clearance

    def distance(self, q: np.ndarray) -> float:
        """Metres from the robot (and a held block) to the nearest human primitive."""
        return self.model.min_distance(q)

    def clearances(self, qs: np.ndarray, obstacles: HumanObstacles | None = None
                   ) -> np.ndarray:
        """(N,) metres from the robot (and a held block) to the nearest human primitive
        (of ``obstacles``; None: the model's own) for (N, 7) configurations; -inf where the
        arm collides with itself (the executor's retreat must never pick such a
        configuration, and `configs_valid` does not see it)."""
        return self.model.clearances_or_self_hit(qs, obstacles)


def make_checker(
    config: MotionStackConfig | None = None, scene: SceneConfig | None = None
) -> CheckerAdapter:
    """A fresh collision checker with the stack's inflation."""
    config = config or MotionStackConfig()
    return CheckerAdapter(CollisionModel(scene or default_cell(), inflation=config.inflation))


def plan_function(planner: Planner):
    """`PlanFunction` over the OMPL planner (time or iteration budget from the config)."""

    def plan(start: np.ndarray, goal: np.ndarray) -> PlanOutcome:
        result = planner.plan(start, goal)
        return PlanOutcome(
            bool(result.success),
            np.asarray(result.path, dtype=float),
            float(result.planning_time),
            str(result.message),
        )

    return plan


def ee_position(q: np.ndarray) -> np.ndarray:
    """(3,) grasp-target position of a (7,) configuration, metres, base frame (the compiled
    FK of kernels.py: the same bits as ``forward_kinematics_batch(q)[0, GRASP_FRAME, :3, 3]``)."""
    return kernels.segments_and_grasp(q, FINGER_MAX)[1][0]


@dataclass
class MotionStack:
    """The built stack (every part exposed for tests and benches)."""

    robot: RobotInterface
    checker: CheckerAdapter
    planner: Planner
    executor: Executor
    pick_and_drop: PickAndDrop
    config: MotionStackConfig


def build_executor(
    robot: RobotInterface,
    config: MotionStackConfig | None = None,
    scene: SceneConfig | None = None,
    should_stop=None,
) -> Executor:
    """An Executor on ``robot`` with its own collision model and planner."""
    return build_stack(robot, config, scene, should_stop).executor


def build_stack(
    robot: RobotInterface,
    config: MotionStackConfig | None = None,
    scene: SceneConfig | None = None,
    should_stop=None,
) -> MotionStack:
    """Collision model, planner, executor and pick-and-drop on ``robot``."""
    config = config or MotionStackConfig()
    scene = scene or default_cell()
    kernels.warm_up()
    checker = make_checker(config, scene)
    planner = Planner(
        checker.model,
        PlannerConfig(
            planner=config.planner,
            time_limit=config.planning_time,
            iterations=config.planning_iterations or None,
            seed=config.seed,
        ),
    )
    executor = Executor(
        robot,
        checker,
        plan_function(planner),
        ee_position,
        config.executor,
        distance=checker.distance,
        should_stop=should_stop,
        clearance=checker.clearances,
        checks_and_clearance=checker.configs_valid_and_clearances,
        lift=lambda q: cartesian_directions(q, LIFT_DIRECTIONS),
        grasp_jacobian=grasp_jacobian,
    )
    pick = PickAndDrop(executor, scene, config.pick_and_drop)
    return MotionStack(robot, checker, planner, executor, pick, config)


def build_inprocess_stack(world, scene: SceneConfig | None = None, **kwargs: Any) -> MotionStack:
    """The stack over an hrc_sim World in this process (flat kwargs: see `stack_config`)."""
    return build_stack(InProcessRobot(world), stack_config(**kwargs), scene or world.scene)
