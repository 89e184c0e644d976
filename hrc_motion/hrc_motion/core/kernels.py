"""Compiled (numba) twins of the motion stack's hot numpy kernels: FK to capsule axes, the
robot-human clearance of N configurations in one call, the arm sweeps and the per-tick time
parametrisation of a joint path.

They reproduce the numpy code of kinematics.py, collision.py, arm_prediction.py, waypoints.py
and hrc_domain.geometry bit for bit on this project's machines (numpy's small matrix products
go to OpenBLAS, whose kernels accumulate ``c = a0 b0``, then ``c = fma(a_k, b_k, c)``; the
element-wise steps are done in numpy's order), which is what keeps a seeded run's every float
the same whichever path ran (tests/motion/test_kernels.py compares them on random inputs,
bitwise and to 1e-9 m).

numba is a pinned dependency; the compiled code is cached on disk (``cache=True``). The
kernels keep the GIL: releasing and taking it back costs more per call than most per-tick
kernels compute, and no caller runs them in parallel threads (docs/performance.md).
"""

from __future__ import annotations

import numba
import numpy as np
from hrc_domain.geometry import segment_distance_one
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

from hrc_motion.core.capsules import BASE_CAPSULE_INDEX, PANDA_CAPSULES
from hrc_motion.core.kinematics import (
    _FLANGE,
    _GRASP_IN_HAND,
    _HAND,
    _JOINT_COS,
    _JOINT_ONE,
    _JOINT_SIN,
    FINGER_BASE_Z,
    GRASP_FRAME,
)
from hrc_motion.core.obstacles import HumanObstacles

EPS = 1e-12
# Metres: `_clearances` skips a pair only when its lower bound beats the best by this much,
# far above the rounding of both figures (~1e-16 m at these scales), so the minimum is exact.
_PRUNE_SLACK = 1e-9
FRAMES = np.array([c.frame for c in PANDA_CAPSULES], dtype=np.int64)
LOCAL_HOMOGENEOUS = np.ascontiguousarray(np.concatenate(
    [np.swapaxes(np.stack([np.array([c.start, c.end], dtype=np.float64)
                           for c in PANDA_CAPSULES]), 1, 2),
     np.ones((len(PANDA_CAPSULES), 1, 2))], axis=1))  # (L, 4, 2)
RADII = np.array([c.radius for c in PANDA_CAPSULES])
BASE_INDEX = BASE_CAPSULE_INDEX


@intrinsic
def _fma(typingctx, a, b, c):
    """Fused multiply-add a * b + c (one rounding), LLVM's llvm.fma.f64."""
    signature = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, sig, args):
        double = ir.DoubleType()
        function = builder.module.declare_intrinsic(
            "llvm.fma", [double], ir.FunctionType(double, [double, double, double]))
        return builder.call(function, args)

    return signature, codegen


@numba.njit(cache=True)
def _matmul4(a, b, out):
    """out = a @ b for (4, 4) rigid transforms (bottom rows (0, 0, 0, 1)), accumulated as
    OpenBLAS does. The product's bottom row is (0, 0, 0, 1) to the bit (+0.0 zeros): set,
    not computed."""
    for i in range(3):
        for j in range(4):
            c = a[i, 0] * b[0, j]
            c = _fma(a[i, 1], b[1, j], c)
            c = _fma(a[i, 2], b[2, j], c)
            out[i, j] = _fma(a[i, 3], b[3, j], c)
    out[3, 0] = out[3, 1] = out[3, 2] = 0.0
    out[3, 3] = 1.0


@numba.njit(cache=True)
def _frames(q, finger, joint_cos, joint_sin, joint_one, flange, hand, grasp_in_hand,
            finger_z, out):
    """The 13 link frames of one configuration into out (13, 4, 4) (kinematics.py's FK)."""
    joint = np.empty((4, 4))
    for r in range(4):
        for c in range(4):
            out[0, r, c] = 1.0 if r == c else 0.0
    for k in range(7):
        cos_q, sin_q = np.cos(q[k]), np.sin(q[k])
        for r in range(3):
            for c in range(4):
                joint[r, c] = (cos_q * joint_cos[k, r, c] + sin_q * joint_sin[k, r, c]
                               + joint_one[k, r, c])
        joint[3, 0] = joint[3, 1] = joint[3, 2] = 0.0  # (what the sum gives, to the bit)
        joint[3, 3] = 1.0
        if k == 0:
            out[1] = joint
        else:
            _matmul4(out[k], joint, out[k + 1])
    _matmul4(out[7], flange, out[8])
    _matmul4(out[7], hand, out[9])
    _matmul4(out[9], grasp_in_hand, out[10])
    shift = np.eye(4)
    shift[1, 3] = finger
    shift[2, 3] = finger_z
    _matmul4(out[9], shift, out[11])
    shift[1, 3] = -finger
    _matmul4(out[9], shift, out[12])


def frames(q: np.ndarray, finger: float) -> np.ndarray:
    """(13, 4, 4) link frames of one (7,) configuration (`_frames`: the same bits as
    kinematics.forward_kinematics_batch)."""
    out = np.empty((13, 4, 4))
    _frames(_writable(q).reshape(7), float(finger), _JOINT_COS, _JOINT_SIN, _JOINT_ONE,
            _FLANGE, _HAND, _GRASP_IN_HAND, FINGER_BASE_Z, out)
    return out


