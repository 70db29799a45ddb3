"""Which points a camera cannot see because another body part is in the way.

Both simulated sensors lose joints behind the body (the far arm when the person turns side
on, a hand behind the back); this test finds them geometrically. A point is hidden when the
line of sight from the camera centre to it passes through a capsule that does not contain
the point itself (a joint is always inside the capsules of its own segments).
"""

from __future__ import annotations

import numpy as np

from pipeline.geometry import EPS, point_segment_distance, segment_distance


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
    end = eye + ray * np.clip(1 - margin / np.maximum(length, EPS), 0, 1)
    blocked = segment_distance(np.broadcast_to(eye, end.shape), end, a, b) < radii
    return (blocked & ~own).any(axis=2)
