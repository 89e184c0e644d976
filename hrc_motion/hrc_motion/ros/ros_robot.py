"""`RobotInterface` over ROS: the executor's robot when it runs in the motion_server node.

- joint state: ``/joint_states`` (sensor_msgs/JointState, panda_joint1..7 by name);
- human arms: ``/perception/human_arms`` (hrc_interfaces/HumanArms; remap to
  ``/sim/human_arms`` for the sim's ground truth);
- commands: ``/arm_controller/joint_trajectory`` (trajectory_msgs/JointTrajectory), one point
  reaching the tick's waypoint after one control period, published on each tick whose waypoint
  differs from the last one sent (JointTrajectoryController semantics: each new trajectory
  replaces the running one, and the controller holds the end point of the last one, so an
  unchanged waypoint — a hold — needs no new trajectory);
- gripper: the ``/gripper/command`` service (hrc_interfaces/GripperCommand);
- safety truth: ``/sim/safety`` (hrc_interfaces/SimSafety, the simulator's PyBullet contacts and
  separation per tick; node parameter ``safety_topic``, "" = off). While it is published,
  `tick_safety()` reports it, so ExecuteTask results carry the sim's contacts and minimum
  separation exactly as the in-process robot does (World truth). A real robot has no such
  topic: `tick_safety()` is None and the executor falls back to its model distance.

Robot time (`now()`) is the stamp of the latest JointState: sim time with the sim, ROS time
on a real robot — the clock the HumanArms stamps use too, so the staleness test compares like
with like.

One control tick = `tick()`: publish the command chosen for this tick (`send` / `hold` only
record it), then block until a JointState at least half a period newer arrives, then wait up
to ``arms_wait`` wall seconds for the human arms of that same instant (the sim publishes
them right after the joint state). This works unchanged in both sim clock modes: in
``realtime`` the sim steps every control period and applies the latest command; in ``sync``
the sim waits after each state for an acknowledgement, and the JointTrajectory published on a
tick is that acknowledgement (a tick without a new waypoint publishes ``/sim/tick_ack`` with the
state's stamp instead). Gripper calls do not advance a sync sim. Because commands only leave
in `tick()`, robot time passes exactly as in-process (`InProcessRobot`): same seed, same ticks.

The per-tick topics (joint state, human arms, safety truth) are read by the thread running
the executor's loop (the motion server's action callback), not by the node's executor: their
subscriptions belong to a private node (``<node>_robot_io``, topic names resolved — remapped —
by ``node``) that no executor spins, and `tick()`, `wait_for_state()` and `synchronise()` wait
on exactly those three and take what arrived. A tick so costs its three messages and no
executor wake-ups or thread hand-offs; `tick()` waits on the joint state alone (the sim
publishes a tick's arms and safety truth before it) and then takes all three. Between those
calls the robot's state is the one read last (a realtime robot's newer states wait in the
subscriptions' queues; the safety truth's holds ``SAFETY_HISTORY`` ticks). The gripper's
service client stays on ``node``, in the given callback group: `gripper()` waits for the
response that the node's executor receives.
"""

from __future__ import annotations

import collections
import contextlib
import math
import threading
import time

import numpy as np
import rclpy
from hrc_domain.ros import cdr
from hrc_domain.ros.conversions import read_human_arms, seconds, stamp_seconds
from hrc_domain.ros.entities import lean_publisher, lean_subscription
from hrc_domain.types import HumanArmsState
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState
from std_msgs.msg import Header
from trajectory_msgs.msg import JointTrajectory

from hrc_interfaces.msg import HumanArms, SimSafety
from hrc_interfaces.srv import GripperCommand

from ..core.robot_interface import GripperOutcome, SafetySample, hold_configuration
from . import conversions

# Positions in RosRobot._subscriptions.
_JOINT_STATES, _HUMAN_ARMS, _SIM_SAFETY = 0, 1, 2


class RobotTimeout(RuntimeError):
    """The robot (driver or sim) stopped answering."""


