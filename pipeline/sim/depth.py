"""The simulator's Kinect v2 depth image: capsules, a floor and a wall, rendered with sensor noise.

INPUT: the virtual person as N capsules (segment end points ``a``, ``b`` (N, 3) and radii
(N,), metres, depth-camera space), the depth camera's ``Intrinsics``, a static ``Scene``
(floor plane and back wall), a ``numpy.random.Generator`` and a ``DepthNoise`` model.
OUTPUT: the (H, W) ``uint16`` image a Kinect v2 delivers, millimetres of Z along the optical
axis, 0 where the sensor has no reading; ``render_ideal`` also gives the noise-free depth,
what each pixel sees (capsule index, floor, wall) and the cosine of the incidence angle.

Method. ``render_ideal`` ray-casts every pixel centre analytically. A pixel's ray is
``t·d`` with ``d = ((u − cx)/fx, −(v − cy)/fy, 1)`` (``Intrinsics.pixel_rays``), so the ray
parameter ``t`` *is* the depth Z. A capsule (the points within ``r`` of segment AB) is hit
first on its cylinder wall or on one of its two sphere caps: Inigo Quilez's ray–capsule
intersection (https://iquilezles.org/articles/intersectors/, shadertoy Xt3SzX), rewritten
for an unnormalised ray from the camera centre, taking the nearest of the three candidate
roots (robust where the ray runs along the axis, where the cylinder term degenerates). Only
the pixels inside the capsule's projected bounding box are evaluated (the box of the two
end spheres' exact projected extents; a capsule is the convex hull of its end spheres and
so is its image); a z-buffer keeps the nearest hit. Every dot product with ``d`` is the sum
of a column term and a row term (``d``'s X depends only on u, its Y only on v), so each
costs one broadcast add. The floor (plane Y = ``floor_y``, normal +Y) and the wall (plane
Z = ``wall_z``, normal −Z) are closed-form per pixel and cached per (intrinsics, scene).
The surface normal at the hit gives the incidence cosine.

``apply_noise`` then turns the ideal depth into what the sensor reports, in this order:
silhouette edges (a depth step larger than ``edge_jump_m`` to a neighbour) give no reading
or a flying pixel, a depth drawn uniformly between the nearest and farthest depth around
it (time-of-flight mixed pixels: the pixel integrates light from the foreground and the
background, https://pmdtec.com/picofamily/ufaqs/flying-pixel/; Sarbolandi et al., "Kinect
range sensing: structured-light versus time-of-flight Kinect", CVIU 2015); surfaces seen at
more than ``max_incidence_deg`` and depths outside ``[min_range_m, max_range_m]`` give
none; the rest get Gaussian axial noise with the standard deviation of Fankhauser et al.
(below); a random fraction ``dropout_prob`` of the readings is lost (dark or shiny
surfaces); the result is rounded to whole millimetres (the Kinect v2 depth unit). Edges are
found from the second difference of depth along rows and columns: a step makes it as large
as the step, while a smooth slanted surface (the floor several metres away, whose
neighbouring pixels differ by more than 5 cm) keeps it near zero.

Axial noise (Fankhauser, Bloesch, Rodriguez, Kaestner, Hutter, Siegwart, "Kinect v2 for
mobile robot navigation: evaluation and modeling", ICAR 2015, as quoted in
../shared/SENSORS.md)::

    σz [mm] = 1.5 − 0.5·z + 0.3·z² + 0.1·z^1.5·θ² / (π/2 − θ)²,   z in metres,

θ the angle between the surface normal and the ray: 1.3 mm at 1 m, 1.7 mm at 2 m, 4.3 mm
at 4 m facing the sensor. Left out: lateral noise (the paper's ≈ 1.6 is quoted without a
verified unit, ../shared/SENSORS.md), temperature drift and multipath (Corti et al., RAS
2016: millimetres to tens of millimetres, not modelled), and any correlation of noise
between neighbouring pixels or frames.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import NamedTuple

import numpy as np

from pipeline.camera import Intrinsics
from pipeline.sim.depth_kernels import capsule_constants, draw_capsules, sensor_masks

LABEL_FLOOR = -1
LABEL_WALL = -2
LABEL_NOTHING = -3

NEAR_CLIP_M = 0.05  # capsules reaching nearer than this (or behind the camera) are skipped
_FAR = np.float32(1e4)  # stands in for "nothing hit" (inf) in edge detection, metres
_MM_PER_M = 1000.0


@dataclass(frozen=True)
class Scene:
    """Static background: a floor plane and a back wall, in depth-camera space (metres).

    ``floor_y`` is the camera-space Y of the floor plane (a sensor about 0.8 m above the
    floor, as on a TV stand: Kinefit's assumption, not a measured set-up); ``wall_z`` the Z
    of the back wall plane, by default beyond the sensor's range so the wall reads as 0.
    ``wall_z = inf`` removes the wall (pixels above the horizon then see nothing).
    """

    floor_y: float = -0.8
    wall_z: float = 5.5

    def __post_init__(self) -> None:
        if not self.wall_z > 0:
            raise ValueError(f"wall_z must be > 0 (in front of the sensor), got {self.wall_z}")


@dataclass(frozen=True)
class DepthNoise:
    """Kinect v2 depth error model.

    Attributes
    ----------
    min_range_m, max_range_m : float
        Depths outside this interval give no reading. 0.5–4.5 m is the Kinect v2's stated
        operating range (../shared/SENSORS.md).
    edge_jump_m : float
        A depth step to a neighbouring pixel larger than this marks both pixels as a
        silhouette edge. Kinefit's choice, not measured: larger than any step on a body's
        own smooth surface, smaller than the gap between a limb and the torso behind it.
    edge_drop_prob : float
        Share of edge pixels with no reading; the rest become flying pixels, depth drawn
        uniformly between the nearest and the farthest of the pixel and its 4 neighbours.
        Kinefit's choice, not measured: the literature reports both effects at ToF
        silhouettes (Sarbolandi et al. CVIU 2015) without a ratio we could cite.
    dropout_prob : float
        Probability that any other reading is lost (dark or shiny surfaces,
        ../shared/SENSORS.md). Kinefit's choice, not measured; real losses cluster on
        materials (hair, black clothes), which this uniform model does not.
    max_incidence_deg : float
        Surfaces seen more obliquely than this give no reading. Kinefit's choice, not
        measured; Fankhauser et al.'s σz grows without bound as θ → 90°. In (0, 90).
    axial_mm : tuple of float
        (c0, c1, c2) of σz = c0 + c1·z + c2·z² [mm, z in m] for a facing surface:
        (1.5, −0.5, 0.3), Fankhauser et al. ICAR 2015 via ../shared/SENSORS.md.
    axial_angle_mm : float
        c3 of the incidence term c3·z^1.5·θ²/(π/2 − θ)² [mm]: 0.1, same source.
    """

    min_range_m: float = 0.5
    max_range_m: float = 4.5
    edge_jump_m: float = 0.05
    edge_drop_prob: float = 0.6
    dropout_prob: float = 0.002
    max_incidence_deg: float = 80.0
    axial_mm: tuple[float, float, float] = (1.5, -0.5, 0.3)
    axial_angle_mm: float = 0.1

    def __post_init__(self) -> None:
        if not 0 <= self.min_range_m < self.max_range_m:
            raise ValueError(
                f"need 0 <= min_range_m < max_range_m, got {self.min_range_m}, {self.max_range_m}"
            )
        if not 0 < self.max_incidence_deg < 90:
            raise ValueError(f"max_incidence_deg must be in (0, 90), got {self.max_incidence_deg}")
        for name in ("edge_drop_prob", "dropout_prob"):
            if not 0 <= getattr(self, name) <= 1:
                raise ValueError(f"{name} must be in [0, 1], got {getattr(self, name)}")

    def sigma_mm(self, z: np.ndarray, theta: np.ndarray) -> np.ndarray:
        """Axial standard deviation σz [mm] at depth ``z`` [m] and incidence ``theta`` [rad].

        Fankhauser et al. ICAR 2015; ``z`` and ``theta`` broadcast, θ < π/2.
        """
        c0, c1, c2 = self.axial_mm
        ratio = theta / (np.float32(np.pi / 2) - theta)
        return c0 + z * (c1 + c2 * z) + self.axial_angle_mm * z * np.sqrt(z) * ratio * ratio


class _Background(NamedTuple):
    """Per-(intrinsics, scene) constants, read-only."""

    ray_x: np.ndarray  # (W,) float32, X of the Z = 1 ray through each column
    ray_y: np.ndarray  # (H,) float32, Y of the Z = 1 ray through each row
    ray_dd: np.ndarray  # (H, W) float32, |d|² of the Z = 1 ray
    ray_inv_norm: np.ndarray  # (H, W) float32, 1/|d|
    depth: np.ndarray  # (H, W) float32, floor/wall depth, inf where neither is hit
    label: np.ndarray  # (H, W) int16, LABEL_FLOOR / LABEL_WALL / LABEL_NOTHING
    cos_incidence: np.ndarray  # (H, W) float32


@lru_cache(maxsize=8)
def _background(intr: Intrinsics, scene: Scene) -> _Background:
    rays = intr.pixel_rays()  # (H, W, 3), Z = 1
    x, y = rays[0, :, 0], rays[:, 0, 1]
    dd = 1.0 + x[None, :] ** 2 + y[:, None] ** 2
    inv_norm = 1.0 / np.sqrt(dd)
    with np.errstate(divide="ignore"):
        t_floor = scene.floor_y / y  # the Z at which the ray meets Y = floor_y
    floor_hit = np.broadcast_to((t_floor > 0)[:, None], dd.shape)
    t_floor = np.broadcast_to(t_floor[:, None], dd.shape)
    floor = floor_hit & (t_floor < scene.wall_z)
    depth = np.where(floor, t_floor, scene.wall_z)
    no_floor = LABEL_WALL if math.isfinite(scene.wall_z) else LABEL_NOTHING
    label = np.where(floor, LABEL_FLOOR, no_floor)
    # floor normal (0, 1, 0): cos = |d_y|/|d|; wall normal (0, 0, −1): cos = d_z/|d| = 1/|d|
    cos = np.where(floor, np.abs(y)[:, None] * inv_norm, inv_norm)
    arrays = _Background(
        x.astype(np.float32),
        y.astype(np.float32),
        dd.astype(np.float32),
        inv_norm.astype(np.float32),
        depth.astype(np.float32),
        label.astype(np.int16),
        cos.astype(np.float32),
    )
    for array in arrays:
        array.flags.writeable = False
    return arrays


def _sphere_box(
    centres: np.ndarray, radius: np.ndarray, f: float, c: float, axis: int
) -> tuple[np.ndarray, np.ndarray]:
    """Exact image extent of spheres along one image axis (pixels), centres' Z > radius.

    The extreme rays lie in the planes X = k·Z (or Y = k·Z) tangent to the sphere, whose
    slopes solve (x − k·z)² = r²·(1 + k²).
    """
    p, z = centres[:, axis], centres[:, 2]
    root = radius * np.sqrt(p * p + z * z - radius * radius)
    denom = z * z - radius * radius
    k_lo, k_hi = (p * z - root) / denom, (p * z + root) / denom
    if axis == 0:  # u = cx + fx·X/Z
        return c + f * k_lo, c + f * k_hi
    return c - f * k_hi, c - f * k_lo  # v = cy − fy·Y/Z


def _check_capsules(a: np.ndarray, b: np.ndarray, radius: np.ndarray) -> tuple[np.ndarray, ...]:
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    radius = np.asarray(radius, dtype=np.float64)
    n = len(radius) if radius.ndim == 1 else -1
    if a.shape != (n, 3) or b.shape != (n, 3) or radius.ndim != 1:
        raise ValueError(
            f"capsules need a, b of shape (N, 3) and radius (N,), got a {a.shape}, "
            f"b {b.shape}, radius {radius.shape}"
        )
    if n > np.iinfo(np.int16).max:
        raise ValueError(f"at most {np.iinfo(np.int16).max} capsules fit the int16 label, got {n}")
    return a, b, radius


def render_ideal(
    a: np.ndarray, b: np.ndarray, radius: np.ndarray, intr: Intrinsics, scene: Scene
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Noise-free render of capsules in front of the scene's floor and wall.

    Parameters
    ----------
    a, b : (N, 3) float
        Capsule end points, metres, depth-camera space.
    radius : (N,) float
        Capsule radii, metres. Rows with any NaN, or a radius ≤ 0, are skipped; so are
        capsules that reach nearer than ``NEAR_CLIP_M`` (5 cm) to the camera plane.
    intr : Intrinsics
        The depth camera.
    scene : Scene
        Floor and wall.

    Returns
    -------
    depth : (H, W) float32
        Metres, Z along the optical axis (not the ray length); inf where nothing is hit.
    label : (H, W) int16
        Capsule index 0..N−1, −1 floor, −2 wall, −3 nothing.
    cos_incidence : (H, W) float32
        Cosine of the angle between the surface normal and the ray, 1 = facing.
    """
    a, b, radius = _check_capsules(a, b, radius)
    bg = _background(intr, scene)
    depth, label, cos = bg.depth.copy(), bg.label.copy(), bg.cos_incidence.copy()

    near = np.minimum(a[:, 2], b[:, 2]) - radius
    keep = np.flatnonzero(
        np.isfinite(a).all(axis=1)
        & np.isfinite(b).all(axis=1)
        & (radius > 0)
        & (near > NEAR_CLIP_M)
    )
    if keep.size == 0:
        return depth, label, cos
    r = radius[keep]
    u_lo = np.empty((2, keep.size))
    u_hi, v_lo, v_hi = np.empty_like(u_lo), np.empty_like(u_lo), np.empty_like(u_lo)
    for i, end in enumerate((a[keep], b[keep])):
        u_lo[i], u_hi[i] = _sphere_box(end, r, intr.fx, intr.cx, axis=0)
        v_lo[i], v_hi[i] = _sphere_box(end, r, intr.fy, intr.cy, axis=1)
    # pixel centres sit at integer (u, v); the box rounds outwards
    u0 = np.maximum(np.floor(u_lo.min(axis=0)), 0).astype(int)
    u1 = np.minimum(np.ceil(u_hi.max(axis=0)) + 1, intr.width).astype(int)
    v0 = np.maximum(np.floor(v_lo.min(axis=0)), 0).astype(int)
    v1 = np.minimum(np.ceil(v_hi.max(axis=0)) + 1, intr.height).astype(int)

    inside = (u0 < u1) & (v0 < v1)  # else outside the image
    constants = [capsule_constants(a[i], b[i], r[j]) for j, i in enumerate(keep) if inside[j]]
    if constants:
        boxes = np.stack([v0, v1, u0, u1], axis=1)[inside]
        labels = keep[inside].astype(np.int16)
        rays = (bg.ray_x, bg.ray_y, bg.ray_dd, bg.ray_inv_norm)
        draw_capsules(np.stack(constants), labels, boxes, *rays, depth, label, cos)
    return depth, label, cos


def apply_noise(
    depth: np.ndarray,
    cos_incidence: np.ndarray,
    rng: np.random.Generator,
    noise: DepthNoise = DepthNoise(),
) -> np.ndarray:
    """The ideal depth as a Kinect v2 reports it.

    Parameters
    ----------
    depth : (H, W) float
        Ideal depth Z, metres, inf where nothing is hit (``render_ideal``).
    cos_incidence : (H, W) float
        Cosine of the incidence angle per pixel.
    rng : numpy.random.Generator
        The only source of randomness: the same seed gives the same image.
    noise : DepthNoise
        The error model.

    Returns
    -------
    (H, W) uint16
        Millimetres, 0 = no reading: silhouette edges dropped or turned into flying
        pixels, grazing and out-of-range pixels 0, Gaussian axial noise, random dropout,
        rounded to the millimetre.
    """
    depth = np.asarray(depth, dtype=np.float32)
    cos_incidence = np.asarray(cos_incidence, dtype=np.float32)
    if depth.ndim != 2 or cos_incidence.shape != depth.shape:
        raise ValueError(
            f"depth and cos_incidence must be the same (H, W), got {depth.shape}, "
            f"{cos_incidence.shape}"
        )
    cos_min = np.float32(math.cos(math.radians(noise.max_incidence_deg)))
    ranges = np.float32(noise.min_range_m), np.float32(noise.max_range_m)
    jump = np.float32(noise.edge_jump_m)
    idx, edges, lo, hi = sensor_masks(depth, cos_incidence, _FAR, jump, *ranges, cos_min)
    z = depth.ravel()[idx]
    theta = np.arccos(np.minimum(cos_incidence.ravel()[idx], 1))
    sigma_m = noise.sigma_mm(z, theta) / np.float32(_MM_PER_M)
    z += sigma_m * rng.standard_normal(idx.size, dtype=np.float32)

    flying_idx, flying_z = _flying_pixels(edges, lo, hi, rng, noise)
    idx = np.concatenate([idx, flying_idx])
    z = np.concatenate([z, flying_z])
    lost = rng.choice(idx.size, size=rng.binomial(idx.size, noise.dropout_prob), replace=False)
    z[lost] = 0  # rounds to the 0 of "no reading"

    out = np.zeros(depth.size, dtype=np.uint16)
    out[idx] = np.rint(z * _MM_PER_M)
    return out.reshape(depth.shape)


def _flying_pixels(
    edges: np.ndarray, lo: np.ndarray, hi: np.ndarray, rng: np.random.Generator, noise: DepthNoise
) -> tuple[np.ndarray, np.ndarray]:
    """Edge pixels that keep a reading: flat indices and depths (metres, in range).

    A kept edge pixel (probability 1 − ``edge_drop_prob``) reads a depth uniform between
    ``lo`` and ``hi``, the least and the greatest depth of itself and its 4 neighbours, as a
    mixed pixel does.
    """
    kept = rng.random(edges.size) >= noise.edge_drop_prob
    edges, lo, hi = edges[kept], lo[kept], hi[kept]
    z = lo + (hi - lo) * rng.random(edges.size, dtype=np.float32)
    in_range = (z >= noise.min_range_m) & (z <= noise.max_range_m)
    return edges[in_range], z[in_range]


def render_depth(
    a: np.ndarray,
    b: np.ndarray,
    radius: np.ndarray,
    intr: Intrinsics,
    scene: Scene,
    rng: np.random.Generator,
    noise: DepthNoise = DepthNoise(),
) -> np.ndarray:
    """``render_ideal`` then ``apply_noise``: the (H, W) uint16 depth image, millimetres."""
    depth, _, cos_incidence = render_ideal(a, b, radius, intr, scene)
    return apply_noise(depth, cos_incidence, rng, noise)


def warm_up() -> None:
    """Compile (or load from numba's cache) the kernels on a tiny image, so that neither a
    session's first frame nor the first test pays it (~2 s after an install)."""
    tiny = Intrinsics(8, 8, 8.0, 8.0, 3.5, 3.5)
    a, b = np.array([[0.0, 0.0, 2.0]]), np.array([[0.0, 0.1, 2.0]])
    render_depth(a, b, np.array([0.1]), tiny, Scene(), np.random.default_rng(0))
