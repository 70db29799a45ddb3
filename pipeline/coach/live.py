"""The coach on a live stream: fused skeletons in, rep results out, frame by frame.

INPUT per frame: kinefit15 positions (15, 3) and confidence (15,) (e.g. a
``FusedSkeleton``'s). OUTPUT: a :class:`~pipeline.coach.coach.RepResult` on the frame a rep
ends (features are kept in a ring buffer long enough for the longest rep), else None.
The rep counter counts recognised reps only, so walking into position or fidgeting that
the segmenter mistakes for a movement does not count unless it looks like an exercise.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from pipeline.coach.coach import UNKNOWN, Coach, RepResult
from pipeline.coach.features import Features, compute_features
from pipeline.coach.segmentation import RepSegmenter

MAX_REP_SECONDS = 12.0


class LiveCoach:
    """Segment and score a live stream; ``push`` once per frame."""

    def __init__(self, coach: Coach, fps: float = 30.0) -> None:
        self.coach = coach
        self.fps = fps
        self.segmenter = RepSegmenter(fps)
        self.buffer: deque[np.ndarray] = deque(maxlen=int(MAX_REP_SECONDS * fps))
        self.frame = -1
        self.count = 0
        self.results: list[RepResult] = []

    def push(self, positions: np.ndarray, confidence: np.ndarray) -> RepResult | None:
        self.frame += 1
        values = compute_features(positions[None], confidence[None]).values[0]
        self.buffer.append(values)
        span = self.segmenter.push(values)
        if span is None:
            return None
        first = max(span.start, self.frame - len(self.buffer) + 1)
        rows = list(self.buffer)[first - (self.frame - len(self.buffer) + 1) :]
        result = self.coach.score_features(Features(np.array(rows)), first, span.end, self.fps)
        if result.exercise != UNKNOWN:
            self.count += 1
        self.results.append(result)
        return result