@numba.njit(cache=True)
def _jacobian(frames, point):
    """(6, 7) geometric Jacobian of ``point`` fixed to the flange (kinematics.py's
    ``_jacobian_numpy``: the same products and differences)."""
    jac = np.empty((6, 7))
    for j in range(7):
        a0, a1, a2 = frames[j + 1, 0, 2], frames[j + 1, 1, 2], frames[j + 1, 2, 2]
        b0 = point[0] - frames[j + 1, 0, 3]
        b1 = point[1] - frames[j + 1, 1, 3]
        b2 = point[2] - frames[j + 1, 2, 3]
        jac[0, j] = a1 * b2 - a2 * b1
        jac[1, j] = a2 * b0 - a0 * b2
        jac[2, j] = a0 * b1 - a1 * b0
        jac[3, j], jac[4, j], jac[5, j] = a0, a1, a2
    return jac


def jacobian(frames: np.ndarray, point: np.ndarray) -> np.ndarray:
    """`_jacobian` of (13, 4, 4) link frames and a (3,) point."""
    return _jacobian(_writable(frames), _writable(point))


def _writable(array) -> np.ndarray:
    """``array`` as a C-contiguous, writable float64 array (a copy only when needed): numba
    compiles a kernel once per argument type, and a read-only array (Q_HOME) is another."""
    array = np.ascontiguousarray(array, dtype=np.float64)
    return array if array.flags.writeable else array.copy()


@numba.njit(cache=True)
def _segments(qs, finger, frame_of, local, joint_cos, joint_sin, joint_one, flange, hand,
              grasp_in_hand, finger_z, grasp_frame):
    """(N, L, 2, 3) capsule axis end points and (N, 3) grasp points (collision.py's
    ``_segments_and_grasp``)."""
    n, links = qs.shape[0], frame_of.shape[0]
    segments = np.empty((n, links, 2, 3))
    grasp = np.empty((n, 3))
    frames = np.empty((13, 4, 4))
    for m in range(n):
        _frames(qs[m], finger, joint_cos, joint_sin, joint_one, flange, hand, grasp_in_hand,
                finger_z, frames)
        for link in range(links):
            f = frames[frame_of[link]]
            for end in range(2):
                for r in range(3):
                    c = f[r, 0] * local[link, 0, end]
                    c = _fma(f[r, 1], local[link, 1, end], c)
                    c = _fma(f[r, 2], local[link, 2, end], c)
                    segments[m, link, end, r] = _fma(f[r, 3], local[link, 3, end], c)
        for r in range(3):
            grasp[m, r] = frames[grasp_frame, r, 3]
    return segments, grasp


@numba.njit(cache=True)
def _axis_distance(p00, p01, p02, p10, p11, p12, q00, q01, q02, q10, q11, q12):
    """hrc_domain.geometry.segment_distance (the branch-free numpy form) for one pair, in
    numpy's operation order."""
    d10, d11, d12 = p10 - p00, p11 - p01, p12 - p02
    d20, d21, d22 = q10 - q00, q11 - q01, q12 - q02
    r0, r1, r2 = p00 - q00, p01 - q01, p02 - q02
    a = d10 * d10 + d11 * d11 + d12 * d12
    e = d20 * d20 + d21 * d21 + d22 * d22
    b = d10 * d20 + d11 * d21 + d12 * d22
    c = d10 * r0 + d11 * r1 + d12 * r2
    f = d20 * r0 + d21 * r1 + d22 * r2
    a_safe = max(a, EPS)
    e_safe = max(e, EPS)
    denom = a * e - b * b
    s = min(max((b * f - c * e) / max(denom, EPS), 0.0), 1.0)
    if not denom > EPS:
        s = 0.0
    t = min(max((b * s + f) / e_safe, 0.0), 1.0)
    s = min(max((b * t - c) / a_safe, 0.0), 1.0)
    x = r0 + d10 * s - d20 * t
    y = r1 + d11 * s - d21 * t
    z = r2 + d12 * s - d22 * t
    return np.sqrt(x * x + y * y + z * z)


@numba.njit(cache=True)
def _bounding_sphere(s, e, radius):
    """(centre x, y, z, reach): a ball about the segment's midpoint holding the capsule."""
    x, y, z = e[0] - s[0], e[1] - s[1], e[2] - s[2]
    return (0.5 * (s[0] + e[0]), 0.5 * (s[1] + e[1]), 0.5 * (s[2] + e[2]),
            0.5 * np.sqrt(x * x + y * y + z * z) + radius)


