"""The simulated person: a kinematic body with anthropometric proportions, posed by angles.

INPUT: a :class:`BodyShape` (height 1.50-1.95 m, build) and a :class:`PoseTrack` of joint
angles over T frames. OUTPUT: the 25 Kinect v2 points (T, 25, 3) in the body frame (metres)
and the capsules (segments with radii) that the depth model renders.

Body frame: origin on the floor at the spot where the person trains, +Y up, +Z the way the
person faces, +X to the person's left. Segment lengths are fractions of height from Winter,
*Biomechanics and Motor Control of Human Movement* (4th ed., 2009, Fig. 4.1): shoulder at
0.818 H, elbow 0.630 H, wrist 0.485 H, hip (greater trochanter) 0.530 H, knee 0.285 H, ankle
0.039 H, foot length 0.152 H, chin 0.870 H, eye 0.936 H. Kinect places its joints a little
differently from anatomy (SpineShoulder ~ between the shoulders, hip joints ~7.5 cm either
side of SpineBase, as measured on the KIMORE export in ../shared/data): the trunk and girdle
widths below follow the Kinect's joints, not the bony landmarks (the hip joints sit to the
side of and a little ahead of SpineBase, which Kinect places at the back of the pelvis).

Angles (degrees), all in the person's heading frame unless said otherwise; arm and leg
angles are given for the left limb and mirrored for the right one:
- trunk: ``trunk_flex`` forward lean of the lower trunk from vertical, ``trunk_upper_flex``
  extra flexion of the upper trunk (a rounded back), ``trunk_side`` tilt toward the left,
  ``trunk_twist`` rotation to the left, ``head_flex`` chin toward chest.
- arm: ``elev`` elevation from hanging (0) to overhead (180) in the plane given by
  ``plane`` (0 = to the side, 90 = to the front), ``axial`` humeral rotation (+ external),
  ``elbow`` flexion. Composition Ry(−plane)·Rz(elev)·Ry(axial), forearm by Rx(−elbow).
- leg: ``hip_flex`` thigh forward from vertical, ``hip_abd`` thigh outward, ``knee``
  flexion, ``knee_valgus`` shank outward from the thigh's plane (knees caving in when the
  thigh is adducted), ``ankle`` plantar flexion of the foot (0 = flat on the floor).
  Composition Rx(−hip_flex)·Rz(hip_abd), shank by Rx(knee)·Rz(knee_valgus).
- root: ``root_x``, ``root_z`` (m) pelvis offset, ``heading`` (deg) turn of the whole body.
The vertical position is not a parameter: the lowest ankle stands on the floor.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.rotations import axis_rotation
from pipeline.skeleton import KINECT_V2_25

ARM_PARAMS = ("elev", "plane", "axial", "elbow")
LEG_PARAMS = ("hip_flex", "hip_abd", "knee", "knee_valgus", "ankle")
TRUNK_PARAMS = ("trunk_flex", "trunk_upper_flex", "trunk_side", "trunk_twist", "head_flex")
ROOT_PARAMS = ("root_x", "root_z", "heading")
SIDES = ("left", "right")

POSE_PARAMS: tuple[str, ...] = (
    TRUNK_PARAMS
    + ROOT_PARAMS
    + tuple(f"{side}_{p}" for side in SIDES for p in ARM_PARAMS)
    + tuple(f"{side}_{p}" for side in SIDES for p in LEG_PARAMS)
)
"""Every pose parameter; a pose is a value for each (degrees, or metres for root_x/z)."""

K25 = {name: i for i, name in enumerate(KINECT_V2_25.joints)}


HEIGHT_M = (1.2, 2.2)  # a plausible body's height, metres (the seeds draw 1.50-1.95)
BUILD = (0.6, 1.6)  # ... and build (the seeds draw 0.85-1.25)


@dataclass(frozen=True)
class BodyShape:
    """Size of the simulated person.

    ``height`` in metres (1.50-1.95); ``build`` scales girths and widths (0.85 slim,
    1.0 average, 1.25 heavy), not lengths.
    """

    height: float = 1.75
    build: float = 1.0

    def __post_init__(self) -> None:
        if not HEIGHT_M[0] <= self.height <= HEIGHT_M[1] or not BUILD[0] <= self.build <= BUILD[1]:
            raise ValueError(f"implausible body: height {self.height} m, build {self.build}")

    @property
    def lengths(self) -> dict[str, float]:
        """Segment lengths (m) from Winter's fractions of height."""
        h = self.height
        return {
            "pelvis_height": 0.545 * h,  # SpineBase slightly above the hip joints
            "spine_low": 0.155 * h,  # SpineBase → SpineMid
            "spine_up": 0.120 * h,  # SpineMid → SpineShoulder (0.82 H)
            "neck": 0.040 * h,  # SpineShoulder → Neck
            "head": 0.078 * h,  # Neck → Head centre (≈ eye level, 0.936 H)
            "girdle": 0.092 * h,  # SpineShoulder → Shoulder, sideways
            # Kinect's shoulders sit ~2.5 cm below and ~1.5 cm ahead of SpineShoulder
            # (KIMORE and UI-PRMD body-frame directions (±0.95, −0.17, 0.1) at ~15 cm)
            "girdle_drop": 0.014 * h,
            "girdle_forward": 0.0086 * h,
            "upper_arm": 0.188 * h,  # 0.818 − 0.630
            "forearm": 0.145 * h,  # 0.630 − 0.485
            "hand": 0.045 * h,  # wrist → hand centre
            "hand_tip": 0.100 * h,  # wrist → finger tips
            # SpineBase → hip joint: Kinect puts the hips ~6.8 cm to the side, level with
            # and ~3.2 cm ahead of SpineBase (KIMORE and UI-PRMD body-frame directions
            # (±0.9, 0.0-0.1, 0.38-0.48) at ~75 mm)
            "hip_width": 0.039 * h,
            "hip_drop": 0.0,
            "hip_forward": 0.018 * h,
            "thigh": 0.245 * h,  # 0.530 − 0.285
            "shank": 0.246 * h,  # 0.285 − 0.039
            "ankle_height": 0.039 * h,
            "foot": 0.110 * h,  # ankle → Kinect FootLeft (ball of the foot)
        }

    @property
    def radii(self) -> dict[str, float]:
        """Capsule radii (m), scaled by height and build."""
        s, b = self.height / 1.75, self.build
        return {
            "abdomen": 0.125 * s * b,
            "chest": 0.140 * s * b,
            "girdle": 0.060 * s * b,
            "pelvis": 0.100 * s * b,
            "neck": 0.050 * s * b,
            "head": 0.095 * s,
            "upper_arm": 0.045 * s * b,
            "forearm": 0.036 * s * b,
            "hand": 0.035 * s,
            "thigh": 0.075 * s * b,
            "shank": 0.050 * s * b,
            "foot": 0.035 * s,
        }


