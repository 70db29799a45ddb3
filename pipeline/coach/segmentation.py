"""Streaming repetition segmentation, for any exercise, without knowing which one.

INPUT: feature vectors (C,) one frame at a time (NaN allowed). OUTPUT: a :class:`RepSpan`
(first and last frame) as soon as a rep has ended — at the frame the body is back near its
resting pose, so well within 0.5 s of the rep's end.

Method: an activity signal with hysteresis. Every exercise starts and ends a repetition in
its resting pose and leaves it in between, so how far the body has turned away from the
resting pose rises and falls once per rep whatever the exercise. The activity is the mean
of the two largest rotations (radians) of any body segments (trunk, upper arms, forearms,
thighs, shanks) away from their resting directions, median-filtered over 9 frames: a one-
arm movement moves one or two segments fully, so it is not diluted by the still ones (an
average over all channels would be), one segment stuck in a wrong direction counts half,
and a glitching foot (2-8 frames) is filtered out. A rep starts when the activity rises
``on`` × the typical rep amplitude above the last valley, and ends when it has fallen back
by (1 − ``off``) of its own rise: relative to the valley, not to zero, so a resting pose
learned slightly wrong only raises the baseline. The typical amplitude is the running
median of past reps (an absolute floor before the first). Guards against double counts: a
rep must last ``min_seconds`` and reach ``min_peak_ratio`` of the typical amplitude. The
resting pose follows the body slowly while idle and is re-centred at each rep's end.
We chose this over subsequence DTW against the templates because it needs no template to
find a rep (so it also runs while a coach records a new exercise), costs O(C) per frame;
its rep counts on the joined UI-PRMD streams are in the README ("Coach").
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from pipeline.coach.features import CHANNELS, SEGMENTS

SEGMENT_COLUMNS = np.array(
    [[CHANNELS.index(f"{name}_{axis}") for axis in "xyz"] for name, _, _ in SEGMENTS]
)
"""(S, 3) feature columns of each segment's direction."""


@dataclass(frozen=True)
class RepSpan:
    start: int  # first frame of the rep
    end: int  # last frame of the rep (inclusive)
    peak: float  # peak activity


@dataclass(frozen=True)
class SegmenterConfig:
    on: float = 0.35  # start: this share of the typical amplitude above the last valley
    off: float = 0.3  # end: fallen back to this share of the rep's rise
    floor: float = 0.25  # radians a rep must rise at least (≈ 14°)
    min_seconds: float = 0.6
    min_peak_ratio: float = 0.4
    smooth_frames: int = 9  # median window: longer than a tracking glitch (2-8 frames)
    rest_rate: float = 0.05  # per idle frame, how fast the resting pose follows


class RepSegmenter:
    """Feed ``push(features)`` once per frame; it returns a :class:`RepSpan` when a rep ends."""

    def __init__(self, fps: float = 30.0, config: SegmenterConfig | None = None) -> None:
        self.fps = fps
        self.config = config or SegmenterConfig()
        self.frame = -1
        self.rest: np.ndarray | None = None  # (S, 3) resting segment directions
        self.recent: deque[float] = deque(maxlen=self.config.smooth_frames)
        self.amplitudes: deque[float] = deque(maxlen=7)
        self.active = False
        self.valley = np.inf
        self.valley_frame = 0
        self.start = 0
        self.start_level = 0.0
        self.peak = 0.0

    def typical_amplitude(self) -> float:
        return float(np.median(self.amplitudes)) if self.amplitudes else 0.0

    def activity(self, directions: np.ndarray) -> float:
        """Mean of the two largest segment rotations from rest (radians); 0 when fewer than
        two segments are seen."""
        cos = np.einsum("si,si->s", directions, self.rest)
        cos = cos[np.isfinite(cos)]
        if len(cos) < 2:
            return 0.0
        return float(np.sort(np.arccos(np.clip(cos, -1.0, 1.0)))[-2:].mean())

    def push(self, features: np.ndarray) -> RepSpan | None:
        self.frame += 1
        directions = np.asarray(features, dtype=np.float64)[SEGMENT_COLUMNS]
        if self.rest is None:
            if np.isfinite(directions).all(axis=1).sum() >= 2:
                self.rest = directions.copy()
            return None
        self.recent.append(self.activity(directions))
        level = float(np.median(self.recent))
        cfg = self.config
        if not self.active:
            self._learn_rest(directions, cfg.rest_rate)
            if level < self.valley:
                self.valley, self.valley_frame = level, self.frame
            rise = max(cfg.floor, cfg.on * self.typical_amplitude())
            if level - self.valley > rise:
                self.active, self.peak = True, level
                self.start, self.start_level = self.valley_frame, self.valley
            return None
        self.peak = max(self.peak, level)
        if level - self.start_level > cfg.off * (self.peak - self.start_level):
            return None
        self.active = False
        self.valley, self.valley_frame = level, self.frame
        self._learn_rest(directions, 0.5)  # back at rest: re-centre on it
        amplitude = self.peak - self.start_level
        span = RepSpan(self.start, self.frame, amplitude)
        long_enough = (span.end - span.start + 1) >= cfg.min_seconds * self.fps
        big_enough = amplitude >= cfg.min_peak_ratio * self.typical_amplitude()
        if long_enough and big_enough:
            self.amplitudes.append(amplitude)
            return span
        return None

    def _learn_rest(self, directions: np.ndarray, rate: float) -> None:
        seen = np.isfinite(directions).all(axis=1)
        unknown = seen & ~np.isfinite(self.rest).all(axis=1)
        self.rest[unknown] = directions[unknown]
        both = seen & ~unknown
        moved = self.rest[both] + rate * (directions[both] - self.rest[both])
        self.rest[both] = moved / np.linalg.norm(moved, axis=1, keepdims=True)


def segment(
    values: np.ndarray, fps: float = 30.0, config: SegmenterConfig | None = None
) -> list[RepSpan]:
    """All reps of a recorded feature sequence (T, C), found frame by frame as live."""
    segmenter = RepSegmenter(fps, config)
    spans = [segmenter.push(row) for row in values]
    return [s for s in spans if s is not None]