@numba.njit(cache=True)
def _clearances(segments, grasp, radii, human_start, human_end, human_radius, held_radius):
    """(N,) min over robot capsules (and the held sphere when held_radius > 0) of the surface
    distance to the human primitives (collision.py's ``min_distances``).

    The same minimum as every pair's distance, with fewer pairs: a pair's surface distance is
    at least its bounding balls' gap, so a pair whose gap exceeds the best distance so far
    (by ``_PRUNE_SLACK``, far above the rounding of either figure) cannot be the minimum and
    is skipped; the pair of the smallest gap is measured first, so the best is small early."""
    n, links = segments.shape[0], segments.shape[1]
    humans = human_start.shape[0]
    human_ball = np.empty((humans, 4))
    for h in range(humans):
        human_ball[h] = _bounding_sphere(human_start[h], human_end[h], human_radius[h])
    link_ball = np.empty((links, 4))
    out = np.empty(n)
    for m in range(n):
        # The pair of the smallest bounding-ball gap first.
        first_link, first_human, first_gap = -1, -1, np.inf
        for link in range(links):
            link_ball[link] = _bounding_sphere(segments[m, link, 0], segments[m, link, 1],
                                               radii[link])
            for h in range(humans):
                g0 = link_ball[link, 0] - human_ball[h, 0]
                g1 = link_ball[link, 1] - human_ball[h, 1]
                g2 = link_ball[link, 2] - human_ball[h, 2]
                gap = (np.sqrt(g0 * g0 + g1 * g1 + g2 * g2) - link_ball[link, 3]
                       - human_ball[h, 3])
                if gap < first_gap:
                    first_link, first_human, first_gap = link, h, gap
        best = np.inf
        if first_link >= 0:
            s, e = segments[m, first_link, 0], segments[m, first_link, 1]
            hs, he = human_start[first_human], human_end[first_human]
            best = (_axis_distance(s[0], s[1], s[2], e[0], e[1], e[2],
                                   hs[0], hs[1], hs[2], he[0], he[1], he[2])
                    - radii[first_link] - human_radius[first_human])
        for link in range(links):
            s, e = segments[m, link, 0], segments[m, link, 1]
            for h in range(humans):
                limit = best + _PRUNE_SLACK + link_ball[link, 3] + human_ball[h, 3]
                if limit < 0.0:
                    continue  # the gap is >= 0 > limit: farther than the best
                g0 = link_ball[link, 0] - human_ball[h, 0]
                g1 = link_ball[link, 1] - human_ball[h, 1]
                g2 = link_ball[link, 2] - human_ball[h, 2]
                if g0 * g0 + g1 * g1 + g2 * g2 > limit * limit:
                    continue  # the gap exceeds the best: this pair is not the minimum
                hs, he = human_start[h], human_end[h]
                axis = _axis_distance(s[0], s[1], s[2], e[0], e[1], e[2],
                                      hs[0], hs[1], hs[2], he[0], he[1], he[2])
                value = axis - radii[link] - human_radius[h]
                if value < best:
                    best = value
        if held_radius > 0.0:
            g = grasp[m]
            held = np.inf
            for h in range(humans):
                hs, he = human_start[h], human_end[h]
                axis = _axis_distance(g[0], g[1], g[2], g[0], g[1], g[2],
                                      hs[0], hs[1], hs[2], he[0], he[1], he[2])
                value = axis - human_radius[h]
                if value < held:
                    held = value
            held = held - held_radius
            if held < best:
                best = held
        out[m] = best
    return out


def segments_and_grasp(qs: np.ndarray, finger: float) -> tuple[np.ndarray, np.ndarray]:
    """(N, L, 2, 3) capsule axes and (N, 3) grasp points of (N, 7) configurations."""
    qs = np.ascontiguousarray(qs, dtype=np.float64).reshape(-1, 7)
    return _segments(qs, float(finger), FRAMES,
                     LOCAL_HOMOGENEOUS, _JOINT_COS, _JOINT_SIN, _JOINT_ONE, _FLANGE, _HAND,
                     _GRASP_IN_HAND, FINGER_BASE_Z, GRASP_FRAME)


def clearances(segments: np.ndarray, grasp: np.ndarray, human_start: np.ndarray,
               human_end: np.ndarray, human_radius: np.ndarray,
               held_radius: float | None) -> np.ndarray:
    """(N,) robot-human clearance (metres, inflation not subtracted) of the (N, L, 2, 3) axes
    and (N, 3) grasp points; ``held_radius`` None: nothing held."""
    return _clearances(segments, grasp, RADII, human_start, human_end, human_radius,
                       0.0 if held_radius is None else float(held_radius))


@numba.njit(cache=True)
def _human_hits(segments, radii, human_start, human_end, human_radius, human_centre,
                human_reach, inflation):
    """(N,) bool: some robot capsule is closer than ``inflation`` to a human primitive
    (collision.py's ``_human_hits``: the same bounding-sphere filter, then the axis test)."""
    n, links = segments.shape[0], segments.shape[1]
    humans = human_start.shape[0]
    hits = np.zeros(n, dtype=np.bool_)
    for m in range(n):
        for link in range(links):
            s, e = segments[m, link, 0], segments[m, link, 1]
            c0, c1, c2 = 0.5 * (s[0] + e[0]), 0.5 * (s[1] + e[1]), 0.5 * (s[2] + e[2])
            x, y, z = e[0] - s[0], e[1] - s[1], e[2] - s[2]
            reach = 0.5 * np.sqrt(x * x + y * y + z * z) + (radii[link] + inflation)
            for h in range(humans):
                g0 = c0 - human_centre[h, 0]
                g1 = c1 - human_centre[h, 1]
                g2 = c2 - human_centre[h, 2]
                bound = reach + human_reach[h]
                if not g0 * g0 + g1 * g1 + g2 * g2 < bound * bound:
                    continue
                hs, he = human_start[h], human_end[h]
                axis = _axis_distance(s[0], s[1], s[2], e[0], e[1], e[2],
                                      hs[0], hs[1], hs[2], he[0], he[1], he[2])
                if axis < radii[link] + human_radius[h] + inflation:
                    hits[m] = True
                    break
            if hits[m]:
                break
    return hits


