"""Streaming repetition segmentation, for any exercise, without knowing which one.

INPUT: feature vectors (C,) one frame at a time (NaN allowed). OUTPUT: a :class:`RepSpan`
(first and last frame) as soon as a rep has ended — at the frame the body is back near its
resting pose, so well within 0.5 s of the rep's end.

Both segmenters drive a :class:`~pipeline.coach.hysteresis.Hysteresis` with one number per
frame that rises and falls once per rep (how it cuts, and how templates and the set's
tempo tell a rep that moves twice from two reps: :mod:`pipeline.coach.hysteresis`).

- :class:`TemplateSegmenter` (used whenever templates are enrolled): each enrolled exercise,
  as recorded and mirrored, gives a :class:`MotionAxis` — its templates' resting pose and the
  direction their segments turn in, scaled so the level is 0 at rest and 1 at the templates'
  peak. Projecting on it ignores whatever the exercise does not move: on UI-PRMD lunges the
  arms, held behind the back and tracked badly, drift and jitter by as much as the legs
  move, and swamp any exercise-blind signal. One detector per axis proposes reps; the
  first proposal the coach's recognition confirms (same exercise) picks the *focus*
  detector, and from then on only the focus detector's reps count, so other exercises'
  partial projections and the idle arm's counter-movement cannot add reps (a focus picked
  by a rep only nearest its exercise is provisional: see
  :meth:`TemplateSegmenter._discover`). The focus
  moves to another detector that keeps seeing a larger share of its own templates'
  movement (a change of exercise or side) only when recognition calls that rep the new
  detector's exercise, near its templates (the coach's ``unknown`` threshold; a shallow
  side lunge is seen larger by the inline lunge's axis) and nearer them than the focus's
  last rep was to its own, for a rep begun after the rep counted last (at most
  ``STRADDLE`` of it shared), and
  never to the mirrored twin of a symmetric exercise (the same movement); the rep that
  moves it counts when the new focus's detector cut it, or when it does not overlap the
  rep counted last (another axis's timing differs, its span of a counted rep can reach
  into the next). It moves at once to another exercise's detector whose rep is a far better
  reading of the stream (:meth:`TemplateSegmenter._fits_better`: a squat set joined at its
  bottom read as sit to stands). The focus is dropped when two reps in a row are
  recognised as another exercise. A one-sided exercise's rep that recognition says was
  done with the other limb sets the focus on the other side's detector (both sides' axes
  see part of a lunge); in a set that alternates sides, the other side's rep counts at
  once when the levels and recognition both say it was that side, or the levels alone say
  so plainly (that side's axis saw it ``SIDE_DECISIVE`` times further:
  :meth:`TemplateSegmenter._other_side`). Templates of a one-sided move done with either
  limb are turned to one side before its axis is taken
  (:func:`pipeline.coach.sides.one_side`).
- :class:`RepSegmenter` (no templates, e.g. while a coach records a new exercise): the mean
  of the two largest rotations (radians) of any body segments away from a resting pose
  learnt while idle, median-filtered over 9 frames: a one-arm movement moves one or two
  segments fully, so it is not diluted by the still ones, and a glitching foot (2-8
  frames) is filtered out; its thresholds follow the running median of past reps. A whole
  recorded set that never comes back to the pose it began in is cut by
  :mod:`pipeline.coach.rest_search` instead.

Rep counts of both on the joined UI-PRMD streams are in the README ("Coach").
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, replace
from functools import partial
from itertools import islice

import numpy as np

from pipeline.coach.features import DIRECTION_COLUMNS, SEGMENT_COLUMNS, START_FRAMES, Features
from pipeline.coach.form import running_median
from pipeline.coach.hysteresis import Hysteresis, RepSpan, SegmenterConfig
from pipeline.coach.phase import phase
from pipeline.coach.recognition import Recognition
from pipeline.coach.sides import filled, one_side, one_sided, rest_and_peak
from pipeline.median import nanmedian


def rotation_activity(directions: np.ndarray, rest: np.ndarray) -> np.ndarray:
    """Mean of the two largest segment rotations (radians) of ``directions`` (..., S, 3)
    from ``rest`` (S, 3); 0 where fewer than two segments are seen."""
    cos = np.einsum("...si,si->...s", directions, rest)
    with np.errstate(invalid="ignore"):
        angles = np.where(np.isfinite(cos), np.arccos(np.clip(cos, -1.0, 1.0)), -np.inf)
    top = np.sort(angles, axis=-1)[..., -2:]
    return np.where(np.isfinite(top).all(axis=-1), top.mean(axis=-1), 0.0)


def largest_turn(values: np.ndarray, smooth_frames: int = SegmenterConfig.smooth_frames) -> float:
    """How far a recorded move goes (radians): the largest :func:`rotation_activity` from
    its starting pose (the median of its first frames), median-filtered over
    ``smooth_frames`` so that a sensor's glitch is no movement; 0 when fewer than two
    segments are seen."""
    directions = np.asarray(values, dtype=np.float64)[:, SEGMENT_COLUMNS]
    with np.errstate(all="ignore"):
        rest = nanmedian(directions[:START_FRAMES], axis=0)
        rest = rest / np.linalg.norm(rest, axis=1, keepdims=True)
    level = running_median(rotation_activity(directions, rest)[:, None], smooth_frames)
    return float(np.nanmax(level, initial=0.0))


def _overlap(a: RepSpan, b: RepSpan) -> float:
    """Overlap of two spans as a share of the shorter one."""
    shared = min(a.end, b.end) - max(a.start, b.start) + 1
    return max(shared, 0) / min(a.n_frames, b.n_frames)


class RepSegmenter:
    """Template-free: feed ``push(features)`` once per frame; a :class:`RepSpan` when a rep
    ends."""

    def __init__(self, fps: float = 30.0, config: SegmenterConfig | None = None) -> None:
        self.config = config or SegmenterConfig()
        self.frame = -1
        self.rest: np.ndarray | None = None  # (S, 3) resting segment directions
        self.recent: deque[float] = deque(maxlen=self.config.smooth_frames)
        self.hysteresis = Hysteresis(fps, self.config, self.config.floor, adaptive=True)

    def push(self, features: np.ndarray) -> RepSpan | None:
        self.frame += 1
        directions = np.asarray(features, dtype=np.float64)[SEGMENT_COLUMNS]
        if self.rest is None:
            if np.isfinite(directions).all(axis=1).sum() >= 2:
                self.rest = directions.copy()
            return None
        self.recent.append(float(rotation_activity(directions, self.rest)))
        if not self.hysteresis.active:
            self._learn_rest(directions, self.config.rest_rate)
        span = self.hysteresis.push(self.frame, float(np.median(self.recent)))
        if self.hysteresis.ended:
            self._learn_rest(directions, 0.5)  # a rep just ended: back at rest, re-centre
        return span

    def flush(self) -> RepSpan | None:
        return self.hysteresis.flush()

    def _learn_rest(self, directions: np.ndarray, rate: float) -> None:
        seen = np.isfinite(directions).all(axis=1)
        unknown = seen & ~np.isfinite(self.rest).all(axis=1)
        self.rest[unknown] = directions[unknown]
        both = seen & ~unknown
        moved = self.rest[both] + rate * (directions[both] - self.rest[both])
        self.rest[both] = moved / np.linalg.norm(moved, axis=1, keepdims=True)


@dataclass(frozen=True)
class MotionAxis:
    """How an exercise's templates move: level = gain · (directions − rest), 0 at the
    templates' resting pose and 1 at their peak."""

    exercise: str
    mirrored: bool
    rest: np.ndarray  # (S·3,) segment directions at rest
    gain: np.ndarray  # (S·3,) peak − rest, divided by its squared norm
    curves: tuple[np.ndarray, ...] = ()  # each template's level, frame by frame
    either_side: bool = False  # its templates were done with both limbs (turned: sides.one_side)


