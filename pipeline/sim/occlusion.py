"""Which points a camera cannot see because another body part is in the way.

Both simulated sensors lose joints behind the body (the far arm when the person turns side
on, a hand behind the back); this test finds them geometrically. A point is hidden when the
line of sight from the camera centre to it passes through a capsule that does not contain
the point itself (a joint is always inside the capsules of its own segments).
"""

from __future__ import annotations

import numpy as np

_EPS = 1e-9


def segment_distance(p0, p1, q0, q1) -> np.ndarray:
    """Shortest distance between segments p0-p1 and q0-q1 (broadcast over leading axes)."""
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a = np.einsum("...i,...i", d1, d1)
    e = np.einsum("...i,...i", d2, d2)
    f = np.einsum("...i,...i", d2, r)
    c = np.einsum("...i,...i", d1, r)
    b = np.einsum("...i,...i", d1, d2)
    denom = a * e - b * b
    s = np.where(denom > _EPS, np.clip((b * f - c * e) / np.maximum(denom, _EPS), 0, 1), 0.0)
    t = (b * s + f) / np.maximum(e, _EPS)
    s = np.where(t < 0, np.clip(-c / np.maximum(a, _EPS), 0, 1), s)
    s = np.where(t > 1, np.clip((b - c) / np.maximum(a, _EPS), 0, 1), s)
    t = np.clip(t, 0, 1)
    closest = (p0 + d1 * s[..., None]) - (q0 + d2 * t[..., None])
    return np.linalg.norm(closest, axis=-1)


def point_segment_distance(p, q0, q1) -> np.ndarray:
    d = q1 - q0
    t = np.clip(
        np.einsum("...i,...i", p - q0, d) / np.maximum(np.einsum("...i,...i", d, d), _EPS), 0, 1
    )
    return np.linalg.norm(p - (q0 + d * t[..., None]), axis=-1)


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
    p = points[:, :, None, :]
    a, b = cap_a[:, None], cap_b[:, None]
    own = point_segment_distance(p, a, b) < radii + margin
    ray = p - eye
    length = np.linalg.norm(ray, axis=-1, keepdims=True)
    end = eye + ray * np.clip(1 - margin / np.maximum(length, _EPS), 0, 1)
    blocked = segment_distance(np.broadcast_to(eye, end.shape), end, a, b) < radii
    return (blocked & ~own).any(axis=2)