class RosRobot:
    """The motion server's robot, over topics and a service of ``node``.

    Args:
        node: the owning rclpy Node (this object never spins it).
        control_period: seconds per control tick (the sim's control period).
        callback_group: group of the gripper client.
        state_timeout: wall seconds `tick()` waits for a newer JointState before raising.
        gripper_timeout: wall seconds a gripper call may take before raising.
        arms_wait: wall seconds `tick()` waits for human arms (and, once the safety topic
            has been seen, the safety truth) as new as the joint state.
        safety_topic: SimSafety topic ("" = none). None: the node's parameter
            ``safety_topic`` when the node declares one, else "/sim/safety".
        frame_id: the robot base frame; human arms stamped with another (non-empty) frame
            are dropped (they would be misplaced obstacles).
    """

    SAFETY_HISTORY = 256  # SimSafety ticks kept (8.5 s at 30 Hz): covers any single tick()
    _WAIT_SLICE = 0.1  # wall s per wait on the subscriptions (a shutdown is noticed within it)

    def __init__(self, node, control_period: float, callback_group=None,
                 state_timeout: float = 5.0, gripper_timeout: float = 15.0,
                 arms_wait: float = 0.1, safety_topic: str | None = None,
                 frame_id: str = "world") -> None:
        if not control_period > 0.0:
            raise ValueError(f"control_period must be > 0 s, got {control_period}")
        self._node = node
        self._period = float(control_period)
        self._state_timeout = float(state_timeout)
        self._gripper_timeout = float(gripper_timeout)
        self._arms_wait = float(arms_wait)
        self._frame_id = str(frame_id)
        self._condition = threading.Condition()
        self._q: np.ndarray | None = None
        self._stamp = -np.inf
        self._stamp_msg = None
        self._states_received = 0
        self._arms: HumanArmsState | None = None
        self._last_command: np.ndarray | None = None
        self._last_command_stamp = -np.inf  # robot time the last trajectory was published at
        self._answered_stamp = -np.inf  # the state the last command or acknowledgement answered
        self._pending: np.ndarray | None = None
        self._trajectory = conversions.TrajectoryBuffer(self._period)
        self.dropped_messages = 0
        self._joint_state_reader = conversions.JointStateReader()
        self._trajectory_pub = lean_publisher(
            node, JointTrajectory, "/arm_controller/joint_trajectory", 10)
        self._ack_pub = lean_publisher(node, Header, "/sim/tick_ack", 10)
        self._io_node = rclpy.create_node(
            f"{node.get_name()}_robot_io", namespace=node.get_namespace(), context=node.context,
            use_global_arguments=False, start_parameter_services=False, enable_rosout=False)
        self._io_lock = threading.Lock()
        self._subscriptions = [
            (self._subscribe(JointState, "/joint_states", 10), self._on_joint_state),
            (self._subscribe(HumanArms, "/perception/human_arms", 10, raw=True),
             self._on_human_arms)]
        self._gripper_client = node.create_client(GripperCommand, "/gripper/command",
                                                  callback_group=callback_group)
        # Safety truth: (stamp s, tick min distance m, contact during the tick), oldest first.
        self._safety_ticks: collections.deque = collections.deque(maxlen=self.SAFETY_HISTORY)
        self._safety_counted_until = -np.inf  # stamp of the last tick already reported
        self._last_safety: SafetySample | None = None
        if safety_topic is None:
            safety_topic = (str(node.get_parameter("safety_topic").value)
                            if node.has_parameter("safety_topic") else "/sim/safety")
        self.safety_topic = safety_topic
        if safety_topic:
            self._subscriptions.append((self._subscribe(SimSafety, safety_topic,
                                                        self.SAFETY_HISTORY, raw=True),
                                        self._on_sim_safety))
        self._wait_set = _rclpy.WaitSet(len(self._subscriptions), 0, 0, 0, 0, 0,
                                        node.context.handle)

    def _subscribe(self, msg_type, topic: str, depth: int, raw: bool = False):
        """A subscription of the private node to ``topic`` as ``node`` resolves it (``raw``:
        it takes the serialized bytes, read by `hrc_domain.ros.cdr`)."""
        return lean_subscription(self._io_node, msg_type, self._node.resolve_topic_name(topic),
                                 lambda _: None, QoSProfile(depth=depth), raw=raw)

    @property
    def subscribed_topics(self) -> list[str]:
        """The per-tick topics this robot reads (resolved names)."""
        return [subscription.topic_name for subscription, _ in self._subscriptions]

    def publishers_of(self, topic: str) -> str:
        """Who publishes ``topic``, with their QoS: the subscriptions here have no QoS-event
        handlers (nothing spins them), so a driver whose QoS does not match is named this way
        when its messages do not arrive."""
        infos = self._node.get_publishers_info_by_topic(topic)
        if not infos:
            return f"no publisher of {topic}"
        offered = ", ".join(f"{info.node_name}: {info.qos_profile.reliability.name.lower()}/"
                            f"{info.qos_profile.durability.name.lower()}" for info in infos)
        return (f"publishers of {topic} offer (reliability/durability; this robot subscribes "
                f"reliable/volatile): {offered}")

    def close(self) -> None:
        """Destroy the private node of the per-tick subscriptions."""
        self._io_node.destroy_node()

    # ------------------------------------------------------------------ reading
    def _take_all(self) -> None:
        """Hand every message that arrived to its callback, oldest first, per topic."""
        with self._io_lock:
            for subscription, callback in self._subscriptions:
                with subscription.handle:
                    while (taken := subscription.handle.take_message(
                            subscription.msg_type, subscription.raw)) is not None:
                        callback(taken[0])

    def _read_until(self, predicate, timeout: float, wait_on: int | None = None,
                    wait_first: bool = False) -> bool:
        """Take messages until ``predicate()`` (evaluated under the lock) holds; False if it
        still does not after ``timeout`` wall seconds; True at once if it already holds. Between
        takes it waits on the subscription number ``wait_on`` (the one the predicate waits
        for) or on all: the sim publishes a tick's arms and safety truth before its joint
        state, so waiting on the joint state alone wakes once per tick rather than once per
        message, and the take after it usually holds the tick's arms and truth as well.
        ``wait_first``: wait before the first take (what is waited for was just asked for,
        so a take now would find the queues empty; a wait returns at once on a message that
        is there already)."""
        deadline = time.monotonic() + timeout
        waited = (self._subscriptions if wait_on is None
                  else self._subscriptions[wait_on:wait_on + 1])
        with self._condition:
            if predicate():
                return True
        take = not wait_first
        while True:
            if take:
                self._take_all()
                with self._condition:
                    if predicate():
                        return True
            take = True
            remaining = deadline - time.monotonic()
            if remaining <= 0 or not self._node.context.ok():
                return False
            with self._io_lock, contextlib.ExitStack() as handles:
                self._wait_set.clear_entities()
                for subscription, _ in waited:
                    handles.enter_context(subscription.handle)
                    self._wait_set.add_subscription(subscription.handle)
                self._wait_set.wait(int(min(remaining, self._WAIT_SLICE) * 1e9))

    # ------------------------------------------------------------------ callbacks
    def _on_joint_state(self, msg: JointState) -> None:
        try:
            q = self._joint_state_reader.arm_positions(msg)
        except ValueError as exc:
            self.dropped_messages += 1
            self._node.get_logger().warning(f"dropping /joint_states: {exc}",
                                            throttle_duration_sec=5.0)
            return
        stamp = stamp_seconds(msg.header.stamp)
        with self._condition:
            # The latest message wins, even going back in time (a restarted driver clock).
            self._q, self._stamp, self._stamp_msg = q, stamp, msg.header.stamp
            self._states_received += 1
            self._condition.notify_all()

    def _on_human_arms(self, msg: HumanArms | bytes) -> None:
        try:
            frame_id, arms = read_human_arms(msg)
            conversions.check_frame(frame_id, self._frame_id, "human arms")
        except ValueError as exc:
            self.dropped_messages += 1
            self._node.get_logger().warning(f"dropping human arms: {exc}",
                                            throttle_duration_sec=5.0)
            return
        with self._condition:
            self._arms = arms
            self._condition.notify_all()

    def _on_sim_safety(self, msg: SimSafety | bytes) -> None:
        fields = cdr.sim_safety_fields(msg) if isinstance(msg, bytes) else None
        if fields is not None:
            sec, nanosec, _, (tick_contacts, _, _), (distance, _) = fields
            stamp = seconds(sec, nanosec)
        else:
            if isinstance(msg, bytes):
                msg = cdr.deserialize(msg, SimSafety)
            stamp, distance = stamp_seconds(msg.header.stamp), msg.tick_min_distance
            tick_contacts = msg.tick_contacts
        # inf is "nothing within range"; -inf or NaN is no distance at all.
        if not (distance > -math.inf and math.isfinite(stamp)):
            self.dropped_messages += 1
            self._node.get_logger().warning(
                f"dropping sim safety: distance {distance} or bad stamp",
                throttle_duration_sec=5.0)
            return
        with self._condition:
            if self._safety_ticks and stamp <= self._safety_ticks[-1][0]:
                if stamp == self._safety_ticks[-1][0]:
                    return  # a sync sim re-publishing the state it waits on
                self._safety_ticks.clear()  # the sim restarted: its clock went back
            self._safety_ticks.append((stamp, float(distance), tick_contacts > 0))
            self._condition.notify_all()

    # ------------------------------------------------------------------ RobotInterface
    @property
    def control_period(self) -> float:
        return self._period

    def wait_for_state(self, timeout: float) -> bool:
        """Block up to ``timeout`` wall seconds for a first JointState."""
        return self._read_until(lambda: self._q is not None, timeout)

    def synchronise(self, timeout: float) -> bool:
        """Catch up with the robot's state before a task: take what arrived; unless the state
        held then is one this robot has not answered yet, wait up to ``timeout`` for a newer
        JointState. Then (``arms_wait``) wait for its arms. False when no newer state came
        (the state held is then the latest there is).

        A task must start from the state the robot is in now. A ``sync`` sim waits for an
        answer (a command or an acknowledgement) to the newest state it published, and this
        robot is the controller that answers: a state it has not answered is that newest one,
        and none newer comes before it does, so the task starts at once. A reset publishes
        its state before it answers the reset's caller, so that state is here before a goal
        sent after the reset. A state this robot already answered (or one from a clock that
        went back) may have a successor on its way: commands computed from the older state
        would be applied a tick late, so the same seed would not give the same run; the wait
        covers that. A realtime robot publishes every period anyway.
        """
        self._take_all()
        with self._condition:
            received = self._states_received
            unanswered = self._stamp > self._answered_stamp + 0.5 * self._period
        if not unanswered and not self._read_until(lambda: self._states_received > received,
                                                   timeout):
            return False
        with self._condition:
            target = self._stamp - 0.5 * self._period
        self._read_until(lambda: self._arms is not None and self._arms.stamp >= target,
                         self._arms_wait)
        return True

    def now(self) -> float:
        with self._condition:
            return float(self._stamp)

    def joint_positions(self) -> np.ndarray:
        with self._condition:
            if self._q is None:
                raise RobotTimeout("no /joint_states received yet")
            return self._q.copy()

    def human_arms(self) -> HumanArmsState | None:
        with self._condition:
            return self._arms

    def send(self, q_target: np.ndarray) -> None:
        self._pending = np.asarray(q_target, dtype=float).reshape(7).copy()

    def hold(self) -> None:
        self.send(hold_configuration(self.joint_positions()) if self._last_command is None
                  else self._last_command)

    def forget_command(self) -> None:
        self._last_command = None
        self._last_command_stamp = -np.inf
        self._pending = None
        self._take_all()
        with self._condition:  # a move starts: safety truth counts from the current state on
            self._safety_counted_until = self._stamp

    def tick(self) -> None:
        with self._condition:
            start, start_msg, count = self._stamp, self._stamp_msg, self._states_received
        command, self._pending = self._pending, None
        # An unchanged waypoint is re-sent only if the robot clock went back since it was (a
        # restarted driver or sim holds its own start pose, not our last trajectory's end).
        if command is not None and not (
                self._last_command is not None and start >= self._last_command_stamp
                and np.array_equal(command, self._last_command)):
            self._last_command, self._last_command_stamp = command, start
            self._trajectory_pub.publish(self._trajectory.fill(command))
        elif start_msg is not None:
            self._ack_pub.publish(Header(stamp=start_msg))
        self._answered_stamp = start  # (-inf while no state came: nothing was answered)
        # Half a period of slack: stamps are rounded to the sim's physics step.
        # A state from a clock that went back (the sim reset or restarted while this tick
        # began) is the next state too: waiting for one newer than ``start`` would wait for
        # ever (a task right after a reset on a restarted sim would time out).
        newer = self._read_until(
            lambda: self._stamp >= start + 0.5 * self._period or (
                self._states_received > count and self._stamp < start - 0.5 * self._period),
            self._state_timeout, _JOINT_STATES, wait_first=True)
        if not newer:
            raise RobotTimeout(f"no new /joint_states for {self._state_timeout:.1f} s "
                               f"({self.publishers_of(self._subscriptions[0][0].topic_name)})")
        with self._condition:
            target = self._stamp - 0.5 * self._period
        self._read_until(lambda: self._arms is not None and self._arms.stamp >= target,
                         self._arms_wait, _HUMAN_ARMS)
        if self._safety_ticks:  # the sim publishes safety truth: wait for this tick's
            self._read_until(lambda: self._safety_ticks[-1][0] >= target, self._arms_wait,
                             _SIM_SAFETY)
        with self._condition:
            self._last_safety = self._collect_safety(start)

    def _collect_safety(self, start: float) -> SafetySample | None:
        """The sim's safety truth of the ticks since the last report (lock held), or None.

        In sync mode that is exactly the tick just waited for; in realtime mode every sim tick
        since the previous report within the move, so no contact between two controller
        ticks is missed.
        """
        if self._safety_counted_until > start:
            self._safety_counted_until = start  # the robot clock went back (restart)
        ticks = []  # (stamps increase along the history: read back from its newest end)
        for stamp, distance, contact in reversed(self._safety_ticks):
            if stamp <= self._safety_counted_until:
                break
            if stamp <= self._stamp:
                ticks.append((distance, contact))
        if not ticks:
            if self._safety_ticks:
                self._node.get_logger().warning(
                    "no sim safety truth for this tick: using the model distance",
                    throttle_duration_sec=5.0)
            return None
        self._safety_counted_until = self._stamp
        return SafetySample(min(d for d, _ in ticks), any(c for _, c in ticks))

    def tick_safety(self) -> SafetySample | None:
        """The sim's truth over the last tick (min separation, contact), None without it."""
        with self._condition:
            return self._last_safety

    def gripper(self, close: bool, width: float = 0.0) -> GripperOutcome:
        """Call /gripper/command; a lost response is retried (open/close are idempotent)."""
        if not self._gripper_client.wait_for_service(timeout_sec=self._gripper_timeout):
            raise RobotTimeout("/gripper/command is not available")
        request = GripperCommand.Request(
            command=GripperCommand.Request.CLOSE if close else GripperCommand.Request.OPEN,
            width=float(width))
        attempts = 3
        for attempt in range(1, attempts + 1):
            done = threading.Event()
            future = self._gripper_client.call_async(request)
            future.add_done_callback(lambda _, event=done: event.set())
            if done.wait(self._gripper_timeout / attempts):
                response = future.result()
                return GripperOutcome(bool(response.success), bool(response.holding),
                                      int(response.held_id), str(response.message))
            self._gripper_client.remove_pending_request(future)
            self._node.get_logger().warning(
                f"/gripper/command: no answer (attempt {attempt} of {attempts})")
        raise RobotTimeout(f"/gripper/command gave no answer in {self._gripper_timeout} s")
