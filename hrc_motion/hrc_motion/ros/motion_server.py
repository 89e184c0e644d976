"""motion_server: the ExecuteTask action over the re-RRT* executor (pick-and-drop of one block)
and the StandBy action (the robot waits, retreating from a near arm).

Action ``/motion/execute_task`` (hrc_interfaces/ExecuteTask). One goal at a time, across both
actions: a goal that arrives while another runs — a task or a stand-by — is **rejected** (the
running task is never interrupted half-way through a grasp). Feedback carries the phase
(approach | descend | grasp | lift | transfer | release | done) and the replans so far.
Cancel is honoured at the next control tick: the robot holds, a held block is released, the
goal ends CANCELED.

Bad goals — NaN/inf targets, a target outside the table workspace, an unknown task id (not in
the latest ``/perception/tasks``), an IK failure — are accepted and immediately ABORTED with a
result whose ``message`` says why; the robot does not move. An executed task ends SUCCEEDED
when the block was dropped in the bin, ABORTED otherwise (``goal_collision`` and ``message``
say why); the result fields are filled in either case.

Action ``/motion/stand_by`` (hrc_interfaces/StandBy): the executor's ``stand_by(duration)``,
the wait of the task planner after an occupied goal — every control tick the robot holds, or,
on fresh arm data closer than ``retreat_margin``, takes a checked retreat step away from the
arm (as in-process). ``duration`` (robot s) must be finite and in [0, ``max_stand_by``]; a bad
one is accepted and ABORTED with a message. Feedback counts the ticks done (sent after the
first tick and every 0.5 s of robot time); cancel ends the goal CANCELED at the next tick; a
robot that stops answering ABORTs it with ``fault`` set.

Topics: subscribes ``/joint_states``, ``/perception/human_arms`` (remap to ``/sim/human_arms``
for ground truth) and ``/perception/tasks`` (remap to ``/sim/tasks``; the newest valid list
of those that arrived is taken when a goal arrives) — arms and task lists must be in
``frame_id`` (or carry an empty frame), bad ones are dropped with a throttled warning; publishes
``/arm_controller/joint_trajectory`` and the current end-effector path on
``/motion/path_markers`` (visualization_msgs/MarkerArray); calls ``/gripper/command``.
The same code runs with the sim in ``realtime`` and ``sync`` clock mode (see ros_robot.py).
"""

from __future__ import annotations

import math
import threading
import time

import numpy as np
import rclpy
from hrc_domain.ros.entities import PolledTopic, lean_publisher
from hrc_domain.startup import cell_from_parameter, exit_on_bad_configuration
from rcl_interfaces.msg import SetParametersResult
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from visualization_msgs.msg import MarkerArray

from hrc_interfaces.action import ExecuteTask, StandBy
from hrc_interfaces.msg import TaskObjectArray

from ..core.kinematics import GRASP_FRAME, forward_kinematics_batch
from ..core.stack import build_stack
from . import conversions
from .executors import MultiThreadedExecutor
from .ros_robot import RobotTimeout, RosRobot

# Parameter name -> default (mirrored in config/motion.yaml).
PARAMETERS: dict[str, object] = {
    "strategy": "re-rrt",
    "lookahead": 10,
    "replan_period": 5,
    "planner": "RRTstar",
    "planning_time": 0.5,
    "planning_iterations": 0,
    "inflation": 0.02,
    "max_obstacle_age": 0.5,
    "control_rate": 30.0,
    "latency_charge": "measured",
    "fixed_latency": 0.1,
    "max_duration": 20.0,
    "max_stand_by": 60.0,  # robot s, the longest StandBy goal accepted
    "speed_scale": 0.5,
    "retreat": True,
    "retreat_margin": 0.06,
    "retreat_horizon": 0.3,
    "rejoin_patience": 0,
    "predict_arms": True,
    "max_human_speed": 1.0,
    "seed": 1,
    "frame_id": "world",
    "state_timeout": 5.0,
    "arms_wait": 0.25,
    # wall s a goal waits for its task id on /perception/tasks (the client may have seen a
    # newer list than this node, e.g. right after start-up or a reset)
    "task_wait": 2.0,
    "marker_every": 5,
    # SimSafety truth (hrc_sim's /sim/safety) for result contacts/min distance; "" = off
    # (a real robot: the collision model's distance is used).
    "safety_topic": "/sim/safety",
    "cell_file": "",  # the cell YAML (hrc_interfaces/cells); "" = the paper's table
}


