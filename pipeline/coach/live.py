"""The coach on a live stream: fused skeletons in, rep results out, frame by frame.

INPUT per frame: kinefit15 positions (15, 3) and confidence (15,) (e.g. a
``FusedSkeleton``'s), or the features of one frame. OUTPUT: a
:class:`~pipeline.coach.coach.RepResult` on the frame a rep ends, else None. Features are kept
in a ring buffer long enough for the longest rep. With templates enrolled the reps are cut by
the :class:`~pipeline.coach.segmentation.TemplateSegmenter` (rebuilt when the library
changes, so a new template needs no restart), without them by the template-free
:class:`~pipeline.coach.segmentation.RepSegmenter`; the library is asked whether it changed
every 0.5 s, not every frame (each ask reads the index's modification time). Frames that come
at their own times (a camera, with frames the worker had no time for) are pushed with their
timestamps (``push_timed``) and put on the coach's own ``fps`` grid first
(:mod:`~pipeline.coach.regrid`), so time in the coach is time in the world.

A rep is a span the segmenter cuts that the coach recognises: an ``unknown`` result is
returned (the worker shows its cue) but is not a rep, so walking into position, fidgeting
or a part of a rep the segmenter mistakes for a movement does not count unless it looks
like an exercise. Nor is a span over which the person went somewhere (walked into view):
where positions come with the features, a span whose pelvis and feet both end more than
:data:`~pipeline.coach.travel.MAX_TRAVEL` trunk lengths from where they began is neither
recognised (it cannot set the focus) nor returned. ``results`` holds the reps, and
``count`` is their number — the same reps ``kinefit score`` lists and the UI-PRMD
evaluation counts. A rep counted while the segmenter's focus was provisional may be taken
back by the next (``withdrawn``, set on the frame of the rep that takes it back): sitting
down before a sit to stand set, with the first half of the first rise, is nearest a
deadlift and is counted as one until the set's first rep shows it was that rep's set-up;
a fidget before a set, seen as a small rep of some exercise, is taken back by a rep that
rises far further (:meth:`~pipeline.coach.segmentation.TemplateSegmenter._unconfirmed`).
"""

from __future__ import annotations

from collections import deque
from itertools import islice

import numpy as np

from pipeline.coach.coach import UNKNOWN, Coach, RepResult
from pipeline.coach.features import Features, compute_features
from pipeline.coach.hysteresis import RepSpan, SegmenterConfig
from pipeline.coach.recognition import Recognition
from pipeline.coach.regrid import COACH_FPS, Regridder
from pipeline.coach.segmentation import MotionAxis, RepSegmenter, TemplateSegmenter
from pipeline.coach.travel import floor_places, walked

MAX_REP_SECONDS = 12.0
CHECK_SECONDS = 0.5  # how often the library is asked whether it changed
NOWHERE = np.full(5, np.nan)  # a frame pushed without positions: no travel measured


