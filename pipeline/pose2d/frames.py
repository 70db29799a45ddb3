"""What a frame with a colour image tells the fuser, once the 2D model has read the image.

A RealSense, a webcam or a video file gives colour images without 2D keypoints (the
simulator's frames carry theirs). Here the model reads the ordinary image, its answer is
mirrored into the frame's mirror image (:meth:`~pipeline.pose2d.pose.Pose2D.mirrored`), and
the keypoints are lifted through the frame's depth or, with no depth, placed by the
webcam-only 3D. The live worker and ``kinefit fuse`` on a RealSense recording both go
through :func:`observations_of`, so a file is fused as the live coach would have fused it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np

from pipeline.frame import Frame
from pipeline.observation import Observation, kinect_observation, lift_observation
from pipeline.pose2d.pose import Pose2D
from pipeline.pose2d.webcam3d import SOURCE, webcam_skeleton

Estimate = Callable[[np.ndarray, float], Pose2D | None]  # BlazePose / top-down ``estimate``


def pose_of(frame: Frame, estimate: Estimate) -> Pose2D | None:
    """The 2D pose in the frame's colour image (which must be there), in its pixels."""
    ordinary = np.ascontiguousarray(frame.color[:, ::-1])
    pose = estimate(ordinary, frame.timestamp)
    return None if pose is None else pose.mirrored(frame.color.shape[1])


def observations_of(frame: Frame, estimate: Estimate) -> list[Observation]:
    """The frame's sensor skeleton, if any, and its colour image's pose: lifted through the
    depth when the frame has depth, else as webcam-only 3D."""
    pose = pose_of(frame, estimate)
    observations = [kinect_observation(frame)]
    if frame.depth is not None:
        keypoints = pose.keypoints() if pose is not None else None
        observations.append(lift_observation(replace(frame, keypoints=keypoints)))
    elif pose is not None:
        observations.append(Observation(SOURCE, *webcam_skeleton(pose, frame.camera)))
    return [o for o in observations if o is not None]
