"""Reps of a recorded file: cut as the live coach cuts them, or the file taken whole.

A file taken whole that holds a set (at least ``SET_REPS`` reps cut and recognised, e.g. a
KIMORE recording of five trunk tilts) is judged by its reps, not compared as one movement
with one-rep templates: on UI-PRMD's 10 reps of a person joined into one file
(leave-one-subject-out, 100 files) a whole-file comparison names the exercise of 0.80 of
the files and judges 0.67 right as standard or not; judged by the set's reps, 0.98 and
0.80.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import replace

import numpy as np

from pipeline.coach.coach import Coach, RepResult
from pipeline.coach.features import compute_features
from pipeline.coach.hysteresis import RepSpan, SegmenterConfig
from pipeline.coach.live import LiveCoach
from pipeline.coach.regrid import COACH_FPS, on_grid
from pipeline.coach.rest_search import split_by_rest
from pipeline.coach.segmentation import segment
from pipeline.coach.templates import MIN_SECONDS, Template, seen_frames
from pipeline.coach.travel import floor_places, walked
from pipeline.errors import KinefitError
from pipeline.sequence import SkeletonSequence

SET_REPS = 3  # a file in which this many reps are cut and recognised holds a set
SET_SPREADS = 10.0  # a rep of a set this many of its reps' spreads away is none of them
SET_SECONDS = 8.0  # no rep lasts this long: UI-PRMD's longest 6 s (180 frames, the range
# its reps span), the simulator's 4 s; a span longer is a set that never came back to rest


def split_reps(seq: SkeletonSequence) -> list[tuple[int, int]]:
    """(first, last) frame of each rep, cut without templates (enrolling a new exercise):
    as the live segmenter cuts it, or, when that never sees the body back at rest (no rep,
    or one still going at the file's end: a set begun from a set-up pose it never returns
    to), at returns to the set's own resting pose (:mod:`pipeline.coach.rest_search`); the
    whole file when neither finds a set. A walk (walking into view first) is no rep
    (:mod:`pipeline.coach.travel`). The file is cut on the coach's 30 Hz grid
    (:mod:`pipeline.coach.regrid`); the reps are its own frames again: UI-PRMD's 100 joined
    10-rep streams at 10 Hz were cut into ten reps in 0.79 of streams at their own rate, 0.86
    on the grid (0.85 at the 30 Hz they were recorded at)."""
    values, places = _features_and_places(seq)
    spans = split_features(on_grid(values, seq.fps), COACH_FPS, on_grid(places, seq.fps))
    return [(_file_frame(a, seq), _file_frame(b, seq)) for a, b in spans]


def _file_frame(row: int, seq: SkeletonSequence) -> int:
    """The frame of ``seq`` at a row of the coach's grid."""
    if seq.fps == COACH_FPS:
        return row
    return min(round(row * seq.fps / COACH_FPS), seq.n_frames - 1)


def _features_and_places(seq: SkeletonSequence) -> tuple[np.ndarray, np.ndarray]:
    """(T, C) features and (T, 5) places (:func:`~pipeline.coach.travel.floor_places`) of
    ``seq``'s kinefit15 skeleton: what the live coach reads per frame."""
    canonical = seq.to_kinefit15()
    return (
        compute_features(canonical.positions, canonical.confidence).values,
        floor_places(canonical.positions, canonical.confidence),
    )


