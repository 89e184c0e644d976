"""Perception quality on images rendered by hrc_sim's PyBullet World (issue 6 figures).

Per scene (seeded): a World episode with 4-12 blocks and gaussian human motion advanced a random
number of ticks, one 640x480 ER_TINY_RENDERER image, then:

* markers: which blocks are unoccluded is decided by ray casts in the sim (every sample of the
  marker square and its quiet zone must hit that block's top face first) - independent of the
  perception code. Reported: detection rate of unoccluded markers, false detections (id not on
  the table or > 2 cm off), position error of the block centre (median / p95 / max), yaw error,
  ms per frame of detection + localisation, and the same errors with PnP alone (no block-top
  plane snapping) for comparison.
* arms: the sim's BODY_18 keypoints (exactly what sim_node publishes) through
  ``skeleton_to_arms``, against the sim's ground-truth capsules; plus the same with 1 cm
  Gaussian keypoint noise (a ZED 2's order of magnitude) to show the sensitivity.

* loop (``--loop``): the ROS graph in sync mode (sim_node, motion_server, task_planner) run
  twice on one seed, once on the sim's ground-truth topics and once with perception_node in the
  loop (task_planner ``source: perception``, motion_server on /perception/*); the per-step
  records (assigned task, goal collision, achieved, replans, contacts) are compared.

Run: python bench/perception_quality.py [--scenes 200] [--seed 0]   (~1-2 min for 200 scenes)
     python bench/perception_quality.py --loop [--loop-seed 7] [--num-to-pick 3]
         [--strategy logical]   (minutes)
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from hrc_domain.skeleton import LAYOUT_BODY_18
from hrc_domain.types import BlockState, Side
from hrc_perception.core.arms import ArmModelConfig, SkeletonObservation, skeleton_to_arms
from hrc_perception.core.camera import CameraModel
from hrc_perception.core.markers import BlockLocator, MarkerConfig
from hrc_sim.core.arms import body18_keypoints
from hrc_sim.core.world import World

BLOCK = 0.05
MARKER = BLOCK * 6 / 8  # the sim's black square: 6 of the 8 cells of the top face
SURFACE_TOLERANCE = 0.002  # metres: a ray must reach this close to its target on the top face


def top_face_samples(centre: np.ndarray, yaw: float, grid: int = 5) -> np.ndarray:
    """(grid*grid, 3) points 1 mm under the top face covering the marker and its quiet zone."""
    half = 0.5 * BLOCK * 7 / 8  # half-way into the outer quiet-zone cell
    u = np.linspace(-half, half, grid)
    local = np.array([(a, b) for a in u for b in u])
    c, s = np.cos(yaw), np.sin(yaw)
    xy = local @ np.array([[c, s], [-s, c]]) + centre[:2]
    return np.column_stack([xy, np.full(len(xy), centre[2] + BLOCK / 2 - 0.001)])


def inside_arm(points: np.ndarray, arms) -> np.ndarray:
    """(N,) bool: points inside a ground-truth forearm (flat-ended cylinder) or hand sphere."""
    inside = np.zeros(len(points), dtype=bool)
    for capsule in arms:
        if capsule.kind == 1:  # sphere
            inside |= np.linalg.norm(points - capsule.start, axis=1) <= capsule.radius
            continue
        axis = capsule.end - capsule.start
        length = np.linalg.norm(axis)
        t = (points - capsule.start) @ (axis / length)
        radial = np.linalg.norm(points - capsule.start - np.outer(t, axis / length), axis=1)
        inside |= (t >= 0) & (t <= length) & (radial <= capsule.radius)
    return inside


def unoccluded(world: World, camera: CameraModel, block) -> bool:
    """True when the whole marker area is in view and its lines of sight are clear.

    PyBullet rays catch the robot and other blocks (the sim's arm bodies have collision group
    0, which rays ignore), so the arms are tested on the ground-truth geometry, 2 mm steps.
    """
    samples = top_face_samples(block.position, block.yaw)
    if not np.all(camera.in_view(samples, margin_px=2.0)):
        return False
    eye = camera.position
    hits = world.pb.rayTestBatch([eye.tolist()] * len(samples), samples.tolist())
    lengths = np.linalg.norm(samples - eye, axis=1)
    reached = np.array([hit[2] for hit in hits]) * lengths
    if not np.all(reached >= lengths - SURFACE_TOLERANCE - 0.001):
        return False
    arms = world.human_arms().capsules
    steps = np.linspace(0.0, 1.0, int(lengths.max() / 0.002))[:, None]
    return not any(np.any(inside_arm(eye + steps * (sample - eye), arms)) for sample in samples)


def yaw_error(a: float, b: float) -> float:
    return float(abs((a - b + np.pi) % (2 * np.pi) - np.pi))


def run(scenes: int, seed: int) -> dict:
    rng = np.random.default_rng(seed)
    snapped = BlockLocator(MarkerConfig(marker_length=MARKER, block_size=BLOCK))
    pnp_only = BlockLocator(MarkerConfig(marker_length=MARKER, block_size=BLOCK,
                                         snap_to_table=False, max_height_error=0.2))
    arm_config = ArmModelConfig()
    stats = {k: [] for k in ("error", "yaw", "pnp_error", "ms", "arm_error", "arm_radius",
                             "noisy_hand")}
    counts = dict(unoccluded=0, detected_unoccluded=0, occluded=0, detected_occluded=0,
                  false=0, blocks=0)
    with World() as world:
        for scene in range(scenes):
            world.reset(int(seed * 100_000 + scene), num_blocks=int(rng.integers(4, 13)),
                        human_model="gaussian")
            for _ in range(int(rng.integers(0, 90))):
                world.step_control_period()
            rgb, k, world_from_camera = world.render_camera()
            camera = CameraModel(rgb.shape[1], rgb.shape[0], k, [], world_from_camera)
            bgr = np.ascontiguousarray(rgb[:, :, ::-1])
            start = time.perf_counter()
            result = snapped.process(bgr, camera)
            stats["ms"].append(1e3 * (time.perf_counter() - start))
            found = {b.id: b for b in result.blocks}
            pnp = {b.id: b for b in pnp_only.process(bgr, camera).blocks}
            truth = {b.id: b for b in world.all_blocks() if b.state == BlockState.ON_TABLE}
            counts["blocks"] += len(truth)
            for block_id, observed in found.items():
                if (block_id not in truth
                        or np.linalg.norm(observed.position - truth[block_id].position) > 0.02):
                    counts["false"] += 1
            for block_id, block in truth.items():
                visible = unoccluded(world, camera, block)
                key = "unoccluded" if visible else "occluded"
                counts[key] += 1
                if block_id in found:
                    counts["detected_" + key] += 1
                    if visible:
                        stats["error"].append(
                            np.linalg.norm(found[block_id].position - block.position))
                        stats["yaw"].append(yaw_error(found[block_id].yaw, block.yaw))
                        if block_id in pnp:
                            stats["pnp_error"].append(
                                np.linalg.norm(pnp[block_id].position - block.position))

            keypoints, confidences = body18_keypoints(world.arm_poses())
            truth_arms = {(c.side, c.kind): c for c in world.human_arms().capsules}
            for noise in (0.0, 0.01):
                noisy = keypoints + rng.normal(0.0, noise, keypoints.shape) if noise else keypoints
                observation = SkeletonObservation(world.time, LAYOUT_BODY_18, noisy, confidences)
                arms = skeleton_to_arms(observation, arm_config, np.eye(4))
                for side in Side:
                    for capsule in arms.arms[side]:
                        reference = truth_arms[(capsule.side, capsule.kind)]
                        error = max(np.linalg.norm(capsule.start - reference.start),
                                    np.linalg.norm(capsule.end - reference.end))
                        if noise:
                            if capsule.kind == 1:
                                stats["noisy_hand"].append(error)
                        else:
                            stats["arm_error"].append(error)
                            stats["arm_radius"].append(abs(capsule.radius - reference.radius))
    return {"counts": counts, **{k: np.asarray(v) for k, v in stats.items()}}


ROOT = Path(__file__).resolve().parents[1]


def run_loop(source: str, seed: int, num_to_pick: int, camera_rate: float,
             domain_id: int, strategy: str, clock_mode: str) -> list:
    """One task_planner episode in a fresh sync-mode graph; its StepRecords."""
    sys.path.insert(0, str(ROOT / "launch_scripts"))
    from hrc_graph import Graph, RosPeer

    from hrc_interfaces.msg import StepRecord, TaskObjectArray

    peer = RosPeer(domain_id, name="bench_peer")
    records = peer.collect(StepRecord, "/task_planner/steps")
    tasks = peer.collect(TaskObjectArray, f"/{source}/tasks")
    graph = Graph(Path(tempfile.mkdtemp(prefix=f"hrc_loop_{source}_")), domain_id=domain_id)
    try:
        graph.start("hrc_sim", "sim_node", params={
            "clock_mode": clock_mode, "markers_rate": 0.0, "seed": seed,
            "camera_rate": camera_rate if source == "perception" else 0.0})
        motion = {"planner": "RRTConnect", "planning_iterations": 2000,
                  "latency_charge": "fixed"}
        if source == "perception":
            graph.start("hrc_perception", "perception_node",
                        param_files=[str(ROOT / "hrc_perception/config/perception.yaml")],
                        params={"use_sim_time": True})
            graph.start("hrc_motion", "motion_server", params=motion)
        else:
            graph.start("hrc_motion", "motion_server", params=motion,
                        remaps={"/perception/human_arms": "/sim/human_arms",
                                "/perception/tasks": "/sim/tasks"})
        # The motion server rejects goals until it has a task list; perception's first one
        # comes with the first camera frame, so start the planner once lists flow. (A sync sim
        # only advances once the planner sends goals: there, start it right away.)
        if clock_mode == "realtime":
            peer.wait_for(lambda: len(tasks) >= 2, 120.0, f"/{source}/tasks")
        planner = graph.start("hrc_task_rl", "task_planner", params={
            "strategy": strategy, "episodes": 1, "seed": seed, "num_to_pick": num_to_pick,
            "max_steps": 2 * num_to_pick + 2, "source": source})
        exited = graph.wait_any_exit(timeout=1800.0)
        if exited is not planner or planner.poll() != 0:
            culprit = exited or planner
            raise RuntimeError(f"{source} run did not finish ({culprit.label}):\n"
                               f"{culprit.log_text()[-2000:]}")
        peer.wait_for(lambda: len(records) >= 1, 10.0, "step records")
        return list(records)
    finally:
        graph.stop_all()
        peer.close()


def free_domain() -> int:
    """A ROS domain in 200..232 (tests use 100..199) with no FastDDS port bound on this host."""
    ports = set()
    for table in (Path("/proc/net/udp"), Path("/proc/net/udp6")):
        if table.exists():
            for line in table.read_text().splitlines()[1:]:
                ports.add(int(line.split()[1].rsplit(":", 1)[1], 16))
    for domain in range(200, 233):
        base = 7400 + 250 * domain
        if not any(base <= port < base + 250 for port in ports):
            return domain
    raise RuntimeError("no free ROS domain in 200..232")


def loop_main(args) -> None:
    started = time.perf_counter()
    runs = {}
    for source in ("sim", "perception"):
        try:
            runs[source] = run_loop(source, args.loop_seed, args.num_to_pick, args.camera_rate,
                                    domain_id=free_domain(), strategy=args.strategy,
                                    clock_mode=args.clock)
        except (RuntimeError, AssertionError) as exc:
            print(f"{source} run FAILED: {exc}")
            runs[source] = []
    fields = ("task_id", "goal_collision", "achieved", "replans", "contacts")
    print(f"seed {args.loop_seed}, {args.strategy}, {args.num_to_pick} to pick, "
          f"camera {args.camera_rate} Hz, {args.clock} clock")
    print(f"{'step':>4}  {'ground truth':<34}  {'perception in the loop':<34}  same")
    same = 0
    length = max(len(runs["sim"]), len(runs["perception"]))
    for step in range(length):
        cells = []
        for source in ("sim", "perception"):
            r = runs[source][step] if step < len(runs[source]) else None
            cells.append("-" if r is None else
                         f"task {r.task_id:>2} coll {int(r.goal_collision)} ok {int(r.achieved)} "
                         f"rp {r.replans} ct {r.contacts}")
        a, b = (runs[s][step] if step < len(runs[s]) else None for s in ("sim", "perception"))
        equal = a is not None and b is not None and all(
            getattr(a, f) == getattr(b, f) for f in fields)
        same += equal
        print(f"{step:>4}  {cells[0]:<34}  {cells[1]:<34}  {'yes' if equal else 'NO'}")
    for source in ("sim", "perception"):
        r = runs[source]
        print(f"{source}: {len(r)} steps, {sum(x.achieved for x in r)} picked, "
              f"{sum(x.goal_collision for x in r)} goal collisions, "
              f"{sum(x.contacts for x in r)} contacts, min distance "
              f"{min((x.min_distance for x in r), default=float('nan')):.3f} m")
    print(f"identical steps: {same}/{length} ({time.perf_counter() - started:.0f} s)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--loop", action="store_true", help="perception-in-the-loop comparison")
    parser.add_argument("--loop-seed", type=int, default=7)
    parser.add_argument("--num-to-pick", type=int, default=3)
    parser.add_argument("--strategy", default="logical", help="task_planner strategy")
    parser.add_argument("--clock", default="sync", choices=("sync", "realtime"),
                        help="sim clock mode (sync: deterministic for a seed)")
    parser.add_argument("--camera-rate", type=float, default=2.0, help="Hz of sim time")
    args = parser.parse_args()
    if args.loop:
        loop_main(args)
        return
    started = time.perf_counter()
    r = run(args.scenes, args.seed)
    c = r["counts"]
    mm = 1e3
    rows = [
        ("scenes / blocks on the table", f"{args.scenes} / {c['blocks']}", ""),
        ("unoccluded markers detected",
         f"{c['detected_unoccluded']}/{c['unoccluded']} = "
         f"{100 * c['detected_unoccluded'] / max(c['unoccluded'], 1):.2f} %", ">= 99 %"),
        ("(partly) occluded markers detected",
         f"{c['detected_occluded']}/{c['occluded']}", "info"),
        ("false detections", f"{c['false']}", "0"),
        ("block position error median", f"{np.median(r['error']) * mm:.2f} mm", "<= 5 mm"),
        ("block position error p95", f"{np.percentile(r['error'], 95) * mm:.2f} mm", "<= 10 mm"),
        ("block position error max", f"{r['error'].max() * mm:.2f} mm", ""),
        ("yaw error median / p95",
         f"{np.rad2deg(np.median(r['yaw'])):.2f} / "
         f"{np.rad2deg(np.percentile(r['yaw'], 95)):.2f} deg", ""),
        ("PnP only (no plane snap) median / p95",
         f"{np.median(r['pnp_error']) * mm:.1f} / "
         f"{np.percentile(r['pnp_error'], 95) * mm:.1f} mm", "info"),
        ("ms per 640x480 frame median / p95",
         f"{np.median(r['ms']):.2f} / {np.percentile(r['ms'], 95):.2f} ms", ""),
        ("arm capsules vs sim truth, max end error",
         f"{r['arm_error'].max() * mm:.2e} mm", "<= 5 mm"),
        ("arm capsules radius difference max", f"{r['arm_radius'].max() * mm:.2e} mm", ""),
        ("hand centre error, 1 cm keypoint noise, median / p95",
         f"{np.median(r['noisy_hand']) * mm:.1f} / "
         f"{np.percentile(r['noisy_hand'], 95) * mm:.1f} mm", "info"),
    ]
    width = max(len(name) for name, _, _ in rows)
    print(f"{'metric':<{width}}  {'value':<28}  target")
    for name, value, target in rows:
        print(f"{name:<{width}}  {value:<28}  {target}")
    print(f"({time.perf_counter() - started:.0f} s)")


if __name__ == "__main__":
    main()
