"""The Kinect v2 SDK's own 25-joint skeleton, as error model around the ground truth.

INPUT: ground-truth Kinect-25 points (T, 25, 3) in depth-camera space, which of them are
hidden from the depth camera, the body yaw, an RNG of its own. OUTPUT: the skeleton the SDK
would report (T, 25, 3), NaN where not tracked, and the tracking state (T, 25): 2 tracked,
1 inferred, 0 not tracked.

Error terms, each independent of the other sensors' (sources in ../shared/SENSORS.md):
- a per-session offset per joint: mostly along the joint's segment, turning with it (the SDK
  puts a joint too far up or down its limb; σ ``bias_along_mm``), a little in a fixed
  direction (σ ``bias_mm`` per axis), and a wander
  of the whole skeleton (low-passed noise, ~0.3 s, σ ``body_drift_mm``): against
  marker-based motion capture most Kinect v2 joints are 50-100 mm off
  (Wang et al. 2015, from a secondary summary), largely a steady offset of where the SDK puts
  a joint inside the body;
- per-joint noise (:data:`NOISE_MM`), largest at the extremities (feet and ankles
  noisiest, Otte et al. 2016), mostly slow drift with a little white jitter, set so that
  bone-length spread and frame-to-frame smoothness match UI-PRMD's Kinect data (bones vary
  by 2-14 mm within a rep; `tests/pipeline/sim/test_sensors.py` checks the ranges); it grows
  with distance like the depth noise (∝ z², Fankhauser et al. 2015);
- errors that grow with body yaw (Yeung et al., Gait & Posture 2021, views 0-90°), and
  self-occlusion: a hidden joint is "inferred" (guessed, often wrongly) with an error of
  ``occluded_mm`` that persists while it stays hidden, sometimes not tracked at all;
- left/right leg swaps in side views (yaw > 45°), which body trackers are known for;
- glitches: a hand or foot jumping 8-35 cm for a few frames, reported as tracked; on
  UI-PRMD's correct reps a foot is more than 8 cm off its median-filtered track in 3-5 % of
  the frames, a hand in 0.3-0.4 % (measured on subjects 1-5);
- range: joints outside the depth image or beyond 4.5 m are inferred near the edge or lost;
  near the end of the range the whole body drops out for stretches of frames.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.camera import Intrinsics
from pipeline.sim.processes import episodes, smooth_noise
from pipeline.skeleton import KINECT_V2_25, mirror_permutation

K25 = {name: i for i, name in enumerate(KINECT_V2_25.joints)}

NOISE_MM: dict[str, tuple[float, float]] = {
    # joint: (white jitter σ, slow drift σ) per axis at 2.5 m, mm
    "spine_base": (0.5, 0.5),
    "spine_mid": (0.5, 2.0),
    "spine_shoulder": (0.5, 1.5),
    "neck": (0.6, 1.5),
    "head": (0.8, 2.0),
    "shoulder": (0.8, 2.5),
    "elbow": (1.5, 5.0),
    "wrist": (2.5, 8.0),
    "hand": (3.0, 9.0),
    "hand_tip": (3.5, 10.0),
    "thumb": (3.5, 10.0),
    "hip": (0.6, 1.0),
    "knee": (1.3, 10.0),
    "ankle": (2.0, 10.0),
    "foot": (2.5, 11.0),
}
UPPER_TORSO = ("spine_shoulder", "neck", "head", "shoulder_left", "shoulder_right")
"""Noise per joint. The SDK's skeleton is smooth from frame to frame (on UI-PRMD the median
second difference is 2-14 mm/frame², movement included) yet its bones vary by 2-14 mm within a
rep: so most of its error is slow drift, little is white jitter. Torso joints are tied
together (pelvis bones vary by only ~2 mm, neck-head ~3 mm): the upper torso (UPPER_TORSO)
drifts as one piece on top of each joint's own drift."""

