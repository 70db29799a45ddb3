"""Reps of a whole recorded set without templates: find the set's resting pose first.

The live template-free segmenter (:class:`pipeline.coach.segmentation.RepSegmenter`) learns
the resting pose from the first idle frames. A set that starts with a set-up (arms raised
and held through a set of squats, arms stretched up before trunk tilts) never returns to
that pose, so it sees one long rep. A recorded file is known whole, so here the rest is
searched for: every pose among the file's slowest frames (people pause at rest) is tried as
the rest, the same hysteresis cuts the reps at returns to it, and the pose whose cut gives
the most reps of a similar length wins (ties: the cut points nearest that pose). Only a set
is trusted: fewer than ``min_reps`` reps of a similar length is no set (a single rep that
moves twice, a hurdle step lifted twice, gives two), and then nothing is returned.
"""

from __future__ import annotations

import warnings

import numpy as np
from scipy.ndimage import median_filter

from pipeline.coach.features import SEGMENT_COLUMNS
from pipeline.coach.hysteresis import Hysteresis, RepSpan, SegmenterConfig
from pipeline.coach.segmentation import rotation_activity

SLOW_QUANTILE = 0.3  # rest candidates: the slowest 30 % of frames
CANDIDATES = 40  # at most this many rest poses tried, spread over the file
SIMILAR = 2.0  # reps within this factor of the median rep length are a set's reps


def _speed(directions: np.ndarray, smooth: int) -> np.ndarray:
    """(T,) mean rotation of the seen segments from the previous frame (radians), median
    filtered; frames with nothing seen are the fastest (never a rest candidate)."""
    cos = np.einsum("tsi,tsi->ts", directions[1:], directions[:-1])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # frames with no segment seen
        step = np.nanmean(np.arccos(np.clip(cos, -1.0, 1.0)), axis=1)
    step = np.concatenate([step[:1], step])
    return _median(np.where(np.isfinite(step), step, np.inf), smooth)


def _held(level: np.ndarray, seen: np.ndarray) -> np.ndarray:
    """``level`` where ``seen``, else the last seen value (the first seen before it): a
    dropped frame is not a return to rest."""
    last_seen = np.maximum.accumulate(np.where(seen, np.arange(len(seen)), -1))
    return level[np.where(last_seen >= 0, last_seen, np.argmax(seen))]


def _median(x: np.ndarray, size: int) -> np.ndarray:
    """Running median, the ends repeated (zero padding would make a rise at the start)."""
    return median_filter(x, size=size, mode="nearest")


def _cut(level: np.ndarray, fps: float, config: SegmenterConfig) -> list[RepSpan]:
    hysteresis = Hysteresis(fps, config, config.floor, adaptive=True)
    spans = [hysteresis.push(i, float(x)) for i, x in enumerate(level)]
    spans.append(hysteresis.flush())
    return [s for s in spans if s is not None]


def _similar(spans: list[RepSpan]) -> int:
    lengths = np.array([s.n_frames for s in spans])
    typical = np.median(lengths)
    return int(np.sum((lengths >= typical / SIMILAR) & (lengths <= SIMILAR * typical)))


def split_by_rest(
    values: np.ndarray,
    fps: float = 30.0,
    config: SegmenterConfig | None = None,
    *,
    min_reps: int = 3,
) -> list[RepSpan]:
    """The reps of a recorded feature sequence (T, C) cut at returns to the set's resting
    pose (module docstring); [] when no pose gives a set of ``min_reps`` similar reps."""
    config = config or SegmenterConfig()
    directions = np.asarray(values, dtype=np.float64)[:, SEGMENT_COLUMNS]
    if len(directions) < 3:
        return []
    seen = np.isfinite(directions).all(axis=2).sum(axis=1) >= 2
    if seen.sum() < 3:
        return []
    speed = _speed(directions, config.smooth_frames)
    slow = np.flatnonzero(speed <= np.quantile(speed[np.isfinite(speed)], SLOW_QUANTILE))
    best: tuple[tuple[int, float], list[RepSpan]] | None = None
    for frame in slow[np.linspace(0, len(slow) - 1, min(CANDIDATES, len(slow))).astype(int)]:
        rest = directions[frame]
        if np.isfinite(rest).all(axis=1).sum() < 2:
            continue
        level = _median(_held(rotation_activity(directions, rest), seen), config.smooth_frames)
        spans = _cut(level, fps, config)
        if len(spans) < min_reps:
            continue
        cuts = np.array([[s.start, s.end] for s in spans])
        key = (_similar(spans), -float(level[cuts].mean()))
        if best is None or key > best[0]:
            best = (key, spans)
    if best is None or best[0][0] < min_reps:
        return []
    return best[1]
