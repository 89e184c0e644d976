"""HrcRosEnv: the task-planning env over the live ROS graph (speaks only ROS).

- reset: the ``/sim/reset_episode`` service (ResetEpisode);
- step: one ``/motion/execute_task`` action goal (ExecuteTask) per assigned task;
- observation: the task list and human arms topics — ground truth (``/sim/tasks``,
  ``/sim/human_arms``) or perception (``/perception/tasks``, ``/perception/human_arms``),
  by ``source``.

The env is handed a Node and never inits, spins or shuts the context down: the caller spins the
node in another thread (an executor), and the env's calls block the calling thread on events
that the node's callbacks set, each with a timeout and a message that says what is missing. The
task/reward core is :class:`~hrc_task_rl.core.env.HrcEnv`'s; only the collaborators differ.
"""

from __future__ import annotations

import queue
import threading
import time

from hrc_sim.core.scene import SceneConfig
from hrc_sim.core.types import Block, HumanArmsState
from rclpy.action import ActionClient
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Header
from std_srvs.srv import Trigger

from hrc_interfaces.action import ExecuteTask
from hrc_interfaces.msg import HumanArms, TaskObjectArray
from hrc_interfaces.srv import ResetEpisode

from ..core.env import HrcEnv
from ..core.goal_check import make_goal_check
from ..core.task import RewardWeights
from ..core.types import TaskOutcome
from . import conversions

RESET_RETRY = 5.0  # wall s before an unanswered reset request is sent again

SOURCES = {
    "sim": ("/sim/tasks", "/sim/human_arms"),
    "perception": ("/perception/tasks", "/perception/human_arms"),
}


class ServerLost(RuntimeError):
    """The action server left the ROS graph while a request to it was pending."""


def _wait_future(future, timeout: float, what: str, server_alive=None,
                 check_period: float = 0.25):
    """Block this (non-executor) thread until ``future`` is done; its result.

    With ``server_alive`` (a callable), it is polled every ``check_period`` wall seconds and
    ServerLost is raised once it has been False on two polls in a row: a killed server never
    answers, and the graph forgets it after its DDS lease (FastDDS default 20 s).
    """
    done = threading.Event()
    future.add_done_callback(lambda _: done.set())
    deadline = time.monotonic() + timeout
    missing_polls = 0
    while not done.wait(max(0.0, min(check_period, deadline - time.monotonic()))):
        if time.monotonic() >= deadline:
            raise TimeoutError(f"no answer from {what} within {timeout:.1f} s")
        if server_alive is not None:
            missing_polls = 0 if server_alive() else missing_polls + 1
            if missing_polls >= 2:
                raise ServerLost(f"the server left the ROS graph while waiting for {what}")
    return future.result()


class _Latest:
    """The latest message of a topic, with a counter to wait for a newer one."""

    def __init__(self) -> None:
        self.condition = threading.Condition()
        self.value = None
        self.count = 0

    def put(self, value) -> None:
        with self.condition:
            self.value, self.count = value, self.count + 1
            self.condition.notify_all()

    def wait_newer(self, count: int, timeout: float) -> bool:
        with self.condition:
            return self.condition.wait_for(lambda: self.count > count, timeout)


