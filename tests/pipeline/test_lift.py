"""Lifting 2D keypoints through the depth image (paper Eq. 3-5)."""

import numpy as np
import pytest

from pipeline.camera import CameraRig
from pipeline.lift import SURFACE_TO_CENTRE_M, lift_keypoints, registered_depth
from pipeline.sim.motion import SessionSpec
from pipeline.sim.session import SimulatedSession
from pipeline.skeleton import COCO18

RIG = CameraRig()


def _plane(z_m: float) -> np.ndarray:
    return np.full((RIG.depth.height, RIG.depth.width), round(z_m * 1000), dtype=np.uint16)


def _pixels_on_plane(z_m: float, n: int = 15) -> np.ndarray:
    rng = np.random.default_rng(0)
    points = np.stack(
        [rng.uniform(-0.5, 0.5, n), rng.uniform(-0.5, 0.5, n), np.full(n, z_m)], axis=1
    )
    return RIG.color.project(RIG.depth_to_color(points))


@pytest.mark.parametrize("z", [1.2, 2.5, 4.0])
def test_a_plane_lifts_to_the_plane_plus_the_centre_offset(z):
    pixels = _pixels_on_plane(z)
    lifted = lift_keypoints(pixels, np.ones(15), _plane(z), RIG)
    in_depth = RIG.color_to_depth(lifted.positions)
    surface_range = np.linalg.norm(lifted.positions, axis=1) - SURFACE_TO_CENTRE_M
    unit = lifted.positions / np.linalg.norm(lifted.positions, axis=1, keepdims=True)
    surface = RIG.color_to_depth(unit * surface_range[:, None])
    np.testing.assert_allclose(surface[:, 2], z, atol=0.003)
    assert (in_depth[:, 2] > z).all()
    np.testing.assert_allclose(lifted.confidence, 1.0)
    # the point lies on the keypoint's colour ray (Eq. 5 back again)
    np.testing.assert_allclose(RIG.color.project(lifted.positions), pixels, atol=1e-6)


def test_missing_depth_and_missing_keypoints_give_nan_and_zero_confidence():
    pixels = _pixels_on_plane(2.0)
    depth = _plane(2.0)
    depth[:, : RIG.depth.width // 2] = 0  # no readings on the left half
    conf = np.ones(15)
    conf[3] = 0.0
    pixels[4] = np.nan
    lifted = lift_keypoints(pixels, conf, depth, RIG)
    gone = lifted.confidence == 0
    assert gone[3] and gone[4] and np.isnan(lifted.positions[gone]).all()
    dark = RIG.depth.project(RIG.color_to_depth(RIG.color.backproject(pixels, np.full(15, 2.0))))
    assert gone[np.nan_to_num(dark[:, 0], nan=0) < RIG.depth.width // 2 - 10].all()
    everything_missing = lift_keypoints(np.full((15, 2), np.nan), np.zeros(15), depth, RIG)
    assert (everything_missing.confidence == 0).all()


def test_keypoints_without_depth_keep_their_view_ray():
    pixels = _pixels_on_plane(2.0)
    depth = _plane(2.0)
    depth[:, : RIG.depth.width // 2] = 0  # beyond range on the left half
    conf = np.full(15, 0.8)
    conf[3] = 0.0
    lifted = lift_keypoints(pixels, conf, depth, RIG)
    ray_only = (lifted.confidence == 0) & (conf > 0)
    assert ray_only.any() and (lifted.confidence > 0).any()
    np.testing.assert_allclose(lifted.ray_confidence[ray_only], 0.8)
    assert (lifted.ray_confidence[~ray_only] == 0).all()
    # the ray points at the keypoint's pixel, from the colour camera
    np.testing.assert_allclose(
        RIG.color.project(lifted.rays[ray_only]), pixels[ray_only], atol=1e-6
    )
    np.testing.assert_allclose(np.linalg.norm(lifted.rays[ray_only], axis=1), 1.0)
    assert np.isnan(lifted.rays[~ray_only]).all()


def test_registration_of_a_plane_keeps_its_depth():
    reg = registered_depth(_plane(2.0), RIG)
    assert reg.shape == (RIG.color.height, RIG.color.width)
    seen = np.isfinite(reg)
    assert seen.mean() > 0.05
    np.testing.assert_allclose(reg[seen], 2.0, atol=1e-3)


def test_lift_on_simulator_frames_is_close_to_the_truth():
    session = SimulatedSession(SessionSpec(exercise="lateral_raise", reps=1, seed=3))
    errors = []
    for i in range(0, session.n_frames, 20):
        pixels, conf = COCO18.to_kinefit15(
            session.keypoints[i : i + 1], session.keypoint_confidence[i : i + 1]
        )
        lifted = lift_keypoints(pixels[0], conf[0], session.depth(i), session.rig)
        points = session.rig.color_to_depth(lifted.positions)
        errors.append(np.linalg.norm(points - session.truth[i], axis=1))
    errors = np.array(errors)
    assert np.isfinite(errors).mean() > 0.9
    assert np.nanmedian(errors) < 0.045


def test_an_ankle_keypoint_that_lands_on_the_foot_reads_the_shin_depth():
    """Below the ankle the top of the foot comes toward the camera: a keypoint a centimetre
    low must not lift the ankle onto it (the 2D ankle sits low at small image scale)."""
    ankle = np.array([0.1, -0.3, 3.0])  # depth-camera frame, y up
    knee = ankle + np.array([0.0, 0.4, 0.0])
    depth = _plane(3.0)
    row = int(np.ceil(RIG.depth.project(ankle[None])[0, 1]))
    depth[row + 1 :] = 2870  # the foot, 13 cm nearer, from just below the ankle down
    pixels = np.full((15, 2), np.nan)
    conf = np.zeros(15)
    low = ankle - np.array([0.0, 0.012, 0.0])  # the keypoint lands 1.2 cm low, on the foot
    pixels[[10, 11]] = RIG.color.project(RIG.depth_to_color(np.stack([knee, low])))
    conf[[10, 11]] = 1.0
    lifted = lift_keypoints(pixels, conf, depth, RIG)
    lifted_ankle = RIG.color_to_depth(lifted.positions[11])
    surface_z = lifted_ankle[2] - SURFACE_TO_CENTRE_M[11] * (
        lifted_ankle[2] / np.linalg.norm(lifted_ankle)
    )
    assert abs(surface_z - 3.0) < 0.02  # the shin's depth, not the foot's 2.87 m
    # and the ankle stays on its own keypoint's ray
    np.testing.assert_allclose(RIG.color.project(lifted.positions[11]), pixels[11], atol=1e-6)


def test_keypoints_outside_the_colour_image_are_dropped_not_lifted_or_rayed():
    """A 2D model's guess beyond the image edge (BlazePose gives one, with a visibility
    well above 0) is neither lifted nor kept as a view ray."""
    pixels = _pixels_on_plane(2.0)
    pixels[2] = (-30.0, 500.0)  # left of the image
    pixels[5] = (900.0, RIG.color.height + 40.0)  # below it
    depth = _plane(2.0)  # the depth camera reads everywhere (its view is taller)
    lifted = lift_keypoints(pixels, np.full(15, 0.6), depth, RIG)
    for j in (2, 5):
        assert lifted.confidence[j] == 0 and np.isnan(lifted.positions[j]).all()
        assert lifted.ray_confidence[j] == 0 and np.isnan(lifted.rays[j]).all()
    inside = np.setdiff1d(np.arange(15), [2, 5])
    assert (lifted.confidence[inside] > 0).all()
