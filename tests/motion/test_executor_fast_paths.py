"""The executor's batched per-tick check (`Executor._tick_checks`: the goal, the robot's own
configuration and the motion window in one collision call, which also yields the evasion
clearance of the robot's configuration and next waypoint) answers as the separate checks do,
on configurations near a moving human arm (both answers occur)."""

from __future__ import annotations

import numpy as np
from hrc_domain.panda import Q_MAX, Q_MIN
from hrc_domain.scene import default_cell
from hrc_motion.core.executor import ExecutorConfig
from hrc_motion.core.kinematics import solve_grasp_ik
from hrc_motion.core.robot_interface import InProcessRobot
from hrc_motion.core.stack import MotionStackConfig, build_executor
from hrc_sim.core.human_motion import ReplayModel
from hrc_sim.core.world import World

STACK = MotionStackConfig(planning_iterations=500, seed=3,
                          executor=ExecutorConfig(latency_charge="fixed"))
CLEAR = [[0.68, -0.33], [0.70, 0.34]]
NEAR = [[0.45, -0.25], [0.70, 0.34]]  # the left hand under the gripper


def test_tick_checks_answer_as_the_separate_checks():
    world = World(default_cell(), physics="kinematic")
    try:
        hands = np.array([CLEAR, NEAR, NEAR], dtype=float)
        world.reset(0, num_blocks=0, human_motion=ReplayModel([0.0, 0.6, 3.0], hands))
        q_stand = solve_grasp_ik((0.45, -0.25, 0.15), yaw=0.0).q
        world.set_joint_positions(q_stand)
        robot = InProcessRobot(world)
        executor = build_executor(robot, STACK)
        rng = np.random.default_rng(4)
        answers = set()
        for _ in range(30):
            robot.hold()
            robot.tick()
            executor._observe_arms(robot.human_arms())
            q_now = robot.joint_positions()
            for _case in range(3):
                goal = np.clip(q_stand + rng.normal(0.0, 0.3, 7), Q_MIN, Q_MAX)
                steps = rng.normal(0.0, 0.04, (rng.integers(1, 6), 7))
                window = np.clip(q_now + np.cumsum(steps, axis=0), Q_MIN, Q_MAX)
                for given in (window, None):
                    executor._evasion_memo.clear()
                    got = executor._tick_checks(goal, given)
                    want = (executor._config_valid(goal), executor._config_valid(q_now),
                            None if given is None else executor._motion_free(given))
                    assert got == want
                    answers.add(got)
                    if given is not None:
                        # The swept clearance of q_now and the next waypoint came along,
                        # the same bits as computing it.
                        rows = np.vstack([q_now, given[0]])
                        memo = [executor._evasion_memo[row.tobytes()] for row in rows]
                        assert memo == executor._swept_clearance(rows).tolist()
        assert {a[2] for a in answers} >= {True, False, None}
        assert {a[0] for a in answers} == {a[1] for a in answers} == {True, False}
    finally:
        world.close()
