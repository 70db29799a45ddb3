"""Lines of sight through capsules, compiled (numba): the simulator's occlusion
(:mod:`pipeline.sim.occlusion`) and the fuser's visibility (:mod:`pipeline.visibility`) are
the same geometry, and their loops over points × capsules live here beside the distances
they call, because numba checks a cached kernel against its own file only: a kernel in
another module would keep these functions' old code after an edit here.

WHY compiled: as NumPy broadcasts the tests made (…, J, N, 3) temporaries for every dot
product: ~120 ms for a simulated session's occlusion, ~0.45 ms for the fuser's visibility
of one frame, most of it per-call overhead. Each function does the operations of that
NumPy version in the same order in float64 (numba fuses no multiply and add without
``fastmath``), so the flags and depths are bit for bit what it gave.
"""

from __future__ import annotations

import math

import numpy as np

from pipeline.jit import cached_jit

EPS = 1e-9  # squared lengths below this are treated as points


@cached_jit
def _dot(x0: float, x1: float, x2: float, y0: float, y1: float, y2: float) -> float:
    """x·y summed as NumPy's ``einsum`` over the last axis of three sums it (its two lanes:
    the first and third products, then the second), so the results keep its bits."""
    return (x0 * y0 + x2 * y2) + x1 * y1


@cached_jit
def _clip01(x: float) -> float:
    """``np.clip(x, 0, 1)``, NaN kept."""
    return 0.0 if x < 0.0 else (1.0 if x > 1.0 else x)


@cached_jit
def _floor_eps(x: float) -> float:
    """``np.maximum(x, EPS)``, NaN kept."""
    return EPS if x < EPS else x


@cached_jit
def point_segment_distance(p: np.ndarray, q0: np.ndarray, q1: np.ndarray) -> float:
    """Distance from point p to segment q0-q1 (each (3,))."""
    d0, d1, d2 = q1[0] - q0[0], q1[1] - q0[1], q1[2] - q0[2]
    num = _dot(p[0] - q0[0], p[1] - q0[1], p[2] - q0[2], d0, d1, d2)
    t = _clip01(num / _floor_eps(_dot(d0, d1, d2, d0, d1, d2)))
    x0 = p[0] - (q0[0] + d0 * t)
    x1 = p[1] - (q0[1] + d1 * t)
    x2 = p[2] - (q0[2] + d2 * t)
    return math.sqrt(x0 * x0 + x1 * x1 + x2 * x2)


@cached_jit
def segment_distance(p0: np.ndarray, p1: np.ndarray, q0: np.ndarray, q1: np.ndarray) -> float:
    """Shortest distance between segments p0-p1 and q0-q1 (each end (3,))."""
    u0, u1, u2 = p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]
    v0, v1, v2 = q1[0] - q0[0], q1[1] - q0[1], q1[2] - q0[2]
    r0, r1, r2 = p0[0] - q0[0], p0[1] - q0[1], p0[2] - q0[2]
    a = _dot(u0, u1, u2, u0, u1, u2)
    e = _dot(v0, v1, v2, v0, v1, v2)
    f = _dot(v0, v1, v2, r0, r1, r2)
    c = _dot(u0, u1, u2, r0, r1, r2)
    b = _dot(u0, u1, u2, v0, v1, v2)
    denom = a * e - b * b
    s = _clip01((b * f - c * e) / _floor_eps(denom)) if denom > EPS else 0.0
    t = (b * s + f) / _floor_eps(e)
    if t < 0:
        s = _clip01(-c / _floor_eps(a))
    if t > 1:
        s = _clip01((b - c) / _floor_eps(a))
    t = _clip01(t)
    x0 = (p0[0] + u0 * s) - (q0[0] + v0 * t)
    x1 = (p0[1] + u1 * s) - (q0[1] + v1 * t)
    x2 = (p0[2] + u2 * s) - (q0[2] + v2 * t)
    return math.sqrt(x0 * x0 + x1 * x1 + x2 * x2)


@cached_jit
def sight_end(eye: np.ndarray, p: np.ndarray, margin: float, out: np.ndarray) -> None:
    """Into ``out``: the end of the line of sight from ``eye`` to ``p`` stopped ``margin``
    short of ``p`` (at the eye when ``p`` is nearer than that)."""
    r0, r1, r2 = p[0] - eye[0], p[1] - eye[1], p[2] - eye[2]
    keep = _clip01(1 - margin / _floor_eps(math.sqrt(r0 * r0 + r1 * r1 + r2 * r2)))
    out[0], out[1], out[2] = eye[0] + r0 * keep, eye[1] + r1 * keep, eye[2] + r2 * keep


@cached_jit
def hidden_points(points, cap_a, cap_b, radii, eye, margin, out) -> None:
    """Into ``out`` (T, J) bool: whether each of ``points`` (T, J, 3) is behind a capsule of
    its frame (``cap_a``, ``cap_b`` (T, N, 3), ``radii`` (N,)) from ``eye`` (3,); a capsule
    holding the point (within ``margin``) is its own segment and hides nothing."""
    end = np.empty(3)
    for t in range(points.shape[0]):
        for j in range(points.shape[1]):
            p = points[t, j]
            sight_end(eye, p, margin, end)
            for n in range(radii.shape[0]):
                a, b = cap_a[t, n], cap_b[t, n]
                if point_segment_distance(p, a, b) < radii[n] + margin:
                    continue
                if segment_distance(eye, end, a, b) < radii[n]:
                    out[t, j] = True
                    break


@cached_jit
def hidden_depths(positions, cap_a, cap_b, radii, own, eyes, margin, out) -> None:
    """Into ``out`` (E, J): how deep the line of sight from each of ``eyes`` (E, 3) to each
    of ``positions`` (J, 3) runs inside the deepest capsule between joints ``cap_a`` and
    ``cap_b`` (N,) with ``radii`` (N,); 0 when none, NaN for a NaN joint. A capsule is
    skipped where ``own`` (J, N) says so or where it holds the joint (within ``margin``),
    and where an end is NaN."""
    end = np.empty(3)
    for j in range(positions.shape[0]):
        p = positions[j]
        if not (np.isfinite(p[0]) and np.isfinite(p[1]) and np.isfinite(p[2])):
            out[:, j] = np.nan
            continue
        for e in range(eyes.shape[0]):
            sight_end(eyes[e], p, margin, end)
            deepest = 0.0
            for n in range(radii.shape[0]):
                a, b = positions[cap_a[n]], positions[cap_b[n]]
                if own[j, n] or point_segment_distance(p, a, b) < radii[n] + margin:
                    continue
                inside = radii[n] - segment_distance(eyes[e], end, a, b)
                if np.isfinite(inside) and inside > deepest:
                    deepest = inside
            out[e, j] = deepest
