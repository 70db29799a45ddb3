"""The simulated Kinect v2 depth image: geometry against closed forms, noise against its model."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipeline.camera import KINECT_V2_DEPTH as K
from pipeline.sim.depth import (
    LABEL_FLOOR,
    LABEL_NOTHING,
    LABEL_WALL,
    DepthNoise,
    Scene,
    apply_noise,
    render_depth,
    render_ideal,
)

EMPTY = Scene(floor_y=-100.0, wall_z=math.inf)  # neither floor nor wall in view
NO_DROPOUT = DepthNoise(dropout_prob=0.0)


def capsule(a, b, r):
    return np.array([a], dtype=float), np.array([b], dtype=float), np.array([r], dtype=float)


def background(scene: Scene) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """render_ideal of the scene alone."""
    return render_ideal(np.empty((0, 3)), np.empty((0, 3)), np.empty(0), K, scene)


def ray(u: float, v: float) -> np.ndarray:
    """The Z = 1 ray through pixel (u, v)."""
    return K.backproject(np.array([u, v], dtype=float), 1.0)


def segment_distance(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ba = b - a
    h = np.clip((points - a) @ ba / (ba @ ba), 0, 1)
    return np.linalg.norm(points - a - h[:, None] * ba, axis=1)


def ray_segment_distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(H, W) distance from each pixel's ray (a line through the camera) to segment ab.

    Along the segment, a + h·(b − a), the squared distance to the line is a quadratic in h.
    """
    rays = K.pixel_rays()
    rays /= np.linalg.norm(rays, axis=-1, keepdims=True)
    ba = b - a
    au, bau = rays @ a, rays @ ba
    c0, c1, c2 = a @ a - au**2, a @ ba - au * bau, ba @ ba - bau**2
    h = np.clip(-c1 / np.maximum(c2, 1e-12), 0, 1)
    return np.sqrt(np.maximum(c0 + 2 * h * c1 + h * h * c2, 0))


def dilate(mask: np.ndarray) -> np.ndarray:
    out = mask.copy()
    out[1:] |= mask[:-1]
    out[:-1] |= mask[1:]
    out[:, 1:] |= mask[:, :-1]
    out[:, :-1] |= mask[:, 1:]
    return out


def erode(mask: np.ndarray) -> np.ndarray:
    return ~dilate(~mask)


def test_facing_capsule_depth_at_its_axis_is_distance_minus_radius():
    u, v, z_axis, r = 300, 150, 2.5, 0.1
    d = ray(u, v)
    centre = z_axis * d
    along = np.cross(d, [1.0, 0, 0])  # perpendicular to the ray
    along /= np.linalg.norm(along)
    depth, label, cos = render_ideal(
        *capsule(centre - 0.3 * along, centre + 0.3 * along, r), K, EMPTY
    )
    expected = (np.linalg.norm(centre) - r) / np.linalg.norm(d)  # ray length → Z
    assert depth[v, u] == pytest.approx(expected, abs=1e-5)
    assert label[v, u] == 0
    assert cos[v, u] == pytest.approx(1.0, abs=1e-4)


@pytest.mark.parametrize(("z", "r"), [(1.5, 0.05), (3.0, 0.15), (4.0, 0.04)])
def test_silhouette_width_is_two_r_fx_over_z(z, r):
    a, b, radius = capsule([0, -0.4, z], [0, 0.4, z], r)
    _, label, _ = render_ideal(a, b, radius, K, EMPTY)
    row = round(K.cy)
    assert abs((label[row] == 0).sum() - 2 * r * K.fx / z) <= 1.5


def test_capsule_along_the_optical_axis_shows_its_near_cap():
    depth, label, _ = render_ideal(*capsule([0, 0, 2.0], [0, 0, 2.6], 0.1), K, EMPTY)
    u, v = round(K.cx), round(K.cy)
    assert depth[v, u] == pytest.approx(1.9, abs=1e-3)
    assert abs((label[v] == 0).sum() - 2 * 0.1 * K.fx / 2.0) <= 1.5  # the near cap's disc


