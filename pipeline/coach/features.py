"""Movement features of a kinefit15 skeleton sequence: what the coach compares.

INPUT: positions (T, 15, 3) metres (camera space, +Y up) and confidence (T, 15).
OUTPUT: :class:`Features`: values (T, C), NaN where a joint was not seen, with channel
names (``CHANNELS``).

Three families:
- the paper's joint angles (Li et al. §4.2): C = arccos((a−b)·(c−b) / ‖a−b‖‖c−b‖) at the
  elbows, shoulders (spine, shoulder, elbow), hips (spine, hip, knee) and knees; body-size
  independent but blind to the plane a limb moves in (a raise to the front and one to the
  side have the same shoulder angle);
- segment directions in a *heading frame*: unit vectors of the trunk, upper arms, forearms,
  thighs and shanks, expressed in a frame with y = up, x = the hips' left-right axis made
  horizontal, z = forward. Invariant to where the person stands and which way they face,
  yet they tell a front raise from a side raise and a lean from an upright trunk.
- the *stance*: where the feet are on the floor, the horizontal part of the vector from the
  right ankle to the left in the heading frame, in trunk lengths (not metres, so it reads
  the same for a tall and a short person). Segment directions see a lunge's legs, not
  where the feet are, and an inline lunge (feet one behind the other) and a side lunge
  (feet apart) bend the same joints alike. It lifts UI-PRMD recognition (leave-one-subject-
  out) of all reps from 94.7 % to 95.5 %, and with error examples from 95.9 % to 97.6 %.
  Not kept: the feet's height difference as well (95.3 / 97.7 %, but a leg raised forward
  then looks like an inline lunge's split stance: 0.95 of the joined 10-rep streams counted
  exactly against 0.96), the stance with the heights at half or three quarters of its
  weight (95.0 / 96.4 %, 94.9 / 96.9 %), the pelvis over the feet (with the stance 95.3 /
  97.5 %, alone 94.5 / 95.8 %), the stance in metres or leg lengths (95.0 / 96.4-96.6 %,
  with the pelvis).
Channels of the right and left side are paired (``MIRROR_CHANNELS``), so a left-limb rep
can be compared with a right-limb template by swapping pairs (and signs, ``MIRROR_SIGNS``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.median import nanmedian
from pipeline.skeleton import joint_index

J = joint_index
ANGLES: tuple[tuple[str, str, str, str], ...] = (
    # name, a, b (vertex), c
    ("left_elbow_angle", "left_shoulder", "left_elbow", "left_hand"),
    ("right_elbow_angle", "right_shoulder", "right_elbow", "right_hand"),
    ("left_shoulder_angle", "spine_base", "left_shoulder", "left_elbow"),
    ("right_shoulder_angle", "spine_base", "right_shoulder", "right_elbow"),
    ("left_hip_angle", "spine_shoulder", "left_hip", "left_knee"),
    ("right_hip_angle", "spine_shoulder", "right_hip", "right_knee"),
    ("left_knee_angle", "left_hip", "left_knee", "left_foot"),
    ("right_knee_angle", "right_hip", "right_knee", "right_foot"),
)
"""The paper's joint angles (radians); the shoulder's 'thoracic spine' point is the spine
base here, the line the trunk keeps."""

SEGMENTS: tuple[tuple[str, str, str], ...] = (
    ("trunk", "spine_base", "spine_shoulder"),
    ("left_upper_arm", "left_shoulder", "left_elbow"),
    ("right_upper_arm", "right_shoulder", "right_elbow"),
    ("left_forearm", "left_elbow", "left_hand"),
    ("right_forearm", "right_elbow", "right_hand"),
    ("left_thigh", "left_hip", "left_knee"),
    ("right_thigh", "right_hip", "right_knee"),
    ("left_shank", "left_knee", "left_foot"),
    ("right_shank", "right_knee", "right_foot"),
)
"""Segments whose direction is a feature (x, y, z in the heading frame)."""

AXES = ("x", "y", "z")
STANCE = "stance"
STANCE_AXES = ("x", "z")  # where the feet are on the floor; their heights are the legs'

CHANNELS: tuple[str, ...] = (
    *(name for name, *_ in ANGLES),
    *(f"{name}_{axis}" for name, *_ in SEGMENTS for axis in AXES),
    *(f"{STANCE}_{axis}" for axis in STANCE_AXES),
)
"""Channel names: joint angles, segment directions, the stance."""
CHANNEL_JOINTS: tuple[frozenset[str], ...] = (
    *(frozenset(joints) for _, *joints in ANGLES),
    *(frozenset(joints) for _, *joints in SEGMENTS for _ in AXES),
    *(frozenset(("left_foot", "right_foot")) for _ in STANCE_AXES),
)
"""The joints each channel is measured from: what a cue about it speaks of."""
SEGMENT_COLUMNS = np.array(
    [[CHANNELS.index(f"{name}_{axis}") for axis in AXES] for name, *_ in SEGMENTS]
)
"""(S, 3) feature columns of each segment's direction."""
DIRECTION_COLUMNS = SEGMENT_COLUMNS.ravel()
LIMB_CHANNELS = slice(0, len(ANGLES) + len(AXES) * len(SEGMENTS))
"""The joint angles and segment directions: what a rep moves. The form model reads only
these; the stance is mostly held, says more about the person than about the rep, and
adding it lowers UI-PRMD correct-vs-incorrect (LOSO, one-class / two-class) from 76.3 /
85.9 % to 75.8 / 85.5 %."""


