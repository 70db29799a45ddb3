"""Lift 2D keypoints to 3D with the depth image (paper Eq. 3-5).

INPUT: kinefit15 keypoints (15, 2) in colour pixels with confidence (15,), a depth image
(H, W) uint16 mm, the :class:`~pipeline.camera.CameraRig`. OUTPUT: :class:`Lifted`, the
points Po (15, 3) in the colour camera's frame (metres) and a confidence (15,); a joint
without depth support is NaN with confidence 0.

Method. The paper registers every depth pixel into the colour image (depth pixel + Z →
depth-camera point, Eq. 3; → colour camera, Eq. 4; → colour pixel, Eq. 5) and reads the
depth under each keypoint. We register only what a keypoint needs, vectorised over joints:
1. find where the keypoint's colour ray pierces the depth surface: walk the ray at 40
   depths (uniform in 1/Z over 0.5-4.5 m, so each step moves < 1 depth pixel along the
   epipolar line), map each point into the depth image, and stop at the first whose
   pixel reads nearer than the point;
2. around that depth pixel take a window, register its pixels into the colour image with
   Eq. 3-5, keep those within 3 cm (metric) of the keypoint's ray, reject missing pixels
   and silhouette-edge pixels (a depth step > 5 cm to a 4-neighbour: mixed/flying pixels),
   and keep the foreground cluster (within 8 cm of the surface found in step 1);
3. the median of the cluster's distance along the ray is the body surface; the joint centre
   lies behind it by the limb's radius (:data:`SURFACE_TO_CENTRE_M`, typical adult segment
   half-depths), so the point is placed that much further along the ray.
An ankle's depth is read a few pixels up its 2D shank (:func:`_depth_sample_pixels`) and
the point put on the ankle's own ray at that depth. The confidence is the 2D confidence
times the depth support (the share of the expected window pixels that made the cluster,
saturating at 30 %). A keypoint that finds no depth (beyond the depth camera's range or
image, no usable pixels) keeps its unit view ray and its 2D confidence (``rays``,
``ray_confidence``): the fuser can still use its direction.

A keypoint outside the colour image is dropped (missing, no ray). BlazePose places the
body parts it cannot see beyond the image's edge, with a visibility that stays above 0: on
a real photo cut above the feet, the real model's 15 knees and ankles below the image
(0.02-0.35 of the person's height out, median 0.13) were 0.10-0.28 of the height (median
0.17) from where it finds them in the whole photo, further than the edge is, with
visibilities 0.02-0.92 (median 0.36; session 18). For a 1.7 m person such a ray passes
29 cm from the joint at the median, up to 48 cm, and its visibility does not say which.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.camera import CameraRig
from pipeline.median import nanmedian

SURFACE_TO_CENTRE_M = np.array(
    [
        0.11,  # spine_base: front of the pelvis/abdomen to the spine's base
        0.10,  # spine_shoulder: upper chest to the point between the shoulders
        0.09,  # head: face to the head's centre
        0.05, 0.04, 0.03,  # left shoulder, elbow, wrist
        0.05, 0.04, 0.03,  # right shoulder, elbow, wrist
        0.08, 0.05, 0.045,  # left hip, knee, ankle
        0.08, 0.05, 0.045,  # right hip, knee, ankle
    ]
)  # fmt: skip
"""Distance from the visible body surface to the joint centre along the view ray (m): about
half the segment's depth for an average adult (thigh ~16 cm deep at the hip, knee ~10 cm,
upper arm ~9 cm, forearm ~7 cm, wrist ~5 cm, head ~19 cm, chest ~22 cm)."""

N_RAY_STEPS = 40
MIN_Z, MAX_Z = 0.5, 4.5
WINDOW = 6  # half-size of the depth window, pixels
RADIUS_M = 0.03
EDGE_STEP_M = 0.05
CLUSTER_M = 0.08
FULL_SUPPORT = 0.3
ANKLE_SAMPLE_UP_PX = 6.0  # colour pixels, about a 2D ankle's downward error at 4.5 m
_ANKLE_KNEE = ((11, 10), (14, 13))


@dataclass(frozen=True)
class Lifted:
    """Keypoints lifted to 3D, colour-camera frame."""

    positions: np.ndarray  # (J, 3) metres, NaN where no depth
    confidence: np.ndarray  # (J,) in [0, 1]
    rays: np.ndarray | None = None  # (J, 3) unit view rays of joints with a keypoint but no depth
    ray_confidence: np.ndarray | None = None  # (J,) their 2D confidence, 0 elsewhere


def register_depth_pixels(
    depth_m: np.ndarray, pixels: np.ndarray, rig: CameraRig
) -> tuple[np.ndarray, np.ndarray]:
    """Depth pixels (..., 2) with depths (...) in metres → colour pixels (..., 2) and the
    colour-camera points (..., 3): paper Eq. 3 (back-projection), Eq. 4 (extrinsic),
    Eq. 5 (projection). Pixels without depth (0 or NaN) give NaN."""
    depth_m = np.where(depth_m > 0, depth_m, np.nan)
    points = rig.depth_to_color(rig.depth.backproject(pixels, depth_m))
    return rig.color.project(points), points


def registered_depth(depth: np.ndarray, rig: CameraRig) -> np.ndarray:
    """The whole depth image (H, W) uint16 mm registered into the colour image: (Hc, Wc)
    float32 metres of colour-camera Z, NaN where no depth pixel lands (nearest wins)."""
    v, u = np.indices(depth.shape)
    pixels = np.stack([u, v], axis=-1).reshape(-1, 2)
    color_px, points = register_depth_pixels(depth.reshape(-1) / 1000.0, pixels, rig)
    ok = np.isfinite(color_px).all(axis=1)
    cu, cv = np.rint(color_px[ok]).astype(int).T
    z = points[ok, 2]
    inside = (cu >= 0) & (cu < rig.color.width) & (cv >= 0) & (cv < rig.color.height)
    flat = np.full(rig.color.width * rig.color.height, np.inf)
    np.minimum.at(flat, cv[inside] * rig.color.width + cu[inside], z[inside])
    flat[np.isinf(flat)] = np.nan
    return flat.reshape(rig.color.height, rig.color.width).astype(np.float32)


def _metres(depth_mm: np.ndarray) -> np.ndarray:
    """Depth pixels (uint16 mm) in float32 metres: only the ones read, not the whole image
    (~0.25 ms a frame)."""
    return depth_mm.astype(np.float32) / 1000.0


def _color_rays(pixels: np.ndarray, rig: CameraRig) -> np.ndarray:
    """(J, 3) colour-camera rays through the pixels, scaled to Z = 1."""
    return rig.color.backproject(pixels, np.ones(len(pixels)))


def _surface_along_rays(depth_mm: np.ndarray, rays: np.ndarray, rig: CameraRig) -> np.ndarray:
    """(J,) colour-frame Z where each ray first pierces the depth surface; NaN if never.

    The ray is walked from near to far; it pierces the surface at the first sample whose
    depth pixel reads nearer than the sample itself. Steps are uniform in 1/Z, which moves
    the sample by under one depth pixel along the epipolar line, so the pixel found is
    within a pixel of the true piercing point and its reading is the surface depth.
    """
    zs = 1.0 / np.linspace(1 / MIN_Z, 1 / MAX_Z, N_RAY_STEPS)  # near to far, uniform in 1/Z
    points = rays[:, None, :] * zs[None, :, None]  # (J, S, 3) colour frame
    in_depth = rig.color_to_depth(points)
    px = np.rint(rig.depth.project(in_depth))
    h, w = depth_mm.shape
    inside = (px[..., 0] >= 0) & (px[..., 0] < w) & (px[..., 1] >= 0) & (px[..., 1] < h)
    u = np.where(inside, px[..., 0], 0).astype(int)
    v = np.where(inside, px[..., 1], 0).astype(int)
    d = np.where(inside, _metres(depth_mm[v, u]), 0.0)
    behind = (d > 0) & (d < in_depth[..., 2] + 0.01)
    first = np.argmax(behind, axis=1)
    rows = np.arange(len(rays))
    found = behind[rows, first]
    scale = d[rows, first] / in_depth[rows, first, 2]
    return np.where(found, zs[first] * scale, np.nan)


def _depth_sample_pixels(pixels: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Where each keypoint's depth is read: its own pixel, but an ankle's a few pixels up
    its shank. Below the ankle the top of the foot slopes toward the camera, so an ankle
    keypoint that lands low reads the foot (13 cm too near at 4.5 m, where a 2D ankle sits
    ~8 px low) while one that lands high reads the shin, about as deep as the ankle."""
    sample = pixels.copy()
    for ankle, knee in _ANKLE_KNEE:
        if valid[ankle] and valid[knee]:
            up = pixels[knee] - pixels[ankle]
            length = np.linalg.norm(up)
            if length > 0:
                sample[ankle] += up * min(ANKLE_SAMPLE_UP_PX / length, 0.5)
    return sample


