"""Evaluation metrics of the paper from per-step records (pure Python + numpy/scipy, no ROS).

A step record is anything with the StepRecord fields (the ROS message, a bag message, or a
dict). Per episode (strategy, human model, episode number):
  * failures — the task failure count: steps whose task was not achieved (goal occupied at the
    action check, goal occupied during execution, or execution failed),
  * replans — replanning requests summed over the episode,
  * contacts — robot-human contacts (simulation truth), min_distance — smallest separation
    (metres; inf when the robot never moved near an arm: StepRecords carry that as >= 1e9),
  * steps, achieved.
Summaries give mean, standard deviation and a 95 % confidence interval per (strategy, model),
and a two-sided Mann-Whitney U test of one strategy against each other one.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import asdict, dataclass

import numpy as np
from scipy import stats

EPISODE_FIELDS = ("strategy", "human_model", "episode", "seed", "steps", "achieved", "failures",
                  "replans", "contacts", "min_distance")


# StepRecord.min_distance stands for "no measurement" (infinite) with this large finite value.
FINITE_INF = 1e9


def _get(record, name):
    return record[name] if isinstance(record, dict) else getattr(record, name)


def _distance(record) -> float:
    value = float(_get(record, "min_distance"))
    return math.inf if value >= FINITE_INF else value


@dataclass(frozen=True)
class EpisodeMetrics:
    strategy: str
    human_model: str
    episode: int
    seed: int
    steps: int
    achieved: int
    failures: int
    replans: int
    contacts: int
    min_distance: float

    def as_row(self) -> dict:
        return asdict(self)


def episode_metrics(records: Iterable) -> list[EpisodeMetrics]:
    """Group step records by (strategy, human_model, episode) in first-seen order."""
    groups: dict[tuple, list] = {}
    for record in records:
        key = (_get(record, "strategy"), _get(record, "human_model"), int(_get(record, "episode")))
        groups.setdefault(key, []).append(record)
    result = []
    for (strategy, model, episode), steps in groups.items():
        achieved = sum(bool(_get(s, "achieved")) for s in steps)
        result.append(EpisodeMetrics(
            strategy=strategy, human_model=model, episode=episode,
            seed=int(_get(steps[0], "seed")), steps=len(steps), achieved=achieved,
            failures=len(steps) - achieved,
            replans=sum(int(_get(s, "replans")) for s in steps),
            contacts=sum(int(_get(s, "contacts")) for s in steps),
            min_distance=min(_distance(s) for s in steps)))
    return result


@dataclass(frozen=True)
class Summary:
    strategy: str
    human_model: str
    metric: str
    n: int
    mean: float
    std: float
    ci95_low: float
    ci95_high: float


def summarize(episodes: list[EpisodeMetrics], metric: str) -> list[Summary]:
    """Mean, sample std and t-based 95 % CI of `metric` per (strategy, human model)."""
    groups: dict[tuple, list[float]] = {}
    for ep in episodes:
        groups.setdefault((ep.strategy, ep.human_model), []).append(float(getattr(ep, metric)))
    out = []
    for (strategy, model), values in groups.items():
        array = np.asarray(values)
        n = len(array)
        mean = float(array.mean())
        std = float(array.std(ddof=1)) if n > 1 else 0.0
        half = float(stats.t.ppf(0.975, n - 1) * std / math.sqrt(n)) if n > 1 else math.nan
        out.append(Summary(strategy, model, metric, n, mean, std, mean - half, mean + half))
    return out


@dataclass(frozen=True)
class Comparison:
    human_model: str
    metric: str
    strategy: str
    baseline: str
    u_statistic: float
    p_value: float


def compare(episodes: list[EpisodeMetrics], metric: str, strategy: str) -> list[Comparison]:
    """Two-sided Mann-Whitney U of `strategy` vs every other strategy, per human model."""
    by_key: dict[tuple, list[float]] = {}
    for ep in episodes:
        by_key.setdefault((ep.human_model, ep.strategy), []).append(float(getattr(ep, metric)))
    out = []
    for model in sorted({m for m, _ in by_key}):
        ours = by_key.get((model, strategy))
        if not ours:
            continue
        for (other_model, other), values in sorted(by_key.items()):
            if other_model != model or other == strategy:
                continue
            if len(set(ours) | set(values)) == 1:  # all equal: no evidence either way
                u, p = len(ours) * len(values) / 2.0, 1.0
            else:
                u, p = stats.mannwhitneyu(ours, values, alternative="two-sided")
            out.append(Comparison(model, metric, strategy, other, float(u), float(p)))
    return out
