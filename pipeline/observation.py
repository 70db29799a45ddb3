"""What one source saw of a frame, as the fuser reads it: a kinefit15 skeleton in the depth
camera's frame with per-joint confidence.

WHY a module of its own: the fuser, the body calibration behind it, the batch fusion and
the worker's extra sources (a webcam-only 3D estimate) all hand observations around; the
two ways a frame becomes one — the sensor's own skeleton (Pk) and the 2D keypoints lifted
through the depth image (Po, paper Eq. 3-5) — belong with the value, not with the fit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.frame import Frame
from pipeline.frame_kernels import body_axes
from pipeline.lift import kinect_style_spine, lift_keypoints
from pipeline.skeleton import JOINTS, get_layout, joint_index

KINECT, LIFT = "kinect", "lift"
INFERRED_CONFIDENCE = 0.5  # the SDK's "inferred" tracking state (pipeline.io.kinect_export)
HIPS = (joint_index("left_hip"), joint_index("right_hip"))
SPINE = (joint_index("spine_base"), joint_index("spine_shoulder"))


@dataclass(frozen=True)
class Observation:
    """One source's kinefit15 skeleton in the depth camera's frame."""

    source: str
    positions: np.ndarray  # (15, 3) metres, NaN where missing
    confidence: np.ndarray  # (15,) in [0, 1]
    eye: np.ndarray | None = None  # the source camera's centre (3,); None: the depth camera's
    rays: np.ndarray | None = None  # (15, 3) unit view rays of joints seen without a position
    ray_confidence: np.ndarray | None = None  # (15,) their confidence; 0 where no ray


def kinect_observation(frame: Frame) -> Observation | None:
    """The frame's sensor skeleton as a kinefit15 observation (None if absent)."""
    skeleton = frame.skeleton
    if skeleton is None:
        return None
    positions, confidence = get_layout(skeleton.layout).to_kinefit15(
        skeleton.positions[None].astype(np.float64), skeleton.confidence[None]
    )
    return Observation(KINECT, positions[0], confidence[0])


def lift_observation(frame: Frame) -> Observation | None:
    """The frame's 2D keypoints lifted through its depth image, in the depth frame."""
    if frame.keypoints is None or frame.depth is None:
        return None
    kp = frame.keypoints
    pixels, confidence = get_layout(kp.layout).to_kinefit15(
        kp.pixels[None].astype(np.float64), kp.confidence[None].astype(np.float64)
    )
    lifted = lift_keypoints(pixels[0], confidence[0], frame.depth, frame.camera)
    positions, confidence = kinect_style_spine(
        frame.camera.color_to_depth(lifted.positions), lifted.confidence
    )
    rays, ray_confidence = None, None
    if lifted.rays is not None:  # directions: the extrinsic's rotation only
        rays = lifted.rays @ frame.camera.T_color_depth[:3, :3]
        ray_confidence = np.where(np.isin(np.arange(len(JOINTS)), SPINE), 0.0,
                                  lifted.ray_confidence)  # fmt: skip
    eye = frame.camera.color_to_depth(np.zeros(3))
    return Observation(LIFT, positions, confidence, eye, rays, ray_confidence)


def sdk_observation(observations: list[Observation]) -> Observation | None:
    """The SDK skeleton among a frame's observations, if there is one."""
    return next((o for o in observations if o.source == KINECT), None)


def eye_of(obs: Observation) -> np.ndarray:
    """The observing camera's centre in the depth frame."""
    return np.zeros(3) if obs.eye is None else np.asarray(obs.eye, dtype=np.float64)


def body_frame(positions: np.ndarray) -> np.ndarray | None:
    """Rotation (3, 3) whose columns are the person's left, up and forward axes, from the
    hips and spine of an observed skeleton; None when they are not seen. Compiled
    (:func:`pipeline.frame_kernels.body_axes`): in NumPy ~140 µs, every frame."""
    seen, frame = body_axes(np.asarray(positions, dtype=np.float64), *HIPS, *SPINE)
    return frame if seen else None