def split_features(
    values: np.ndarray, fps: float = 30.0, places: np.ndarray | None = None
) -> list[tuple[int, int]]:
    """:func:`split_reps` on a feature sequence (T, C) and, when known, where the body
    stands (T, 5): a first cut without templates (walks left out), then the set cut again
    as the live coach cuts it, with the first cut's reps as its templates (the
    template-driven segmenter counts far better than the template-free one), and any rep
    shorter than ``short`` of the set's median rep dropped: a part of one (the set's tempo,
    as the live segmenter reads it), not a template."""

    def no_walks(spans: list[RepSpan]) -> list[RepSpan]:
        if places is None:
            return spans
        return [s for s in spans if not walked(places[s.start : s.end + 1])]

    spans = no_walks(segment(values, fps))
    if not spans or _missed_rest(spans, len(values), fps):
        spans = no_walks(split_by_rest(values, fps)) or spans
    if len(spans) < 2:
        return [(0, len(values) - 1)]
    first = [(s.start, s.end) for s in spans]
    cut = _recut(values, first, fps, places) or first
    typical = np.median([b - a + 1 for a, b in cut])
    whole = [(a, b) for a, b in cut if b - a + 1 >= SegmenterConfig().short * typical]
    return whole if len(whole) >= 2 else [(0, len(values) - 1)]


def _missed_rest(spans: list[RepSpan], n_frames: int, fps: float) -> bool:
    """The first cut never saw the set's rest: its one span is still going at the file's
    end (a set begun from a set-up pose it never returns to), or a span is longer than
    any rep (``SET_SECONDS``: a press set begun with the arms hanging, which never come
    back down between reps, is one 10-12 s span)."""
    if len(spans) == 1 and spans[0].end == n_frames - 1:
        return True
    return any(s.n_frames > SET_SECONDS * fps for s in spans)


def _recut(
    values: np.ndarray, spans: list[tuple[int, int]], fps: float, places: np.ndarray | None
) -> list[tuple[int, int]]:
    """The set cut by a live coach whose templates are its own reps ``spans``; [] when that
    finds fewer than two. One person's reps are far closer to each other than people's, so
    the coach's own ``unknown`` threshold would drop real ones (UI-PRMD's joined sets: 18 of
    991 beyond 3 spreads, none beyond 7); a cut rep ``SET_SPREADS`` away is none of them (a
    simulated Arnold press set's lowering of the arms at the end: 110-120 spreads). Each
    rep starts at the latest where the one before it ended, so no frame feeds two
    references: live, each side's detector of KIMORE's alternating trunk tilts starts its
    rep while the other side's is still coming back (reps shared up to half their frames),
    and such references made one person's trunk rotations alternate with pelvis turns (4
    of 9 reps, now 1 of 7) when all five of their sets were enrolled."""
    items = [
        (Template(f"rep-{i}", "set", True, None, b - a + 1, fps, "", "set"), values[a : b + 1])
        for i, (a, b) in enumerate(spans)
    ]
    coach = Coach.from_features(items)
    live = LiveCoach(coach, fps)
    live.push_sequence(values, places)
    live.flush()
    far = SET_SPREADS * coach.models()["set"].spread
    cut = [(r.start_frame, r.end_frame) for r in live.results if r.distance <= far]
    cut = [
        (start if i == 0 else max(start, cut[i - 1][1]), end) for i, (start, end) in enumerate(cut)
    ]
    return cut if len(cut) >= 2 else []


class NotScorable(KinefitError, ValueError):
    """A sequence with nothing to score: no joint seen, or taken as one rep shorter than
    any rep or seen for less. Such a file gave no reps, or a 3-frame part of a squat taken
    whole scored 92, as if it were a rep."""


def check_scorable(seq: SkeletonSequence, *, whole: bool = False) -> SkeletonSequence:
    """``seq`` if :func:`score_file` can score it, else :class:`NotScorable` saying why."""
    seen = int(seen_frames(seq).sum())
    if not seen:
        raise NotScorable("no joint is seen in any frame")
    shortest = MIN_SECONDS * seq.fps
    if whole and seq.n_frames < shortest:
        raise NotScorable(
            f"{seq.n_frames} frame{'s' if seq.n_frames != 1 else ''}"
            f" ({seq.n_frames / seq.fps:.2f} s) is shorter than any rep the coach counts"
            f" ({MIN_SECONDS:g} s), and taken whole the file is one rep"
        )
    if whole and seen < shortest:  # 2 frames of 73 seen scored 53, "good rep"
        raise NotScorable(
            f"a body is seen in {seen} of its {seq.n_frames} frames"
            f" ({seen / seq.fps:.2f} s), less than any rep the coach counts ({MIN_SECONDS:g} s)"
        )
    return seq


