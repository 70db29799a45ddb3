"""The fuser's per-frame arithmetic on a few joints, compiled (numba): the body
calibration's bone lengths, views, weighted medians over a window of samples and body
axes (:mod:`pipeline.body_calibration`), the test for a detector's swapped limb pair
(:meth:`pipeline.fusion.Fuser._unswap`) and the offset that moves a camera-side source
onto the SDK's skeleton (:func:`pipeline.align.weighted_offset`).

WHY compiled: these were NumPy calls on 3-vectors, 15 bones, a limb pair's six joints,
per source every frame, and took ~2.5 ms of the fuser's ~4.5 ms step, almost all of it
per-call overhead. The bone-length estimate re-reads each source's last frames of samples
every frame while it calibrates, every frame of the paper's fusion (it fits the lengths
each frame, tied to this estimate) and every ``length_update_frames`` after. One module,
because numba checks a cached kernel against its own file only (:mod:`pipeline.jit`).

Each function gives NumPy's result to the bit, so every fused figure is what it was:
products and sums run in the order NumPy's run (``ndarray.dot`` and ``@`` of a few values
as OpenBLAS's Haswell ``ddot``, the first product and then fused multiply-adds,
:func:`_dot3`, where its Zen kernel sums plain products: on such a CPU a length may differ
from NumPy's in its last bits; ``einsum`` and ``linalg.norm`` along an axis,
:func:`_squareness`, :func:`_norm`; a cumulative sum, ``np.average`` and a mean over the
rows of a 2-D array one value after the other, a single column pairwise,
:func:`_pairwise_sum`); only the order of equal values in a sort may differ from NumPy's,
which leaves a median where it was (``tests/pipeline/test_frame_kernels.py``).
"""

from __future__ import annotations

import math

import numpy as np
from llvmlite import ir
from numba.core import cgutils, types
from numba.extending import intrinsic

from pipeline.jit import cached_jit

PAIRWISE_BLOCK = 128  # NumPy's PW_BLOCKSIZE
DOUBLE_MAX = np.finfo(np.float64).max


@intrinsic
def _fma(typingctx, a, b, c):
    """a · b + c rounded once (LLVM's ``fma``: the CPU's instruction where it has one)."""

    def codegen(context, builder, signature, args):
        double = ir.DoubleType()
        fma = cgutils.get_or_insert_function(
            builder.module, ir.FunctionType(double, [double] * 3), "llvm.fma.f64"
        )
        return builder.call(fma, args)

    return types.float64(types.float64, types.float64, types.float64), codegen


@cached_jit
def _dot3(x: np.ndarray, y: np.ndarray) -> float:
    """x · y of two 3-vectors as ``ndarray.dot`` and ``@`` sum it with OpenBLAS's Haswell
    ``ddot`` (the first product, then fused multiply-adds), so a length keeps its bits."""
    return _fma(x[2], y[2], _fma(x[1], y[1], x[0] * y[0]))


@cached_jit
def _reduce3(x0: float, x1: float, x2: float) -> float:
    """x0 + x1 + x2 as NumPy's ``add.reduce`` sums a last axis of three."""
    return (x0 + x1) + x2


@cached_jit(error_model="numpy")  # 0 / 0 is NaN, as in NumPy, not an exception
def _squareness(s0: float, s1: float, s2: float, e0: float, e1: float, e2: float) -> float:
    """(1 − cos²)² of the angle between the segment s→e and the view ray from the origin
    to its middle, 0 where it is NaN, as NumPy computes it for an array of segments: its
    ``einsum`` dot (the first and third products, then the second), ``linalg.norm`` along
    the axis, ``nan_to_num``, squares (not a scalar's ``**``, which is libm's ``pow``
    and differs from the square in the last bit about once in a thousand)."""
    d0, d1, d2 = e0 - s0, e1 - s1, e2 - s2
    m0, m1, m2 = 0.5 * (s0 + e0), 0.5 * (s1 + e1), 0.5 * (s2 + e2)
    norm = math.sqrt(_reduce3(d0 * d0, d1 * d1, d2 * d2)) * math.sqrt(
        _reduce3(m0 * m0, m1 * m1, m2 * m2)
    )
    cos = ((d0 * m0 + d2 * m2) + d1 * m1) / norm
    value = 1 - cos * cos
    if math.isnan(value):
        value = 0.0
    elif value > DOUBLE_MAX:
        value = DOUBLE_MAX
    elif value < -DOUBLE_MAX:
        value = -DOUBLE_MAX
    return value * value


