"""hrc_sim speed figures: physics step, control tick, camera, and the sim node's clock modes.

  * core World (in-process): stepSimulation with 12 resting blocks, one control tick (8 physics
    steps, human motion, contact queries, distance), a camera render, a reset;
  * sim node tick (SimNode in this process, no subscribers): one tick with every topic
    published, camera off and camera rendered on the tick;
  * realtime mode (sim_node process, real_time_factor 1 and 1000 = flat out; camera off, or
    1 Hz rendered inline / by the camera worker process): sim seconds per wall second,
    measured from /clock in this process;
  * sync mode (sim_node process) with a trivial controller here acknowledging every state
    (tick ack, or a one-point JointTrajectory): ticks per wall second.

Run: python bench/sim_step.py [--seconds 5] [--ticks 300]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "launch_scripts"))

import numpy as np  # noqa: E402
import rclpy  # noqa: E402
from hrc_domain.panda import ARM_JOINT_NAMES, Q_HOME  # noqa: E402
from hrc_graph import Graph  # noqa: E402
from hrc_sim.core.world import World  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Header  # noqa: E402
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint  # noqa: E402

CONFIG = ROOT / "hrc_sim" / "config" / "sim.yaml"


def timed(function, repeat: int) -> list[float]:
    samples = []
    for _ in range(repeat):
        start = time.perf_counter()
        function()
        samples.append(time.perf_counter() - start)
    return samples


def row(name: str, samples: list[float], unit: str = "ms") -> tuple[str, str, str]:
    scale = {"us": 1e6, "ms": 1e3}[unit]
    values = sorted(s * scale for s in samples)
    p90 = values[min(len(values) - 1, int(0.9 * len(values)))]
    return name, f"{statistics.median(values):.3g} {unit}", f"{p90:.3g} {unit}"


def bench_core(ticks: int) -> list[tuple[str, str, str]]:
    rows = []
    with World() as world:
        rows.append(row("World.reset (12 blocks)", timed(lambda: world.reset(1), 5)))
        world.reset(1)
        rows.append(row("stepSimulation (240 Hz)", timed(world.pb.stepSimulation, 2000), "us"))
        world.reset(1, human_model="gaussian")
        world.follow_trajectory([ticks / 30.0], [Q_HOME + 0.3])
        rows.append(row("World.step_control_period (1/30 s)",
                        timed(world.step_control_period, ticks)))
        rows.append(row("World.render_camera 640x480", timed(world.render_camera, 10)))
    return rows


def bench_node_tick(ticks: int) -> list[tuple[str, str, str]]:
    from hrc_sim.ros.sim_node import SimNode

    rows = []
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=_domain())
    try:
        for camera_rate, label in ((0.0, "camera off"), (30.0, "camera rendered on every tick")):
            node = SimNode(context=context, parameter_overrides=[
                Parameter("camera_rate", value=camera_rate), Parameter("markers_rate", value=5.0),
                Parameter("camera_worker", value=False)])
            repeat = ticks if camera_rate == 0 else 15
            rows.append(row(f"sim node tick, all topics, {label}", timed(node._advance, repeat)))
            node.destroy_node()
    finally:
        context.try_shutdown()
    return rows


_domain_counter = iter(range(1000))


def _domain() -> int:
    return 150 + (os.getpid() + next(_domain_counter)) % 50


def _peer(domain: int):
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain)
    node = rclpy.create_node("sim_bench_peer", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    return context, node, executor


def _spin_for(executor, seconds: float, until=lambda: False) -> None:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline and not until():
        executor.spin_once(timeout_sec=0.01)


def bench_realtime(seconds: float, factor: float, camera: str = "off"
                   ) -> tuple[str, str, str]:
    """camera: "off", "worker" (1 Hz, child process) or "inline" (1 Hz, on the tick)."""
    domain = _domain()
    params = {"real_time_factor": factor, "camera_rate": 0.0 if camera == "off" else 1.0,
              "camera_worker": camera == "worker"}
    with tempfile.TemporaryDirectory() as logs, Graph(logs, domain_id=domain) as graph:
        graph.start("hrc_sim", "sim_node", param_files=[str(CONFIG)], params=params)
        context, node, executor = _peer(domain)
        clocks: list[tuple[float, float]] = []
        node.create_subscription(Clock, "/clock", lambda m: clocks.append(
            (time.monotonic(), m.clock.sec + 1e-9 * m.clock.nanosec)), 50)
        _spin_for(executor, 30.0, until=lambda: len(clocks) > 10)
        clocks.clear()
        _spin_for(executor, seconds)
        node.destroy_node()
        context.try_shutdown()
    (w0, s0), (w1, s1) = clocks[0], clocks[-1]
    return (f"realtime mode, real_time_factor {factor:g}, camera {camera}",
            f"{(s1 - s0) / (w1 - w0):.3g} x",
            f"{len(clocks) / (w1 - w0):.0f} ticks/s")


def bench_sync(seconds: float, kind: str) -> tuple[str, str, str]:
    domain = _domain()
    with tempfile.TemporaryDirectory() as logs, Graph(logs, domain_id=domain) as graph:
        graph.start("hrc_sim", "sim_node", param_files=[str(CONFIG)],
                    params={"clock_mode": "sync", "camera_rate": 0.0,
                            "sync.republish_period": 0.2})
        context, node, executor = _peer(domain)
        acks = node.create_publisher(Header, "/sim/tick_ack", 10)
        commands = node.create_publisher(JointTrajectory, "/arm_controller/joint_trajectory", 10)
        hold = JointTrajectory(joint_names=list(ARM_JOINT_NAMES), points=[JointTrajectoryPoint(
            positions=[float(v) for v in Q_HOME])])
        hold.points[0].time_from_start.nanosec = 33_333_333
        seen: list[float] = []
        last = [None]

        def controller(msg: JointState) -> None:
            if msg.header.stamp == last[0]:
                return  # a re-publication of a state already acknowledged
            last[0] = msg.header.stamp
            seen.append(time.monotonic())
            if kind == "ack":
                acks.publish(Header(stamp=msg.header.stamp))
            else:
                commands.publish(hold)

        node.create_subscription(JointState, "/joint_states", controller, 10)
        _spin_for(executor, 30.0, until=lambda: len(seen) > 20)
        start = len(seen)
        _spin_for(executor, seconds)
        ticks = len(seen) - start
        node.destroy_node()
        context.try_shutdown()
    return (f"sync mode, trivial controller ({kind})", f"{ticks / seconds:.0f} ticks/s",
            f"{ticks / seconds / 30:.2f} x real time")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=5.0, help="per graph measurement")
    parser.add_argument("--ticks", type=int, default=300, help="control ticks per timing")
    args = parser.parse_args()
    np.set_printoptions(precision=3)
    rows = bench_core(args.ticks) + bench_node_tick(args.ticks)
    rows.append(bench_realtime(args.seconds, 1.0))
    rows.append(bench_realtime(args.seconds, 1.0, camera="inline"))
    rows.append(bench_realtime(args.seconds, 1.0, camera="worker"))
    rows.append(bench_realtime(args.seconds, 1000.0))
    rows.append(bench_sync(args.seconds, "ack"))
    rows.append(bench_sync(args.seconds, "trajectory"))
    width = max(len(r[0]) for r in rows)
    print(f"{'figure':<{width}}  {'median / value':>16}  {'p90 / extra':>16}")
    for name, a, b in rows:
        print(f"{name:<{width}}  {a:>16}  {b:>16}")


if __name__ == "__main__":
    main()
