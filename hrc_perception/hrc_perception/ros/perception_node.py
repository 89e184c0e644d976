"""perception_node: camera images -> /perception/tasks, body skeleton -> /perception/human_arms.

Subscribes ``/camera/image_raw`` + ``/camera/camera_info`` (the latest valid CameraInfo is used
for each image) and ``/human/skeleton`` (hrc_interfaces/Skeleton, ZED_BODY_18). Publishes
``/perception/tasks`` (stamp = the image's; the latest list is re-sent unchanged every
``tasks.republish_period`` wall seconds while no frame comes), ``/perception/human_arms``
(source PERCEPTION, stamp = the skeleton's, or the oldest reused arm's) and, if
``debug_image.enabled``,
``/perception/debug_image``. Bad input is dropped with a throttled warning; nothing is
published for it, so consumers see their data age instead of stale data stamped as new.
Parameters: see config/perception.yaml (every one declared here with the same default; the
camera extrinsic and the task region default to the cell's, see ``cell_parameters``).
"""

from __future__ import annotations

import dataclasses
import math
import time

import cv2
import numpy as np
import rclpy
from geometry_msgs.msg import PoseStamped
from hrc_domain.scene import SceneConfig, overhead_camera_pose
from hrc_domain.startup import cell_from_parameter, exit_on_bad_configuration
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Header
from std_srvs.srv import Trigger

from hrc_interfaces.msg import HumanArms, Skeleton, TaskObjectArray

from ..core.arms import ArmModelConfig, ArmTracker
from ..core.frames import parse_transform
from ..core.markers import MarkerConfig
from ..core.pipeline import BlockPerception
from ..core.tasks import TaskListConfig, TrackStatus
from . import conversions

IDENTITY_POSE = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]
# metres the task region extends beyond the cell's workspace (a block pushed just over its
# edge is still a task the robot can reach)
TASK_REGION_MARGIN = 0.05

PARAMETERS = {
    "cell_file": "",
    "frame_id": "world",
    "warn_period": 2.0,
    "camera.max_info_age": 5.0,
    "camera.pose_topic": "",
    "markers.dictionary": "DICT_4X4_50",
    "markers.marker_length": 0.0375,
    "markers.block_size": 0.05,
    "markers.corner_refinement": "subpix",
    "markers.snap_to_table": True,
    "markers.max_tilt_deg": 25.0,
    "markers.max_height_error": 0.06,
    "markers.max_shape_error": 0.12,
    "markers.max_shrink": 0.12,
    "markers.min_contrast": 0.2,
    "markers.min_bit_margin": 1.0,
    "markers.prefilter_sigma": 0.8,
    "markers.prefilter_noise_target": 2.5,
    "markers.prefilter_sigma_max": 1.5,
    "markers.threshold_window_min": 3,
    "markers.threshold_window_max": 23,
    "markers.sharpen_sigma": 4.0,
    "markers.sharpen_amount": 3.0,
    "markers.bit_pixels_per_cell": 8,
    "markers.bit_cell_margin": 0.3,
    "markers.error_correction_rate": 1.0,
    "table.pose": IDENTITY_POSE,
    "tasks.gone_after": 1.0,
    "tasks.gone_after_frames": 3,
    "tasks.hidden_max_age": 0.0,
    "tasks.occlusion_margin": 0.01,
    "tasks.republish_period": 1.0,
    "skeleton.extrinsic": IDENTITY_POSE,
    "skeleton.frame_id": "",
    "arms.forearm_radius": 0.045,
    "arms.hand_radius": 0.06,
    "arms.hand_offset": 0.08,
    "arms.inflation": 0.0,
    "arms.min_confidence": 0.5,
    "arms.forearm_length_min": 0.05,
    "arms.forearm_length_max": 0.60,
    "arms.stale_after": 0.5,
    "debug_image.enabled": False,
}




def cell_parameters(scene: SceneConfig) -> dict[str, list[float]]:
    """Parameters whose defaults follow the cell (``cell_file``): the overhead camera the sim
    renders from (hrc_domain.scene.overhead_camera_pose) and the workspace grown by
    TASK_REGION_MARGIN. Set them to override (config/perception.yaml lists them)."""
    low = [v - TASK_REGION_MARGIN for v in scene.workspace_low]
    high = [v + TASK_REGION_MARGIN for v in scene.workspace_high]
    return {"camera.extrinsic": overhead_camera_pose(scene), "tasks.region_low": low,
            "tasks.region_high": high}


