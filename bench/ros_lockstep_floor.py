"""CPU per control tick of the sync-mode lock-step alone: the graph's messages, no work.

The sim side publishes a tick's messages (by default the contract's three: /sim/safety,
/sim/human_arms, /joint_states) and waits for the robot's one reply (the tick
acknowledgement, a Header); the robot side, another process, waits on the joint state, takes
what arrived and replies. Both wait on raw rclpy wait sets over their subscriptions only, as
sim_node and the motion server's robot do (no executor). What the two processes spend per tick
is the floor under the ROS path's per-tick cost with the present contract, whatever the
nodes compute; ``--messages 1`` sends the joint state alone (a contract with the arms and the
safety truth folded into fewer messages).

    python bench/ros_lockstep_floor.py [--ticks 3000] [--messages 3] [--listeners 1]

``--listeners N`` adds N processes subscribed to the sim's topics that never take a message.
Prints CPU microseconds per tick of the sim and robot processes, their sum, the listeners'
(not in the sum), and the wall time of a tick (publish to acknowledgement): what a tick
waits beyond the two processes' CPU is the wake-ups'.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

import rclpy
from env_step import cpu_seconds  # (bench/ is on the path of a bench script)
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Header

from hrc_interfaces.msg import ArmCapsule, HumanArms, SimSafety

_rclpy = rclpy.impl.implementation_singleton.rclpy_implementation
QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
WAIT_NS = 2_000_000_000


def messages(count: int) -> list:
    """A tick's messages of the sim, joint state last (what the robot waits on)."""
    joints = JointState(name=[f"panda_joint{i}" for i in range(1, 8)]
                        + ["panda_finger_joint1", "panda_finger_joint2"],
                        position=[0.1] * 9, velocity=[0.0] * 9)
    arms = HumanArms(capsules=[ArmCapsule(side=i % 2, kind=i // 2, radius=0.05)
                               for i in range(4)])
    return [SimSafety(), arms][: count - 1] + [joints]


class Side:
    """A node with raw subscriptions waited on outside an executor."""

    def __init__(self, name: str, domain: int, subscribe: list, publish: list) -> None:
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = rclpy.create_node(name, context=self.context,
                                      start_parameter_services=False, enable_rosout=False)
        self.subscriptions = [self.node.create_subscription(t, topic, lambda _m: None, QOS)
                              for topic, t in subscribe]
        self.publishers = [self.node.create_publisher(t, topic, QOS) for topic, t in publish]
        self.wait_set = _rclpy.WaitSet(len(self.subscriptions), 0, 0, 0, 0, 0,
                                       self.context.handle)

    def take_all(self) -> int:
        taken = 0
        for subscription in self.subscriptions:
            with subscription.handle:
                while subscription.handle.take_message(subscription.msg_type,
                                                       subscription.raw) is not None:
                    taken += 1
        return taken

    def wait_for(self, index: int) -> None:
        """Wait until subscription ``index`` has a message; take everything that arrived."""
        subscription = self.subscriptions[index]
        while True:
            with subscription.handle:
                got = subscription.handle.take_message(subscription.msg_type, False)
            if got is not None:
                self.take_all()
                return
            self.wait_set.clear_entities()
            with subscription.handle:
                self.wait_set.add_subscription(subscription.handle)
                self.wait_set.wait(WAIT_NS)

    def close(self) -> None:
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def topics(count: int) -> list:
    names = ["/floor/safety", "/floor/arms"][: count - 1] + ["/floor/joint_states"]
    return list(zip(names, [type(m) for m in messages(count)], strict=True))


def robot(domain: int, count: int, ticks: int) -> None:
    side = Side("floor_robot", domain, topics(count), [("/floor/ack", Header)])
    ack = Header()
    for _ in range(ticks):
        side.wait_for(count - 1)
        side.publishers[0].publish(ack)
    print(f"robot_cpu {time.process_time()}", flush=True)
    side.close()


def listener(domain: int, count: int, seconds: float) -> None:
    """Subscribed to the sim's topics and never taking (a node that reads them only now and
    then, like the env's polled topics): DDS still delivers every message to it."""
    side = Side("floor_listener", domain, topics(count), [])
    time.sleep(seconds)
    print(f"listener_cpu {time.process_time()}", flush=True)
    side.close()


def sim(domain: int, count: int, ticks: int, warm: int, listeners: int = 0
        ) -> tuple[float, float, float, float]:
    side = Side("floor_sim", domain, [("/floor/ack", Header)], topics(count))
    outgoing = messages(count)
    quiet = [subprocess.Popen([sys.executable, __file__, "--role", "listener", "--domain",
                               str(domain), "--messages", str(count), "--ticks", "0"],
                              stdout=subprocess.DEVNULL) for _ in range(listeners)]
    child = subprocess.Popen([sys.executable, __file__, "--role", "robot", "--domain",
                              str(domain), "--messages", str(count), "--ticks",
                              str(ticks + warm)], stdout=subprocess.PIPE, text=True)
    for publisher in side.publishers:  # discovery: until all listen to each topic
        while publisher.get_subscription_count() < 1 + listeners:
            time.sleep(0.05)
    while side.node.count_publishers("/floor/ack") == 0:
        time.sleep(0.05)
    time.sleep(0.5)
    start, wall_start = time.process_time(), time.perf_counter()
    quiet_start = [0.0] * listeners
    for tick in range(ticks + warm):
        if tick == warm:
            start, wall_start = time.process_time(), time.perf_counter()
            quiet_start = [cpu_seconds(process.pid) for process in quiet]
        for publisher, message in zip(side.publishers, outgoing, strict=True):
            publisher.publish(message)
        side.wait_for(0)
    sim_cpu, wall = time.process_time() - start, time.perf_counter() - wall_start
    quiet_cpu = sum(cpu_seconds(process.pid) - before
                    for process, before in zip(quiet, quiet_start, strict=True))
    out, _ = child.communicate(timeout=60)
    for process in quiet:
        process.kill()
        process.wait()
    side.close()
    robot_total = float(out.split()[-1])
    return sim_cpu, robot_total, quiet_cpu, wall



def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=3000)
    parser.add_argument("--messages", type=int, default=3, choices=(1, 2, 3),
                        help="messages the sim publishes per tick (the joint state last)")
    parser.add_argument("--listeners", type=int, default=0,
                        help="more processes subscribed to the sim's topics, never taking")
    parser.add_argument("--role", choices=("sim", "robot", "listener"), default="sim")
    parser.add_argument("--domain", type=int, default=170 + os.getpid() % 40)
    args = parser.parse_args()
    if args.role == "robot":
        robot(args.domain, args.messages, args.ticks)
        return
    if args.role == "listener":
        listener(args.domain, args.messages, 600.0)
        return
    warm = 300
    # The robot's CPU of the warm-up ticks and start-up is taken from a second, warm-up-only
    # run and subtracted: its process time is read once, at its end.
    sim_cpu, robot_all, quiet_cpu, wall = sim(args.domain, args.messages, args.ticks, warm,
                                              args.listeners)
    _, robot_warm, _, _ = sim(args.domain, args.messages, 0, warm, args.listeners)
    robot_cpu = robot_all - robot_warm
    per = 1e6 / args.ticks
    listening = (f", listeners {quiet_cpu * per:.0f} us" if args.listeners else "")
    print(f"{args.messages} message(s) sim -> robot + 1 ack per tick, {args.listeners} "
          f"listener(s), {args.ticks} ticks: "
          f"sim {sim_cpu * per:.0f} us, robot {robot_cpu * per:.0f} us, "
          f"both {(sim_cpu + robot_cpu) * per:.0f} us of CPU per tick{listening}; "
          f"a tick takes {wall * per:.0f} us of wall time")


if __name__ == "__main__":
    main()