def human_hits(segments: np.ndarray, human_start: np.ndarray, human_end: np.ndarray,
               human_radius: np.ndarray, human_centre: np.ndarray, human_reach: np.ndarray,
               inflation: float) -> np.ndarray:
    """(N,) bool: a robot capsule of the (N, L, 2, 3) axes within ``inflation`` of a human
    primitive (start, end, radius, bounding centre and reach arrays over H primitives)."""
    return _human_hits(segments, RADII, human_start, human_end, human_radius, human_centre,
                       human_reach, float(inflation))


@numba.njit(cache=True)
def _self_hits(segments, radii, first, second):
    """(N,) bool: a (first[p], second[p]) capsule pair of the (N, L, 2, 3) axes overlaps
    (collision.py's ``_self_hits``: the same bounding-sphere filter, then the axis test)."""
    n, links = segments.shape[0], segments.shape[1]
    hits = np.zeros(n, dtype=np.bool_)
    centre = np.empty((links, 3))
    reach = np.empty(links)
    for m in range(n):
        for link in range(links):
            s, e = segments[m, link, 0], segments[m, link, 1]
            for r in range(3):
                centre[link, r] = 0.5 * (s[r] + e[r])
            x, y, z = e[0] - s[0], e[1] - s[1], e[2] - s[2]
            reach[link] = 0.5 * np.sqrt(x * x + y * y + z * z) + radii[link]
        for p in range(first.shape[0]):
            i, j = first[p], second[p]
            g0 = centre[i, 0] - centre[j, 0]
            g1 = centre[i, 1] - centre[j, 1]
            g2 = centre[i, 2] - centre[j, 2]
            bound = reach[i] + reach[j]
            if not g0 * g0 + g1 * g1 + g2 * g2 < bound * bound:
                continue
            a0, a1 = segments[m, i, 0], segments[m, i, 1]
            b0, b1 = segments[m, j, 0], segments[m, j, 1]
            axis = _axis_distance(a0[0], a0[1], a0[2], a1[0], a1[1], a1[2],
                                  b0[0], b0[1], b0[2], b1[0], b1[1], b1[2])
            if axis < radii[i] + radii[j]:
                hits[m] = True
                break
    return hits


def self_hits(segments: np.ndarray, pairs: np.ndarray) -> np.ndarray:
    """(N,) bool: some capsule pair of the (P, 2) index ``pairs`` overlaps in the
    (N, L, 2, 3) axes."""
    return _self_hits(np.ascontiguousarray(segments, dtype=np.float64), RADII,
                      np.ascontiguousarray(pairs[:, 0], dtype=np.int64),
                      np.ascontiguousarray(pairs[:, 1], dtype=np.int64))


@numba.njit(cache=True)
def _static_hits(segments, radii, base_index, static_margin, bin_low, bin_high):
    """(N,) bool: a capsule other than the base reaches below ``static_margin`` (the table);
    and (N, L) bool: its bounding box overlaps the bin box (collision.py's
    ``_segments_in_collision``; the exact bin distance of those is the caller's)."""
    n, links = segments.shape[0], segments.shape[1]
    table = np.zeros(n, dtype=np.bool_)
    overlap = np.zeros((n, links), dtype=np.bool_)
    for m in range(n):
        for link in range(links):
            if link == base_index:
                continue
            s, e, r = segments[m, link, 0], segments[m, link, 1], radii[link]
            if min(s[2], e[2]) - r < static_margin:
                table[m] = True
            inside = True
            for k in range(3):
                if not (min(s[k], e[k]) - r < bin_high[k] and max(s[k], e[k]) + r > bin_low[k]):
                    inside = False
            overlap[m, link] = inside
    return table, overlap


@numba.njit(cache=True)
def _held_hits(grasp, held_radius, bin_low, bin_high, human_start, human_end, human_radius,
               inflation):
    """(N,) bool: the held sphere at the (N, 3) grasp points touches the bin box or comes
    within ``inflation`` of a human primitive (collision.py's ``_held_hits``)."""
    n, humans = grasp.shape[0], human_start.shape[0]
    hits = np.zeros(n, dtype=np.bool_)
    for m in range(n):
        g = grasp[m]
        squared = 0.0
        for k in range(3):
            outside = max(max(bin_low[k] - g[k], g[k] - bin_high[k]), 0.0)
            squared = squared + outside * outside
        if squared < held_radius * held_radius:
            hits[m] = True
            continue
        for h in range(humans):
            hs, he = human_start[h], human_end[h]
            axis = _axis_distance(g[0], g[1], g[2], g[0], g[1], g[2],
                                  hs[0], hs[1], hs[2], he[0], he[1], he[2])
            if axis < held_radius + human_radius[h] + inflation:
                hits[m] = True
                break
    return hits


