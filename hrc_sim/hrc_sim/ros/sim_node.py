"""sim_node: the PyBullet HRC World behind the interfaces of a real Panda stack.

Publishes (all stamped with sim time, the time it publishes on /clock):
  /joint_states (sensor_msgs/JointState, panda_joint1..7 + 2 fingers) and /clock every tick,
  /sim/human_arms (HumanArms, ground truth) and /sim/safety (SimSafety: the PyBullet
  robot-human contacts and separation of the tick and the episode) every tick,
  /human/skeleton (Skeleton, ZED_BODY_18) every tick while it has a subscriber,
  /sim/tasks (TaskObjectArray, every block with its state; transient local) when the task list
  changes (a block's state, or an on-table block's pose) and at least every
  TASKS_HEARTBEAT s of sim time,
  /sim/markers (MarkerArray) at ``markers_rate`` and /camera/image_raw (rgb8) +
  /camera/camera_info at ``camera_rate`` (Hz of sim time, 0 = off; in realtime mode rendered by a
  child process unless ``camera_worker`` is false, so the image follows its stamp by the render
  time), /camera/pose (PoseStamped,
  the optical frame in ``frame_id``; transient local).
Subscribes /arm_controller/joint_trajectory (JointTrajectoryController semantics) and, in
sync mode, /sim/tick_ack (std_msgs/Header). Serves /gripper/command and /sim/reset_episode.

Clock modes (parameter ``clock_mode``):
  realtime: a steady wall timer steps the World every control_period / real_time_factor.
  sync: after publishing the state of tick k (stamp t_k) the sim waits for the controller's
    acknowledgement, then applies the commands received and advances one control period.
    An acknowledgement is either a JointTrajectory (the command for t_k; a one-point "hold"
    counts) or a /sim/tick_ack Header whose stamp equals t_k (a tick with no new command).
    Gripper calls are served immediately between ticks and do not acknowledge, so a
    controller calls the gripper, waits for the response, then acknowledges. While waiting
    the state is re-published (same stamp) every ``sync.republish_period`` wall seconds so a
    late controller sees it; ``sync.timeout`` > 0 advances anyway after that long (non-
    deterministic; 0 = wait forever). The acknowledgement subscriptions belong to a node of
    their own (``<name>_ticks``) that the main thread waits on alone; the services run in the
    executor's thread (see ``SimNode.spin``).
A tick publishes /sim/safety, /sim/human_arms, then /joint_states (a controller waking on the
joint state holds the tick's arms and truth).
Sim time is monotonic across episodes: a reset starts the new episode one tick later.
"""

from __future__ import annotations

import contextlib
import threading
import time
from dataclasses import dataclass

import numpy as np
import rclpy
from geometry_msgs.msg import PoseStamped
from hrc_domain.ros.entities import lean_publisher, lean_subscription
from hrc_domain.startup import cell_from_parameter, exit_on_bad_configuration
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_msgs.msg import Header
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import MarkerArray

from hrc_interfaces.msg import HumanArms, SimSafety, Skeleton, TaskObjectArray
from hrc_interfaces.srv import GripperCommand, ResetEpisode

from ..core.arms import body18_keypoints
from ..core.human_motion import HUMAN_MODELS
from ..core.render_worker import CameraWorker
from ..core.world import MAX_SEED, PHYSICS_MODES, World
from . import conversions as cv

PARAMETERS = {  # name: default (mirrored in config/sim.yaml)
    "clock_mode": "realtime", "real_time_factor": 1.0, "control_period": 1.0 / 30.0,
    "frame_id": "world", "camera_frame_id": "camera_optical", "gui": False,
    "seed": 0, "num_blocks": 12, "cell_file": "",
    "human.model": "gaussian", "human.sigma": 0.08, "human.resample_period": 2.0,
    "human.speed": 0.3, "human.static_positions": [0.9, -0.2, 0.9, 0.2],
    "camera_rate": 1.0, "camera_worker": True, "markers_rate": 5.0,
    "sync.republish_period": 0.5, "sync.timeout": 0.0, "physics": "dynamic",
}