def _mirror_name(name: str) -> str:
    if name.startswith("left_"):
        return "right_" + name[5:]
    if name.startswith("right_"):
        return "left_" + name[6:]
    return name


MIRROR_CHANNELS = np.array([CHANNELS.index(_mirror_name(n)) for n in CHANNELS])
"""Channel permutation that swaps left and right."""
MIRROR_SIGNS = np.array(
    [(-1.0 if n.endswith("_x") else 1.0) * (-1.0 if n.startswith(STANCE) else 1.0)
     for n in CHANNELS]
)  # fmt: skip
"""Sign flip that goes with the swap: the left-right axis component of a direction, all
reversed for the stance (left ankle − right ankle, which the swap itself reverses)."""


@dataclass(frozen=True)
class Features:
    """Feature sequence of one recording; ``values`` (T, C) with NaN where unseen, or
    (T, 2C) after :func:`with_motion`."""

    values: np.ndarray

    @property
    def n_frames(self) -> int:
        return len(self.values)

    def mirrored(self) -> Features:
        """The features of the mirror-image movement (left and right swapped)."""
        copies = self.values.shape[1] // len(CHANNELS)
        order = np.concatenate([MIRROR_CHANNELS + k * len(CHANNELS) for k in range(copies)])
        return Features(self.values[:, order] * np.tile(MIRROR_SIGNS, copies))


START_FRAMES = 5


def with_motion(values: np.ndarray) -> np.ndarray:
    """(T, 2C): the features and their change from the rep's starting pose (the median of
    its first frames). People differ in how they stand; the change is the movement itself,
    and comparing both lifts UI-PRMD recognition (leave-one-subject-out, 1-NN) from 96 %
    to 98 % on correct reps."""
    with np.errstate(all="ignore"):
        start = nanmedian(values[:START_FRAMES], axis=0)  # NaN for a channel never seen
    return np.concatenate([values, values - start], axis=1)


MAX_GAP_FRAMES = 15


