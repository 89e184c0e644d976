"""A whole in-process episode that had a robot-arm contact (PyBullet truth), and has none now.

Seed 1019, uniform arms, the logical baseline, deterministic motion: the task planner's wait
after an occupied goal used to hold the robot in place (robot.hold + tick) while a simulated
hand, which ignores the robot, walked into it. That wait now goes through the executor's
stand-by, which retreats on fresh data (tests/motion/test_stand_by.py has the scripted scene).
"""

from __future__ import annotations

import math

import pytest
from hrc_task_rl.core.inproc import PickAndDropTaskExecutor, make_inproc_env
from hrc_task_rl.core.rollout import run_episode
from hrc_task_rl.core.strategies import make_strategy

SEED = 1019  # was 1000, 1006, 1011, 1015: later motion changes move the robot elsewhere
MOTION = {"planning_iterations": 3000, "latency_charge": "fixed"}
ENV = {"human_model": "uniform", "num_to_pick": 3, "max_steps": 6, "motion": MOTION}


class HoldInPlace(PickAndDropTaskExecutor):
    """The wait as it was: the robot re-commands where it is, whatever the arms do."""

    def hold(self, duration: float) -> bool:
        robot = self.pick_and_drop.executor.robot
        for _ in range(max(0, math.ceil(duration / robot.control_period - 1e-9))):
            robot.hold()
            robot.tick()
        return True


def episode_truth(hold_in_place: bool):
    env = make_inproc_env(**ENV)
    try:
        if hold_in_place:
            old = env.executor
            env.executor = HoldInPlace(old.pick_and_drop, old.block_size)
        strategy = make_strategy("logical", env.task.actions, env.goal_check, seed=0)
        summary = run_episode(env, strategy, SEED)
        return env.world.world.safety, summary
    finally:
        env.close()


def test_the_seed_had_a_contact_while_the_robot_held_in_place():
    truth, _ = episode_truth(hold_in_place=True)
    assert truth.contact_events >= 1 and truth.min_distance < 0.0


@pytest.mark.parametrize("strategy, human_model, seed",
                         [("logical", "uniform", 5024), ("sequential", "uniform", 5003),
                          ("random", "uniform", 12025), ("logical", "gaussian", 40015),
                          ("random", "gaussian", 50098), ("logical", "uniform", 70070)])
def test_study_episodes_where_the_robot_was_cornered_have_no_contact(strategy, human_model,
                                                                      seed):
    # bench/safety_study.py: logical/5024 (run 1) — after a failed task the robot
    # stood folded at a low grasp near its base (joint 4 at its limit) and found no accepted
    # retreat step; sequential/5003 (run 2) — holding a block at grasp height while replanning
    # the lift, each retreat step gained less than the forearm's 1 cm per tick. Both ended in
    # contact (41 and 32 ticks, down to -0.081 m). The retreat now also tries the clearance
    # gradient, shorter steps and the last move's trail, and evades the arms swept 0.3 s ahead.
    # random/12025 (run 4): waiting after an occupied goal with the gripper low near the base,
    # the greedy steps folded joint 4 onto its limit and the hand walked in (35 ticks,
    # -2.1 mm); the retreat now also tries lifting the hand (Cartesian up, through the
    # Jacobian), which clears the arms' band over the table. logical/gaussian/40015 (run on
    # 38a3b41): after a retreat the robot followed the way back to its plan at full following
    # speed straight towards the arm it had evaded; the arm came on, the robot could not stop
    # (2 ticks, -1.7 mm). It now stands while that step would bring it closer to the swept arms.
    # random/gaussian/50098 (run on 630c487): descending at full following speed past a hand,
    # the robot overshot its last checked waypoint by ~2 cm and grazed it (1 tick); it now
    # approaches waypoints near the arms' sweep at half speed (speed and separation).
    # logical/uniform/70070 (run on a368a29): a hand came on at 1 cm per tick while the robot
    # went on towards its goal (at half speed) until the goal was taken, 2 cm from the hand;
    # the retreat from there changed direction every tick, the PD-driven arm stalled, and a
    # finger grazed the hand mid-tick (1 tick). The robot now stands (hold or retreat) instead
    # of stepping towards the arms' sweep within the retreat margin, and the retreat rolls
    # each direction out from the robot's current motion.
    env = make_inproc_env(human_model=human_model, motion=MOTION)
    try:
        chosen = make_strategy(strategy, env.task.actions, env.goal_check, seed=seed)
        run_episode(env, chosen, seed)
        truth = env.world.world.safety
    finally:
        env.close()
    assert truth.contact_events == 0 and truth.min_distance > 0.0


