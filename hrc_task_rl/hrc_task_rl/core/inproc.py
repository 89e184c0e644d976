"""The in-process twin: HrcEnv over an hrc_sim World and the hrc_motion pick-and-drop executor.

Same core objects the ROS graph runs (the sim node wraps the World, the motion server wraps the
executor), called directly: no DDS, one process per env, for fast vectorised training.
"""

from __future__ import annotations

import copy
import logging
from collections.abc import Sequence

import numpy as np
from hrc_domain.scene import SceneConfig, load_cell
from hrc_domain.types import Block, BlockState, HumanArmsState

from .env import HrcEnv
from .goal_check import make_goal_check
from .observation import DEFAULT_HISTORY_TAU
from .task import RewardWeights
from .types import TaskOutcome

logger = logging.getLogger(__name__)


class WorldTaskView:
    """:class:`~hrc_task_rl.core.types.TaskWorld` over an hrc_sim ``World``.

    Args:
        world: the hrc_sim World (this view resets it; it never closes it).
        num_blocks: blocks per episode (paper: 12).
        human_model: "gaussian" (paper), "uniform" or "static".
        human_params: extra ``World.reset`` keywords (sigma, resample_period,
            static_positions); unset ones keep the World's defaults.
    """

    def __init__(self, world, num_blocks: int = 12, human_model: str = "gaussian",
                 human_params: dict | None = None) -> None:
        self.world = world
        self.num_blocks = int(num_blocks)
        self.human_model = human_model
        self.human_params = dict(human_params or {})

    def reset(self, seed: int) -> None:
        self.world.reset(int(seed), num_blocks=self.num_blocks, human_model=self.human_model,
                         **self.human_params)

    def remaining_blocks(self) -> tuple[Block, ...]:
        blocks = [b for b in self.world.blocks() if b.state == BlockState.ON_TABLE]
        return tuple(sorted(blocks, key=lambda b: b.id))

    def human_arms(self) -> HumanArmsState:
        return self.world.human_arms()

    def human_forecast(self) -> WorldHumanForecast:
        """The future arms of this episode from now (the oracle yardstick's input)."""
        return WorldHumanForecast(self.world)

    def close(self) -> None:
        self.world.close()


class WorldHumanForecast:
    """A ``core.oracle.HumanForecast`` from a copy of the World's human-motion model.

    The World advances its model by one control period per tick and the model never sees the
    robot, so the copy, advanced tick by tick, gives the arms the World will show at those
    ticks (checked by tests/task_rl/test_oracle.py). Offsets are rounded to whole ticks.
    """

    def __init__(self, world) -> None:
        from hrc_sim.core.arms import arms_state

        self._arms_state = arms_state
        self.world = world
        self.model = copy.deepcopy(world.human_model)
        self.start = float(world.time)
        self.hands = world.hand_positions()

    def arms_at(self, offsets: Sequence[float]) -> list[HumanArmsState]:
        world, model, hands, ticks = self.world, copy.deepcopy(self.model), self.hands, 0
        period = world.control_period
        out = []
        for offset in offsets:
            target = int(round(float(offset) / period))
            if target < ticks:
                raise ValueError(f"offsets must be ascending and >= 0, got {list(offsets)}")
            for _ in range(target - ticks):
                hands = model.advance(period)
            ticks = target
            out.append(self._arms_state(hands, world.scene, self.start + ticks * period,
                                        world.hand_offset))
        return out


