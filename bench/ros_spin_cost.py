"""CPU cost of one rclpy executor spin with nothing ready, with and without the default
QoS-event handlers rclpy gives every publisher and subscription, and without rclpy's six
parameter services.

Every spin rebuilds the wait set from all of a node's entities, and each default handler
(incompatible QoS, incompatible type) is one more waitable in it; a node spins at least once
per message it takes. The node here has sim_node's shape of topics: 8 publishers and
4 subscriptions (plus /rosout).

    python bench/ros_spin_cost.py [--spins 3000]
"""

from __future__ import annotations

import argparse
import time

import rclpy
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.executors import SingleThreadedExecutor
from std_msgs.msg import Header


def spin_cost(context, default_handlers: bool, spins: int,
              parameter_services: bool = True) -> float:
    """Microseconds of process time per empty spin_once."""
    node = rclpy.create_node(f"spin_cost_{int(default_handlers)}{int(parameter_services)}",
                             context=context, start_parameter_services=parameter_services)
    publisher_kw = {} if default_handlers else {
        "event_callbacks": PublisherEventCallbacks(use_default_callbacks=False)}
    subscription_kw = {} if default_handlers else {
        "event_callbacks": SubscriptionEventCallbacks(use_default_callbacks=False)}
    for i in range(8):
        node.create_publisher(Header, f"/spin_cost/p{i}", 10, **publisher_kw)
    for i in range(4):
        node.create_subscription(Header, f"/spin_cost/s{i}", lambda _: None, 10,
                                 **subscription_kw)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        for _ in range(200):  # warm-up
            executor.spin_once(timeout_sec=0)
        start = time.process_time()
        for _ in range(spins):
            executor.spin_once(timeout_sec=0)
        return (time.process_time() - start) / spins * 1e6
    finally:
        executor.shutdown()
        node.destroy_node()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--spins", type=int, default=3000)
    parser.add_argument("--domain", type=int, default=77)
    args = parser.parse_args()
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=args.domain)
    try:
        with_handlers = spin_cost(context, True, args.spins)
        without = spin_cost(context, False, args.spins)
        bare = spin_cost(context, False, args.spins, parameter_services=False)
    finally:
        context.try_shutdown()
    print(f"empty spin, 8 publishers + 4 subscriptions, {args.spins} spins:")
    print(f"  default QoS-event handlers: {with_handlers:7.1f} us")
    print(f"  none:                       {without:7.1f} us  ({with_handlers / without:.2f}x)")
    print(f"  none, no parameter services:{bare:7.1f} us  ({with_handlers / bare:.2f}x)")


if __name__ == "__main__":
    main()
