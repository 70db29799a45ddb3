"""Reps of a recorded file: cut as the live coach cuts them, or the file taken whole."""

from __future__ import annotations

from pipeline.coach.coach import Coach, RepResult
from pipeline.coach.features import compute_features
from pipeline.coach.live import LiveCoach
from pipeline.coach.segmentation import segment
from pipeline.sequence import SkeletonSequence


def split_reps(seq: SkeletonSequence) -> list[tuple[int, int]]:
    """(first, last) frame of each rep, cut without templates (enrolling a new exercise);
    the whole file when it holds fewer than two."""
    canonical = seq.to_kinefit15()
    spans = segment(compute_features(canonical.positions, canonical.confidence).values, seq.fps)
    if len(spans) < 2:
        return [(0, seq.n_frames - 1)]
    return [(s.start, s.end) for s in spans]


def score_file(coach: Coach, seq: SkeletonSequence, *, whole: bool = False) -> list[RepResult]:
    """Score every rep of ``seq`` frame by frame as live (or ``seq`` as one rep with
    ``whole``): the reps the live coach counts, so a movement recognised as no exercise
    (``unknown``) is not listed, as it is not counted live (:mod:`pipeline.coach.live`)."""
    if whole:
        return [coach.score_sequence(seq)]
    canonical = seq.to_kinefit15()
    live = LiveCoach(coach, seq.fps)
    for row in compute_features(canonical.positions, canonical.confidence).values:
        live.push_features(row)
    live.flush()
    return live.results