# ResetEpisode bounds beyond the models' own checks: a resample period far below the physics
# step would redraw the arm targets millions of times per tick (the sim would stall), and
# metres-to-kilometres sigmas or periods are a caller's unit error, not an experiment.
MAX_SIGMA = 10.0
MIN_RESAMPLE_PERIOD, MAX_RESAMPLE_PERIOD = 1e-3, 1e4

# Sim seconds between two /sim/tasks messages when nothing changes: the task list only changes
# at a grasp, a drop or a knocked block, so a per-tick list would be a dozen poses of resting
# blocks every tick for every subscriber; transient-local durability serves late joiners that
# ask for it, this period the others.
TASKS_HEARTBEAT = 1.0

# Wall nanoseconds the sync tick loop waits at most before it looks at the context again (a
# shutdown is noticed within it).
_WAIT_SLICE_NS = 100_000_000


@dataclass(frozen=True)
class SimNodeConfig:
    """The node's parameters, read once at start (see PARAMETERS and config/sim.yaml)."""

    clock_mode: str
    real_time_factor: float
    control_period: float
    frame_id: str
    camera_frame_id: str
    gui: bool
    seed: int
    num_blocks: int
    cell_file: str
    human_model: str
    sigma: float
    resample_period: float
    human_speed: float
    static_positions: tuple[float, ...]
    camera_rate: float
    camera_worker: bool
    markers_rate: float
    republish_period: float
    sync_timeout: float
    physics: str

    @classmethod
    def from_node(cls, node: Node) -> SimNodeConfig:
        v = {name: node.get_parameter(name).value for name in PARAMETERS}
        config = cls(
            v["clock_mode"], float(v["real_time_factor"]), float(v["control_period"]),
            v["frame_id"], v["camera_frame_id"], bool(v["gui"]), int(v["seed"]),
            int(v["num_blocks"]), str(v["cell_file"]), v["human.model"],
            float(v["human.sigma"]), float(v["human.resample_period"]), float(v["human.speed"]),
            tuple(float(x) for x in v["human.static_positions"]), float(v["camera_rate"]),
            bool(v["camera_worker"]), float(v["markers_rate"]), float(v["sync.republish_period"]),
            float(v["sync.timeout"]), v["physics"])
        if config.physics not in PHYSICS_MODES:
            raise ValueError(f"physics must be one of {PHYSICS_MODES}, got {config.physics!r}")
        if config.clock_mode not in ("realtime", "sync"):
            raise ValueError(f"clock_mode must be 'realtime' or 'sync', got {config.clock_mode}")
        for name in ("real_time_factor", "republish_period"):
            if not getattr(config, name) > 0:
                raise ValueError(f"{name} must be > 0")
        for name in ("camera_rate", "markers_rate", "sync_timeout"):
            if not getattr(config, name) >= 0:
                raise ValueError(f"{name} must be >= 0 (0 = off)")
        return config