def test_hits_lie_on_the_capsule_surface_and_are_the_first_hit():
    rng = np.random.default_rng(7)
    for _ in range(10):
        centre = np.array([rng.uniform(-0.5, 0.5), rng.uniform(-0.4, 0.4), rng.uniform(1, 4)])
        axis = rng.normal(size=3)
        axis *= rng.uniform(0, 0.4) / np.linalg.norm(axis)
        a, b, r = centre - axis, centre + axis, rng.uniform(0.03, 0.2)
        depth, label, cos = render_ideal(*capsule(a, b, r), K, EMPTY)
        v, u = np.nonzero((label == 0) & (cos > 0.2))
        points = K.backproject(np.stack([u, v], axis=-1), depth[v, u].astype(float))
        np.testing.assert_allclose(segment_distance(points, a, b), r, atol=3e-4)
        unit = points / np.linalg.norm(points, axis=1, keepdims=True)
        assert (segment_distance(points - 2e-3 * unit, a, b) > r).all()  # entering, not leaving
        # and every pixel whose ray passes inside the capsule is labelled
        inside = ray_segment_distance(a, b) < 0.99 * r
        assert inside.sum() > 50 and (label[inside] == 0).all()


def test_floor_pixels_lie_on_the_floor_plane_and_wall_pixels_on_the_wall():
    scene = Scene(floor_y=-0.8, wall_z=4.0)
    depth, label, cos = background(scene)
    v, u = np.nonzero(label == LABEL_FLOOR)
    assert v.size > 10_000 and (v > K.cy).all()
    points = K.backproject(np.stack([u, v], axis=-1), depth[v, u].astype(float))
    np.testing.assert_allclose(points[:, 1], scene.floor_y, rtol=1e-5)
    assert (points[:, 2] <= scene.wall_z + 1e-5).all()
    np.testing.assert_allclose(cos[v, u], 0.8 / np.linalg.norm(points, axis=1), rtol=1e-5)
    wall = label == LABEL_WALL
    assert wall.sum() + v.size == K.width * K.height
    np.testing.assert_array_equal(depth[wall], np.float32(scene.wall_z))


def test_labels_nearest_capsule_floor_wall_and_nothing():
    a = np.array([[0.0, -0.2, 2.0], [-0.3, 0.0, 3.0], [np.nan, 0, 0]])
    b = np.array([[0.0, 0.2, 2.0], [0.5, 0.0, 3.0], [1.0, 1.0, 1.0]])
    radius = np.array([0.1, 0.1, 0.1])
    depth, label, _ = render_ideal(a, b, radius, K, Scene(floor_y=-0.8, wall_z=math.inf))
    pixels = K.project(np.array([[0.0, 0.0, 2.0], [0.4, 0.0, 3.0], [0, 1.0, 2.0]]))
    (u0, u1, u2), (v0, v1, v2) = pixels.round().astype(int).T
    assert label[v0, u0] == 0  # capsule 0 hides capsule 1 where they overlap
    assert depth[v0, u0] == pytest.approx(1.9, abs=1e-3)
    assert label[v1, u1] == 1
    assert label[v2, u2] == LABEL_NOTHING  # above the horizon, no wall
    assert depth[v2, u2] == np.inf
    assert label[-1, 0] == LABEL_FLOOR
    assert set(np.unique(label)) == {0, 1, LABEL_FLOOR, LABEL_NOTHING}


def test_nan_and_near_capsules_are_skipped():
    a = np.array([[0.0, -0.2, 2.0], [np.nan, 0, 2], [0, 0, 0.06], [0, 0, -1], [0, 0, -1]])
    b = np.array([[0.0, 0.2, 2.0], [0, 0, 2.0], [0, 0.1, 0.06], [0, 0, -2], [0.1, 0, 2]])
    radius = np.array([0.1, 0.1, 0.02, 0.1, 0.05])  # NaN; too near; behind; straddling
    depth, label, _ = render_ideal(a, b, radius, K, Scene())
    alone, alone_label, _ = render_ideal(a[:1], b[:1], radius[:1], K, Scene())
    np.testing.assert_array_equal(depth, alone)
    np.testing.assert_array_equal(label, alone_label)


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match=r"\(N, 3\)"):
        render_ideal(np.zeros((2, 3)), np.zeros((2, 3)), np.ones(3), K, Scene())
    with pytest.raises(ValueError, match="wall_z"):
        Scene(wall_z=-1.0)
    with pytest.raises(ValueError, match="max_incidence_deg"):
        DepthNoise(max_incidence_deg=90.0)
    with pytest.raises(ValueError, match="dropout_prob"):
        DepthNoise(dropout_prob=1.5)


