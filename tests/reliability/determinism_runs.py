"""Shared settings and recorder of the determinism tests: whole episodes, every step recorded.

The motion settings are the graph evaluation's deterministic ones (``DETERMINISTIC_MOTION`` of
hrc_graph_run: an RRT* iteration budget and a fixed latency charge instead of wall-clock
planning time), so a seed fixes everything: block layout, human motion, planner samples, sim
time.
"""

from __future__ import annotations

from dataclasses import dataclass

from hrc_graph_run import DETERMINISTIC_MOTION, FAST_SIM
from hrc_task_rl.core.inproc import make_inproc_env
from hrc_task_rl.core.rollout import EpisodeSummary, run_episode
from hrc_task_rl.core.strategies import make_strategy
from hrc_task_rl.policies import default_policy_path

# Short episodes with a moving human (the uniform model reaches everywhere: replans happen).
EPISODE = {"human_model": "uniform", "num_to_pick": 2, "max_steps": 4, "occupied_hold": 1.0}
MOTION = dict(DETERMINISTIC_MOTION)
SIM_PARAMS = dict(FAST_SIM)
GROUND_TRUTH = {"/perception/human_arms": "/sim/human_arms", "/perception/tasks": "/sim/tasks"}


@dataclass(frozen=True)
class Step:
    """One env step as the evaluation sees it (StepRecord's fields); runs are compared through
    ``outcomes``."""

    step: int
    action: tuple[float, float]
    task_id: int
    goal_collision: bool
    achieved: bool
    replans: int
    min_distance: float
    contacts: int
    reward: float


def recorded_episode(env, strategy, seed: int) -> tuple[EpisodeSummary, list[Step]]:
    """Run one episode of ``strategy`` on ``env`` from ``seed``; its summary and its steps."""
    steps: list[Step] = []

    def on_step(index, action, info, reward):
        steps.append(Step(index, (float(action[0]), float(action[1])), int(info["task_id"]),
                          bool(info["goal_collision"]), bool(info["achieved"]),
                          int(info["replans"]), float(info["min_distance"]),
                          int(info["contacts"]), float(reward)))

    return run_episode(env, strategy, seed, on_step=on_step), steps


def outcomes(steps) -> list[tuple]:
    """The per-step outcomes compared between runs (Steps or StepRecords): task, achieved,
    occupied goal, replans, contacts and the reward to 1e-6. Separations are left out and the
    reward rounded because where the robot passes and a pushed block comes to rest is not
    bit-repeatable through ROS (CI once saw a block 6e-8 m apart between two runs: logical's
    action, which aims at it, and the reward's distance term 1e-9 apart; the discrete terms
    are >= 0.1, and 1e-6 of the distance term is a micrometre)."""
    return [(s.step, s.task_id, s.achieved, s.goal_collision, s.replans, s.contacts,
             round(s.reward, 6)) for s in steps]


def make_named_strategy(name: str, env, seed: int):
    """The strategy ``name`` for ``env`` (ppo: the shipped policy), as the evaluation makes it."""
    model = str(default_policy_path()) if name == "ppo" else None
    return make_strategy(name, env.task.actions, env.goal_check, seed=seed, model=model)


def inprocess_episodes(strategy_name: str, seeds: list[int]) -> list[tuple]:
    """(summary, steps) of each seed, in order, on one fresh in-process env."""
    env = make_inproc_env(motion=MOTION, **EPISODE)
    try:
        strategy = make_named_strategy(strategy_name, env, seeds[0])
        return [recorded_episode(env, strategy, seed) for seed in seeds]
    finally:
        env.close()