def lift_keypoints(
    pixels: np.ndarray, confidence: np.ndarray, depth: np.ndarray, rig: CameraRig
) -> Lifted:
    """Lift kinefit15 keypoints (15, 2) colour px with confidence (15,) through ``depth``
    (H, W) uint16 mm. Never raises on NaN input: such joints come back missing, as do
    keypoints outside the colour image (a 2D model's guess, see the module docstring)."""
    pixels = np.asarray(pixels, dtype=np.float64)
    confidence = np.asarray(confidence, dtype=np.float64)
    n = len(pixels)
    out = np.full((n, 3), np.nan)
    out_conf = np.zeros(n)
    valid = (confidence > 0) & np.isfinite(pixels).all(axis=1) & rig.color.contains(pixels)
    if depth is None or not valid.any():
        return Lifted(out, out_conf)
    idx = np.flatnonzero(valid)
    own_rays = _color_rays(pixels[idx], rig)
    all_rays = np.full((n, 3), np.nan)
    all_rays[idx] = own_rays / np.linalg.norm(own_rays, axis=1, keepdims=True)
    sample = _depth_sample_pixels(pixels, valid)[idx]
    rays = _color_rays(sample, rig)
    z0 = _surface_along_rays(depth, rays, rig)
    hit = np.isfinite(z0)
    idx, rays, own_rays, z0, sample = idx[hit], rays[hit], own_rays[hit], z0[hit], sample[hit]
    if idx.size == 0:
        ray_conf = np.where(valid, confidence, 0.0)
        return Lifted(out, out_conf, all_rays, ray_conf)

    # window around where the surface point falls in the depth image
    centre = np.rint(rig.depth.project(rig.color_to_depth(rays * z0[:, None]))).astype(int)
    offsets = np.arange(-WINDOW - 1, WINDOW + 2)
    h, w = depth.shape
    uu, vv = np.broadcast_arrays(
        np.clip(centre[:, 0, None, None] + offsets[None, None, :], 0, w - 1),
        np.clip(centre[:, 1, None, None] + offsets[None, :, None], 0, h - 1),
    )
    patch = _metres(depth[vv, uu])  # (J, 2W+3, 2W+3) with a one-pixel border for edge tests
    core = patch[:, 1:-1, 1:-1]
    steps = np.stack(
        [
            np.abs(core - patch[:, :-2, 1:-1]),
            np.abs(core - patch[:, 2:, 1:-1]),
            np.abs(core - patch[:, 1:-1, :-2]),
            np.abs(core - patch[:, 1:-1, 2:]),
        ]
    ).max(axis=0)
    usable = (core > 0) & (steps < EDGE_STEP_M) & (np.abs(core - z0[:, None, None]) < CLUSTER_M)
    win_px = np.stack([uu[:, 1:-1, 1:-1], vv[:, 1:-1, 1:-1]], axis=-1)
    color_px, points = register_depth_pixels(core, win_px, rig)
    radius_px = rig.color.fx * RADIUS_M / z0
    near = np.linalg.norm(color_px - sample[:, None, None, :], axis=-1) < radius_px[:, None, None]
    usable &= near
    ranges = np.where(usable, np.linalg.norm(points, axis=-1), np.nan)
    count = usable.sum(axis=(1, 2))
    expected = np.pi * (rig.depth.fx * RADIUS_M / z0) ** 2
    support = np.clip(count / np.maximum(expected, 1.0) / FULL_SUPPORT, 0.0, 1.0)
    good = count > 0
    surface = np.full(len(idx), np.nan)
    surface[good] = nanmedian(ranges[good].reshape(good.sum(), -1), axis=1)
    # on the keypoint's own ray at the depth (colour Z) read where it was sampled
    surface *= np.linalg.norm(own_rays, axis=1) / np.linalg.norm(rays, axis=1)
    lifted = all_rays[idx] * (surface + SURFACE_TO_CENTRE_M[idx])[:, None]
    out[idx[good]] = lifted[good]
    out_conf[idx[good]] = confidence[idx[good]] * support[good]
    # a keypoint without depth (beyond the depth camera's range or image, a surface it
    # cannot read) still fixes its joint's direction from the camera
    ray_conf = np.where(valid & (out_conf <= 0), confidence, 0.0)
    return Lifted(out, out_conf, np.where(ray_conf[:, None] > 0, all_rays, np.nan), ray_conf)


