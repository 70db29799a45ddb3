"""The fuser's compiled per-frame arithmetic gives what NumPy gave, to the bit
(``tests/pipeline/numpy_frame.py``; where a length goes through a dot product that this
CPU's OpenBLAS sums otherwise, to its last bits), on random samples with the cases that
break sums: missing joints, weights of 0, windows past a pairwise block and past the
buffer's end, limb pairs on either side of the swap test's thresholds."""

import numpy as np
import pytest

from pipeline.align import weighted_offset
from pipeline.body_calibration import (
    MIN_LENGTH_FRAMES,
    SampleWindow,
    _segment_squareness,
    observed_lengths,
    view_weight,
    weighted_median,
)
from pipeline.frame_kernels import _pairwise_sum, distance, swapped_pairs
from pipeline.fusion import LIMB_PAIRS, SWAP_MIN_M, SWAP_RATIO
from pipeline.observation import SPINE, Observation, body_frame
from pipeline.skeleton import MIRROR
from tests.pipeline import numpy_frame


def _poses(rng: np.random.Generator, n: int) -> np.ndarray:
    """(n, 15, 3) people-sized point sets 1-5 m from the camera, some joints missing, some
    bones of length 0, some points at the camera."""
    poses = rng.normal(0, 0.4, (n, 15, 3)) + np.stack([0, 0, 1], -1) * rng.uniform(1, 5, (n, 1, 1))
    poses[rng.random((n, 15)) < 0.05] = np.nan
    poses[::7, 3] = poses[::7, 1]
    poses[::11, 0] = 0.0
    return poses


def test_pairwise_sum_is_numpys_sum_of_a_column():
    rng = np.random.default_rng(1)
    for n in [*range(1, 300), 900, 1000, 2999, 5000, 100_000]:
        column = rng.uniform(0, 1, n) * rng.choice([1e-3, 1.0, 1e3], n)
        assert 0.0 + _pairwise_sum(column) == np.add.reduce(column[:, None], axis=0)[0], n


def test_weighted_median_is_numpys():
    rng = np.random.default_rng(2)
    for n in [1, 2, 3, 16, 17, 200]:
        for _ in range(50):
            values, weights = rng.normal(0.3, 0.05, n), rng.uniform(0.1, 1.0, n)
            assert weighted_median(values, weights) == numpy_frame.weighted_median(values, weights)


@pytest.mark.parametrize("width", [1, 15])
@pytest.mark.parametrize("size", [1, 5, 30, 200])
def test_a_windows_estimate_is_numpys_of_its_last_frames(width, size):
    """Frames appended one by one, 2.5 windows' worth (the buffer moves its window to the
    front twice), the estimate compared after each."""
    rng = np.random.default_rng(size + width)
    window, rows = SampleWindow(size, width), []
    for _ in range(int(2.5 * size) + 3):
        lengths = rng.normal(0.3, 0.02, width)
        lengths[rng.random(width) < 0.2] = np.nan
        weights = rng.choice([0.0, 0.4, 0.7, 1.0], width) * rng.uniform(0.5, 1.0, width)
        views = rng.uniform(0.0, 1.0, width)
        row = (lengths, weights, views) if width > 1 else (lengths[0], weights[0], views[0])
        window.append(*row)
        rows = [*rows, row][-size:]
        median, share = window.estimate()
        expected = numpy_frame.source_estimate(rows, MIN_LENGTH_FRAMES)
        assert np.array_equal(median, expected[0]) and np.array_equal(share, expected[1])


def test_a_windows_median_sums_its_weights_in_sorted_order():
    """Weights like 0.1 and 0.2 sum to other last bits in another order, and then the
    half-way point can fall on the other side of a running sum: NumPy's total is its
    cumulative sum's last value, in sorted order (found wrong in 1 % of such windows)."""
    rng = np.random.default_rng(9)
    for _ in range(300):
        window, rows = SampleWindow(7, 15), []
        for _ in range(7):
            row = (rng.normal(0.3, 0.02, 15), rng.choice([0.1, 0.2, 0.3, 0.7], 15), np.ones(15))
            window.append(*row)
            rows.append(row)
        median, _ = window.estimate()
        assert np.array_equal(median, numpy_frame.source_estimate(rows, MIN_LENGTH_FRAMES)[0])


