"""A geometric goal-collision check: is a grasp at a table point occupied by a human arm?

This is the default :class:`~hrc_task_rl.core.types.GoalCheck` (Algorithm 2's
``Collision_Check(a_k)``): the gripper at a top-down grasp over ``xy`` is modelled as a vertical
capsule (``gripper_radius`` around the axis from the block's top face up ``column_height``
metres: fingers, hand and wrist), tested against every human-arm capsule inflated by
``inflation``. It needs only the arm primitives, so the in-process and the ROS environments
evaluate it identically from the same ``HumanArmsState``. The motion planner's joint-space check
of the goal configuration remains the authority during execution (its verdict arrives as
``TaskOutcome.goal_collision``).
"""

from __future__ import annotations

import numpy as np
from hrc_sim.core.scene import SceneConfig
from hrc_sim.core.types import HumanArmsState


class GripperColumnCheck:
    """Goal check of a top-down grasp at a table point against the human-arm capsules.

    Args:
        scene: block size (grasp height) and geometry.
        gripper_radius: radius of the gripper column, metres (Panda hand ≈ 0.2 m wide across
            its fingers' travel; 0.06 covers the closed fingers and the hand body around the axis).
        column_height: length of the column above the block's top face, metres.
        inflation: safety margin added to every arm radius, metres.
    """

    def __init__(self, scene: SceneConfig | None = None, gripper_radius: float = 0.06,
                 column_height: float = 0.25, inflation: float = 0.02) -> None:
        if gripper_radius <= 0 or column_height <= 0 or inflation < 0:
            raise ValueError("gripper_radius and column_height must be > 0, inflation >= 0")
        self.scene = scene or SceneConfig()
        self.gripper_radius = float(gripper_radius)
        self.column_height = float(column_height)
        self.inflation = float(inflation)

    def __call__(self, xy: np.ndarray, arms: HumanArmsState) -> bool:
        """True when the grasp column at ``xy`` ((2,), metres) touches an inflated arm."""
        xy = np.asarray(xy, dtype=np.float64).reshape(2)
        bottom = np.array([xy[0], xy[1], self.scene.block_size])
        top = bottom + np.array([0.0, 0.0, self.column_height])
        for capsule in arms.capsules:
            gap = segment_segment_distance(bottom, top, capsule.start, capsule.end)
            if gap <= self.gripper_radius + capsule.radius + self.inflation:
                return True
        return False


def segment_segment_distance(p0, p1, q0, q1) -> float:
    """Smallest distance between 3-D segments p0→p1 and q0→q1 (points allowed), metres."""
    p0, p1, q0, q1 = (np.asarray(v, dtype=np.float64) for v in (p0, p1, q0, q1))
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a, e, f = float(d1 @ d1), float(d2 @ d2), float(d2 @ r)
    eps = 1e-12
    if a <= eps and e <= eps:
        return float(np.linalg.norm(r))
    if a <= eps:
        s, t = 0.0, float(np.clip(f / e, 0.0, 1.0))
    else:
        c = float(d1 @ r)
        if e <= eps:
            s, t = float(np.clip(-c / a, 0.0, 1.0)), 0.0
        else:
            b = float(d1 @ d2)
            denom = a * e - b * b
            s = float(np.clip((b * f - c * e) / denom, 0.0, 1.0)) if denom > eps else 0.0
            t = (b * s + f) / e
            # Clamp t to the segment and recompute s for the clamped t (Ericson, RTCD 5.1.9).
            if t < 0.0:
                t, s = 0.0, float(np.clip(-c / a, 0.0, 1.0))
            elif t > 1.0:
                t, s = 1.0, float(np.clip((b - c) / a, 0.0, 1.0))
    return float(np.linalg.norm((p0 + s * d1) - (q0 + t * d2)))