class SimNode(Node):
    """Wraps one World; see the module docstring for the ROS contract."""

    def __init__(self, **node_kwargs) -> None:
        super().__init__("sim_node", **node_kwargs)
        for name, default in PARAMETERS.items():
            self.declare_parameter(name, default)
        self.config = SimNodeConfig.from_node(self)
        self.add_on_set_parameters_callback(self._on_set_parameters)

        cfg = self.config
        world_kwargs = {"scene": cell_from_parameter(cfg.cell_file),
                        "control_period": cfg.control_period, "human_speed": cfg.human_speed,
                        "physics": cfg.physics}
        self.world = World(gui=cfg.gui, **world_kwargs)
        # Realtime mode renders in a mirror World in a child process so ticks never stall.
        self._camera_worker = (CameraWorker(world_kwargs) if cfg.clock_mode == "realtime"
                               and cfg.camera_rate > 0 and cfg.camera_worker else None)
        self._period_ns = int(round(self.world.control_period * cv.NANO))
        self._ticks = 0  # ticks since node start: stamps are ticks * period
        self._episode_start_tick = 0
        self._awaiting_ack = False
        self._ack_wait_started = 0.0
        self._next_camera = self._next_markers = 0.0
        self._clear_markers = True
        self._tasks_key = None  # what the last /sim/tasks said (cv.task_list_key)
        self._poses_key = None  # cv.block_poses_key when _tasks_key was last computed
        self._next_tasks = 0.0
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        # The World is stepped by the tick loop and commanded by the gripper and reset services,
        # which in sync mode run in another thread (see spin).
        self._world_lock = threading.RLock()
        self._joint_state = cv.JointStateBuffer()
        self._safety = cv.SimSafetyBuffer(cfg.frame_id)
        self._arms = cv.HumanArmsBuffer(cfg.frame_id)
        self._tasks = cv.TasksBuffer(cfg.frame_id)

        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.joint_pub = lean_publisher(self, JointState, "/joint_states", 10)
        self.clock_pub = lean_publisher(self, ClockMsg, "/clock", 10)
        self.arms_pub = lean_publisher(self, HumanArms, "/sim/human_arms", 10)
        self.skeleton_pub = lean_publisher(self, Skeleton, "/human/skeleton", 10)
        self.tasks_pub = lean_publisher(self, TaskObjectArray, "/sim/tasks", latched)
        self.safety_pub = lean_publisher(self, SimSafety, "/sim/safety", 10)
        self.markers_pub = lean_publisher(self, MarkerArray, "/sim/markers", 1)
        self.image_pub = lean_publisher(self, Image, "/camera/image_raw", 2)
        self.info_pub = lean_publisher(self, CameraInfo, "/camera/camera_info", 2)
        self.camera_pose_pub = lean_publisher(self, PoseStamped, "/camera/pose", latched)
        # The acknowledgements (a command or a tick ack) are the only entities a sync tick
        # waits on: they belong to a node of their own (no parameter services, no /rosout)
        # that the sync tick loop waits on alone; topic names are resolved (remapped) by this
        # node.
        self._tick_node = rclpy.create_node(
            f"{self.get_name()}_ticks", namespace=self.get_namespace(), context=self.context,
            use_global_arguments=False, start_parameter_services=False, enable_rosout=False)
        self._tick_subscriptions = (
            (lean_subscription(self._tick_node, JointTrajectory,
                               self.resolve_topic_name("/arm_controller/joint_trajectory"),
                               self._on_trajectory, 10), self._on_trajectory),
            (lean_subscription(self._tick_node, Header, self.resolve_topic_name("/sim/tick_ack"),
                               self._on_tick_ack, 10), self._on_tick_ack))
        self.create_service(GripperCommand, "/gripper/command", self._on_gripper)
        self.create_service(ResetEpisode, "/sim/reset_episode", self._on_reset)

        self._reset_world(dict(seed=cfg.seed, num_blocks=cfg.num_blocks,
                               human_model=cfg.human_model, sigma=cfg.sigma,
                               resample_period=cfg.resample_period,
                               static_positions=list(cfg.static_positions)))
        self.camera_pose_pub.publish(cv.camera_pose_msg(self.world.camera.world_from_camera(),
                                                        0, cfg.frame_id))
        if cfg.clock_mode == "realtime":
            self.create_timer(self.world.control_period / cfg.real_time_factor, self._advance,
                              clock=self._steady)
        self._publish_state()
        self.get_logger().info(
            f"sim ready: {cfg.clock_mode} mode, control period {self.world.control_period:.4f}"
            f" s, seed {cfg.seed}, {cfg.num_blocks} blocks, human model {cfg.human_model}")

    # ---------------------------------------------------------------------------- time
    @property
    def stamp_ns(self) -> int:
        """Sim time of the current state, nanoseconds."""
        return self._ticks * self._period_ns

    def _advance(self) -> None:
        with self._world_lock:
            self.world.step_control_period()
            self._ticks += 1
            self._publish_state()
            self._publish_worker_frame()
            # The next tick's human motion, while the controller decides on this state (in
            # sync mode the tick waits for it; in realtime mode the timer's idle time).
            self.world.prepare_next_tick()

    # ------------------------------------------------------------------------- serving
    def spin(self, executor=None) -> None:
        """Serve until the context shuts down.

        ``executor`` (default: a SingleThreadedExecutor) spins this node: services, parameter
        services and, in realtime mode, the tick timer and the acknowledgement subscriptions
        too. In sync mode it spins in a thread of its own, and this thread serves the ticks
        (`_serve_ticks`), so a tick's wait set holds the two acknowledgement subscriptions
        and not every entity of the node.
        """
        executor = executor or SingleThreadedExecutor(context=self.context)
        executor.add_node(self)
        if self.config.clock_mode == "realtime":
            executor.add_node(self._tick_node)
            executor.spin()
            return
        services = threading.Thread(target=self._spin_services, args=(executor,),
                                    name="sim_node_services", daemon=True)
        services.start()
        try:
            self._serve_ticks()
        finally:
            executor.shutdown(timeout_sec=2.0)
            services.join(timeout=2.0)

    def _spin_services(self, executor) -> None:
        with contextlib.suppress(ExternalShutdownException):
            executor.spin()

    def _serve_ticks(self) -> None:
        """Sync mode: take the acknowledgements as they arrive (each may advance a tick) and
        re-publish the state waited on every ``sync.republish_period`` wall seconds."""
        subscriptions = self._tick_subscriptions
        wait_set = _rclpy.WaitSet(len(subscriptions), 0, 0, 0, 0, 0, self.context.handle)
        period_ns = int(self.config.republish_period * cv.NANO)
        next_republish = time.monotonic_ns() + period_ns
        while self.context.ok():
            for subscription, callback in subscriptions:
                with subscription.handle:
                    while (taken := subscription.handle.take_message(
                            subscription.msg_type, subscription.raw)) is not None:
                        callback(taken[0])
            now = time.monotonic_ns()
            if now >= next_republish:
                next_republish = now + period_ns
                self._on_sync_timer()
                continue
            try:
                with contextlib.ExitStack() as handles:
                    wait_set.clear_entities()
                    for subscription, _ in subscriptions:
                        handles.enter_context(subscription.handle)
                        wait_set.add_subscription(subscription.handle)
                    wait_set.wait(min(next_republish - now, _WAIT_SLICE_NS))
            except Exception:
                if self.context.ok():
                    raise
                return  # shut down while waiting

    def _reset_world(self, kwargs: dict) -> None:
        """World.reset(**kwargs) (raises ValueError untouched), mirrored to the camera worker."""
        self.world.reset(**kwargs)
        if self._camera_worker is not None:
            self._camera_worker.reset(kwargs)

    def _acknowledged(self) -> None:
        if self.config.clock_mode == "sync" and self._awaiting_ack:
            self._advance()

    def _on_tick_ack(self, msg: Header) -> None:
        if self.config.clock_mode != "sync":
            return
        with self._world_lock:
            if cv.time_ns(msg.stamp) != self.stamp_ns:
                self.get_logger().debug("ignoring a tick ack for another state")
                return
            self._acknowledged()

    def _on_sync_timer(self) -> None:
        with self._world_lock:
            if not self._awaiting_ack:
                return
            waited = (self._steady.now().nanoseconds - self._ack_wait_started) / cv.NANO
            if self.config.sync_timeout > 0 and waited >= self.config.sync_timeout:
                self.get_logger().warning("no tick acknowledgement: advancing (sync.timeout)",
                                          throttle_duration_sec=5.0)
                self._advance()
            else:
                self._publish_state(republish=True)

    # -------------------------------------------------------------------------- publish
    def _publish_state(self, republish: bool = False, reset: bool = False) -> None:
        world, cfg, stamp = self.world, self.config, self.stamp_ns
        # /clock and /human/skeleton only cost something when someone listens (nodes with
        # use_sim_time, a perception node or a recorder); the control loop's topics are
        # published every tick regardless.
        if self.clock_pub.get_subscription_count():
            self.clock_pub.publish(cv.clock_msg(stamp))
        # Safety truth and arms before /joint_states: a controller that wakes on the joint
        # state of a tick then (almost always) already holds that tick's arms and truth.
        self.safety_pub.publish(self._safety.fill(
            world.contacts_this_step(), world.min_human_distance(), world.safety, stamp))
        arms = world.human_arms()
        self.arms_pub.publish(self._arms.fill(arms, stamp))
        self.joint_pub.publish(self._joint_state.fill(
            stamp, world.joint_positions(), world.joint_velocities(), world.finger_positions(),
            world.finger_velocities()))
        if self.skeleton_pub.get_subscription_count():
            keypoints, confidences = body18_keypoints(world.arm_poses())
            self.skeleton_pub.publish(cv.skeleton_msg(keypoints, confidences, stamp,
                                                      cfg.frame_id))
        # The Blocks (and their task list key) only when a raw pose or a state moved since
        # they were last built, or a message is due anyway.
        tasks_due = reset or republish or world.time >= self._next_tasks - 1e-9
        poses_key = cv.block_poses_key(world.block_poses())
        blocks = None
        if tasks_due or poses_key != self._poses_key:
            blocks = world.all_blocks()
            key = cv.task_list_key(blocks)
            self._poses_key = poses_key
            if tasks_due or key != self._tasks_key:
                self._tasks_key = key
                self._next_tasks = world.time + TASKS_HEARTBEAT
                self.tasks_pub.publish(self._tasks.fill(blocks, stamp))
        if not republish:
            if cfg.markers_rate > 0 and world.time >= self._next_markers - 1e-9:
                self._next_markers = world.time + 1.0 / cfg.markers_rate
                if self.markers_pub.get_subscription_count():
                    self.markers_pub.publish(cv.scene_markers(
                        world.scene, blocks if blocks is not None else world.all_blocks(),
                        arms, stamp, cfg.frame_id, self._clear_markers))
                    self._clear_markers = False
            if cfg.camera_rate > 0 and world.time >= self._next_camera - 1e-9:
                self._next_camera = world.time + 1.0 / cfg.camera_rate
                if self._camera_worker is not None:
                    if not self._camera_worker.request(world.visual_state(), stamp):
                        self.get_logger().warning("camera frame skipped: still rendering",
                                                  throttle_duration_sec=5.0)
                else:
                    self._publish_image(world.render_camera()[0], stamp)
        if cfg.clock_mode == "sync" and not republish:
            self._awaiting_ack = True
            self._ack_wait_started = self._steady.now().nanoseconds

    def _publish_image(self, rgb: np.ndarray, stamp: int) -> None:
        frame = self.config.camera_frame_id
        self.image_pub.publish(cv.image_msg(rgb, stamp, frame))
        self.info_pub.publish(cv.camera_info_msg(self.world.camera.intrinsics(), rgb.shape[1],
                                                 rgb.shape[0], stamp, frame))

    def _publish_worker_frame(self) -> None:
        if self._camera_worker is None:
            return
        try:
            frame = self._camera_worker.poll()
        except (EOFError, OSError) as exc:
            self.get_logger().error(f"camera worker died ({exc}): rendering inline from now")
            self._camera_worker = None
            return
        if frame is not None:
            self._publish_image(frame[1], frame[0])

    # ------------------------------------------------------------------------- commands
    def _on_trajectory(self, msg: JointTrajectory) -> None:
        try:
            # (the World checks the waypoints before it changes anything)
            start_ns, times, positions, velocities = cv.trajectory_from_msg(msg, validate=False)
        except ValueError as exc:
            self._drop_trajectory(exc)
            return
        with self._world_lock:
            try:
                start_time = None
                if start_ns is not None:
                    if start_ns < self._episode_start_tick * self._period_ns:
                        raise ValueError("stamped before the current episode began")
                    start_time = (start_ns - self._episode_start_tick * self._period_ns
                                  ) / cv.NANO
                if start_time is None and velocities is None and len(times) == 1:
                    # The one waypoint a controller sends per tick, started on receipt:
                    # follow_trajectory's checks, errors and follower in one pass.
                    self.world.follow_waypoint(times[0], positions[0])
                else:
                    self.world.follow_trajectory(times, positions, velocities,
                                                 start_time=start_time)
            except ValueError as exc:
                self._drop_trajectory(exc)
                return
            self._acknowledged()

    def _drop_trajectory(self, exc: ValueError) -> None:
        self.get_logger().warning(f"dropping joint trajectory: {exc}", throttle_duration_sec=1.0)

    def _on_gripper(self, request, response):
        with self._world_lock:
            return self._serve_gripper(request, response)

    def _serve_gripper(self, request, response):
        response.success = False
        if request.command == GripperCommand.Request.CLOSE:
            held = self.world.gripper_close()
            response.success = True
            response.message = "closed" if held is None else f"holding block {held}"
        elif request.command == GripperCommand.Request.OPEN:
            if not (np.isfinite(request.width) and 0.0 <= request.width <= 0.08):
                response.message = f"width {request.width} must be in [0, 0.08] m"
            else:
                self.world.gripper_open(request.width)
                response.success, response.message = True, "opened"
        else:
            response.message = f"unknown command {request.command} (OPEN=0, CLOSE=1)"
        held = self.world.held_block()
        response.holding = held is not None
        response.held_id = -1 if held is None else held
        if not response.success:
            self.get_logger().warning(f"gripper command rejected: {response.message}")
        return response

    def _on_reset(self, request, response):
        with self._world_lock:
            return self._serve_reset(request, response)

    def _serve_reset(self, request, response):
        cfg = self.config
        num_blocks = request.num_blocks or cfg.num_blocks
        static = list(request.static_positions) or list(cfg.static_positions)
        problem = None
        if not 0 <= request.seed <= MAX_SEED:
            problem = f"seed {request.seed} out of range [0, {MAX_SEED}]"
        elif request.num_to_pick > num_blocks:
            problem = f"num_to_pick {request.num_to_pick} exceeds num_blocks {num_blocks}"
        elif request.human_model and request.human_model not in HUMAN_MODELS[:3]:
            problem = (f"unknown human model '{request.human_model}' "
                       f"(gaussian, uniform or static)")
        elif not (request.sigma == 0 or 0 < request.sigma <= MAX_SIGMA):
            problem = f"sigma {request.sigma} must be in (0, {MAX_SIGMA}] m (0 = default)"
        elif not (request.resample_period == 0
                  or MIN_RESAMPLE_PERIOD <= request.resample_period <= MAX_RESAMPLE_PERIOD):
            problem = (f"resample_period {request.resample_period} must be in "
                       f"[{MIN_RESAMPLE_PERIOD}, {MAX_RESAMPLE_PERIOD}] s (0 = default)")
        if problem is None:
            try:
                self._reset_world(dict(
                    seed=int(request.seed), num_blocks=num_blocks,
                    human_model=request.human_model or cfg.human_model,
                    sigma=request.sigma or cfg.sigma,
                    resample_period=request.resample_period or cfg.resample_period,
                    static_positions=static))
            except ValueError as exc:
                problem = str(exc)
        if problem is not None:
            self.get_logger().warning(f"reset rejected: {problem}")
            response.success, response.message = False, problem
            return response
        self._ticks += 1  # the new episode starts one tick later: time stays monotonic
        self._episode_start_tick = self._ticks
        self._next_camera = self._next_markers = 0.0
        self._clear_markers = True
        self._publish_state(reset=True)
        response.success = True
        response.message = f"episode seed {request.seed}: {num_blocks} blocks"
        response.tasks = [cv.task_object(b) for b in self.world.blocks()]
        return response

    def _on_set_parameters(self, params) -> SetParametersResult:
        names = ", ".join(p.name for p in params)
        return SetParametersResult(
            successful=False, reason=f"sim_node parameters are read at start ({names}): "
                                     "restart the node to change them")

    def destroy_node(self) -> None:
        if self._camera_worker is not None:
            self._camera_worker.close()
        with self._world_lock:
            self.world.close()
        self._tick_node.destroy_node()
        super().destroy_node()


def main(args=None) -> None:
    rclpy.init(args=args)
    node = None
    try:
        with exit_on_bad_configuration("sim_node", ParameterException):
            node = SimNode()
        node.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