def node_settings_error(value: dict) -> str:
    """Why the node's own parameters (those not checked by the motion stack's configs) are
    invalid, naming the parameter; "" when they are valid."""
    for name in ("control_rate", "state_timeout"):
        if not (math.isfinite(value[name]) and value[name] > 0):
            return f"{name} must be finite and > 0, got {value[name]}"
    for name in ("max_stand_by", "arms_wait", "task_wait"):
        if not (math.isfinite(value[name]) and value[name] >= 0):
            return f"{name} must be finite and >= 0, got {value[name]}"
    if value["marker_every"] < 1:
        return f"marker_every must be >= 1 control tick, got {value['marker_every']}"
    if not value["frame_id"]:
        return "frame_id must name the robot base frame, got ''"
    return ""


# Wall seconds a task waits for a state newer than the one held when this robot already
# answered that one (RosRobot.synchronise): long enough for one in flight, short enough to add
# little when none comes (a sync sim only re-publishes its state every sync.republish_period).
SYNCHRONISE_WAIT = 0.1

# Wall seconds between two looks at the task list while a goal waits for its task id.
TASK_POLL_PERIOD = 0.002

# Task lists kept between two reads (the newest valid one is used): more than arrive between
# two goals, a flood of bad ones included.
TASK_HISTORY = 64

# Robot seconds between two StandBy feedbacks (after the first tick's): a feedback every tick
# would be one more message per control tick for the client's executor to take.
STAND_BY_FEEDBACK_PERIOD = 0.5


