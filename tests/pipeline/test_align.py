import numpy as np

from pipeline.align import root_xy_offset, weighted_offset


def _pair(seed=0):
    rng = np.random.default_rng(seed)
    pk = rng.normal(size=(15, 3))
    po = pk - np.array([0.05, -0.02, 0.08]) + rng.normal(scale=0.005, size=(15, 3))
    return po, np.ones(15), pk, np.ones(15)


def test_paper_alignment_moves_the_root_in_x_and_y_only():
    po, co, pk, ck = _pair()
    offset = root_xy_offset(po, co, pk, ck)
    assert offset[2] == 0
    np.testing.assert_allclose((po + offset)[0, :2], pk[0, :2])
    ck[0] = 0
    np.testing.assert_array_equal(root_xy_offset(po, co, pk, ck), 0)


def test_weighted_offset_finds_the_shift_despite_a_wrong_limb():
    po, co, pk, ck = _pair()
    po[5] += 0.5  # one badly wrong joint
    offset = weighted_offset(po, co, pk, ck)
    np.testing.assert_allclose(offset, [0.05, -0.02, 0.08], atol=0.01)


def test_weighted_offset_needs_shared_joints():
    po, co, pk, ck = _pair()
    co[:12] = 0
    assert weighted_offset(po, co, pk, ck) is None
