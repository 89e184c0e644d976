"""Franka Panda forward and inverse kinematics in numpy (no pybullet at run time).

Frames are those of the pybullet_data ``franka_panda/panda.urdf`` (the sim's robot), in the
robot base frame (= world: base at the origin on the table top, z up), metres and radians.

API
---
- ``FRAME_NAMES``: the link frames FK returns, in order; ``FRAME_INDEX[name]`` their index.
  0 ``panda_link0`` (base, identity) … 7 ``panda_link7``, 8 ``panda_link8`` (flange),
  9 ``panda_hand``, 10 ``panda_grasptarget`` (0.105 m past the hand along its z),
  11 ``panda_leftfinger``, 12 ``panda_rightfinger`` (at the given finger opening).
  Frame k of 1..7 is the frame of joint k (it rotates about its own z by q[k-1]).
- ``forward_kinematics_batch(qs (N, 7), finger=FINGER_MAX) -> (N, 13, 4, 4)`` homogeneous
  transforms base←frame, vectorised over N configurations.
- ``forward_kinematics(q (7,)) -> (13, 4, 4)``; ``grasp_pose(q) -> (4, 4)`` the grasp-target
  frame.
- ``solve_grasp_ik(position, yaw=None, q_seed=None, rng=None) -> IKResult``: a configuration
  whose grasp target is at ``position`` with the gripper pointing straight down (hand z =
  -world z), hand x along (cos yaw, sin yaw, 0) when ``yaw`` is given (free otherwise), inside
  Franka's official limits. ``IKResult.success`` is True only when FK verifies the answer
  (< 1 mm, < 0.01 rad); otherwise the result says unreachable and why.

The chain is Craig's modified Denavit–Hartenberg convention with Franka's published table
(identical to the URDF joint origins): T_k = RotX(alpha) · Trans(a, 0, 0) · RotZ(q_k) ·
Trans(0, 0, d).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from hrc_domain.panda import FINGER_MAX, Q_HOME, Q_MAX, Q_MIN

FRAME_NAMES: tuple[str, ...] = (
    "panda_link0",
    "panda_link1",
    "panda_link2",
    "panda_link3",
    "panda_link4",
    "panda_link5",
    "panda_link6",
    "panda_link7",
    "panda_link8",
    "panda_hand",
    "panda_grasptarget",
    "panda_leftfinger",
    "panda_rightfinger",
)
FRAME_INDEX: dict[str, int] = {name: i for i, name in enumerate(FRAME_NAMES)}
GRASP_FRAME = FRAME_INDEX["panda_grasptarget"]
HAND_FRAME = FRAME_INDEX["panda_hand"]
N_FRAMES = len(FRAME_NAMES)

# Modified DH rows (a, d, alpha) of joints 1..7 and the fixed flange (link8), metres/radians.
_DH = np.array(
    [
        (0.0, 0.333, 0.0),
        (0.0, 0.0, -np.pi / 2),
        (0.0, 0.316, np.pi / 2),
        (0.0825, 0.0, np.pi / 2),
        (-0.0825, 0.384, -np.pi / 2),
        (0.0, 0.0, np.pi / 2),
        (0.088, 0.0, np.pi / 2),
        (0.0, 0.107, 0.0),
    ]
)
HAND_YAW_OFFSET = -np.pi / 4  # panda_hand is rotated about the flange z
GRASP_OFFSET = 0.105  # metres, grasp target past the hand along hand z
FINGER_BASE_Z = 0.0584  # metres, finger joints' origin along hand z


def _rot_x(alpha: float) -> np.ndarray:
    c, s = np.cos(alpha), np.sin(alpha)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def _trans(x: float, y: float, z: float) -> np.ndarray:
    transform = np.eye(4)
    transform[:3, 3] = (x, y, z)
    return transform


def _rot_z(theta: float) -> np.ndarray:
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


# Per joint, the part before RotZ(q) and the part after it (Trans(0, 0, d)).
_PRE = np.stack([_rot_x(alpha) @ _trans(a, 0, 0) for a, _, alpha in _DH])
_POST_D = _DH[:, 1]
# T_k(q) = PRE_k · RotZ(q) · Trans(d_k) is linear in (cos q, sin q): T_k = c·A_k + s·B_k + C_k,
# so all seven joint transforms of N configurations come from three array operations.
_ROT_Z_COS = np.diag([1.0, 1.0, 0.0, 0.0])
_ROT_Z_SIN = np.array([[0, -1.0, 0, 0], [1.0, 0, 0, 0], [0, 0, 0, 0], [0, 0, 0, 0]])
_ROT_Z_ONE = np.diag([0.0, 0.0, 1.0, 1.0])
_JOINT_COS = np.stack([_PRE[k] @ _ROT_Z_COS @ _trans(0, 0, _POST_D[k]) for k in range(7)])
_JOINT_SIN = np.stack([_PRE[k] @ _ROT_Z_SIN @ _trans(0, 0, _POST_D[k]) for k in range(7)])
_JOINT_ONE = np.stack([_PRE[k] @ _ROT_Z_ONE @ _trans(0, 0, _POST_D[k]) for k in range(7)])
_FLANGE = _PRE[7] @ _trans(0, 0, _POST_D[7])
_HAND = _FLANGE @ _rot_z(HAND_YAW_OFFSET)
_GRASP_IN_HAND = _trans(0, 0, GRASP_OFFSET)


def forward_kinematics_batch(qs, finger: float = FINGER_MAX) -> np.ndarray:
    """All link frames for N configurations.

    Args:
        qs: (N, 7) joint angles, radians (a (7,) array is treated as N = 1).
        finger: opening of each finger along hand ±y, metres (0..FINGER_MAX).

    Returns:
        (N, 13, 4, 4) float64 transforms base←frame, frames in ``FRAME_NAMES`` order.
    """
    qs = np.asarray(qs, dtype=np.float64).reshape(-1, 7)
    n = qs.shape[0]
    frames = np.empty((n, N_FRAMES, 4, 4))
    frames[:, 0] = np.eye(4)
    joints = (
        np.cos(qs)[..., None, None] * _JOINT_COS
        + np.sin(qs)[..., None, None] * _JOINT_SIN
        + _JOINT_ONE
    )  # (N, 7, 4, 4)
    current = frames[:, 1] = joints[:, 0]
    for k in range(1, 7):
        current = frames[:, k + 1] = current @ joints[:, k]
    link7 = frames[:, 7]
    frames[:, 8] = link7 @ _FLANGE
    hand = link7 @ _HAND
    frames[:, 9] = hand
    frames[:, 10] = hand @ _GRASP_IN_HAND
    frames[:, 11] = hand @ _trans(0, finger, FINGER_BASE_Z)
    frames[:, 12] = hand @ _trans(0, -finger, FINGER_BASE_Z)
    return frames


def forward_kinematics(q, finger: float = FINGER_MAX) -> np.ndarray:
    """(13, 4, 4) link frames base←frame of one (7,) configuration (see FRAME_NAMES).

    Compiled (kernels.frames: the same bits as ``forward_kinematics_batch(q, finger)[0]``,
    an order of magnitude cheaper for one configuration; IK runs it every iteration)."""
    from . import kernels  # (kernels is built on this module's constants)

    return kernels.frames(q, finger)


def grasp_pose(q) -> np.ndarray:
    """(4, 4) base←grasp-target transform of one (7,) configuration."""
    return forward_kinematics(q)[GRASP_FRAME]


def down_rotation(yaw: float) -> np.ndarray:
    """(3, 3) gripper orientation pointing down: z = -world z, x = (cos yaw, sin yaw, 0)."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, s, 0.0], [s, -c, 0.0], [0.0, 0.0, -1.0]])


