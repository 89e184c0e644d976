"""Franka Emika Panda model constants shared by the sim and the motion stack.

Joint limits are Franka's official ones (the pybullet_data URDF's <limit> tags are wider).
"""

from __future__ import annotations

import numpy as np

ARM_JOINT_NAMES: tuple[str, ...] = tuple(f"panda_joint{i}" for i in range(1, 8))
FINGER_JOINT_NAMES: tuple[str, ...] = ("panda_finger_joint1", "panda_finger_joint2")
JOINT_NAMES: tuple[str, ...] = ARM_JOINT_NAMES + FINGER_JOINT_NAMES

# radians
Q_MIN = np.array([-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973])
Q_MAX = np.array([2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973])
# rad/s
QD_MAX = np.array([2.1750, 2.1750, 2.1750, 2.1750, 2.6100, 2.6100, 2.6100])
# A ready pose above the table, gripper pointing down.
Q_HOME = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
# metres, per finger (the gripper opens 0..0.08 in total)
FINGER_MAX = 0.04

for _array in (Q_MIN, Q_MAX, QD_MAX, Q_HOME):
    _array.setflags(write=False)


def within_limits(q, tolerance: float = 0.0) -> bool:
    """True when the (7,) configuration is finite and inside the official limits."""
    q = np.asarray(q, dtype=float)
    return bool(
        q.shape == (7,)
        and np.isfinite(q).all()
        and (q >= Q_MIN - tolerance).all()
        and (q <= Q_MAX + tolerance).all()
    )
