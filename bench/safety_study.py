"""Safety study (docs/safety.md): robot-human-arm contacts over many seeded in-process episodes.

Every (strategy, human model) cell runs the same seeds (episode k: ``--seed + k``) on the
in-process twin (hrc_sim World + hrc_motion re-RRT* executor + the task planner env). The
figures are the simulation's PyBullet truth over the WHOLE episode (hrc_sim SafetyMonitor:
every control tick, also while the robot stands by between tasks), not the executor's count:
contact events (a tick in contact after a contact-free one), contact ticks, and the smallest
robot-arm separation. Prints per cell and in total: episodes, contact events, episodes with a
contact, and the min-separation distribution over episodes (min, p1, median); writes one CSV
row per episode (appended as episodes finish, so an interrupted run keeps its rows and
``--resume`` skips them).

Motion is deterministic by default (an iteration budget and a fixed planning-latency charge,
as the ROS sync evaluation uses), so a contact found here is reproduced by its seed;
``--measured-latency`` charges the planner's wall time instead (the evaluation's default).
The (strategy, human model, seed chunk) jobs run as Ray tasks (hrc_task_rl.core.parallel):
on this machine's CPUs by default, ``--workers 1`` serially in this process, ``--ray-address``
on a cluster; rows are written in job order, so the CSV does not depend on the spread.

    python bench/safety_study.py                          # quick: 2 seeds x 4 x 2 = 16 episodes
    python bench/safety_study.py --episodes 125           # the full study: 1000 episodes
    python bench/safety_study.py --from-csv docs/results/safety_study.csv   # table only
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
import time
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "launch_scripts"))
from hrc_graph_run import DETERMINISTIC_MOTION  # noqa: E402 - the graph evaluation's settings

STRATEGIES = ("ppo", "random", "logical", "sequential")
HUMAN_MODELS = ("gaussian", "uniform")


@dataclass(frozen=True)
class EpisodeSafety:
    """Safety truth of one episode (metres, seconds of sim time)."""

    strategy: str
    human_model: str
    seed: int
    steps: int
    picked: int
    contact_events: int
    contact_ticks: int
    min_separation: float
    counted_contacts: int  # what the executor's moves counted (env info contacts_total)
    sim_seconds: float
    wall_seconds: float


def run_cell(strategy: str, human_model: str, seeds: list[int], env_kwargs: dict,
             model: str | None) -> list[dict]:
    """Episodes of one (strategy, human model) on one fresh in-process env (a Ray task), as
    :class:`EpisodeSafety` field dicts (plain data: the class lives in this script)."""
    from hrc_task_rl.core.inproc import make_inproc_env
    from hrc_task_rl.core.rollout import run_episode
    from hrc_task_rl.core.strategies import make_strategy

    env = make_inproc_env(human_model=human_model, **env_kwargs)
    world = env.world.world  # the hrc_sim World: its SafetyMonitor is the truth
    rows = []
    try:
        strategy_obj = make_strategy(strategy, env.task.actions, env.goal_check,
                                     seed=seeds[0], model=model)
        for seed in seeds:
            started = time.perf_counter()
            summary = run_episode(env, strategy_obj, seed)
            truth = world.safety
            rows.append(dict(
                strategy=strategy, human_model=human_model, seed=int(seed),
                steps=summary.steps, picked=summary.picked,
                contact_events=int(truth.contact_events), contact_ticks=int(truth.contact_ticks),
                min_separation=float(truth.min_distance), counted_contacts=summary.contacts,
                sim_seconds=float(world.time), wall_seconds=time.perf_counter() - started))
    finally:
        env.close()
    return rows


def plan_jobs(strategies, human_models, seeds, done: set, chunk: int) -> list[tuple]:
    """(strategy, human model, seeds) jobs, seed-major so a partial run covers every cell."""
    jobs = []
    for start in range(0, len(seeds), chunk):
        for human_model in human_models:
            for strategy in strategies:
                todo = [s for s in seeds[start:start + chunk]
                        if (strategy, human_model, s) not in done]
                if todo:
                    jobs.append((strategy, human_model, todo))
    return jobs


def read_csv(paths) -> list[EpisodeSafety]:
    rows = []
    types = {f.name: f.type for f in fields(EpisodeSafety)}
    cast = {"str": str, "int": int, "float": float}
    for path in paths:
        with Path(path).open() as handle:
            for row in csv.DictReader(handle):
                rows.append(EpisodeSafety(**{k: cast[types[k]](v) for k, v in row.items()}))
    return rows


class CsvSink:
    """Appends episode rows to a CSV as they finish (header written once)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        path.parent.mkdir(parents=True, exist_ok=True)
        new = not path.exists() or path.stat().st_size == 0
        self._handle = path.open("a", newline="")
        self._writer = csv.DictWriter(self._handle, [f.name for f in fields(EpisodeSafety)])
        if new:
            self._writer.writeheader()

    def write(self, rows: list[EpisodeSafety]) -> None:
        self._writer.writerows(asdict(r) for r in rows)
        self._handle.flush()

    def close(self) -> None:
        self._handle.close()


