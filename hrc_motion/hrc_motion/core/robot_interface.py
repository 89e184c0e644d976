"""The small robot interface the executor drives, and its in-process implementation.

The executor (re-RRT*, Algorithm 1) only ever talks to a `RobotInterface`: read the joint
state and the latest human-arm observation, send one position waypoint per control tick (or
hold), advance one control period, and open/close the gripper. Two implementations exist:

- `InProcessRobot` (this module): calls an hrc_sim `World` directly — one `tick()` is one
  `World.step()` of one control period. Used by the in-process Gym env and the benches.
- `hrc_motion.ros.ros_robot.RosRobot`: the same protocol over `/joint_states`,
  `/arm_controller/joint_trajectory`, `/gripper/command` and a HumanArms topic.

Time is the robot's clock (sim time for both implementations): seconds.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
from hrc_domain.panda import Q_MAX, Q_MIN
from hrc_domain.types import HumanArmsState


def hold_configuration(measured: np.ndarray) -> np.ndarray:
    """The configuration to hold at: the measured one, clipped to the official joint limits.

    Position control can leave a joint a fraction of a milliradian past its limit
    (docs/safety.md); commanding that measured value back is rejected by the controller.
    """
    return np.clip(np.asarray(measured, dtype=float), Q_MIN, Q_MAX)

@dataclass(frozen=True)
class GripperOutcome:
    """Answer of a gripper command.

    Attributes:
        success: the command was executed.
        holding: a block is held after the command.
        held_id: id of the held block, -1 when none.
        message: human-readable detail (why it failed).
    """

    success: bool
    holding: bool
    held_id: int = -1
    message: str = ""


@dataclass(frozen=True)
class SafetySample:
    """Robot–human safety truth over the last control tick.

    Attributes:
        min_distance: smallest robot-to-human-arm separation during the tick, metres
            (inf when no arm is near).
        in_contact: the robot touched a human arm during the tick.
    """

    min_distance: float
    in_contact: bool


@runtime_checkable
class RobotInterface(Protocol):
    """What the executor needs from a robot (simulated or real)."""

    @property
    def control_period(self) -> float:
        """Seconds between two control ticks."""
        ...

    def now(self) -> float:
        """Current robot time, seconds (sim time)."""
        ...

    def joint_positions(self) -> np.ndarray:
        """(7,) measured arm joint positions, radians."""
        ...

    def human_arms(self) -> HumanArmsState | None:
        """Latest human-arm observation (its stamp on the `now()` clock), None if none yet."""
        ...

    def send(self, q_target: np.ndarray) -> None:
        """Command the (7,) waypoint to be reached by the end of the next control tick."""
        ...

    def hold(self) -> None:
        """Command the robot to stay where it is during the next control tick."""
        ...

    def forget_command(self) -> None:
        """Forget the last waypoint, so the next `hold` holds the measured configuration
        (called at the start of every move: the world may have been reset since)."""
        ...

    def tick(self) -> None:
        """Advance (in-process) or wait for (ROS) one control period."""
        ...

    def tick_safety(self) -> SafetySample | None:
        """Safety truth of the last tick, or None when the robot cannot measure it."""
        ...

    def gripper(self, close: bool, width: float = 0.0) -> GripperOutcome:
        """Close (grasp) or open (release, to `width` metres; 0 = fully open) the gripper."""
        ...


class InProcessRobot:
    """`RobotInterface` over an hrc_sim `World` in this process.

    A waypoint becomes a one-point trajectory reaching it after one control period
    (`World.follow_waypoint`: `follow_trajectory`'s one-waypoint case), exactly what the sim
    node does with the JointTrajectory the ROS robot publishes, so both paths move the
    simulated arm identically. Holding re-sends
    the last commanded waypoint (the controller's desired position), so a hold never pulls
    the arm back to a lagging measured position.

    Args:
        world: an hrc_sim `World` (owns its pybullet client), already `reset`. The robot
            never resets it.
        gripper_ticks: control ticks the robot holds after a gripper command so the fingers
            move (the grasp/release itself is immediate in the World).
    """

    def __init__(self, world, gripper_ticks: int = 0) -> None:
        if gripper_ticks < 0:
            raise ValueError(f"gripper_ticks must be >= 0, got {gripper_ticks}")
        self._world = world
        self._gripper_ticks = int(gripper_ticks)
        self._last_safety: SafetySample | None = None
        self._last_command: np.ndarray | None = None
        self._command_time = 0.0

    @property
    def world(self):
        """The wrapped hrc_sim World."""
        return self._world

    @property
    def control_period(self) -> float:
        return float(self._world.control_period)

    def now(self) -> float:
        return float(self._world.time)

    def joint_positions(self) -> np.ndarray:
        return np.asarray(self._world.joint_positions(), dtype=float)

    def human_arms(self) -> HumanArmsState | None:
        return self._world.human_arms()

    def send(self, q_target: np.ndarray) -> None:
        self._last_command = np.asarray(q_target, dtype=float).reshape(7).copy()
        self._command_time = self.now()
        self._world.follow_waypoint(self.control_period, self._last_command)

    def hold(self) -> None:
        if self._last_command is not None and self.now() < self._command_time:
            self._last_command = None  # the world was reset since: hold where the arm is
        self.send(hold_configuration(self.joint_positions()) if self._last_command is None
                  else self._last_command)

    def forget_command(self) -> None:
        self._last_command = None

    def tick(self) -> None:
        self._world.step_control_period()
        self._last_safety = SafetySample(
            float(self._world.min_human_distance()), self._world.contacts_this_step() > 0
        )

    def tick_safety(self) -> SafetySample | None:
        return self._last_safety

    def gripper(self, close: bool, width: float = 0.0) -> GripperOutcome:
        if close:
            held = self._world.gripper_close()
            message = "" if held is not None else "no block at the grasp target"
        else:
            self._world.gripper_open(width)
            held, message = self._world.held_block(), ""
        for _ in range(self._gripper_ticks):
            self.hold()
            self.tick()
        return GripperOutcome(True, held is not None, -1 if held is None else int(held), message)
