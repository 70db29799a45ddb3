"""A plug-in model as a video estimator: detection or the whole image, then tracking by its
own keypoints; the tiny dot-finding ONNX models of test_plugin give known answers."""

from __future__ import annotations

import numpy as np
import pytest
from skimage import data

from pipeline.pose2d import load_plugin_config
from pipeline.pose2d.errors import ModelConfigError
from pipeline.pose2d.pose import Pose2D
from pipeline.pose2d.topdown import TopDownPose, keypoint_roi, load_topdown
from pipeline.skeleton import get_layout
from tests.pipeline.pose2d.test_plugin import DOTS, config, dots_image, simcc_model

NAMES = get_layout("coco18").joints


@pytest.fixture
def plugin_file(tmp_path):
    simcc_model(tmp_path / "m.onnx")
    return config(tmp_path, "simcc", "m.onnx")


def _dot(pose: Pose2D, name: str) -> np.ndarray:
    return pose.pixels[NAMES.index(name)]


def test_whole_image_then_tracked_by_its_own_keypoints(plugin_file):
    estimator = TopDownPose(load_plugin_config(plugin_file))
    first = estimator.estimate(dots_image())
    assert first is not None and not first.tracked and first.world is None
    for name, (x, y) in DOTS.items():
        np.testing.assert_allclose(_dot(first, name), [2 * x + 1, 2 * y + 1], atol=2.5)
    box = estimator.roi
    assert box is not None and box.width < dots_image().shape[1]  # the dots' box, not the image
    moved = np.roll(dots_image(), 3, axis=1)  # everyone 3 px to the right
    second = estimator.estimate(moved)
    assert second is not None and second.tracked
    for name, (x, y) in DOTS.items():
        np.testing.assert_allclose(_dot(second, name), [2 * x + 4, 2 * y + 1], atol=2.5)


def test_nobody_there_gives_none_and_forgets_the_track(plugin_file):
    estimator = TopDownPose(load_plugin_config(plugin_file))
    assert estimator.estimate(dots_image()) is not None
    assert estimator.estimate(np.zeros_like(dots_image())) is None
    assert estimator.roi is None
    assert estimator.estimate(dots_image()) is not None  # found again from the whole image


def test_too_few_confident_keypoints_give_no_box():
    pixels = np.full((18, 2), np.nan)
    confidence = np.zeros(18)
    pixels[:2], confidence[:2] = [[10, 10], [20, 30]], 0.9
    assert keypoint_roi(Pose2D("coco18", pixels, confidence, 0.9)) is None
    pixels[2], confidence[2] = [40, 20], 0.9
    roi = keypoint_roi(Pose2D("coco18", pixels, confidence, 0.9))
    assert (roi.x, roi.y, roi.width, roi.height) == pytest.approx((25, 20, 37.5, 25))


def test_the_person_detector_places_the_crop(plugin_file, models):
    estimator = load_topdown(plugin_file)
    assert estimator.estimate(dots_image()) is None  # dots are no person: nothing detected
    photo = np.ascontiguousarray(data.astronaut()[:, :, ::-1])
    pose = estimator.estimate(photo)
    assert pose is not None and not pose.tracked
    detected = estimator.detector.detect(photo)[0].roi()
    half = max(detected.width, detected.height) / 2 * 1.5  # the crop is padded to 64×48
    found = pose.pixels[np.isfinite(pose.pixels).all(axis=1)]
    assert (np.abs(found - [detected.x, detected.y]) <= half).all()


def test_a_bad_plugin_file_is_named(tmp_path, models):
    (tmp_path / "broken.toml").write_text("[model]\n")
    with pytest.raises(ModelConfigError, match=r"broken\.toml"):
        load_topdown(tmp_path / "broken.toml")