def motion_axes(exercises: dict[str, list[np.ndarray]]) -> list[MotionAxis]:
    """Each exercise's axis as recorded and mirrored, from its templates' features (T, C)
    (the median resting pose and peak over templates, so one odd recording cannot steer
    it), with each template's level on it (the same on the mirrored axis, which sees the
    templates mirrored)."""
    axes = []
    for name, recorded in exercises.items():
        templates = one_side(recorded)
        either_side = any(a is not b for a, b in zip(templates, recorded, strict=True))
        found = [rp for rp in (rest_and_peak(v) for v in templates) if rp is not None]
        if not found:
            continue
        rows = np.vstack(
            [np.median([r for r, _ in found], axis=0), np.median([p for _, p in found], axis=0)]
        )
        rest, peak = rows[:, DIRECTION_COLUMNS]
        step = peak - rest
        if np.dot(step, step) <= 1e-6:
            continue
        gain = step / np.dot(step, step)
        curves = tuple(
            np.ascontiguousarray((filled(v)[:, DIRECTION_COLUMNS] - rest) @ gain)
            for v in templates
            if len(v) >= 2
        )
        for mirrored, pose in ((False, Features(rows)), (True, Features(rows).mirrored())):
            rest, peak = pose.values[:, DIRECTION_COLUMNS]
            step = peak - rest
            gain = step / np.dot(step, step)
            axes.append(MotionAxis(name, mirrored, rest, gain, curves, either_side))
    return axes