def _jacobian(frames: np.ndarray, point: np.ndarray) -> np.ndarray:
    """(6, 7) geometric Jacobian (linear rows first) of ``point`` (3,) fixed to the flange
    (compiled: kernels.jacobian, the same bits as `_jacobian_numpy`; IK runs it every
    iteration)."""
    from . import kernels

    return kernels.jacobian(frames, point)


def _jacobian_numpy(frames: np.ndarray, point: np.ndarray) -> np.ndarray:
    """The numpy form of `_jacobian` (the reference of the compiled one)."""
    axes = frames[1:8, :3, 2]
    lever = point - frames[1:8, :3, 3]
    jac = np.empty((6, 7))
    # np.cross(axes, lever).T, component by component (the same products and differences).
    a0, a1, a2 = axes.T
    b0, b1, b2 = lever.T
    jac[0] = a1 * b2 - a2 * b1
    jac[1] = a2 * b0 - a0 * b2
    jac[2] = a0 * b1 - a1 * b0
    jac[3:] = axes.T
    return jac


def _cross(a, b) -> np.ndarray:
    """np.cross of two (3,) vectors in plain floats (the same products and differences,
    the same bits; IK calls it a few times per iteration)."""
    (a0, a1, a2), (b0, b1, b2) = a.tolist(), b.tolist()
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def grasp_jacobian(q) -> tuple[np.ndarray, np.ndarray]:
    """The grasp point (3,) of the (7,) ``q`` (metres, base frame) and its (3, 7) position
    Jacobian (metres per radian)."""
    frames = forward_kinematics(q)
    point = frames[GRASP_FRAME, :3, 3]
    return point.copy(), _jacobian(frames, point)[:3]


