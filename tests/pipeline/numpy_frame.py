"""The fuser's per-frame arithmetic as NumPy computed it before its compiled kernels
(:mod:`pipeline.frame_kernels`): the reference they must agree with to the bit (or, on a CPU
whose OpenBLAS sums a dot product otherwise, to its last bits: :func:`within_last_bit`)."""

import math

import numpy as np

from pipeline.frame_kernels import _dot3
from pipeline.observation import HIPS, SPINE
from pipeline.skeleton import BONES, MIRROR


def _ddot_is_fused() -> bool:
    """Whether this CPU's OpenBLAS ``ddot`` sums three products as the kernels'
    :func:`~pipeline.frame_kernels._dot3` does, the first product and then fused
    multiply-adds (its Haswell kernel does, its Zen kernel sums plain products), on a
    vector whose two sums differ: (1 + 2⁻²⁷)² − 1 keeps its 2⁻⁵⁴ only when fused."""
    x, y = np.array([1.0, 0.0, 1.0 + 2.0**-27]), np.array([-1.0, 0.0, 1.0 + 2.0**-27])
    return float(x @ y) == _dot3(x, y)


DDOT_FUSED = _ddot_is_fused()


def within_last_bit(got, expected, ulps: int = 4, scale: float = 0.0) -> bool:
    """The same NaNs and values, to the bit where this CPU's ``ddot`` is fused as the
    kernels' is (:data:`DDOT_FUSED`); elsewhere NumPy's own results differ from the fused
    sum's in the last bits, and by as much the values may: ``ulps`` units in the last place
    of a value, or of ``scale`` (where cancellation makes a unit vector's small component
    carry its length's rounding: the body axes' are up to ~34 ε off on the Zen kernel)."""
    got, expected = np.asarray(got, dtype=np.float64), np.asarray(expected, dtype=np.float64)
    if DDOT_FUSED:
        return np.array_equal(got, expected, equal_nan=True)
    if got.shape != expected.shape or not np.array_equal(np.isnan(got), np.isnan(expected)):
        return False
    finite = ~np.isnan(expected)
    size = np.maximum(np.abs(expected[finite]), scale)
    return bool(np.all(np.abs(got[finite] - expected[finite]) <= ulps * np.spacing(size)))


def weighted_median(values: np.ndarray, weights: np.ndarray) -> float:
    order = np.argsort(values)
    cumulative = np.cumsum(weights[order])
    return float(values[order][np.searchsorted(cumulative, 0.5 * cumulative[-1])])


def source_estimate(rows: list[tuple], min_frames: int) -> tuple[np.ndarray, np.ndarray]:
    """``rows``: per frame (lengths, weights, exposures), each (K,), or each a number (the
    spine base to head chain's samples, one column)."""
    if np.ndim(rows[0][0]) == 0:
        lengths, weights, views = np.array(rows, dtype=np.float64).T[..., None]
    else:
        lengths, weights, views = (np.array(column) for column in zip(*rows, strict=True))
    weights = np.where(np.isfinite(lengths), weights, 0.0)
    seen = weights > 0
    ok = (seen.sum(axis=0) >= min(min_frames, len(lengths))) & seen.any(axis=0)
    median = np.zeros(lengths.shape[1])
    for j in np.flatnonzero(ok):
        median[j] = weighted_median(lengths[seen[:, j], j], weights[seen[:, j], j])
    return median, np.where(ok, (seen * views).mean(axis=0), 0.0)


def squareness(start: np.ndarray, end: np.ndarray) -> np.ndarray:
    segment, middle = end - start, 0.5 * (start + end)
    norm = np.linalg.norm(segment, axis=-1) * np.linalg.norm(middle, axis=-1)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        cos = np.einsum("...i,...i->...", segment, middle) / norm
        return np.nan_to_num(1 - cos**2, nan=0.0) ** 2


def view_weight(positions: np.ndarray) -> np.ndarray:
    parents, children = np.array(BONES).T
    out = np.zeros(len(positions))
    out[children] = squareness(positions[parents], positions[children])
    return out


def observed_lengths(
    positions: np.ndarray, confidence: np.ndarray, min_confidence: float
) -> np.ndarray:
    """Over observations ``positions`` (S, 15, 3), ``confidence`` (S, 15)."""
    out = np.full(positions.shape[1], np.nan)
    for parent, child in BONES:
        values, weights = [], []
        for p, c in zip(positions, confidence, strict=True):
            weight = min(c[parent], c[child])
            if weight >= min_confidence:
                bone = p[child] - p[parent]
                values.append(math.sqrt(bone.dot(bone)))
                weights.append(weight)
        if len(values) == 1:
            out[child] = values[0]
        elif values:
            out[child] = weighted_median(np.array(values), np.array(weights))
    return out


def body_frame(positions: np.ndarray) -> np.ndarray | None:
    left = positions[HIPS[0]] - positions[HIPS[1]]
    up = positions[SPINE[1]] - positions[SPINE[0]]
    if not (np.isfinite(left).all() and np.isfinite(up).all()):
        return None
    left = left / (np.linalg.norm(left) + 1e-12)
    up = up - left * (left @ up)
    up = up / (np.linalg.norm(up) + 1e-12)
    return np.stack([left, up, np.cross(left, up)], axis=1)


def swapped_pairs(positions, confidence, anchored, prediction, pairs, ratio, min_m) -> np.ndarray:
    order = np.arange(len(confidence))
    for pair in pairs:
        seen = pair[(confidence[pair] > 0) & anchored[pair] & anchored[MIRROR[pair]]]
        if not len(seen):
            continue
        weight = confidence[seen]
        own = np.linalg.norm(positions[seen] - prediction[seen], axis=1)
        other = np.linalg.norm(positions[seen] - prediction[MIRROR[seen]], axis=1)
        if weight @ other < ratio * (weight @ own) and np.average(own, weights=weight) > min_m:
            order[pair] = MIRROR[pair]
    return order


def weighted_offset(po, co, pk, ck, min_joints: int = 4) -> np.ndarray | None:
    both = (co > 0) & (ck > 0) & np.isfinite(po).all(axis=1) & np.isfinite(pk).all(axis=1)
    if both.sum() < min_joints:
        return None
    diff = pk[both] - po[both]
    weights = co[both] * ck[both]
    return np.array([weighted_median(diff[:, axis], weights) for axis in range(3)])
