"""Webcam-only 3D: a metric kinefit15 skeleton from BlazePose's world landmarks and the image.

BlazePose's world landmarks are metric but centred on the hips; where the person stands is
lost. Their axes are the image's (x right, y down, z away); for a pose in the pipeline's
mirror image (:meth:`~pipeline.pose2d.pose.Pose2D.mirrored`) that is the camera's up to the
sign of y, so the body only needs a translation ``t`` to sit in camera space (Kinect v2
convention: +X with u, +Y up, +Z away). ``t`` makes the skeleton project onto the 2D
keypoints: for each joint with world point P and pixel (u, v), ``u − cx = fx·(Px + tx)/(Pz
+ tz)`` and ``cy − v = fy·(Py + ty)/(Pz + tz)`` are linear in t once multiplied out, so t is
one confidence-weighted linear least-squares solve (the DLT form of PnP with the rotation
known). The scale comes from the model's learnt body size, so depth is only as good as that
guess (about ±10 % for adults): hence a low-confidence source for the fuser
(``CONFIDENCE_SCALE``), welcome when nothing better is there and outweighed by a depth
camera or the Kinect skeleton when they are.
"""

from __future__ import annotations

import numpy as np

from pipeline.camera import CameraRig, Intrinsics
from pipeline.lift import kinect_style_spine
from pipeline.pose2d.pose import Pose2D
from pipeline.skeleton import get_layout

SOURCE = "webcam"
CONFIDENCE_SCALE = 0.3
MIN_CONFIDENCE = 0.5


def webcam_intrinsics(width: int, height: int, hfov_deg: float = 65.0) -> Intrinsics:
    """Pinhole intrinsics of a typical webcam (65° horizontal field of view, centred)."""
    f = 0.5 * width / np.tan(np.radians(hfov_deg) / 2)
    return Intrinsics(width, height, f, f, (width - 1) / 2, (height - 1) / 2)


def camera_positions(pose: Pose2D, camera: Intrinsics) -> np.ndarray:
    """(J, 3) camera-space metres of ``pose``'s world landmarks, placed to fit its pixels.

    NaN everywhere when fewer than three joints are confident enough to fix t.
    """
    if pose.world is None:
        raise ValueError(f"layout {pose.layout}: this model gives no world landmarks")
    body = pose.world * np.array([1.0, -1.0, 1.0])
    use = (pose.confidence >= MIN_CONFIDENCE) & np.isfinite(pose.pixels).all(axis=1)
    if use.sum() < 3:
        return np.full(body.shape, np.nan)
    du = pose.pixels[use, 0] - camera.cx
    dv = camera.cy - pose.pixels[use, 1]
    p = body[use]
    n = len(p)
    a = np.zeros((2 * n, 3))
    a[:n, 0], a[:n, 2] = camera.fx, -du
    a[n:, 1], a[n:, 2] = camera.fy, -dv
    b = np.concatenate([du * p[:, 2] - camera.fx * p[:, 0], dv * p[:, 2] - camera.fy * p[:, 1]])
    w = np.sqrt(np.tile(pose.confidence[use], 2))
    t = np.linalg.lstsq(a * w[:, None], b * w, rcond=None)[0]
    return body + t


def webcam_skeleton(
    pose: Pose2D, rig: CameraRig, camera: Intrinsics | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """The pose as kinefit15 positions (15, 3) in the rig's depth frame and confidences
    × ``CONFIDENCE_SCALE``, ready to be a fuser observation named :data:`SOURCE` (built
    by the caller: the 2D stage knows nothing of the fuser); ``camera`` defaults to the
    rig's colour one."""
    positions = camera_positions(pose, camera or rig.color)
    confidence = np.where(np.isfinite(positions).all(axis=1), pose.confidence, 0.0)
    k15, conf = get_layout(pose.layout).to_kinefit15(positions[None], confidence[None])
    k15, conf = kinect_style_spine(rig.color_to_depth(k15[0]), conf[0])
    return k15, np.clip(conf * CONFIDENCE_SCALE, 0.0, 1.0)
