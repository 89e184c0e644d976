"""A top-down picture strip of one recorded episode, drawn from a bag alone.

  python launch_scripts/hrc_strip.py BAG_DIR OUT_PNG [--panels 6] [--episode 0]

Each panel is one moment of the episode (evenly spaced over its recorded time): the table's
workspace rectangle and the bin, the blocks from ``/sim/tasks`` (grey: on the table, green:
held), the human forearm capsules and hand spheres from ``/sim/human_arms`` (red), and the
Panda's links from ``/joint_states`` through hrc_motion's forward kinematics (blue, the grasp
target as a dot). The episode's time span is taken from its StepRecords' bag timestamps (the
previous episode's last step, or the bag's start, to this episode's last step).
"""

from __future__ import annotations

import argparse
import bisect
import sys
from pathlib import Path

import numpy as np
from hrc_bag import read_messages

TOPICS = ["/joint_states", "/sim/human_arms", "/sim/tasks", "/task_planner/steps"]
ARM_JOINTS = tuple(f"panda_joint{k}" for k in range(1, 8))


def _episode_window(steps: list[tuple[int, object]], episode: int, start: int) -> tuple[int, int]:
    """(begin, end) bag nanoseconds of `episode` among (stamp, StepRecord) pairs."""
    mine = [t for t, r in steps if r.episode == episode]
    if not mine:
        raise ValueError(f"no StepRecord of episode {episode} in the bag")
    earlier = [t for t, r in steps if t < mine[0] and r.episode != episode]
    return (earlier[-1] if earlier else start), mine[-1]


def _latest(series: list[tuple[int, object]], stamp: int):
    index = bisect.bisect_right([t for t, _ in series], stamp) - 1
    return series[index][1] if index >= 0 else None


def draw_strip(bag: str | Path, out: str | Path, panels: int = 6, episode: int = 0) -> Path:
    """Write the strip PNG of `episode` of the first (strategy, model) run in `bag`; its path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from hrc_domain.scene import default_cell
    from hrc_motion.core.kinematics import GRASP_FRAME, forward_kinematics

    series: dict[str, list] = {t: [] for t in TOPICS}
    for topic, stamp, message in read_messages(bag, TOPICS):
        series[topic].append((stamp, message))
    if not series["/joint_states"]:
        raise ValueError(f"{bag} has no /joint_states")
    steps = series["/task_planner/steps"]
    first = (steps[0][1].strategy, steps[0][1].human_model) if steps else None
    steps = [(t, r) for t, r in steps if (r.strategy, r.human_model) == first]
    begin, end = _episode_window(steps, episode, series["/joint_states"][0][0])
    scene = default_cell()
    figure, axes = plt.subplots(1, panels, figsize=(2.6 * panels, 3.0), squeeze=False)
    stamps = [begin + (end - begin) * k // max(panels - 1, 1) for k in range(panels)]
    for axis, stamp in zip(axes[0], stamps):
        (x0, y0), (x1, y1) = scene.workspace_low, scene.workspace_high
        axis.add_patch(plt.Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, ls="--", lw=0.8))
        (bx, by), (sx, sy, _) = scene.bin_center, scene.bin_size
        axis.add_patch(plt.Rectangle((bx - sx / 2, by - sy / 2), sx, sy, color="0.85"))
        tasks = _latest(series["/sim/tasks"], stamp)
        for block in (tasks.objects if tasks is not None else []):
            colour = {0: "0.45", 1: "tab:green"}.get(block.state)
            if colour is not None:
                p, half = block.pose.position, scene.block_size / 2
                axis.add_patch(plt.Rectangle((p.x - half, p.y - half), 2 * half, 2 * half,
                                             color=colour))
        arms = _latest(series["/sim/human_arms"], stamp)
        for capsule in (arms.capsules if arms is not None else []):
            a, b = capsule.start, capsule.end
            if capsule.kind == 1:  # sphere
                axis.add_patch(plt.Circle((a.x, a.y), capsule.radius, color="tab:red",
                                          alpha=0.5))
            else:
                axis.plot([a.x, b.x], [a.y, b.y], color="tab:red", alpha=0.5,
                          lw=capsule.radius * 2 * 72 / 0.45 * 0.6, solid_capstyle="round")
        joints = _latest(series["/joint_states"], stamp)
        index = {name: k for k, name in enumerate(joints.name)}
        if all(name in index for name in ARM_JOINTS):
            q = np.array([joints.position[index[name]] for name in ARM_JOINTS])
            frames = forward_kinematics(q)
            chain = frames[: GRASP_FRAME + 1, :2, 3]
            axis.plot(chain[:, 0], chain[:, 1], "-o", color="tab:blue", ms=2, lw=2)
            axis.plot(*frames[GRASP_FRAME, :2, 3], "o", color="navy", ms=5)
        axis.set_title(f"t = {(stamp - begin) / 1e9:.1f} s (wall)", fontsize=8)
        axis.set_xlim(-0.2, 1.1)
        axis.set_ylim(-0.75, 0.55)
        axis.set_aspect("equal")
        axis.tick_params(labelsize=6)
    if first is not None:
        figure.suptitle(f"episode {episode}: {first[0]}, {first[1]} arms (top view, metres)",
                        fontsize=9)
    figure.tight_layout()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(out, dpi=90)
    plt.close(figure)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("bag", type=Path)
    parser.add_argument("out", type=Path)
    parser.add_argument("--panels", type=int, default=6)
    parser.add_argument("--episode", type=int, default=0)
    options = parser.parse_args(argv)
    print(draw_strip(options.bag, options.out, options.panels, options.episode))
    return 0


if __name__ == "__main__":
    sys.exit(main())
