"""The coach's grid: frames at their own times → rows at a fixed rate."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.coach.regrid import MAX_GAP_S, Regridder, on_grid


def _signal(t: float) -> np.ndarray:
    """A value linear in time, so interpolation reproduces it exactly."""
    return np.array([2.0 * t, 1.0 - t])


def _rows(grid: Regridder, times) -> list[np.ndarray]:
    return [row for t in times for row in grid.rows(t, _signal(t))]


def test_frames_at_the_grids_rate_come_out_one_row_each_unchanged():
    times = np.arange(90) / 30
    rows = _rows(Regridder(30.0), times)
    assert len(rows) == 90
    np.testing.assert_allclose(rows, [_signal(t) for t in times], atol=1e-12)


@pytest.mark.parametrize("rate", [12.0, 15.0, 60.0, 100.0])
def test_any_steady_rate_comes_out_at_the_grids_times(rate):
    times = np.arange(int(3 * rate) + 1) / rate
    rows = _rows(Regridder(30.0), times)
    assert len(rows) == 91
    np.testing.assert_allclose(rows, [_signal(k / 30) for k in range(91)], atol=1e-12)


def test_frames_missed_unevenly_are_filled_in_at_the_grids_times():
    rng = np.random.default_rng(3)
    times = np.cumsum(rng.uniform(0.04, 0.12, 40))  # a worker at 8-25 frames a second
    rows = _rows(Regridder(30.0), times)
    expected = times[0] + np.arange(len(rows)) / 30
    assert expected[-1] <= times[-1] < expected[-1] + 1 / 30
    np.testing.assert_allclose(rows, [_signal(t) for t in expected], atol=1e-12)


def test_a_missing_value_is_taken_from_the_nearer_frame():
    grid = Regridder(30.0)
    grid.rows(0.0, np.array([0.0, 1.0]))
    rows = grid.rows(0.1, np.array([np.nan, 4.0]))  # three rows: 1/30, 2/30, 3/30 s
    np.testing.assert_allclose(rows, [[0.0, 2.0], [np.nan, 3.0], [np.nan, 4.0]])


def test_a_long_gap_is_not_filled_and_the_grid_starts_again_after_it():
    grid = Regridder(30.0)
    grid.rows(0.0, _signal(0.0))
    after = 0.1 + MAX_GAP_S
    assert len(grid.rows(after, _signal(after))) == 1  # no invented motion across the gap
    assert grid.latest == after
    rows = grid.rows(after + 0.1, _signal(after + 0.1))
    np.testing.assert_allclose(rows, [_signal(after + k / 30) for k in (1, 2, 3)], atol=1e-12)
    assert grid.latest == pytest.approx(after + 3 / 30)


def test_a_clock_that_goes_back_starts_the_grid_again():
    grid = Regridder(30.0)
    _rows(grid, [0.0, 1 / 30, 2 / 30])
    assert [r.tolist() for r in grid.rows(0.0, _signal(0.0))] == [_signal(0.0).tolist()]
    assert len(grid.rows(1 / 30, _signal(1 / 30))) == 1


def test_a_grid_rate_that_is_not_positive_is_refused():
    with pytest.raises(ValueError, match="positive"):
        Regridder(0.0)


def test_a_whole_sequence_goes_on_the_grid_as_frame_by_frame():
    times = np.arange(46) / 15
    values = np.array([_signal(t) for t in times])
    np.testing.assert_allclose(
        on_grid(values, 15.0), [_signal(k / 30) for k in range(91)], atol=1e-12
    )
    assert on_grid(values, 30.0) is not None and (on_grid(values, 30.0) == values).all()
    assert on_grid(np.empty((0, 2)), 15.0).shape == (0, 2)
