"""The median that ignores NaN, as ``np.nanmedian`` computes it, without its overhead.

Along an axis of a small 2-D array NumPy's ``nanmedian`` goes through masked arrays
(``np.ma.median``): ~0.5-1 ms a call here, and the live path calls it every frame (the
lift's depth window per joint), a coach's build for every reference (the form summary's
start, the motion features' rest). Sorting with NaN last and
averaging the two middle values as NumPy does ((low + high) / 2, the middle one alone
when the count is odd) gives its values to the bit (``tests/pipeline/test_median.py``).
"""

from __future__ import annotations

import numpy as np


def nanmedian(values: np.ndarray, axis: int) -> np.ndarray:
    """``np.nanmedian(values, axis)`` of a float array with two or more axes: NaN where a
    slice has no number (without NumPy's "All-NaN slice" warning). Along the one axis of
    a 1-D array NumPy's own partition-based path is faster (~50 µs for 200 values)."""
    x = np.moveaxis(np.asarray(values), axis, -1)
    if not np.issubdtype(x.dtype, np.floating):
        x = x.astype(np.float64)
    if x.shape[-1] == 0:
        return np.full(x.shape[:-1], np.nan, dtype=x.dtype)
    ordered = np.sort(x, axis=-1)  # NaN sorts last
    count = (~np.isnan(ordered)).sum(axis=-1, keepdims=True)
    low = np.take_along_axis(ordered, np.maximum(count - 1, 0) // 2, axis=-1)
    high = np.take_along_axis(ordered, count // 2, axis=-1)  # == low when the count is odd
    middle = (low + high) / 2.0
    return np.where(count > 0, middle, np.nan).astype(x.dtype, copy=False)[..., 0]
