"""The segment-segment distance: the one implementation every package uses, and its compiled twin.

Capsules (the robot's links, the human's forearms, a hand sphere as a zero-length segment) are
checked through the distance between their axes; hrc_motion (collision model), hrc_perception
(occlusion by an arm) and hrc_task_rl (goal checks) all call the functions here.

- :func:`segment_distance`: numpy, broadcast over leading dimensions ((..., 3) -> (...)).
- :func:`segment_distance_one`: one pair (any 3-sequences: tuples, arrays) -> float; numba-
  compiled, the hot single-configuration path.
- :func:`segment_distances`: the compiled twin of :func:`segment_distance` for (N, 3) arrays.

Both compute Ericson's closest points (Real-Time Collision Detection 5.1.9): s from the
infinite lines (0 when they are parallel), t = clamp(best t for s), and s recomputed for a
clamped t; guarded denominators make points (a = 0 or e = 0) come out right. The numpy form is
branch-free (it recomputes s always, which reproduces s when t was not clamped), so the two
agree to rounding (tests: 1e-9 m on random inputs).

numba is a pinned dependency of the project; compiled code is cached on disk (``cache=True``),
so only the first import on a machine pays the compilation (about a second). No fallback: an
environment without numba fails at import, loudly.
"""

from __future__ import annotations

import numba
import numpy as np

EPS = 1e-12


def segment_distance(p0, p1, q0, q1) -> np.ndarray:
    """Distance (metres) between segments p0–p1 and q0–q1, broadcast over leading dimensions.

    Points are (..., 3) float64; returns (...)."""
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a = (d1 * d1).sum(-1)
    e = (d2 * d2).sum(-1)
    b = (d1 * d2).sum(-1)
    c = (d1 * r).sum(-1)
    f = (d2 * r).sum(-1)
    a_safe = np.maximum(a, EPS)
    e_safe = np.maximum(e, EPS)
    denom = a * e - b * b
    s = np.clip((b * f - c * e) / np.maximum(denom, EPS), 0.0, 1.0)
    s = np.where(denom > EPS, s, 0.0)
    t = np.clip((b * s + f) / e_safe, 0.0, 1.0)
    s = np.clip((b * t - c) / a_safe, 0.0, 1.0)
    closest = r + d1 * s[..., None] - d2 * t[..., None]
    return np.sqrt((closest * closest).sum(-1))


@numba.njit(cache=True)
def _distance(p00, p01, p02, p10, p11, p12, q00, q01, q02, q10, q11, q12) -> float:
    d10, d11, d12 = p10 - p00, p11 - p01, p12 - p02
    d20, d21, d22 = q10 - q00, q11 - q01, q12 - q02
    r0, r1, r2 = p00 - q00, p01 - q01, p02 - q02
    a = d10 * d10 + d11 * d11 + d12 * d12
    e = d20 * d20 + d21 * d21 + d22 * d22
    f = d20 * r0 + d21 * r1 + d22 * r2
    if a <= EPS and e <= EPS:
        s = 0.0
        t = 0.0
    elif a <= EPS:
        s = 0.0
        t = min(max(f / e, 0.0), 1.0)
    else:
        c = d10 * r0 + d11 * r1 + d12 * r2
        if e <= EPS:
            s = min(max(-c / a, 0.0), 1.0)
            t = 0.0
        else:
            b = d10 * d20 + d11 * d21 + d12 * d22
            denom = a * e - b * b
            s = min(max((b * f - c * e) / denom, 0.0), 1.0) if denom > EPS else 0.0
            t = (b * s + f) / e
            if t < 0.0:
                s = min(max(-c / a, 0.0), 1.0)
                t = 0.0
            elif t > 1.0:
                s = min(max((b - c) / a, 0.0), 1.0)
                t = 1.0
    dx = r0 + d10 * s - d20 * t
    dy = r1 + d11 * s - d21 * t
    dz = r2 + d12 * s - d22 * t
    return np.sqrt(dx * dx + dy * dy + dz * dz)


@numba.njit(cache=True)
def segment_distance_one(p0, p1, q0, q1) -> float:
    """Distance (metres) between segments p0–p1 and q0–q1 (3-sequences), compiled."""
    return _distance(p0[0], p0[1], p0[2], p1[0], p1[1], p1[2],
                     q0[0], q0[1], q0[2], q1[0], q1[1], q1[2])


@numba.njit(cache=True)
def segment_distances(p0, p1, q0, q1) -> np.ndarray:
    """(N,) distances between the rows of (N, 3) arrays p0–p1 and q0–q1, compiled."""
    n = p0.shape[0]
    out = np.empty(n)
    for i in range(n):
        out[i] = _distance(p0[i, 0], p0[i, 1], p0[i, 2], p1[i, 0], p1[i, 1], p1[i, 2],
                           q0[i, 0], q0[i, 1], q0[i, 2], q1[i, 0], q1[i, 1], q1[i, 2])
    return out
