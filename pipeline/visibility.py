"""Which joints a camera can see, judged from a fitted kinefit15 pose alone (pure geometry).

WHY: a joint behind the body (the far arm when the person turns side on) is not measured by
any camera: the 2D detector guesses its keypoint, the depth there is the occluder's, and the
Kinect SDK "infers" it with an error that persists while it stays hidden. Confidences say so
only as far as each sensor admits it; geometry says it the same way for every camera and
detector. The fuser uses this to weigh sources per joint and to lean on its own prediction
where every source is blind.

Model: the body is a set of capsules around the fitted bones — upper arms, forearms,
thighs, shanks, the head on the neck, and the torso as a capsule down the spine and one down
each side (shoulder to hip) — with radii from rounded typical adult girths (upper arm 32 cm,
forearm 26 cm, thigh 55 cm, calf 37 cm around; chest depth 22 cm, head breadth 16 cm; a
generic body, not the simulator's) for a body whose Kinect-style spine (spine base to spine
shoulder) is ``REFERENCE_SPINE_M``, scaled by the pose's own spine. A joint is hidden from
an eye by as much as the line of sight to it (stopped ``margin`` short of the joint) passes
inside a capsule that does not contain the joint itself (a joint lies inside its own
segments; the spine's two points lie inside the torso). On simulator truth poses (two sessions
at 60° yaw) it agrees with the simulator's own occlusion test, on its own body's capsules,
for about 96 % of joints; the elbows differ most.
"""

from __future__ import annotations

import numpy as np

from pipeline.geometry import hidden_depths
from pipeline.skeleton import joint_index

REFERENCE_SPINE_M = 0.5


def _capsules() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Capsule end joints (N,) ×2, radii (N,) at the reference spine length, and which of
    them are the torso (N,): the spine's own points lie inside the torso, not behind it."""
    spec = [("spine_base", "spine_shoulder", 0.11), ("spine_shoulder", "head", 0.08)]
    for side in ("left", "right"):
        spec += [
            (f"{side}_shoulder", f"{side}_hip", 0.10),
            (f"{side}_shoulder", f"{side}_elbow", 0.05),
            (f"{side}_elbow", f"{side}_hand", 0.04),
            (f"{side}_hip", f"{side}_knee", 0.085),
            (f"{side}_knee", f"{side}_foot", 0.06),
        ]
    a = np.array([joint_index(s[0]) for s in spec])
    b = np.array([joint_index(s[1]) for s in spec])
    torso = np.array([s[0] == "spine_base" or s[1].endswith("_hip") for s in spec])
    return a, b, np.array([s[2] for s in spec]), torso


CAPSULE_A, CAPSULE_B, CAPSULE_RADII, TORSO = _capsules()
SPINE_JOINTS = np.isin(np.arange(15), [joint_index("spine_base"), joint_index("spine_shoulder")])
SPINE_IN_TORSO = SPINE_JOINTS[:, None] & TORSO[None]  # (J, N): the spine's points lie inside


def occlusion_depth(positions: np.ndarray, eyes: np.ndarray, margin: float = 0.02) -> np.ndarray:
    """How deep (m) the line of sight from each eye to each joint of ``positions`` (J, 3)
    passes inside another body part: (J,) for one eye (3,), (E, J) for eyes (E, 3); 0 for
    a visible joint, NaN for a NaN joint (a capsule with a NaN end hides nothing)."""
    positions = np.ascontiguousarray(positions, dtype=np.float64)
    eyes = np.asarray(eyes, dtype=np.float64)
    each_eye = np.ascontiguousarray(eyes.reshape(-1, 3))
    spine = np.linalg.norm(positions[CAPSULE_B[0]] - positions[CAPSULE_A[0]])
    scale = spine / REFERENCE_SPINE_M if np.isfinite(spine) and spine > 0 else 1.0
    out = np.empty((len(each_eye), len(positions)))
    radii = CAPSULE_RADII * scale
    margin = float(margin)  # one compiled specialisation
    hidden_depths(positions, CAPSULE_A, CAPSULE_B, radii, SPINE_IN_TORSO, each_eye, margin, out)
    return out[0] if eyes.ndim == 1 else out


def visibility(positions: np.ndarray, eyes: np.ndarray, soft_m: float = 0.02) -> np.ndarray:
    """In [0, 1], shaped as :func:`occlusion_depth`: 1 for a joint in plain view, 0 for one
    hidden by at least ``soft_m`` of body (a soft edge, so a joint grazing a silhouette is
    not flipped frame by frame); NaN joints count as visible (nothing is known against
    them)."""
    depth = occlusion_depth(positions, eyes)
    depth = np.where(np.isnan(depth), 0.0, depth)  # np.nan_to_num's result after the clip
    return 1.0 - np.clip(depth / soft_m, 0.0, 1.0)


def warm_up() -> None:
    """Compile (or load from numba's cache) the kernel, so that neither a live worker's
    first frame nor the first test pays it (~2 s after an install)."""
    occlusion_depth(np.zeros((len(SPINE_JOINTS), 3)), np.zeros(3))
