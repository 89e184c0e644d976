"""The task-planning environment (gymnasium API) over injected collaborators."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from hrc_domain.scene import SceneConfig, default_cell
from hrc_domain.types import Block

from .goal_check import GripperColumnCheck
from .grid import ActionMap, WorkspaceGrid
from .lookahead import preview_step
from .observation import DEFAULT_HISTORY_TAU, ExtraLayers
from .seeds import TRAIN_SEED_START
from .strategies import PlannerView
from .task import PickTask, RewardWeights
from .types import GoalCheck, StepResult, TaskExecutor, TaskWorld

SEED_LIMIT = 2**31 - 1


class HrcEnv(gym.Env):
    """Choose which block the Panda picks next while a human's arms move over the table.

    Description:
        The RL task planner of the paper (Algorithm 2). Each step the agent names a point on
        the table; the remaining block nearest to it becomes the task unless that block's grasp
        goal is occupied by a human arm (``goal_check``: then nothing is executed and the robot
        holds ``occupied_hold`` seconds); the task is then picked and dropped in the bin by the
        re-RRT* executor, which counts its replanning requests and may still fail on a goal
        that an arm moves into during the task. The env holds no robot or
        scene itself: it is handed a ``world`` (blocks, arms, reset by seed), an ``executor``
        (one pick-and-drop → outcome) and a ``goal_check``, so the same class runs in-process
        (hrc_sim World + hrc_motion executor, see :mod:`hrc_task_rl.core.inproc`) and over ROS
        (:mod:`hrc_task_rl.ros.ros_env`).

    Action space:
        ``Box(-1, 1, (2,), float32)``: a point on the table, linearly mapped onto the workspace
        rectangle (index 0 → x, 1 → y; -1 → ``workspace_low``, +1 → ``workspace_high``).
        Values outside [-1, 1] are clipped; non-finite values raise ValueError.

    Observation space:
        ``Box(-1, 1, (3, 10, 10), float32)``, the paper's feature grid over the workspace
        (row = x cell, column = y cell, see :mod:`hrc_task_rl.core.grid`):
        layer 0 is +1 where a remaining block's centre lies, layer 1 / 2 is -1 in the cells
        the left / right human arm covers (``arm_marking``), 0 elsewhere. With
        ``observation`` naming extra layers the shape is ``(3 + len(observation), 10, 10)``,
        the extra layers stacked after the paper's three in the order given
        (:mod:`hrc_task_rl.core.observation`: meaning, units, how each is computed).

    Rewards:
        Eq. (1): ``α0·achieved − α1·goal_collision − α2·replans − α3·distance`` with distance
        the metres from the action point to the nearest remaining block; defaults and their
        reasons in :class:`~hrc_task_rl.core.task.RewardWeights`.

    Starting state:
        ``world.reset(seed)``: a seeded block layout (default 12 blocks) and human-arm motion.
        ``reset(seed=s)`` uses ``s``; later ``reset()`` calls draw the episode seed from the
        env's generator, so a seeded env yields a reproducible sequence of episodes; drawn
        seeds are >= ``core.seeds.TRAIN_SEED_START`` (below it: the evaluation seed sets).

    Episode end:
        terminated when ``num_to_pick`` blocks are in the bin (paper: 6 of 12) or none is left;
        truncated after ``max_steps`` steps, or at once when the executor reports a fault (an
        error inside the motion stack or sim: its state is not trusted until the next reset).

    Info (every step): ``task_id`` (-1 when the goal was occupied and nothing ran),
        ``goal_collision``, ``achieved``, ``replans``, ``min_distance`` (metres), ``contacts``,
        ``distance``, and the episode counters ``episode_steps``, ``picked``, ``failures``
        (steps not achieved: the paper's task failure count), ``goal_collisions``,
        ``replans_total``, ``contacts_total``, ``min_separation``; plus ``episode_seed``,
        ``executor_fault`` (this step), ``executor_faults`` (this episode) and ``sim_time``
        (seconds of scene time since the reset, from the human arms' stamps: the time the
        episode has taken so far).

    Args:
        world: the :class:`~hrc_task_rl.core.types.TaskWorld`.
        executor: the :class:`~hrc_task_rl.core.types.TaskExecutor`.
        goal_check: ``(block, arms) -> occupied``; default a
            :class:`~hrc_task_rl.core.goal_check.GripperColumnCheck` (the in-process and ROS
            factories pass hrc_motion's collision model, see ``goal_check.MotionGoalCheck``).
        scene: workspace geometry (default ``default_cell()``).
        num_to_pick: blocks to pick per episode.
        max_steps: step limit per episode.
        weights: eq. (1) weights.
        arm_marking: ``"footprint"`` or ``"hand"``.
        occupied_hold: simulated seconds the robot holds when a step's goal is occupied (by
            the pre-check or the executor), so the human moves on before the next decision.
        observation: names of extra observation layers (``"verdict"``, ``"history"``,
            ``"steps_left"``; a tuple or a comma-separated string); empty: the paper's grid.
        history_tau: decay time constant of the ``"history"`` layer, seconds.
    """

    metadata = {"render_modes": []}

    def __init__(self, world: TaskWorld, executor: TaskExecutor,
                 goal_check: GoalCheck | None = None, scene: SceneConfig | None = None,
                 num_to_pick: int = 6, max_steps: int = 20,
                 weights: RewardWeights | None = None, arm_marking: str = "footprint",
                 occupied_hold: float = 1.0, observation=(),
                 history_tau: float = DEFAULT_HISTORY_TAU) -> None:
        super().__init__()
        if occupied_hold < 0 or not np.isfinite(occupied_hold):
            raise ValueError(f"occupied_hold must be finite and >= 0, got {occupied_hold}")
        self.scene = scene or default_cell()
        self.world = world
        self.executor = executor
        self.goal_check = goal_check or GripperColumnCheck(self.scene)
        self.grid = WorkspaceGrid(self.scene, arm_marking=arm_marking)
        self.task = PickTask(ActionMap(self.scene), num_to_pick=num_to_pick,
                             max_steps=max_steps, weights=weights)
        self.occupied_hold = float(occupied_hold)
        self.extra_layers = ExtraLayers(self.grid, observation, self.goal_check, max_steps,
                                        history_tau)
        rows, cols = self.grid.shape[1:]
        self.observation_space = spaces.Box(
            -1.0, 1.0, (self.grid.shape[0] + len(self.extra_layers), rows, cols),
            dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)
        self.episode_seed: int | None = None
        self.last_result: StepResult | None = None
        self.faults = 0
        self._start_stamp = 0.0

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        if seed is not None and not 0 <= seed <= SEED_LIMIT:
            raise ValueError(f"seed must be in [0, {SEED_LIMIT}], got {seed}")
        super().reset(seed=seed)
        self.episode_seed = (int(seed) if seed is not None
                             else int(self.np_random.integers(TRAIN_SEED_START, SEED_LIMIT)))
        self.world.reset(self.episode_seed)
        self.task.start()
        self.last_result = None
        self.faults = 0
        arms = self.world.human_arms()
        self._start_stamp = float(arms.stamp)
        self.extra_layers.reset(arms)
        return self._observe(arms), self._info(None, arms)

    def step(self, action):
        if self.episode_seed is None:
            raise RuntimeError("call reset() before step()")
        decision = self.task.decide(action, self._tasks())
        occupied = (decision.nearest is not None
                    and bool(self.goal_check(decision.nearest, self.world.human_arms())))
        fault = False
        if occupied or decision.nearest is None:
            fault = self.executor.hold(self.occupied_hold) is False
            outcome = None
        else:
            outcome = self.executor.execute(decision.nearest)
            fault = outcome.fault
            if outcome.goal_collision:
                # The executor found the goal occupied (it may fail at once): hold as for an
                # occupied pre-check, so the next decision sees the human moved on.
                fault = self.executor.hold(self.occupied_hold) is False
        result = self.task.score(decision, occupied, outcome)
        self.last_result = result
        self.faults += int(fault)
        terminated = self.task.terminated(len(self._tasks()))
        # A faulted executor cannot be trusted until the next reset: end the episode here.
        truncated = not terminated and (self.task.truncated() or fault)
        arms = self.world.human_arms()
        self.extra_layers.update(arms)
        info = self._info(result, arms)
        info["executor_fault"] = fault
        return self._observe(arms), result.reward, terminated, truncated, info

    def close(self) -> None:
        """Close the collaborators that own resources (a World's PyBullet client, ...)."""
        for part in (self.executor, self.world):
            close = getattr(part, "close", None)
            if callable(close):
                close()

    def planner_view(self) -> PlannerView:
        """What a strategy needs for the next decision (observation, blocks, arms; and the
        future arms and a one-step lookahead when the world is a twin that offers
        ``human_forecast()``, for the oracle yardsticks only)."""
        arms = self.world.human_arms()
        forecast = getattr(self.world, "human_forecast", None)
        if not callable(forecast):
            return PlannerView(self._observe(arms), self._tasks(), arms)
        return PlannerView(self._observe(arms), self._tasks(), arms, forecast(),
                           preview=lambda action: preview_step(self, action))

    def sim_time(self) -> float:
        """Scene seconds since the episode's reset (the clock of ``info["sim_time"]``)."""
        return self._elapsed(self.world.human_arms())

    def _elapsed(self, arms) -> float:
        return float(arms.stamp) - self._start_stamp

    def _tasks(self) -> tuple[Block, ...]:
        """The remaining blocks the robot may be sent to: those whose centre lies in the
        table workspace (where the action points and the grid looks). A block pushed out of
        it (the robot knocks one now and then) is lost to the episode like one in the bin:
        the pick-and-drop rejects it, and a strategy aiming at it would fail every step after
        (docs/safety.md, "Blocks, not only arms")."""
        return tuple(b for b in self.world.remaining_blocks()
                     if self.scene.in_workspace(b.position[:2]))

    def _observe(self, arms) -> np.ndarray:
        tasks = self._tasks()
        grid = self.grid.encode(tasks, arms)
        if not len(self.extra_layers):
            return grid
        return np.concatenate(
            [grid, self.extra_layers.encode(tasks, arms, self.task.stats.steps)])

    def _info(self, result: StepResult | None, arms) -> dict:
        info = self.task.info(result)
        info["episode_seed"] = self.episode_seed
        info["executor_faults"] = self.faults
        info["sim_time"] = self._elapsed(arms)
        return info
