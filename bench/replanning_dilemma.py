"""The replanning dilemma (paper Fig. 3): re-RRT* against fixed-frequency replanning.

Every strategy runs the same reaches: per seed, an hrc_sim World with moving Gaussian human
arms (the paper's model, with the episode mean drawn in the band between start and goal so
the arms get in the way; bit-identical for a seed, whatever the robot does) and a low reach
from a start to a goal on opposite sides of the table, both free at t = 0.

Strategies: ``re-rrt`` (replan only when one of the next m waypoints is occupied) and
``fixed-k`` for k in {1, 5, 20, 50} (replan after every k ticks of following), both as the
paper's Fig. 3 runs it (``blind-k``: its path is not checked between replans, so a low rate
is unsafe) and with our per-tick check of the next waypoint (``fixed-k``: holds instead of
sending a rejected one). The last lines name, for each, the cheapest rate with no more
contacts than re-RRT* and its replans as a multiple of re-RRT*'s (docs/replanning.md). The robot
holds while planning; the latency is charged in sim time (measured planner wall time by
default; ``--deterministic``: an iteration budget and a fixed charge).

Prints a table (replans per reach, success, goal-collision rate, planning-failure ratio,
end-effector path length and time of the successful reaches, contact events — all, and those
while the robot moved (the rest are arms walking into a holding robot) — and the smallest
separation, and the executor's retreat ticks per reach) and writes a PNG. The executor retreats
from an arm closer than its retreat margin instead of holding (beyond the paper; ``--no-retreat``
gives the paper's hold-only behaviour).

    python bench/replanning_dilemma.py                 # quick: 8 seeds
    python bench/replanning_dilemma.py --full          # 30 seeds
    python bench/replanning_dilemma.py --out out/replanning_dilemma.png
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from hrc_domain.scene import SceneConfig, default_cell
from hrc_motion.core.kinematics import solve_grasp_ik
from hrc_motion.core.robot_interface import InProcessRobot
from hrc_motion.core.stack import build_stack, make_checker, stack_config
from hrc_sim.core.human_motion import GaussianModel
from hrc_sim.core.world import World

# (executor strategy, k); "blind-k" is fixed-k as the paper's Fig. 3 runs it: its path is not
# checked between replans (ExecutorConfig.fixed_k_checks=False).
STRATEGIES: tuple[tuple[str, int], ...] = (
    ("blind-k", 1), ("blind-k", 5), ("blind-k", 20), ("blind-k", 50),
    ("fixed-k", 1), ("fixed-k", 5), ("fixed-k", 20), ("fixed-k", 50), ("re-rrt", 0))


@dataclass
class Reach:
    """One start/goal pair of a seed (joint configurations, radians)."""

    seed: int
    q_start: np.ndarray
    q_goal: np.ndarray


class MidpathGaussian(GaussianModel):
    """GaussianModel whose episode mean lies in the band the reaches cross (x 0.40..0.60 m,
    y -0.15..0.15 m); targets still N(mean, sigma^2) clipped to the workspace."""

    def _begin_episode(self, rng: np.random.Generator) -> None:
        self.mean = rng.uniform((0.40, -0.15), (0.60, 0.15))


class ContactSplittingRobot(InProcessRobot):
    """InProcessRobot that tells contacts with a moving robot from contacts with a still one.

    A contact tick counts as "while moving" when a joint moved more than 1 mrad during the
    tick; otherwise the human walked into a (practically) still robot.
    """

    def __init__(self, world) -> None:
        super().__init__(world)
        self.moving_contacts = 0
        self._was_in_contact = False

    def tick(self) -> None:
        before = self.joint_positions()
        super().tick()
        in_contact = self.world.contacts_this_step() > 0
        moving = np.max(np.abs(self.joint_positions() - before)) > 1e-3
        self.moving_contacts += int(in_contact and moving and not self._was_in_contact)
        self._was_in_contact = in_contact


def human_model(scene: SceneConfig, args) -> MidpathGaussian:
    return MidpathGaussian(scene, sigma=args.sigma, resample_period=args.resample_period,
                           speed=args.human_speed)


def key(strategy: str, k: int) -> str:
    """Command-line name of a strategy: re-rrt, fixed-1, ..., blind-1, ..."""
    return strategy if strategy == "re-rrt" else f"{strategy.split('-')[0]}-{k}"


def label(strategy: str, k: int) -> str:
    if strategy == "re-rrt":
        return "re-RRT*"
    return f"fixed k={k}" + (" blind" if strategy == "blind-k" else "")


def equal_safety_ratio(results: list[dict]) -> str:
    """The headline figure: replans of the cheapest fixed-rate setting with no more contacts
    than re-RRT*, divided by re-RRT*'s, for the blind (paper) and the checked fixed-k."""
    ours = next((r for r in results if r["strategy"] == "re-RRT*"), None)
    if ours is None:
        return ""
    lines = []
    for kind, blind in (("blind (paper's baseline)", True), ("checked", False)):
        safe = [r for r in results if r["strategy"] != "re-RRT*"
                and r["strategy"].endswith(" blind") == blind
                and r["contacts"] <= ours["contacts"]]
        if not any(r["strategy"].endswith(" blind") == blind for r in results
                   if r["strategy"] != "re-RRT*"):
            continue
        if not safe:
            lines.append(f"fixed-rate {kind}: no setting is as safe as re-RRT* "
                         f"({ours['contacts']} contacts)")
            continue
        best = min(safe, key=lambda r: r["replans_per_reach"])
        ratio = best["replans_per_reach"] / max(ours["replans_per_reach"], 1e-9)
        lines.append(f"fixed-rate {kind}: cheapest setting as safe as re-RRT* is "
                     f"{best['strategy']} with {best['replans_per_reach']:.2f} replans/reach = "
                     f"{ratio:.1f}x re-RRT*'s {ours['replans_per_reach']:.2f}")
    return "\n".join(lines)