@pytest.mark.parametrize("z", [1.0, 2.0, 4.0])
def test_axial_noise_on_a_facing_wall_matches_fankhauser(z):
    depth, _, cos = background(Scene(floor_y=-100.0, wall_z=z))
    image = apply_noise(depth, cos, np.random.default_rng(1))
    patch = (slice(160, 260), slice(200, 300))  # within 11° of the axis
    mm = image[patch].astype(float)
    mm = mm[mm > 0]
    sigma = 1.5 - 0.5 * z + 0.3 * z**2  # Fankhauser et al., facing
    measured = np.sqrt(mm.var() - 1 / 12)  # remove the variance of rounding to 1 mm
    assert measured == pytest.approx(sigma, rel=0.15)
    assert abs(mm.mean() - 1000 * z) < 0.2


def test_axial_noise_on_the_slanted_floor_follows_the_incidence_term():
    scene = Scene(floor_y=-0.8, wall_z=math.inf)
    depth, label, cos = background(scene)
    noise = DepthNoise()
    image = apply_noise(depth, cos, np.random.default_rng(2), noise)
    read = (label == LABEL_FLOOR) & (image > 0)
    theta = np.arccos(cos[read].astype(float))
    z = depth[read].astype(float)
    sigma = 1.5 - 0.5 * z + 0.3 * z**2 + 0.1 * z**1.5 * theta**2 / (np.pi / 2 - theta) ** 2
    assert (sigma > 5).mean() > 0.2  # the incidence term matters over much of the floor
    residual = (image[read] - 1000 * z) / np.sqrt(sigma**2 + 1 / 12)
    assert residual.std() == pytest.approx(1.0, rel=0.15)
    grazing = (label == LABEL_FLOOR) & (cos < math.cos(math.radians(noise.max_incidence_deg)))
    assert grazing.any() and (image[grazing] == 0).all()


def test_silhouette_edges_lose_pixels_and_the_interior_does_not():
    a, b, radius = capsule([0, -0.5, 2.0], [0, 0.5, 2.0], 0.15)
    scene = Scene(floor_y=-100.0, wall_z=3.0)
    depth, label, cos = render_ideal(a, b, radius, K, scene)
    image = apply_noise(depth, cos, np.random.default_rng(3), NO_DROPOUT)
    body = label == 0
    ring = dilate(body) & ~erode(body)  # the pixels on both sides of the silhouette
    interior = erode(erode(body)) & (cos > math.cos(math.radians(80)))
    assert interior.sum() > 1000 and (image[interior] > 0).all()
    off_ring = ~ring & (label == LABEL_WALL)
    assert (image[off_ring] > 0).all()
    assert (np.abs(image[off_ring] - 3000.0) < 30).all()  # flying pixels stay at the edge
    zero_share = (image[ring] == 0).mean()
    assert 0.5 < zero_share < 0.7  # DepthNoise.edge_drop_prob = 0.6
    flying = ring & (image > 2100) & (image < 2900)
    assert flying.sum() > 20  # between the capsule (1.85–2 m) and the wall (3 m)


def test_out_of_range_pixels_are_zero():
    for z in (0.45, 4.6):
        depth, _, cos = background(Scene(floor_y=-100.0, wall_z=z))
        assert (apply_noise(depth, cos, np.random.default_rng(0)) == 0).all()
    a, b, radius = capsule([0, -0.3, 4.8], [0, 0.3, 4.8], 0.15)
    far = render_depth(a, b, radius, K, EMPTY, np.random.default_rng(0))
    assert (far == 0).all()


def test_same_seed_same_image_and_the_sensor_format():
    a, b, radius = capsule([0, -0.5, 2.5], [0.2, 0.5, 2.3], 0.12)
    first = render_depth(a, b, radius, K, Scene(), np.random.default_rng(42))
    again = render_depth(a, b, radius, K, Scene(), np.random.default_rng(42))
    other = render_depth(a, b, radius, K, Scene(), np.random.default_rng(43))
    assert first.dtype == np.uint16 and first.shape == (424, 512)
    np.testing.assert_array_equal(first, again)
    assert (first != other).any()


def test_random_dropout_rate():
    depth, _, cos = background(Scene(floor_y=-100.0, wall_z=2.0))
    image = apply_noise(depth, cos, np.random.default_rng(5), DepthNoise(dropout_prob=0.01))
    assert (image == 0).mean() == pytest.approx(0.01, rel=0.15)