@numba.njit(cache=True)
def _human_balls(human_start, human_end, human_radius):
    """(H, 3) centres and (H,) radii of the primitives' bounding spheres (obstacles.py's
    ``HumanObstacles.centre`` and ``reach``, in numpy's operation order)."""
    humans = human_start.shape[0]
    centre, reach = np.empty((humans, 3)), np.empty(humans)
    for h in range(humans):
        s, e = human_start[h], human_end[h]
        for c in range(3):
            centre[h, c] = 0.5 * (s[c] + e[c])
        x, y, z = e[0] - s[0], e[1] - s[1], e[2] - s[2]
        reach[h] = 0.5 * np.sqrt(x * x + y * y + z * z) + human_radius[h]
    return centre, reach


def human_balls(human_start: np.ndarray, human_end: np.ndarray, human_radius: np.ndarray):
    """`_human_balls` of H primitives ((H, 3), (H, 3), (H,))."""
    return _human_balls(human_start, human_end, human_radius)


@numba.njit(cache=True)
def _path_hits(qs, finger, frame_of, local, joint_cos, joint_sin, joint_one, flange, hand,
               grasp_in_hand, finger_z, grasp_frame, radii, base_index, static_margin,
               bin_low, bin_high, human_start, human_end, human_radius, inflation,
               held_radius, self_first, self_second):
    """One call of the whole fast check of (N, 7) configurations but the bin's exact
    distance: FK, table, human arms (within ``inflation``), the held sphere
    (``held_radius`` > 0) and, with pairs given, self-collision. Returns (hits (N,),
    bin-box overlaps (N, L) of the configurations not hit, segments (N, L, 2, 3))."""
    segments, grasp = _segments(qs, finger, frame_of, local, joint_cos, joint_sin, joint_one,
                                flange, hand, grasp_in_hand, finger_z, grasp_frame)
    hits, overlap = _segment_hits(segments, grasp, radii, base_index, static_margin, bin_low,
                                  bin_high, human_start, human_end, human_radius, inflation,
                                  held_radius, self_first, self_second)
    return hits, overlap, segments


@numba.njit(cache=True)
def _segment_hits(segments, grasp, radii, base_index, static_margin, bin_low, bin_high,
                  human_start, human_end, human_radius, inflation, held_radius, self_first,
                  self_second):
    """`_path_hits` of configurations given by their FK (segments (N, L, 2, 3), grasp points
    (N, 3)): (hits (N,), bin-box overlaps (N, L))."""
    hits, overlap = _static_hits(segments, radii, base_index, static_margin, bin_low,
                                 bin_high)
    n = hits.shape[0]
    if human_start.shape[0]:
        human_centre, human_reach = _human_balls(human_start, human_end, human_radius)
        human = _human_hits(segments, radii, human_start, human_end, human_radius,
                            human_centre, human_reach, inflation)
        for m in range(n):
            hits[m] = hits[m] or human[m]
    if self_first.shape[0]:
        own = _self_hits(segments, radii, self_first, self_second)
        for m in range(n):
            hits[m] = hits[m] or own[m]
    if held_radius > 0.0:
        held = _held_hits(grasp, held_radius, bin_low, bin_high, human_start, human_end,
                          human_radius, inflation)
        for m in range(n):
            hits[m] = hits[m] or held[m]
    for m in range(n):
        if hits[m]:
            overlap[m, :] = False
    return hits, overlap