class RosTaskWorld:
    """:class:`~hrc_task_rl.core.types.TaskWorld` over the sim's reset service and topics.

    Remaining blocks are the latest task list's on-table blocks, minus those this episode
    already dropped (a task list may lag behind the action result by one message).
    """

    def __init__(self, node: Node, tasks_topic: str, arms_topic: str,
                 reset_service: str = "/sim/reset_episode", num_blocks: int = 12,
                 num_to_pick: int = 6, human_model: str = "gaussian",
                 human_params: dict | None = None, timeout: float = 30.0,
                 callback_group=None,
                 perception_reset_service: str = "/perception/reset") -> None:
        self.node = node
        self.num_blocks, self.num_to_pick = int(num_blocks), int(num_to_pick)
        self.human_model, self.human_params = human_model, dict(human_params or {})
        self.timeout = float(timeout)
        self.picked: set[int] = set()
        self._tasks, self._arms = _Latest(), _Latest()
        self._reset_blocks: tuple[Block, ...] = ()
        self._tasks_at_reset = 0
        self._reset_client = node.create_client(ResetEpisode, reset_service,
                                                callback_group=callback_group)
        # A perception node in the graph still tracks the previous layout after a reset; it is
        # told to forget it (optional: ground-truth graphs have no perception node).
        self._perception_reset_client = (
            node.create_client(Trigger, perception_reset_service, callback_group=callback_group)
            if perception_reset_service else None)
        node.create_subscription(TaskObjectArray, tasks_topic, self._on_tasks, 10,
                                 callback_group=callback_group)
        node.create_subscription(HumanArms, arms_topic, self._on_arms, 10,
                                 callback_group=callback_group)
        self._arms_topic = arms_topic

    def _on_tasks(self, msg: TaskObjectArray) -> None:
        try:
            self._tasks.put(conversions.remaining_from_msg(msg))
        except ValueError as exc:
            self.node.get_logger().warn(f"dropping task list: {exc}", throttle_duration_sec=5.0)

    def _on_arms(self, msg: HumanArms) -> None:
        try:
            self._arms.put(conversions.human_arms_from_msg(msg))
        except ValueError as exc:
            self.node.get_logger().warn(f"dropping human arms: {exc}", throttle_duration_sec=5.0)

    def missing(self) -> str | None:
        """What this view still waits for (None when the reset service is up)."""
        if self._reset_client.service_is_ready():
            return None
        return f"service {self._reset_client.srv_name} (sim_node)"

    def reset(self, seed: int) -> None:
        name = self._reset_client.srv_name
        if not self._reset_client.wait_for_service(timeout_sec=self.timeout):
            raise TimeoutError(f"service {name} is not available after {self.timeout:.0f} s: "
                               "is sim_node running on this ROS_DOMAIN_ID?")
        request = conversions.reset_request(seed, self.num_blocks, self.num_to_pick,
                                            self.human_model, self.human_params)
        arms_before = self._arms.count
        response = self._call_reset(request)
        if not response.success:
            raise RuntimeError(f"{name} refused the episode: {response.message}")
        self._reset_blocks = conversions.blocks_from_reset(response)
        self._reset_perception()
        self._tasks_at_reset = self._tasks.count
        self.picked = set()
        if not self._arms.wait_newer(arms_before, self.timeout):
            raise TimeoutError(f"no human arms on {self._arms_topic} within "
                               f"{self.timeout:.0f} s after the reset")

    def _call_reset(self, request: ResetEpisode.Request) -> ResetEpisode.Response:
        """Call the reset service, re-sending an unanswered request every RESET_RETRY s.

        A restarted sim_node is a new server: the graph may still list the killed one (until
        its DDS lease expires), and a request sent before the new one was matched is never
        answered. Resetting twice to the same seed is the same episode, so re-sending is safe.
        """
        name = self._reset_client.srv_name
        deadline = time.monotonic() + self.timeout
        while True:
            future = self._reset_client.call_async(request)
            wait = min(RESET_RETRY, deadline - time.monotonic())
            try:
                return _wait_future(future, max(wait, 0.0), name)
            except TimeoutError:
                self._reset_client.remove_pending_request(future)
                if time.monotonic() >= deadline:
                    raise TimeoutError(f"no answer from {name} within {self.timeout:.1f} s: "
                                       "is sim_node running?") from None
                self.node.get_logger().warning(f"{name}: no answer in {wait:.0f} s, "
                                               "calling again")

    def _reset_perception(self) -> None:
        client = self._perception_reset_client
        if client is None or not client.service_is_ready():
            return
        reply = _wait_future(client.call_async(Trigger.Request()), self.timeout, client.srv_name)
        if not reply.success:
            raise RuntimeError(f"{client.srv_name} failed: {reply.message}")

    def remaining_blocks(self) -> tuple[Block, ...]:
        with self._tasks.condition:
            fresh = self._tasks.count > self._tasks_at_reset
            blocks = self._tasks.value if fresh else self._reset_blocks
        return tuple(b for b in blocks if b.id not in self.picked)

    def human_arms(self) -> HumanArmsState:
        with self._arms.condition:
            if self._arms.value is None:
                raise RuntimeError(f"no human arms received on {self._arms_topic} yet")
            return self._arms.value