CAPSULES: tuple[tuple[str, str, str], ...] = (
    # (from point, to point, radius name); points are Kinect-25 names
    ("spine_base", "spine_mid", "abdomen"),
    ("spine_mid", "spine_shoulder", "chest"),
    ("shoulder_left", "shoulder_right", "girdle"),
    ("hip_left", "hip_right", "pelvis"),
    ("spine_shoulder", "neck", "neck"),
    ("head", "head", "head"),
    ("shoulder_left", "elbow_left", "upper_arm"),
    ("elbow_left", "wrist_left", "forearm"),
    ("wrist_left", "hand_left", "hand"),
    ("shoulder_right", "elbow_right", "upper_arm"),
    ("elbow_right", "wrist_right", "forearm"),
    ("wrist_right", "hand_right", "hand"),
    ("hip_left", "knee_left", "thigh"),
    ("knee_left", "ankle_left", "shank"),
    ("ankle_left", "foot_left", "foot"),
    ("hip_right", "knee_right", "thigh"),
    ("knee_right", "ankle_right", "shank"),
    ("ankle_right", "foot_right", "foot"),
)
"""The body as capsules for the depth model and the occlusion test."""

CAPSULE_ENDS = np.array([[K25[a], K25[b]] for a, b, _ in CAPSULES])


def capsule_radii(shape: BodyShape) -> np.ndarray:
    radii = shape.radii
    return np.array([radii[r] for _, _, r in CAPSULES])


def _rx(deg: np.ndarray) -> np.ndarray:
    return axis_rotation(np.radians(deg), 0)


def _ry(deg: np.ndarray) -> np.ndarray:
    return axis_rotation(np.radians(deg), 1)


def _rz(deg: np.ndarray) -> np.ndarray:
    return axis_rotation(np.radians(deg), 2)


def _apply(rot: np.ndarray, vec) -> np.ndarray:
    return np.einsum("...ab,...b->...a", rot, np.broadcast_to(vec, (*rot.shape[:-2], 3)))


@dataclass
class PoseTrack:
    """Pose parameters over T frames: ``values[name]`` is a (T,) array (see POSE_PARAMS)."""

    values: dict[str, np.ndarray]

    def __post_init__(self) -> None:
        unknown = set(self.values) - set(POSE_PARAMS)
        if unknown:
            raise KeyError(f"unknown pose parameters: {sorted(unknown)}")
        lengths = {len(v) for v in self.values.values()}
        if len(lengths) != 1:
            raise ValueError("all pose parameters need the same number of frames")

    @property
    def n_frames(self) -> int:
        return len(next(iter(self.values.values())))

    def get(self, name: str) -> np.ndarray:
        return self.values.get(name, np.zeros(self.n_frames))


