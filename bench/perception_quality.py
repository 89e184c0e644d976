"""Perception quality on images rendered by hrc_sim's PyBullet World (docs/perception.md).

Per scene (seeded): a World episode with 4-12 blocks and gaussian human motion advanced a random
number of ticks, one 640x480 ER_TINY_RENDERER image, then:

* markers: which blocks are unoccluded is decided by ray casts in the sim (every sample of the
  marker square and its quiet zone must hit that block's top face first) - independent of the
  perception code. Reported: detection rate of unoccluded markers, false detections (id not on
  the table or > 2 cm off), position error of the block centre (median / p95 / max), yaw error,
  ms per frame of detection + localisation, and the same errors with PnP alone (no block-top
  plane snapping) for comparison.
* image conditions: every scene is rendered once and each condition of ``CONDITIONS`` (motion
  and defocus blur of several sizes and directions, JPEG, Gaussian sensor noise, low light,
  combinations; hrc_perception.core.degrade, seeded by the scene) is applied to the same image;
  one table row per condition on the same occlusion truth: detection rate of unoccluded markers,
  false detections, position error median / p95 / max, yaw error, wall and CPU ms per frame
  (CPU time counts OpenCV's worker threads too, and is less disturbed by other processes; the
  machine's load average is printed with the table).
* ``--set NAME=VALUE``: a MarkerConfig field of the locator under test; ``--against
  NAME=VALUE``: a second locator (the first's fields plus these) timed on every frame in turn
  with the first, so both see the same load; per condition both medians and the median of the
  per-frame CPU ratios. ``--against-commit REV``: the same with the default locator of
  hrc_perception as of git revision REV (its package extracted to a temporary directory and
  imported under another name), to time code against code.
* arms: the sim's BODY_18 keypoints (exactly what sim_node publishes) through
  ``skeleton_to_arms``, against the sim's ground-truth capsules; plus the same with 1 cm
  Gaussian keypoint noise (a ZED 2's order of magnitude) to show the sensitivity.

* loop (``--loop``): the ROS graph in sync mode (sim_node, motion_server, task_planner) run
  twice on one seed, once on the sim's ground-truth topics and once with perception_node in the
  loop (task_planner ``source: perception``, motion_server on /perception/*); the per-step
  records (assigned task, goal collision, achieved, replans, contacts) are compared.

Run: python bench/perception_quality.py [--scenes 200] [--seed 0] [--conditions TEXT]
         [--set NAME=VALUE ...] [--against NAME=VALUE ...] [--against-commit REV]
         (~3 min for 200 scenes)
     python bench/perception_quality.py --loop [--loop-seed 7] [--num-to-pick 3]
         [--strategy logical]   (minutes)
"""

from __future__ import annotations

import argparse
import importlib
import io
import os
import subprocess
import sys
import tarfile
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from hrc_domain.skeleton import LAYOUT_BODY_18
from hrc_domain.types import BlockState, Side
from hrc_perception.core.arms import ArmModelConfig, SkeletonObservation, skeleton_to_arms
from hrc_perception.core.camera import CameraModel
from hrc_perception.core.degrade import (
    Condition,
    DefocusBlur,
    GaussianNoise,
    Jpeg,
    LowLight,
    MotionBlur,
)
from hrc_perception.core.markers import BlockLocator, MarkerConfig
from hrc_sim.core.arms import body18_keypoints
from hrc_sim.core.world import World

BLOCK = 0.05
MARKER = BLOCK * 6 / 8  # the sim's black square: 6 of the 8 cells of the top face
FALSE_DISTANCE = 0.02  # metres: a located block farther than this from its truth is false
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


@dataclass
class Scene:
    """One rendered frame with its truth: blocks on the table and which of them are unoccluded."""

    seed: int
    bgr: np.ndarray
    camera: CameraModel
    truth: dict  # id -> BlockState of blocks on the table
    unoccluded: frozenset


