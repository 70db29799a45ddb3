import numpy as np
import pytest

from pipeline.sequence import SkeletonSequence


def _positions(t=4, j=15):
    return np.random.default_rng(0).normal(size=(t, j, 3))


def test_missing_joint_is_nan_in_all_axes_with_zero_confidence():
    pos = _positions()
    pos[1, 3, 0] = np.nan
    pos[2, 4, 1] = np.inf
    seq = SkeletonSequence(30, "kinefit15", pos)
    assert np.isnan(seq.positions[1, 3]).all() and seq.confidence[1, 3] == 0
    assert np.isnan(seq.positions[2, 4]).all() and seq.confidence[2, 4] == 0
    assert seq.confidence.sum() == 4 * 15 - 2


def test_a_coordinate_no_unit_reaches_is_a_missing_joint():
    """1e300 (a glitch) overflowed the distances computed from it: a file with one was
    scored with another joint's range of motion. Millimetres stay as they are."""
    pos = _positions() * 2500.0
    pos[1, 3, 2] = 1e300
    pos[2, 4, 0] = -2e6
    seq = SkeletonSequence(30, "kinefit15", pos)
    assert np.isnan(seq.positions[1, 3]).all() and np.isnan(seq.positions[2, 4]).all()
    assert seq.confidence.sum() == 4 * 15 - 2


def test_shapes_and_values_are_checked_once_at_construction():
    with pytest.raises(ValueError, match=r"\(T, 15, 3\)"):
        SkeletonSequence(30, "kinefit15", _positions(j=14))
    with pytest.raises(ValueError, match="confidence must have shape"):
        SkeletonSequence(30, "kinefit15", _positions(), np.ones((4, 14)))
    with pytest.raises(ValueError, match="within"):
        SkeletonSequence(30, "kinefit15", _positions(), np.full((4, 15), 1.5))
    with pytest.raises(ValueError, match="fps"):
        SkeletonSequence(0, "kinefit15", _positions())
    with pytest.raises(KeyError, match="unknown layout"):
        SkeletonSequence(30, "openpose25", _positions())


def test_duration_and_conversion_to_kinefit15():
    seq = SkeletonSequence(30, "kinect_v2_25", _positions(60, 25), metadata={"subject": 1})
    assert seq.duration == pytest.approx(2.0)
    canonical = seq.to_kinefit15()
    assert canonical.layout == "kinefit15" and canonical.positions.shape == (60, 15, 3)
    assert canonical.metadata == {"subject": 1, "converted_from": "kinect_v2_25"}
    assert canonical.to_kinefit15() is canonical