def make_reaches(seeds, scene: SceneConfig, args) -> list[Reach]:
    """Per seed a reach across the table whose start and goal are free of the arms at t = 0."""
    checker = make_checker(stack_config(inflation=args.inflation), scene)
    reaches = []
    world = World(scene)
    try:
        for seed in seeds:
            world.reset(seed, num_blocks=0, human_motion=human_model(scene, args))
            checker.set_obstacles(world.human_arms())
            rng = np.random.default_rng(10_000 + seed)
            for _ in range(50):
                x0, x1 = rng.uniform(0.35, 0.60, 2)
                z0, z1 = rng.uniform(0.08, 0.14, 2)
                start = solve_grasp_ik((x0, -0.30, z0), yaw=0.0)
                goal = solve_grasp_ik((x1, 0.30, z1), yaw=0.0)
                if (start.success and goal.success and checker.config_valid(start.q)
                        and checker.config_valid(goal.q)):
                    reaches.append(Reach(seed, start.q, goal.q))
                    break
    finally:
        world.close()
    return reaches


def run_strategy(reaches, strategy: str, k: int, args, scene: SceneConfig) -> dict:
    """All reaches with one strategy; returns the aggregated figures."""
    world = World(scene)
    rows = []
    moving_contacts = 0
    try:
        for reach in reaches:
            world.reset(reach.seed, num_blocks=0, human_motion=human_model(scene, args))
            world.set_joint_positions(reach.q_start)
            motion = dict(strategy="fixed-k" if strategy == "blind-k" else strategy,
                          fixed_k_checks=strategy != "blind-k",
                          replan_period=max(k, 1), lookahead=args.lookahead,
                          planner=args.planner, planning_time=args.planning_time,
                          inflation=args.inflation, seed=reach.seed + 1,
                          max_duration=args.max_duration, retreat=not args.no_retreat,
                          rejoin_patience=args.rejoin_patience)
            if args.deterministic:
                motion.update(planning_iterations=args.iterations, latency_charge="fixed",
                              fixed_latency=args.fixed_latency)
            robot = ContactSplittingRobot(world)
            stack = build_stack(robot, stack_config(**motion), scene)
            rows.append(stack.executor.move_to(reach.q_goal))
            moving_contacts += robot.moving_contacts
    finally:
        world.close()
    n = len(rows)
    succeeded = [r for r in rows if r.success]
    requests = sum(r.plan_requests for r in rows)
    return {
        "strategy": label(strategy, k),
        "reaches": n,
        "replans_per_reach": sum(r.replans for r in rows) / n,
        "success": len(succeeded) / n,
        "goal_collision": sum(r.goal_collision for r in rows) / n,
        "planning_failure_ratio": sum(r.planning_failures for r in rows) / max(requests, 1),
        "ee_path_length": (float(np.mean([r.ee_path_length for r in succeeded]))
                           if succeeded else math.nan),
        "reach_time": float(np.mean([r.duration for r in succeeded])) if succeeded else math.nan,
        "contacts": sum(r.contacts for r in rows),
        "moving_contacts": moving_contacts,
        "min_distance": min(r.min_distance for r in rows),
        "retreat_ticks": sum(r.retreat_ticks for r in rows) / n,
    }


COLUMNS = (("strategy", "{:<17}"), ("reaches", "{:>7d}"), ("replans_per_reach", "{:>8.2f}"),
           ("success", "{:>7.2f}"), ("goal_collision", "{:>8.2f}"),
           ("planning_failure_ratio", "{:>8.3f}"), ("ee_path_length", "{:>8.3f}"),
           ("reach_time", "{:>7.2f}"), ("contacts", "{:>8d}"), ("moving_contacts", "{:>8d}"),
           ("min_distance", "{:>8.3f}"), ("retreat_ticks", "{:>7.1f}"))
