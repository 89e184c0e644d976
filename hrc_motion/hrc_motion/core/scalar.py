"""Pure-Python (float arithmetic, no numpy) kinematics and geometry for ONE configuration.

numpy's per-call overhead (~1 µs per operation) makes a single-configuration check cost
hundreds of µs; the same arithmetic on Python floats is ~10× faster. These functions mirror
``kinematics.forward_kinematics_batch`` exactly (the tests compare them) and serve
``CollisionModel.in_collision``; ``segment_distance`` here is hrc_domain.geometry's compiled
one-pair twin of ``capsules.segment_distance``.
"""

from __future__ import annotations

from math import cos, sin, sqrt

from hrc_domain.geometry import segment_distance_one as segment_distance  # noqa: F401

from hrc_motion.core.capsules import PANDA_CAPSULES
from hrc_motion.core.kinematics import _DH, FINGER_BASE_Z, HAND_YAW_OFFSET

# Per joint: (a, d, cos alpha, sin alpha) as plain floats (alpha is 0 or ±pi/2).
_JOINTS = tuple(
    (float(a), float(d), round(cos(alpha)), round(sin(alpha))) for a, d, alpha in _DH[:7]
)
_FLANGE_D = float(_DH[7, 1])
_HAND_C, _HAND_S = cos(HAND_YAW_OFFSET), sin(HAND_YAW_OFFSET)
_CAPSULES = tuple((c.frame, c.start, c.end, c.radius) for c in PANDA_CAPSULES)
# Per capsule: radius of a ball about its link frame's origin that contains it.
CAPSULE_BALL_RADII = tuple(
    max(sqrt(sum(x * x for x in c.start)), sqrt(sum(x * x for x in c.end))) + c.radius
    for c in PANDA_CAPSULES
)

Frame = tuple[tuple[float, float, float], ...]  # columns x, y, z, origin (each (3,))


def _flat_frames(q, finger: float) -> list:
    """Frames 0..12 as flat 12-tuples (x0, x1, x2, y0, y1, y2, z0, z1, z2, t0, t1, t2).

    Plain locals instead of indexing: this is the hot loop of a single collision check.
    """
    x0, x1, x2, y0, y1, y2, z0, z1, z2 = 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0
    t0 = t1 = t2 = 0.0
    frames: list = [(x0, x1, x2, y0, y1, y2, z0, z1, z2, t0, t1, t2)]
    for (a, d, _ca, sa), angle in zip(_JOINTS, q):
        # T · RotX(alpha) · Trans(a, 0, 0): alpha is a multiple of pi/2, so columns swap.
        if sa:
            y0, y1, y2, z0, z1, z2 = z0 * sa, z1 * sa, z2 * sa, -y0 * sa, -y1 * sa, -y2 * sa
        if a:
            t0, t1, t2 = t0 + a * x0, t1 + a * x1, t2 + a * x2
        c, s = cos(angle), sin(angle)
        x0, x1, x2, y0, y1, y2 = (
            x0 * c + y0 * s,
            x1 * c + y1 * s,
            x2 * c + y2 * s,
            y0 * c - x0 * s,
            y1 * c - x1 * s,
            y2 * c - x2 * s,
        )
        if d:
            t0, t1, t2 = t0 + d * z0, t1 + d * z1, t2 + d * z2
        frames.append((x0, x1, x2, y0, y1, y2, z0, z1, z2, t0, t1, t2))
    # Flange, then the hand turned about z; fingers slide along the hand's ±y.
    t0, t1, t2 = t0 + _FLANGE_D * z0, t1 + _FLANGE_D * z1, t2 + _FLANGE_D * z2
    c, s = _HAND_C, _HAND_S
    x0, x1, x2, y0, y1, y2 = (
        x0 * c + y0 * s,
        x1 * c + y1 * s,
        x2 * c + y2 * s,
        y0 * c - x0 * s,
        y1 * c - x1 * s,
        y2 * c - x2 * s,
    )
    rotation = (x0, x1, x2, y0, y1, y2, z0, z1, z2)
    b0, b1, b2 = t0 + FINGER_BASE_Z * z0, t1 + FINGER_BASE_Z * z1, t2 + FINGER_BASE_Z * z2
    frames += [
        None,
        (*rotation, t0, t1, t2),
        None,
        (*rotation, b0 + finger * y0, b1 + finger * y1, b2 + finger * y2),
        (*rotation, b0 - finger * y0, b1 - finger * y1, b2 - finger * y2),
    ]
    return frames


def link_frames(q, finger: float) -> list[Frame | None]:
    """Frames 0..12 as in kinematics.FRAME_NAMES, as column tuples (x, y, z, origin); None
    for the frames no capsule uses (8 and 10)."""
    return [
        None if f is None else (f[0:3], f[3:6], f[6:9], f[9:12]) for f in _flat_frames(q, finger)
    ]


def flat_frames(q, finger: float) -> list:
    """Frames 0..12 (kinematics.FRAME_NAMES) as flat 12-tuples (x, y, z columns, origin)."""
    # Python floats: arithmetic on numpy scalars is several times slower.
    return _flat_frames(q.tolist() if hasattr(q, "tolist") else q, finger)


def capsule_segment(frames: list, index: int) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """World (start, end) of robot capsule ``index`` given ``flat_frames`` output."""
    frame_index, (sx, sy, sz), (ex, ey, ez), _ = _CAPSULES[index]
    x0, x1, x2, y0, y1, y2, z0, z1, z2, t0, t1, t2 = frames[frame_index]
    return (
        (
            t0 + x0 * sx + y0 * sy + z0 * sz,
            t1 + x1 * sx + y1 * sy + z1 * sz,
            t2 + x2 * sx + y2 * sy + z2 * sz,
        ),
        (
            t0 + x0 * ex + y0 * ey + z0 * ez,
            t1 + x1 * ex + y1 * ey + z1 * ez,
            t2 + x2 * ex + y2 * ey + z2 * ez,
        ),
    )


def capsule_segments(q, finger: float) -> list[tuple[tuple[float, ...], tuple[float, ...], float]]:
    """Per robot capsule: (start (3,), end (3,), radius), world frame, metres."""
    frames = flat_frames(q, finger)
    return [(*capsule_segment(frames, index), radius)
            for index, (_, _, _, radius) in enumerate(_CAPSULES)]


def length(p0, p1) -> float:
    """Euclidean distance between two 3-tuples."""
    dx, dy, dz = p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]
    return sqrt(dx * dx + dy * dy + dz * dz)
