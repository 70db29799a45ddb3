"""Rotation matrices from Euler angles, vectorised over any leading shape.

One convention serves the whole project, the paper's M = T·Rz(γ)·Ry(β)·Rx(α) and UI-PRMD's
R = Rz(z)·Ry(y)·Rx(x): angles are given as (α, β, γ) = (x, y, z) in radians.
"""

from __future__ import annotations

import numpy as np


def euler_zyx_matrix(angles: np.ndarray) -> np.ndarray:
    """Rz(z)·Ry(y)·Rx(x) for angles (..., 3) = (x, y, z) in radians; returns (..., 3, 3)."""
    angles = np.asarray(angles, dtype=np.float64)
    cos, sin = np.cos(angles), np.sin(angles)  # two calls: this runs in every LM step
    cx, cy, cz = cos[..., 0], cos[..., 1], cos[..., 2]
    sx, sy, sz = sin[..., 0], sin[..., 1], sin[..., 2]
    out = np.empty((*angles.shape[:-1], 3, 3))
    out[..., 0, 0] = cz * cy
    out[..., 0, 1] = cz * sy * sx - sz * cx
    out[..., 0, 2] = cz * sy * cx + sz * sx
    out[..., 1, 0] = sz * cy
    out[..., 1, 1] = sz * sy * sx + cz * cx
    out[..., 1, 2] = sz * sy * cx - cz * sx
    out[..., 2, 0] = -sy
    out[..., 2, 1] = cy * sx
    out[..., 2, 2] = cy * cx
    return out


def axis_rotation(angle: np.ndarray, axis: int) -> np.ndarray:
    """Rotations (..., 3, 3) by ``angle`` (...) radians about x (0), y (1) or z (2)."""
    angle = np.asarray(angle, dtype=np.float64)
    c, s = np.cos(angle), np.sin(angle)
    out = np.zeros((*angle.shape, 3, 3))
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    out[..., axis, axis] = 1.0
    out[..., i, i] = c
    out[..., j, j] = c
    out[..., i, j] = -s
    out[..., j, i] = s
    return out


def nearest_equivalent_angles(angles: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """The Euler angles (..., 3) = (x, y, z) of the same rotations that lie nearest to
    ``reference`` (..., 3): every angle moved by whole turns, and the other of the two
    triplets of each rotation, Rz(z)·Ry(y)·Rx(x) = Rz(z + π)·Ry(π − y)·Rx(x + π), taken
    where it is nearer. Ties between two fits' angles (one limb's against its mirror's)
    must not pull across a turn the fits never made."""
    angles, reference = np.asarray(angles, np.float64), np.asarray(reference, np.float64)
    other = angles + np.array([np.pi, 0.0, np.pi])
    other[..., 1] = np.pi - angles[..., 1]
    candidates = [wrapped_to(a, reference) for a in (angles, other)]
    nearer = np.sum((candidates[1] - reference) ** 2, axis=-1) < np.sum(
        (candidates[0] - reference) ** 2, axis=-1
    )
    return np.where(nearer[..., None], candidates[1], candidates[0])


def wrapped_to(angles: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """``angles`` moved by whole turns to within π of ``reference`` (same shapes)."""
    return reference + (angles - reference + np.pi) % (2 * np.pi) - np.pi
