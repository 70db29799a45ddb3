"""Forward kinematics and its analytic Jacobian."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.kinematics import DOF, BodyModel, Kinematics, mirrored_angles
from pipeline.skeleton import BONES, JOINTS, MIRROR, bone_lengths


def _theta(kin: Kinematics, seed: int, scale: float = 0.8) -> np.ndarray:
    theta = np.random.default_rng(seed).normal(scale=scale, size=kin.n_params)
    theta[:3] = (0.1, -0.2, 2.5)
    return theta


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_bone_lengths_survive_fk_on_random_poses(seed):
    kin, body = Kinematics(), BodyModel.average(1.6 + (seed % 40) / 100)
    positions = kin.forward(_theta(kin, seed, scale=2.0), body).positions
    np.testing.assert_allclose(
        bone_lengths(positions), body.lengths[[c for _, c in BONES]], atol=1e-12
    )


def test_rest_pose_stands_upright_with_the_root_where_asked():
    kin, body = Kinematics(), BodyModel.average()
    theta = np.zeros(kin.n_params)
    theta[:3] = (0.0, 0.0, 2.0)
    p = kin.forward(theta, body).positions
    np.testing.assert_array_equal(p[0], (0.0, 0.0, 2.0))
    assert p[JOINTS.index("head"), 1] > p[JOINTS.index("spine_shoulder"), 1] > p[0, 1]
    assert p[JOINTS.index("left_foot"), 1] < p[JOINTS.index("left_knee"), 1] < p[0, 1]
    assert p[JOINTS.index("left_shoulder"), 0] > 0 > p[JOINTS.index("right_shoulder"), 0]


def test_jacobian_matches_finite_differences_including_lengths():
    kin, body = Kinematics(), BodyModel.average()
    for seed in range(5):
        theta = _theta(kin, seed)
        jac = kin.jacobian(kin.forward(theta, body), body, with_lengths=True)
        numeric = np.zeros_like(jac)
        eps = 1e-6
        for i in range(kin.n_params):
            step = np.zeros_like(theta)
            step[i] = eps
            numeric[:, i] = (
                kin.forward(theta + step, body).positions
                - kin.forward(theta - step, body).positions
            ).ravel() / (2 * eps)
        for b in range(1, len(JOINTS)):
            longer, shorter = body.lengths.copy(), body.lengths.copy()
            longer[b] += eps
            shorter[b] -= eps
            numeric[:, kin.n_params + b - 1] = (
                kin.forward(theta, body.with_lengths(longer)).positions
                - kin.forward(theta, body.with_lengths(shorter)).positions
            ).ravel() / (2 * eps)
        np.testing.assert_allclose(jac, numeric, atol=1e-8)


def test_dof_masks_fix_the_angles_a_joint_cannot_turn():
    kin = Kinematics()
    free = {JOINTS[b]: tuple(kin.free[b]) for b in range(1, len(JOINTS))}
    assert free == DOF
    assert free["left_hand"] == (True, False, False)  # the elbow is a hinge
    assert free["left_hip"] == (False, False, False)  # the pelvis is rigid
    assert kin.n_params == 6 + sum(sum(v) for v in DOF.values())
    # a fixed angle has no column: turning the elbow about y does nothing to θ
    theta = _theta(kin, 1)
    angles = kin.angles(theta)
    assert angles[JOINTS.index("left_hand"), 1] == 0.0


@pytest.mark.parametrize("seed", range(5))
def test_mirrored_angles_give_the_mirror_image_pose(seed):
    """The left limbs' angles, mirrored onto the right ones, put the right joints where
    the left ones are reflected across the pelvis's x = 0 plane (trunk upright, no twist)."""
    kin, body = Kinematics(), BodyModel.average()
    partner, sign = mirrored_angles(kin.angle_index)
    theta = _theta(kin, seed)
    theta[:6] = 0.0
    bone, axis = kin.angle_index[:, 0], kin.angle_index[:, 1]
    midline = partner < 0
    theta[6:][midline & (axis != 0)] = 0.0  # a side bend of the trunk is not symmetric
    right = np.array([JOINTS[b].startswith("right_") for b in bone])
    theta[6:][right] = sign[right] * theta[6:][partner[right]]
    positions = kin.forward(theta, body).positions
    np.testing.assert_allclose(positions[MIRROR] * (-1, 1, 1), positions, atol=1e-12)
    paired = np.flatnonzero(partner >= 0)
    assert (partner[partner[paired]] == paired).all()  # each side's partner's is its own