def render_scenes(scenes: int, seed: int) -> tuple[list[Scene], dict]:
    """Render the scenes once (with occlusion truth) and measure the arm model on them."""
    rng = np.random.default_rng(seed)
    arm_config = ArmModelConfig()
    arm_stats = {k: [] for k in ("arm_error", "arm_radius", "noisy_hand")}
    rendered = []
    with World() as world:
        for scene in range(scenes):
            scene_seed = int(seed * 100_000 + scene)
            world.reset(scene_seed, num_blocks=int(rng.integers(4, 13)), human_model="gaussian")
            for _ in range(int(rng.integers(0, 90))):
                world.step_control_period()
            rgb, k, world_from_camera = world.render_camera()
            camera = CameraModel(rgb.shape[1], rgb.shape[0], k, [], world_from_camera)
            truth = {b.id: b for b in world.all_blocks() if b.state == BlockState.ON_TABLE}
            visible = frozenset(i for i, b in truth.items() if unoccluded(world, camera, b))
            rendered.append(Scene(scene_seed, np.ascontiguousarray(rgb[:, :, ::-1]), camera,
                                  truth, visible))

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
                                arm_stats["noisy_hand"].append(error)
                        else:
                            arm_stats["arm_error"].append(error)
                            arm_stats["arm_radius"].append(abs(capsule.radius - reference.radius))
    return rendered, {k: np.asarray(v) for k, v in arm_stats.items()}


def evaluate(scenes: list[Scene], locator: BlockLocator, condition: Condition) -> dict:
    """Markers found by ``locator`` on every scene degraded by ``condition``, against truth."""
    stats = {k: [] for k in ("error", "yaw", "ms", "cpu_ms")}
    counts = dict(unoccluded=0, detected_unoccluded=0, occluded=0, detected_occluded=0,
                  false=0, blocks=0)
    for scene in scenes:
        image = condition.apply(scene.bgr, scene.seed)
        start, cpu = time.perf_counter(), time.process_time()
        result = locator.process(image, scene.camera)
        stats["ms"].append(1e3 * (time.perf_counter() - start))
        stats["cpu_ms"].append(1e3 * (time.process_time() - cpu))
        found = {b.id: b for b in result.blocks}
        counts["blocks"] += len(scene.truth)
        for block_id, observed in found.items():
            if (block_id not in scene.truth or np.linalg.norm(
                    observed.position - scene.truth[block_id].position) > FALSE_DISTANCE):
                counts["false"] += 1
        for block_id, block in scene.truth.items():
            key = "unoccluded" if block_id in scene.unoccluded else "occluded"
            counts[key] += 1
            if block_id in found:
                counts["detected_" + key] += 1
                if key == "unoccluded":
                    stats["error"].append(np.linalg.norm(found[block_id].position
                                                         - block.position))
                    stats["yaw"].append(yaw_error(found[block_id].yaw, block.yaw))
    return {"counts": counts, **{k: np.asarray(v) for k, v in stats.items()}}


CONDITIONS = (
    Condition("clean"),
    Condition("motion 3 px 0°", (MotionBlur(3, 0),)),
    Condition("motion 5 px 0°", (MotionBlur(5, 0),)),
    Condition("motion 5 px 45°", (MotionBlur(5, 45),)),
    Condition("motion 5 px 90°", (MotionBlur(5, 90),)),
    Condition("motion 9 px 0°", (MotionBlur(9, 0),)),
    Condition("motion 9 px 60°", (MotionBlur(9, 60),)),
    Condition("defocus 3 px", (DefocusBlur(3),)),
    Condition("defocus 5 px", (DefocusBlur(5),)),
    Condition("defocus 9 px", (DefocusBlur(9),)),
    Condition("JPEG q50", (Jpeg(50),)),
    Condition("JPEG q20", (Jpeg(20),)),
    Condition("JPEG q10", (Jpeg(10),)),
    Condition("noise σ5", (GaussianNoise(5),)),
    Condition("noise σ10", (GaussianNoise(10),)),
    Condition("noise σ20", (GaussianNoise(20),)),
    Condition("low light ×0.3", (LowLight(0.3),)),
    Condition("low light ×0.15", (LowLight(0.15, photons=150),)),
    Condition("motion 5 px + noise σ5 + JPEG q50",
              (MotionBlur(5, 30), GaussianNoise(5), Jpeg(50))),
    Condition("defocus 5 px + low light ×0.3 + JPEG q30",
              (DefocusBlur(5), LowLight(0.3), Jpeg(30))),
    Condition("motion 9 px + noise σ10 + JPEG q20",
              (MotionBlur(9, 120), GaussianNoise(10), Jpeg(20))),
)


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