def _limb_rotation(track: PoseTrack, side: str) -> tuple[np.ndarray, np.ndarray]:
    """Upper-arm and forearm rotations (T, 3, 3) of one arm, in the left-limb convention."""
    g = lambda p: track.get(f"{side}_{p}")  # noqa: E731
    upper = _ry(-g("plane")) @ _rz(g("elev")) @ _ry(g("axial"))
    return upper, upper @ _rx(-g("elbow"))


def _leg_rotation(track: PoseTrack, side: str) -> tuple[np.ndarray, np.ndarray]:
    g = lambda p: track.get(f"{side}_{p}")  # noqa: E731
    thigh = _rx(-g("hip_flex")) @ _rz(g("hip_abd"))
    return thigh, thigh @ _rx(g("knee")) @ _rz(g("knee_valgus"))


def pose_points(shape: BodyShape, track: PoseTrack) -> np.ndarray:
    """Forward kinematics: the 25 Kinect v2 points (T, 25, 3), body frame, metres.

    The root is placed so that the lowest ankle is at ankle height above the floor;
    horizontal planting of the feet is the motion generator's job (``root_x/z``).
    """
    L = shape.lengths
    n = track.n_frames
    out = np.zeros((n, len(K25), 3))
    heading = _ry(track.get("heading"))

    def put(name: str, value: np.ndarray) -> None:
        out[:, K25[name]] = value

    root = np.zeros((n, 3))
    root[:, 0], root[:, 2] = track.get("root_x"), track.get("root_z")
    side, flex, twist = track.get("trunk_side"), track.get("trunk_flex"), track.get("trunk_twist")
    lower = _ry(twist / 2) @ _rx(flex) @ _rz(-side)
    upper = _ry(twist) @ _rx(flex + track.get("trunk_upper_flex")) @ _rz(-side)
    head_rot = upper @ _rx(track.get("head_flex"))
    put("spine_base", root)
    put("spine_mid", root + _apply(lower, [0, L["spine_low"], 0]))
    put("spine_shoulder", out[:, K25["spine_mid"]] + _apply(upper, [0, L["spine_up"], 0]))
    put("neck", out[:, K25["spine_shoulder"]] + _apply(head_rot, [0, L["neck"], 0]))
    put("head", out[:, K25["neck"]] + _apply(head_rot, [0, L["head"], 0]))
    pelvis = _ry(twist / 4)
    for side_name, sign, suffix in (("left", 1.0, "left"), ("right", -1.0, "right")):
        mirror = np.array([sign, 1.0, 1.0])
        shoulder = out[:, K25["spine_shoulder"]] + _apply(
            upper, [sign * L["girdle"], -L["girdle_drop"], L["girdle_forward"]]
        )
        upper_arm, forearm = _limb_rotation(track, side_name)
        elbow = shoulder + _apply(upper_arm, [0, -L["upper_arm"], 0]) * mirror
        forearm_dir = _apply(forearm, [0, -1.0, 0]) * mirror
        wrist = elbow + forearm_dir * L["forearm"]
        thumb_dir = _apply(forearm, [-0.5, -0.6, 0.62]) * mirror
        put(f"shoulder_{suffix}", shoulder)
        put(f"elbow_{suffix}", elbow)
        put(f"wrist_{suffix}", wrist)
        put(f"hand_{suffix}", wrist + forearm_dir * L["hand"])
        put(f"hand_tip_{suffix}", wrist + forearm_dir * L["hand_tip"])
        put(f"thumb_{suffix}", wrist + thumb_dir * (0.5 * L["hand"]))
        hip = root + _apply(pelvis, [sign * L["hip_width"], -L["hip_drop"], L["hip_forward"]])
        thigh, shank = _leg_rotation(track, side_name)
        knee = hip + _apply(thigh, [0, -L["thigh"], 0]) * mirror
        ankle = knee + _apply(shank, [0, -L["shank"], 0]) * mirror
        foot_rot = _rx(track.get(f"{side_name}_ankle"))
        foot = ankle + _apply(foot_rot, [0, -0.6 * L["ankle_height"], L["foot"]]) * mirror
        put(f"hip_{suffix}", hip)
        put(f"knee_{suffix}", knee)
        put(f"ankle_{suffix}", ankle)
        put(f"foot_{suffix}", foot)
    lowest = np.minimum(out[:, K25["ankle_left"], 1], out[:, K25["ankle_right"], 1])
    out[..., 1] += (L["ankle_height"] - lowest)[:, None]
    # turn about the root's vertical axis
    pivot = out[:, K25["spine_base"]].copy()
    pivot[:, 1] = 0
    return np.einsum("tab,tjb->tja", heading, out - pivot[:, None]) + pivot[:, None]


def capsules(points: np.ndarray, shape: BodyShape) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Capsule end points (T, N, 3) ×2 and radii (N,) from Kinect-25 points (T, 25, 3)."""
    return points[:, CAPSULE_ENDS[:, 0]], points[:, CAPSULE_ENDS[:, 1]], capsule_radii(shape)
