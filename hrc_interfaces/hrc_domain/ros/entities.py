"""Publishers and subscriptions for topics a node handles every control tick.

rclpy gives every publisher and subscription default QoS-event handlers (they log an
incompatible QoS or type), and each is one more waitable in the wait set that the executor
rebuilds on every spin: with a dozen of them an empty spin costs about twice as much
(``python bench/ros_spin_cost.py``). The per-tick topics of the graph all use the default
QoS (the task lists' transient-local publishers match any subscriber), so their handlers
would have nothing to report.
"""

from __future__ import annotations

from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks


def lean_publisher(node, msg_type, topic: str, qos, **kwargs):
    """``node.create_publisher`` without the default QoS-event handlers."""
    return node.create_publisher(
        msg_type, topic, qos,
        event_callbacks=PublisherEventCallbacks(use_default_callbacks=False), **kwargs)


def lean_subscription(node, msg_type, topic: str, callback, qos, **kwargs):
    """``node.create_subscription`` without the default QoS-event handlers."""
    return node.create_subscription(
        msg_type, topic, callback, qos,
        event_callbacks=SubscriptionEventCallbacks(use_default_callbacks=False), **kwargs)
