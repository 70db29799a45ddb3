"""The capsule geometry as NumPy broadcasts it, as the product computed it before its
compiled kernels (:mod:`pipeline.geometry`): the reference they must agree with."""

import numpy as np

from pipeline.geometry import EPS
from pipeline.visibility import (
    CAPSULE_A,
    CAPSULE_B,
    CAPSULE_RADII,
    REFERENCE_SPINE_M,
    SPINE_IN_TORSO,
)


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


def occluded(points, cap_a, cap_b, radii, eye, margin=0.02):
    """:func:`pipeline.sim.occlusion.occluded`."""
    p = points[:, :, None, :]
    a, b = cap_a[:, None], cap_b[:, None]
    own = point_segment_distance(p, a, b) < radii + margin
    ray = p - eye
    length = np.linalg.norm(ray, axis=-1, keepdims=True)
    end = eye + ray * np.clip(1 - margin / np.maximum(length, EPS), 0, 1)
    blocked = segment_distance(np.broadcast_to(eye, end.shape), end, a, b) < radii
    return (blocked & ~own).any(axis=2)


def occlusion_depth(positions, eyes, margin=0.02):
    """:func:`pipeline.visibility.occlusion_depth` for eyes (E, 3)."""
    spine = np.linalg.norm(positions[CAPSULE_B[0]] - positions[CAPSULE_A[0]])
    scale = spine / REFERENCE_SPINE_M if np.isfinite(spine) and spine > 0 else 1.0
    radii = CAPSULE_RADII * scale
    a, b = positions[CAPSULE_A], positions[CAPSULE_B]
    p = positions[:, None]
    own = (point_segment_distance(p, a, b) < radii + margin) | SPINE_IN_TORSO
    eye = eyes.reshape(-1, 1, 1, 3)
    ray = p - eye
    length = np.linalg.norm(ray, axis=-1, keepdims=True)
    end = eye + ray * np.clip(1 - margin / np.maximum(length, EPS), 0, 1)
    inside = radii - segment_distance(np.broadcast_to(eye, end.shape), end, a, b)
    inside = np.where(own | ~np.isfinite(inside), 0.0, np.maximum(inside, 0.0))
    out = inside.max(axis=-1)
    out[:, ~np.isfinite(positions).all(axis=1)] = np.nan
    return out
