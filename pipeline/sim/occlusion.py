"""Which points a camera cannot see because another body part is in the way.

Both simulated sensors lose joints behind the body (the far arm when the person turns side
on, a hand behind the back); this test finds them geometrically. A point is hidden when the
line of sight from the camera centre to it passes through a capsule that does not contain
the point itself (a joint is always inside the capsules of its own segments).

The test is :func:`pipeline.geometry.hidden_points`, compiled: as NumPy broadcasts it took
~120 ms a session, and every simulated session pays it twice.
"""

from __future__ import annotations

import numpy as np

from pipeline.geometry import hidden_points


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
    hidden_points(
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
