"""ROS 2 round-trip figures across processes on this machine (FastDDS, localhost discovery).

Starts tests/foundation/interface_peer.py as a separate process and measures from this one:
  * service round trip of ResetEpisode with a 12-block response (ExecuteTask-sized payloads),
  * action round trip of ExecuteTask (send goal -> accepted -> 3 feedbacks -> result),
  * HumanArms (4 capsules) published at 100 Hz, echoed back by the peer: received rate, loss,
    echo latency.
Clients use call_async + executor.spin_once (spin_until_future_complete is ~30x slower here).

Run: python bench/ros_latency.py [--calls 500] [--goals 200] [--seconds 10]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "launch_scripts"))

import rclpy  # noqa: E402
from geometry_msgs.msg import Point  # noqa: E402
from hrc_graph import Graph  # noqa: E402
from rclpy.action import ActionClient  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402

from hrc_interfaces.action import ExecuteTask  # noqa: E402
from hrc_interfaces.msg import ArmCapsule, HumanArms  # noqa: E402
from hrc_interfaces.srv import ResetEpisode  # noqa: E402


def wait(executor, future, timeout=10.0):
    deadline = time.monotonic() + timeout
    while not future.done():
        if time.monotonic() > deadline:
            raise TimeoutError("no answer from the peer")
        executor.spin_once(timeout_sec=0.01)
    return future.result()


def percentiles(samples_s):
    ms = sorted(s * 1e3 for s in samples_s)
    p99 = ms[min(len(ms) - 1, int(0.99 * len(ms)))]
    return statistics.median(ms), p99


def bench_service(node, executor, calls):
    client = node.create_client(ResetEpisode, "/peer/reset_episode")
    assert client.wait_for_service(timeout_sec=30), "peer service not found"
    request = ResetEpisode.Request(seed=1, num_blocks=12, num_to_pick=6, human_model="gaussian")
    for _ in range(20):
        wait(executor, client.call_async(request))
    samples = []
    for _ in range(calls):
        start = time.perf_counter()
        wait(executor, client.call_async(request))
        samples.append(time.perf_counter() - start)
    return samples


def bench_action(node, executor, goals):
    client = ActionClient(node, ExecuteTask, "/peer/execute_task")
    assert client.wait_for_server(timeout_sec=30), "peer action server not found"
    goal = ExecuteTask.Goal(task_id=3, target=Point(x=0.5, y=0.1, z=0.025))
    samples = []
    for i in range(goals + 10):
        start = time.perf_counter()
        handle = wait(executor, client.send_goal_async(goal, feedback_callback=lambda f: None))
        wait(executor, handle.get_result_async())
        if i >= 10:
            samples.append(time.perf_counter() - start)
    return samples


def bench_topic(node, executor, seconds, rate_hz=100.0):
    qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    latencies, received = [], []

    warmed_up = []

    def on_echo(msg):
        if msg.header.frame_id == "warmup":
            warmed_up.append(True)
            return
        sent = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        latencies.append(time.time() - sent)
        received.append(msg.header.frame_id)

    node.create_subscription(HumanArms, "/peer/out/HumanArms", on_echo, qos)
    pub = node.create_publisher(HumanArms, "/peer/in/HumanArms", qos)
    arms = HumanArms(source=HumanArms.SOURCE_GROUND_TRUTH, capsules=[
        ArmCapsule(side=s, kind=k, radius=0.05) for s in (0, 1) for k in (0, 1)])
    # Discovery first: publish until one echo arrives.
    deadline = time.monotonic() + 30
    while not warmed_up and time.monotonic() < deadline:
        arms.header.frame_id = "warmup"
        pub.publish(arms)
        executor.spin_once(timeout_sec=0.05)
    period, sent = 1.0 / rate_hz, 0
    start = time.monotonic()
    next_tick = start
    while time.monotonic() - start < seconds:
        now = time.monotonic()
        if now >= next_tick:
            stamp = time.time()
            arms.header.stamp.sec, arms.header.stamp.nanosec = int(stamp), int(stamp % 1 * 1e9)
            arms.header.frame_id = str(sent)
            pub.publish(arms)
            sent += 1
            next_tick += period
        executor.spin_once(timeout_sec=max(0.0, min(0.002, next_tick - time.monotonic())))
    drain = time.monotonic() + 1.0
    while time.monotonic() < drain and len(received) < sent:
        executor.spin_once(timeout_sec=0.01)
    return sent, len(received), seconds, latencies


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=500)
    parser.add_argument("--goals", type=int, default=200)
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--domain-id", type=int, default=77)
    options = parser.parse_args()

    with tempfile.TemporaryDirectory() as logs, Graph(logs, domain_id=options.domain_id) as graph:
        graph.start_command("interface_peer", [sys.executable,
                                               str(ROOT / "tests/foundation/interface_peer.py")])
        context = rclpy.Context()
        rclpy.init(context=context, domain_id=options.domain_id)
        node = rclpy.create_node("latency_bench", context=context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        try:
            service = bench_service(node, executor, options.calls)
            action = bench_action(node, executor, options.goals)
            sent, got, seconds, latencies = bench_topic(node, executor, options.seconds)
        finally:
            executor.shutdown()
            node.destroy_node()
            context.try_shutdown()

    print(f"{'figure':48s} {'median':>10s} {'p99':>10s}")
    med, p99 = percentiles(service)
    print(f"{'ResetEpisode service round trip (12 tasks), ms':48s} {med:10.2f} {p99:10.2f}")
    med, p99 = percentiles(action)
    print(f"{'ExecuteTask action goal->result (3 fb), ms':48s} {med:10.2f} {p99:10.2f}")
    med, p99 = percentiles(latencies)
    print(f"{'HumanArms echo latency at 100 Hz, ms':48s} {med:10.2f} {p99:10.2f}")
    print(f"HumanArms at 100 Hz: sent {sent}, echoed back {got} "
          f"({got / seconds:.1f} msg/s, loss {100.0 * (sent - got) / max(sent, 1):.2f} %)")


if __name__ == "__main__":
    main()
