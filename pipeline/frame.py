"""``Frame``: what one capture source hands the pipeline per frame.

A frame carries whatever the sensor gives: a colour image or 2D keypoints already found in
it, a depth image, the sensor's own skeleton, and the camera geometry to relate them. Ground
truth is never part of a frame (the simulator hands it alongside), so no stage can read it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.camera import CameraRig
from pipeline.skeleton import get_layout


def _check_points(name: str, layout: str, points: np.ndarray, dim: int, conf: np.ndarray) -> None:
    n = get_layout(layout).n_joints
    if points.shape != (n, dim) or conf.shape != (n,):
        raise ValueError(
            f"{name}: layout {layout} needs points ({n}, {dim}) and confidence ({n},),"
            f" got {points.shape} and {conf.shape}"
        )


@dataclass(frozen=True)
class Keypoints2D:
    """2D keypoints in colour-image pixels (u, v); NaN + confidence 0 where missed."""

    layout: str
    pixels: np.ndarray  # (J, 2) float
    confidence: np.ndarray  # (J,) in [0, 1]

    def __post_init__(self) -> None:
        _check_points("Keypoints2D", self.layout, self.pixels, 2, self.confidence)


@dataclass(frozen=True)
class SensorSkeleton:
    """The sensor's own 3D skeleton (e.g. the Kinect SDK's), depth-camera space, metres."""

    layout: str
    positions: np.ndarray  # (J, 3) float; NaN + confidence 0 where not tracked
    confidence: np.ndarray  # (J,) in [0, 1]

    def __post_init__(self) -> None:
        _check_points("SensorSkeleton", self.layout, self.positions, 3, self.confidence)


@dataclass(frozen=True)
class Frame:
    """One capture instant. ``timestamp`` in seconds since the source started.

    Images are mirror images, as the Kinect v2 delivers them (:mod:`pipeline.camera`): a
    source of ordinary images (a webcam, a video file) flips them left to right.
    """

    index: int
    timestamp: float
    camera: CameraRig
    depth: np.ndarray | None = None  # (H, W) uint16 millimetres, 0 = no reading
    color: np.ndarray | None = None  # (H, W, 3) uint8 BGR
    keypoints: Keypoints2D | None = None
    skeleton: SensorSkeleton | None = None
