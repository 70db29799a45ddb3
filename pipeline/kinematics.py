"""Forward kinematics of the kinefit15 tree, with analytic Jacobians (paper §3).

INPUT: a parameter vector θ (root position, root orientation, the free Euler angles of each
bone) and a :class:`BodyModel` (bone lengths and rest directions). OUTPUT: the 15 joint
positions (15, 3) and, on request, their Jacobian (45, n) with respect to θ and,
optionally, the bone lengths.

Each bone turns relative to its parent's frame by M = T·Rz(γ)·Ry(β)·Rx(α) (paper §3); a
child joint sits at ``parent + F_bone · rest · length`` with F_bone = F_parent·Rz·Ry·Rx.
The root frame is the pelvis: x to the person's left, y up, z forward. Joints that cannot
rotate freely have those angles fixed at 0 (:data:`DOF`): the elbows and knees are hinges
(α only); the spine bends (α, γ) but does not twist, because a twist of the upper trunk
moves only the shoulders, which the girdle's own β already turns (three angles for two
observable motions would leave the fit singular); the head and girdle have two; the pelvis
bones none (their direction is part of the body model, calibrated per person); the
shoulders and hips three.

Jacobian: an angle about world axis a at pivot p moves every joint j below it by
a × (P_j − p); the axes of Rz·Ry·Rx are F·e_z, F·Rz·e_y and F·Rz·Ry·e_x. A bone length
moves its subtree along the bone. Both run as compiled kernels (:mod:`pipeline.kernels`):
this module holds the tree's layout and the Python-facing API.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from pipeline import kernels
from pipeline.skeleton import JOINTS, MIRROR, PARENTS

N_JOINTS = len(JOINTS)

_REST = {
    "spine_shoulder": (0.0, 1.0, 0.0),
    "head": (0.0, 1.0, 0.0),
    "left_shoulder": (0.98, -0.2, 0.0),
    "right_shoulder": (-0.98, -0.2, 0.0),
    "left_elbow": (0.0, -1.0, 0.0),
    "left_hand": (0.0, -1.0, 0.0),
    "right_elbow": (0.0, -1.0, 0.0),
    "right_hand": (0.0, -1.0, 0.0),
    # Kinect puts the hip joints ahead of SpineBase (KIMORE, UI-PRMD: ~(±0.9, 0, 0.4))
    "left_hip": (0.9, 0.0, 0.4),
    "right_hip": (-0.9, 0.0, 0.4),
    "left_knee": (0.0, -1.0, 0.0),
    "left_foot": (0.0, -1.0, 0.0),
    "right_knee": (0.0, -1.0, 0.0),
    "right_foot": (0.0, -1.0, 0.0),
}
"""Rest direction of each bone (keyed by its child joint) in its parent's frame: standing,
arms hanging. A starting point; the pelvis directions are re-estimated per person."""

DOF: dict[str, tuple[bool, bool, bool]] = {
    # (α about x, β about y, γ about z)
    "spine_shoulder": (True, False, True),
    "head": (True, False, True),
    "left_shoulder": (False, True, True),
    "right_shoulder": (False, True, True),
    "left_elbow": (True, True, True),
    "right_elbow": (True, True, True),
    "left_hand": (True, False, False),
    "right_hand": (True, False, False),
    "left_hip": (False, False, False),
    "right_hip": (False, False, False),
    "left_knee": (True, True, True),
    "right_knee": (True, True, True),
    "left_foot": (True, False, False),
    "right_foot": (True, False, False),
}
"""Free Euler angles of each bone, keyed by its child joint (the bone's rotation sits at its
parent joint: ``left_elbow``'s angles are the shoulder's three)."""


def _rest_directions() -> np.ndarray:
    rest = np.zeros((N_JOINTS, 3))
    rest[1:] = [_REST[j] for j in JOINTS[1:]]
    rest[1:] /= np.linalg.norm(rest[1:], axis=1, keepdims=True)
    return rest


DEFAULT_REST = _rest_directions()


def _subtrees() -> np.ndarray:
    """(15, 15) bool: ``below[b, j]`` if joint j is joint b or one of its descendants."""
    below = np.eye(N_JOINTS, dtype=bool)
    for j in range(N_JOINTS):
        p = PARENTS[j]
        while p >= 0:
            below[p, j] = True
            p = PARENTS[p]
    return below


SUBTREE = _subtrees()
PARENT_ARRAY = np.array(PARENTS)
assert (PARENT_ARRAY[1:] < np.arange(1, N_JOINTS)).all()  # the kernels walk joints in order


def _angle_positions(angle_index: np.ndarray) -> dict[tuple[int, int], int]:
    """(bone, axis) → its position among the free angles."""
    return {(b, a): k for k, (b, a) in enumerate(angle_index.tolist())}


def mirrored_angles(angle_index: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per free angle of ``angle_index`` ((K, 2): bone, axis), the other side's same angle
    (−1 on the trunk's midline) and the sign that mirrors it. The rest directions are
    mirror images across the pelvis's x = 0 plane and S·Rz(γ)·Ry(β)·Rx(α)·S =
    Rz(−γ)·Ry(−β)·Rx(α) for S = diag(−1, 1, 1), so the other side's bone takes α as it is
    and β, γ negated."""
    index = _angle_positions(angle_index)
    partner = np.array(
        [-1 if MIRROR[b] == b else index[(int(MIRROR[b]), a)] for b, a in angle_index.tolist()]
    )
    return partner, np.where(angle_index[:, 1] == 0, 1.0, -1.0)