Recognise = Callable[[int, int, bool], Recognition]
"""(first, last frame, strict) → the recognised exercise or None, done mirrored, how near;
``strict``: None when no template is close (the coach's ``unknown`` threshold), else the
nearest."""


SETUP_TURN = 1.0  # a set-up brings the pose this much nearer the templates' rest (a
# segment turned by 60°: the chord of a unit direction) ...
SETUP_ARRIVAL = 1 / 3  # ... and arrives there: at most this share of where it came from
UNDER_WAY = 0.25  # a set-up is looked for until the level is this share of the way up
REUSE_LONGER = 1.25  # a span this much longer than one recognised is recognised anew
SIDE_DECISIVE = 4.0  # the other side's axis seen this many times further: that side's rep
STRADDLE = 0.25  # a span sharing more of itself with the rep counted last cannot move the focus
RIVAL_MARGIN = 2.0  # how many times nearer its templates another reading of a rep must be
RIVAL_PATIENCE = 2  # ...in as many of the focus's reps running
OPPOSED_COSINE = -0.3  # an exercise whose mirrored axis points this far against its own
# is done to either side along one line (a trunk tilt or turn: KIMORE's −0.50 to −0.88);
# UI-PRMD's one-sided moves lie across their mirror images (−0.03 to +0.57)


