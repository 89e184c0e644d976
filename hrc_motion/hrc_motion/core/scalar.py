"""Pure-Python (float arithmetic, no numpy) kinematics and geometry for ONE configuration.

numpy's per-call overhead (~1 µs per operation) makes a single-configuration check cost
hundreds of µs; the same arithmetic on Python floats is ~10× faster. These functions mirror
``kinematics.forward_kinematics_batch`` and ``capsules.segment_distance`` exactly (the tests
compare them) and serve ``CollisionModel.in_collision``.
"""

from __future__ import annotations

from math import cos, sin, sqrt

from hrc_motion.core.capsules import PANDA_CAPSULES
from hrc_motion.core.kinematics import _DH, FINGER_BASE_Z, HAND_YAW_OFFSET

# Per joint: (a, d, cos alpha, sin alpha) as plain floats (alpha is 0 or ±pi/2).
_JOINTS = tuple(
    (float(a), float(d), round(cos(alpha)), round(sin(alpha))) for a, d, alpha in _DH[:7]
)
_FLANGE_D = float(_DH[7, 1])
_HAND_C, _HAND_S = cos(HAND_YAW_OFFSET), sin(HAND_YAW_OFFSET)
_CAPSULES = tuple((c.frame, c.start, c.end, c.radius) for c in PANDA_CAPSULES)

Frame = tuple[tuple[float, float, float], ...]  # columns x, y, z, origin (each (3,))


def link_frames(q, finger: float) -> list[Frame]:
    """Frames 0..12 as in kinematics.FRAME_NAMES (None for the unused 8 and 10)."""
    x, y, z, t = (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0), (0.0, 0.0, 0.0)
    frames: list = [(x, y, z, t)]
    for (a, d, _ca, sa), angle in zip(_JOINTS, q):
        # T · RotX(alpha) · Trans(a, 0, 0): alpha is a multiple of pi/2, so columns swap.
        if sa:
            y, z = (z[0] * sa, z[1] * sa, z[2] * sa), (-y[0] * sa, -y[1] * sa, -y[2] * sa)
        if a:
            t = (t[0] + a * x[0], t[1] + a * x[1], t[2] + a * x[2])
        c, s = cos(angle), sin(angle)
        x, y = (
            (x[0] * c + y[0] * s, x[1] * c + y[1] * s, x[2] * c + y[2] * s),
            (y[0] * c - x[0] * s, y[1] * c - x[1] * s, y[2] * c - x[2] * s),
        )
        if d:
            t = (t[0] + d * z[0], t[1] + d * z[1], t[2] + d * z[2])
        frames.append((x, y, z, t))
    # Flange, then the hand turned about z; fingers slide along the hand's ±y.
    t = (t[0] + _FLANGE_D * z[0], t[1] + _FLANGE_D * z[1], t[2] + _FLANGE_D * z[2])
    c, s = _HAND_C, _HAND_S
    x, y = (
        (x[0] * c + y[0] * s, x[1] * c + y[1] * s, x[2] * c + y[2] * s),
        (y[0] * c - x[0] * s, y[1] * c - x[1] * s, y[2] * c - x[2] * s),
    )
    hand = (x, y, z, t)
    base = (t[0] + FINGER_BASE_Z * z[0], t[1] + FINGER_BASE_Z * z[1], t[2] + FINGER_BASE_Z * z[2])
    left = (base[0] + finger * y[0], base[1] + finger * y[1], base[2] + finger * y[2])
    right = (base[0] - finger * y[0], base[1] - finger * y[1], base[2] - finger * y[2])
    frames += [None, hand, None, (x, y, z, left), (x, y, z, right)]
    return frames


def capsule_segments(q, finger: float) -> list[tuple[tuple[float, ...], tuple[float, ...], float]]:
    """Per robot capsule: (start (3,), end (3,), radius), world frame, metres."""
    frames = link_frames(q, finger)
    segments = []
    for frame_index, (sx, sy, sz), (ex, ey, ez), radius in _CAPSULES:
        x, y, z, t = frames[frame_index]
        start = (
            t[0] + x[0] * sx + y[0] * sy + z[0] * sz,
            t[1] + x[1] * sx + y[1] * sy + z[1] * sz,
            t[2] + x[2] * sx + y[2] * sy + z[2] * sz,
        )
        end = (
            t[0] + x[0] * ex + y[0] * ey + z[0] * ez,
            t[1] + x[1] * ex + y[1] * ey + z[1] * ez,
            t[2] + x[2] * ex + y[2] * ey + z[2] * ez,
        )
        segments.append((start, end, radius))
    return segments


def segment_distance(p0, p1, q0, q1) -> float:
    """Distance between segments p0–p1 and q0–q1 (3-tuples), as capsules.segment_distance."""
    d1 = (p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2])
    d2 = (q1[0] - q0[0], q1[1] - q0[1], q1[2] - q0[2])
    r = (p0[0] - q0[0], p0[1] - q0[1], p0[2] - q0[2])
    a = d1[0] * d1[0] + d1[1] * d1[1] + d1[2] * d1[2]
    e = d2[0] * d2[0] + d2[1] * d2[1] + d2[2] * d2[2]
    f = d2[0] * r[0] + d2[1] * r[1] + d2[2] * r[2]
    eps = 1e-12
    if a <= eps and e <= eps:
        s = t = 0.0
    elif a <= eps:
        s, t = 0.0, min(max(f / e, 0.0), 1.0)
    else:
        c = d1[0] * r[0] + d1[1] * r[1] + d1[2] * r[2]
        if e <= eps:
            s, t = min(max(-c / a, 0.0), 1.0), 0.0
        else:
            b = d1[0] * d2[0] + d1[1] * d2[1] + d1[2] * d2[2]
            denom = a * e - b * b
            s = min(max((b * f - c * e) / denom, 0.0), 1.0) if denom > eps else 0.0
            t = (b * s + f) / e
            if t < 0.0:
                s, t = min(max(-c / a, 0.0), 1.0), 0.0
            elif t > 1.0:
                s, t = min(max((b - c) / a, 0.0), 1.0), 1.0
    dx = r[0] + d1[0] * s - d2[0] * t
    dy = r[1] + d1[1] * s - d2[1] * t
    dz = r[2] + d1[2] * s - d2[2] * t
    return sqrt(dx * dx + dy * dy + dz * dz)


def length(p0, p1) -> float:
    """Euclidean distance between two 3-tuples."""
    dx, dy, dz = p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]
    return sqrt(dx * dx + dy * dy + dz * dz)