def path_hits(qs: np.ndarray, finger: float, static_margin: float, bin_low: np.ndarray,
              bin_high: np.ndarray, human_start: np.ndarray, human_end: np.ndarray,
              human_radius: np.ndarray, inflation: float, held_radius: float | None,
              pairs: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """`_path_hits` of (N, 7) configurations (``held_radius`` None: nothing held; ``pairs``
    None: no self-collision check)."""
    qs = np.ascontiguousarray(qs, dtype=np.float64).reshape(-1, 7)
    first = second = _NO_PAIRS
    if pairs is not None:
        first, second = _pair_columns(pairs)
    return _path_hits(qs, float(finger), FRAMES, LOCAL_HOMOGENEOUS, _JOINT_COS, _JOINT_SIN,
                      _JOINT_ONE, _FLANGE, _HAND, _GRASP_IN_HAND, FINGER_BASE_Z, GRASP_FRAME,
                      RADII, BASE_INDEX, float(static_margin), bin_low, bin_high, human_start,
                      human_end, human_radius, float(inflation),
                      0.0 if held_radius is None else float(held_radius), first, second)


@numba.njit(cache=True)
def _clearances_or_self_hit(qs, finger, frame_of, local, joint_cos, joint_sin, joint_one,
                            flange, hand, grasp_in_hand, finger_z, grasp_frame, radii,
                            human_start, human_end, human_radius, held_radius, self_first,
                            self_second):
    """(N,) robot-human clearance of (N, 7) configurations (inf without a human), -inf
    where the arm collides with itself (stack.py's ``CheckerAdapter.clearances``), one call."""
    segments, grasp = _segments(qs, finger, frame_of, local, joint_cos, joint_sin, joint_one,
                                flange, hand, grasp_in_hand, finger_z, grasp_frame)
    return _segment_clearances(segments, grasp, radii, human_start, human_end, human_radius,
                               held_radius, self_first, self_second)


@numba.njit(cache=True)
def _segment_clearances(segments, grasp, radii, human_start, human_end, human_radius,
                        held_radius, self_first, self_second):
    """`_clearances_or_self_hit` of configurations given by their FK (segments (N, L, 2, 3),
    grasp points (N, 3))."""
    if human_start.shape[0]:
        out = _clearances(segments, grasp, radii, human_start, human_end, human_radius,
                          held_radius)
    else:
        out = np.full(segments.shape[0], np.inf)
    hits = _self_hits(segments, radii, self_first, self_second)
    for m in range(out.shape[0]):
        if hits[m]:
            out[m] = -np.inf
    return out


@numba.njit(cache=True)
def _path_hits_and_clearances(qs, finger, frame_of, local, joint_cos, joint_sin, joint_one,
                              flange, hand, grasp_in_hand, finger_z, grasp_frame, radii,
                              base_index, static_margin, bin_low, bin_high, human_start,
                              human_end, human_radius, inflation, held_radius, self_first,
                              self_second, first_row, rows, other_start, other_end,
                              other_radius, clearance_first, clearance_second):
    """`_path_hits` of (N, 7) configurations and, from the same FK, the
    `_clearances_or_self_hit` of rows ``first_row`` .. ``first_row + rows - 1`` against the
    primitives ``other_*`` (the self-collision pairs ``clearance_*``): (hits, overlaps,
    segments, clearances (rows,))."""
    segments, grasp = _segments(qs, finger, frame_of, local, joint_cos, joint_sin, joint_one,
                                flange, hand, grasp_in_hand, finger_z, grasp_frame)
    hits, overlap = _segment_hits(segments, grasp, radii, base_index, static_margin, bin_low,
                                  bin_high, human_start, human_end, human_radius, inflation,
                                  held_radius, self_first, self_second)
    end = first_row + rows
    clearance = _segment_clearances(segments[first_row:end], grasp[first_row:end], radii,
                                    other_start, other_end, other_radius, held_radius,
                                    clearance_first, clearance_second)
    return hits, overlap, segments, clearance


def path_hits_and_clearances(qs: np.ndarray, finger: float, static_margin: float,
                             bin_low: np.ndarray, bin_high: np.ndarray,
                             human_start: np.ndarray, human_end: np.ndarray,
                             human_radius: np.ndarray, inflation: float,
                             held_radius: float | None, rows: slice, other_start: np.ndarray,
                             other_end: np.ndarray, other_radius: np.ndarray,
                             pairs: np.ndarray):
    """`path_hits` of (N, 7) configurations (no self-collision check) and the
    `clearances_or_self_hit` of ``qs[rows]`` (a slice of step 1) against the ``other_*``
    primitives (self-collision ``pairs``), from one FK: (hits, overlaps, segments,
    clearances); each the same bits as its own call."""
    qs = np.ascontiguousarray(qs, dtype=np.float64).reshape(-1, 7)
    first_row, stop, _ = rows.indices(len(qs))
    first, second = _pair_columns(pairs)
    return _path_hits_and_clearances(
        qs, float(finger), FRAMES, LOCAL_HOMOGENEOUS, _JOINT_COS, _JOINT_SIN, _JOINT_ONE,
        _FLANGE, _HAND, _GRASP_IN_HAND, FINGER_BASE_Z, GRASP_FRAME, RADII, BASE_INDEX,
        float(static_margin), bin_low, bin_high, human_start, human_end, human_radius,
        float(inflation), 0.0 if held_radius is None else float(held_radius), _NO_PAIRS,
        _NO_PAIRS, first_row, max(0, stop - first_row), other_start, other_end, other_radius,
        first, second)


def clearances_or_self_hit(qs: np.ndarray, finger: float, human_start: np.ndarray,
                           human_end: np.ndarray, human_radius: np.ndarray,
                           held_radius: float | None, pairs: np.ndarray) -> np.ndarray:
    """`_clearances_or_self_hit` of (N, 7) configurations (``held_radius`` None: nothing
    held; ``pairs``: the (P, 2) self-collision capsule pairs)."""
    qs = np.ascontiguousarray(qs, dtype=np.float64).reshape(-1, 7)
    first, second = _pair_columns(pairs)
    return _clearances_or_self_hit(
        qs, float(finger), FRAMES, LOCAL_HOMOGENEOUS, _JOINT_COS, _JOINT_SIN, _JOINT_ONE,
        _FLANGE, _HAND, _GRASP_IN_HAND, FINGER_BASE_Z, GRASP_FRAME, RADII, human_start,
        human_end, human_radius, 0.0 if held_radius is None else float(held_radius), first,
        second)


_NO_PAIRS = np.zeros(0, dtype=np.int64)
_PAIR_COLUMNS: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}