class MotionServer(Node):
    """Serves ExecuteTask with the re-RRT* (or fixed-k) pick-and-drop."""

    def __init__(self) -> None:
        super().__init__("motion_server")
        for name, default in PARAMETERS.items():
            self.declare_parameter(name, default)
        value = {name: self.get_parameter(name).value for name in PARAMETERS}
        self.add_on_set_parameters_callback(self._on_set_parameters)
        error = node_settings_error(value)
        if error:
            raise ValueError(error)
        self.stack_config = conversions.stack_config_from_parameters(value)
        scene = cell_from_parameter(value["cell_file"])
        executor_config = self.stack_config.executor
        self.frame_id = str(value["frame_id"])
        self.marker_every = int(value["marker_every"])
        self.task_wait = float(value["task_wait"])
        self.max_stand_by = float(value["max_stand_by"])

        self.group = ReentrantCallbackGroup()
        self.robot = RosRobot(self, 1.0 / float(value["control_rate"]), self.group,
                              state_timeout=float(value["state_timeout"]),
                              arms_wait=float(value["arms_wait"]),
                              safety_topic=str(value["safety_topic"]),
                              frame_id=str(value["frame_id"]))
        self._goal_lock = threading.Lock()
        self._busy = False
        self._cancel_requested = False
        self._on_stop_poll = None  # called at each should_stop poll (once per tick)
        self._blocks: dict = {}
        self._blocks_changed = threading.Condition()
        self._path_calls = 0
        stack = build_stack(self.robot, self.stack_config, scene,
                            should_stop=self._should_stop)
        self.executor_core = stack.executor
        self.executor_core.on_path = self._publish_path
        self.pick_and_drop = stack.pick_and_drop

        self.marker_pub = lean_publisher(self, MarkerArray, "/motion/path_markers", 10)
        # The task list is read when a goal arrives, not on every message (with a settling
        # block, the sim's changes on most ticks): the newest valid one of those that arrived.
        self._tasks_topic = PolledTopic(self, TaskObjectArray, "/perception/tasks", "tasks",
                                        depth=TASK_HISTORY, raw=True)
        self.action_server = ActionServer(
            self, ExecuteTask, "/motion/execute_task",
            execute_callback=self._gated(self._run_goal),
            goal_callback=lambda goal: self._claim(f"task {goal.task_id}"),
            cancel_callback=self._on_cancel,
            callback_group=self.group)
        self.stand_by_server = ActionServer(
            self, StandBy, "/motion/stand_by", execute_callback=self._gated(self._run_stand_by),
            goal_callback=lambda goal: self._claim(f"stand-by of {goal.duration} s"),
            cancel_callback=self._on_cancel,
            callback_group=self.group)
        self.get_logger().info(
            f"motion_server ready: strategy {executor_config.strategy}, planner "
            f"{self.stack_config.planner}, m={executor_config.lookahead}, "
            f"{value['control_rate']} Hz")

    def destroy_node(self) -> None:
        self.robot.close()
        self._tasks_topic.destroy()
        super().destroy_node()

    def _on_set_parameters(self, params) -> SetParametersResult:
        # The executor is built once from the parameters; changing them live is refused.
        names = ", ".join(p.name for p in params)
        return SetParametersResult(
            successful=False, reason=f"motion_server parameters are read at start ({names}): "
                                     "restart the node to change them")

    # ------------------------------------------------------------------ subscriptions
    def _on_tasks(self, msg: TaskObjectArray) -> bool:
        """Validate and keep ``msg``; False (with a warning) when it is dropped."""
        try:
            conversions.check_frame(msg.header.frame_id, self.frame_id, "task list")
            blocks = conversions.blocks_from_msg(msg)
        except ValueError as exc:
            self.get_logger().warning(f"dropping task list: {exc}", throttle_duration_sec=5.0)
            return False
        with self._blocks_changed:
            self._blocks = blocks
            self._blocks_changed.notify_all()
        return True

    def _publish_path(self, path: np.ndarray) -> None:
        self._path_calls += 1
        if self._path_calls % self.marker_every or not self.marker_pub.get_subscription_count():
            return  # (nobody shows the path: no forward kinematics, no message)
        points = (forward_kinematics_batch(path[::3])[:, GRASP_FRAME, :3, 3] if len(path)
                  else np.empty((0, 3)))
        self.marker_pub.publish(conversions.path_markers(
            points, self.frame_id, self.get_clock().now().to_msg(), replanned=False))

    # ------------------------------------------------------------------ actions
    def _claim(self, what: str) -> GoalResponse:
        """The one-goal-at-a-time gate of both actions: accept ``what`` if no goal runs."""
        with self._goal_lock:
            if self._busy:
                self.get_logger().warning(f"rejecting {what}: another goal is running")
                return GoalResponse.REJECT
            self._busy = True
            self._cancel_requested = False
        return GoalResponse.ACCEPT

    def _gated(self, run):
        """An execute callback: ``run(goal_handle)``, then open the gate for the next goal."""
        def execute(goal_handle):
            try:
                return run(goal_handle)
            finally:
                with self._goal_lock:
                    self._on_stop_poll = None
                    self._busy = False
        return execute

    def _should_stop(self) -> bool:
        """The executor's cancel poll (once per control tick)."""
        if self._on_stop_poll is not None:
            self._on_stop_poll()
        return self._cancel_requested


    def _on_cancel(self, goal_handle) -> CancelResponse:
        self._cancel_requested = True
        return CancelResponse.ACCEPT

    def _goal_error(self, goal) -> tuple[str, float | None]:
        """Why the goal cannot be executed ("" if it can) and the block's yaw if known."""
        target = conversions.target_from_goal(goal)
        error = self.pick_and_drop.target_error(target)
        if error:
            return error, None
        deadline = time.monotonic() + self.task_wait
        while True:
            self._tasks_topic.take_newest(self._on_tasks)
            with self._blocks_changed:
                block = self._blocks.get(int(goal.task_id))
            if block is not None or time.monotonic() >= deadline:
                break
            time.sleep(TASK_POLL_PERIOD)
        if block is None:
            with self._blocks_changed:
                known = sorted(self._blocks)
            if not known:
                return (f"unknown task id {goal.task_id}: no task list received on "
                        "/perception/tasks yet"), None
            return f"unknown task id {goal.task_id} (known ids: {known})", None
        return "", float(block.yaw)

    def _robot_ready(self) -> str:
        """Wait for the robot's state and catch up with it ("" when ready, else why not)."""
        if not self.robot.wait_for_state(timeout=5.0):
            return ("no /joint_states received: is the robot (or sim) running? ("
                    f"{self.robot.publishers_of(self.robot.subscribed_topics[0])})")
        self.robot.synchronise(timeout=SYNCHRONISE_WAIT)
        return ""

    def _run_goal(self, goal_handle):
        goal = goal_handle.request
        error, yaw = self._goal_error(goal)
        if error:
            self.get_logger().warning(f"task {goal.task_id} rejected: {error}")
            goal_handle.abort()
            return conversions.rejection_msg(error)
        reason = self._robot_ready()
        if reason:
            self.get_logger().error(f"task {goal.task_id}: {reason}")
            goal_handle.abort()
            return conversions.robot_fault_msg(reason)

        def feedback(phase: str, replans: int) -> None:
            goal_handle.publish_feedback(ExecuteTask.Feedback(phase=phase, replans=replans))

        try:
            result = self.pick_and_drop.run(int(goal.task_id),
                                            conversions.target_from_goal(goal), yaw, feedback)
        except RobotTimeout as exc:
            self.get_logger().error(f"task {goal.task_id}: {exc}")
            goal_handle.abort()
            return conversions.robot_fault_msg(str(exc))
        self.marker_pub.publish(conversions.path_markers(
            np.empty((0, 3)), self.frame_id, self.get_clock().now().to_msg(), False))
        message = conversions.result_msg(result)
        if self._cancel_requested:
            goal_handle.canceled()
        elif result.success:
            goal_handle.succeed()
        else:
            goal_handle.abort()
        self.get_logger().info(
            f"task {goal.task_id}: {result.message} (replans {result.replans}, planning "
            f"failures {result.planning_failures}, {result.duration:.2f} s)")
        return message

    def _run_stand_by(self, goal_handle):
        duration = float(goal_handle.request.duration)
        error = conversions.stand_by_duration_error(duration, self.max_stand_by)
        if error:
            self.get_logger().warning(f"stand-by rejected: {error}")
            goal_handle.abort()
            return conversions.stand_by_rejection_msg(error)
        reason = self._robot_ready()
        if reason:
            self.get_logger().error(f"stand-by: {reason}")
            goal_handle.abort()
            return conversions.stand_by_rejection_msg(reason, fault=True)
        polls = 0
        every = max(1, round(STAND_BY_FEEDBACK_PERIOD / self.robot.control_period))

        def feedback() -> None:  # polled before each tick: the ticks done so far
            nonlocal polls
            if polls == 1 or (polls and polls % every == 0):
                goal_handle.publish_feedback(StandBy.Feedback(ticks_done=polls))
            polls += 1

        self._on_stop_poll = feedback
        try:
            result = self.executor_core.stand_by(duration)
        except RobotTimeout as exc:
            self.get_logger().error(f"stand-by: {exc}")
            goal_handle.abort()
            return conversions.stand_by_rejection_msg(str(exc), fault=True)
        if self._cancel_requested:
            goal_handle.canceled()
        else:
            goal_handle.succeed()
        if result.retreat_ticks:
            self.get_logger().info(f"stand-by of {duration:g} s: {result.ticks} ticks, "
                                   f"{result.retreat_ticks} retreating from an arm")
        return conversions.stand_by_result_msg(result)


def main(args=None) -> None:
    rclpy.init(args=args)
    node = None
    executor = MultiThreadedExecutor(num_threads=4)
    try:
        with exit_on_bad_configuration("motion_server", ParameterException):
            node = MotionServer()
        executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
