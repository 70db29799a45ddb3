"""The canonical skeleton ``kinefit15`` and the joint layouts that map onto it.

Every stage of Kinefit speaks kinefit15: the 15 points of Li et al. (spine base as the root,
spine shoulder, head, both arms to the wrist, both legs to the ankle). Sensors and datasets
each have their own layout; a :class:`Layout` says, per kinefit15 joint, which of its own
joints give that point. Where a layout has no such point (COCO and BlazePose have no spine
base) it is derived, e.g. as the midpoint of the hips.

Coordinates are metres in Kinect v2 camera space (+Y up, +Z away from the sensor); left and
right are the subject's own. A missing joint is NaN with confidence 0, never a silent zero.
Adding a layout is one table entry in :data:`LAYOUTS` (see the README).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

KINEFIT15 = "kinefit15"

JOINTS: tuple[str, ...] = (
    "spine_base",
    "spine_shoulder",
    "head",
    "left_shoulder",
    "left_elbow",
    "left_hand",
    "right_shoulder",
    "right_elbow",
    "right_hand",
    "left_hip",
    "left_knee",
    "left_foot",
    "right_hip",
    "right_knee",
    "right_foot",
)
"""kinefit15 joint names; ``left_hand`` is the wrist and ``left_foot`` the ankle."""

PARENTS: tuple[int, ...] = (-1, 0, 1, 1, 3, 4, 1, 6, 7, 0, 9, 10, 0, 12, 13)
"""Parent index of each kinefit15 joint; the root (spine base) has -1."""

BONES: tuple[tuple[int, int], ...] = tuple(
    (parent, child) for child, parent in enumerate(PARENTS) if parent >= 0
)
"""(parent, child) index pairs, one per bone, in child order."""

BONE_NAMES: tuple[str, ...] = tuple(f"{JOINTS[p]}-{JOINTS[c]}" for p, c in BONES)


def _mirror_of(name: str) -> str:
    for a, b in (("left", "right"), ("right", "left")):
        if a in name:
            return name.replace(a, b)
    return name


def mirror_permutation(joints: tuple[str, ...]) -> np.ndarray:
    """Index array that swaps every left joint with its right twin (centre joints stay)."""
    index = {name: i for i, name in enumerate(joints)}
    return np.array([index[_mirror_of(name)] for name in joints], dtype=np.intp)


MIRROR: np.ndarray = mirror_permutation(JOINTS)
"""kinefit15 left/right map: ``positions[:, MIRROR]`` swaps the sides."""


def joint_index(name: str) -> int:
    """Index of a kinefit15 joint by name."""
    try:
        return JOINTS.index(name)
    except ValueError:
        raise KeyError(f"unknown kinefit15 joint {name!r}; known: {', '.join(JOINTS)}") from None


def mirror_positions(positions: np.ndarray) -> np.ndarray:
    """Mirror kinefit15 positions (..., 15, 3) through the camera's x = 0 plane.

    Swapping the sides alone would put the left arm where the right one was but keep its
    shape; reflecting x as well gives the movement a left-handed person would make, which is
    what comparing a left-limb rep with a right-limb template needs.
    """
    mirrored = positions[..., MIRROR, :].copy()
    mirrored[..., 0] *= -1.0
    return mirrored


def bone_lengths(positions: np.ndarray) -> np.ndarray:
    """Bone lengths (..., 14) in metres from kinefit15 positions (..., 15, 3); NaN if missing."""
    parents = np.array([p for p, _ in BONES])
    children = np.array([c for _, c in BONES])
    return np.linalg.norm(positions[..., children, :] - positions[..., parents, :], axis=-1)


Source = tuple[tuple[str, ...], ...]
"""How one kinefit15 joint is made from a layout's joints: alternatives in order of
preference, each a group of joint names whose mean is the point."""


@dataclass(frozen=True)
class Layout:
    """A joint layout and its map onto kinefit15.

    ``sources[k]`` lists, for kinefit15 joint ``k``, alternative groups of this layout's joint
    names. Per frame the first group whose joints are all present is averaged; its confidence
    is the lowest of the group's. When no group is complete the joint is missing.
    """

    name: str
    joints: tuple[str, ...]
    sources: tuple[Source, ...]

    def __post_init__(self) -> None:
        if len(self.sources) != len(JOINTS):
            raise ValueError(f"layout {self.name}: {len(self.sources)} sources for 15 joints")
        known = set(self.joints)
        for groups in self.sources:
            for group in groups:
                if not group or not set(group) <= known:
                    raise ValueError(f"layout {self.name}: bad source group {group}")

    @property
    def n_joints(self) -> int:
        return len(self.joints)

    def to_kinefit15(
        self, positions: np.ndarray, confidence: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Map (T, J, D) points (3D positions or 2D pixels) and (T, J) confidence to kinefit15.

        A step per group rank and size (:attr:`_steps`), not per joint and group: the live
        worker maps every frame twice (the sensor skeleton, the 2D keypoints), and a loop
        over the 15 joints cost ~1.7 ms a frame. Each group is still averaged by ``mean``
        over the same axis, so the values are the loop's to the bit."""
        n_frames = positions.shape[0]
        out_pos = np.full((n_frames, len(JOINTS), *positions.shape[2:]), np.nan)
        out_conf = np.zeros((n_frames, len(JOINTS)))
        present = confidence > 0
        todo = np.ones((n_frames, len(JOINTS)), dtype=bool)
        for targets, members in self._steps:
            usable = todo[:, targets] & present[:, members].all(axis=2)  # (T, K)
            out_pos[:, targets] = np.where(
                usable.reshape(*usable.shape, *[1] * (positions.ndim - 2)),
                positions[:, members].mean(axis=2),
                out_pos[:, targets],
            )
            out_conf[:, targets] = np.where(
                usable, confidence[:, members].min(axis=2), out_conf[:, targets]
            )
            todo[:, targets] &= ~usable
        return out_pos, out_conf

    @functools.cached_property
    def _steps(self) -> tuple[tuple[np.ndarray, np.ndarray], ...]:
        """(kinefit15 joints (K,), their groups' joint indices (K, size)) per group rank and
        size, rank by rank: a joint's second group is tried only where its first is not
        complete."""
        index = {name: i for i, name in enumerate(self.joints)}
        steps = []
        for rank in range(max(len(groups) for groups in self.sources)):
            by_size: dict[int, list[tuple[int, list[int]]]] = {}
            for k, groups in enumerate(self.sources):
                if rank < len(groups):
                    cols = [index[name] for name in groups[rank]]
                    by_size.setdefault(len(cols), []).append((k, cols))
            for entries in by_size.values():
                targets = np.array([k for k, _ in entries])
                steps.append((targets, np.array([cols for _, cols in entries])))
        return tuple(steps)


