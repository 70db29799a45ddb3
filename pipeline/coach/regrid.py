"""Frames at whatever times they came → rows at the coach's own fixed rate.

INPUT: one vector per frame (features, and where the person stands) with the frame's
timestamp, s. OUTPUT: zero or more rows per frame on a uniform grid of ``fps`` rows a second,
each interpolated linearly between the frames either side of its time.

Why: the coach counts time in rows — the segmenter's hysteresis and tempo, the templates'
lengths, the form summary's start window and running median — and its templates are 30 Hz.
A camera paces itself: when the worker takes longer than a camera frame (a slower machine, a
heavier 2D model) frames are missed, unevenly, and a stream believed to be 30 Hz runs fast.
Measured on UI-PRMD's joined 10-rep streams (leave-one-subject-out), the frames a worker
keeping up with 12 frames a second (±20 %) would take from a 30 Hz camera: the exact rep
count fell from 0.97 (every frame) to 0.77 pushed as they came, and to 0.87 even at their
true mean rate; put back on a 30 Hz grid it is 0.98. The counted reps' recognition was
0.949 / 0.929 / 0.931 / 0.951 and their form 0.772 / 0.702 / 0.679 / 0.765. At 18 frames a
second: counts 0.97 / 0.90 / 0.92 / 0.96, form 0.772 / 0.747 / 0.747 / 0.774.

A gap longer than :data:`MAX_GAP_S` (the camera stalled, the person was lost) is not filled
with invented motion: the grid starts again at the next frame, as if no time had passed; so
does a clock that goes back. Where a value is NaN in one of the two frames, each row takes
the nearer frame's: a joint lost in one frame is lost in the rows nearest that frame only.
"""

from __future__ import annotations

import numpy as np

COACH_FPS = 30.0  # the coach's grid: the Kinect's rate, and its templates' and UI-PRMD's
MAX_GAP_S = 0.5  # longest gap between frames that is interpolated across


class Regridder:
    """Feed ``rows(timestamp, values)`` once per frame, in time order."""

    def __init__(self, fps: float) -> None:
        if not fps > 0:
            raise ValueError(f"the grid's rate must be positive, not {fps}")
        self.step = 1.0 / fps
        self._last: tuple[float, np.ndarray] | None = None
        self._origin, self._k = 0.0, 0  # the grid's first time, and the next row's number

    def _time(self) -> float:
        return self._origin + self._k * self.step

    @property
    def latest(self) -> float:
        """The time of the last row given (s; before any, the grid's origin)."""
        return self._origin + max(self._k - 1, 0) * self.step

    def rows(self, timestamp: float, values: np.ndarray) -> list[np.ndarray]:
        """The grid rows that fall after the previous frame and up to this one."""
        values = np.asarray(values, dtype=np.float64)
        last, self._last = self._last, (timestamp, values)
        if last is None or not 0 < timestamp - last[0] <= MAX_GAP_S:
            self._origin, self._k = timestamp, 1
            return [values]
        t0, before = last
        out = []
        while (t := self._time()) <= timestamp + 1e-6 * self.step:
            share = min((t - t0) / (timestamp - t0), 1.0)
            if share > 1.0 - 1e-6:  # the row is this frame: its values as they are
                out.append(values)
            else:
                mixed = before + share * (values - before)
                nearer = values if share >= 0.5 else before
                out.append(np.where(np.isfinite(mixed), mixed, nearer))
            self._k += 1
        return out


def on_grid(values: np.ndarray, fps: float, grid_fps: float = COACH_FPS) -> np.ndarray:
    """A whole sequence (T, C) recorded at ``fps``, on the grid as it would be frame by
    frame; unchanged when it is at the grid's rate already."""
    values = np.asarray(values, dtype=np.float64)
    if fps == grid_fps or len(values) == 0:
        return values
    grid = Regridder(grid_fps)
    rows = [row for i, frame in enumerate(values) for row in grid.rows(i / fps, frame)]
    return np.array(rows).reshape(len(rows), *values.shape[1:])
