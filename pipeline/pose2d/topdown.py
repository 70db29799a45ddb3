"""``TopDownPose``: a plug-in model (:mod:`.plugin`) as a video pose estimator.

A top-down model only sees a crop of one person, so something must say where the person
is. With no one tracked, BlazePose's person detector (already in the model cache) gives the
ROI, as for BlazePose itself; without a detector the whole image is the ROI. While the
model's keypoints stay confident, the next frame's ROI is their bounding box, grown by a
quarter (people move between frames) — the model's own answer, so detection is skipped.
When the keypoints' mean confidence falls below ``min_score`` the same image is tried
again from a fresh detection, and None is returned if that fails too.

The estimator has :class:`~pipeline.pose2d.BlazePose`'s interface (``estimate(bgr,
timestamp)`` → :class:`~pipeline.pose2d.pose.Pose2D` or None, ``reset()``), so the worker
can use either. A plug-in model gives pixels only (no world landmarks): it feeds the RGB-D
path (keypoints lifted through the depth image), not webcam-only 3D.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from pipeline.pose2d.cache import verify
from pipeline.pose2d.detector import PoseDetector
from pipeline.pose2d.plugin import PluginConfig, PluginModel, load_plugin_config
from pipeline.pose2d.pose import Pose2D
from pipeline.pose2d.roi import Roi

MIN_SCORE = 0.3  # mean keypoint confidence below which the person counts as lost
TRACK_CONFIDENCE = 0.3  # keypoints that bound the next frame's ROI
GROW = 1.25  # the tracked box grown by this much on each axis
MIN_KEYPOINTS = 3  # fewer confident keypoints give no box worth tracking


def keypoint_roi(pose: Pose2D, grow: float = GROW) -> Roi | None:
    """The upright box around the confident keypoints, grown by ``grow``; None with too few."""
    ok = (pose.confidence >= TRACK_CONFIDENCE) & np.isfinite(pose.pixels).all(axis=1)
    if ok.sum() < MIN_KEYPOINTS:
        return None
    low, high = pose.pixels[ok].min(axis=0), pose.pixels[ok].max(axis=0)
    centre, size = (low + high) / 2, np.maximum(high - low, 1.0) * grow
    return Roi(float(centre[0]), float(centre[1]), float(size[0]), float(size[1]))


class TopDownPose:
    """A plug-in model behind a person detector, tracked between frames by its keypoints."""

    def __init__(
        self,
        config: PluginConfig,
        detector: PoseDetector | None = None,
        *,
        threads: int = 1,
        track: bool = True,
        min_score: float = MIN_SCORE,
    ) -> None:
        self.model = PluginModel(config, threads)
        self.detector = detector
        self.track = track
        self.min_score = min_score
        self.reset()

    def reset(self) -> None:
        """Forget the tracked person (a new video, a cut)."""
        self.roi: Roi | None = None

    def _detected_roi(self, bgr: np.ndarray) -> Roi | None:
        if self.detector is None:
            height, width = bgr.shape[:2]
            return Roi(width / 2, height / 2, width, height)
        detections = self.detector.detect(bgr)
        return detections[0].roi() if detections else None

    def _run(self, bgr: np.ndarray, roi: Roi, tracked: bool) -> Pose2D | None:
        pose = self.model.estimate(bgr, roi)
        return replace(pose, tracked=tracked) if pose.score >= self.min_score else None

    def estimate(self, bgr: np.ndarray, timestamp: float = 0.0) -> Pose2D | None:
        """The pose in one image (``timestamp`` is accepted for BlazePose's interface)."""
        pose = self._run(bgr, self.roi, True) if self.roi is not None else None
        if pose is None:
            roi = self._detected_roi(bgr)
            pose = self._run(bgr, roi, False) if roi is not None else None
        self.roi = keypoint_roi(pose) if (pose is not None and self.track) else None
        return pose


def load_topdown(config_path: str | Path, models: Path | None = None, threads: int = 1):
    """A :class:`TopDownPose` for the plug-in file ``config_path`` behind BlazePose's person
    detector from the verified model cache (ModelConfigError / ModelCacheError name the file
    that is wrong)."""
    config = load_plugin_config(config_path)
    detector = PoseDetector(verify(models)["pose_detection"].path, threads)
    return TopDownPose(config, detector, threads=threads)
