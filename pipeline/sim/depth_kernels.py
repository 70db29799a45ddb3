"""Compiled (numba) per-pixel loops of the simulator's depth image
(:mod:`pipeline.sim.depth`): the capsules' z-buffer and the sensor's edge and range masks.

WHY compiled: as NumPy a capsule's pixel box took ~30 whole-box array operations (every dot
product, root, mask and ``where`` a temporary), 8 ms a frame for a body's 18 capsules, and
the noise model's masks ~3 ms more; here each pixel is worked out once. The simulator
renders every frame of every live session and evaluation, so this is its main cost.

The roots. With the ray origin at the camera (Quilez's oa = −A) and an unnormalised
direction d (|d|² = dd where he assumes 1), the cylinder's near root is
t = (−β − sqrt(β² − α·γ))/α with::

    α = |ba|²·dd − (ba·d)²,   β = q·d,  q = −|ba|²·A + (ba·A)·ba,
    γ = |ba|²·(|A|² − r²) − (ba·A)²,

valid where the hit projects inside the segment; a cap of centre C gives
t = (C·d − sqrt((C·d)² − dd·(|C|² − r²)))/dd. The nearest valid root wins. The normal at
the hit p = t·d is n = (p − A − h·ba)/r with h = clip((p − A)·ba/|ba|², 0, 1), so the
incidence cosine is −n·d/|d| = (A·d + h·ba·d − t·dd)/(r·|d|).

Precision, as the NumPy version had it (and these give its images bit for bit): the dot
products with d, α and the caps' roots are float32, with the capsule's terms rounded to
float32 once; the cylinder's root from α·γ on (γ stays float64), the wall test and the
cosine are float64, stored as float32. β² is float32, so the β² − α·γ cancellation loses
digits: against a float64 ray march the depth is within 0.3 mm wherever the incidence is
under 80°, far below the sensor noise; rays grazing a capsule almost along its axis
(incidence above 89°) can be centimetres off, and ``apply_noise`` drops them. numba fuses
no multiply and add without ``fastmath``, so each operation rounds as NumPy's did.
"""

from __future__ import annotations

import numpy as np

from pipeline.jit import cached_jit

# rows of :func:`capsule_constants`, the float64 constants of one capsule
BA, Q, A, B = 0, 3, 6, 9  # each three: b − a, Quilez's q, a, b
BABA, C_CYL, BAOA, HALF_BABA, MIN_A_CYL, CAP_A, CAP_B, INV_BABA, R = range(12, 21)
N_CONSTANTS = 21


def capsule_constants(a: np.ndarray, b: np.ndarray, r: float) -> np.ndarray:
    """The per-capsule terms of the roots above, float64; :func:`draw_capsules` rounds to
    float32 those that its per-pixel float32 work uses."""
    ba = b - a
    baba = float(ba @ ba)
    baoa = -float(ba @ a)
    out = np.empty(N_CONSTANTS)
    out[BA : BA + 3], out[A : A + 3], out[B : B + 3] = ba, a, b
    out[Q : Q + 3] = -baba * a - baoa * ba  # so that Quilez's b = q·d
    out[BABA] = baba
    out[C_CYL] = baba * (float(a @ a) - r * r) - baoa * baoa
    out[BAOA] = baoa
    out[HALF_BABA] = 0.5 * baba
    out[MIN_A_CYL] = 1e-5 * baba  # α → 0 where the ray runs along the axis: the caps hit
    out[CAP_A] = float(a @ a - r * r)
    out[CAP_B] = float(b @ b - r * r)
    out[INV_BABA] = 1 / baba if baba > 0 else 0.0
    out[R] = r
    return out


