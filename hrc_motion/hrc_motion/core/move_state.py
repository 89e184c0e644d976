"""The executor's book-keeping of one move or stand-by (see executor.py)."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from .robot_interface import RobotInterface


class MoveState:
    """Book-keeping of one move or stand-by (mutable; the executor's own)."""

    def __init__(
        self,
        robot: RobotInterface,
        ee_position: Callable[[np.ndarray], np.ndarray],
        q_goal: np.ndarray,
        rng: np.random.Generator,
    ) -> None:
        self.t_start = robot.now()
        self.q_goal = q_goal
        self.rng = rng
        self.retreat_ticks = 0
        # Waypoints at the head of `path` that lead back to it after a retreat.
        self.connector = 0
        self.rejoin_wait = 0  # ticks stood waiting for the way back to the plan
        self.approach_stand = 0  # ticks stood (this move / since the last retreat) not to
        # step towards the swept arms
        self.trail: list[np.ndarray] = []  # recent measured configurations, oldest first
        self.replans = self.plan_requests = self.planning_failures = 0
        self.ticks = self.hold_ticks = self.stale_ticks = self.contacts = 0
        self.min_distance = math.inf
        self.ee_length = 0.0
        self.ee_last = np.asarray(ee_position(robot.joint_positions()), dtype=float)
        self.path: np.ndarray | None = None
        self.ticks_since_plan = 0
        self.settle_ticks = 0
        self.in_contact = False
