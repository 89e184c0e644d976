"""The PyBullet HRC world: a Panda, a table, a bin, ArUco blocks and two human arms.

Frames and units: world = robot base frame (Panda base at the origin on the table top, z up,
+x towards the human), metres, radians, seconds of simulated time.

Public API (stable; hrc_motion, hrc_task_rl and the sim node code against it):

    world = World(scene=default_cell(), control_period=1/30, gui=False, ...)
    blocks = world.reset(seed, num_blocks=12, human_model="gaussian", sigma=..., ...)
    world.time                     # float, sim seconds since reset
    world.joint_positions()        # (7,) rad; joint_velocities() (7,) rad/s
    world.finger_width()           # total gripper opening, metres (0..0.08)
    world.set_arm_targets(q)       # (7,) hold target from the next tick (cancels a trajectory)
    world.follow_trajectory(times, positions, velocities=None, start_time=None)  # JTC, replaces
    world.follow_waypoint(duration, q)  # follow_trajectory([duration], [q]), cheaper
    world.trajectory_active()      # True until the running trajectory's last waypoint time
    world.step_control_period()    # advance physics one control period (+ human motion)
    world.human_arms()             # HumanArmsState stamped with world.time
    world.hand_positions()         # (2, 2) hand centres (left, right) on the table plane
    world.arm_poses()              # keypoints of both arms (core/arms.ArmPose)
    world.blocks()                 # list[Block] still to do (on the table or held)
    world.all_blocks()             # list[Block] of the episode, any state
    world.block_poses()            # [(id, state, position, quaternion)] of the same, raw
    world.gripper_open(width=0.0)  # releases a held block (into the bin when above it)
    world.gripper_close()          # -> held block id or None
    world.held_block()             # -> id or None
    world.contacts_this_step()     # robot-arm contact pairs during the last tick
    world.min_human_distance()     # robot-arm separation at the end of the last tick (m)
    world.safety                   # SafetyStats accumulated over the episode
    world.render_camera()          # (rgb (H, W, 3) uint8, K (3, 3), T_world_camera (4, 4))
    world.grasp_target_position()  # (3,) the Panda's grasp target (link 11) in the world
    world.set_joint_positions(q)   # teleport (tests, IK); also becomes the hold target
    world.visual_state(), world.show_visual_state(state)  # poses for a mirror World
    world.client_id, world.robot_id, world.pb   # the PyBullet client (FK verification)
    world.close()

Grasp rule: ``gripper_close`` grasps the nearest block on the table whose centre lies within
``grasp_tolerance_xy`` (horizontally) of the grasp target, with the grasp target between the
block's bottom and ``grasp_tolerance_z`` above its top face; the block is then fixed to the
hand (a fixed constraint, robot-block collisions off). ``gripper_open`` releases it; a block
released with its centre over the bin's inner floor is IN_BIN at once (and falls in), and any
block that comes to lie inside the bin becomes IN_BIN. Blocks in the bin leave ``blocks()``.

Safety truth: the human arms are kinematic (no physics response). A tick first moves the
arms to their pose at the end of the tick, then runs the physics steps; a contact is a robot
link (or the held block) at distance <= 0 from a forearm cylinder or hand sphere at any physics
step; ``min_human_distance`` is the robot-arm separation at the end of the tick. Both are
exact; a physics step's contact query is skipped only when core/safety.py's reach bound proves
that no contact is possible, and the separation query looks only as far as its bound
(``separation_bound=False`` queries every step over the full horizon: identical results, slower).

Physics fidelity (``physics``): ``"dynamic"`` (the default; every evaluation that reproduces the
paper) runs the PyBullet substeps with position-controlled motors. ``"kinematic"`` (training)
runs no dynamics: at the end of each tick the arm's joints are exactly where the commanded
trajectory says (an ideal JointTrajectoryController: positions and velocities of the
trajectory sampled at the tick's end), the fingers are at their target, a grasped block moves
rigidly with the hand, a block released over the bin's floor lies on it (released elsewhere it
lies on the table below where it was let go, or off the table), and resting blocks stay where
they are. The safety truth stays PyBullet's: one contact and one separation query per tick
(against the robot and held block as they are at the tick's end).
"""

from __future__ import annotations

import contextlib
import logging
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pybullet as p
import pybullet_data
from hrc_domain.panda import FINGER_MAX, Q_HOME, Q_MAX, Q_MIN, within_limits
from hrc_domain.scene import SceneConfig, default_cell
from hrc_domain.skeleton import DEFAULT_HAND_OFFSET
from hrc_domain.types import Block, BlockState, HumanArmsState
from pybullet_utils.bullet_client import BulletClient

from . import bodies
from .arms import ArmPose, arm_points, arms_state_from_points, poses_from_points, segment_pose
from .camera import CameraConfig
from .grasp import HeldBlock, select_block
from .human_motion import (
    DEFAULT_HUMAN_SPEED,
    DEFAULT_RESAMPLE_PERIOD,
    DEFAULT_SIGMA,
    HumanMotionModel,
    make_human_model,
)
from .layout import scatter_blocks
from .markers import aruco_dictionary, write_block_assets
from .safety import (
    CONTACT_MARGIN,
    DISTANCE_HORIZON,
    ReachBound,
    SafetyMonitor,
    SafetyStats,
    points_shift,
    rigid_displacement,
)
from .trajectory import (
    LIMIT_TOLERANCE,
    TrajectoryFollower,
    check_one_waypoint,
    validate_waypoints,
)