@cached_jit(error_model="numpy")
def draw_capsules(constants, labels, boxes, ray_x, ray_y, ray_dd, ray_inv_norm, depth, label, cos):
    """Each capsule's nearest hits over its pixel box, kept where nearer than ``depth``.

    ``constants`` (N, N_CONSTANTS) from :func:`capsule_constants`, ``labels`` (N,) int16
    the label each writes, ``boxes`` (N, 4) rows v0, v1 and columns u0, u1 (end excluded);
    ``depth``, ``label`` and ``cos`` (H, W) are updated in place, capsule after capsule.
    """
    f32, f64 = np.float32, np.float64
    for k in range(constants.shape[0]):
        c = constants[k]
        ba_x, ba_y, ba_z = f32(c[BA]), f32(c[BA + 1]), f32(c[BA + 2])
        q_x, q_y, q_z = f32(c[Q]), f32(c[Q + 1]), f32(c[Q + 2])
        a_x, a_y, a_z = f32(c[A]), f32(c[A + 1]), f32(c[A + 2])
        b_x, b_y, b_z = f32(c[B]), f32(c[B + 1]), f32(c[B + 2])
        baba, min_a_cyl = f32(c[BABA]), f32(c[MIN_A_CYL])
        cap_a, cap_b = f32(c[CAP_A]), f32(c[CAP_B])
        inv_baba, r = f64(f32(c[INV_BABA])), f32(c[R])
        for v in range(boxes[k, 0], boxes[k, 1]):
            y = ray_y[v]
            # w·d = (w_y·y + w_z) + w_x·x: the row's part once per row
            bard_row, qd_row = ba_y * y + ba_z, q_y * y + q_z
            ad_row, bd_row = a_y * y + a_z, b_y * y + b_z
            for u in range(boxes[k, 2], boxes[k, 3]):
                x, dd = ray_x[u], ray_dd[v, u]
                bard = bard_row + ba_x * x
                qd = qd_row + q_x * x
                a_cyl = baba * dd - bard * bard
                t = (-f64(qd) - np.sqrt(f64(qd * qd) - f64(a_cyl) * c[C_CYL])) / f64(a_cyl)
                along = c[BAOA] + t * f64(bard)  # (p − A)·ba: on the wall if in (0, |ba|²)
                if not (abs(along - c[HALF_BABA]) < c[HALF_BABA] and a_cyl > min_a_cyl):
                    t = np.nan
                ad = ad_row + a_x * x
                t = np.fmin(t, f64((ad - np.sqrt(ad * ad - dd * cap_a)) / dd))
                bd = bd_row + b_x * x
                t = np.fmin(t, f64((bd - np.sqrt(bd * bd - dd * cap_b)) / dd))
                if not t < f64(depth[v, u]):  # NaN (no hit) compares False
                    continue
                h = 0.0
                if c[BABA] > 0:  # a segment, not a sphere
                    h = min(max((c[BAOA] + t * f64(bard)) * inv_baba, 0.0), 1.0)
                inv_r = f64(ray_inv_norm[v, u] / r)
                depth[v, u] = t
                cos[v, u] = (f64(ad) + h * f64(bard) - t * f64(dd)) * inv_r
                label[v, u] = labels[k]


@cached_jit
def sensor_masks(depth, cos_incidence, far, jump, min_range, max_range, cos_min):
    """Which pixels read a depth, and the silhouette edges, of an ideal (H, W) float32 image.

    A pixel is an edge when the second difference of ``min(depth, far)`` along its column
    or its row exceeds ``jump`` (image-border pixels are tested along the other axis
    only); otherwise it reads when its depth is within ``[min_range, max_range]`` and its
    incidence cosine at least ``cos_min``. Returns the flat indices of the readers and of
    the edges (both in C order, as ``np.flatnonzero``) and, per edge, the least and the
    greatest ``min(depth, far)`` of itself and its 4 neighbours (clamped at the border).
    """
    height, width = depth.shape
    finite = np.empty((height, width), dtype=np.float32)  # inf (or NaN) → far: steps stay finite
    for v in range(height):
        for u in range(width):
            finite[v, u] = depth[v, u] if depth[v, u] < far else far
    readers = np.empty(height * width, dtype=np.int64)
    edges = np.empty(height * width, dtype=np.int64)
    lo = np.empty(height * width, dtype=np.float32)
    hi = np.empty(height * width, dtype=np.float32)
    n_readers = n_edges = 0
    for v in range(height):
        up, down = max(v - 1, 0), min(v + 1, height - 1)
        for u in range(width):
            z = finite[v, u]
            edge = False
            if 0 < v < height - 1:
                step = finite[v - 1, u] + finite[v + 1, u]
                step -= z
                step -= z
                edge = abs(step) > jump
            if not edge and 0 < u < width - 1:
                step = finite[v, u - 1] + finite[v, u + 1]
                step -= z
                step -= z
                edge = abs(step) > jump
            if edge:
                left, right = finite[v, max(u - 1, 0)], finite[v, min(u + 1, width - 1)]
                edges[n_edges] = v * width + u
                lo[n_edges] = min(z, finite[up, u], finite[down, u], left, right)
                hi[n_edges] = max(z, finite[up, u], finite[down, u], left, right)
                n_edges += 1
            elif min_range <= depth[v, u] <= max_range and cos_incidence[v, u] >= cos_min:
                readers[n_readers] = v * width + u
                n_readers += 1
    return readers[:n_readers], edges[:n_edges], lo[:n_edges], hi[:n_edges]
