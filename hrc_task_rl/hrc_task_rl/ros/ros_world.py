"""RosTaskWorld: the task planner's view of the scene over the sim's reset service and topics."""

from __future__ import annotations

import time

from hrc_domain.types import Block, HumanArmsState
from rclpy.node import Node
from std_srvs.srv import Trigger

from hrc_interfaces.msg import HumanArms, TaskObjectArray
from hrc_interfaces.srv import ResetEpisode

from . import conversions
from .waiting import Latest, PolledTopic, wait_future

RESET_RETRY = 5.0  # wall s before an unanswered reset request is sent again
# Task lists (and arms) kept between two reads (the newest valid one is used): more than
# arrive during an RL step, a flood of bad ones included.
TASK_HISTORY = 64
ARMS_POLL_PERIOD = 0.002  # wall s between two looks for the first arms after a reset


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
        self._tasks, self._arms = Latest(), Latest()
        self._reset_blocks: tuple[Block, ...] = ()
        self._tasks_at_reset = 0
        self._reset_client = node.create_client(ResetEpisode, reset_service,
                                                callback_group=callback_group)
        # A perception node in the graph still tracks the previous layout after a reset; it is
        # told to forget it (optional: ground-truth graphs have no perception node).
        self._perception_reset_client = (
            node.create_client(Trigger, perception_reset_service, callback_group=callback_group)
            if perception_reset_service else None)
        # The task list and the arms are read when the env decides (once per RL step), not on
        # every message; taken as bytes, so only the newest valid one is deserialised (an RL
        # step holds about a hundred ticks: a full history of arms).
        self._tasks_topic = PolledTopic(node, TaskObjectArray, tasks_topic, "tasks",
                                        depth=TASK_HISTORY, raw=True)
        self._arms_topic = PolledTopic(node, HumanArms, arms_topic, "arms", depth=TASK_HISTORY,
                                       raw=True)

    def _on_tasks(self, msg: TaskObjectArray) -> bool:
        """Validate and keep ``msg``; False (with a warning) when it is dropped."""
        try:
            self._tasks.put(conversions.remaining_from_msg(msg))
        except ValueError as exc:
            self.node.get_logger().warn(f"dropping task list: {exc}", throttle_duration_sec=5.0)
            return False
        return True

    def _on_arms(self, msg: HumanArms | None) -> bool:
        if msg is None:
            return False
        try:
            self._arms.put(conversions.human_arms_from_msg(msg))
        except ValueError as exc:
            self.node.get_logger().warn(f"dropping human arms: {exc}", throttle_duration_sec=5.0)
            return False
        return True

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
        self._arms_topic.take_all()  # the previous episode's
        response = self._call_reset(request)
        if not response.success:
            raise RuntimeError(f"{name} refused the episode: {response.message}")
        self._reset_blocks = conversions.blocks_from_reset(response)
        self._reset_perception()
        # what arrived up to the reset's answer is not this episode's news
        self._tasks_topic.take_newest(self._on_tasks)
        self._tasks_at_reset = self._tasks.count
        self.picked = set()
        deadline = time.monotonic() + self.timeout
        while not self._arms_topic.take_newest(self._on_arms):
            if time.monotonic() >= deadline:
                raise TimeoutError(f"no valid human arms on {self._arms_topic.topic} within "
                                   f"{self.timeout:.0f} s after the reset")
            time.sleep(ARMS_POLL_PERIOD)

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
                return wait_future(future, max(wait, 0.0), name)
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
        reply = wait_future(client.call_async(Trigger.Request()), self.timeout, client.srv_name)
        if not reply.success:
            raise RuntimeError(f"{client.srv_name} failed: {reply.message}")

    def remaining_blocks(self) -> tuple[Block, ...]:
        self._tasks_topic.take_newest(self._on_tasks)
        with self._tasks.condition:
            fresh = self._tasks.count > self._tasks_at_reset
            blocks = self._tasks.value if fresh else self._reset_blocks
        return tuple(b for b in blocks if b.id not in self.picked)

    def close(self) -> None:
        """Release the polled subscriptions (the node itself is the caller's)."""
        self._tasks_topic.destroy()
        self._arms_topic.destroy()

    def human_arms(self) -> HumanArmsState:
        self._arms_topic.take_newest(self._on_arms)
        with self._arms.condition:
            if self._arms.value is None:
                raise RuntimeError(f"no human arms received on {self._arms_topic.topic} yet")
            return self._arms.value
