"""Which joint a coaching cue names, to check it against the injected form error's joint.

Cues are sentences (:mod:`pipeline.coach.cues`): "left knee: bend about 15° more", "right
upper arm: about 40° higher", "keep the trunk upright". A body segment stands for the joint
that moves it (upper arm → shoulder, forearm → elbow, thigh → hip, shank or shin → knee; "arm" is
the shoulder angle); trunk and chest cues name the spine, which covers both spine joints.
A cue matches the error's joint on the side the error is on, or on either side when the
error acts on both limbs alike (both elbows bent, knees caving); a cue about both limbs
("knees: keep them out, ...") names that joint on either side. A laxer reading also
counts any joint whose angles the error changes (a shallow squat bends hips and knees
less; the error names the knee).
"""

from __future__ import annotations

import re

from pipeline.sim.exercises import FormError

PART_JOINT = {
    "upper arm": "shoulder",
    "arm": "shoulder",
    "shoulder": "shoulder",
    "forearm": "elbow",
    "elbow": "elbow",
    "thigh": "hip",
    "hip": "hip",
    "shank": "knee",
    "shin": "knee",
    "knee": "knee",
}
LIMB = re.compile(rf"^(left|right) ({'|'.join(PART_JOINT)})\b")
BOTH = re.compile(rf"^({'|'.join(PART_JOINT)})s:")  # "knees: keep them out, ..."
TRUNK = re.compile(r"\b(trunk|chest|back)\b")
SPINE = "spine"
BOTH_SIDES = "both"  # a cue about both limbs names "both_knee": either side's knee
PARAM_JOINT = {  # the simulator's pose parameters (pipeline.sim.body) → the joint moving
    "hip_flex": "hip",
    "hip_abd": "hip",
    "knee": "knee",
    "knee_valgus": "knee",
    "elev": "shoulder",
    "plane": "shoulder",
    "axial": "shoulder",
    "elbow": "elbow",
    "ankle": "foot",
}


def cue_joint(cue: str) -> str | None:
    """The kinefit15 joint (or ``"spine"``) a cue names; None for a cue naming none."""
    cue = cue.strip().lower()
    if cue.startswith("looks like"):  # names a mistake, not a joint
        return None
    match = LIMB.match(cue)
    if match:
        return f"{match.group(1)}_{PART_JOINT[match.group(2)]}"
    match = BOTH.match(cue)
    if match:
        return f"{BOTH_SIDES}_{PART_JOINT[match.group(1)]}"
    return SPINE if TRUNK.search(cue) else None


def _region(joint: str) -> str:
    return SPINE if joint.startswith("spine") else joint


def both_sides(error: FormError) -> bool:
    """Whether the error changes left and right channels alike."""
    names = [*error.scale, *error.add]
    return any(n.startswith("left_") for n in names) and any(n.startswith("right_") for n in names)


def moved_joints(error: FormError) -> set[str]:
    """The joints (or ``"spine"``) whose angles the error changes."""
    out = set()
    for name in [*error.scale, *error.add]:
        side, _, part = name.partition("_")
        if side in ("left", "right") and part in PARAM_JOINT:
            out.add(f"{side}_{PARAM_JOINT[part]}")
        elif name.startswith(("trunk", "head")):
            out.add(SPINE)
    return out


def _first_joint(cues: tuple[str, ...]) -> str | None:
    return next((j for j in map(cue_joint, cues) if j is not None), None)


def names_error_joint(cues: tuple[str, ...], error: FormError) -> bool:
    """Whether the first cue that names a joint names the error's (see the module doc)."""
    joint, want = _first_joint(cues), _region(error.joint)
    if joint is None:
        return False
    same_part = joint.split("_", 1)[-1] == want.split("_", 1)[-1]
    either = both_sides(error) or joint.startswith(BOTH_SIDES)
    return joint == want or (either and want != SPINE and same_part)


def names_moved_joint(cues: tuple[str, ...], error: FormError) -> bool:
    """Whether the first cue that names a joint names one the error changes."""
    joint = _first_joint(cues)
    if joint is not None and joint.startswith(BOTH_SIDES):  # both sides: either will do
        named = {joint.replace(BOTH_SIDES, side, 1) for side in ("left", "right")}
    else:
        named = {joint}
    return bool(named & (moved_joints(error) | {_region(error.joint)}))