log = logging.getLogger(__name__)

ARM_JOINTS = tuple(range(7))
FINGER_JOINTS = (9, 10)
HAND_LINK = 8
GRASP_TARGET_LINK = 11
ARM_FORCES = (87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0)  # N m, Franka's torque limits
FINGER_FORCE = 20.0  # N
MAX_SEED = 2**32 - 1
PHYSICS_MODES = ("dynamic", "kinematic")
_BOUND_JOINTS = ARM_JOINTS + FINGER_JOINTS
# Metres the bin's inner column is widened by when the broadphase is asked which blocks may
# lie in the bin (a block would have to move this far in one 240 Hz step to be missed).
BIN_SEARCH_MARGIN = 0.1
_ZERO_VELOCITY = (0.0,) * 7
# The limits follow_trajectory accepts (with validate_waypoints' tolerance), as plain floats
# for the per-tick check of follow_waypoint.
_Q_LOW = [low - LIMIT_TOLERANCE for low in Q_MIN.tolist()]
_Q_HIGH = [high + LIMIT_TOLERANCE for high in Q_MAX.tolist()]


@dataclass(frozen=True)
class VisualState:
    """What a camera sees of a World at one instant.

    Attributes:
        joint_positions: (7,) rad; finger_positions: (2,) m.
        block_poses: {block id: ((3,) position m, (4,) quaternion xyzw)}.
        hands: (2, 2) hand-sphere centres (left, right), metres.
    """

    joint_positions: np.ndarray
    finger_positions: np.ndarray
    block_poses: dict
    hands: np.ndarray


def _arm_body_poses(points) -> list[tuple]:
    """(position, orientation) of the four arm bodies (cylinder, sphere per arm) at
    `arm_points` output."""
    poses = []
    for elbow, wrist, hand in points:
        poses.append(segment_pose(elbow, wrist))
        poses.append((hand, (0, 0, 0, 1)))
    return poses