def marker_overrides(settings: list[str]) -> dict:
    """MarkerConfig keyword arguments from NAME=VALUE strings (numbers, true / false)."""
    fields = MarkerConfig.__dataclass_fields__
    overrides = {}
    for setting in settings:
        name, _, value = setting.partition("=")
        if name not in fields or not value:
            raise SystemExit(f"--set {setting}: expected NAME=VALUE with NAME one of "
                             f"{', '.join(sorted(fields))}")
        overrides[name] = (value.lower() == "true" if value.lower() in ("true", "false")
                           else float(value) if fields[name].type in ("float", "int")
                           else value)
    return overrides


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--conditions", default="",
                        help="only the image conditions whose name contains this text")
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                        help="a MarkerConfig field of the locator under test (repeatable), "
                             "e.g. sharpen_amount=0")
    parser.add_argument("--against", action="append", default=[], metavar="NAME=VALUE",
                        help="also time the locator with these MarkerConfig fields (repeatable) "
                             "frame by frame against the one under test, in turn")
    parser.add_argument("--against-commit", metavar="REV",
                        help="also time the default locator of hrc_perception at this git "
                             "revision frame by frame against the one under test")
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
    scenes, arms = render_scenes(args.scenes, args.seed)
    rendered = time.perf_counter() - started
    locator = BlockLocator(MarkerConfig(marker_length=MARKER, block_size=BLOCK,
                                        **marker_overrides(args.set)))
    pnp_only = BlockLocator(MarkerConfig(marker_length=MARKER, block_size=BLOCK,
                                         snap_to_table=False, max_height_error=0.2))
    clean = evaluate(scenes, locator, CONDITIONS[0])
    pnp = evaluate(scenes, pnp_only, CONDITIONS[0])
    c = clean["counts"]
    mm = 1e3
    rows = [
        ("scenes / blocks on the table", f"{args.scenes} / {c['blocks']}", ""),
        ("unoccluded markers detected",
         f"{c['detected_unoccluded']}/{c['unoccluded']} = "
         f"{100 * c['detected_unoccluded'] / max(c['unoccluded'], 1):.2f} %", ">= 99 %"),
        ("(partly) occluded markers detected",
         f"{c['detected_occluded']}/{c['occluded']}", "info"),
        ("false detections", f"{c['false']}", "0"),
        ("block position error median", f"{np.median(clean['error']) * mm:.2f} mm", "<= 5 mm"),
        ("block position error p95", f"{np.percentile(clean['error'], 95) * mm:.2f} mm",
         "<= 10 mm"),
        ("block position error max", f"{clean['error'].max() * mm:.2f} mm", ""),
        ("yaw error median / p95",
         f"{np.rad2deg(np.median(clean['yaw'])):.2f} / "
         f"{np.rad2deg(np.percentile(clean['yaw'], 95)):.2f} deg", ""),
        ("PnP only (no plane snap) median / p95",
         f"{np.median(pnp['error']) * mm:.1f} / "
         f"{np.percentile(pnp['error'], 95) * mm:.1f} mm", "info"),
        ("ms per 640x480 frame median / p95",
         f"{np.median(clean['ms']):.2f} / {np.percentile(clean['ms'], 95):.2f} ms", ""),
        ("arm capsules vs sim truth, max end error",
         f"{arms['arm_error'].max() * mm:.2e} mm", "<= 5 mm"),
        ("arm capsules radius difference max", f"{arms['arm_radius'].max() * mm:.2e} mm", ""),
        ("hand centre error, 1 cm keypoint noise, median / p95",
         f"{np.median(arms['noisy_hand']) * mm:.1f} / "
         f"{np.percentile(arms['noisy_hand'], 95) * mm:.1f} mm", "info"),
    ]
    width = max(len(name) for name, _, _ in rows)
    print(f"{'metric':<{width}}  {'value':<28}  target")
    for name, value, target in rows:
        print(f"{name:<{width}}  {value:<28}  {target}")
    print(f"(rendering and occlusion truth {rendered:.0f} s)")
    print()
    load = os.getloadavg()[0]
    conditions = [c for c in CONDITIONS if args.conditions in c.name]
    print(condition_table(scenes, locator, conditions))
    if args.against:
        other = BlockLocator(MarkerConfig(marker_length=MARKER, block_size=BLOCK,
                                          **marker_overrides(args.set + args.against)))
        print()
        print(paired_timing(scenes, locator, other, " ".join(args.against), conditions))
    if args.against_commit:
        other, name = locator_at_commit(args.against_commit)
        print()
        print(paired_timing(scenes, locator, other, name, conditions))
    print(f"({time.perf_counter() - started:.0f} s; 1-minute load average {load:.1f} before "
          f"the table, {os.getloadavg()[0]:.1f} after, {os.cpu_count()} CPUs)")


