"""Planning benchmark: OMPL planners on seeded HRC scenes with the human's arms in the way.

Each scene: a start and a goal gripper pose (pointing down) over the table or the bin, solved
by IK; one hand sits on the straight line between them (the other anywhere over the
workspace), and the straight joint-space edge start→goal is in collision, so every scene
needs a detour. Every planner gets the same scenes, a wall-clock budget and the default
collision model (inflation 0.02 m). Prints success rate and planning-time distribution.

    python bench/planning.py            # 50 scenes, the four planners, 0.5 s budget
    python bench/planning.py --scenes 200 --planners RRTstar BITstar
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from hrc_domain.scene import SceneConfig, default_cell
from hrc_motion.core.collision import CollisionModel
from hrc_motion.core.kinematics import solve_grasp_ik
from hrc_motion.core.planner import PLANNERS, Planner, PlannerConfig
from hrc_sim.core.arms import arms_state


def sample_pose(rng: np.random.Generator, scene: SceneConfig, over_bin: bool) -> np.ndarray:
    """(3,) grasp-target position: over the workspace (5–25 cm up) or above the bin."""
    if over_bin:
        x, y = np.asarray(scene.bin_center) + rng.uniform(-0.05, 0.05, 2)
        return np.array([x, y, scene.bin_size[2] + rng.uniform(0.12, 0.2)])
    low, high = np.asarray(scene.workspace_low), np.asarray(scene.workspace_high)
    return np.array([*rng.uniform(low, high), rng.uniform(0.05, 0.25)])


def sample_scene(seed: int, model: CollisionModel, scene: SceneConfig):
    """(start q, goal q, HumanArmsState) with an arm blocking the straight edge."""
    rng = np.random.default_rng(seed)
    low, high = np.asarray(scene.workspace_low), np.asarray(scene.workspace_high)
    while True:
        start_xyz = sample_pose(rng, scene, over_bin=False)
        goal_xyz = sample_pose(rng, scene, over_bin=rng.uniform() < 0.3)
        if np.linalg.norm(start_xyz[:2] - goal_xyz[:2]) < 0.25:
            continue
        start = solve_grasp_ik(start_xyz, yaw=rng.uniform(-1.5, 1.5), rng=rng)
        goal = solve_grasp_ik(goal_xyz, yaw=rng.uniform(-1.5, 1.5), rng=rng)
        if not (start.success and goal.success):
            continue
        between = start_xyz[:2] + rng.uniform(0.3, 0.7) * (goal_xyz[:2] - start_xyz[:2])
        blocking = np.clip(between + rng.normal(0.0, 0.04, 2), low, high)
        other = rng.uniform(low, high)
        hands = np.stack([blocking, other] if rng.uniform() < 0.5 else [other, blocking])
        arms = arms_state(hands, scene, stamp=0.0)
        model.set_human_arms(arms)
        if model.in_collision(start.q) or model.in_collision(goal.q):
            continue
        if model.edge_valid(start.q, goal.q, resolution=0.02):
            continue  # the arms are not in the way: not a planning problem
        return start.q, goal.q, arms


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=50)
    parser.add_argument("--planners", nargs="+", default=list(PLANNERS), choices=list(PLANNERS))
    parser.add_argument("--budget", type=float, default=0.5, help="seconds per request")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--range", type=float, default=None, help="tree step, rad")
    parser.add_argument("--goal-bias", type=float, default=None)
    args = parser.parse_args()

    scene = default_cell()
    model = CollisionModel(scene)
    scenes = [sample_scene(args.seed + i, model, scene) for i in range(args.scenes)]
    print(f"{args.scenes} scenes, budget {args.budget} s, inflation {model.inflation} m\n")
    header = (
        f"{'planner':<16} {'success':>8} {'median ms':>10} {'p90 ms':>8} {'max ms':>8} "
        f"{'plan-only median':>17} {'cpu median':>11} {'mean cost':>10} {'verified':>9}"
    )
    print(header)
    print("-" * len(header))
    for name in args.planners:
        overrides = {
            key: value
            for key, value in (("range", args.range), ("goal_bias", args.goal_bias))
            if value is not None
        }
        config = PlannerConfig(
            planner=name, time_limit=args.budget, seed=args.seed + 1, **overrides
        )
        planner = Planner(model, config)
        times, plan_only, cpu, costs, successes, verified = [], [], [], [], 0, 0
        for start, goal, arms in scenes:
            model.set_human_arms(arms)
            began, began_cpu = time.perf_counter(), time.process_time()
            plan = planner.plan(start, goal)
            times.append(time.perf_counter() - began)
            cpu.append(time.process_time() - began_cpu)
            plan_only.append(plan.planning_time - plan.simplify_time)
            if plan.success:
                successes += 1
                costs.append(plan.cost)
                verified += all(
                    model.edge_valid(a, b, resolution=0.01)
                    for a, b in zip(plan.path[:-1], plan.path[1:])
                )
        times_ms = 1e3 * np.array(times)
        print(
            f"{name:<16} {successes / len(scenes):>8.1%} {np.median(times_ms):>10.1f} "
            f"{np.percentile(times_ms, 90):>8.1f} {times_ms.max():>8.1f} "
            f"{1e3 * np.median(plan_only):>17.1f} {1e3 * np.median(cpu):>11.1f} "
            f"{np.mean(costs) if costs else float('nan'):>10.2f} {verified:>6}/{successes}"
        )
    print("\nms: wall clock per request including simplification (plan-only: without it;")
    print("cpu: process CPU time, what the request costs without other people's load);")
    print("cost: joint-space path length (rad) after simplification; verified: every segment")
    print("re-checked at 0.01 rad without the planning clearance margin. Shared machine.")


if __name__ == "__main__":
    main()