class World:
    """One simulated HRC cell in its own PyBullet client (see the module docstring).

    Args:
        scene: geometry of table, bin, workspace, blocks and arms (default default_cell()).
        control_period: seconds per ``step_control_period``; a multiple of 1/physics_hz.
        gui: open the PyBullet GUI instead of DIRECT.
        physics_hz: physics steps per second.
        camera: the overhead camera (default CameraConfig.overhead(scene)).
        aruco_dictionary_name: cv2.aruco dictionary name for the block markers.
        hand_offset: wrist -> hand-sphere centre distance (metres, core/skeleton.py).
        human_speed: bound on the human hand speed (m/s) for the sampling models.
        grasp_tolerance_xy, grasp_tolerance_z: grasp acceptance (metres, see above).
        asset_dir: where marker textures are written; a private temporary folder if None.
        separation_bound: skip a physics step's contact query when the bound of core/safety.py
            proves the robot cannot touch an arm, and bound the separation query's horizon
            (results identical); False queries every step over the full horizon (reference).
        physics: ``"dynamic"`` (PyBullet dynamics, the default) or ``"kinematic"`` (the
            commanded trajectory followed exactly, no dynamics; see the module doc).
    """

    def __init__(self, scene: SceneConfig | None = None, control_period: float = 1 / 30,
                 gui: bool = False, physics_hz: float = 240.0,
                 camera: CameraConfig | None = None,
                 aruco_dictionary_name: str = "DICT_4X4_50",
                 hand_offset: float = DEFAULT_HAND_OFFSET,
                 human_speed: float = DEFAULT_HUMAN_SPEED,
                 grasp_tolerance_xy: float = 0.02, grasp_tolerance_z: float = 0.03,
                 asset_dir: str | Path | None = None,
                 separation_bound: bool = True, physics: str = "dynamic") -> None:
        if physics not in PHYSICS_MODES:
            raise ValueError(f"physics must be one of {PHYSICS_MODES}, got {physics!r}")
        self.physics = physics
        substeps = control_period * physics_hz
        if not (np.isfinite(substeps) and substeps >= 1 - 1e-9
                and abs(substeps - round(substeps)) < 1e-6):
            raise ValueError(f"control_period {control_period} s must be a positive multiple "
                             f"of the physics step 1/{physics_hz} s")
        self.scene = scene or default_cell()
        self.camera = camera or CameraConfig.overhead(self.scene)
        self.physics_dt = 1.0 / physics_hz
        self.substeps = int(round(substeps))
        self.control_period = self.substeps * self.physics_dt
        self.hand_offset = float(hand_offset)
        self.human_speed = float(human_speed)
        self.grasp_tolerance_xy = float(grasp_tolerance_xy)
        self.grasp_tolerance_z = float(grasp_tolerance_z)
        self.aruco_dictionary_name = aruco_dictionary_name
        self._marker_count = len(aruco_dictionary(aruco_dictionary_name).bytesList)
        self._own_asset_dir = asset_dir is None
        self.asset_dir = Path(tempfile.mkdtemp(prefix="hrc_sim_") if asset_dir is None
                              else asset_dir)
        self.pb = BulletClient(connection_mode=p.GUI if gui else p.DIRECT)
        self.client_id: int = self.pb._client
        self.robot_id = -1
        # (positions, velocities) over _BOUND_JOINTS, once read (`_joint_state`).
        self._joint_state_cache: tuple[np.ndarray, np.ndarray] | None = None
        # Arm + finger joint positions the last kinematic tick set (what PyBullet reads back,
        # bit for bit); None once anything else moved the robot.
        self._kinematic_joints: list[float] | None = None
        self.time = 0.0
        self._episode_ready = False
        self.separation_bound = bool(separation_bound)
        self._build_static_world()
        # Reach of the robot's links (same URDF every episode: measured once).
        self._reach = ReachBound(self.pb, self.robot_id, ARM_JOINTS + FINGER_JOINTS)
        self._block_radius = float(np.sqrt(3) / 2 * self.scene.block_size)
        half = bodies.bin_inner_half_extents(self.scene)
        self._bin_centre_half = (tuple(float(v) for v in self.scene.bin_center),
                                 tuple(float(v) for v in half))
        (x_centre, y_centre), (x_half, y_half) = self._bin_centre_half
        margin = BIN_SEARCH_MARGIN
        self._bin_search_box = ((x_centre - x_half - margin, y_centre - y_half - margin, -10.0),
                                (x_centre + x_half + margin, y_centre + y_half + margin,
                                 self.scene.bin_size[2] + margin))

    # ----------------------------------------------------------------------------- episodes
    def _build_static_world(self) -> None:
        pb = self.pb
        self._joint_state_cache = None
        self._kinematic_joints = None  # the robot state changed outside a kinematic tick
        pb.resetSimulation()
        pb.setAdditionalSearchPath(pybullet_data.getDataPath())
        pb.setGravity(0, 0, -9.81)
        pb.setPhysicsEngineParameter(fixedTimeStep=self.physics_dt,
                                     deterministicOverlappingPairs=1)
        self.robot_id = pb.loadURDF("franka_panda/panda.urdf", useFixedBase=True,
                                    flags=p.URDF_USE_INERTIA_FROM_FILE)
        self.table_id = bodies.make_table(pb, self.scene)
        self.bin_id = bodies.make_bin(pb, self.scene)
        self._arm_bodies = bodies.make_arm_bodies(pb, self.scene)
        self._robot_links = tuple(range(-1, pb.getNumJoints(self.robot_id)))
        self._block_bodies: dict[int, int] = {}
        self._block_of_body: dict[int, int] = {}  # body id -> block id
        self._block_states: dict[int, BlockState] = {}
        self._textures: dict[int, int] = {}  # block id -> texture id, loaded when rendered
        self._untextured: set[int] = set()  # blocks whose texture is not on yet
        self._held = None
        # One collision and visual shape for every block of every episode (the blocks are
        # replaced at each reset, and PyBullet keeps shapes until resetSimulation).
        self._block_shapes: dict = {}

    def _remove_blocks(self) -> None:
        """Remove the episode's blocks (a held one released first) and nothing else."""
        if self._held is not None:
            self._held.release()
            self._held = None
        for body in self._block_bodies.values():
            self.pb.removeBody(body)
        self._block_bodies = {}
        self._block_states = {}

    def reset(self, seed: int, num_blocks: int = 12, human_model: str = "gaussian",
              sigma: float = DEFAULT_SIGMA, resample_period: float = DEFAULT_RESAMPLE_PERIOD,
              static_positions=None, human_motion: HumanMotionModel | None = None
              ) -> list[Block]:
        """Start an episode; same arguments -> bit-identical episode. Returns the blocks.

        Args:
            seed: 0 <= seed < 2**32; fixes block layout and human motion (separate streams).
            num_blocks: blocks to scatter (ids 0..num_blocks-1 = marker ids).
            human_model: "gaussian", "uniform" or "static" (see core/human_motion.py).
            sigma, resample_period: gaussian std (m) and target resampling period (s).
            static_positions: [left_x, left_y, right_x, right_y] for "static".
            human_motion: a ready model (e.g. ReplayModel); overrides ``human_model``.
        Raises ValueError on bad arguments; the previous episode is then left untouched.
        """
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not (
                0 <= seed <= MAX_SEED):
            raise ValueError(f"seed must be an integer in [0, {MAX_SEED}], got {seed!r}")
        if not 0 <= num_blocks <= self._marker_count:
            raise ValueError(f"num_blocks must be in [0, {self._marker_count}] "
                             f"({self.aruco_dictionary_name} ids), got {num_blocks}")
        model = human_motion or make_human_model(
            human_model, self.scene, sigma=sigma, resample_period=resample_period,
            speed=self.human_speed, static_positions=static_positions)
        block_seq, human_seq = np.random.SeedSequence(int(seed)).spawn(2)
        centres, yaws = scatter_blocks(np.random.default_rng(block_seq), self.scene, num_blocks)

        # The static bodies stay (loading the Panda's meshes is most of a rebuild); only the
        # blocks are replaced. Nothing else carries over: the robot is teleported at rest
        # below, and its motor targets are set each tick before any physics step, so an
        # episode is bit-identical to one in a World built for it
        # (tests/sim/test_world.py, "independent of what ran before").
        self._remove_blocks()
        obj = write_block_assets(self.asset_dir, (), self.aruco_dictionary_name)["obj"]
        z = self.scene.block_size / 2
        for block_id in range(num_blocks):
            self._block_bodies[block_id] = bodies.make_block(
                self.pb, self.scene, (centres[block_id, 0], centres[block_id, 1], z),
                float(yaws[block_id]), str(obj), shapes=self._block_shapes)
            self._block_states[block_id] = BlockState.ON_TABLE
        self._block_of_body = {body: block_id for block_id, body in self._block_bodies.items()}
        # The marker textures only show in camera images: `render_camera` puts them on.
        self._untextured = set(self._block_bodies)

        self.human_model = model
        self._hands = model.reset(np.random.default_rng(human_seq))
        self._next_human = None  # a tick prepared for the previous model
        self._place_arms()
        self.time = 0.0
        self._follower: TrajectoryFollower | None = None
        self._held: HeldBlock | None = None
        self._finger_target = FINGER_MAX
        self._teleport(Q_HOME, FINGER_MAX)
        self._hold = Q_HOME.copy()
        self._monitor = SafetyMonitor(self.pb, self._arm_bodies)
        self._monitor.end_tick(self._safety_bodies())
        self._separation_known = False
        self._monitor.stats = SafetyStats()  # the reset pose itself is no tick of the episode
        self._episode_ready = True
        return self.blocks()

    # ------------------------------------------------------------------------------- robot
    def joint_positions(self) -> np.ndarray:
        """(7,) arm joint positions, radians."""
        return self._joint_state()[0][:7].copy()

    def joint_velocities(self) -> np.ndarray:
        """(7,) arm joint velocities, rad/s."""
        return self._joint_state()[1][:7].copy()

    def _joint_state(self) -> tuple[np.ndarray, np.ndarray]:
        """(positions, velocities) (9,) over the arm then the finger joints as PyBullet
        reports them, read once per change of the robot's state (a tick, a teleport, a
        reset): the executor and the sim node's joint state ask many times."""
        if self._joint_state_cache is None:
            states = p.getJointStates(self.robot_id, _BOUND_JOINTS,
                                      physicsClientId=self.client_id)
            self._joint_state_cache = (np.array([s[0] for s in states]),
                                       np.array([s[1] for s in states]))
        return self._joint_state_cache

    def finger_positions(self) -> np.ndarray:
        """(2,) finger joint positions, metres each."""
        return self._joint_state()[0][7:].copy()

    def finger_velocities(self) -> np.ndarray:
        """(2,) finger joint velocities, m/s each."""
        return self._joint_state()[1][7:].copy()

    def finger_width(self) -> float:
        """Total gripper opening, metres."""
        return float(np.sum(self.finger_positions()))

    def grasp_target_position(self) -> np.ndarray:
        """(3,) world position of the grasp target link (0.105 m beyond the hand flange)."""
        return np.array(self.pb.getLinkState(self.robot_id, GRASP_TARGET_LINK,
                                             computeForwardKinematics=1)[4])

    def set_arm_targets(self, q) -> None:
        """Hold (7,) joint positions (rad) from the next tick on; cancels a running trajectory."""
        q = np.asarray(q, dtype=float)
        if not within_limits(q, tolerance=1e-6):
            raise ValueError("arm target must be 7 finite joint positions within the limits")
        self._require_episode()
        self._follower = None
        self._hold = q.copy()

    def follow_trajectory(self, times, positions, velocities=None,
                          start_time: float | None = None) -> None:
        """Start a trajectory (JointTrajectoryController semantics; replaces a running one).

        Args:
            times: (N,) time_from_start, seconds, strictly increasing, >= 0 (rounded to ns).
            positions: (N, 7) radians within the official limits.
            velocities: optional (N, 7) rad/s; given -> cubic, absent -> linear interpolation.
            start_time: sim seconds at which time_from_start = 0 (None = now); before it the
                arm holds, after it (a start in the past) the trajectory is joined mid-way.
        An empty trajectory (N = 0) stops: the arm holds its current desired position.
        """
        self._require_episode()
        if len(np.asarray(times)) == 0:
            self._hold = self._desired_now()
            self._follower = None
            return
        times, positions, velocities = validate_waypoints(
            times, positions, velocities, q_min=Q_MIN, q_max=Q_MAX)
        # Whole nanoseconds, as a ROS Duration carries them: an in-process run and a ROS run
        # of the same commands stay bit-identical.
        times = np.round(times * 1e9) / 1e9
        if np.any(np.diff(times) <= 0):
            raise ValueError("time_from_start must be strictly increasing (at ns resolution)")
        start = self._desired_now()
        begin = self.time if start_time is None else float(start_time)
        if not np.isfinite(begin):
            raise ValueError("trajectory start_time must be finite")
        self._follower = TrajectoryFollower(begin, start, times, positions, velocities,
                                            start_velocities=self.joint_velocities(),
                                            validated=True)
        self._hold = self._follower.final_positions

    def follow_waypoint(self, duration: float, position) -> None:
        """`follow_trajectory([duration], [position])` (the same checks, errors and
        follower), without the general path's array handling: the in-process robot commands
        one waypoint per control tick.

        Args:
            duration: time_from_start of the waypoint, seconds, finite, >= 0.
            position: (7,) radians within the official limits.
        """
        self._require_episode()
        duration = float(duration)
        q = np.asarray(position, dtype=float)
        if q.shape != (7,):
            raise ValueError(f"positions must have shape (1, 7), got {(1, *q.shape)}")
        check_one_waypoint(duration, q.tolist(), _Q_LOW, _Q_HIGH)
        # Whole nanoseconds, as in follow_trajectory: round() rounds half to even as np.round
        # does, the same bits for every finite value, without a numpy scalar call per tick.
        duration = float(round(duration * 1e9)) / 1e9
        self._follower = TrajectoryFollower.one_waypoint(self.time, self._desired_now(),
                                                         duration, q)
        self._hold = self._follower.final_positions

    def trajectory_active(self) -> bool:
        """True while the current trajectory has waypoints ahead of ``time``."""
        return self._follower is not None and self.time < self._follower.end_time

    def set_joint_positions(self, q) -> None:
        """Teleport the arm to (7,) q (rad, zero velocity); q also becomes the hold target."""
        q = np.asarray(q, dtype=float)
        if q.shape != (7,) or not np.all(np.isfinite(q)):
            raise ValueError("set_joint_positions needs 7 finite joint positions")
        self._teleport(q, None)
        self._follower = None
        self._hold = q.copy()

    def _desired_now(self) -> np.ndarray:
        if self._follower is not None:
            return self._follower.sample(self.time)[0]
        return self._hold.copy()

    def _teleport(self, q, finger: float | None) -> None:
        self._joint_state_cache = None
        self._kinematic_joints = None  # the robot state changed outside a kinematic tick
        for joint, value in zip(ARM_JOINTS, q, strict=True):
            self.pb.resetJointState(self.robot_id, joint, float(value), 0.0)
        if finger is not None:
            for joint in FINGER_JOINTS:
                self.pb.resetJointState(self.robot_id, joint, finger, 0.0)
        if self._held is not None:
            self._held.carry()
        self._separation_known = False  # the robot jumped: the last separation says nothing

    # ----------------------------------------------------------------------------- gripper
    def gripper_open(self, width: float = 0.0) -> None:
        """Open to ``width`` total metres (0 or > 0.08 = fully open); releases a held block."""
        self._require_episode()
        if not np.isfinite(width) or width < 0:
            raise ValueError(f"gripper width must be finite and >= 0, got {width}")
        self._finger_target = FINGER_MAX if width == 0 else min(width / 2, FINGER_MAX)
        if self._held is None:
            return
        held, self._held = self._held, None
        self._separation_known = False  # the robot's body set changed
        centre = held.release()
        in_bin = self._over_bin(centre)
        self._block_states[held.block_id] = BlockState.IN_BIN if in_bin else BlockState.ON_TABLE
        if self.physics == "kinematic":
            self._rest_released(held.body, centre, in_bin)

    def gripper_close(self) -> int | None:
        """Close the fingers; returns the id of the block now held, or None."""
        self._require_episode()
        if self._held is not None:
            return self._held.block_id
        centres = {block_id: np.array(self.pb.getBasePositionAndOrientation(body)[0])
                   for block_id, body in self._block_bodies.items()
                   if self._block_states[block_id] == BlockState.ON_TABLE}
        chosen = select_block(self.grasp_target_position(), centres, self.scene.block_size,
                              self.grasp_tolerance_xy, self.grasp_tolerance_z)
        if chosen is None:
            self._finger_target = 0.0
            return None
        self._held = HeldBlock(self.pb, self.robot_id, HAND_LINK, self._block_bodies[chosen],
                               chosen, self._robot_links)
        self._block_states[chosen] = BlockState.HELD
        self._separation_known = False  # the robot's body set changed
        self._finger_target = self.scene.block_size / 2  # fingers resting on the block sides
        return chosen

    def held_block(self) -> int | None:
        """Id of the block in the gripper, or None."""
        return None if self._held is None else self._held.block_id

    def _over_bin(self, centre: np.ndarray) -> bool:
        offset = np.abs(centre[:2] - np.asarray(self.scene.bin_center))
        return bool(np.all(offset <= bodies.bin_inner_half_extents(self.scene)))

    # -------------------------------------------------------------------------------- time
    def step_control_period(self) -> None:
        """Advance one control period: physics substeps, human motion, safety truth."""
        self._require_episode()
        self._joint_state_cache = None
        if self.physics == "kinematic":
            self._step_kinematic()
            return
        client, robot = self.client_id, self.robot_id
        self._monitor.begin_tick()
        # The human moves first (per tick: at 30 Hz a hand moves ~1 cm), so contacts are
        # checked against where the arms are at the end of the tick.
        shift = self._move_human()
        safety_bodies = self._safety_bodies()
        # Separation bounds (core/safety.py): the last tick's distance, less how far the arms
        # moved, is a lower bound on the distance at the start of this tick.
        bounded = self.separation_bound and self._separation_known
        if bounded:
            # inf reads "beyond the horizon": the horizon itself is the known lower bound.
            lower = min(self._monitor.tick_min_distance, DISTANCE_HORIZON) - shift
            start = self._robot_state()
        # Motor targets persist in PyBullet: constant ones are sent once per tick.
        p.setJointMotorControlArray(robot, FINGER_JOINTS, p.POSITION_CONTROL,
                                    targetPositions=[self._finger_target] * 2,
                                    forces=[FINGER_FORCE] * 2, physicsClientId=client)
        if self._follower is None:
            self._command_arm(self._hold, _ZERO_VELOCITY)
        moved = 0.0
        for _ in range(self.substeps):
            if self._follower is not None:
                self._command_arm(*self._follower.sample_floats(self.time))
            p.stepSimulation(physicsClientId=client)
            self.time += self.physics_dt
            if bounded:
                moved = self._robot_displacement(start)
                if lower - moved > CONTACT_MARGIN:
                    continue  # no contact possible at this step: the query would find none
            self._monitor.collect_contacts(safety_bodies)
        if self._follower is not None and self.time >= self._follower.end_time:
            self._follower = None  # the hold target already equals its last waypoint
        self._update_bin_states()
        self._monitor.end_tick(safety_bodies, drift=(shift + moved) if bounded else None)
        self._separation_known = True

    def _step_kinematic(self) -> None:
        """`step_control_period` without dynamics (module doc): the arms move, the robot is
        placed where the trajectory is at the tick's end, then one safety query."""
        self._monitor.begin_tick()
        shift = self._move_human()
        robot_bodies = self._safety_bodies()
        bounded = self.separation_bound and self._separation_known
        if bounded:
            start = (self._robot_state() if self._kinematic_joints is None
                     else (self._kinematic_joints, self._held_pose()))
        self.time = self._tick_end_time()
        if self._follower is not None:
            q, qd = self._follower.sample(self.time)
            if self.time >= self._follower.end_time:
                self._follower = None
        else:
            q, qd = self._hold, _ZERO_VELOCITY
        finger = float(self._finger_target)
        positions = q.tolist() + [finger, finger]
        velocities = np.asarray(qd, dtype=float).tolist()
        p.resetJointStatesMultiDof(
            self.robot_id, _BOUND_JOINTS, targetValues=[[v] for v in positions],
            targetVelocities=[[v] for v in velocities] + [[0.0], [0.0]],
            physicsClientId=self.client_id)
        # PyBullet reads back exactly these doubles: no read of the joint states this tick.
        self._kinematic_joints = positions
        self._joint_state_cache = (np.array(positions), np.array(velocities + [0.0, 0.0]))
        if self._held is not None:
            self._held.carry()
        drift = (shift + self._robot_displacement(start, positions)) if bounded else None
        self._monitor.end_tick_single_query(robot_bodies, drift=drift)
        self._separation_known = True

    def _rest_released(self, body: int, centre: np.ndarray, in_bin: bool) -> None:
        """Kinematic release: the block lies level (its yaw kept) on the bin's floor, on the
        table below where it was let go, or off the table (below it) when beyond its edge."""
        _, orientation = self.pb.getBasePositionAndOrientation(body)
        yaw = self.pb.getEulerFromQuaternion(orientation)[2]
        half = self.scene.block_size / 2
        tx, ty, _ = self.scene.table_center
        sx, sy, _ = self.scene.table_size
        on_table = abs(centre[0] - tx) <= sx / 2 and abs(centre[1] - ty) <= sy / 2
        z = bodies.BIN_WALL + half if in_bin else (half if on_table else -1.0)
        self.pb.resetBasePositionAndOrientation(
            body, (float(centre[0]), float(centre[1]), z),
            self.pb.getQuaternionFromEuler((0.0, 0.0, yaw)))

    def _command_arm(self, q_des, qd_des) -> None:
        p.setJointMotorControlArray(self.robot_id, ARM_JOINTS, p.POSITION_CONTROL,
                                    targetPositions=q_des, targetVelocities=qd_des,
                                    forces=ARM_FORCES, physicsClientId=self.client_id)

    def _robot_state(self) -> tuple:
        """(joint positions over arm + finger joints, held block pose or None) now."""
        states = p.getJointStates(self.robot_id, _BOUND_JOINTS, physicsClientId=self.client_id)
        return [s[0] for s in states], self._held_pose()

    def _held_pose(self) -> tuple | None:
        """(position, quaternion) of the held block now, or None."""
        return (None if self._held is None else p.getBasePositionAndOrientation(
            self._held.body, physicsClientId=self.client_id))

    def _robot_displacement(self, start: tuple, positions: list | None = None) -> float:
        """Upper bound (metres) on how far any robot point (held block included) moved since
        ``start`` (a `_robot_state`); ``positions``: the joint positions now, if known."""
        client = self.client_id
        if positions is None:  # (the dynamic tick asks every physics step: direct calls)
            positions = [state[0] for state in p.getJointStates(
                self.robot_id, _BOUND_JOINTS, physicsClientId=client)]
        moved = self._reach.displacement(start[0], positions)
        if self._held is not None and start[1] is not None:
            block = p.getBasePositionAndOrientation(self._held.body, physicsClientId=client)
            moved = max(moved, rigid_displacement(start[1], block, self._block_radius))
        return moved

    def _update_bin_states(self) -> None:
        (x_centre, y_centre), (x_half, y_half) = self._bin_centre_half
        top = self.scene.bin_size[2]
        client = self.client_id
        # Only a block near the bin can lie in it: the broadphase names the bodies whose
        # boxes overlap the bin's inner column widened by BIN_SEARCH_MARGIN (its boxes may be
        # a physics step old; a block moves millimetres in a step), and the rule below
        # decides on their centres.
        near = p.getOverlappingObjects(*self._bin_search_box, physicsClientId=client) or ()
        for body, _ in near:
            block_id = self._block_of_body.get(body)
            if block_id is None or self._block_states[block_id] != BlockState.ON_TABLE:
                continue
            x, y, z = p.getBasePositionAndOrientation(body, physicsClientId=client)[0]
            # The rule of _over_bin in plain floats (it runs every tick), plus "below the rim".
            if abs(x - x_centre) <= x_half and abs(y - y_centre) <= y_half and z < top:
                self._block_states[block_id] = BlockState.IN_BIN

    # ------------------------------------------------------------------------------ humans
    def prepare_next_tick(self) -> None:
        """Compute the human's part of the next `step_control_period` now.

        The arms move independently of the robot, so a caller with idle time before the next
        tick (the sync sim node, while its controller decides) takes that work off the tick:
        the hands' next positions, the arm keypoints and body poses, their shift (the
        separation bound) and the next tick's `human_arms`. The human model advances now;
        everything the World reports stays this tick's until the step, which uses what was
        prepared (the same values as computing them in the step). A reset discards it.
        """
        self._require_episode()
        if self._next_human is not None:
            return
        hands = self.human_model.advance(self.control_period)
        points = arm_points(hands, self.scene, self.hand_offset)
        self._next_human = (hands, points, _arm_body_poses(points), self._shift(points),
                            arms_state_from_points(self._tick_end_time(), points, self.scene))

    def _tick_end_time(self) -> float:
        """The time the tick starting now ends at: the dynamic tick's clock arithmetic (one
        ``physics_dt`` added per substep), so every fidelity stamps the same bits."""
        time = self.time
        for _ in range(self.substeps):
            time += self.physics_dt
        return time

    def _move_human(self) -> float:
        """The tick's human motion (prepared or computed now): the arm bodies placed;
        returns how far any arm point moved (`points_shift`, metres)."""
        prepared, self._next_human = self._next_human, None
        if prepared is None:
            self._hands = self.human_model.advance(self.control_period)
            points = arm_points(self._hands, self.scene, self.hand_offset)
            shift = self._shift(points)
            self._place_arms(points)
            return shift
        self._hands, points, poses, shift, arms = prepared
        self._place_arms(points, poses)
        self._arms_now = arms  # stamped with the time this tick ends at (human_arms checks)
        return shift

    def _shift(self, points) -> float:
        """`points_shift` from the arms placed now to ``points``, metres."""
        return points_shift(self._points, points, self.scene.forearm_length,
                            self.scene.forearm_radius)

    def _place_arms(self, points=None, poses=None) -> None:
        """Place the arm bodies at ``points`` (`arm_points` output; None: those of the hands
        now) and ``poses`` (their `_arm_body_poses`, when known)."""
        # Plain floats (arm_points) every tick; the ArmPoses only when asked (arm_poses()).
        if points is None:
            points = arm_points(self._hands, self.scene, self.hand_offset)
        if poses is None:
            poses = _arm_body_poses(points)
        client = self.client_id  # (direct calls: this runs every tick)
        for body, (position, orientation) in zip(self._arm_bodies, poses, strict=True):
            p.resetBasePositionAndOrientation(body, position, orientation,
                                              physicsClientId=client)
        self._points = points
        self._poses: tuple[ArmPose, ArmPose] | None = None
        self._arms_now: HumanArmsState | None = None  # human_arms() of these poses, once asked

    def _safety_bodies(self) -> list[int]:
        robot = [self.robot_id]
        if self._held is not None:
            robot.append(self._held.body)
        return robot

    def human_arms(self) -> HumanArmsState:
        """The arms' capsules (left cylinder, left sphere, right cylinder, right sphere) now."""
        # Built from the points _place_arms derived from the same hands (arms_state's values),
        # once per tick: the executor and the env both ask every tick.
        arms = self._arms_now
        if arms is None or arms.stamp != self.time:
            arms = self._arms_now = arms_state_from_points(self.time, self._points,
                                                           self.scene)
        return arms

    def hand_positions(self) -> np.ndarray:
        """(2, 2) hand-sphere centres (left, right) on the table plane, metres."""
        return np.array(self._hands, dtype=float)

    def arm_poses(self) -> tuple[ArmPose, ArmPose]:
        """Shoulder, elbow, wrist and hand keypoints of (left, right) now."""
        if self._poses is None:
            self._poses = poses_from_points(self._points, self.scene)
        return self._poses

    # ------------------------------------------------------------------------------ safety
    def contacts_this_step(self) -> int:
        """Distinct (robot link or held block, arm primitive) pairs touching during the tick."""
        return len(self._monitor.tick_contacts)

    def min_human_distance(self) -> float:
        """Robot-arm separation at the end of the last tick, metres (inf if > 1.5 m)."""
        return self._monitor.tick_min_distance

    @property
    def safety(self) -> SafetyStats:
        """Contact and distance accumulators of the current episode."""
        return self._monitor.stats

    # ------------------------------------------------------------------------------ blocks
    def all_blocks(self) -> list[Block]:
        """Every block of the episode with its current pose and state, by id."""
        result = []
        for block_id, body in self._block_bodies.items():
            position, orientation = self.pb.getBasePositionAndOrientation(body)
            yaw = self.pb.getEulerFromQuaternion(orientation)[2]
            result.append(Block(block_id, np.array(position), yaw, self._block_states[block_id]))
        return result

    def block_poses(self) -> list[tuple[int, BlockState, tuple, tuple]]:
        """(id, state, position, orientation quaternion x y z w) of every block, by id: what
        `all_blocks` is made of, without building Blocks (a cheap per-tick change test)."""
        states, base_pose = self._block_states, self.pb.getBasePositionAndOrientation
        return [(block_id, states[block_id], *base_pose(body))
                for block_id, body in self._block_bodies.items()]

    def blocks(self) -> list[Block]:
        """The task list: blocks on the table or held (not in the bin, not fallen off)."""
        return [b for b in self.all_blocks()
                if b.state == BlockState.HELD
                or (b.state == BlockState.ON_TABLE and b.position[2] > -0.05)]

    # ------------------------------------------------------------------------------ camera
    def visual_state(self) -> VisualState:
        """Poses of everything a camera sees (for a mirror World, see core/render_worker.py)."""
        poses = {block_id: tuple(tuple(v) for v in self.pb.getBasePositionAndOrientation(body))
                 for block_id, body in self._block_bodies.items()}
        return VisualState(self.joint_positions(), self.finger_positions(), poses,
                           self.hand_positions())

    def show_visual_state(self, state: VisualState) -> None:
        """Teleport robot, blocks and arms to ``state`` (rendering only: physics is not run)."""
        self._require_episode()
        self._joint_state_cache = None
        self._kinematic_joints = None  # the robot state changed outside a kinematic tick
        for joint, value in zip(ARM_JOINTS + FINGER_JOINTS,
                                (*state.joint_positions, *state.finger_positions), strict=True):
            self.pb.resetJointState(self.robot_id, joint, float(value), 0.0)
        for block_id, (position, orientation) in state.block_poses.items():
            self.pb.resetBasePositionAndOrientation(self._block_bodies[block_id], position,
                                                    orientation)
        self._hands = np.array(state.hands, dtype=float)
        self._place_arms()
        self._separation_known = False

    def render_camera(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(rgb (H, W, 3) uint8, K (3, 3), T_world_camera (4, 4)) of the overhead camera."""
        self._put_on_textures()
        view, projection = self.camera.pybullet_matrices(self.pb)
        _, _, rgba, _, _ = self.pb.getCameraImage(
            self.camera.width, self.camera.height, view, projection,
            renderer=p.ER_TINY_RENDERER, flags=p.ER_NO_SEGMENTATION_MASK)
        rgb = np.asarray(rgba, dtype=np.uint8).reshape(self.camera.height, self.camera.width,
                                                        4)[:, :, :3]
        return np.ascontiguousarray(rgb), self.camera.intrinsics(), self.camera.world_from_camera()

    def _put_on_textures(self) -> None:
        """Each block's marker texture on its top face, drawn once per World and loaded once
        per PyBullet simulation when a frame is first rendered (a World that never renders,
        as in training, draws and loads none)."""
        missing = sorted(self._untextured - set(self._textures))
        paths = write_block_assets(self.asset_dir, missing, self.aruco_dictionary_name)
        for block_id in missing:
            self._textures[block_id] = self.pb.loadTexture(str(paths[block_id]))
        for block_id in sorted(self._untextured):
            self.pb.changeVisualShape(self._block_bodies[block_id], -1,
                                      textureUniqueId=self._textures[block_id])
        self._untextured.clear()

    # ---------------------------------------------------------------------------- teardown
    def _require_episode(self) -> None:
        if not self._episode_ready:
            raise RuntimeError("call World.reset(seed) before using the episode")

    def close(self) -> None:
        """Disconnect the PyBullet client and delete the private asset folder."""
        if self.pb is not None:
            with contextlib.suppress(p.error):
                self.pb.disconnect()
            self.pb = None
        if self._own_asset_dir:
            shutil.rmtree(self.asset_dir, ignore_errors=True)

    def __enter__(self) -> World:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
