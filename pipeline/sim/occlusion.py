"""Which points a camera cannot see because another body part is in the way.

Both simulated sensors lose joints behind the body (the far arm when the person turns side
on, a hand behind the back); this test finds them geometrically. A point is hidden when the
line of sight from the camera centre to it passes through a capsule that does not contain
the point itself (a joint is always inside the capsules of its own segments).

The capsule tests are :mod:`pipeline.geometry`'s compiled ones, in a compiled loop over
frames × points × capsules (as NumPy broadcasts, ~120 ms a session, paid twice by every
simulated session).
"""

from __future__ import annotations

import numpy as np

from pipeline.geometry import point_segment_distance, segment_distance, sight_end
from pipeline.jit import cached_jit


@cached_jit
def _occluded(points, cap_a, cap_b, radii, eye, margin, out) -> None:
    end = np.empty(3)
    for t in range(points.shape[0]):
        for j in range(points.shape[1]):
            p = points[t, j]
            sight_end(eye, p, margin, end)
            for n in range(radii.shape[0]):
                a, b = cap_a[t, n], cap_b[t, n]
                if point_segment_distance(p, a, b) < radii[n] + margin:
                    continue  # the point's own segment
                if segment_distance(eye, end, a, b) < radii[n]:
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
