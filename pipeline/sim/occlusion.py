"""Which points a camera cannot see because another body part is in the way.

Both simulated sensors lose joints behind the body (the far arm when the person turns side
on, a hand behind the back); this test finds them geometrically. A point is hidden when the
line of sight from the camera centre to it passes through a capsule that does not contain
the point itself (a joint is always inside the capsules of its own segments).

WHY compiled: as NumPy the test made (T, J, N, 3) temporaries for every dot product of
:mod:`pipeline.geometry`, ~120 ms for a 10 s session, and every simulated session (the
defaults a new installation enrols, the live simulator, the evaluation) pays it twice. The
kernel does the same operations in the same order in float64, so its flags are NumPy's.
"""

from __future__ import annotations

import math

import numpy as np

from pipeline.geometry import EPS
from pipeline.jit import cached_jit


@cached_jit
def _dot(x0: float, x1: float, x2: float, y0: float, y1: float, y2: float) -> float:
    return x0 * y0 + x1 * y1 + x2 * y2


@cached_jit
def _clip01(x: float) -> float:
    """``np.clip(x, 0, 1)``, NaN kept."""
    return 0.0 if x < 0.0 else (1.0 if x > 1.0 else x)


@cached_jit
def _floor_eps(x: float) -> float:
    """``np.maximum(x, EPS)``, NaN kept."""
    return EPS if x < EPS else x


@cached_jit
def _point_segment(p: np.ndarray, q0: np.ndarray, q1: np.ndarray) -> float:
    """:func:`pipeline.geometry.point_segment_distance` for one point and segment."""
    d0, d1, d2 = q1[0] - q0[0], q1[1] - q0[1], q1[2] - q0[2]
    num = _dot(p[0] - q0[0], p[1] - q0[1], p[2] - q0[2], d0, d1, d2)
    t = _clip01(num / _floor_eps(_dot(d0, d1, d2, d0, d1, d2)))
    x0 = p[0] - (q0[0] + d0 * t)
    x1 = p[1] - (q0[1] + d1 * t)
    x2 = p[2] - (q0[2] + d2 * t)
    return math.sqrt(x0 * x0 + x1 * x1 + x2 * x2)


@cached_jit
def _segment_segment(p0: np.ndarray, p1: np.ndarray, q0: np.ndarray, q1: np.ndarray) -> float:
    """:func:`pipeline.geometry.segment_distance` for one pair of segments."""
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
def _occluded(points, cap_a, cap_b, radii, eye, margin, out) -> None:
    end = np.empty(3)
    for t in range(points.shape[0]):
        for j in range(points.shape[1]):
            p = points[t, j]
            r0, r1, r2 = p[0] - eye[0], p[1] - eye[1], p[2] - eye[2]
            length = math.sqrt(r0 * r0 + r1 * r1 + r2 * r2)
            keep = _clip01(1 - margin / _floor_eps(length))
            end[0], end[1], end[2] = eye[0] + r0 * keep, eye[1] + r1 * keep, eye[2] + r2 * keep
            for n in range(radii.shape[0]):
                a, b = cap_a[t, n], cap_b[t, n]
                if _point_segment(p, a, b) < radii[n] + margin:
                    continue  # the point's own segment
                if _segment_segment(eye, end, a, b) < radii[n]:
                    out[t, j] = True
                    break


def occluded(
    points: np.ndarray,
    cap_a: np.ndarray,
    cap_b: np.ndarray,
    radii: np.ndarray,
    eye: np.ndarray,
    *,
    margin: float = 0.02,
) -> np.ndarray:
    """(T, J) bool: point hidden from a camera at ``eye``.

    points (T, J, 3), capsules (T, N, 3) ×2 with radii (N,), eye (3,), all in one frame.
    The line of sight stops ``margin`` short of the point, so touching surfaces do not count.
    """
    out = np.zeros(points.shape[:2], dtype=bool)
    _occluded(
        *(np.ascontiguousarray(x, dtype=np.float64) for x in (points, cap_a, cap_b, radii, eye)),
        float(margin),
        out,
    )
    return out


def warm_up() -> None:
    """Compile (or load from numba's cache) the kernel, so that neither the first
    simulated session nor the first test pays it (~1 s after an install)."""
    a, b = np.zeros((1, 1, 3)), np.ones((1, 1, 3))
    occluded(np.full((1, 1, 3), 2.0), a, b, np.array([0.1]), np.zeros(3))