HEADERS = ("strategy", "reaches", "replans", "success", "goal_col", "plan_fail", "ee_len_m",
           "time_s", "contacts", "moving", "min_d_m", "retreat")


def print_table(results: list[dict]) -> None:
    widths = [max(len(h), len(fmt.format(results[0][key])))
              for h, (key, fmt) in zip(HEADERS, COLUMNS)]
    print("  ".join(h.rjust(w) if i else h.ljust(w)
                    for i, (h, w) in enumerate(zip(HEADERS, widths))))
    for result in results:
        print("  ".join(fmt.format(result[key]).rjust(w) if i else fmt.format(result[key]).ljust(w)
                        for i, ((key, fmt), w) in enumerate(zip(COLUMNS, widths))))


def plot(results: list[dict], path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = [r["strategy"] for r in results]
    colors = ["tab:gray"] * (len(results) - 1) + ["tab:green"]
    panels = (("replans_per_reach", "replanning requests per reach"),
              ("success", "success rate"),
              ("planning_failure_ratio", "planning-failure ratio"),
              ("ee_path_length", "end-effector path length (m)"))
    fig, axes = plt.subplots(1, len(panels) + 1, figsize=(4 * (len(panels) + 1), 3.6))
    for ax, (key, ylabel) in zip(axes, panels):
        ax.bar(names, [r[key] for r in results], color=colors)
        ax.set_ylabel(ylabel)
        ax.tick_params(axis="x", labelrotation=45)
    axes[1].set_ylim(0, 1.05)
    x = np.arange(len(results))
    axes[-1].bar(x - 0.2, [r["contacts"] for r in results], 0.4, label="all", color="tab:red")
    axes[-1].bar(x + 0.2, [r["moving_contacts"] for r in results], 0.4,
                 label="robot moving", color="tab:orange")
    axes[-1].set_xticks(x, names, rotation=45)
    axes[-1].set_ylabel("robot-arm contact events")
    axes[-1].legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/replanning_dilemma.png"),
                        help="PNG to write (default out/replanning_dilemma.png)")
    parser.add_argument("--full", action="store_true", help="30 seeds instead of 8")
    parser.add_argument("--seeds", type=int, default=None, help="number of seeds")
    parser.add_argument("--planner", default="RRTstar")
    parser.add_argument("--planning-time", type=float, default=0.25, help="s per request")
    parser.add_argument("--deterministic", action="store_true",
                        help="iteration budget + fixed latency charge (reproducible)")
    parser.add_argument("--iterations", type=int, default=2000)
    parser.add_argument("--fixed-latency", type=float, default=0.25)
    parser.add_argument("--lookahead", type=int, default=10, help="m of re-RRT*")
    parser.add_argument("--inflation", type=float, default=0.02)
    parser.add_argument("--sigma", type=float, default=0.08, help="gaussian arm spread, m")
    parser.add_argument("--resample-period", type=float, default=1.0, help="s between targets")
    parser.add_argument("--human-speed", type=float, default=0.3, help="hand speed, m/s")
    parser.add_argument("--max-duration", type=float, default=15.0, help="s per reach")
    parser.add_argument("--rejoin-patience", type=int, default=0,
                        help="ticks re-RRT* waits for the way back after a retreat (0: replan)")
    parser.add_argument("--strategies", nargs="+", default=None, metavar="NAME",
                        choices=[key(s, k) for s, k in STRATEGIES],
                        help="run only these (re-rrt, fixed-1, fixed-5, ...); default all")
    parser.add_argument("--no-retreat", action="store_true",
                        help="hold instead of retreating from a near arm (as published)")
    args = parser.parse_args(argv)

    count = args.seeds or (30 if args.full else 8)
    scene = default_cell()
    reaches = make_reaches(range(count), scene, args)
    print(f"{len(reaches)} reaches, planner {args.planner}, "
          + ("hold only (no retreat), " if args.no_retreat else "retreat on, ")
          + (f"{args.iterations} iterations, {args.fixed_latency} s charged per request"
             if args.deterministic else f"{args.planning_time} s budget, measured latency"))
    results = []
    for strategy, k in STRATEGIES:
        if args.strategies and key(strategy, k) not in args.strategies:
            continue
        start = time.perf_counter()
        results.append(run_strategy(reaches, strategy, k, args, scene))
        print(f"  {label(strategy, k)}: {time.perf_counter() - start:.0f} s wall",
              file=sys.stderr)
    print_table(results)
    print(equal_safety_ratio(results))
    plot(results, args.out, f"Replanning dilemma: {len(reaches)} reaches, moving Gaussian arms")
    print(f"figure written to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