def cartesian_directions(q, directions, damping: float = 0.05) -> np.ndarray:
    """(D, 7) joint-space directions moving the grasp point of the (7,) ``q`` along each of
    the (D, 3) Cartesian ``directions`` (damped least squares on the position Jacobian; the
    orientation is left free). Used by the retreat to lift the hand off the table."""
    _, linear = grasp_jacobian(q)  # (3, 7)
    solve = linear.T @ np.linalg.inv(linear @ linear.T + damping**2 * np.eye(3))  # (7, 3)
    return (solve @ np.asarray(directions, dtype=float).reshape(-1, 3).T).T


@dataclass(frozen=True)
class IKResult:
    """Outcome of an IK query.

    Attributes:
        success: True only when the answer was verified by FK within tolerance and limits.
        q: (7,) radians, the best configuration found (even when not successful).
        position_error: metres, |FK grasp position - target|.
        orientation_error: radians, angle between the achieved and wanted gripper orientation
            (only the pointing direction when yaw is free).
        message: why it failed ("" on success).
    """

    success: bool
    q: np.ndarray
    position_error: float
    orientation_error: float
    message: str = ""


def _pose_error(frames, position, rotation, yaw_free) -> tuple[np.ndarray, float, float]:
    """(error (6,): position then rotation, position error m, angle rad) of the grasp frame
    against the wanted pose: `_pose_error_numpy`'s operations in plain floats (the same
    bits; IK runs it every iteration). The rotation matrices' product stays numpy's."""
    grasp = frames[GRASP_FRAME]
    error_position = position - grasp[:3, 3]
    if yaw_free:
        error_rotation = _cross(grasp[:3, 2], rotation[:, 2]).tolist()
        angle = float(np.arccos(min(max(grasp[:3, 2] @ rotation[:, 2], -1.0), 1.0)))
    else:
        current = grasp[:3, :3]
        (c00, c01, c02), (c10, c11, c12), (c20, c21, c22) = current.tolist()
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = rotation.tolist()
        # 0.5 * sum(cross(current[:, i], rotation[:, i])): sum() starts from 0, then adds
        # column 0, 1, 2's cross products component by component.
        x = ((0.0 + (c10 * r20 - c20 * r10)) + (c11 * r21 - c21 * r11)) + (c12 * r22 - c22 * r12)
        y = ((0.0 + (c20 * r00 - c00 * r20)) + (c21 * r01 - c01 * r21)) + (c22 * r02 - c02 * r22)
        z = ((0.0 + (c00 * r10 - c10 * r00)) + (c01 * r11 - c11 * r01)) + (c02 * r12 - c12 * r02)
        error_rotation = [0.5 * x, 0.5 * y, 0.5 * z]
        product = current.T @ rotation
        # np.trace adds the diagonal in order.
        cos_angle = ((product[0, 0] + product[1, 1]) + product[2, 2] - 1.0) / 2.0
        angle = float(np.arccos(min(max(cos_angle, -1.0), 1.0)))
    return (np.array(error_position.tolist() + error_rotation),
            math.sqrt(error_position.dot(error_position)),  # = np.linalg.norm, bit for bit
            angle)


def _pose_error_numpy(frames, position, rotation, yaw_free) -> tuple[np.ndarray, float, float]:
    """The numpy form of `_pose_error` (its reference)."""
    grasp = frames[GRASP_FRAME]
    error_position = position - grasp[:3, 3]
    if yaw_free:
        error_rotation = _cross(grasp[:3, 2], rotation[:, 2])
        angle = float(np.arccos(np.clip(grasp[:3, 2] @ rotation[:, 2], -1.0, 1.0)))
    else:
        current = grasp[:3, :3]
        error_rotation = 0.5 * sum(_cross(current[:, i], rotation[:, i]) for i in range(3))
        cos_angle = (np.trace(current.T @ rotation) - 1.0) / 2.0
        angle = float(np.arccos(np.clip(cos_angle, -1.0, 1.0)))
    return (
        np.concatenate([error_position, error_rotation]),
        float(np.linalg.norm(error_position)),
        angle,
    )