@cached_jit
def view_weights(positions: np.ndarray, parents: np.ndarray, children: np.ndarray) -> np.ndarray:
    """(J,) by child joint: the squareness (:func:`_squareness`) of each bone parent →
    child of ``positions`` (J, 3) to a camera at the origin; 0 for the root."""
    out = np.zeros(positions.shape[0])
    for b in range(len(parents)):
        s, e = positions[parents[b]], positions[children[b]]
        out[children[b]] = _squareness(s[0], s[1], s[2], e[0], e[1], e[2])
    return out


@cached_jit
def distance(a: np.ndarray, b: np.ndarray) -> float:
    """|b − a| as ``np.linalg.norm`` of the difference gives it (its ``dot``)."""
    d = b - a
    return math.sqrt(_dot3(d, d))


@cached_jit
def bone_lengths(
    positions: np.ndarray,
    confidence: np.ndarray,
    min_confidence: float,
    parents: np.ndarray,
    children: np.ndarray,
) -> np.ndarray:
    """(J,) by child joint: the confidence-weighted median length of each bone over the
    observations ``positions`` (S, J, 3), ``confidence`` (S, J) whose weaker end is at
    least ``min_confidence``; NaN where none is."""
    frames = positions.shape[0]
    out = np.full(positions.shape[1], np.nan)
    values, weights = np.empty(frames), np.empty(frames)
    for b in range(len(parents)):
        p, c = parents[b], children[b]
        n = 0
        for s in range(frames):
            weight = confidence[s, c] if confidence[s, c] < confidence[s, p] else confidence[s, p]
            if weight >= min_confidence:
                values[n], weights[n] = distance(positions[s, p], positions[s, c]), weight
                n += 1
        if n == 1:
            out[c] = values[0]
        elif n > 1:
            out[c] = weighted_median(values[:n], weights[:n])
    return out


@cached_jit
def weighted_median(values: np.ndarray, weights: np.ndarray) -> float:
    """The value at which the weights sorted by value first reach half their sum (NumPy's
    ``argsort``, ``cumsum``, ``searchsorted``); NaN for no values."""
    n = len(values)
    if n == 0:
        return np.nan
    order = np.argsort(values)
    cumulative = np.empty(n)
    total = 0.0
    for i in range(n):
        total += weights[order[i]]
        cumulative[i] = total
    half = 0.5 * total
    for i in range(n):
        if cumulative[i] >= half:
            return values[order[i]]
    return values[order[n - 1]]


@cached_jit
def _block_sum(a: np.ndarray, start: int, n: int) -> float:
    """NumPy's sum of a run of up to a block: one value after the other below eight, else
    eight running sums over the multiples of eight, added as a tree, then the rest."""
    if n < 8:
        total = -0.0
        for i in range(start, start + n):
            total += a[i]
        return total
    r = a[start : start + 8].copy()
    i = 8
    while i < n - n % 8:
        for k in range(8):
            r[k] += a[start + i + k]
        i += 8
    total = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]))
    while i < n:
        total += a[start + i]
        i += 1
    return total


