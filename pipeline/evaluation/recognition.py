"""Score every test rep of one skeleton source with the coach, enrolled from the same source.

Templates are the template people's correct reps seen through the *same* source as the
test (a Kinect-only coach enrols Kinect skeletons): that is how each system would be used,
and it keeps a source's steady errors (a joint placed a few centimetres off) from counting
against it twice. Each rep is scored on its true frames (the simulator's rep boundaries,
so recognition is measured apart from segmentation) with :meth:`Coach.score_features`;
each session is also streamed frame by frame through :class:`LiveCoach` for the
end-to-end count (segmentation + recognition).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from pipeline.coach.coach import Coach
from pipeline.coach.features import Features
from pipeline.coach.live import LiveCoach
from pipeline.coach.templates import Template
from pipeline.evaluation.design import SessionJob

FPS = 30.0


@dataclass(frozen=True)
class SourceSession:
    """One session as one source saw it (what a scoring worker needs)."""

    job: SessionJob
    reps: np.ndarray  # (N, 2)
    values: np.ndarray  # (T, C) features
    places: np.ndarray | None = None  # (T, 5) where the body stands (coach.travel)

    def rep(self, k: int) -> np.ndarray:
        start, end = self.reps[k]
        return self.values[start : end + 1].astype(np.float64)


@dataclass(frozen=True)
class RepRecord:
    source: str
    session: int  # index into the plan's jobs
    rep: int
    exercise: str
    predicted: str
    standard: bool
    cues: tuple[str, ...]
    seconds: float  # time to the result once the rep has ended


@dataclass(frozen=True)
class LiveRecord:
    source: str
    session: int
    reps: int  # done
    segmented: int  # reps the live coach listed (recognised as some exercise)
    counted: int  # of those, recognised as the exercise done
    ms_per_frame: float


def enrol(templates: list[SourceSession]) -> Coach:
    """A coach over the template sessions' correct reps, one group per person."""
    items = []
    for session in templates:
        for k in range(len(session.reps)):
            values = session.rep(k)
            spec = session.job.spec
            template = Template(
                f"p{session.job.person}-{spec.exercise}-{k}",
                spec.exercise,
                True,
                None,
                len(values),
                FPS,
                f"sim:{spec.seed}",
                f"person-{session.job.person}",
            )
            items.append((template, values))
    return Coach.from_features(items)


def score_source(
    source: str,
    templates: list[SourceSession],
    tests: list[tuple[int, SourceSession]],
    *,
    stream: bool,
) -> tuple[list[RepRecord], list[LiveRecord]]:
    """Every rep of ``tests`` (job index, session) scored, and with ``stream`` every
    session streamed through the live coach."""
    coach = enrol(templates)
    if tests:  # warm up (first-call costs are not a recognition's)
        coach.score_features_array(tests[0][1].rep(0))
    reps, live = [], []
    for index, session in tests:
        exercise = session.job.spec.exercise
        for k in range(len(session.reps)):
            values = session.rep(k)
            start = time.perf_counter()
            result = coach.score_features(Features(values), 0, len(values) - 1, FPS, one_rep=True)
            seconds = time.perf_counter() - start
            reps.append(
                RepRecord(
                    source,
                    index,
                    k,
                    exercise,
                    result.exercise,
                    result.standard,
                    tuple(result.cues),
                    seconds,
                )
            )
        if stream:
            live.append(_stream(coach, source, index, session))
    return reps, live


def _stream(coach: Coach, source: str, index: int, session: SourceSession) -> LiveRecord:
    streamer = LiveCoach(coach, FPS)
    start = time.perf_counter()
    places = None if session.places is None else session.places.astype(np.float64)
    streamer.push_sequence(session.values.astype(np.float64), places)
    ms = (time.perf_counter() - start) * 1000 / len(session.values)
    exercise = session.job.spec.exercise
    counted = sum(r.exercise == exercise for r in streamer.results)
    return LiveRecord(source, index, len(session.reps), len(streamer.results), counted, ms)