def _same(joints: tuple[str, ...]) -> tuple[Source, ...]:
    return tuple(((name,),) for name in joints)


KINECT_V2_25 = Layout(
    name="kinect_v2_25",
    joints=(
        "spine_base",
        "spine_mid",
        "neck",
        "head",
        "shoulder_left",
        "elbow_left",
        "wrist_left",
        "hand_left",
        "shoulder_right",
        "elbow_right",
        "wrist_right",
        "hand_right",
        "hip_left",
        "knee_left",
        "ankle_left",
        "foot_left",
        "hip_right",
        "knee_right",
        "ankle_right",
        "foot_right",
        "spine_shoulder",
        "hand_tip_left",
        "thumb_left",
        "hand_tip_right",
        "thumb_right",
    ),
    sources=tuple(
        ((name,),)
        for name in (
            "spine_base",
            "spine_shoulder",
            "head",
            "shoulder_left",
            "elbow_left",
            "wrist_left",
            "shoulder_right",
            "elbow_right",
            "wrist_right",
            "hip_left",
            "knee_left",
            "ankle_left",
            "hip_right",
            "knee_right",
            "ankle_right",
        )
    ),
)
"""Kinect v2 SDK ``JointType`` order (the body export of KIMORE and the SDK)."""

COCO18 = Layout(
    name="coco18",
    joints=(
        "nose",
        "neck",
        "right_shoulder",
        "right_elbow",
        "right_wrist",
        "left_shoulder",
        "left_elbow",
        "left_wrist",
        "right_hip",
        "right_knee",
        "right_ankle",
        "left_hip",
        "left_knee",
        "left_ankle",
        "right_eye",
        "left_eye",
        "right_ear",
        "left_ear",
    ),
    sources=(
        (("left_hip", "right_hip"),),
        (("neck",), ("left_shoulder", "right_shoulder")),
        (("left_ear", "right_ear"), ("nose",)),
        (("left_shoulder",),),
        (("left_elbow",),),
        (("left_wrist",),),
        (("right_shoulder",),),
        (("right_elbow",),),
        (("right_wrist",),),
        (("left_hip",),),
        (("left_knee",),),
        (("left_ankle",),),
        (("right_hip",),),
        (("right_knee",),),
        (("right_ankle",),),
    ),
)
"""OpenPose COCO-18 (the paper's 2D detector); spine base = mid-hips, head = mid-ears."""