SEGMENT_OF: dict[str, str] = {
    # joint → the joint its segment comes from; a joint's offset turns with this segment
    "spine_base": "spine_mid",
    "spine_mid": "spine_base",
    "spine_shoulder": "spine_mid",
    "neck": "spine_shoulder",
    "head": "neck",
}
for _side in ("left", "right"):
    for _joint, _parent in (
        ("shoulder", "spine_shoulder"),
        ("elbow", "shoulder"),
        ("wrist", "elbow"),
        ("hand", "wrist"),
        ("hand_tip", "hand"),
        ("thumb", "wrist"),
        ("hip", "spine_base"),
        ("knee", "hip"),
        ("ankle", "knee"),
        ("foot", "ankle"),
    ):
        SEGMENT_OF[f"{_joint}_{_side}"] = (
            _parent if _parent.startswith("spine") else f"{_parent}_{_side}"
        )


def segment_directions(truth: np.ndarray) -> np.ndarray:
    """(T, J, 3) unit direction of each joint's segment (from the joint in SEGMENT_OF)."""
    parents = [K25[SEGMENT_OF[name]] for name in KINECT_V2_25.joints]
    seg = truth - truth[:, parents]
    return seg / np.maximum(np.linalg.norm(seg, axis=-1, keepdims=True), 1e-9)


GLITCH_GROUPS: tuple[tuple[str, ...], ...] = (
    ("ankle_left", "foot_left"),
    ("ankle_right", "foot_right"),
    ("wrist_left", "hand_left", "hand_tip_left", "thumb_left"),
    ("wrist_right", "hand_right", "hand_tip_right", "thumb_right"),
)
LEG_JOINTS = ("hip", "knee", "ankle", "foot")
LIMB_WORDS = ("shoulder", "elbow", "wrist", "hand", "thumb", "hip", "knee", "ankle", "foot")


def _noise_sigma() -> tuple[np.ndarray, np.ndarray]:
    """(white, drift) σ per Kinect-25 joint, metres."""
    sigma = [
        NOISE_MM[name.removesuffix("_left").removesuffix("_right")] for name in KINECT_V2_25.joints
    ]
    return np.array(sigma).T / 1000.0


def _pixels_outside(intrinsics: Intrinsics, pixels: np.ndarray) -> np.ndarray:
    """(...) how many pixels a point lies outside the image (0 inside, inf if behind)."""
    u, v = pixels[..., 0], pixels[..., 1]
    du = np.maximum(np.maximum(-u, u - (intrinsics.width - 1)), 0)
    dv = np.maximum(np.maximum(-v, v - (intrinsics.height - 1)), 0)
    return np.nan_to_num(np.maximum(du, dv), nan=np.inf)