def score_file(coach: Coach, seq: SkeletonSequence, *, whole: bool = False) -> list[RepResult]:
    """Score every rep of ``seq`` frame by frame as live: the reps the live coach counts, so
    a movement recognised as no exercise (``unknown``) is not listed, as it is not counted
    live (:mod:`pipeline.coach.live`). As live, the frames go on the coach's 30 Hz grid
    (:mod:`pipeline.coach.regrid`), and the reps' frames are the file's again: UI-PRMD's
    joined 10-rep streams (leave-one-subject-out) taken at 10 Hz instead of their 30 were
    counted exactly in 0.82 of streams cut at their own rate, 0.96 on the grid (30 Hz: 0.97),
    the counted reps' form judged right 0.64 and 0.78; at 15 Hz 0.89 and 0.98. With
    ``whole``, one result: ``seq`` as one rep, or, when it holds a set, the set judged by
    its reps (:func:`judge_set`). Nothing to score is :class:`NotScorable`."""
    check_scorable(seq, whole=whole)
    live = LiveCoach(coach)
    for i, (values, place) in enumerate(zip(*_features_and_places(seq), strict=True)):
        live.push_features_at(i / seq.fps, values, place)
    live.flush()
    reps = [_in_file_frames(r, seq) for r in live.results]
    if not whole:
        return reps
    if len(reps) >= SET_REPS:
        return [judge_set(reps, seq.n_frames)]
    return [coach.score_sequence(seq)]


def _in_file_frames(rep: RepResult, seq: SkeletonSequence) -> RepResult:
    """``rep``, cut on the live coach's grid, in the file's own frames."""
    if seq.fps == COACH_FPS:
        return rep
    return replace(
        rep,
        start_frame=_file_frame(rep.start_frame, seq),
        end_frame=_file_frame(rep.end_frame, seq),
    )


def judge_set(reps: list[RepResult], n_frames: int) -> RepResult:
    """One result for a set of reps spanning ``n_frames``: its most frequent exercise (ties:
    the nearer one), that exercise's reps' median distance, tempo and range of motion and
    mean score, standard when more than half of them are (half: by the mean score), and the
    cues said most often to the reps that share the set's verdict (a set that needs
    correction is told what its faulty reps were told, not "good rep"), with how many reps
    they were said for."""
    by_exercise = Counter(r.exercise for r in reps)
    exercise = min(
        by_exercise,
        key=lambda e: (-by_exercise[e], np.median([r.distance for r in reps if r.exercise == e])),
    )
    mine = [r for r in reps if r.exercise == exercise]
    score = float(np.mean([r.score for r in mine]))
    standard_share = np.mean([r.standard for r in mine])
    standard = bool(standard_share > 0.5 or (standard_share == 0.5 and score >= 50.0))
    said = Counter(cue for r in mine if r.standard == standard for cue in r.cues)
    joints = {cue: j for r in mine for cue, j in zip(r.cues, r.cue_joints, strict=True)}
    told = said.most_common(3)
    rom: dict[str, list[float]] = {}
    for r in mine:
        for joint, degrees in r.rom_deg.items():
            rom.setdefault(joint, []).append(degrees)
    return replace(
        min(mine, key=lambda r: r.distance),
        start_frame=0,
        end_frame=n_frames - 1,
        distance=float(np.median([r.distance for r in mine])),
        score=score,
        standard=standard,
        cues=[f"{cue} ({n} of {len(mine)} reps)" for cue, n in told],
        cue_joints=tuple(joints[cue] for cue, _ in told),
        cue_sides=(),
        tempo_s=float(np.median([r.tempo_s for r in mine])),
        rom_deg={joint: float(np.median(degrees)) for joint, degrees in rom.items()},
        side=Counter(r.side for r in mine).most_common(1)[0][0],
    )