@cached_jit
def _pairwise_sum(a: np.ndarray) -> float:
    """``a`` summed as NumPy's ``add.reduce`` sums a contiguous run: runs longer than a
    block split in halves (the first a multiple of eight) and their sums added. NumPy
    recurses; this walks the same tree with a stack (numba's cache cannot load a
    recursive function: a segmentation fault)."""
    starts, sizes = np.empty(64, np.int64), np.empty(64, np.int64)
    combine = np.empty(64, np.bool_)
    sums = np.empty(64)
    top = done = 0
    starts[0], sizes[0], combine[0], top = 0, len(a), False, 1
    while top > 0:
        top -= 1
        start, n = starts[top], sizes[top]
        if combine[top]:  # both halves summed: first + second
            done -= 1
            sums[done - 1] = sums[done - 1] + sums[done]
        elif n <= PAIRWISE_BLOCK:
            sums[done] = _block_sum(a, start, n)
            done += 1
        else:
            half = n // 2
            half -= half % 8
            halves = ((start, n, True), (start + half, n - half, False), (start, half, False))
            for s, m, c in halves:  # popped in reverse: the first half, the second, their sum
                starts[top], sizes[top], combine[top] = s, m, c
                top += 1
    return sums[0]


@cached_jit
def source_estimate(
    lengths: np.ndarray, weights: np.ndarray, views: np.ndarray, order: np.ndarray, min_frames: int
) -> tuple[np.ndarray, np.ndarray]:
    """One source's samples (K, frames) of K lengths, their weights and exposures, and
    ``order`` each row's ``argsort`` (NumPy's: NaN last) → per row the weighted median of
    the seen lengths (finite, weight > 0) and its exposure (the mean over frames of
    seen × exposure); both 0 for a row seen in fewer than ``min(min_frames, frames)``
    frames or never.

    Sorted with the unseen: a finite length of weight 0 adds nothing to the running sum,
    so it is never where the sum first reaches half (NumPy's ``searchsorted``)."""
    width, frames = lengths.shape
    median, share = np.zeros(width), np.zeros(width)
    need = min(min_frames, frames)
    seen_views = np.empty(frames)
    for j in range(width):
        count = 0
        for i in range(frames):
            seen = math.isfinite(lengths[j, i]) and weights[j, i] > 0
            count += seen
            seen_views[i] = views[j, i] if seen else 0.0
        if count == 0 or count < need:
            continue
        total = 0.0  # summed in sorted order, as NumPy's cumsum reaches its last value
        for i in range(frames):
            k = order[j, i]
            if math.isfinite(lengths[j, k]) and weights[j, k] > 0:
                total += weights[j, k]
        half, running = 0.5 * total, 0.0
        for i in range(frames):
            k = order[j, i]
            if math.isfinite(lengths[j, k]) and weights[j, k] > 0:
                running += weights[j, k]
                if running >= half:
                    median[j] = lengths[j, k]
                    break
        if width == 1:  # NumPy's mean of one column: a contiguous run, summed pairwise
            share[j] = (0.0 + _pairwise_sum(seen_views)) / frames
        else:  # over the rows of a 2-D array: one row after the other
            exposure = 0.0
            for i in range(frames):
                exposure += seen_views[i]
            share[j] = exposure / frames
    return median, share


@cached_jit
def body_axes(
    positions: np.ndarray, left_hip: int, right_hip: int, spine_base: int, spine_top: int
) -> tuple[bool, np.ndarray]:
    """Whether the hips and spine are seen, and the rotation (3, 3) whose columns are the
    person's left, up and forward axes (:func:`pipeline.observation.body_frame`, whose
    NumPy it gives to the bit)."""
    frame = np.empty((3, 3))
    left = positions[left_hip] - positions[right_hip]
    up = positions[spine_top] - positions[spine_base]
    for k in range(3):
        if not (math.isfinite(left[k]) and math.isfinite(up[k])):
            return False, frame
    left = left / (math.sqrt(_dot3(left, left)) + 1e-12)
    up = up - left * _dot3(left, up)
    up = up / (math.sqrt(_dot3(up, up)) + 1e-12)
    frame[:, 0], frame[:, 1] = left, up
    frame[0, 2] = left[1] * up[2] - left[2] * up[1]  # np.cross: each product, then the difference
    frame[1, 2] = left[2] * up[0] - left[0] * up[2]
    frame[2, 2] = left[0] * up[1] - left[1] * up[0]
    return True, frame


