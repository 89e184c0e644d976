"""Run whole episodes of a strategy on an HrcEnv and summarise them (evaluation, baselines)."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass

import numpy as np

from .env import HrcEnv
from .strategies import Strategy


@dataclass(frozen=True)
class EpisodeSummary:
    """One finished episode (the paper's evaluation indicators plus safety truth).

    Attributes:
        strategy, seed: what ran.
        steps, picked: steps taken, blocks put in the bin.
        failures: steps whose task was not achieved (the paper's task failure count).
        goal_collisions: failures on an occupied goal.
        replans: replanning requests over the episode.
        contacts: robot-human contacts over the episode.
        min_separation: smallest robot-human distance, metres.
        reward: undiscounted return.
        terminated: ended by picking enough blocks (False: truncated at the step limit).
        faults: executor faults (a fault truncates the episode; see HrcEnv).
        sim_time: scene seconds the episode took (``info["sim_time"]``; nan if not given).
    """

    strategy: str
    seed: int
    steps: int
    picked: int
    failures: int
    goal_collisions: int
    replans: int
    contacts: int
    min_separation: float
    reward: float
    terminated: bool
    faults: int = 0
    sim_time: float = math.nan

    def as_row(self) -> dict:
        return asdict(self)


StepHook = Callable[[int, np.ndarray, dict, float], None]


def run_episode(env: HrcEnv, strategy: Strategy, seed: int,
                on_step: StepHook | None = None) -> EpisodeSummary:
    """Run one episode of ``strategy`` on ``env`` from ``reset(seed=seed)``.

    ``on_step(step_index, action, info, reward)`` is called after every step (records).
    """
    env.reset(seed=seed)
    strategy.reset(seed)
    total, terminated, truncated, info, step = 0.0, False, False, {}, 0
    while not (terminated or truncated):
        action = strategy.act(env.planner_view())
        _, reward, terminated, truncated, info = env.step(action)
        total += float(reward)
        if on_step is not None:
            on_step(step, action, info, float(reward))
        step += 1
    return EpisodeSummary(
        strategy=strategy.name, seed=int(seed), steps=info["episode_steps"],
        picked=info["picked"], failures=info["failures"],
        goal_collisions=info["goal_collisions"], replans=info["replans_total"],
        contacts=info["contacts_total"], min_separation=float(info["min_separation"]),
        reward=total, terminated=bool(terminated), faults=int(info.get("executor_faults", 0)),
        sim_time=float(info.get("sim_time", math.nan)))


def summarise(episodes: Iterable[EpisodeSummary]) -> dict:
    """Mean and standard deviation of the indicators over episodes (one strategy)."""
    episodes = list(episodes)
    if not episodes:
        raise ValueError("no episodes to summarise")
    out: dict = {"strategy": episodes[0].strategy, "episodes": len(episodes)}
    for name in ("failures", "replans", "contacts", "picked", "steps", "reward"):
        values = np.array([getattr(e, name) for e in episodes], dtype=float)
        out[f"{name}_mean"] = float(values.mean())
        out[f"{name}_std"] = float(values.std(ddof=1)) if len(values) > 1 else 0.0
    separations = [e.min_separation for e in episodes if math.isfinite(e.min_separation)]
    out["min_separation"] = float(min(separations)) if separations else math.inf
    out["terminated_ratio"] = float(np.mean([e.terminated for e in episodes]))
    out["faulted_episodes"] = int(sum(e.faults > 0 for e in episodes))
    return out
