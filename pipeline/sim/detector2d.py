"""A 2D pose detector looking at the colour image, as error model around the ground truth.

INPUT: ground-truth Kinect-25 points (T, 25, 3) in depth-camera space, which COCO points
are hidden from the colour camera, the camera rig, the body yaw and an RNG of its own.
OUTPUT: OpenPose-style COCO-18 keypoints (T, 18, 2) in colour pixels and their confidence
(T, 18); a missed keypoint is NaN with confidence 0.

Error terms, independent of the depth and skeleton models (sources in ../shared/SENSORS.md;
BlazePose full reaches PCK@0.2 of 95-96 % on its benchmarks, i.e. nearly every keypoint
within a fifth of the torso size; typical failures are a few pixels of jitter, misses under
occlusion with low confidence, left/right swaps in side views, worse at small scale):
- a per-session offset per keypoint (σ ``bias_frac`` of the person's height in the image):
  a detector's "hip" or "shoulder" is where the annotators put it, not the joint centre;
- jitter (σ ``jitter_frac`` of the height) with heavy tails: ``outlier_prob`` of keypoints
  are off by ``outlier_frac`` of the height; confidence falls with the error;
- small people (far away) are harder: below ``small_px`` pixels of height the errors grow;
- hidden keypoints get a low confidence and a wrong guess, or are missed;
- left/right swaps of an arm or leg pair in side views (yaw > 40°), with high confidence.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.camera import CameraRig
from pipeline.sim.processes import episodes
from pipeline.skeleton import COCO18, KINECT_V2_25, mirror_permutation

K25 = {name: i for i, name in enumerate(KINECT_V2_25.joints)}
COCO_FROM_K25 = {
    "neck": "spine_shoulder",
    "right_shoulder": "shoulder_right",
    "right_elbow": "elbow_right",
    "right_wrist": "wrist_right",
    "left_shoulder": "shoulder_left",
    "left_elbow": "elbow_left",
    "left_wrist": "wrist_left",
    "right_hip": "hip_right",
    "right_knee": "knee_right",
    "right_ankle": "ankle_right",
    "left_hip": "hip_left",
    "left_knee": "knee_left",
    "left_ankle": "ankle_left",
}
FACE_OFFSETS = {
    # (forward, up, left) from the head centre, metres for a 1.75 m person
    "nose": (0.095, -0.01, 0.0),
    "right_eye": (0.080, 0.025, -0.032),
    "left_eye": (0.080, 0.025, 0.032),
    "right_ear": (0.0, 0.0, -0.075),
    "left_ear": (0.0, 0.0, 0.075),
}


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-9)


def coco_points(truth: np.ndarray, height: float) -> np.ndarray:
    """COCO-18 points (T, 18, 3) from Kinect-25 points (T, 25, 3): body joints directly,
    face points placed on the head from the head's up and the shoulders' left direction."""
    out = np.empty((truth.shape[0], COCO18.n_joints, 3))
    head = truth[:, K25["head"]]
    up = _unit(head - truth[:, K25["neck"]])
    left = truth[:, K25["shoulder_left"]] - truth[:, K25["shoulder_right"]]
    left = _unit(left - up * np.einsum("ti,ti->t", left, up)[:, None])
    forward = np.cross(left, up)
    scale = height / 1.75
    for i, name in enumerate(COCO18.joints):
        if name in COCO_FROM_K25:
            out[:, i] = truth[:, K25[COCO_FROM_K25[name]]]
        else:
            f, u, lft = FACE_OFFSETS[name]
            out[:, i] = head + scale * (f * forward + u * up + lft * left)
    return out


@dataclass(frozen=True)
class Detector2DModel:
    """Parameters of the 2D detector error model (see the module docstring)."""

    bias_frac: float = 0.008
    jitter_frac: float = 0.0045
    outlier_prob: float = 0.02
    outlier_frac: float = 0.04
    small_px: float = 450.0
    hidden_miss_prob: float = 0.4
    hidden_error_frac: float = 0.05
    swap_rate: float = 0.006  # per frame at 90° yaw, none below 40°

    def observe(
        self,
        points: np.ndarray,
        hidden: np.ndarray,
        rig: CameraRig,
        yaw_deg: float,
        rng: np.random.Generator,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Keypoints (T, 18, 2) and confidence (T, 18) from COCO points (T, 18, 3)."""
        n, j = points.shape[:2]
        pixels = rig.color.project(rig.depth_to_color(points))
        top = pixels[:, [COCO18.joints.index(e) for e in ("left_eye", "right_eye")], 1].mean(axis=1)
        bottom = pixels[:, [COCO18.joints.index(a) for a in ("left_ankle", "right_ankle")], 1]
        height_px = np.clip(np.nanmedian(bottom.mean(axis=1) - top), 20.0, None) * 1.1
        small = max(1.0, self.small_px / height_px) ** 1.5
        err = rng.normal(size=(n, j, 2)) * self.jitter_frac * small
        outlier = rng.uniform(size=(n, j)) < self.outlier_prob
        err += outlier[..., None] * rng.normal(size=(n, j, 2)) * self.outlier_frac
        err += rng.normal(size=(1, j, 2)) * self.bias_frac
        z = np.linalg.norm(err - err.mean(axis=0), axis=-1) / (self.jitter_frac * small)
        confidence = np.clip(0.93 - 0.06 * z + rng.normal(0, 0.03, size=(n, j)), 0.05, 1.0)
        confidence /= small**0.5

        hidden_err = rng.normal(size=(n, j, 2)) * self.hidden_error_frac
        err = np.where(hidden[..., None], err + hidden_err, err)
        confidence = np.where(hidden, rng.uniform(0.08, 0.4, size=(n, j)), confidence)
        missed = hidden & (rng.uniform(size=(n, j)) < self.hidden_miss_prob)
        out = pixels + err * height_px

        yaw = min(abs(yaw_deg), 90.0) / 90.0
        if yaw > 4 / 9:
            perm = mirror_permutation(COCO18.joints)
            for words in (("shoulder", "elbow", "wrist"), ("hip", "knee", "ankle")):
                swap = episodes(rng, np.full(n, self.swap_rate * (yaw - 4 / 9) * 1.8), 5, 30)
                idx = [COCO18.joints.index(f"{s}_{w}") for w in words for s in ("left", "right")]
                rows = np.ix_(swap, idx)
                out[rows] = out[:, perm][rows]
                confidence[rows] = np.maximum(confidence[:, perm][rows], 0.6)

        outside = ~rig.color.contains(out) | ~np.isfinite(out).all(axis=-1)
        missed |= outside
        out[missed] = np.nan
        confidence[missed] = 0.0
        return out.astype(np.float32), confidence.astype(np.float32)
