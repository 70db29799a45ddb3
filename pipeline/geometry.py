"""Distances between points and line segments, broadcast over leading axes: the capsule
tests of the simulator's occlusion (:mod:`pipeline.sim.occlusion`) and of the fuser's
visibility (:mod:`pipeline.visibility`) are the same geometry."""

from __future__ import annotations

import numpy as np

EPS = 1e-9  # squared lengths below this are treated as points


def segment_distance(p0, p1, q0, q1) -> np.ndarray:
    """Shortest distance between segments p0-p1 and q0-q1."""
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a = np.einsum("...i,...i", d1, d1)
    e = np.einsum("...i,...i", d2, d2)
    f = np.einsum("...i,...i", d2, r)
    c = np.einsum("...i,...i", d1, r)
    b = np.einsum("...i,...i", d1, d2)
    denom = a * e - b * b
    s = np.where(denom > EPS, np.clip((b * f - c * e) / np.maximum(denom, EPS), 0, 1), 0.0)
    t = (b * s + f) / np.maximum(e, EPS)
    s = np.where(t < 0, np.clip(-c / np.maximum(a, EPS), 0, 1), s)
    s = np.where(t > 1, np.clip((b - c) / np.maximum(a, EPS), 0, 1), s)
    t = np.clip(t, 0, 1)
    closest = (p0 + d1 * s[..., None]) - (q0 + d2 * t[..., None])
    return np.linalg.norm(closest, axis=-1)


def point_segment_distance(p, q0, q1) -> np.ndarray:
    """Distance from point p to segment q0-q1."""
    d = q1 - q0
    t = np.clip(
        np.einsum("...i,...i", p - q0, d) / np.maximum(np.einsum("...i,...i", d, d), EPS), 0, 1
    )
    return np.linalg.norm(p - (q0 + d * t[..., None]), axis=-1)
