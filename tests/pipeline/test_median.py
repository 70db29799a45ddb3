"""The NaN-ignoring median: NumPy's values to the bit, on every axis and float type."""

import warnings

import numpy as np
import pytest

from pipeline.median import nanmedian


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_it_is_numpys_nanmedian_to_the_bit(dtype):
    rng = np.random.default_rng(3)
    for trial in range(400):
        shape = tuple(int(n) for n in rng.integers(1, 8, size=rng.integers(2, 4)))
        x = (rng.normal(size=shape) * 10.0 ** rng.integers(-3, 4)).astype(dtype)
        x[rng.random(shape) < rng.random()] = np.nan  # whole slices missing too
        if trial % 5 == 0:
            x[rng.random(shape) < 0.1] = np.inf * rng.choice([-1, 1])
        if trial % 3 == 0:
            x = np.round(x)  # ties in the middle
        for axis in range(x.ndim):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)  # NumPy's "All-NaN slice"
                expected = np.nanmedian(x, axis=axis)
            got = nanmedian(x, axis=axis)
            assert got.dtype == expected.dtype and got.shape == expected.shape
            np.testing.assert_array_equal(got, expected, strict=True)


def test_a_slice_without_numbers_is_nan_without_a_warning():
    x = np.array([[np.nan, 1.0, 2.0], [np.nan, np.nan, 4.0]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        np.testing.assert_array_equal(nanmedian(x, axis=0), [np.nan, 1.0, 3.0])
        np.testing.assert_array_equal(nanmedian(x, axis=1), [1.5, 4.0])
        empty = nanmedian(np.zeros((4, 0)), axis=1)
        assert empty.shape == (4,) and np.isnan(empty).all()
    np.testing.assert_array_equal(nanmedian(np.array([[3, 1, 2]]), axis=1), [2.0])  # ints