class TemplateSegmenter:
    """One detector per :class:`MotionAxis`, a focus chosen by recognition (module
    docstring). ``recognise`` is called once per new span while no focus is set; after, only
    for another detector's span that may be a better reading (:meth:`_fits_better`) or that
    would move the focus."""

    def __init__(
        self,
        axes: list[MotionAxis],
        recognise: Recognise,
        fps: float = 30.0,
        config: SegmenterConfig | None = None,
    ) -> None:
        if not axes:
            raise ValueError("TemplateSegmenter needs at least one motion axis")
        self.axes, self.recognise = axes, recognise
        self.config = cfg = config or SegmenterConfig()
        self.rest = np.array([a.rest for a in axes])
        self.gain = np.array([a.gain for a in axes])
        self.asymmetric = self._asymmetric(axes)
        opposed = self._opposed(axes)
        self.opposed = np.array([a.exercise in opposed for a in axes])
        self.detectors = [
            Hysteresis(
                fps,
                cfg,
                cfg.axis_floor,
                adaptive=False,
                phase=partial(self._phase, d),
                tempo=partial(self._tempo, d),
            )
            for d in range(len(axes))
        ]
        self.recent: deque[np.ndarray] = deque(maxlen=cfg.smooth_frames)
        self.levels: deque[np.ndarray] = deque(maxlen=int(cfg.history_seconds * fps))
        # each frame's segment directions as each axis sees them (unseen: its rest), kept as
        # long as the levels
        self.poses: deque[np.ndarray] = deque(maxlen=int(cfg.history_seconds * fps))
        self.last_seen = np.full(self.rest.shape[1], np.nan)
        self.frame = -1
        self.focus: int | None = None
        # the rep that set the focus when it was named only as the nearest exercise, until
        # another rep confirms it (None: the focus is not provisional)
        self.provisional_rep: RepSpan | None = None
        self.better: dict[int, int] = {}  # other detectors' rises above the focus's, counted
        self.misses = 0  # reps in a row recognised as another exercise
        # how near its templates the focus's last rep was (Recognition.nearness); None: not
        # told, or that rep was recognised as another exercise
        self.focus_nearness: float | None = None
        self.rivals: dict[int, int] = {}  # detectors reading the set better, focus reps running
        self.rivals_now: set[int] = set()  # ...of them, those seen since the focus's last hit
        self.emitted: RepSpan | None = None
        self.peaks = [deque(maxlen=3) for _ in axes]  # each detector's last rises
        self.checked: list[tuple[RepSpan, bool, tuple[str | None, bool]]] = []
        self.lengths: dict[str, deque[int]] = {}  # per exercise, its last reps' lengths

    @property
    def provisional(self) -> bool:
        """The focus was set by a rep only nearest its exercise (:meth:`_discover`)."""
        return self.provisional_rep is not None

    @staticmethod
    def _opposed(axes: list[MotionAxis]) -> set[str]:
        """Exercises done to either side along one line (``OPPOSED_COSINE``): a tilt to
        the left moves the right tilt's axis below its rest, by as much as the right tilt
        moves it up. For these a level below 0 is the other side's movement, not rest, so
        it is held at 0: otherwise the other side's peak was the valley a rep rose from,
        and a set alternating sides (KIMORE's nine trunk tilts, enrolled as nine
        references) was cut into five spans of a tilt and a half."""
        gains: dict[str, dict[bool, np.ndarray]] = {}
        for a in axes:
            gains.setdefault(a.exercise, {})[a.mirrored] = a.gain
        return {
            name
            for name, g in gains.items()
            if len(g) == 2
            and g[False] @ g[True]
            < OPPOSED_COSINE * np.linalg.norm(g[False]) * np.linalg.norm(g[True])
        }

    @staticmethod
    def _asymmetric(axes: list[MotionAxis]) -> set[str]:
        """Exercises whose mirrored axis differs from the recorded one (one-sided moves):
        for these the side recognised must match the detector's too. The mirrored axis is
        the recorded one mirrored, so this is :func:`~pipeline.coach.sides.one_sided` of
        the recorded axis's direction, the test the coach reports a rep's side by."""
        return {a.exercise for a in axes if not a.mirrored and one_sided(a.gain)}

    def push(self, features: np.ndarray) -> RepSpan | None:
        self.frame += 1
        x = np.asarray(features, dtype=np.float64)[DIRECTION_COLUMNS]
        self.last_seen = np.where(np.isfinite(x), x, self.last_seen)
        x = np.where(np.isfinite(self.last_seen), self.last_seen, self.rest)  # unseen: at rest
        self.poses.append(x)
        self.recent.append(np.einsum("dk,dk->d", self.gain, x - self.rest))
        levels = np.median(np.array(self.recent), axis=0)
        levels = np.where(self.opposed, np.maximum(levels, 0.0), levels)  # see _opposed
        self.levels.append(levels)
        out = None
        for d, detector in enumerate(self.detectors):
            span = detector.push(self.frame, float(levels[d]))
            if span is not None and out is None:
                out = self._consider(d, self._after_set_up(d, span))
        return out

    def flush(self) -> RepSpan | None:
        """The stream ended: the focus's rep on its way down (or any detector's) ends."""
        out = None
        for d, detector in enumerate(self.detectors):
            span = detector.flush()
            if span is not None and out is None:
                out = self._consider(d, self._after_set_up(d, span))
        return out

    def feedback(self, exercise: str | None, nearness: float | None = None) -> None:
        """What the coach recognised the last emitted rep as (None: no exercise, which is
        not counted either way), and how near its templates: two reps in a row of another
        exercise release the focus, another detector takes it only with a rep nearer its
        own templates (:meth:`_fits_better`), and a rep of the focus's exercise after the
        one that set a provisional focus confirms it (:meth:`_discover`)."""
        if self.focus is None or exercise is None:
            return
        mine = exercise == self.axes[self.focus].exercise
        self.misses = 0 if mine else self.misses + 1
        if mine:  # a miss says nothing of how well the focus fits: the misses decide
            if self.emitted != self.provisional_rep:
                self.provisional_rep = None  # another rep of the focus's exercise: the set's
            self.focus_nearness = nearness
            self.rivals = {d: n for d, n in self.rivals.items() if d in self.rivals_now}
            self.rivals_now = set()
        if self.misses >= 2:
            self.focus, self.provisional_rep = None, None

    def _consider(self, d: int, span: RepSpan) -> RepSpan | None:
        self.peaks[d].append(span.peak)
        taken = self._takes_over(d, span)
        if not taken and self._fits_better(d, span):
            self._count_rival(d)
            taken = self.rivals[d] >= RIVAL_PATIENCE
        if taken:
            last = self.emitted
            set_up = self._unconfirmed(span)  # the rep counted last, while provisional
            if set_up is None and last is not None and _overlap(span, last) > STRADDLE:
                set_up = last
            self._set_focus(d)
            return replace(self._emit(d, span), replaces=set_up)
        if self.emitted is not None and _overlap(span, self.emitted) > 0.5:
            return None
        if self.focus is not None:
            if d == self.focus:
                unconfirmed = self._unconfirmed(span)
                return replace(self._emit(d, span), replaces=unconfirmed)
            if self._other_side(d, span):
                self._set_focus(d)  # alternating sides: this rep was done with the other limb
                return self._emit(d, span)
            if self._below_focus(span) or self._twin(d):
                return None
            self.better[d] = self.better.get(d, 0) + 1  # this axis sees more of the movement
            if self.better[d] < self.config.focus_patience:
                return None
            if self.emitted is not None and _overlap(span, self.emitted) > STRADDLE:
                return None  # begun inside the rep counted last: not a new exercise's rep
            best = self._best_fit()
            if not (self._confirmed(best, span) and self._nearer_than_focus(span)):
                return None  # a similar exercise's axis, not a change of exercise
            self._set_focus(best)  # recognition called this rep the new focus's exercise
            if d == best or self.emitted is None or _overlap(span, self.emitted) == 0:
                return self._emit(best, span)
            return None  # another axis's timing: it may reach into the rep counted last
        return self._discover(d, span)

    def _discover(self, d: int, span: RepSpan) -> RepSpan | None:
        """With no focus: a span that rises ``discover_rise`` and that recognition names as
        detector ``d``'s exercise sets the focus and counts. Named only as the nearest
        exercise (beyond the coach's ``unknown`` threshold: an incorrect set may have no rep
        within it), the focus is *provisional* until another rep is recognised as its
        exercise (:meth:`feedback`: a span of its detector that is no exercise, or one
        the coach names another, does not confirm it; a rep that rises far further takes
        it back, :meth:`_unconfirmed`): a
        rep of another detector that recognition names strictly, and that rose further along
        its own axis than the focus's reps did, takes it over at once. A simulated sit to
        stand begins standing: sitting down and the first rise were nearest a deadlift
        (2.2× its threshold, a deep squat 1.06× as near) and set the focus there, and the
        deadlift's detector, whose rest is standing, cut the next reps from mid-rise to
        mid-rise, each scored about 5, until two of them had been recognised as sit to
        stand. The rep that takes the focus over ``replaces`` the provisional one when it
        shares more than ``STRADDLE`` of itself with it: that was its set-up, part of this
        rep (sitting down with the first half of the first rise), not a rep of its own."""
        if span.peak < self.config.discover_rise:
            return None
        # strictly recognition names the exercise it names anyway, or none
        provisional = self._recognised(span, strict=True)[0] is None
        named = self._named(d, span, strict=not provisional)
        if named is None:
            return None
        self._set_focus(named)
        emitted = self._emit(named, span)
        self.provisional_rep = emitted if provisional else None
        return emitted

    def _unconfirmed(self, span: RepSpan) -> RepSpan | None:
        """The rep that set a provisional focus, when ``span``, the next rep counted, rose
        more than 1 / ``min_peak_ratio`` times as far along its axis: a fidget before the
        set, not one of its reps, and taken back. Side on (90°), the fused far leg swings
        while its bone lengths settle, in the first 2-3 s: a rise of 0.2-0.3 of a hurdle
        step's, nearest a hurdle step, counted (scored 0) before a squat, hurdle step or
        lateral raise set whose reps rose 1.0-1.4."""
        rep = self.provisional_rep
        if rep is None:
            return None
        return rep if rep.peak < self.config.min_peak_ratio * span.peak else None

    def _takes_over(self, d: int, span: RepSpan) -> bool:
        """The focus is provisional (:meth:`_discover`), and detector ``d`` of another
        exercise cut a rep that rose further along its axis than the focus's reps did (or
        that is a far better reading: :meth:`_far_nearer`) and that recognition names
        strictly as its exercise. Asked before the overlap with the
        rep counted last is: the live simulator's first sit-to-stand rep shared 54 % of
        itself with the set-up counted as a deadlift. The focus exercise's other side is
        left to :meth:`_other_side`: in a set that alternates sides its rep is the next
        rep, not a set-up."""
        if not self.provisional or self.focus is None:
            return False
        if self.axes[d].exercise == self.axes[self.focus].exercise:
            return False
        if self._below_focus(span) and not self._far_nearer(span):
            return False
        return self._confirmed(d, span)

    def _far_nearer(self, span: RepSpan) -> bool:
        """``span`` is ``RIVAL_MARGIN`` times nearer its templates than the focus's last
        rep was to the focus's: a reading of the stream so much better that how far it
        rose does not matter. A simulated sit to stand with incomplete rises: sitting down
        and the first half-rise were a deadlift beyond its templates (2.0 of its distance),
        the first rep a sit to stand at 0.04, but it rose less along its axis than the
        set-up along the deadlift's, and the deadlift's detector cut the set mid-rise to
        mid-rise (4 reps for 3, each scored 0-1)."""
        if self.focus_nearness is None:
            return False
        return self._recognised(span, strict=True).nearness * RIVAL_MARGIN <= self.focus_nearness

    def _fits_better(self, d: int, span: RepSpan) -> bool:
        """Detector ``d`` of another exercise cut a rep that recognition names strictly and
        ``RIVAL_MARGIN`` times nearer its own templates than the focus's last rep was to the
        focus's: the stream read the other way, which takes the focus once it did so during
        ``RIVAL_PATIENCE`` of the focus's reps running (:meth:`_count_rival`). Asked only
        when the focus's last rep was beyond its exercise's ``unknown`` distance (named only
        as nearer it than any other), or when ``span`` holds that whole rep and more (a part
        of a rep does not decide for the whole), so recognition is not run for every other
        detector's span.

        - A deep squat set joined at its bottom (a worker started mid-set, templates
          enrolled mid-set) was cut from bottom to bottom by the sit to stand's detector,
          whose rest is seated: each span was nearest a sit to stand at 1.6 of its distance
          (every rep scored 0-12), the squat's reps, standing to standing, a squat at 0.07.
          As the sit to stand's detector rose further along its axis than the squat's did
          along its own, the squat's reps never took the focus: the whole set was counted
          as sit to stands.
        - An Arnold press joined mid-rep: its press, the second half of each rep, is a
          shoulder press at 0.36-0.48 of its distance, and set the focus there; the whole
          reps, each holding such a press, are Arnold presses at 0.09.
        - Why twice: UI-PRMD subject 5's incorrect scaptions are 0.9-1.6 of that distance,
          and one 38-frame span of the shoulder extension's detector (the arm lowered past
          the rest) was an extension at 0.21; taken at once, it moved the focus there, and
          the extension's next spans, no exercise, lost the set's last five reps."""
        if self.focus is None or self.focus_nearness is None:
            return False
        if self.axes[d].exercise == self.axes[self.focus].exercise:
            return False
        last = self.emitted
        whole = (
            last is not None
            and span.start <= last.start
            and span.end >= last.end
            and span.n_frames > last.n_frames
        )
        if not (whole or self.focus_nearness > 1.0) or span.peak < self.config.discover_rise:
            return False
        found = self._recognised(span, strict=True)
        near_enough = found.nearness * RIVAL_MARGIN <= self.focus_nearness
        return near_enough and self._named(d, span, strict=True) == d

    def _count_rival(self, d: int) -> None:
        """Detector ``d`` read the stream better during the focus's rep running: once per
        focus rep, so a miss (a rep the coach named another exercise) neither breaks nor
        extends the run (:meth:`feedback` ends it at the focus's next hit without ``d``)."""
        if d not in self.rivals_now:
            self.rivals[d] = self.rivals.get(d, 0) + 1
            self.rivals_now.add(d)

    def _below_focus(self, span: RepSpan) -> bool:
        """``span`` rose no further along its axis than the focus's reps typically do along
        theirs (the median of its last rises; none yet when recognition just chose the side)."""
        focus_peaks = self.peaks[self.focus]
        return bool(focus_peaks) and span.peak <= float(np.median(focus_peaks))

    def _other_side(self, d: int, span: RepSpan) -> bool:
        """Detector ``d`` is the focus exercise's other side (a one-sided exercise), its rep
        is not the rep counted last (at most half of it shared, as :meth:`_consider` asks;
        reps done back to back share their edges), the body got further along its axis
        than along the focus's, and recognition calls it that exercise done with that
        side: a set that alternates sides (left lunge, right lunge) counts every rep, not
        only the focus side's. Both must agree: on a lunge both legs move, and recognition
        alone calls the side of some of one person's same-side lunges either way. Unless
        the levels alone are decisive (``SIDE_DECISIVE``): an arm exercise's other arm
        moved and the focus's stayed (UI-PRMD's incorrect abductions alternating arms: the
        other axis 12-20 times further, but recognition called those reps scaptions, and
        sets of 10 counted 6-9; on lunges the two axes are within 2× of each other)."""
        focus = self.axes[self.focus]
        if self.axes[d].exercise != focus.exercise or focus.exercise not in self.asymmetric:
            return False
        if span.peak < self.config.discover_rise:
            return False
        reach, focus_reach = self._reach(d, span), self._reach(self.focus, span)
        if reach <= focus_reach:
            return False
        return reach >= SIDE_DECISIVE * focus_reach or self._named(d, span) == d

    def _twin(self, d: int) -> bool:
        """Detector ``d`` is the focus exercise mirrored, and the exercise is symmetric:
        the same movement, so seeing more of it is noise, not a change of side."""
        exercise = self.axes[d].exercise
        return exercise == self.axes[self.focus].exercise and exercise not in self.asymmetric

    def _confirmed(self, d: int, span: RepSpan) -> bool:
        """Recognition calls ``span`` detector ``d``'s exercise (and side, if one-sided),
        and strictly: the focus moves away from the exercise being counted only for a rep
        near the new one's templates. The nearest exercise is not enough: another
        exercise's axis whose rest is the focus's peak (the internal-external rotation's
        arm held out, for an abduction) cuts a span from one rep's top to the next one's,
        which is like no exercise and nearest the rotation: a subject's abduction set
        then counted half a rep out of phase for six reps."""
        return self._named(d, span, strict=True) == d

    def _nearer_than_focus(self, span: RepSpan) -> bool:
        """``span`` is nearer its templates than the focus's last rep was to the focus's.
        An Arnold press's press (the second half of each rep) is a shoulder press at
        0.36-0.48 of its ``unknown`` distance, and the press's axis rose further than the
        Arnold press's: the simulator's fifth Arnold press and every one after were counted
        as shoulder presses, while the whole reps were Arnold presses at 0.09."""
        if self.focus_nearness is None:
            return True
        return self._recognised(span, strict=True).nearness < self.focus_nearness

    def _named(self, d: int, span: RepSpan, strict: bool = False) -> int | None:
        """The detector of the exercise and side recognition calls detector ``d``'s
        ``span``: ``d`` itself, its mirrored twin when recognition says a one-sided exercise
        was done with the other limb (both sides' axes see part of a lunge; the templates
        tell the side better than which axis rose first), or None (another exercise)."""
        exercise, mirrored, _ = self._recognised(span, strict)
        axis = self.axes[d]
        if exercise != axis.exercise:
            return None
        if axis.exercise not in self.asymmetric:
            return d
        twins = [k for k, a in enumerate(self.axes) if a.exercise == exercise and k != d]
        if axis.either_side and twins:  # recognition matched a template of the rep's side
            return max((d, twins[0]), key=lambda k: self._reach(k, span))
        if mirrored == axis.mirrored:
            return d
        return twins[0] if twins else None

    def _reach(self, d: int, span: RepSpan) -> float:
        """How far along detector ``d``'s axis the body got during ``span`` (its highest
        level: 0 at its templates' rest, 1 at their peak)."""
        kept = self._levels_between(max(span.start, self._first_kept), span.end)
        return max(row[d] for row in kept) if kept else 0.0

    @property
    def _first_kept(self) -> int:
        """The first frame whose levels are still kept (``history_seconds``)."""
        return self.frame - len(self.levels) + 1

    def _levels_between(self, start: int, end: int) -> list[np.ndarray]:
        """The detectors' levels kept for frames ``start``..``end`` (inclusive)."""
        return self._kept(self.levels, start, end)

    def _kept(self, history: deque[np.ndarray], start: int, end: int) -> list[np.ndarray]:
        """Rows of a per-frame ``history`` (levels, poses) for frames ``start``..``end``."""
        first = self._first_kept
        return list(islice(history, max(start - first, 0), max(end - first + 1, 0)))

    def _phase(self, d: int, start: int, end: int, start_level: float) -> float | None:
        """The share of its templates detector ``d``'s rep start..end covers
        (:mod:`pipeline.coach.phase`); None (not asked) for detectors other than the focus
        once one is set, or when the rep began before the levels kept."""
        if (self.focus is not None and d != self.focus) or start < self._first_kept:
            return None
        candidate = np.array([row[d] for row in self._levels_between(start, end)]) - start_level
        return phase(candidate, list(self.axes[d].curves))

    def _after_set_up(self, d: int, span: RepSpan) -> RepSpan:
        """``span`` of detector ``d``, begun where a set-up arrived at its templates'
        resting pose. The level sees only the exercise's own movement, so a set-up it hardly
        moves (a shoulder press begun with the arms hanging: the forearms swing up to the
        shoulders as the press begins) opened the rep and was judged part of it (the
        simulator's first presses scored 0-1, the others 60-80). Looked for until the level
        is ``UNDER_WAY`` up (a slow set-up still arrives after the level has left the
        bottom): a turn of at least ``SETUP_TURN`` toward that pose that arrives near it
        (the simulator's: 2.2-3.1, arriving at 0.2-0.8; a lateral raise passing the press's
        rest pose: 1.0-1.2, still 0.9 or more from it); the rep then starts at the frame
        nearest that pose. Else the start stays, as a person who stands a little
        differently from the templates' people may come nearer their rest as the rep
        begins. Distances are of the 9-frame median, so a glitch is none."""
        first = max(span.start, self._first_kept)
        level = np.array([row[d] for row in self._levels_between(first, span.end)])
        if level.size < 2:
            return span
        under_way = int(np.argmax(level - level[0] >= UNDER_WAY * (level.max() - level[0])))
        poses = np.array([row[d] for row in self._kept(self.poses, first, first + under_way)])
        off = np.linalg.norm(poses - self.rest[d], axis=1)[:, None]
        off = running_median(off, self.config.smooth_frames)[:, 0]
        nearest = int(np.argmin(off))
        arrived, came_from = off[nearest], float(np.max(off[: nearest + 1]))
        if came_from - arrived < SETUP_TURN or arrived > SETUP_ARRIVAL * came_from:
            return span
        return replace(span, start=first + nearest)

    def _tempo(self, d: int) -> float | None:
        """The focus exercise's typical rep length (median of its last reps, either side:
        a part-rep cut by the other side's detector is a part too); None for other
        exercises' detectors and until the exercise has emitted one. Kept while the focus
        is on another exercise and back (two reps of an incorrect set recognised as
        another exercise drop the focus; the set's tempo is still the set's)."""
        if self.focus is None or self.axes[d].exercise != self.axes[self.focus].exercise:
            return None
        lengths = self.lengths.get(self.axes[d].exercise)
        return float(np.median(lengths)) if lengths else None

    def _best_fit(self) -> int:
        """Of the detectors that keep seeing more than the focus, the one whose rises come
        closest to its templates' own (1: log-distance, so 0.5 and 2 are equally far)."""
        contenders = [d for d, n in self.better.items() if n >= self.config.focus_patience - 1]
        return min(contenders, key=lambda d: abs(np.log(max(np.median(self.peaks[d]), 1e-6))))

    def _set_focus(self, d: int) -> None:
        self.focus, self.misses, self.better, self.provisional_rep = d, 0, {}, None
        self.focus_nearness, self.rivals, self.rivals_now = None, {}, set()

    def _recognised(self, span: RepSpan, strict: bool = False) -> Recognition:
        """Recognition of ``span``, reused for spans that mostly overlap one checked
        already (several detectors usually propose the same rep), unless ``span`` is
        ``REUSE_LONGER`` × longer: a part of a rep does not decide for the whole (the arms
        overhead in a KIMORE arm lift looked like its trunk tilt, so every lift was counted
        as half-reps of other exercises; UI-PRMD's joined streams 0.96 → 0.97 counted
        exactly, a scaption stream's first rep no longer named after its 29-frame part).
        Nor does a longer span that was like nothing (nearness above 1) decide for a cut
        ``REUSE_LONGER`` × shorter: side on, a shoulder press's first span with its
        set-up was 7.4 times its distance from any template, and the twin axis's cut of
        the press alone, which is a press, was lost with it."""
        for seen, was_strict, result in self.checked:
            if (
                was_strict == strict
                and _overlap(span, seen) > 0.8
                and span.n_frames <= REUSE_LONGER * seen.n_frames
                and not (seen.n_frames > REUSE_LONGER * span.n_frames and result.nearness > 1)
            ):
                return result
        result = self.recognise(span.start, span.end, strict)
        self.checked = [*self.checked[-7:], (span, strict, result)]
        return result

    def _emit(self, d: int, span: RepSpan) -> RepSpan:
        exercise, start, last = self.axes[d].exercise, span.start, self.emitted
        if self.opposed[d] and last is not None and last.exercise == exercise:
            # no frame in two reps: done side after side, a rep starts its lead before it
            # leaves rest, while the other side's is still coming back
            start = min(max(start, last.end), span.end)
        self.emitted = RepSpan(start, span.end, span.peak, exercise)
        lengths = self.lengths.setdefault(self.axes[d].exercise, deque(maxlen=5))
        lengths.append(span.n_frames)
        return self.emitted


def segment(
    values: np.ndarray, fps: float = 30.0, config: SegmenterConfig | None = None
) -> list[RepSpan]:
    """All reps of a recorded feature sequence (T, C), found frame by frame as live, without
    templates."""
    segmenter = RepSegmenter(fps, config)
    spans = [*(segmenter.push(row) for row in values), segmenter.flush()]
    return [s for s in spans if s is not None]