def fill_gaps(values: np.ndarray, max_frames: int = MAX_GAP_FRAMES) -> np.ndarray:
    """(T, C) with each channel's runs of NaN up to ``max_frames`` long filled linearly
    (held at the ends). A joint lost for a moment barely moves the comparison, but one NaN
    sends DTW down its own gap kernel, slower than dtaidistance's C one (2-6× for a joint
    path): 80 % of simulated sensor reps have such a frame. Longer gaps stay NaN (not seen
    is not seen)."""
    out = np.array(values, dtype=np.float64)
    t = np.arange(len(out))
    for j in np.flatnonzero(np.isnan(out).any(axis=0)):
        missing = np.isnan(out[:, j])
        if missing.all():
            continue
        edges = np.diff(np.concatenate([[0], missing.astype(np.int8), [0]]))
        starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
        short = np.zeros(len(out), dtype=bool)
        for a, b in zip(starts, ends, strict=True):
            short[a:b] = b - a <= max_frames
        out[short, j] = np.interp(t[short], t[~missing], out[~missing, j])
    return out


def _unit(v: np.ndarray) -> np.ndarray:
    with np.errstate(invalid="ignore", divide="ignore"):
        return v / np.linalg.norm(v, axis=-1, keepdims=True)


def heading_frames(positions: np.ndarray) -> np.ndarray:
    """(T, 3, 3) rotations whose columns are the person's left, up and forward axes with
    up = camera +Y: the hips' left-right line made horizontal (the shoulders' where the hips
    are not seen). NaN where neither is seen."""
    up = np.array([0.0, 1.0, 0.0])
    left = positions[:, J("left_hip")] - positions[:, J("right_hip")]
    shoulders = positions[:, J("left_shoulder")] - positions[:, J("right_shoulder")]
    missing = ~np.isfinite(left).all(axis=1)
    left[missing] = shoulders[missing]
    left[:, 1] = 0.0
    left = _unit(left)
    forward = np.cross(left, up)
    frames = np.stack([left, np.broadcast_to(up, left.shape), forward], axis=2)
    return frames


_ANGLE_JOINTS = np.array([[J(a), J(b), J(c)] for _, a, b, c in ANGLES]).T  # (3, A)
_SEGMENT_JOINTS = np.array([[J(start), J(end)] for _, start, end in SEGMENTS]).T  # (2, S)


def compute_features(positions: np.ndarray, confidence: np.ndarray | None = None) -> Features:
    """Features (T, C) of kinefit15 positions (T, 15, 3); joints with confidence 0 are NaN.

    All angles, and all segments, at once: the live coach computes one frame at a time,
    and a loop over them took ~90 NumPy calls a frame. Each row is reduced by the same
    routines on the same memory layout as one angle or segment at a time, so the values
    are those of the loop to the bit."""
    positions = np.array(positions, dtype=np.float64)
    if confidence is not None:
        positions[np.asarray(confidence) <= 0] = np.nan
    n = len(positions)
    a, b, c = (positions[:, joints] for joints in _ANGLE_JOINTS)  # (T, A, 3) each
    u, v = _unit(a - b).reshape(-1, 3), _unit(c - b).reshape(-1, 3)
    cosines = np.einsum("ti,ti->t", u, v).reshape(n, len(ANGLES))
    angles = np.arccos(np.clip(cosines, -1.0, 1.0))
    frames = heading_frames(positions)
    start, end = (positions[:, joints] for joints in _SEGMENT_JOINTS)  # (T, S, 3) each
    directions = _unit(end - start).reshape(-1, 3)
    per_segment = np.repeat(frames, len(SEGMENTS), axis=0)  # (T·S, 3, 3)
    local = np.einsum("tij,ti->tj", per_segment, directions).reshape(n, 3 * len(SEGMENTS))
    trunk = positions[:, J("spine_shoulder")] - positions[:, J("spine_base")]
    feet = positions[:, J("left_foot")] - positions[:, J("right_foot")]
    with np.errstate(invalid="ignore", divide="ignore"):
        stance = feet / np.linalg.norm(trunk, axis=1, keepdims=True)
    on_floor = np.einsum("tij,ti->tj", frames, stance)[:, [AXES.index(x) for x in STANCE_AXES]]
    return Features(np.concatenate([angles, local, on_floor], axis=1))
