"""A test-side action client of real node processes (the motion server's ExecuteTask and
StandBy), shared by the motion, reliability and task-planner graph tests.

The client lives on a node of its own that only the test thread spins: an action client spun
by another thread can miss its goal/result responses (rclpy issue #1123, the response is
taken before the request is registered).
"""

from __future__ import annotations

import time


class ActionTestClient:
    """One action client on a node of its own in the test peer's context.

    Args:
        peer: the ``ros_peer`` fixture (its context).
        action_type: e.g. ``hrc_interfaces.action.StandBy``.
        action_name: e.g. ``"/motion/stand_by"``.
        node_name: the client node's name.
    """

    def __init__(self, peer, action_type, action_name: str, node_name: str) -> None:
        import rclpy
        from rclpy.action import ActionClient
        from rclpy.executors import SingleThreadedExecutor

        self.node = rclpy.create_node(node_name, context=peer.context)
        self.executor = SingleThreadedExecutor(context=peer.context)
        self.executor.add_node(self.node)
        self.action = ActionClient(self.node, action_type, action_name)
        self.action_name = action_name

    def close(self) -> None:
        self.action.destroy()
        self.executor.shutdown()
        self.node.destroy_node()

    def spin_until(self, predicate, timeout: float, what: str) -> None:
        """Spin the client's node until ``predicate()`` (wall ``timeout`` s, else fail)."""
        deadline = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > deadline:
                raise AssertionError(f"timed out after {timeout:.0f} s waiting for {what}")
            self.executor.spin_once(timeout_sec=0.02)

    def wait_server(self, timeout: float = 60.0) -> None:
        self.spin_until(self.action.server_is_ready, timeout, f"the {self.action_name} action")

    def send(self, goal, feedback: list | None = None):
        """Send ``goal``; its goal handle (feedback messages are appended to ``feedback``)."""
        callback = None if feedback is None else (lambda f: feedback.append(f.feedback))
        future = self.action.send_goal_async(goal, feedback_callback=callback)
        self.spin_until(future.done, 60, f"{self.action_name} goal response")
        return future.result()

    def result(self, handle, timeout: float = 120.0):
        """(status, result) of an accepted goal."""
        future = handle.get_result_async()
        self.spin_until(future.done, timeout, f"{self.action_name} result")
        return future.result().status, future.result().result

    def run(self, goal, feedback: list | None = None, timeout: float = 120.0):
        """Send ``goal``, which must be accepted; (status, result)."""
        handle = self.send(goal, feedback)
        assert handle.accepted, f"{self.action_name} rejected the goal"
        return self.result(handle, timeout)