class PickAndDropTaskExecutor:
    """:class:`~hrc_task_rl.core.types.TaskExecutor` over hrc_motion's ``PickAndDrop``.

    The grasp target handed to the pick-and-drop is the block's top-face centre (what an
    ExecuteTask goal carries), and its yaw aligns the fingers with the block.

    Args:
        pick_and_drop: an hrc_motion ``PickAndDrop`` whose executor drives the World's robot.
        block_size: cube edge, metres (top face = centre + size / 2).
    """

    def __init__(self, pick_and_drop, block_size: float) -> None:
        self.pick_and_drop = pick_and_drop
        self.block_size = float(block_size)
        self.errors = 0
        self.last_hold = None  # MoveResult of the latest stand-by (hold)

    def execute(self, block: Block) -> TaskOutcome:
        target = np.asarray(block.position, dtype=float) + np.array([0, 0, self.block_size / 2])
        try:
            result = self.pick_and_drop.run(block.id, target, yaw=float(block.yaw))
        except (ValueError, RuntimeError) as exc:
            # A fault inside the motion stack or the sim fails this task, loudly, instead of
            # killing a long training run; `errors` counts them, the env ends the episode.
            self.errors += 1
            logger.warning("pick-and-drop of block %d raised %s: %s", block.id,
                           type(exc).__name__, exc, exc_info=self.errors == 1)
            return TaskOutcome(achieved=False, message=f"executor error: {exc}", fault=True)
        return task_outcome(result)

    def hold(self, duration: float) -> bool:
        """Let ``duration`` seconds pass with the robot standing by: the executor's stand-by
        (hold, or retreat from an arm closer than its margin on fresh data; the same hold
        primitive its moves use). The stand-by's contacts and separation are in
        ``last_hold``; False when the motion stack or sim raised (a fault)."""
        try:
            self.last_hold = self.pick_and_drop.executor.stand_by(duration)
        except (ValueError, RuntimeError) as exc:
            self.errors += 1
            logger.warning("holding raised %s: %s", type(exc).__name__, exc)
            return False
        return True


def task_outcome(result) -> TaskOutcome:
    """hrc_motion ``TaskResult`` (or an ExecuteTask result with the same fields) → TaskOutcome."""
    achieved = bool(result.success)
    return TaskOutcome(
        achieved=achieved, goal_collision=bool(result.goal_collision) and not achieved,
        replans=int(result.replans), min_distance=float(result.min_distance),
        contacts=int(result.contacts), duration=float(result.duration),
        message=str(result.message))


def make_inproc_env(human_model: str = "gaussian", num_blocks: int = 12, num_to_pick: int = 6,
                    max_steps: int = 20, arm_marking: str = "footprint",
                    weights: dict | None = None, human_params: dict | None = None,
                    motion: dict | None = None, occupied_hold: float = 1.0,
                    goal_check: str = "motion", scene: SceneConfig | None = None,
                    physics: str = "dynamic", observation=(),
                    history_tau: float = DEFAULT_HISTORY_TAU, cell_file: str = "") -> HrcEnv:
    """Build the in-process HrcEnv (the entry point of the registered ``HrcTask*`` ids).

    Args:
        human_model, num_blocks, human_params: the episode's scene (see :class:`WorldTaskView`).
        num_to_pick, max_steps, arm_marking, occupied_hold: see :class:`HrcEnv`.
        weights: eq. (1) weights as a dict of :class:`RewardWeights` fields.
        motion: keyword arguments of the motion stack (planner name, budget, executor
            parameters), passed to ``hrc_motion``'s in-process stack builder.
        goal_check: ``"motion"`` (hrc_motion's model on the pick-and-drop goals, with the
            stack's inflation) or ``"column"`` (see :mod:`hrc_task_rl.core.goal_check`).
        scene: geometry; when None, the cell of ``cell_file`` (a cell YAML path, "" = the
            default cell: hrc_domain.scene.load_cell).
        physics: the World's fidelity, ``"dynamic"`` (PyBullet dynamics: evaluation) or
            ``"kinematic"`` (the commanded trajectory followed exactly: fast, for training).
        observation, history_tau: extra observation layers (see :class:`HrcEnv`).
    """
    from hrc_motion.core.stack import build_inprocess_stack
    from hrc_sim.core.world import World

    scene = scene or load_cell(cell_file)
    world = World(scene=scene, physics=physics)
    stack = build_inprocess_stack(world, scene=scene, **(motion or {}))
    return HrcEnv(
        goal_check=make_goal_check(goal_check, scene, stack.config.inflation),
        world=WorldTaskView(world, num_blocks, human_model, human_params),
        executor=PickAndDropTaskExecutor(stack.pick_and_drop, scene.block_size),
        scene=scene, num_to_pick=num_to_pick, max_steps=max_steps,
        weights=RewardWeights(**(weights or {})), arm_marking=arm_marking,
        occupied_hold=occupied_hold, observation=observation, history_tau=history_tau)
