"""Bring the lifted skeleton Po onto the sensor skeleton Pk before fusing (paper §2).

INPUT: Po and Pk, kinefit15 (15, 3) in the same camera frame, with confidences (15,).
OUTPUT: the translation (3,) to add to Po.

Two sources of the same body disagree by a nearly constant offset: the lift sees the body's
surface and places joints by typical radii, the SDK puts its joints where its model does.
The paper removes it with the root alone: the x and y difference of the two spine bases
(:func:`root_xy_offset`). Kinefit's :func:`weighted_offset` instead takes the
confidence-weighted median of the per-joint differences over every joint both sources see:
one joint is a noisy estimate and often the worst one (the lift's spine base is the
mid-hips surface, occluded when the person bends), depth offsets (z) are as real as x and
y, and a median ignores the odd wrong limb. No rotation is estimated: both skeletons are in
one calibrated camera frame, so a rotation between them is noise, and fitting it would let
one wrong limb tilt the whole skeleton.
"""

from __future__ import annotations

import numpy as np

from pipeline import frame_kernels

ROOT = 0


def root_xy_offset(po: np.ndarray, co: np.ndarray, pk: np.ndarray, ck: np.ndarray) -> np.ndarray:
    """The paper's alignment: move Po's spine base onto Pk's in x and y (zero if missing)."""
    if co[ROOT] <= 0 or ck[ROOT] <= 0:
        return np.zeros(3)
    offset = pk[ROOT] - po[ROOT]
    offset[2] = 0.0
    return offset


def weighted_offset(
    po: np.ndarray, co: np.ndarray, pk: np.ndarray, ck: np.ndarray, *, min_joints: int = 4
) -> np.ndarray | None:
    """Confidence-weighted median of Pk − Po per axis over the joints both see; None when
    fewer than ``min_joints`` are shared (the caller keeps its last estimate). Compiled
    (:func:`pipeline.frame_kernels.weighted_offset`): every frame, ~0.2 ms in NumPy."""
    shared, offset = frame_kernels.weighted_offset(
        *(np.asarray(x, dtype=np.float64) for x in (po, co, pk, ck)), min_joints
    )
    return offset if shared else None