class LiveCoach:
    """Segment and score a live stream; ``push`` once per frame (``push_timed`` for frames
    that come at their own times: a camera's)."""

    def __init__(
        self, coach: Coach, fps: float = COACH_FPS, config: SegmenterConfig | None = None
    ) -> None:
        self.coach = coach
        self.fps = fps
        self.config = config
        self.buffer: deque[np.ndarray] = deque(maxlen=int(MAX_REP_SECONDS * fps))
        self.places: deque[np.ndarray] = deque(maxlen=self.buffer.maxlen)  # travel.floor_places
        self.frame = -1
        self.results: list[RepResult] = []  # the reps so far: recognised results only
        # the rep the latest result took back (it was that rep's set-up), else None
        self.withdrawn: RepResult | None = None
        self._axes: list[MotionAxis] | None = None
        self._segmenter: RepSegmenter | TemplateSegmenter | None = None
        self._origin = 0  # stream frame of the current segmenter's first frame
        self._check_every = max(1, int(CHECK_SECONDS * fps))
        self._grid = Regridder(fps)

    @property
    def count(self) -> int:
        """Reps so far (``unknown`` results are not reps)."""
        return len(self.results)

    def ended_at(self, result: RepResult) -> float:
        """When ``result``'s rep ended, in the time of the frames pushed with
        :meth:`push_timed` (s): a rep held for its second half is returned after its end, and
        what was out of view, or where the dashboard marks it, is of the rep's own frames."""
        return self._grid.latest - (self.frame - result.end_frame) / self.fps

    def push(self, positions: np.ndarray, confidence: np.ndarray) -> RepResult | None:
        return self.push_features(*_features_and_place(positions, confidence))

    def push_timed(
        self, positions: np.ndarray, confidence: np.ndarray, timestamp: float
    ) -> list[tuple[RepResult, RepResult | None]]:
        """One frame taken at ``timestamp`` s, on the coach's grid: the results of the grid
        rows it completes (usually one or none), each with the rep it took back
        (``withdrawn``)."""
        return self.push_features_at(timestamp, *_features_and_place(positions, confidence))

    def push_features_at(
        self, timestamp: float, values: np.ndarray, place: np.ndarray | None = None
    ) -> list[tuple[RepResult, RepResult | None]]:
        """:meth:`push_timed` for one frame's features (C,) and place (5,)."""
        width = len(values)
        frame = np.concatenate([values, NOWHERE if place is None else place])
        results = []
        for row in self._grid.rows(timestamp, frame):
            result = self.push_features(row[:width], row[width:])
            if result is not None:
                results.append((result, self.withdrawn))
        return results

    def push_features(
        self, values: np.ndarray, place: np.ndarray | None = None
    ) -> RepResult | None:
        """One frame's features (C,) and, when known, where the person stands
        (:func:`~pipeline.coach.travel.floor_places`, (5,))."""
        self.frame += 1
        self.buffer.append(values)
        self.places.append(NOWHERE if place is None else place)
        segmenter = self._current_segmenter()
        return self._result(segmenter, segmenter.push(values))

    def push_sequence(self, values: np.ndarray, places: np.ndarray | None = None) -> None:
        """Every frame of a recorded feature sequence (T, C) and, when known, where the
        body stands (T, 5); the reps are in ``results``."""
        for i, row in enumerate(values):
            self.push_features(row, None if places is None else places[i])

    def flush(self) -> RepResult | None:
        """The stream ended (a recorded file): score a rep still on its way down."""
        if self._segmenter is None:
            return None
        return self._result(self._segmenter, self._segmenter.flush())

    def _result(
        self, segmenter: RepSegmenter | TemplateSegmenter, span: RepSpan | None
    ) -> RepResult | None:
        if span is None:
            return None
        start, end = span.start + self._origin, span.end + self._origin
        if walked(self._rows(start, end, self.places)):
            return None  # the person went somewhere: no rep, and no verdict on the focus
        rows = Features(self._rows(start, end))
        result = self.coach.score_features(rows, start, end, self.fps, context=span.exercise)
        if isinstance(segmenter, TemplateSegmenter):
            named = None if result.exercise == UNKNOWN else result.exercise
            segmenter.feedback(named, result.nearness)
        self.withdrawn = None
        if result.exercise != UNKNOWN:
            self._withdraw(span.replaces)
            self.results.append(result)
        return result

    def _withdraw(self, set_up: RepSpan | None) -> None:
        """Take back the rep counted last when the segmenter says it was this rep's set-up
        (:meth:`~pipeline.coach.segmentation.TemplateSegmenter._discover`)."""
        if set_up is None or not self.results:
            return
        last = self.results[-1]
        if (last.start_frame, last.end_frame) == (
            set_up.start + self._origin,
            set_up.end + self._origin,
        ):
            self.withdrawn = self.results.pop()

    def _rows(self, start: int, end: int, history: deque[np.ndarray] | None = None) -> np.ndarray:
        """Buffered features (or places) of stream frames start..end (clipped to what is
        buffered)."""
        history = self.buffer if history is None else history
        first = self.frame - len(history) + 1
        return np.array(list(islice(history, max(start - first, 0), max(end - first + 1, 0))))

    def _current_segmenter(self) -> RepSegmenter | TemplateSegmenter:
        """The segmenter for the library as it is: asked every ``CHECK_SECONDS``, not every
        frame (each ask stats the library's index), so a new template counts within 0.5 s."""
        if self._segmenter is not None and self.frame % self._check_every:
            return self._segmenter
        axes = self.coach.motion_axes()
        if self._segmenter is None or axes is not self._axes:
            self._axes, self._origin = axes, self.frame
            if axes:
                self._segmenter = TemplateSegmenter(axes, self._recognise, self.fps, self.config)
            else:
                self._segmenter = RepSegmenter(self.fps, self.config)
        return self._segmenter

    def _recognise(self, start: int, end: int, strict: bool) -> Recognition:
        start, end = start + self._origin, end + self._origin
        if walked(self._rows(start, end, self.places)):
            return Recognition(None)
        return self.coach.recognise(self._rows(start, end), strict=strict, fps=self.fps)


def _features_and_place(
    positions: np.ndarray, confidence: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """One frame's features (C,) and where the person stands (5,)."""
    return (
        compute_features(positions[None], confidence[None]).values[0],
        floor_places(positions[None], confidence[None])[0],
    )
