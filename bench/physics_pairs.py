"""Kinematic vs dynamic World on the same seeds: paired per-episode differences with 95 % CIs.

    python launch_scripts/hrc_evaluate.py --mode inprocess --runs 20 --workers 2 --seed 1000 \\
        --human-models gaussian --out out/dynamic
    python launch_scripts/hrc_evaluate.py --mode inprocess --runs 20 --workers 2 --seed 1000 \\
        --human-models gaussian --param physics=kinematic --out out/kinematic
    python bench/physics_pairs.py out/dynamic/episodes.csv out/kinematic/episodes.csv

Pairs the episodes of two ``episodes.csv`` files by (strategy, human model, seed) and prints,
per strategy and over all, the mean of (kinematic - dynamic) for failures, replans, picked
(achieved) and contacts per episode with its 95 % t-interval, and the contact totals.
"""

from __future__ import annotations

import argparse
import csv
import math
from collections import defaultdict
from pathlib import Path

from scipy import stats

METRICS = (("failures", "failures"), ("replans", "replans"), ("picked", "achieved"),
           ("contacts", "contacts"))


def load(path: Path) -> dict[tuple[str, str, int], dict]:
    with path.open() as handle:
        return {(row["strategy"], row["human_model"], int(row["seed"])): row
                for row in csv.DictReader(handle)}


def interval(values: list[float]) -> tuple[float, float, float]:
    """Mean and 95 % t-interval (mean, low, high); a zero spread gives a point."""
    n = len(values)
    mean = sum(values) / n
    if n < 2:
        return mean, math.nan, math.nan
    sd = math.sqrt(sum((v - mean) ** 2 for v in values) / (n - 1))
    half = stats.t.ppf(0.975, n - 1) * sd / math.sqrt(n)
    return mean, mean - half, mean + half


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dynamic", type=Path)
    parser.add_argument("kinematic", type=Path)
    args = parser.parse_args()
    dynamic, kinematic = load(args.dynamic), load(args.kinematic)
    keys = sorted(set(dynamic) & set(kinematic))
    groups: dict[str, list] = defaultdict(list)
    for key in keys:
        groups[key[0]].append(key)
    groups["all"] = keys
    print(f"{len(keys)} paired episodes (kinematic - dynamic per episode, mean [95 % CI])")
    header = "| strategy | n | " + " | ".join(f"Δ {name}" for name, _ in METRICS)
    print(header + " | contacts dyn / kin | same outcome |")
    print("|" + "---|" * (len(METRICS) + 4))
    for name, members in groups.items():
        cells = []
        for _, column in METRICS:
            diffs = [float(kinematic[k][column]) - float(dynamic[k][column]) for k in members]
            mean, low, high = interval(diffs)
            cells.append(f"{mean:+.2f} [{low:+.2f}, {high:+.2f}]")
        contacts = (sum(int(dynamic[k]["contacts"]) for k in members),
                    sum(int(kinematic[k]["contacts"]) for k in members))
        same = sum(all(dynamic[k][c] == kinematic[k][c] for _, c in METRICS) for k in members)
        print(f"| {name} | {len(members)} | " + " | ".join(cells)
              + f" | {contacts[0]} / {contacts[1]} | {same} |")
    for label, table in (("dynamic", dynamic), ("kinematic", kinematic)):
        print(f"{label} means per episode: " + ", ".join(
            f"{name} {sum(float(table[k][c]) for k in keys) / len(keys):.2f}"
            for name, c in METRICS))


if __name__ == "__main__":
    main()