def _pair_columns(pairs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The (P, 2) pairs as two contiguous int64 columns (converted once per pairs array)."""
    cached = _PAIR_COLUMNS.get(id(pairs))
    if cached is None or cached[2] is not pairs:
        cached = (np.ascontiguousarray(pairs[:, 0], dtype=np.int64),
                  np.ascontiguousarray(pairs[:, 1], dtype=np.int64), pairs)
        _PAIR_COLUMNS[id(pairs)] = cached
    return cached[0], cached[1]


def warm_up() -> None:
    """Load every compiled kernel (from the on-disk cache, or compiling it) by calling it once
    on a tiny input: a process pays numba's first-call cost (a fraction of a second of CPU)
    here, when the motion stack is built, instead of in its first control tick."""
    qs = np.zeros((1, 7))
    # The obstacle arguments as the per-tick path passes them: HumanObstacles' read-only
    # arrays (read-only is part of a compiled signature).
    arm = HumanObstacles(np.zeros((1, 3)), np.full((1, 3), 0.1), np.full(1, 0.05))
    point, one = arm.start, np.ones(1)
    segments, grasp = segments_and_grasp(qs, 0.04)
    jacobian(frames(qs[0], 0.04), np.zeros(3))
    clearances(segments, grasp, point, arm.end, arm.radius, 0.05)
    human_hits(segments, point, arm.end, arm.radius, point, one, 0.02)
    pairs = np.array([[1, 8]])
    self_hits(segments, pairs)
    path_hits(qs, 0.04, 0.0, -one.repeat(3), one.repeat(3), point, arm.end, arm.radius,
              0.02, 0.05, pairs)
    human_balls(point, arm.end, arm.radius)
    clearances_or_self_hit(qs, 0.04, point, arm.end, arm.radius, 0.05, pairs)
    path_hits_and_clearances(qs, 0.04, 0.0, -one.repeat(3), one.repeat(3), point, arm.end,
                             arm.radius, 0.02, 0.05, slice(0, 1), point, arm.end, arm.radius,
                             pairs)
    change = np.full((2, 3), 0.01)
    two_sweeps(point, arm.end, arm.radius, point, arm.end, 1.0, 0.005, 2, 1.0, 0.005, 1, 1e-6)
    moved(point, point, change, 1.0, 0.005)
    segment_distance_one((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (1.0, 1.0, 0.0))
    per_tick_waypoints(np.vstack([qs, qs + 0.1]), np.full(7, 0.05))
    motion_rows(qs[0], qs[0], qs + 0.1, np.full(7, 0.05))
    motion_rows(None, qs[0], qs + 0.1, np.full(7, 0.05))


@numba.njit(cache=True)
def _per_tick_waypoints(path, max_step):
    """waypoints.py's ``_per_tick_waypoints_numpy`` of a (N >= 2, D) path: the same
    cumulative tick time (a running sum), linspace samples (``k * step``, the last one the
    end) and np.interp rule (the segment's slope times the offset from its start, plus its
    start value; a sample on a knot takes the knot's value). Returns (waypoints (K, D), K),
    K = -1 when the path's tick time is not finite (the caller raises numpy's error)."""
    n, dof = path.shape
    elapsed = np.empty(n)
    elapsed[0] = 0.0
    for i in range(n - 1):
        ticks = abs(path[i + 1, 0] - path[i, 0]) / max_step[0]
        for j in range(1, dof):
            t = abs(path[i + 1, j] - path[i, j]) / max_step[j]
            if t > ticks or t != t:
                ticks = t
        elapsed[i + 1] = ticks if i == 0 else elapsed[i] + ticks
    end = elapsed[n - 1]
    if not np.isfinite(end):
        return np.empty((0, dof)), -1
    total = int(np.ceil(end - 1e-9))
    waypoints = np.empty((total, dof))
    if total == 0:
        return waypoints, 0
    step = end / total
    j = 0
    for k in range(total):
        x = end if k == total - 1 else (k + 1) * step
        while j + 1 < n and elapsed[j + 1] <= x:
            j += 1
        for c in range(dof):
            if j == n - 1 or elapsed[j] == x:
                value = path[j, c]
            else:
                slope = (path[j + 1, c] - path[j, c]) / (elapsed[j + 1] - elapsed[j])
                value = slope * (x - elapsed[j]) + path[j, c]
                if value != value:
                    value = slope * (x - elapsed[j + 1]) + path[j + 1, c]
                    if value != value and path[j, c] == path[j + 1, c]:
                        value = path[j, c]
            waypoints[k, c] = value
    for c in range(dof):
        waypoints[total - 1, c] = path[n - 1, c]
    return waypoints, total


def per_tick_waypoints(path: np.ndarray, max_step: np.ndarray):
    """`_per_tick_waypoints` of a (N >= 2, D) path and (D,) steps: (waypoints, K)."""
    return _per_tick_waypoints(_writable(path), _writable(max_step))


@numba.njit(cache=True)
def _motion_rows(q_goal, q_now, window, resolution, lead):
    """The rows the executor checks in one call: (``lead`` = 2) the goal and the current
    configuration, then the (K, D) window, then the motion q_now -> window sampled every
    ``resolution`` (`_per_tick_waypoints` of [q_now, window]). Returns (rows, M samples),
    M = -1 when the motion's tick time is not finite."""
    k, dof = window.shape
    path = np.empty((k + 1, dof))
    path[0] = q_now
    path[1:] = window
    between, m = _per_tick_waypoints(path, resolution)
    if m < 0:
        return np.empty((0, dof)), m
    rows = np.empty((lead + k + m, dof))
    if lead:
        rows[0] = q_goal
        rows[1] = q_now
    rows[lead:lead + k] = window
    rows[lead + k:] = between
    return rows, m


def motion_rows(q_goal: np.ndarray | None, q_now: np.ndarray, window: np.ndarray,
                resolution: np.ndarray):
    """`_motion_rows` of (D,) configurations and a (K >= 1, D) window, with the goal and
    q_now first unless ``q_goal`` is None: (rows, M)."""
    q_now = _writable(q_now)
    lead = 0 if q_goal is None else 2
    return _motion_rows(q_now if q_goal is None else _writable(q_goal), q_now,
                        _writable(window), _writable(resolution), lead)


@numba.njit(cache=True)
def _capped_moves(change, scale, cap):
    """(R, 3) ``change * scale``, each row shortened to length ``cap`` when longer
    (arm_prediction.py's ``_displacements``, in its operation order)."""
    moves = np.empty_like(change)
    for r in range(change.shape[0]):
        s0, s1, s2 = change[r, 0] * scale, change[r, 1] * scale, change[r, 2] * scale
        length = np.sqrt((s0 * s0 + s1 * s1) + s2 * s2)
        if length > cap:
            factor = cap / length
            s0, s1, s2 = s0 * factor, s1 * factor, s2 * factor
        moves[r, 0], moves[r, 1], moves[r, 2] = s0, s1, s2
    return moves


@numba.njit(cache=True)
def _norm3(v):
    return np.sqrt((v[0] * v[0] + v[1] * v[1]) + v[2] * v[2])


@numba.njit(cache=True)
def _swept(start, end, radius, change, scale, cap, copies, still):
    """The primitives (start, end, radius) plus each one that moves more than ``still`` moved
    on by k / copies of its capped displacement, k = 1 .. copies (arm_prediction.py's
    ``swept_obstacles``, same rows, same values)."""
    h = start.shape[0]
    moves = _capped_moves(change, scale, cap)
    moving = np.zeros(h, dtype=np.bool_)
    count = 0
    for i in range(h):
        if max(_norm3(moves[2 * i]), _norm3(moves[2 * i + 1])) > still:
            moving[i] = True
            count += 1
    rows = h + count * copies
    out_start, out_end, out_radius = np.empty((rows, 3)), np.empty((rows, 3)), np.empty(rows)
    out_start[:h], out_end[:h], out_radius[:h] = start, end, radius
    row = h
    for i in range(h):
        if not moving[i]:
            continue
        for k in range(1, copies + 1):
            fraction = k / copies
            for c in range(3):
                out_start[row, c] = start[i, c] + fraction * moves[2 * i, c]
                out_end[row, c] = end[i, c] + fraction * moves[2 * i + 1, c]
            out_radius[row] = radius[i]
            row += 1
    return out_start, out_end, out_radius


@numba.njit(cache=True)
def _two_sweeps(start, end, radius, old_start, old_end, scale_a, cap_a, copies_a, scale_b,
                cap_b, copies_b, still):
    """`_swept` of the primitives (start, end, radius) twice, over two horizons (``scale_*``,
    ``cap_*``, ``copies_*``; ``copies_b`` 0: the second is the primitives alone), with the
    end points' change from ``old_start``/``old_end`` (arm_prediction.py's ``_change``)
    computed here: (start, end, radius) of each."""
    h = start.shape[0]
    change = np.empty((2 * h, 3))
    for i in range(h):
        for c in range(3):
            change[2 * i, c] = start[i, c] - old_start[i, c]
            change[2 * i + 1, c] = end[i, c] - old_end[i, c]
    a_start, a_end, a_radius = _swept(start, end, radius, change, scale_a, cap_a, copies_a,
                                      still)
    if copies_b == 0:
        return a_start, a_end, a_radius, start, end, radius
    b_start, b_end, b_radius = _swept(start, end, radius, change, scale_b, cap_b, copies_b,
                                      still)
    return a_start, a_end, a_radius, b_start, b_end, b_radius


def two_sweeps(start: np.ndarray, end: np.ndarray, radius: np.ndarray, old_start: np.ndarray,
               old_end: np.ndarray, scale_a: float, cap_a: float, copies_a: int,
               scale_b: float, cap_b: float, copies_b: int, still: float):
    """`_two_sweeps` of H primitives ((H, 3), (H, 3), (H,)) observed before at
    (``old_start``, ``old_end``): one compiled call for both views of an observation."""
    return _two_sweeps(start, end, radius, old_start, old_end, float(scale_a), float(cap_a),
                       int(copies_a), float(scale_b), float(cap_b), int(copies_b),
                       float(still))


@numba.njit(cache=True)
def _moved(start, end, change, scale, cap):
    """Every primitive moved on by its capped displacement (arm_prediction.py's
    ``obstacles_after``)."""
    moves = _capped_moves(change, scale, cap)
    out_start, out_end = np.empty_like(start), np.empty_like(end)
    for i in range(start.shape[0]):
        for c in range(3):
            out_start[i, c] = start[i, c] + moves[2 * i, c]
            out_end[i, c] = end[i, c] + moves[2 * i + 1, c]
    return out_start, out_end


def moved(start: np.ndarray, end: np.ndarray, change: np.ndarray, scale: float, cap: float):
    """`_moved` of H primitives and their end points' (2H, 3) change."""
    return _moved(start, end, change, float(scale), float(cap))
