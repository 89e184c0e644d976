"""SB3 training callbacks, one concern each: the paper's learning-curve metrics (Fig. 7)."""

from __future__ import annotations

import csv
import math
import time
from pathlib import Path

from stable_baselines3.common.callbacks import BaseCallback

EPISODE_FIELDS = ("timesteps", "env", "episode_seed", "steps", "picked", "failures",
                  "goal_collisions", "replans", "contacts", "min_separation", "faults", "wall_s")


def _episode_row(info: dict) -> dict:
    return {"episode_seed": info.get("episode_seed"), "steps": info["episode_steps"],
            "picked": info["picked"], "failures": info["failures"],
            "goal_collisions": info["goal_collisions"], "replans": info["replans_total"],
            "contacts": info["contacts_total"], "min_separation": info["min_separation"],
            "faults": info.get("executor_faults", 0)}


class EpisodeMetricsCallback(BaseCallback):
    """Logs per-episode task failures, replanning requests, contacts and picks.

    At every finished episode (any sub-env) the env's episode counters are added to the
    logger as ``hrc/episode_failures``, ``hrc/episode_replans``, ``hrc/episode_goal_collisions``,
    ``hrc/episode_contacts``, ``hrc/episode_picked`` and ``hrc/episode_min_separation``
    (means over the episodes finished since the last dump, i.e. per rollout in TensorBoard);
    ``hrc/episodes`` counts all episodes so far.
    """

    def __init__(self, verbose: int = 0) -> None:
        super().__init__(verbose)
        self.episodes = 0

    def _on_step(self) -> bool:
        for done, info in zip(self.locals["dones"], self.locals["infos"]):
            if not done or "failures" not in info:
                continue
            self.episodes += 1
            row = _episode_row(info)
            for name in ("failures", "replans", "goal_collisions", "contacts", "picked"):
                self.logger.record_mean(f"hrc/episode_{name}", float(row[name]))
            if math.isfinite(row["min_separation"]):
                self.logger.record_mean("hrc/episode_min_separation", row["min_separation"])
            self.logger.record("hrc/episodes", self.episodes)
        return True


class EpisodeCsvCallback(BaseCallback):
    """Appends one CSV row per finished episode (the raw data of the learning curves).

    ``wall_s`` is the wall-clock seconds since this training run started (time to a result).

    Args:
        path: CSV file; created with a header, appended to when it exists (resume; the
            existing header's columns are kept).
    """

    def __init__(self, path: str | Path, verbose: int = 0) -> None:
        super().__init__(verbose)
        self.path = Path(path)
        self._file = None
        self._writer = None
        self._start = 0.0

    def _on_training_start(self) -> None:
        self._start = time.monotonic()
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fields = EPISODE_FIELDS
        new = not self.path.exists() or self.path.stat().st_size == 0
        if not new:
            with self.path.open(newline="") as handle:
                fields = tuple(next(csv.reader(handle), EPISODE_FIELDS))
        self._file = self.path.open("a", newline="")
        self._writer = csv.DictWriter(self._file, fieldnames=fields, extrasaction="ignore")
        if new:
            self._writer.writeheader()

    def _on_step(self) -> bool:
        for index, (done, info) in enumerate(zip(self.locals["dones"], self.locals["infos"])):
            if done and "failures" in info:
                self._writer.writerow({"timesteps": self.num_timesteps, "env": index,
                                       **_episode_row(info),
                                       "wall_s": round(time.monotonic() - self._start, 1)})
                self._file.flush()
        return True

    def _on_training_end(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None


class WallClockLimitCallback(BaseCallback):
    """Stops training once ``max_seconds`` of wall time have passed since it started.

    SB3 then ends ``learn`` after the current env step, so the final model is saved as usual
    (a training budget in wall time, e.g. "PPO within 30 minutes").
    """

    def __init__(self, max_seconds: float, verbose: int = 0) -> None:
        super().__init__(verbose)
        if not (math.isfinite(max_seconds) and max_seconds > 0):
            raise ValueError(f"max_seconds must be finite and > 0, got {max_seconds}")
        self.max_seconds = float(max_seconds)
        self._start = 0.0
        self.stopped_at: int | None = None  # timesteps when the limit stopped training

    def _on_training_start(self) -> None:
        self._start = time.monotonic()

    def _on_step(self) -> bool:
        if time.monotonic() - self._start < self.max_seconds:
            return True
        self.stopped_at = self.num_timesteps
        return False