# Where Kinect-style spine points sit relative to the midpoints a 2D model can see, in the
# body frame (left, up, forward), metres for an adult: SpineBase 3.2 cm behind the hip
# joints' midpoint, SpineShoulder 2.5 cm above and 1.5 cm behind the shoulders' midpoint
# (measured on the KIMORE and UI-PRMD Kinect data in ../shared/data).
SPINE_BASE_FROM_HIPS = np.array([0.0, 0.0, -0.032])
SPINE_SHOULDER_FROM_SHOULDERS = np.array([0.0, 0.025, -0.015])
_HIPS, _SHOULDERS = (9, 12), (3, 6)


def kinect_style_spine(
    positions: np.ndarray, confidence: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Replace the lifted spine base and spine shoulder (a 2D model's mid-hips and
    mid-shoulders, lifted at the belly and the sternum) by Kinect-style points built from
    the lifted hips and shoulders, so both sources name the same anatomical points."""
    positions, confidence = positions.copy(), confidence.copy()
    hips, shoulders = positions[list(_HIPS)], positions[list(_SHOULDERS)]
    if not (np.isfinite(hips).all() and np.isfinite(shoulders).all()):
        return positions, confidence
    left = hips[0] - hips[1]
    up = shoulders.mean(axis=0) - hips.mean(axis=0)
    left /= np.linalg.norm(left) + 1e-12
    up -= left * (left @ up)
    up /= np.linalg.norm(up) + 1e-12
    frame = np.stack([left, up, np.cross(left, up)], axis=1)
    positions[0] = hips.mean(axis=0) + frame @ SPINE_BASE_FROM_HIPS
    positions[1] = shoulders.mean(axis=0) + frame @ SPINE_SHOULDER_FROM_SHOULDERS
    confidence[0] = confidence[list(_HIPS)].min()
    confidence[1] = confidence[list(_SHOULDERS)].min()
    return positions, confidence
