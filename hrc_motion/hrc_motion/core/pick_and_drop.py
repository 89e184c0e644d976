"""Pick-and-drop of one task (block): every move through the re-RRT* executor.

Phases (the ExecuteTask feedback strings): ``approach`` (grasp target above the block) ->
``descend`` (to the grasp height) -> ``grasp`` (close the gripper) -> ``lift`` (back above the
block) -> ``transfer`` (over the bin) -> ``release`` (open: the block drops in) -> ``done``.
The joint goals come from `solve_grasp_ik` (gripper pointing down) and are all solved before
the robot moves, so an unreachable target fails before anything happens. Replans, planning
failures, path length, contacts and duration are summed over the moves.

On a failed move after the grasp the robot comes to rest (`Executor.come_to_rest`, which
still retreats from an arm) and then opens the gripper where it stands, so the next task never
starts with a block stuck in the hand and the block is put down, not thrown; a failed grasp
opens the gripper again as well.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from hrc_domain.scene import SceneConfig, default_cell

from .executor import Executor, MoveResult
from .kinematics import grasp_pose, solve_grasp_ik

PHASES: tuple[str, ...] = ("approach", "descend", "grasp", "lift", "transfer", "release", "done")


@dataclass(frozen=True)
class PickAndDropConfig:
    """Cartesian layout of a pick-and-drop, metres (grasp-target positions, base frame).

    Attributes:
        approach_height: height of the approach/lift point above the block top.
        grasp_depth: how far below the block top the grasp target goes (half the block
            edge puts the fingers around the block's centre).
        transfer_height: z of the grasp target over the bin centre when releasing.
        max_target_height: targets (block tops) higher than this above the table are rejected.
    """

    approach_height: float = 0.12
    grasp_depth: float = 0.025
    transfer_height: float = 0.30
    max_target_height: float = 0.20

    def __post_init__(self) -> None:
        for name in ("approach_height", "grasp_depth", "transfer_height", "max_target_height"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name} must be finite and >= 0, got {value}")


@dataclass(frozen=True)
class TaskResult:
    """Outcome of one pick-and-drop (the fields of the ExecuteTask result, plus detail).

    Attributes:
        task_id: the block id.
        success: the block was released over the bin.
        goal_collision: a move failed because its goal configuration was occupied.
        replans: replanning requests summed over all moves.
        planning_failures: planning requests that returned no path, summed.
        ee_path_length: end-effector path length, metres, summed.
        duration: robot time of the whole task, seconds.
        min_distance: smallest robot-human separation, metres (inf if never measured).
        contacts: robot-human contact events, summed.
        failed_phase: the phase that failed ("" on success).
        message: what happened, human readable.
        moves: the per-move results, in phase order.
    """

    task_id: int
    success: bool
    goal_collision: bool
    replans: int
    planning_failures: int
    ee_path_length: float
    duration: float
    min_distance: float
    contacts: int
    failed_phase: str
    message: str
    moves: tuple[MoveResult, ...] = field(default_factory=tuple)


class PickAndDrop:
    """Runs one pick-and-drop task on an executor.

    Args:
        executor: the re-RRT* / fixed-k executor (owns the robot interface).
        scene: table workspace and bin geometry.
        config: heights of the Cartesian waypoints.
        ik: grasp IK, ``ik(position (3,), yaw, q_seed) -> IKResult`` (kinematics.solve_grasp_ik).
    """

    def __init__(
        self,
        executor: Executor,
        scene: SceneConfig | None = None,
        config: PickAndDropConfig | None = None,
        ik: Callable = solve_grasp_ik,
    ) -> None:
        self.executor = executor
        self.scene = scene or default_cell()
        self.config = config or PickAndDropConfig()
        self.ik = ik

    # ------------------------------------------------------------------ validation
    def target_error(self, target) -> str:
        """Why the (3,) block-top target (metres, base frame) is not acceptable; "" if it is."""
        target = np.asarray(target, dtype=float)
        if target.shape != (3,):
            return f"target must have 3 coordinates, got shape {target.shape}"
        if not np.all(np.isfinite(target)):
            return "target contains NaN or inf"
        if not self.scene.in_workspace(target[:2]):
            return (
                f"target ({target[0]:.3f}, {target[1]:.3f}) is outside the table workspace "
                f"{self.scene.workspace_low}..{self.scene.workspace_high}"
            )
        if not (0.0 <= target[2] <= self.config.max_target_height):
            return (
                f"target height {target[2]:.3f} m is outside "
                f"0..{self.config.max_target_height} m above the table"
            )
        return ""

    def joint_goals(
        self, target, yaw: float | None = None, q_start: np.ndarray | None = None,
        transfer: bool = True,
    ) -> tuple[dict[str, np.ndarray], str]:
        """IK for the approach, grasp and transfer configurations of a block-top target.

        Returns (goals by phase name, "") or ({}, reason) when the target is invalid or IK
        fails. ``yaw`` (radians) aligns the fingers with the block faces (any of a cube's four
        equivalent yaws, nearest the current hand yaw first). ``transfer`` False: the block's
        own goals only (approach, descend, lift), without the one over the bin.
        """
        error = self.target_error(target)
        if error:
            return {}, error
        cfg = self.config
        target = np.asarray(target, dtype=float)
        above = target + np.array([0.0, 0.0, cfg.approach_height])
        grasp = target - np.array([0.0, 0.0, cfg.grasp_depth])
        bin_top = self.scene.bin_size[2]
        over_bin = np.array([*self.scene.bin_center, bin_top + cfg.transfer_height])
        q_above, reason = self._solve(above, yaw, q_start, "above the block")
        if q_above is None:
            return {}, reason
        q_grasp, reason = self._solve(grasp, yaw, q_above, "grasp")
        if q_grasp is None:
            return {}, reason
        if not transfer:
            return {"approach": q_above, "descend": q_grasp, "lift": q_above}, ""
        q_bin, reason = self._solve(over_bin, None, q_above, "over the bin")
        if q_bin is None:
            return {}, reason
        return {"approach": q_above, "descend": q_grasp, "lift": q_above, "transfer": q_bin}, ""

    def _solve(self, position, yaw, seed, what) -> tuple[np.ndarray | None, str]:
        """IK for one pose; of a cube's four equivalent yaws the one nearest the seed's hand
        yaw is tried first (least wrist rotation), the others only if it fails."""
        candidates: list[float | None] = [None]
        if yaw is not None:
            candidates = [yaw + k * math.pi / 2 for k in range(4)]
            if seed is not None:
                hand_x = grasp_pose(seed)[:3, 0]
                current = math.atan2(hand_x[1], hand_x[0])
                candidates.sort(key=lambda c: abs(math.remainder(c - current, 2 * math.pi)))
        for candidate in candidates:
            result = self.ik(position, yaw=candidate, q_seed=seed)
            if result.success:
                return np.asarray(result.q, dtype=float), ""
        return None, f"IK failed for the {what} pose at {np.round(position, 3).tolist()}"

    # ------------------------------------------------------------------ execution
    def run(
        self,
        task_id: int,
        target,
        yaw: float | None = None,
        on_phase: Callable[[str, int], None] | None = None,
    ) -> TaskResult:
        """Pick the block whose top centre is ``target`` (3,) and drop it in the bin.

        ``on_phase(phase, replans_so_far)`` is called when each phase starts (feedback).
        """
        robot = self.executor.robot
        t_start = robot.now()
        moves: list[MoveResult] = []
        self._carry(False)  # a task starts with an empty gripper

        def finish(success, phase, message, goal_collision=False) -> TaskResult:
            if on_phase is not None and success:
                on_phase("done", sum(m.replans for m in moves))
            return TaskResult(
                task_id=int(task_id),
                success=success,
                goal_collision=goal_collision,
                replans=sum(m.replans for m in moves),
                planning_failures=sum(m.planning_failures for m in moves),
                ee_path_length=sum(m.ee_path_length for m in moves),
                duration=robot.now() - t_start,
                min_distance=min((m.min_distance for m in moves), default=math.inf),
                contacts=sum(m.contacts for m in moves),
                failed_phase="" if success else phase,
                message=message,
                moves=tuple(moves),
            )

        goals, reason = self.joint_goals(target, yaw, robot.joint_positions())
        if not goals:
            return finish(False, "approach", reason)
        holding = False
        for phase in PHASES[:-1]:
            if on_phase is not None:
                on_phase(phase, sum(m.replans for m in moves))
            if phase in ("grasp", "release"):
                outcome = robot.gripper(close=(phase == "grasp"))
                holding = outcome.holding
                self._carry(holding)
                if not outcome.success or (phase == "grasp" and not outcome.holding):
                    return self._abort(
                        finish,
                        moves,
                        phase,
                        holding,
                        f"{phase} failed: {outcome.message or 'no block held'}",
                    )
                continue
            move = self.executor.move_to(goals[phase])
            moves.append(move)
            if not move.success:
                return self._abort(
                    finish, moves, phase, holding, f"{phase}: {move.message}",
                    move.goal_collision
                )
        return finish(True, "done", f"block {task_id} dropped in the bin")

    def _carry(self, holding: bool) -> None:
        """Tell the collision checker (if it models the gripper) whether a block is held."""
        set_held_block = getattr(self.executor.checker, "set_held_block", None)
        if set_held_block is not None:
            set_held_block(self.scene.block_size if holding else None)

    def _abort(self, finish, moves, phase, holding, message, goal_collision=False
               ) -> TaskResult:
        if holding:
            moves.append(self.executor.come_to_rest())  # its ticks count for safety
        if holding or phase == "grasp":
            # Open after a failed grasp too: the fingers closed on nothing, and the next
            # task's descent with closed fingers pushed its block away.
            self.executor.robot.gripper(close=False)
        self._carry(False)
        return finish(False, phase, message, goal_collision)
