"""The simulator's compiled occlusion test against the NumPy geometry it replaced."""

import numpy as np

from pipeline.sim.occlusion import occluded
from tests.pipeline import numpy_geometry


def test_a_point_behind_a_capsule_is_hidden_and_its_own_capsule_hides_nothing():
    eye = np.zeros(3)
    cap_a, cap_b = np.array([[[-0.2, 0.0, 2.0]]]), np.array([[[0.2, 0.0, 2.0]]])
    points = np.array([[[0.0, 0.0, 3.0], [0.0, 0.0, 1.5], [0.0, 0.5, 3.0], [0.2, 0.0, 2.0]]])
    assert occluded(points, cap_a, cap_b, np.array([0.1]), eye).tolist() == [
        [True, False, False, False]
    ]


def test_random_scenes_give_the_numpy_flags_and_nan_points_are_seen():
    rng = np.random.default_rng(7)
    for _ in range(20):
        t, j, n = 30, 25, 18
        points = rng.normal([0, 0, 3], 0.4, (t, j, 3))
        points[rng.uniform(size=(t, j)) < 0.05] = np.nan
        cap_a = rng.normal([0, 0, 3], 0.4, (t, n, 3))
        cap_b = cap_a + rng.normal(0, 0.2, (t, n, 3))
        cap_b[:, 0] = cap_a[:, 0]  # a sphere
        radii = rng.uniform(0.03, 0.12, n)
        eye = rng.normal(0, 0.05, 3)
        flags = occluded(points, cap_a, cap_b, radii, eye)
        assert np.array_equal(flags, numpy_geometry.occluded(points, cap_a, cap_b, radii, eye))
        assert 0 < flags.sum() < flags.size
        assert not flags[np.isnan(points).any(axis=2)].any()
