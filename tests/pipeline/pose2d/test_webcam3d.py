"""Webcam-only 3D: the hip-centred world landmarks placed in camera space by the pixels."""

from __future__ import annotations

import numpy as np

from pipeline.camera import CameraRig
from pipeline.coach.features import heading_frames
from pipeline.fusion import Fuser
from pipeline.observation import Observation
from pipeline.pose2d.pose import Pose2D
from pipeline.pose2d.webcam3d import SOURCE, camera_positions, webcam_intrinsics, webcam_skeleton
from pipeline.skeleton import JOINTS
from tests.pipeline.pose2d.reference import case_image, reference_cases


def synthetic_pose(camera, t: np.ndarray, rng) -> tuple[Pose2D, np.ndarray]:
    world = rng.normal(0, 0.3, (33, 3))  # image axes: y down
    body = world * [1, -1, 1] + t  # camera space, +Y up
    pixels = camera.project(body)
    return Pose2D("blazepose33", pixels, np.ones(33), 1.0, world), body


def test_translation_is_recovered_exactly_from_consistent_pixels():
    rng = np.random.default_rng(0)
    camera = webcam_intrinsics(640, 480)
    pose, body = synthetic_pose(camera, np.array([0.3, -0.2, 2.8]), rng)
    np.testing.assert_allclose(camera_positions(pose, camera), body, atol=1e-9)


def test_too_few_confident_joints_give_nan():
    rng = np.random.default_rng(1)
    camera = webcam_intrinsics(640, 480)
    pose, _ = synthetic_pose(camera, np.array([0, 0, 3.0]), rng)
    weak = Pose2D(pose.layout, pose.pixels, np.r_[np.ones(2), np.zeros(31)], 1.0, pose.world)
    assert np.isnan(camera_positions(weak, camera)).all()


def facing(positions: np.ndarray) -> np.ndarray:
    """The forward axis of a kinefit15 skeleton (15, 3), as the coach's features take it."""
    return heading_frames(positions[None])[0][:, 2]


def test_a_real_photo_gives_a_person_a_few_metres_away_and_the_fuser_takes_it(blazepose):
    case = reference_cases()[0]  # an astronaut facing the camera, in an ordinary photo
    pose = blazepose.estimate(case_image(case)).mirrored(case["width"])
    camera = webcam_intrinsics(case["width"], case["height"])
    positions = camera_positions(pose, camera)
    assert 0.5 < np.median(positions[:, 2]) < 4.0
    rig = CameraRig(color=camera)
    k15, _ = webcam_skeleton(pose, rig)
    # the person, not their mirror twin: facing the camera (−Z), their left at −X
    assert facing(k15)[2] < -0.8 and k15[JOINTS.index("left_shoulder"), 0] < 0.0
    observation = Observation(SOURCE, k15, _)
    assert observation.positions.shape == (15, 3) and observation.confidence.max() <= 0.3
    fused = Fuser().step_observations([observation], 0.0)
    assert np.isfinite(fused.positions).all() and fused.sources == ("webcam",)


def test_a_mirrored_pose_is_the_same_pose_flipped_left_to_right():
    rng = np.random.default_rng(2)
    pose, _ = synthetic_pose(webcam_intrinsics(640, 480), np.array([0, 0, 3.0]), rng)
    flipped = pose.mirrored(640)
    np.testing.assert_allclose(flipped.pixels[:, 0], 639 - pose.pixels[:, 0])
    np.testing.assert_allclose(flipped.pixels[:, 1], pose.pixels[:, 1])
    np.testing.assert_allclose(flipped.world, pose.world * [-1, 1, 1])
    twice = flipped.mirrored(640)
    np.testing.assert_allclose(twice.pixels, pose.pixels)
    np.testing.assert_allclose(twice.world, pose.world)
