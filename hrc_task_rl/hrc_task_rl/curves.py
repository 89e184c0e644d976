"""`python -m hrc_task_rl.curves EPISODES_CSV OUT_PNG`: the learning curves (paper Fig. 7).

Reads the ``episodes.csv`` a training run writes (one row per finished episode) and plots the
task failure count and the replanning requests per episode against the episode index, raw and
as a moving average. ``--baselines EVAL_CSV`` (a ``compare --csv`` file) adds each strategy's
evaluation mean as a horizontal line.
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

import numpy as np


def load_episodes(path: Path) -> dict[str, np.ndarray]:
    """Columns of an episodes CSV as float arrays, rows in training order."""
    with Path(path).open() as handle:
        rows = list(csv.DictReader(handle))
    if not rows:
        raise ValueError(f"{path} has no episodes")
    rows.sort(key=lambda r: int(r["timesteps"]))
    return {key: np.array([float(r[key]) for r in rows]) for key in rows[0]}


def moving_average(values: np.ndarray, window: int) -> np.ndarray:
    """Trailing mean over up to ``window`` values (same length as ``values``)."""
    cumulative = np.cumsum(np.insert(values, 0, 0.0))
    index = np.arange(1, len(values) + 1)
    start = np.maximum(index - window, 0)
    return (cumulative[index] - cumulative[start]) / (index - start)


def strategy_means(path: Path) -> dict[str, dict[str, float]]:
    """Per strategy of a ``compare --csv`` file: mean failures and replans per episode."""
    with Path(path).open() as handle:
        rows = list(csv.DictReader(handle))
    means: dict[str, dict[str, float]] = {}
    for name in dict.fromkeys(r["strategy"] for r in rows):
        mine = [r for r in rows if r["strategy"] == name]
        means[name] = {key: float(np.mean([float(r[key]) for r in mine]))
                       for key in ("failures", "replans")}
    return means


def plot(columns: dict[str, np.ndarray], out: Path, window: int = 20,
         baselines: dict[str, dict[str, float]] | None = None) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    episodes = np.arange(1, len(columns["failures"]) + 1)
    figure, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    for axis, key, label in ((axes[0], "failures", "task failure count"),
                             (axes[1], "replans", "replanning requests")):
        axis.plot(episodes, columns[key], color="0.75", linewidth=0.8, label="per episode")
        axis.plot(episodes, moving_average(columns[key], window), linewidth=2,
                  label=f"moving average ({window})")
        for index, (name, means) in enumerate((baselines or {}).items()):
            axis.axhline(means[key], linestyle="--", linewidth=1.2, color=f"C{index + 2}",
                         label=f"{name} (evaluation mean)")
        axis.set_xlabel("episode")
        axis.set_ylabel(label)
        axis.grid(alpha=0.3)
        axis.legend()
    figure.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(out, dpi=110)
    plt.close(figure)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="curves", description=__doc__.split("\n")[0])
    parser.add_argument("episodes_csv", type=Path)
    parser.add_argument("out_png", type=Path)
    parser.add_argument("--window", type=int, default=20)
    parser.add_argument("--baselines", type=Path, default=None,
                        help="compare --csv file: strategy means as horizontal lines")
    args = parser.parse_args(argv)
    baselines = strategy_means(args.baselines) if args.baselines else None
    plot(load_episodes(args.episodes_csv), args.out_png, args.window, baselines)
    print(f"wrote {args.out_png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