def test_a_window_holds_at_least_a_frame():
    with pytest.raises(ValueError, match="at least one frame"):
        SampleWindow(0, 15)


def test_view_weights_are_numpys():
    for pose in _poses(np.random.default_rng(3), 3000):
        assert np.array_equal(view_weight(pose), numpy_frame.view_weight(pose))


def test_one_segments_squareness_is_numpys_scalar_arithmetic():
    """NumPy's scalar ``**`` (libm's pow) is the square's last bit off about once in a
    thousand segments: 3000 of them see it."""
    rng = np.random.default_rng(4)
    for pose in _poses(rng, 3000):
        start, end = pose[SPINE[0]], pose[SPINE[1]]
        assert _segment_squareness(start, end) == float(numpy_frame.squareness(start, end))
    for start, end in [(np.zeros(3), np.zeros(3)), (np.ones(3), np.ones(3))]:  # no length
        assert _segment_squareness(start, end) == float(numpy_frame.squareness(start, end))


def test_bone_lengths_and_distances_are_numpys():
    rng = np.random.default_rng(5)
    poses = _poses(rng, 3000)
    for trial, pose in enumerate(poses):
        sources = pose[None] + rng.normal(0, 0.02, (1 + trial % 3, 15, 3))
        confidence = rng.choice([0.0, 0.5, 0.55, 0.6, 0.7, 1.0], sources.shape[:2])
        observations = [Observation("s", p, c) for p, c in zip(sources, confidence, strict=True)]
        expected = numpy_frame.observed_lengths(sources, confidence, 0.6)
        assert numpy_frame.within_last_bit(observed_lengths(observations, 0.6), expected)
        got, norm = distance(pose[0], pose[10]), float(np.linalg.norm(pose[10] - pose[0]))
        assert numpy_frame.within_last_bit(got, norm)


def test_the_body_frame_is_numpys():
    for pose in _poses(np.random.default_rng(6), 3000):
        got, expected = body_frame(pose), numpy_frame.body_frame(pose)
        assert (got is None) == (expected is None)
        assert got is None or numpy_frame.within_last_bit(got, expected, ulps=64, scale=1.0)


def test_the_swap_test_is_numpys():
    """Observations near their prediction, near the mirrored one (swapped) or between,
    joints unseen or not anchored: both outcomes many times."""
    rng = np.random.default_rng(7)
    swaps = 0
    for trial, pose in enumerate(_poses(rng, 4000)):
        prediction = np.where(np.isnan(pose), 0.0, pose) + rng.normal(0, 0.01, (15, 3))
        observed = prediction[MIRROR] if trial % 2 else prediction.copy()
        observed = observed + rng.normal(0, 0.05 * (trial % 5), (15, 3))
        observed[rng.random(15) < 0.05] = np.nan
        confidence = rng.choice([0.0, 0.3, 0.5, 1.0], 15)
        anchored = rng.random(15) < 0.9
        got = swapped_pairs(
            observed, confidence, anchored, prediction, LIMB_PAIRS, MIRROR, SWAP_RATIO, SWAP_MIN_M
        )
        expected = numpy_frame.swapped_pairs(
            observed, confidence, anchored, prediction, LIMB_PAIRS, SWAP_RATIO, SWAP_MIN_M
        )
        assert np.array_equal(got, expected), trial
        swaps += not np.array_equal(got, np.arange(15))
    assert 500 < swaps < 3500


def test_the_alignment_offset_is_numpys():
    rng = np.random.default_rng(8)
    for trial, pk in enumerate(_poses(rng, 4000)):
        po = pk + rng.normal(0, 0.03, 3) + rng.normal(0, 0.01, (15, 3))
        co, ck = rng.choice([0.0, 0.5, 1.0], 15), rng.choice([0.0, 0.2, 0.9], 15)
        expected = numpy_frame.weighted_offset(po, co, pk, ck, 4 + trial % 8)
        got = weighted_offset(po, co, pk, ck, min_joints=4 + trial % 8)
        assert (got is None) == (expected is None), trial
        assert got is None or np.array_equal(got, expected), trial
