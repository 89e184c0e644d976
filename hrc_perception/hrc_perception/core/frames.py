"""Rigid transforms given as ROS parameters (no tf2 here): parsing, validation, application.

A transform ``T_a_b`` is a (4, 4) float64 homogeneous matrix mapping points expressed in frame
``b`` into frame ``a``: ``p_a = T_a_b @ [p_b, 1]``. As a parameter it is a flat list of either

- 7 numbers ``[x, y, z, qx, qy, qz, qw]`` (metres; unit quaternion in ROS order, w last), or
- 16 numbers, the 4x4 matrix in row-major order (last row ``0 0 0 1``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

_ORTHONORMAL_TOLERANCE = 1e-6
_QUATERNION_NORM_TOLERANCE = 1e-3


def quaternion_to_matrix(quaternion_xyzw: Sequence[float]) -> np.ndarray:
    """(3, 3) rotation matrix of a unit quaternion given as (x, y, z, w)."""
    x, y, z, w = (float(v) for v in quaternion_xyzw)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def matrix_to_quaternion(rotation: np.ndarray) -> np.ndarray:
    """(4,) unit quaternion (x, y, z, w), w >= 0, of a (3, 3) rotation matrix."""
    m = np.asarray(rotation, dtype=float)
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    if trace > 0:
        s = 2.0 * np.sqrt(trace + 1.0)
        q = [(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, s / 4]
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = [s / 4, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s, (m[2, 1] - m[1, 2]) / s]
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = [(m[0, 1] + m[1, 0]) / s, s / 4, (m[1, 2] + m[2, 1]) / s, (m[0, 2] - m[2, 0]) / s]
    else:
        s = 2.0 * np.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = [(m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, s / 4, (m[1, 0] - m[0, 1]) / s]
    q = np.asarray(q)
    q /= np.linalg.norm(q)
    return -q if q[3] < 0 else q


def yaw_quaternion(yaw: float) -> np.ndarray:
    """(4,) quaternion (x, y, z, w) of a rotation by ``yaw`` radians about z."""
    return np.array([0.0, 0.0, np.sin(yaw / 2.0), np.cos(yaw / 2.0)])


def make_transform(rotation: np.ndarray, translation: Sequence[float]) -> np.ndarray:
    """(4, 4) homogeneous transform from a (3, 3) rotation and a (3,) translation."""
    transform = np.eye(4)
    transform[:3, :3] = rotation
    transform[:3, 3] = np.asarray(translation, dtype=float).reshape(3)
    return transform


def parse_transform(values: Sequence[float], name: str = "transform") -> np.ndarray:
    """(4, 4) transform from a 7-number pose or a 16-number row-major matrix (see module doc).

    Raises:
        ValueError: wrong length, non-finite values, a quaternion far from unit norm, or a
            matrix whose rotation part is not orthonormal / whose last row is not 0 0 0 1.
    """
    array = np.asarray(values, dtype=float).ravel()
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name}: all values must be finite, got {list(array)}")
    if array.size == 7:
        quaternion = array[3:]
        norm = float(np.linalg.norm(quaternion))
        if abs(norm - 1.0) > _QUATERNION_NORM_TOLERANCE:
            raise ValueError(f"{name}: quaternion (qx, qy, qz, qw) must have unit norm, "
                             f"got norm {norm:.6f}")
        return make_transform(quaternion_to_matrix(quaternion / norm), array[:3])
    if array.size == 16:
        transform = array.reshape(4, 4)
        if not np.allclose(transform[3], [0, 0, 0, 1]):
            raise ValueError(f"{name}: the last row of a 4x4 transform must be 0 0 0 1")
        rotation = transform[:3, :3]
        if (not np.allclose(rotation @ rotation.T, np.eye(3), atol=_ORTHONORMAL_TOLERANCE)
                or np.linalg.det(rotation) < 0):
            raise ValueError(f"{name}: the 3x3 rotation block must be a proper rotation")
        return transform.copy()
    raise ValueError(f"{name}: expected 7 values [x y z qx qy qz qw] or 16 (row-major 4x4), "
                     f"got {array.size}")


def transform_points(transform: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Apply a (4, 4) transform to (N, 3) or (3,) points; same shape out."""
    points = np.asarray(points, dtype=float)
    return points @ transform[:3, :3].T + transform[:3, 3]


def invert_transform(transform: np.ndarray) -> np.ndarray:
    """Inverse of a rigid (4, 4) transform."""
    rotation = transform[:3, :3]
    return make_transform(rotation.T, -rotation.T @ transform[:3, 3])
