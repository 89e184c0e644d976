"""RosTaskExecutor: pick-and-drop tasks over the motion server's ExecuteTask action, and holds
over its StandBy action (the robot stands by, retreating from a near arm, as in-process);
faults (a server that left the graph, a robot that stopped answering, a sim that restarted)
are reported as ``fault`` outcomes."""

from __future__ import annotations

import queue
import threading

from hrc_domain.types import Block
from rclpy.action import ActionClient
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.node import Node
from sensor_msgs.msg import JointState

from hrc_interfaces.action import ExecuteTask, StandBy

from ..core.types import TaskOutcome
from . import conversions
from .ros_world import RosTaskWorld
from .waiting import Latest, PolledTopic, ServerLost, wait_future


class RosTaskExecutor:
    """:class:`~hrc_task_rl.core.types.TaskExecutor` over the ExecuteTask and StandBy actions.

    Args:
        node: the node (spun elsewhere).
        world: told which blocks went into the bin.
        action_name: the motion server's ExecuteTask action.
        block_size: cube edge (the goal target is the block's top face), metres.
        timeout: wall seconds to wait for the server and for a goal's acceptance.
        task_timeout: wall seconds one pick-and-drop (or stand-by) may take before it is
            cancelled.
        joint_states_topic: the sim clock (a clock that goes back is a restarted sim).
        stand_by_action: the motion server's StandBy action (see :meth:`hold`).
    """

    def __init__(self, node: Node, world: RosTaskWorld, action_name: str = "/motion/execute_task",
                 block_size: float = 0.05, timeout: float = 30.0, task_timeout: float = 300.0,
                 callback_group=None, joint_states_topic: str = "/joint_states",
                 stand_by_action: str = "/motion/stand_by") -> None:
        self.node, self.world = node, world
        self.block_size = float(block_size)
        self.timeout, self.task_timeout = float(timeout), float(task_timeout)
        self.action_name, self.stand_by_action = action_name, stand_by_action
        # rclpy's ActionClient registers a request's future only after sending it, so a reply
        # handled meanwhile by another executor thread is dropped (goal "never accepted").
        # Requests are therefore issued from a guard-condition callback in the client's own
        # mutually exclusive group: its replies cannot be handled before the call returns.
        self._action_group = MutuallyExclusiveCallbackGroup()
        self._client = ActionClient(node, ExecuteTask, action_name,
                                    callback_group=self._action_group)
        self._stand_by_client = ActionClient(node, StandBy, stand_by_action,
                                             callback_group=self._action_group)
        self._requests: queue.SimpleQueue = queue.SimpleQueue()
        self._guard = node.create_guard_condition(self._issue_requests,
                                                  callback_group=self._action_group)
        self._state = Latest()  # latest /joint_states (seconds, stamp msg), sim time
        # Sim time is monotonic across episodes, so a clock that goes back is a restarted sim
        # (a new scene): counted, and compared with the count at the episode's start.
        self.sim_restarts = 0
        self.last_hold = None  # StandBy.Result of the latest successful hold
        self.restarts_at_episode_start = 0
        # Read when a restart is checked (before and after each goal), not on every tick.
        self._joint_states = PolledTopic(node, JointState, joint_states_topic, "joint_states")

    def _issue_requests(self) -> None:
        while not self._requests.empty():
            request, holder, issued = self._requests.get()
            holder.append(request())
            issued.set()

    def _request(self, request):
        """Run ``request()`` (returning a Future) in the executor; wait for the Future."""
        holder: list = []
        issued = threading.Event()
        self._requests.put((request, holder, issued))
        self._guard.trigger()
        if not issued.wait(self.timeout):
            raise TimeoutError(f"the node's executor did not run within {self.timeout:.0f} s "
                               "(is the node being spun?)")
        return holder[0]

    def missing(self) -> str | None:
        """What this executor still waits for (None when both action servers are up)."""
        for client, name in ((self._client, self.action_name),
                             (self._stand_by_client, self.stand_by_action)):
            if not client.server_is_ready():
                return f"action {name} (motion_server)"
        return None

    def execute(self, block: Block) -> TaskOutcome:
        """One ExecuteTask goal. A motion server that dies meanwhile (it leaves the graph,
        even if a restarted one joined) or a robot that stops answering it gives a ``fault``
        outcome; a server absent at the start for ``timeout`` s, or a task longer than
        ``task_timeout`` s, raises."""
        if not self._client.wait_for_server(timeout_sec=self.timeout):
            raise TimeoutError(f"action server {self.action_name} is not available after "
                               f"{self.timeout:.0f} s: is motion_server running?")
        if self.sim_restarted():
            return self._sim_restart_fault(block)
        goal = conversions.goal_msg(block, self.block_size)
        alive = self._server_alive_check(self.action_name, self._client)
        handle = None
        try:
            handle = wait_future(self._request(lambda: self._client.send_goal_async(goal)),
                                  self.timeout, f"{self.action_name} (goal acceptance)", alive)
            if not handle.accepted:
                return TaskOutcome(achieved=False,
                                   message=f"{self.action_name} rejected the goal")
            try:
                response = wait_future(self._request(handle.get_result_async),
                                        self.task_timeout,
                                        f"{self.action_name} (result of task {block.id})", alive)
            except TimeoutError:
                self._request(handle.cancel_goal_async)
                raise
        except ServerLost as exc:
            self.node.get_logger().error(f"task {block.id}: {exc}")
            if handle is not None and handle.accepted:
                self._request(handle.cancel_goal_async)  # in case it runs on after all
            return TaskOutcome(achieved=False, message=f"motion server lost: {exc}", fault=True)
        outcome = conversions.outcome_from_result(response.result)
        if outcome.fault:
            self.node.get_logger().error(f"task {block.id}: {outcome.message}")
        elif self.sim_restarted():
            return self._sim_restart_fault(block)
        if outcome.achieved:
            self.world.picked.add(block.id)
        return outcome

    def _sim_restart_fault(self, block: Block) -> TaskOutcome:
        message = "sim_node restarted during the episode (its clock went back)"
        self.node.get_logger().error(f"task {block.id}: {message}")
        return TaskOutcome(achieved=False, message=message, fault=True)

    def _server_alive_check(self, action_name: str, client: ActionClient):
        """A callable: is the server of ``action_name`` that serves this goal still in the ROS
        graph? (``client``: its action client.)

        The server is known by the endpoints of its status publisher when the goal is sent: a
        restarted server is a new endpoint, so a goal whose server was killed is noticed even
        if a new one came up meanwhile (both are listed until the dead one's lease expires).
        The server is lost once none of those endpoints is left (a goal sent while a dead and
        a live server were both listed went to the live one).
        """
        status_topic = self.node.resolve_topic_name(action_name) + "/_action/status"

        def endpoints() -> frozenset:
            return frozenset(bytes(info.endpoint_gid)
                             for info in self.node.get_publishers_info_by_topic(status_topic))

        serving = endpoints()
        if not serving:  # not listed yet: fall back on any server being there
            return client.server_is_ready
        return lambda: bool(serving & endpoints())

    def hold(self, duration: float) -> bool:
        """Stand by for ``duration`` sim seconds: one StandBy goal to the motion server, which
        holds the robot every control tick or retreats it from an arm closer than its margin
        (the in-process executor's ``stand_by``; in the sim's ``sync`` mode its commands are
        what advances the clock). True when the stand-by succeeded; False (an executor fault,
        logged) when it failed or faulted, the server left the graph or did not answer, or the
        sim restarted (this episode's scene is gone)."""
        name = self.stand_by_action
        if not self._stand_by_client.wait_for_server(timeout_sec=self.timeout):
            return self._hold_fault(f"action server {name} is not available after "
                                    f"{self.timeout:.0f} s: is motion_server running?")
        if self.sim_restarted():
            return self._hold_fault("sim_node restarted during the episode")
        goal = StandBy.Goal(duration=float(duration))
        alive = self._server_alive_check(name, self._stand_by_client)
        handle = None
        try:
            handle = wait_future(
                self._request(lambda: self._stand_by_client.send_goal_async(goal)),
                self.timeout, f"{name} (goal acceptance)", alive)
            if not handle.accepted:
                return self._hold_fault(f"{name} rejected the goal (another goal running?)")
            response = wait_future(self._request(handle.get_result_async), self.task_timeout,
                                   f"{name} (result of a {duration:g} s stand-by)", alive)
        except (ServerLost, TimeoutError) as exc:
            if handle is not None and handle.accepted:
                self._request(handle.cancel_goal_async)  # in case it runs on after all
            return self._hold_fault(f"motion server lost: {exc}")
        result = response.result
        if not result.success:
            return self._hold_fault(result.message)
        if self.sim_restarted():
            return self._hold_fault("sim_node restarted while standing by")
        self.last_hold = result
        return True

    def _hold_fault(self, reason: str) -> bool:
        self.node.get_logger().error(f"hold: {reason}")
        return False

    def _on_joint_state(self, msg: JointState) -> None:
        try:  # only the arm's own states are the sim clock: a stray one would fake a restart
            conversions.arm_positions_from_joint_state(msg)
        except ValueError as exc:
            self.node.get_logger().warn(f"dropping /joint_states: {exc}",
                                        throttle_duration_sec=5.0)
            return
        stamp = msg.header.stamp
        seconds = stamp.sec + 1e-9 * stamp.nanosec
        latest = self._state.value
        if latest is not None and seconds < latest[0] - 1e-9:
            self.sim_restarts += 1
        self._state.put((seconds, stamp))

    def close(self) -> None:
        """Release the polled joint-state subscription (the node itself is the caller's)."""
        self._joint_states.destroy()

    def sim_restarted(self) -> bool:
        """True when the sim restarted since the episode began (its scene is not this one's).

        Compares the newest /joint_states stamp with the one seen at the previous check: a sim
        restarted in between starts its clock from zero again."""
        msg = self._joint_states.take()
        if msg is not None:
            self._on_joint_state(msg)
        return self.sim_restarts != self.restarts_at_episode_start
