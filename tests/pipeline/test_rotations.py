"""Euler-angle helpers: the same rotation under other angles, nearest to a reference."""

import numpy as np

from pipeline.kinematics import Kinematics, ball_joint_angles
from pipeline.rotations import euler_zyx_matrix, nearest_equivalent_angles, wrapped_to


def test_nearest_equivalent_angles_keep_the_rotation_and_come_nearest():
    rng = np.random.default_rng(0)
    angles = rng.uniform(-np.pi, np.pi, (200, 3))
    # the reference: the other triplet of the same rotation, a turn or two away, nudged
    reference = angles + np.array([np.pi, 0.0, np.pi])
    reference[:, 1] = np.pi - angles[:, 1]
    reference += 2 * np.pi * rng.integers(-2, 3, (200, 3)) + rng.normal(0, 0.05, (200, 3))
    nearest = nearest_equivalent_angles(angles, reference)
    np.testing.assert_allclose(euler_zyx_matrix(nearest), euler_zyx_matrix(angles), atol=1e-12)
    assert np.abs(nearest - reference).max() < 0.3  # not a turn (or a branch) away


def test_wrapped_to_moves_by_whole_turns_only():
    wrapped = wrapped_to(np.array([3.24, -3.03, 0.5]), np.array([-3.0, 3.2, 0.4]))
    np.testing.assert_allclose(wrapped, [3.24 - 2 * np.pi, -3.03 + 2 * np.pi, 0.5])


def test_ball_joint_angles_are_the_shoulders_and_hips():
    kin = Kinematics()
    balls = ball_joint_angles(kin.angle_index)
    assert len(balls) == 4  # the bones below both shoulders and both hips
    assert (kin.angle_index[balls][..., 1] == [0, 1, 2]).all()
    assert (kin.angle_index[balls][..., 0] == kin.angle_index[balls][:, :1, 0]).all()
