"""Collision-check benchmark: µs per configuration, single vs batched, fast vs exact (FCL),
their agreement, and the capsules' missed pybullet mesh contacts — against the paper's 25 µs.

Configurations are scattered around the home pose (sigma 0.9 rad, clipped to the limits) with
the human's two arms (forearm capsule + hand sphere each, hrc_sim's arm model) at random hand
positions over the workspace, re-drawn every 10 configurations; the default model (inflation
0.02 m, table, bin). Both wall-clock and process CPU time are reported: the machine is
shared, so wall time carries other people's load.

    python bench/collision_check.py           # 10 000 configurations
    python bench/collision_check.py --count 2000 --no-mesh
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from hrc_domain.panda import Q_HOME, Q_MAX, Q_MIN
from hrc_domain.scene import SceneConfig, default_cell
from hrc_motion.core.collision import CollisionModel, robot_segments
from hrc_sim.core.arms import arms_state

PAPER_US = 25.0


def scenes(count: int, seed: int, scene: SceneConfig):
    """(configurations (count, 7), arms per configuration) for the benchmark."""
    rng = np.random.default_rng(seed)
    qs = np.clip(Q_HOME + rng.normal(0.0, 0.9, (count, 7)), Q_MIN, Q_MAX)
    low, high = np.asarray(scene.workspace_low), np.asarray(scene.workspace_high)
    arms = []
    for _ in range(0, count, 10):
        state = arms_state(rng.uniform(low, high, (2, 2)), scene, stamp=0.0)
        arms += [state] * 10
    return qs, arms[:count]


def timed(function, repeats: int = 1) -> tuple[float, float]:
    """(wall, cpu) seconds of ``repeats`` calls."""
    wall, cpu = time.perf_counter(), time.process_time()
    for _ in range(repeats):
        function()
    return time.perf_counter() - wall, time.process_time() - cpu


def near_contact_checks(count: int, seed: int, scene: SceneConfig) -> dict[str, int]:
    """Configurations over the whole range with an arm placed right at the robot.

    Counts pybullet URDF-mesh contacts vs capsule contacts (no inflation; a mesh contact the
    capsules miss is a false negative), and fast vs FCL disagreements of the default model
    (inflation 0.02 m) on the same configurations.
    """
    import pybullet
    import pybullet_data
    from hrc_domain.types import Capsule, CapsuleKind, Side

    client = pybullet.connect(pybullet.DIRECT)
    robot = pybullet.loadURDF(
        pybullet_data.getDataPath() + "/franka_panda/panda.urdf",
        useFixedBase=True,
        physicsClientId=client,
    )
    forearm_body = pybullet.createMultiBody(
        0,
        pybullet.createCollisionShape(
            pybullet.GEOM_CAPSULE,
            radius=scene.forearm_radius,
            height=scene.forearm_length,
            physicsClientId=client,
        ),
        physicsClientId=client,
    )
    hand_body = pybullet.createMultiBody(
        0,
        pybullet.createCollisionShape(
            pybullet.GEOM_SPHERE, radius=scene.hand_radius, physicsClientId=client
        ),
        physicsClientId=client,
    )
    model = CollisionModel(scene, inflation=0.0)
    inflated = CollisionModel(scene)
    rng = np.random.default_rng(seed)
    contacts = flagged = missed = inflated_hits = disagreements = 0
    for q in rng.uniform(Q_MIN, Q_MAX, (count, 7)):
        pybullet.resetJointStatesMultiDof(
            robot,
            [0, 1, 2, 3, 4, 5, 6, 9, 10],
            [[x] for x in q] + [[0.04], [0.04]],
            physicsClientId=client,
        )
        # the hand ~one radius off a random point of a random robot capsule
        segments = robot_segments(q)[0]
        link = rng.integers(len(segments))
        point = segments[link, 0] + rng.uniform() * (segments[link, 1] - segments[link, 0])
        direction = rng.normal(size=3)
        hand = point + direction / np.linalg.norm(direction) * (0.13 + rng.uniform(-0.04, 0.06))
        forearm = rng.normal(size=3) * np.array([1.0, 1.0, 0.3])
        forearm /= np.linalg.norm(forearm)
        wrist = hand - 0.06 * forearm
        elbow = wrist - scene.forearm_length * forearm
        rotation = np.array([-forearm[1], forearm[0], 0.0, 1.0 + forearm[2]])
        pybullet.resetBasePositionAndOrientation(
            forearm_body,
            0.5 * (elbow + wrist),
            rotation / np.linalg.norm(rotation),
            physicsClientId=client,
        )
        pybullet.resetBasePositionAndOrientation(
            hand_body, hand, (0, 0, 0, 1), physicsClientId=client
        )
        touching = any(
            point[8] < 0.0
            for body in (forearm_body, hand_body)
            for point in pybullet.getClosestPoints(robot, body, 0.0, physicsClientId=client)
        )
        arm = (
            Capsule(Side.LEFT, CapsuleKind.CYLINDER, elbow, wrist, scene.forearm_radius),
            Capsule(Side.LEFT, CapsuleKind.SPHERE, hand, hand, scene.hand_radius),
        )
        model.set_human_arms(arm)
        inflated.set_human_arms(arm)
        ours = model.min_distance(q) < 0.0
        exact = inflated.in_collision_exact(q)
        inflated_hits += exact
        disagreements += (inflated.in_collision(q) != exact) + (
            inflated.path_in_collision(q)[0] != exact
        )
        contacts += touching
        flagged += ours
        missed += touching and not ours
    pybullet.disconnect(client)
    return {
        "mesh contacts": contacts,
        "capsule contacts": flagged,
        "missed": missed,
        "in collision (FCL, inflated)": inflated_hits,
        "fast/FCL disagreements": disagreements,
    }


def best_per_config(run, count: int, repeats: int) -> tuple[float, float]:
    """(wall, cpu) seconds per configuration: the fastest of ``repeats`` passes of ``run``."""
    passes = [timed(run) for _ in range(repeats)]
    return min(p[0] for p in passes) / count, min(p[1] for p in passes) / count


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=10_000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repeats", type=int, default=3, help="timing passes (best is kept)")
    parser.add_argument("--no-mesh", action="store_true", help="skip the pybullet mesh check")
    args = parser.parse_args()
    scene = default_cell()
    model = CollisionModel(scene)
    qs, arms = scenes(args.count, args.seed, scene)
    blocks = [(arms[b], qs[b : b + 10], b) for b in range(0, args.count, 10)]

    fast, exact, batched = (np.empty(args.count, bool) for _ in range(3))

    def run_single(checker, out):
        def run():
            for state, block, begin in blocks:  # one arms state per 10 configurations
                model.set_human_arms(state)
                for offset, q in enumerate(block):
                    out[begin + offset] = checker(q)

        return run

    def run_batched(size):
        def run():
            for state, block, begin in blocks:
                model.set_human_arms(state)
                batch = np.resize(block, (size, 7))
                result = model.path_in_collision(batch)
                if size >= len(block):
                    batched[begin : begin + len(block)] = result[: len(block)]

        return run

    # set_human_arms is inside every timed pass; measure it alone to subtract it.
    arms_only = best_per_config(
        lambda: [model.set_human_arms(state) for state, _, _ in blocks], len(blocks), args.repeats
    )
    rows = []
    for name, checker, out in (
        ("single, fast (float arithmetic)", model.in_collision, fast),
        ("single, exact (python-fcl)", model.in_collision_exact, exact),
    ):
        wall, cpu = best_per_config(run_single(checker, out), len(blocks), args.repeats)
        rows.append((name, (wall - arms_only[0]) / 10, (cpu - arms_only[1]) / 10))
    for size in (1, 10, 100, 1000):
        wall, cpu = best_per_config(run_batched(size), len(blocks), args.repeats)
        rows.append(
            (
                f"batched, fast, N = {size}",
                (wall - arms_only[0]) / size,
                (cpu - arms_only[1]) / size,
            )
        )

    print(f"{args.count} configurations, {100 * exact.mean():.1f} % in collision (FCL)")
    print(f"best of {args.repeats} passes; set_human_arms time subtracted\n")
    print(f"{'check':<34} {'wall µs/config':>15} {'cpu µs/config':>14} {'cpu / 25 µs':>12}")
    print("-" * 78)
    for name, wall, cpu in rows:
        print(f"{name:<34} {wall * 1e6:>15.1f} {cpu * 1e6:>14.1f} {cpu * 1e6 / PAPER_US:>11.2f}×")
    print(
        f"\nagreement with FCL: single {np.mean(fast == exact):.4%} "
        f"({np.sum(fast != exact)} differ), batched {np.mean(batched == exact):.4%} "
        f"({np.sum(batched != exact)} differ)"
    )
    if not args.no_mesh:
        counts = near_contact_checks(args.count, args.seed, scene)
        print(f"\n{args.count} configurations over the whole range, an arm right at the robot:")
        for name, value in counts.items():
            print(f"  {name:<30} {value:>6}")


if __name__ == "__main__":
    main()