class RosTaskExecutor:
    """:class:`~hrc_task_rl.core.types.TaskExecutor` over the ExecuteTask action.

    Args:
        node: the node (spun elsewhere).
        world: told which blocks went into the bin.
        action_name: the motion server's action.
        block_size: cube edge (the goal target is the block's top face), metres.
        timeout: wall seconds to wait for the server and for a goal's acceptance.
        task_timeout: wall seconds one pick-and-drop may take before it is cancelled.
        joint_states_topic, tick_ack_topic: the sim clock and the sync-mode acknowledgement
            (see :meth:`hold`).
    """

    def __init__(self, node: Node, world: RosTaskWorld, action_name: str = "/motion/execute_task",
                 block_size: float = 0.05, timeout: float = 30.0, task_timeout: float = 300.0,
                 callback_group=None, joint_states_topic: str = "/joint_states",
                 tick_ack_topic: str = "/sim/tick_ack") -> None:
        self.node, self.world = node, world
        self.block_size = float(block_size)
        self.timeout, self.task_timeout = float(timeout), float(task_timeout)
        self.action_name = action_name
        # rclpy's ActionClient registers a request's future only after sending it, so a reply
        # handled meanwhile by another executor thread is dropped (goal "never accepted").
        # Requests are therefore issued from a guard-condition callback in the client's own
        # mutually exclusive group: its replies cannot be handled before the call returns.
        self._action_group = MutuallyExclusiveCallbackGroup()
        self._client = ActionClient(node, ExecuteTask, action_name,
                                    callback_group=self._action_group)
        self._requests: queue.SimpleQueue = queue.SimpleQueue()
        self._guard = node.create_guard_condition(self._issue_requests,
                                                  callback_group=self._action_group)
        self._state = _Latest()  # latest /joint_states (seconds, stamp msg), sim time
        # Sim time is monotonic across episodes, so a clock that goes back is a restarted sim
        # (a new scene): counted, and compared with the count at the episode's start.
        self.sim_restarts = 0
        self.restarts_at_episode_start = 0
        node.create_subscription(JointState, joint_states_topic, self._on_joint_state, 10,
                                 callback_group=callback_group)
        self._ack_pub = node.create_publisher(Header, tick_ack_topic, 10)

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
        """What this executor still waits for (None when the action server is up)."""
        return None if self._client.server_is_ready() else f"action {self.action_name} " \
            "(motion_server)"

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
        alive = self._server_alive_check()
        handle = None
        try:
            handle = _wait_future(self._request(lambda: self._client.send_goal_async(goal)),
                                  self.timeout, f"{self.action_name} (goal acceptance)", alive)
            if not handle.accepted:
                return TaskOutcome(achieved=False,
                                   message=f"{self.action_name} rejected the goal")
            try:
                response = _wait_future(self._request(handle.get_result_async),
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

    def _server_alive_check(self):
        """A callable: is the action server that serves this goal still in the ROS graph?

        The server is known by the endpoints of its status publisher when the goal is sent: a
        restarted server is a new endpoint, so a goal whose server was killed is noticed even
        if a new one came up meanwhile (both are listed until the dead one's lease expires).
        The server is lost once none of those endpoints is left (a goal sent while a dead and
        a live server were both listed went to the live one).
        """
        status_topic = self.node.resolve_topic_name(self.action_name) + "/_action/status"

        def endpoints() -> frozenset:
            return frozenset(bytes(info.endpoint_gid)
                             for info in self.node.get_publishers_info_by_topic(status_topic))

        serving = endpoints()
        if not serving:  # not listed yet: fall back on any server being there
            return self._client.server_is_ready
        return lambda: bool(serving & endpoints())

    def hold(self, duration: float) -> bool:
        """Let ``duration`` seconds of sim time pass with the robot holding.

        Waits on ``/joint_states`` stamps (the sim clock). Every new state is acknowledged on
        ``/sim/tick_ack`` (a Header with that state's stamp): in the sim's ``sync`` mode that is
        what advances one control period with no new command (the motion server is idle
        between tasks); in ``realtime`` mode the sim does not listen and time runs anyway.
        Returns False (an executor fault, logged) when the clock stops for ``timeout`` wall
        seconds or goes back (the sim restarted: this episode's scene is gone).
        """
        if duration <= 0:
            return True
        state = self._state
        with state.condition:
            # Count from a state sent after this call: the one held here may be a tick older
            # than the one a sync sim waits on (the motion server's last tick just advanced
            # it), which would shorten the hold by a tick now and then (not repeatable).
            received = state.count
            if not state.condition.wait_for(lambda: state.count > received, self.timeout):
                return self._hold_fault(f"no /joint_states within {self.timeout:.0f} s: "
                                        "is sim_node running?")
            start = state.value[0]
        while True:
            with state.condition:
                (seconds, stamp), count = state.value, state.count
            if seconds >= start + duration - 1e-6:
                return True
            if seconds < start:
                return self._hold_fault("the sim clock went back while holding: the sim "
                                        "restarted")
            self._ack_pub.publish(Header(stamp=stamp))
            if not state.wait_newer(count, self.timeout):
                return self._hold_fault(f"the sim clock did not advance within "
                                        f"{self.timeout:.0f} s while holding")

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

    def sim_restarted(self) -> bool:
        """True when the sim restarted since the episode began (its scene is not this one's)."""
        return self.sim_restarts != self.restarts_at_episode_start


class HrcRosEnv(HrcEnv):
    """:class:`~hrc_task_rl.core.env.HrcEnv` (same spaces, rewards and episode end) over ROS.

    Args:
        node: an rclpy Node spun by the caller in another thread.
        source: ``"sim"`` (ground-truth topics) or ``"perception"``.
        tasks_topic, arms_topic: override the source's topics.
        reset_service, action_name: the sim's reset service and the motion server's action.
        num_blocks, human_model, human_params: the ResetEpisode request.
        timeout: wall seconds to wait for services, servers and first messages.
        task_timeout: wall seconds one pick-and-drop may take.
        goal_check, inflation: the goal check by name (``"motion"`` or ``"column"``) and its
            arm inflation, metres (keep it equal to the motion server's ``inflation``).
        num_to_pick, max_steps, arm_marking, weights (dict), occupied_hold, scene: as HrcEnv.
    """

    def __init__(self, node: Node, source: str = "sim", tasks_topic: str | None = None,
                 arms_topic: str | None = None, reset_service: str = "/sim/reset_episode",
                 action_name: str = "/motion/execute_task", num_blocks: int = 12,
                 human_model: str = "gaussian", human_params: dict | None = None,
                 num_to_pick: int = 6, max_steps: int = 20, arm_marking: str = "footprint",
                 weights: dict | None = None, occupied_hold: float = 1.0,
                 timeout: float = 30.0, task_timeout: float = 300.0,
                 goal_check: str = "motion", inflation: float = 0.02,
                 scene: SceneConfig | None = None) -> None:
        if source not in SOURCES:
            raise ValueError(f"source must be one of {sorted(SOURCES)}, got {source!r}")
        scene = scene or SceneConfig()
        group = ReentrantCallbackGroup()
        default_tasks, default_arms = SOURCES[source]
        world = RosTaskWorld(node, tasks_topic or default_tasks, arms_topic or default_arms,
                             reset_service, num_blocks, num_to_pick, human_model, human_params,
                             timeout, group)
        executor = RosTaskExecutor(node, world, action_name, scene.block_size, timeout,
                                   task_timeout, group)
        super().__init__(world, executor, make_goal_check(goal_check, scene, inflation),
                         scene=scene, num_to_pick=num_to_pick,
                         max_steps=max_steps, weights=RewardWeights(**(weights or {})),
                         arm_marking=arm_marking, occupied_hold=occupied_hold)
        self.node = node
        self.human_model = human_model

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        observation, info = super().reset(seed=seed, options=options)
        # A sim restart before this reset belongs to the previous episode.
        self.executor.restarts_at_episode_start = self.executor.sim_restarts
        return observation, info