@pytest.mark.parametrize("strategy, human_model, first, seed",
                         [("random", "gaussian", 90015, 90016),
                          ("random", "uniform", 90000, 90002)])
def test_study_chunks_where_a_rising_only_retreat_was_cornered_have_no_contact(
        strategy, human_model, first, seed):
    # bench/safety_study.py on 5c9d130, replayed as the study runs a chunk (one env, the
    # strategy seeded with the chunk's first seed): below sweep_height only retreat steps
    # raising the grasp point were allowed, and an arm coming down on the robot at grasp
    # height met it rising (90016: 54 ticks, -4.4 cm; 90002: 15 ticks, -1.1 cm). Rising steps
    # are now only preferred when they keep sweep_clearance over the horizon.
    env = make_inproc_env(human_model=human_model, motion=MOTION)
    try:
        chosen = make_strategy(strategy, env.task.actions, env.goal_check, seed=first)
        for episode_seed in range(first, seed + 1):
            run_episode(env, chosen, episode_seed)
        truth = env.world.world.safety  # the last episode's
    finally:
        env.close()
    assert truth.contact_events == 0 and truth.min_distance > 0.0


def test_with_the_stand_by_the_same_seed_has_no_contact():
    truth, summary = episode_truth(hold_in_place=False)
    assert truth.contact_events == 0 and truth.contact_ticks == 0
    assert truth.min_distance > 0.0
    assert summary.contacts == 0 and summary.steps >= 1


def test_study_episode_whose_settling_jumped_at_the_arm_has_no_contact():
    # bench/safety_study.py run 3, ppo / gaussian / 5040: with the path used up far from the
    # goal, the executor sent the goal itself as one tick's target (0.1 rad per tick, the
    # motion unchecked) and drove the gripper into a forearm. Now it goes there as a path.
    from hrc_task_rl.policies import default_policy_path

    env = make_inproc_env(human_model="gaussian", motion=MOTION)
    try:
        chosen = make_strategy("ppo", env.task.actions, env.goal_check,
                               model=str(default_policy_path()))
        run_episode(env, chosen, 5040)
        truth = env.world.world.safety
    finally:
        env.close()
    assert truth.contact_events == 0 and truth.min_distance > 0.0


def test_study_episode_retreating_ahead_of_an_arm_coming_on_has_no_contact():
    # bench/safety_study.py run on 722dc65, sequential / gaussian / 60063: standing by after
    # an occupied goal, a hand came on at 1 cm per tick; every retreat direction stayed
    # inside the arms swept 0.3 s ahead, so the scores ranked depths in that sweep, the
    # chosen direction changed every tick and the robot lost ~2 cm per tick (3 ticks,
    # -7.5 mm). The retreat now judges directions in time (the robot k ticks on against the
    # arms k ticks on) and keeps its separation (> 4.5 cm over the episode).
    env = make_inproc_env(human_model="gaussian", motion=MOTION)
    try:
        chosen = make_strategy("sequential", env.task.actions, env.goal_check, seed=60060)
        for seed in range(60060, 60064):  # the study's chunk: the env carries the robot's pose
            run_episode(env, chosen, seed)
        truth = env.world.world.safety
    finally:
        env.close()
    assert truth.contact_events == 0 and truth.min_distance > 0.0
