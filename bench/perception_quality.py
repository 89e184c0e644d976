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

Run: python bench/perception_quality.py [--scenes 200] [--seed 0]   (~1 min for 200 scenes)
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from hrc_perception.core.arms import ArmModelConfig, SkeletonObservation, skeleton_to_arms
from hrc_perception.core.camera import CameraModel
from hrc_perception.core.markers import BlockLocator, MarkerConfig
from hrc_sim.core.arms import body18_keypoints
from hrc_sim.core.skeleton import LAYOUT_BODY_18
from hrc_sim.core.types import BlockState, Side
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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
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
