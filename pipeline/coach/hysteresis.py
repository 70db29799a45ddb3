"""Cut one level signal into reps: a hysteresis with guards against double counts, and
the templates and the set's tempo where the level alone cannot tell.

INPUT: one number per frame that rises and falls once per rep (the rep segmenters of
:mod:`pipeline.coach.segmentation` make it). OUTPUT: a :class:`RepSpan` on the frame
its rep has ended.

A rep starts when the level rises a threshold above the last valley and ends when it has
fallen back by (1 − ``off``) of its own rise — relative to the valley, not to
zero, so a baseline a little off only raises the valley; a valley ``rebase_seconds`` old
gives way to the lowest level of that time (a body that stands still a little above a dip,
e.g. after walking in, is at rest: the rep starts where it leaves that rest, not 3 s
earlier at the dip). Guards against double counts: a rep must last ``min_seconds`` and
reach a minimum rise.

The level alone cannot tell a rep that moves twice (a hurdle step lifted twice: the level
falls part-way and rises again) from two reps, nor two reps that do not come back to rest in
between (lunges resting half down) from one. For the focus detector of a
:class:`~pipeline.coach.segmentation.TemplateSegmenter` (every detector while none is
the focus) the templates decide, by the rep's *phase*
(:mod:`pipeline.coach.phase`: open-end DTW of the level so far against the templates' level
curves, the share of a template it covers): a rep that falls past ``off`` and rises again
before it is back at rest, covering less than ``whole_phase`` of its templates, is held up
to ``hold_seconds`` (in a quick set at most ``hold_share`` of its typical rep) and goes on
if the level climbs back (once per rep); a dip below
``split_off`` of the rise that does not reach ``off`` ends the rep when it already covers
``whole_phase``. The set's own tempo decides too (the focus's median rep length so far):
reps of one person differ from the templates' by up to 3×, but hardly from each other. A
rep shorter than ``short`` of the set's typical rep is a part of one: it is held like a
part-rep even when it came back to rest (a rep that rests at the bottom half-way), a dip
never splits it off, and when it began where the previous rep ended at a dip (not back at
rest) and nothing follows, it is that rep's remainder, not a rep. A rep's end is still out
within 0.5 s.
"""

from __future__ import annotations

import statistics
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class RepSpan:
    start: int  # first frame of the rep
    end: int  # last frame of the rep (inclusive)
    peak: float  # the rep's rise above its starting valley
    exercise: str | None = None  # the detector's exercise (TemplateSegmenter)
    replaces: RepSpan | None = None  # the rep emitted last was this rep's set-up, not a rep

    @property
    def n_frames(self) -> int:
        return self.end - self.start + 1


@dataclass(frozen=True)
class SegmenterConfig:
    on: float = 0.35  # start: this share of the typical amplitude above the last valley
    off: float = 0.3  # end: fallen back to this share of the rep's rise
    floor: float = 0.25  # radians a rep must rise at least (≈ 14°)
    min_seconds: float = 0.6
    lead_seconds: float = 0.5  # a rep starts at most this long before leaving the bottom
    rebase_seconds: float = 2.0  # a valley older than this gives way to the lowest level
    # of that time (a dip, e.g. a walk-in's last step, is not the rest the body stands at)
    tail_seconds: float = 0.4  # after falling past ``off``, follow the fall this long at most
    min_peak_ratio: float = 0.4
    smooth_frames: int = 9  # median window: longer than a tracking glitch (2-8 frames)
    rest_rate: float = 0.05  # per idle frame, how fast the resting pose follows
    axis_floor: float = 0.15  # template detectors: share of the templates' excursion
    discover_rise: float = 0.2  # share of the templates' excursion a rep must rise to set
    # the focus (walking in or fidgeting moves far less)
    split_off: float = 0.6  # a dip below this share of the rise may end a rep (_split)
    whole_phase: float = 0.75  # a rep so far aligned with this share of its templates is
    # whole: it may end at a dip (_split); one ending short of it goes on (_resume)
    hold_seconds: float = 0.5  # how long after its end a part-rep waits for the rest of it
    hold_share: float = 0.25  # ... and at most this share of the set's typical rep: a set
    # faster than its templates starts its next rep sooner (UI-PRMD played 1.4x as fast: two
    # lunges 13 frames apart were held into one rep; joined streams counted exactly 0.92 →
    # 0.93, at 1x and 0.7x the same reps as without)
    short: float = 0.5  # a rep shorter than this share of the set's typical rep is a part of
    # one: held like a part-rep, never split off, no rep as the remainder after a dip (_short)
    history_seconds: float = 12.0  # levels kept for the phase check (the longest rep)
    focus_patience: int = 3  # another detector's reps rising above the focus's before it takes over