BLAZEPOSE33 = Layout(
    name="blazepose33",
    joints=(
        "nose",
        "left_eye_inner",
        "left_eye",
        "left_eye_outer",
        "right_eye_inner",
        "right_eye",
        "right_eye_outer",
        "left_ear",
        "right_ear",
        "mouth_left",
        "mouth_right",
        "left_shoulder",
        "right_shoulder",
        "left_elbow",
        "right_elbow",
        "left_wrist",
        "right_wrist",
        "left_pinky",
        "right_pinky",
        "left_index",
        "right_index",
        "left_thumb",
        "right_thumb",
        "left_hip",
        "right_hip",
        "left_knee",
        "right_knee",
        "left_ankle",
        "right_ankle",
        "left_heel",
        "right_heel",
        "left_foot_index",
        "right_foot_index",
    ),
    sources=(
        (("left_hip", "right_hip"),),
        (("left_shoulder", "right_shoulder"),),
        (("left_ear", "right_ear"), ("nose",)),
        (("left_shoulder",),),
        (("left_elbow",),),
        (("left_wrist",),),
        (("right_shoulder",),),
        (("right_elbow",),),
        (("right_wrist",),),
        (("left_hip",),),
        (("left_knee",),),
        (("left_ankle",),),
        (("right_hip",),),
        (("right_knee",),),
        (("right_ankle",),),
    ),
)
"""MediaPipe BlazePose 33 landmarks; spine base = mid-hips, spine shoulder = mid-shoulders."""

UIPRMD22 = Layout(
    name="uiprmd22",
    joints=(
        "waist",
        "spine",
        "chest",
        "neck",
        "head",
        "head_tip",
        "left_collar",
        "left_upper_arm",
        "left_forearm",
        "left_hand",
        "right_collar",
        "right_upper_arm",
        "right_forearm",
        "right_hand",
        "left_upper_leg",
        "left_lower_leg",
        "left_foot",
        "left_leg_toes",
        "right_upper_leg",
        "right_lower_leg",
        "right_foot",
        "right_leg_toes",
    ),
    # UI-PRMD names a joint after the segment starting there: upper_arm = shoulder, etc.
    # Measured on subject 1 against KIMORE's Kinect export: chest sits where SpineShoulder
    # is, UI-PRMD's head ~7 cm above it where Kinect's Neck is (Kinect: 7.3 cm), and
    # head_tip ~21 cm above it where Kinect's Head is (Kinect: 20.5 cm).
    sources=tuple(
        ((name,),)
        for name in (
            "waist",
            "chest",
            "head_tip",
            "left_upper_arm",
            "left_forearm",
            "left_hand",
            "right_upper_arm",
            "right_forearm",
            "right_hand",
            "left_upper_leg",
            "left_lower_leg",
            "left_foot",
            "right_upper_leg",
            "right_lower_leg",
            "right_foot",
        )
    ),
)
"""UI-PRMD's 22 Kinect v2 joints (Vakanski et al. 2018)."""

KINEFIT15_LAYOUT = Layout(name=KINEFIT15, joints=JOINTS, sources=_same(JOINTS))

LAYOUTS: dict[str, Layout] = {
    layout.name: layout
    for layout in (KINEFIT15_LAYOUT, KINECT_V2_25, COCO18, BLAZEPOSE33, UIPRMD22)
}
"""Every layout Kinefit reads, by name."""


def get_layout(name: str) -> Layout:
    """The layout called ``name``; a KeyError lists the known ones."""
    try:
        return LAYOUTS[name]
    except KeyError:
        raise KeyError(f"unknown layout {name!r}; known: {', '.join(LAYOUTS)}") from None