@dataclass(frozen=True)
class KinectSkeletonModel:
    """Parameters of the Kinect v2 skeleton error model (see the module docstring)."""

    bias_along_mm: float = 12.0  # steady offset along the joint's segment
    bias_mm: float = 10.0  # steady offset in a fixed direction, per axis
    body_drift_mm: float = 10.0  # the whole skeleton wandering (no effect on bone lengths)
    upper_drift_mm: float = 10.0  # the upper torso wandering against the pelvis
    drift_s: float = 0.3  # time scale of the drift (Gaussian low-pass), seconds
    yaw_extra_mm: float = 30.0  # extra limb jitter at 90° yaw, growing with (yaw/90)²
    occluded_mm: float = 90.0
    occluded_lost_prob: float = 0.15
    foot_glitch_rate: float = 0.006  # per frame and foot: ~3 % of frames jumping, as UI-PRMD
    hand_glitch_rate: float = 0.0007  # per frame and hand: ~0.35 % of frames, as UI-PRMD
    glitch_jump_m: tuple[float, float] = (0.08, 0.35)
    leg_swap_rate: float = 0.004  # per frame at 90° yaw, none below 45°
    max_range_m: float = 4.5
    dropout_start_m: float = 4.0  # whole-body losses begin beyond this distance
    border_px: float = 40.0  # joints this far outside the depth image are lost

    def observe(
        self,
        truth: np.ndarray,
        hidden: np.ndarray,
        yaw_deg: float,
        depth: Intrinsics,
        fps: float,
        rng: np.random.Generator,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Noisy skeleton (T, 25, 3) and tracking state (T, 25) int8 from truth (T, 25, 3)."""
        n, j = truth.shape[:2]
        distance = np.nanmedian(truth[:, K25["spine_base"], 2])
        range_gain = max(1.0, (distance / 2.5) ** 2)
        limb = np.array([any(w in name for w in LIMB_WORDS) for name in KINECT_V2_25.joints])
        yaw = min(abs(yaw_deg), 90.0) / 90.0
        white, slow = _noise_sigma()
        slow = slow * range_gain + limb * (self.yaw_extra_mm / 1000.0) * yaw**2
        out = truth + rng.normal(size=truth.shape) * (white * range_gain)[None, :, None]
        along = rng.normal(scale=self.bias_along_mm / 1000.0, size=j) * range_gain**0.5
        out += segment_directions(truth) * along[None, :, None]
        out += rng.normal(scale=self.bias_mm / 1000.0, size=(j, 3)) * range_gain**0.5
        drift = smooth_noise(rng, (n, j + 2, 3), self.drift_s * fps)
        out += drift[:, :j] * slow[None, :, None]
        out += drift[:, j : j + 1] * self.body_drift_mm / 1000.0
        upper = [K25[name] for name in UPPER_TORSO]
        out[:, upper] += drift[:, j + 1 : j + 2] * self.upper_drift_mm / 1000.0
        state = np.full((n, j), 2, dtype=np.int8)

        # self-occlusion: a guessed position that stays wrong while the joint is hidden
        guess = rng.normal(size=(1, j, 3)) * (self.occluded_mm / 1000.0) / np.sqrt(3)
        out = np.where(hidden[..., None], out + guess * (1 + yaw), out)
        state[hidden] = 1
        lost = hidden & (rng.uniform(size=(n, j)) < self.occluded_lost_prob)
        state[lost] = 0

        # legs swapped left/right in side views
        if yaw > 0.5:
            swap = episodes(rng, np.full(n, self.leg_swap_rate * (yaw - 0.5) * 2), 10, 40)
            perm = mirror_permutation(KINECT_V2_25.joints)
            legs = [K25[f"{w}_{s}"] for w in LEG_JOINTS for s in ("left", "right")]
            swapped = out[:, perm]
            out[np.ix_(swap, legs)] = swapped[np.ix_(swap, legs)]

        # glitches: a hand or foot jumps, still reported as tracked
        for group in GLITCH_GROUPS:
            idx = [K25[name] for name in group]
            rate = self.foot_glitch_rate if "ankle" in group[0] else self.hand_glitch_rate
            jumping = episodes(rng, np.full(n, rate), 2, 8)
            if jumping.any():
                direction = rng.normal(size=3)
                direction /= np.linalg.norm(direction)
                out[np.ix_(jumping, idx)] += direction * rng.uniform(*self.glitch_jump_m)

        # field of view and range: inferred near the image border, lost further out
        outside_px = _pixels_outside(depth, depth.project(truth))
        in_range = (truth[..., 2] > 0.5) & (truth[..., 2] < self.max_range_m)
        state[((outside_px > 0) | ~in_range) & (state == 2)] = 1
        state[(outside_px > self.border_px) | (truth[..., 2] > self.max_range_m + 0.3)] = 0
        if distance > self.dropout_start_m:
            hazard = 0.02 * (distance - self.dropout_start_m) / 0.5
            state[episodes(rng, np.full(n, hazard), 5, 30)] = 0
        out[state == 0] = np.nan
        return out, state