def summary_row(name: str, rows: list[EpisodeSafety]) -> dict:
    separations = np.array([r.min_separation for r in rows if math.isfinite(r.min_separation)])
    quantile = (lambda q: float(np.quantile(separations, q))) if len(separations) else (
        lambda q: math.inf)
    return {
        "cell": name, "episodes": len(rows),
        "contacts": sum(r.contact_events for r in rows),
        "contact_episodes": sum(r.contact_events > 0 for r in rows),
        "contact_ticks": sum(r.contact_ticks for r in rows),
        "counted": sum(r.counted_contacts for r in rows),
        "min": quantile(0.0), "p1": quantile(0.01), "median": quantile(0.5),
        "steps": float(np.mean([r.steps for r in rows])),
        "picked": float(np.mean([r.picked for r in rows])),
    }


def format_table(rows: list[EpisodeSafety]) -> str:
    cells = []
    for human_model in HUMAN_MODELS:
        for strategy in STRATEGIES:
            cell = [r for r in rows if r.strategy == strategy and r.human_model == human_model]
            if cell:
                cells.append(summary_row(f"{strategy}/{human_model}", cell))
    for strategy in STRATEGIES:
        cell = [r for r in rows if r.strategy == strategy]
        if cell:
            cells.append(summary_row(f"{strategy} (both)", cell))
    cells.append(summary_row("all", rows))
    header = (f"{'cell':<20}{'episodes':>9}{'contacts':>9}{'ep w/ c':>8}{'c ticks':>8}"
              f"{'exec cnt':>9}{'min [m]':>9}{'p1 [m]':>9}{'median':>9}{'steps':>7}{'picked':>7}")
    lines = [header, "-" * len(header)]
    for c in cells:
        lines.append(f"{c['cell']:<20}{c['episodes']:>9}{c['contacts']:>9}"
                     f"{c['contact_episodes']:>8}{c['contact_ticks']:>8}{c['counted']:>9}"
                     f"{c['min']:>9.4f}{c['p1']:>9.4f}{c['median']:>9.4f}{c['steps']:>7.1f}"
                     f"{c['picked']:>7.2f}")
    contact_seeds = [f"{r.strategy}/{r.human_model}/{r.seed}" for r in rows if r.contact_events]
    if contact_seeds:
        lines.append(f"episodes with a contact: {', '.join(contact_seeds[:40])}"
                     + (" ..." if len(contact_seeds) > 40 else ""))
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=2, help="seeds per (strategy, model)")
    parser.add_argument("--seed", type=int, default=5000, help="episode k uses seed + k")
    parser.add_argument("--strategies", nargs="+", choices=STRATEGIES, default=list(STRATEGIES))
    parser.add_argument("--human-models", nargs="+", choices=HUMAN_MODELS,
                        default=list(HUMAN_MODELS))
    from hrc_task_rl.compare import add_parallel_arguments, check_parallel_arguments

    add_parallel_arguments(parser)
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--model", default=None, help="PPO zip (default: the shipped policy)")
    parser.add_argument("--measured-latency", action="store_true",
                        help="charge the planner's wall time (not reproducible by seed)")
    parser.add_argument("--csv", type=Path, default=Path("out/safety_study.csv"))
    parser.add_argument("--resume", action="store_true",
                        help="keep the CSV's rows and run only the missing episodes")
    parser.add_argument("--from-csv", type=Path, nargs="+", default=None,
                        help="print the table of existing CSVs; run nothing")
    args = parser.parse_args(argv)
    if args.from_csv:
        print(format_table(read_csv(args.from_csv)))
        return 0
    if args.episodes < 1:
        parser.error("--episodes must be >= 1")
    check_parallel_arguments(parser, args)
    model = args.model
    if "ppo" in args.strategies and model is None:
        from hrc_task_rl.policies import default_policy_path

        model = str(default_policy_path())
    env_kwargs = {} if args.measured_latency else {"motion": dict(DETERMINISTIC_MOTION)}
    seeds = [args.seed + k for k in range(args.episodes)]
    previous = read_csv([args.csv]) if args.resume and args.csv.exists() else []
    if not args.resume and args.csv.exists():
        args.csv.unlink()
    done = {(r.strategy, r.human_model, r.seed) for r in previous}
    jobs = plan_jobs(args.strategies, args.human_models, seeds, done, args.chunk)
    total = sum(len(j[2]) for j in jobs)
    print(f"{total} episodes to run ({len(previous)} kept), motion "
          + ("measured latency" if args.measured_latency else f"{DETERMINISTIC_MOTION}")
          + f", {len(jobs)} job(s); rows -> {args.csv}", file=sys.stderr)
    sink = CsvSink(args.csv)
    rows = list(previous)
    started = time.perf_counter()

    def finished(_: int, batch: list[dict]) -> None:
        batch = [EpisodeSafety(**row) for row in batch]
        sink.write(batch)
        rows.extend(batch)
        contacts = sum(r.contact_events for r in rows)
        tqdm.write(f"  {len(rows) - len(previous)}/{total} episodes, {contacts} contacts, "
                   f"{time.perf_counter() - started:.0f} s", file=sys.stderr)

    from hrc_task_rl.core.parallel import map_chunks
    from tqdm import tqdm

    try:
        map_chunks(run_cell, [(s, h, todo, env_kwargs, model if s == "ppo" else None)
                              for s, h, todo in jobs],
                   workers=args.workers, address=args.ray_address,
                   progress=not args.no_progress,
                   labels=[f"{s}/{h} seeds {todo[0]}..{todo[-1]}" for s, h, todo in jobs],
                   on_result=finished)
    finally:
        sink.close()
    print(format_table(rows))
    print(f"{len(rows)} episodes; {time.perf_counter() - started:.0f} s wall; CSV {args.csv}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