def _dls(q, position, rotation, yaw_free, iterations, damping) -> tuple[np.ndarray, float, float]:
    """Damped least squares from q, clipped to the limits every step."""
    damped = damping**2 * np.eye(6)
    for _ in range(iterations):
        frames = forward_kinematics(q)
        error, position_error, angle = _pose_error(frames, position, rotation, yaw_free)
        if position_error < 1e-5 and angle < 1e-4:
            break
        jac = _jacobian(frames, frames[GRASP_FRAME, :3, 3])
        # Limit the task-space step so the linearisation stays valid far from the goal.
        step_norm = math.sqrt(error.dot(error))  # = np.linalg.norm(error), bit for bit
        if step_norm > 0.2:
            error = error * (0.2 / step_norm)
        dq = jac.T @ np.linalg.solve(jac @ jac.T + damped, error)
        q = np.clip(q + dq, Q_MIN, Q_MAX)
    frames = forward_kinematics(q)
    _, position_error, angle = _pose_error(frames, position, rotation, yaw_free)
    return q, position_error, angle


def solve_grasp_ik(
    position,
    yaw: float | None = None,
    q_seed=None,
    rng: np.random.Generator | None = None,
    max_restarts: int = 20,
    iterations: int = 150,
    position_tolerance: float = 1e-3,
    orientation_tolerance: float = 1e-2,
) -> IKResult:
    """Joint configuration putting the grasp target at ``position`` with the gripper down.

    Args:
        position: (3,) metres, base frame, wanted origin of panda_grasptarget.
        yaw: radians, wanted hand x direction in the table plane; None leaves it free.
        q_seed: (7,) first starting point (e.g. the current configuration); Q_HOME if None.
        rng: source of random restarts (seeded default when None, so results are repeatable).
        max_restarts: random restarts after the seed and home starts fail.
        iterations: DLS iterations per start.
        position_tolerance, orientation_tolerance: metres / radians for success.

    Returns:
        IKResult; success is False (with a message) when no start converged within limits.
    """
    position = np.asarray(position, dtype=np.float64).reshape(3)
    if not np.all(np.isfinite(position)):
        return IKResult(False, np.array(Q_HOME), np.inf, np.inf, "target position is not finite")
    if yaw is not None and not np.isfinite(yaw):
        return IKResult(False, np.array(Q_HOME), np.inf, np.inf, "yaw is not finite")
    yaw_free = yaw is None
    rotation = down_rotation(0.0 if yaw_free else float(yaw))
    rng = np.random.default_rng(0) if rng is None else rng
    starts = []
    if q_seed is not None:
        seed = np.asarray(q_seed, dtype=np.float64).reshape(7)
        if np.all(np.isfinite(seed)):
            starts.append(np.clip(seed, Q_MIN, Q_MAX))
    home = np.array(Q_HOME)
    # Home with the base turned towards the target and the wrist turned to the yaw.
    home[0] = np.clip(np.arctan2(position[1], position[0]), Q_MIN[0], Q_MAX[0])
    if not yaw_free:
        home[6] = np.clip(Q_HOME[6] + home[0] - float(yaw), Q_MIN[6], Q_MAX[6])
    starts.append(home)
    best: IKResult | None = None
    for attempt in range(len(starts) + max_restarts):
        if attempt < len(starts):
            start = starts[attempt]
        else:
            start = np.clip(home + rng.normal(0.0, 0.6, 7), Q_MIN, Q_MAX)
        q, position_error, angle = _dls(start, position, rotation, yaw_free, iterations, 0.05)
        ok = position_error < position_tolerance and angle < orientation_tolerance
        if ok:
            return IKResult(True, q, position_error, angle)
        if (
            best is None
            or position_error + 0.1 * angle < best.position_error + 0.1 * best.orientation_error
        ):
            best = IKResult(False, q, position_error, angle)
    return IKResult(
        False,
        best.q,
        best.position_error,
        best.orientation_error,
        f"unreachable: best of {len(starts) + max_restarts} starts missed by "
        f"{best.position_error * 1000:.1f} mm / {best.orientation_error:.3f} rad within limits",
    )