def node_settings_error(p: dict) -> str:
    """Why parameters not checked by the perception cores are invalid (naming the
    parameter), "" when they are valid."""
    if not p["frame_id"]:
        return "frame_id must name the robot base frame, got ''"
    if not (math.isfinite(p["camera.max_info_age"]) and p["camera.max_info_age"] > 0):
        return f"camera.max_info_age must be finite and > 0, got {p['camera.max_info_age']}"
    for name in ("warn_period", "tasks.hidden_max_age", "tasks.occlusion_margin",
                 "tasks.republish_period"):
        if not (math.isfinite(p[name]) and p[name] >= 0):
            return f"{name} must be finite and >= 0 (0 = off/forever), got {p[name]}"
    if not 0.0 <= p["markers.max_tilt_deg"] <= 90.0:
        return f"markers.max_tilt_deg must be in [0, 90], got {p['markers.max_tilt_deg']}"
    for name in ("tasks.region_low", "tasks.region_high"):
        if len(p[name]) != 2 or not all(math.isfinite(v) for v in p[name]):
            return f"{name} must be 2 finite numbers (x, y metres), got {list(p[name])}"
    return ""


class PerceptionNode(Node):
    """Block task list from ArUco markers and arm capsules from a body skeleton."""

    def __init__(self) -> None:
        super().__init__("perception_node")
        for name, default in PARAMETERS.items():
            self.declare_parameter(name, default)
        p = {name: self.get_parameter(name).value for name in PARAMETERS}
        for name, default in cell_parameters(cell_from_parameter(p["cell_file"])).items():
            p[name] = self.declare_parameter(name, default).value
        error = node_settings_error(p)
        if error:
            raise ValueError(error)
        self.frame_id: str = p["frame_id"]
        self.warn_period = float(p["warn_period"])
        self.max_info_age = float(p["camera.max_info_age"])
        self.skeleton_frame: str = p["skeleton.frame_id"]
        self.robot_from_camera = parse_transform(p["camera.extrinsic"], "camera.extrinsic")
        hidden_max_age = float(p["tasks.hidden_max_age"])
        self.blocks = BlockPerception(
            MarkerConfig(dictionary=p["markers.dictionary"],
                         marker_length=p["markers.marker_length"],
                         block_size=p["markers.block_size"],
                         corner_refinement=p["markers.corner_refinement"],
                         snap_to_table=p["markers.snap_to_table"],
                         max_tilt=np.deg2rad(p["markers.max_tilt_deg"]),
                         max_height_error=p["markers.max_height_error"],
                         max_shape_error=p["markers.max_shape_error"],
                         max_shrink=p["markers.max_shrink"],
                         min_contrast=p["markers.min_contrast"],
                         min_bit_margin=p["markers.min_bit_margin"],
                         prefilter_sigma=p["markers.prefilter_sigma"],
                         prefilter_noise_target=p["markers.prefilter_noise_target"],
                         prefilter_sigma_max=p["markers.prefilter_sigma_max"],
                         threshold_window_min=p["markers.threshold_window_min"],
                         threshold_window_max=p["markers.threshold_window_max"],
                         sharpen_sigma=p["markers.sharpen_sigma"],
                         sharpen_amount=p["markers.sharpen_amount"],
                         bit_pixels_per_cell=p["markers.bit_pixels_per_cell"],
                         bit_cell_margin=p["markers.bit_cell_margin"],
                         error_correction_rate=p["markers.error_correction_rate"],
                         robot_from_table=parse_transform(p["table.pose"], "table.pose")),
            TaskListConfig(gone_after=p["tasks.gone_after"],
                           gone_after_frames=p["tasks.gone_after_frames"],
                           hidden_max_age=hidden_max_age if hidden_max_age > 0 else np.inf),
            region=(p["tasks.region_low"], p["tasks.region_high"]),
            occlusion_margin=p["tasks.occlusion_margin"])
        self.arms = ArmTracker(
            ArmModelConfig(forearm_radius=p["arms.forearm_radius"],
                           hand_radius=p["arms.hand_radius"], hand_offset=p["arms.hand_offset"],
                           inflation=p["arms.inflation"], min_confidence=p["arms.min_confidence"],
                           forearm_length_range=(p["arms.forearm_length_min"],
                                                 p["arms.forearm_length_max"]),
                           stale_after=p["arms.stale_after"]),
            parse_transform(p["skeleton.extrinsic"], "skeleton.extrinsic"))
        self._camera = None
        self._pending_image: Image | None = None
        self._last_warning: dict[str, float] = {}
        self._camera_info_stamp: float | None = None
        self._camera_info_received = self.get_clock().now()
        # Frames and skeletons stamped before the last /perception/reset show the previous
        # episode's layout (a camera worker may deliver one late): they are dropped.
        self._reset_stamp = -np.inf

        self.tasks_pub = self.create_publisher(TaskObjectArray, "/perception/tasks", 10)
        self.arms_pub = self.create_publisher(HumanArms, "/perception/human_arms", 10)
        self.debug_pub = (self.create_publisher(Image, "/perception/debug_image", 1)
                          if p["debug_image.enabled"] else None)
        self.create_service(Trigger, "/perception/reset", self._on_reset)
        if p["camera.pose_topic"]:
            latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
            self.create_subscription(PoseStamped, p["camera.pose_topic"], self._on_camera_pose,
                                     latched)
        # Best effort accepts both reliable and best-effort publishers; depth 1 drops backlog.
        sensor_qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
        self.create_subscription(Image, "/camera/image_raw", self._on_image, sensor_qos)
        self.create_subscription(CameraInfo, "/camera/camera_info", self._on_camera_info,
                                 sensor_qos)
        self.create_subscription(Skeleton, "/human/skeleton", self._on_skeleton, 10)
        # The task list is a state: re-send the latest (with its own, older stamp) while no new
        # frame comes, so a subscriber that joined late (or a paused sync sim) still gets it.
        self._last_tasks_msg: TaskObjectArray | None = None
        self._last_tasks_sent = 0.0
        self._republish_period = float(p["tasks.republish_period"])
        if self._republish_period > 0:
            self.create_timer(self._republish_period, self._republish_tasks,
                              clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(f"perception_node up: frame '{self.frame_id}', markers "
                               f"{p['markers.dictionary']} {p['markers.marker_length']} m")

    def _warn(self, kind: str, message: str) -> None:
        """Log a warning at most once per ``warn_period`` seconds (wall time) per kind."""
        now = time.monotonic()
        if now - self._last_warning.get(kind, -np.inf) >= self.warn_period:
            self._last_warning[kind] = now
            self.get_logger().warning(message)

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response
                  ) -> Trigger.Response:
        """Forget every block and arm (call at an episode reset: the layout changed)."""
        self.blocks.reset()
        self.arms.reset()
        self._last_tasks_msg = None  # never re-send the previous episode's list
        self._reset_stamp = self._now()
        response.success = True
        response.message = (f"task list and arms cleared; input stamped before "
                            f"{self._reset_stamp:.3f} s is dropped")
        return response

    # --------------------------------------------------------------------------- camera
    def _on_camera_pose(self, msg: PoseStamped) -> None:
        if msg.header.frame_id != self.frame_id:
            self._warn("camera_pose", f"camera pose dropped: frame '{msg.header.frame_id}', "
                                      f"expected '{self.frame_id}'")
            return
        try:
            self.robot_from_camera = conversions.transform_from_pose(msg.pose, "camera pose")
        except ValueError as exc:
            self._warn("camera_pose", f"camera pose dropped: {exc}")
            return
        if self._camera is not None:
            self._camera = dataclasses.replace(self._camera,
                                               robot_from_camera=self.robot_from_camera)

    def _on_camera_info(self, msg: CameraInfo) -> None:
        try:
            self._camera = conversions.camera_from_info(msg, self.robot_from_camera)
        except ValueError as exc:
            self._camera = None  # never localise with intrinsics we know to be wrong
            self._pending_image = None
            self._warn("camera_info",
                       f"invalid CameraInfo dropped, images ignored until a valid one: {exc}")
            return
        self._camera_info_stamp = conversions.stamp_seconds(msg.header.stamp)
        self._camera_info_received = self.get_clock().now()
        pending, self._pending_image = self._pending_image, None
        # A driver publishes image and info of one frame back to back, in either order.
        if pending is not None and pending.header.stamp == msg.header.stamp:
            self._on_image(pending)

    def _on_image(self, msg: Image) -> None:
        camera = self._camera
        if camera is None:
            self._pending_image = msg  # used if the CameraInfo of this very frame follows
            self._warn("no_camera_info",
                       "image held back: no valid CameraInfo on /camera/camera_info yet "
                       "(processed only if the info of the same stamp arrives next)")
            return
        info_age = (self.get_clock().now() - self._camera_info_received).nanoseconds * 1e-9
        if info_age > self.max_info_age:
            self._warn("camera_info_age",
                       f"image dropped: last CameraInfo is {info_age:.1f} s old")
            return
        try:
            image = conversions.image_from_msg(msg)
        except ValueError as exc:
            self._warn("image", f"image dropped: {exc}")
            return
        if (msg.width, msg.height) != (camera.width, camera.height):
            self._warn("image_size", f"image dropped: {msg.width}x{msg.height} does not match "
                                     f"CameraInfo {camera.width}x{camera.height}")
            return
        stamp = conversions.stamp_seconds(msg.header.stamp)
        if stamp < self._reset_stamp:
            self._warn("image_before_reset", f"image dropped: stamped {stamp:.3f} s, before "
                                             f"the last reset at {self._reset_stamp:.3f} s")
            return
        arms = self.arms.current(stamp)
        frame = self.blocks.process(image, camera, stamp,
                                    arms.capsules if arms is not None else None)
        if frame.markers.duplicate_ids:
            self._warn("duplicates", f"marker ids seen more than once, ignored this frame: "
                       f"{list(frame.markers.duplicate_ids)}")
        for block_id, reason in frame.markers.rejected:
            self._warn("marker_rejected", f"marker {block_id} rejected: {reason}")
        remaining = [b for b in frame.tracked if b.status != TrackStatus.GONE]
        self._publish_tasks(conversions.task_objects_msg(remaining, msg.header.stamp,
                                                         self.frame_id))
        if self.debug_pub is not None:
            self.debug_pub.publish(conversions.image_msg(
                self._debug_image(image, camera, frame), Header(stamp=msg.header.stamp,
                                                                frame_id=msg.header.frame_id)))

    def _publish_tasks(self, msg: TaskObjectArray) -> None:
        self.tasks_pub.publish(msg)
        self._last_tasks_msg, self._last_tasks_sent = msg, time.monotonic()

    def _republish_tasks(self) -> None:
        if (self._last_tasks_msg is not None
                and time.monotonic() - self._last_tasks_sent >= self._republish_period):
            self._publish_tasks(self._last_tasks_msg)

    def _debug_image(self, image: np.ndarray, camera, frame) -> np.ndarray:
        canvas = cv2.cvtColor(image, cv2.COLOR_GRAY2BGR) if image.ndim == 2 else image.copy()
        for block in frame.markers.blocks:
            cv2.polylines(canvas, [np.round(block.corners).astype(np.int32)], True,
                          (0, 255, 0), 2)
        colours = {TrackStatus.SEEN: (0, 255, 0), TrackStatus.HIDDEN: (0, 200, 255)}
        for block in frame.tracked:
            if block.status not in colours:
                continue
            pixel, depth = camera.project(block.position)
            if depth[0] <= 0:
                continue
            u, v = (int(round(c)) for c in pixel[0])
            cv2.circle(canvas, (u, v), 4, colours[block.status], -1)
            cv2.putText(canvas, str(block.id), (u + 6, v - 6), cv2.FONT_HERSHEY_SIMPLEX, 0.5,
                        colours[block.status], 1, cv2.LINE_AA)
        return canvas

    # ------------------------------------------------------------------------- skeleton
    def _on_skeleton(self, msg: Skeleton) -> None:
        if self.skeleton_frame and msg.header.frame_id != self.skeleton_frame:
            self._warn("skeleton_frame",
                       f"skeleton dropped: frame '{msg.header.frame_id}', expected "
                       f"'{self.skeleton_frame}' (skeleton.extrinsic maps that frame)")
            return
        try:
            observation = conversions.skeleton_from_msg(msg)
        except ValueError as exc:
            self._warn("skeleton", f"skeleton dropped: {exc}")
            return
        if observation.stamp < self._reset_stamp:
            self._warn("skeleton_before_reset",
                       f"skeleton dropped: stamped {observation.stamp:.3f} s, before the last "
                       f"reset at {self._reset_stamp:.3f} s")
            return
        now = self._now()
        if observation.stamp - now > self.arms.config.stale_after:
            # Stamped ahead of our clock: taken in, it would pass as fresh for that long.
            self._warn("skeleton", f"skeleton dropped: stamped {observation.stamp - now:.3f} s "
                                   "in the future - clocks disagree (use_sim_time?)")
            return
        update = self.arms.update(observation, now=now)
        if update.error:
            # Hours apart: the stamps come from another clock (sim time vs wall time).
            hint = (" - clocks disagree: is use_sim_time set like the skeleton source's?"
                    if abs(now - observation.stamp) > 3600 else "")
            self._warn("skeleton", f"skeleton dropped: {update.error}{hint}")
        for side, reason in update.rejected.items():
            self._warn(f"keypoints_{side.name}",
                       f"{side.name.lower()} arm keypoints rejected: {reason}")
        if update.state is None:
            if not update.error:
                self._warn("arms_stale",
                           "human arms not published: no up-to-date estimate of both arms")
            return
        # The usual case (no arm carried over) keeps the skeleton's exact stamp.
        stamp = msg.header.stamp if update.state.stamp == observation.stamp else None
        self.arms_pub.publish(conversions.human_arms_msg(update.state, self.frame_id, stamp))


def main(args=None) -> None:
    rclpy.init(args=args)
    node = None
    try:
        with exit_on_bad_configuration("perception_node", ParameterException):
            node = PerceptionNode()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