def locator_at_commit(revision: str):
    """(the default BlockLocator of hrc_perception at git ``revision``, "commit <sha>"): the
    package extracted from git into a temporary directory, imported as hrc_perception_<sha>."""
    sha = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", revision],
                         capture_output=True, text=True, check=True).stdout.strip()
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", sha,
                              "hrc_perception/hrc_perception"],
                             capture_output=True, check=True).stdout
    target = Path(tempfile.mkdtemp(prefix="hrc_perception_"))
    with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
        tar.extractall(target, filter="data")
    name = f"hrc_perception_{sha}"
    (target / "hrc_perception" / "hrc_perception").rename(target / name)
    sys.path.insert(0, str(target))
    markers = importlib.import_module(f"{name}.core.markers")
    return (markers.BlockLocator(markers.MarkerConfig(marker_length=MARKER, block_size=BLOCK)),
            f"commit {sha}")


def condition_table(scenes: list[Scene], locator: BlockLocator, conditions) -> str:
    """Markdown table: one row per condition, all on the same rendered scenes."""
    lines = ["| condition | unoccluded detected | false | position error median / p95 / max "
             "(mm) | yaw error median / p95 (°) | ms per frame median / p95 | CPU ms median |",
             "|---|---|---|---|---|---|---|"]
    for condition in conditions:
        r = evaluate(scenes, locator, condition)
        c = r["counts"]
        rate = 100 * c["detected_unoccluded"] / max(c["unoccluded"], 1)
        if len(r["error"]):
            errors = " / ".join(f"{1e3 * v:.2f}" for v in (
                np.median(r["error"]), np.percentile(r["error"], 95), r["error"].max()))
            yaw = (f"{np.rad2deg(np.median(r['yaw'])):.2f} / "
                   f"{np.rad2deg(np.percentile(r['yaw'], 95)):.2f}")
        else:
            errors = yaw = "-"
        lines.append(f"| {condition.name} | {c['detected_unoccluded']}/{c['unoccluded']} = "
                     f"{rate:.1f} % | {c['false']} | {errors} | {yaw} | "
                     f"{np.median(r['ms']):.1f} / {np.percentile(r['ms'], 95):.1f} | "
                     f"{np.median(r['cpu_ms']):.1f} |")
    return "\n".join(lines)



def paired_timing(scenes: list[Scene], locator: BlockLocator, other: BlockLocator, name: str,
                  conditions) -> str:
    """Markdown table: per condition, CPU and wall ms of both locators on each frame in turn
    (so both see the same machine load) and the median of the per-frame CPU ratios.

    The order alternates from scene to scene: the first locator to touch a fresh frame pays
    its cache misses (docs/perception.md has what that does to a fixed order)."""
    lines = [f"| condition | CPU ms median, under test / {name} | wall ms median, under test / "
             f"{name} | CPU ratio median |", "|---|---|---|---|"]
    for condition in conditions:
        times = {k: [] for k in ("cpu", "wall", "other_cpu", "other_wall")}
        for index, scene in enumerate(scenes):
            image = condition.apply(scene.bgr, scene.seed)
            turns = (("", locator), ("other_", other))
            for prefix, subject in turns[::-1] if index % 2 else turns:
                start, cpu = time.perf_counter(), time.process_time()
                subject.process(image, scene.camera)
                times[prefix + "wall"].append(1e3 * (time.perf_counter() - start))
                times[prefix + "cpu"].append(1e3 * (time.process_time() - cpu))
        t = {k: np.asarray(v) for k, v in times.items()}
        ratio = np.median(t["cpu"] / np.maximum(t["other_cpu"], 1e-3))
        lines.append(f"| {condition.name} | {np.median(t['cpu']):.1f} / "
                     f"{np.median(t['other_cpu']):.1f} | {np.median(t['wall']):.1f} / "
                     f"{np.median(t['other_wall']):.1f} | {ratio:.2f} |")
    return "\n".join(lines)


if __name__ == "__main__":
    main()