@cached_jit
def _norm(x: np.ndarray, y: np.ndarray) -> float:
    """|x − y| of two 3-vectors as ``np.linalg.norm(x - y, axis=-1)`` gives it."""
    d0, d1, d2 = x[0] - y[0], x[1] - y[1], x[2] - y[2]
    return math.sqrt(_reduce3(d0 * d0, d1 * d1, d2 * d2))


@cached_jit
def swapped_pairs(
    positions: np.ndarray,
    confidence: np.ndarray,
    anchored: np.ndarray,
    prediction: np.ndarray,
    pairs: np.ndarray,
    mirror: np.ndarray,
    swap_ratio: float,
    swap_min_m: float,
) -> np.ndarray:
    """The joint order (J,) that puts back each limb pair (``pairs`` (P, K) joints, both
    sides) whose joints sit by the other side's prediction: over the pair's joints seen
    (confidence > 0) whose own and mirrored joint are ``anchored``, confidence-weighted,
    the distance to the mirrored prediction under ``swap_ratio`` × that to their own, and
    their own on average over ``swap_min_m``."""
    order = np.arange(len(confidence))
    for p in range(pairs.shape[0]):
        own_dot = other_dot = own_sum = weight_sum = 0.0
        n = 0
        for joint in pairs[p]:
            if not (confidence[joint] > 0 and anchored[joint] and anchored[mirror[joint]]):
                continue
            w = confidence[joint]
            own = _norm(positions[joint], prediction[joint])
            other = _norm(positions[joint], prediction[mirror[joint]])
            if n == 0:  # ddot: the first product, then fused multiply-adds
                own_dot, other_dot = w * own, w * other
            else:
                own_dot, other_dot = _fma(w, own, own_dot), _fma(w, other, other_dot)
            own_sum += own * w  # np.average: its products summed, then its weights
            weight_sum += w
            n += 1
        if n and other_dot < swap_ratio * own_dot and own_sum / weight_sum > swap_min_m:
            for joint in pairs[p]:
                order[joint] = mirror[joint]
    return order


@cached_jit
def weighted_offset(
    po: np.ndarray, co: np.ndarray, pk: np.ndarray, ck: np.ndarray, min_joints: int
) -> tuple[bool, np.ndarray]:
    """Whether at least ``min_joints`` joints are seen by both (confidence > 0, finite),
    and the confidence-weighted (co · ck) median of pk − po per axis over them."""
    offset = np.zeros(3)
    both = np.zeros(len(co), np.bool_)
    for j in range(len(co)):
        both[j] = co[j] > 0 and ck[j] > 0
        for k in range(3):
            both[j] = both[j] and math.isfinite(po[j, k]) and math.isfinite(pk[j, k])
    joints = np.flatnonzero(both)
    if len(joints) < min_joints:
        return False, offset
    weights = co[joints] * ck[joints]
    for k in range(3):
        offset[k] = weighted_median(pk[joints, k] - po[joints, k], weights)
    return True, offset


def warm_up() -> None:
    """Compile (or load from the cache) the kernels before a frame needs them, with the
    argument types the body calibration passes (its windows are slices of a buffer)."""
    for width in (1, 15):
        lengths, weights, views = np.ones((3, width, 20))[..., :10]
        order = np.argsort(lengths, axis=1)
        source_estimate(lengths, weights, views, order, 5)
    positions, confidence = np.ones((2, 15, 3)), np.ones((2, 15))
    parents, children = np.arange(14), np.arange(1, 15)
    bone_lengths(positions, confidence, 0.5, parents, children)
    view_weights(positions[0], parents, children)
    distance(positions[0, 0], positions[0, 1])
    body_axes(positions[0], 0, 1, 2, 3)
    weighted_median(np.linspace(1.0, 2.0, 5), np.ones(5))
    pairs, mirror = np.arange(12).reshape(2, 6), np.arange(15)
    swapped_pairs(
        positions[0], confidence[0], confidence[0] > 0, positions[0], pairs, mirror, 0.5, 0.1
    )
    weighted_offset(positions[0], confidence[0], positions[0], confidence[0], 4)