def ball_joint_angles(angle_index: np.ndarray) -> np.ndarray:
    """(B, 3) indices into the free angles of ``angle_index``: (α, β, γ) of each bone whose
    three angles are all free (the shoulders' and hips' ball joints)."""
    index = _angle_positions(angle_index)
    bones = sorted({b for b, _ in index if all((b, a) in index for a in range(3))})
    return np.array([[index[(b, a)] for a in range(3)] for b in bones], dtype=np.int64)


@dataclass(frozen=True)
class Pose:
    """Forward-kinematics result, kept for the Jacobian at the same θ."""

    positions: np.ndarray  # (15, 3)
    frames: np.ndarray  # (15, 3, 3) each bone's frame (root: the root's)
    angles: np.ndarray  # (15, 3) the Euler angles that made it


@dataclass(frozen=True)
class BodyModel:
    """Per-person shape: bone lengths (15,) metres (index = child joint, [0] unused) and
    rest directions (15, 3) in the parent's frame."""

    lengths: np.ndarray
    rest: np.ndarray = field(default_factory=DEFAULT_REST.copy)

    @classmethod
    def average(cls, height: float = 1.72) -> BodyModel:
        """A typical adult of ``height`` (Kinect-like proportions) to start from."""
        h = height
        lengths = np.array(
            [0, 0.29, 0.12, 0.095, 0.17, 0.145, 0.095, 0.17, 0.145,
             0.045, 0.235, 0.24, 0.045, 0.235, 0.24]
        ) * h  # fmt: skip
        return cls(lengths)

    def with_lengths(self, lengths: np.ndarray) -> BodyModel:
        return replace(self, lengths=np.asarray(lengths, dtype=np.float64))


class Kinematics:
    """FK and Jacobians for one DOF layout. θ = [root xyz (3), root αβγ (3), free angles].

    ``free`` (15, 3) bool says which bone angles are free; by default :data:`DOF`.
    """

    def __init__(self, free: np.ndarray | None = None) -> None:
        if free is None:
            free = np.array([(False,) * 3] + [DOF[j] for j in JOINTS[1:]])
        self.free = np.asarray(free, dtype=bool)
        self.free[0] = False  # the root's rotation has its own three parameters
        self.angle_index = np.argwhere(self.free).astype(np.int64)  # (K, 2): bone, axis
        self.n_params = 6 + len(self.angle_index)
        # compile (or load) the kernels now, not in the first frame of a live worker
        kernels.warm_up(self.angle_index, PARENT_ARRAY, SUBTREE)

    def angles(self, theta: np.ndarray) -> np.ndarray:
        """(15, 3) Euler angles (α, β, γ) per bone; row 0 is the root's orientation."""
        out = np.zeros((N_JOINTS, 3))
        out[0] = theta[3:6]
        out[self.angle_index[:, 0], self.angle_index[:, 1]] = theta[6:]
        return out

    def theta_from_angles(self, root: np.ndarray, angles: np.ndarray) -> np.ndarray:
        return np.concatenate(
            [root, angles[0], angles[self.angle_index[:, 0], self.angle_index[:, 1]]]
        )

    def forward(self, theta: np.ndarray, body: BodyModel) -> Pose:
        """Joint positions and frames for θ (compiled: :func:`pipeline.kernels.forward`)."""
        positions, frames = np.empty((N_JOINTS, 3)), np.empty((N_JOINTS, 3, 3))
        angles = np.empty((N_JOINTS, 3))
        kernels.forward(
            np.ascontiguousarray(theta, dtype=np.float64),
            self.angle_index,
            PARENT_ARRAY,
            np.ascontiguousarray(body.lengths, dtype=np.float64),
            np.ascontiguousarray(body.rest, dtype=np.float64),
            positions,
            frames,
            angles,
        )
        return Pose(positions, frames, angles)

    def jacobian(self, pose: Pose, body: BodyModel, *, with_lengths: bool = False) -> np.ndarray:
        """∂positions/∂θ as (45, n_params) [+ 14 length columns when ``with_lengths``]."""
        return kernels.point_jacobian(
            pose.positions,
            pose.frames,
            pose.angles,
            self.angle_index,
            PARENT_ARRAY,
            SUBTREE,
            np.ascontiguousarray(body.rest, dtype=np.float64),
            with_lengths,
        )