class Hysteresis:
    """Cuts one level signal into reps (see the module docstring)."""

    def __init__(
        self,
        fps: float,
        config: SegmenterConfig,
        floor: float,
        adaptive: bool,
        phase: Callable[[int, int, float], float | None] | None = None,
        tempo: Callable[[], float | None] | None = None,
    ):
        self.fps, self.config, self.floor, self.adaptive = fps, config, floor, adaptive
        self.phase = phase  # (start, end, start level) → share of a template, None: not asked
        self.tempo = tempo  # → the set's typical rep length (frames), None: not known yet
        self.dip: tuple[float, int] | None = None  # the lowest level since a fall past split_off
        self.resumed = False  # the active rep has been resumed once already
        self.held: tuple[float, int, int] | None = None  # resumed: (lowest, its frame, since)
        self.amplitudes: deque[float] = deque(maxlen=7)
        self.active = False
        self.valley, self.valley_frame = np.inf, 0
        self.bottom_frame = 0  # the last frame the level was near the valley
        self.since_end: deque[float] = deque(maxlen=max(1, int(config.rebase_seconds * fps)))
        self.start, self.start_level, self.peak = 0, 0.0, 0.0
        self.ended = False  # the active phase ended on the last frame pushed
        self.last = (0, np.inf)  # the last frame pushed and its level
        self.tail: tuple[int, float, int] | None = None  # fallen past ``off``, still falling
        self.split = False  # the last rep ended at a dip, not back at rest
        self.remainder = False  # the active rep began at such a dip: the rest of that rep?

    def typical_amplitude(self) -> float:
        """The median of the last reps' amplitudes; asked at every frame, so by
        ``statistics.median`` (the same value as NumPy's, ~50× quicker on seven numbers:
        NumPy's took a third of cutting KIMORE's five sets into reps)."""
        return (
            float(statistics.median(self.amplitudes)) if self.amplitudes and self.adaptive else 0.0
        )

    def push(self, frame: int, level: float) -> RepSpan | None:
        cfg = self.config
        self.ended, self.last = False, (frame, level)
        if not self.active:
            rise = max(self.floor, cfg.on * self.typical_amplitude())
            self.since_end.append(level)
            if level < self.valley:
                self.valley, self.valley_frame = level, frame
            elif frame - self.valley_frame >= self.since_end.maxlen:
                self._rebase(frame)
            if level <= self.valley + 0.25 * rise:
                self.bottom_frame = frame  # still at the bottom: the rep has not begun
            if level - self.valley > rise:
                self.active, self.peak = True, level
                self.start_level, self.remainder, self.split = self.valley, self.split, False
                # from the valley, but at most ``lead_seconds`` before leaving the bottom:
                # a long idle is not part of the rep
                lead = int(cfg.lead_seconds * self.fps)
                self.start = max(self.valley_frame, self.bottom_frame - lead)
            return None
        if self.held is not None:
            return self._hold(frame, level)
        if self.tail is None:
            self.peak = max(self.peak, level)
            if level - self.start_level > cfg.off * (self.peak - self.start_level):
                return self._split(frame, level)
            self.tail = (frame, level, frame)  # crossed: (since, lowest level, its frame)
        since, lowest, end = self.tail
        if level < lowest:
            lowest, end = level, frame
        self.tail = (since, lowest, end)
        bottom = level <= self.start_level + 0.25 * max(
            self.floor, cfg.on * self.typical_amplitude()
        )
        rising = level > lowest + 0.05 * (self.peak - self.start_level)
        if not (bottom or rising or frame - since >= cfg.tail_seconds * self.fps):
            return None  # still coming down: the rep ends where the fall stops
        if (not bottom or self._short(end)) and self._resume(lowest, end):
            return None
        span = self._finish(lowest, end)
        self.split = not bottom  # rising again before back at rest
        return span

    def _rebase(self, frame: int) -> None:
        """The valley: the lowest level of the last ``rebase_seconds`` since the last rep."""
        lowest = int(np.argmin(self.since_end))
        self.valley = self.since_end[lowest]
        self.valley_frame = frame - (len(self.since_end) - 1 - lowest)

    def _short(self, end: int) -> bool:
        """The active rep, ended at ``end``, is much shorter than the set's reps: a part of
        one (a rep that comes back to rest half-way, the remainder of a rep split too early)."""
        typical = self.tempo() if self.tempo is not None else None
        return typical is not None and end - self.start + 1 < self.config.short * typical

    def _split(self, frame: int, level: float) -> RepSpan | None:
        """A dip below ``split_off`` of the rise that rises again without reaching ``off``:
        the rep ends there when the templates say it is a whole one (reps that do not come back
        to rest in between, e.g. lunges resting half down)."""
        rise = self.peak - self.start_level
        if self.phase is None or level - self.start_level > self.config.split_off * rise:
            self.dip = None
            return None
        if self.dip is None or level < self.dip[0]:
            self.dip = (level, frame)
            return None
        if level <= self.dip[0] + 0.05 * rise:
            return None
        lowest, end = self.dip
        self.dip = None
        if self._short(end):
            return None
        share = self.phase(self.start, end, self.start_level)
        if share is None or share < self.config.whole_phase:
            return None
        span = self._finish(lowest, end)
        self.split = True
        return span

    def _resume(self, lowest: float, end: int) -> bool:
        """When the templates say the rep so far is only part of one (a movement done twice
        per rep, e.g. a hurdle step lifted twice), hold its end: see :meth:`_hold`."""
        if self.phase is None or self.resumed:
            return False
        if not self._short(end):
            share = self.phase(self.start, end, self.start_level)
            if share is None or share >= self.config.whole_phase:
                return False
        self.resumed, self.tail, self.held = True, None, (lowest, end, end)
        return True

    def _hold(self, frame: int, level: float) -> RepSpan | None:
        """A held rep goes on if the level climbs back past ``off`` within ``hold_seconds``
        of where it had ended; else it ends there after all, out ``hold_seconds`` after."""
        lowest, end, since = self.held  # since: the end it was held at
        if level < lowest:
            lowest, end = level, frame
        self.held = (lowest, end, since)
        if level - self.start_level > self.config.off * (self.peak - self.start_level):
            self.held = None  # the second half of the rep
            return None
        if frame - since >= self._hold_frames():
            return self._finish(lowest, end, short=self._short(since))
        return None

    def _hold_frames(self) -> float:
        """How long a held rep waits: ``hold_seconds``, or less in a set whose reps are
        short (``hold_share`` of its typical rep), so the hold does not reach the next rep."""
        limit = self.config.hold_seconds * self.fps
        typical = self.tempo() if self.tempo is not None else None
        return limit if typical is None else min(limit, self.config.hold_share * typical)

    def flush(self) -> RepSpan | None:
        """The stream ended: a rep on its way down ends here (recorded files: the file is
        cut as the last rep comes down, maybe before it has fallen past ``off``)."""
        if self.held is not None:
            return self._finish(self.held[0], self.held[1], short=self._short(self.held[2]))
        if self.tail is not None:
            return self._finish(self.tail[1], self.tail[2])
        frame, level = self.last
        fallen = level - self.start_level <= self.config.split_off * (self.peak - self.start_level)
        return self._finish(level, frame) if self.active and fallen else None

    def _finish(self, level: float, end: int, short: bool | None = None) -> RepSpan | None:
        """End the active rep at ``end``; a span unless it is too short, too small, or
        :meth:`_short` (``short``: judged at the end it was held at) and the remainder of a
        rep that ended at a dip: then that end was taken too early, inside one rep."""
        cfg = self.config
        part = self.remainder and (self._short(end) if short is None else short)
        self.active, self.ended, self.tail, self.resumed = False, True, None, False
        self.held = self.dip = None
        self.valley, self.valley_frame = level, end
        self.since_end.clear()
        amplitude = self.peak - self.start_level
        long_enough = (end - self.start + 1) >= cfg.min_seconds * self.fps and not part
        big_enough = not self.adaptive or amplitude >= cfg.min_peak_ratio * self.typical_amplitude()
        if long_enough and big_enough:
            self.amplitudes.append(amplitude)
            return RepSpan(self.start, end, amplitude)
        return None
