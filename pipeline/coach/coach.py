"""Recognise a repetition, score it against the templates and say what to fix.

INPUT: a rep's features (T, C) (or a kinefit15 sequence and a frame range) and a
:class:`~pipeline.coach.templates.TemplateLibrary`. OUTPUT: :class:`RepResult` — exercise
(or ``unknown``), nearest template, DTW value, score 0-100, standard or not, cues, tempo,
range of motion — the fields of ``kinefit score --json``.

Method, per exercise model built from the library (when the library changes, only the
exercises whose templates changed are refitted; features are cached per template):
- **recognition**: the rep, as done and mirrored (left/right swapped), against every
  template of every exercise (correct ones and error examples: a badly done squat is still
  a squat) by multichannel DTW (``aligned_dtw``) on all channels (the features and their
  change from the rep's start, :func:`~pipeline.coach.features.with_motion`) with equal
  weights, so values compare across exercises; the five nearest vote, weighted by
  1/value. ``unknown`` when even the nearest is beyond half the way to another exercise's
  templates and beyond how far the exercise's own templates lie from each other, unless
  it is clearly more this exercise than any other (every other exercise's nearest, as far
  as the candidates show, at least twice as far): an incorrect rep lies beyond the spread
  of the correct ones yet is still its exercise, done badly (UI-PRMD, LOSO, correct
  references only: recognition of all reps 93.7 % → 94.7 %).
  A rep lasting over 3× the exercise's slowest reference or under a third of its quickest
  is ``unknown`` (:meth:`Coach._plausible_tempo`).
- **nearest template**: DTW on the exercise's own channel weights (channels weigh by how
  much they move in its correct templates) against its correct templates; its value is
  the reported distance, its path gives the cues.
- **standard or needs correction**: the rep's movement statistics against the references'
  (:mod:`pipeline.coach.form`): one-class with λ calibrated across persons when only
  correct references exist (on the rep's 3-frame running median, so one glitch frame does
  not set it), a class-balanced logistic regression fitted on the correct references and
  the error examples when error examples are enrolled.
- **score**: 50 at the decision: 100·2^(−z/λ) of the one-class statistic (100 for a
  textbook rep), or 100·P(correct) of the two-class model.
- **cues**: the channels that deviate most (mean signed difference along the DTW path),
  among those beyond how far correct people usually differ there, in words with the size
  and direction of the change (:mod:`pipeline.coach.cues`); a rep nearest to a named
  error example gets that error's cue first. A mirrored match names the side actually used.

Time is the world's: templates and reps recorded at another rate than 30 Hz are compared
on the coach's 30 Hz grid (:mod:`pipeline.coach.regrid`), as the live stream is (UI-PRMD's
reps taken at 10 Hz, leave-one-subject-out, each scored whole: recognised 0.939 at their
own rate, 0.950 on the grid, 0.955 at the 30 Hz they were recorded at; form 0.763, 0.776,
0.775).
"""

from __future__ import annotations

import functools
import math
import threading
import warnings
from concurrent.futures import Future
from dataclasses import dataclass, field, replace

import numpy as np

from pipeline.coach.cues import GOOD_REP, NOT_QUITE, OUT_OF_VIEW_CUE, Cue, describe
from pipeline.coach.dtw import Alignment, TemplateBank, nearest, warm_up
from pipeline.coach.features import (
    ANGLES,
    CHANNEL_JOINTS,
    CHANNELS,
    LIMB_CHANNELS,
    Features,
    compute_features,
    fill_gaps,
    with_motion,
)
from pipeline.coach.form import FormModel, fit_form, form_summary, summarise
from pipeline.coach.persons import persons
from pipeline.coach.recognition import Recognition
from pipeline.coach.regrid import on_grid
from pipeline.coach.segmentation import MotionAxis, motion_axes
from pipeline.coach.sides import movement, moving_like, one_side, one_sided
from pipeline.coach.templates import Template, TemplateLibrary
from pipeline.sequence import SkeletonSequence

UNKNOWN = "unknown"
FEATURE_JOINTS = frozenset().union(*CHANNEL_JOINTS)  # the joints the features read (no head)
UNIFORM = np.ones(2 * len(CHANNELS))  # over with_motion's channels
ANGLE_COLUMNS = {name: CHANNELS.index(name) for name, *_ in ANGLES}


@dataclass(frozen=True)
class CoachConfig:
    window: float = 0.35  # Sakoe–Chiba band, share of the longer sequence
    unknown_factor: float = 3.0  # unknown beyond this × the exercise's largest LOO value
    clear_margin: float = 2.0  # ...unless another exercise's nearest is this many times further
    neighbours: int = 5  # recognition votes among this many nearest templates
    keep: int = 24  # templates aligned in full after the DTW screen
    weight_floor: float = 0.15  # share of the largest movement weight every channel keeps
    tempo_factor: float = 3.0  # a rep takes a third to 3× the exercise's references' durations


@dataclass(frozen=True)
class RepResult:
    start_frame: int
    end_frame: int
    exercise: str
    template: str
    distance: float
    score: float
    standard: bool
    cues: list[str]
    tempo_s: float = 0.0
    rom_deg: dict[str, float] = field(default_factory=dict)
    side: str = "as_template"  # or "mirrored": done with the other limb; "both": symmetric
    cue_joints: tuple[frozenset[str], ...] = ()  # per cue, the joints it speaks of (none)
    cue_sides: tuple[tuple[Cue, ...], ...] = ()  # per cue: its Cue.sides
    judged: bool = True  # False: live, it failed only on what the camera did not see
    nearness: float = math.inf  # :attr:`Recognition.nearness` of its exercise (not in JSON)

    def __post_init__(self) -> None:
        if not self.cue_joints:
            object.__setattr__(self, "cue_joints", (frozenset(),) * len(self.cues))
        if not self.cue_sides:
            object.__setattr__(self, "cue_sides", ((),) * len(self.cues))
        if not len(self.cues) == len(self.cue_joints) == len(self.cue_sides):
            raise ValueError(
                f"{len(self.cues)} cues but {len(self.cue_joints)} joint sets"
                f" and {len(self.cue_sides)} side lists"
            )

    def judged_without(self, unseen: frozenset[str]) -> RepResult:
        """This rep without the cues about ``unseen`` joints: a live camera did not see them
        for much of the rep (:mod:`pipeline.framing`), so what the fit put there is a guess
        and so is any advice about it ("left forearm: about 60° higher" for a press's hands
        above the image). When no cue is left, a standard rep is a good one, and one that
        needs correction is not judged (``judged`` false; its score is kept but is no
        verdict): it is told to step into full view, since the only faults found were
        where the camera saw nothing. So is one whose only cue was the generic "not quite:
        slow down", which a part of the body the features read but nobody saw explains
        better. A rep with a cue about what was seen keeps its verdict; a cue said of both
        sides ("elbows: bend about 35-45° less") is told of the side that was seen, in that
        side's own words ("left elbow: bend about 45° less")."""
        kept = []
        for cue, joints, sides in zip(self.cues, self.cue_joints, self.cue_sides, strict=True):
            if not joints & unseen:
                kept.append((cue, joints))
            else:
                kept.extend((side.text, side.joints) for side in sides if not side.joints & unseen)
        generic = [cue for cue, _ in kept] == [NOT_QUITE] and bool(unseen & FEATURE_JOINTS)
        judged = True
        if not kept or generic:
            judged = self.standard
            kept = [(GOOD_REP if self.standard else OUT_OF_VIEW_CUE, frozenset())]
        cues, cue_joints = zip(*kept, strict=True)
        if list(cues) == self.cues:
            return self
        return replace(self, cues=list(cues), cue_joints=cue_joints, cue_sides=(), judged=judged)

    def to_json(self) -> dict:
        """The contract's fields (``kinefit score --json``) plus tempo, ROM and side."""
        return {
            "start_frame": self.start_frame,
            "end_frame": self.end_frame,
            "exercise": self.exercise,
            "template": self.template,
            "distance": round(float(self.distance), 6) if math.isfinite(self.distance) else -1.0,
            "score": round(float(self.score), 2),
            "standard": bool(self.standard),
            "cues": list(self.cues),
            "tempo_s": round(self.tempo_s, 3),
            "rom_deg": {k: round(v, 1) for k, v in self.rom_deg.items()},
            "side": self.side,
        }


@dataclass
class ExerciseModel:
    """What the coach knows about one exercise, built from its templates."""

    name: str
    templates: list[Template]
    values: list[np.ndarray]  # features per template
    weights: np.ndarray  # (C,) channel weights for scoring
    spread: float  # largest LOO value among all its templates, equal weights ("unknown")
    usual: np.ndarray  # (C,) usual deviation between correct people per channel (cues)
    form: FormModel | None = None  # standard or needs correction (pipeline.coach.form)
    form_movement: np.ndarray | None = None  # how the form references move (sides.movement)
    separation: float = math.inf  # median nearest value to another exercise's templates

    @property
    def correct(self) -> list[int]:
        return [i for i, t in enumerate(self.templates) if t.correct]

    @property
    def errors(self) -> list[int]:
        return [i for i, t in enumerate(self.templates) if not t.correct]

    @functools.cached_property
    def correct_bank(self) -> TemplateBank:
        """The correct references' features, ready for every rep's search (:meth:`correct`
        order)."""
        return TemplateBank([self.values[i] for i in self.correct])

    @functools.cached_property
    def error_bank(self) -> TemplateBank:
        """The error examples' features, likewise (:meth:`errors` order)."""
        return TemplateBank([self.values[i] for i in self.errors])


def _movement_weights(values: list[np.ndarray], floor: float) -> np.ndarray:
    spread = np.array([np.nanstd(v, axis=0) for v in values])
    w = np.nan_to_num(np.nanmean(spread, axis=0))
    w = np.maximum(w, floor * w.max()) if w.max() > 0 else np.ones(len(w))
    return w / w.sum()


def _nearest_others(
    values: list[np.ndarray], groups: list[str], weights: np.ndarray, window: float
) -> list[Alignment]:
    """Each reference's alignment to its nearest reference from another group (person or
    session): a new person is compared with other people's templates, so that is the
    spread that counts; the reps of one person are far more alike. With one group only,
    the nearest other reference."""
    out = []
    several = len(set(groups)) > 1
    bank = TemplateBank(values)
    for i, v in enumerate(values):
        others = [
            j for j in range(len(values)) if j != i and (not several or groups[j] != groups[i])
        ]
        if others:
            match = nearest(v, bank.subset(others), weights, k=1, keep=len(others), window=window)
            if match:
                out.append(match[0].alignment)
    return out


def _usual_deviation(alignments: list[Alignment], channels: int) -> np.ndarray:
    """(C,) how far correct people usually differ from each other in each channel (RMS of
    the mean signed differences between nearest references of different people): a cue
    names only deviations well beyond it (:mod:`pipeline.coach.cues`)."""
    if not alignments:
        return np.zeros(channels)
    diffs = np.array([a.mean_diff[:channels] for a in alignments])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a channel no reference has
        return np.nan_to_num(np.sqrt(np.nanmean(diffs**2, axis=0)))


def build_model(
    name: str, templates: list[Template], values: list[np.ndarray], config: CoachConfig
) -> ExerciseModel:
    """An exercise's model from its templates and their features (T, C) each."""
    values = [with_motion(fill_gaps(v)) for v in values]
    chosen = [i for i, t in enumerate(templates) if t.correct] or list(range(len(templates)))
    correct = [values[i] for i in chosen]
    weights = _movement_weights(correct, config.weight_floor)
    two_class = any(not t.correct for t in templates)  # fit_form fits two classes then
    references = one_side(values)  # a rep is judged against references of one side
    moves = [m for m in (movement(v) for v in references) if m is not None]
    summaries = [form_summary(v[:, LIMB_CHANNELS], two_class) for v in references]
    groups = [t.group for t in templates]
    correct_persons = persons([summaries[i] for i in chosen], [groups[i] for i in chosen])
    for i, person in zip(chosen, correct_persons, strict=True):
        groups[i] = person
    uniform = [a.value for a in _nearest_others(values, groups, UNIFORM, config.window)]
    spread = max(uniform) if uniform else math.inf
    usual = _usual_deviation(
        _nearest_others(correct, correct_persons, weights, config.window), len(CHANNELS)
    )
    form = fit_form(
        [summaries[i] for i in chosen],
        correct_persons,
        [s for s, t in zip(summaries, templates, strict=True) if not t.correct],
    )
    return ExerciseModel(
        name, templates, values, weights, max(spread, 1e-6), usual, form,
        np.median(moves, axis=0) if moves else None,
    )  # fmt: skip


def _template_bank(models: dict[str, ExerciseModel]) -> tuple[list[str], TemplateBank]:
    """Every template's exercise, and all their features in one bank: what recognition
    searches, and the separations between exercises are measured in."""
    names = [name for name, m in models.items() for _ in m.values]
    return names, TemplateBank([v for m in models.values() for v in m.values])


def _set_separations(
    models: dict[str, ExerciseModel],
    config: CoachConfig,
    everything: tuple[list[str], TemplateBank],
) -> None:
    """How far each exercise's templates lie from the nearest template of another exercise:
    a rep half-way there is still more this exercise than any other, so "unknown" starts
    beyond half of it (or beyond the exercise's own spread, whichever is larger).
    ``everything``: :func:`_template_bank` of the models."""
    owners, bank = everything
    for name, model in models.items():
        model.separation = math.inf
        others = bank.subset([i for i, owner in enumerate(owners) if owner != name])
        if not len(others):
            continue
        values = []
        for v in model.values[:: max(1, len(model.values) // 10)]:
            match = nearest(v, others, UNIFORM, k=1, keep=min(8, len(others)), window=config.window)
            if match:
                values.append(match[0].alignment.value)
        if values:
            model.separation = float(np.median(values))


def _axes_of(models: dict[str, ExerciseModel]) -> list[MotionAxis]:
    """The exercises' motion axes for rep segmentation, from their correct templates."""
    c = len(CHANNELS)
    return motion_axes(
        {
            name: [m.values[i][:, :c] for i in (m.correct or range(len(m.values)))]
            for name, m in models.items()
        }
    )


@dataclass(frozen=True)
class _Fitted:
    """What a refit of the library gives, installed at once (:meth:`Coach._install`)."""

    version: float | None
    models: dict[str, ExerciseModel]
    recognition: tuple[dict[str, ExerciseModel], list[str], TemplateBank]
    axes: list[MotionAxis] | None = None  # None: made when first asked for (:meth:`motion_axes`)


def _k15(seq: SkeletonSequence) -> tuple[np.ndarray, np.ndarray]:
    canonical = seq.to_kinefit15()
    return canonical.positions, canonical.confidence


class Coach:
    """Scores reps against a template library; see the module docstring."""

    def __init__(
        self,
        library: TemplateLibrary | None,
        config: CoachConfig | None = None,
        *,
        background: bool = False,
    ) -> None:
        self.library = library
        self.config = config or CoachConfig()
        self.background = background  # refit on a thread, serving the old models meanwhile
        self._version: float | None = None
        self._models: dict[str, ExerciseModel] = {}
        self._features: dict[str, np.ndarray] = {}  # per template id, for incremental rebuilds
        self._axes: tuple[dict[str, ExerciseModel], list[MotionAxis]] | None = None
        self._recognition: tuple[dict[str, ExerciseModel], list[str], TemplateBank] | None = None
        self._pending: Future[_Fitted] | None = None  # a refit running on its thread
        warm_up()

    @classmethod
    def from_features(
        cls, items: list[tuple[Template, np.ndarray]], config: CoachConfig | None = None
    ) -> Coach:
        """A coach over templates already in memory (evaluation folds), no library."""
        coach = cls(None, config)
        by_exercise: dict[str, list[tuple[Template, np.ndarray]]] = {}
        for template, values in items:
            by_exercise.setdefault(template.exercise, []).append((template, values))
        coach._models = {
            name: build_model(name, [t for t, _ in group], [v for _, v in group], coach.config)
            for name, group in by_exercise.items()
        }
        coach._recognition = coach._separate(coach._models)
        return coach

    def models(self) -> dict[str, ExerciseModel]:
        """The exercise models, refreshed whenever the library changed on disk (see
        :meth:`_refit`); a coach made ``background=True`` that has models serves them as
        they were while it refits (:meth:`_refit_in_background`)."""
        if self._serves_while_refitting:
            self._refit_in_background()
        elif self.stale:
            self._install(self._refit())
        return self._models

    @property
    def fits_now(self) -> bool:
        """Whether the next call of :meth:`models` fits on the caller's thread: the library
        changed, and there are no models to serve meanwhile (a first start's templates
        coming in: with none to judge reps by, frames coached ~6 s later cost more than
        frames stopped ~4 s while the 132 defaults are fitted at once)."""
        return self.stale and not self._serves_while_refitting

    @property
    def _serves_while_refitting(self) -> bool:
        """A ``background`` coach with models keeps serving them while it refits."""
        return self.background and bool(self._models)

    @property
    def refitting(self) -> bool:
        """Whether a refit for a changed library runs on its thread (``background``)."""
        return self._pending is not None

    def _refit_in_background(self) -> None:
        """Refit on a thread when the library changed, so a live stream keeps its frames:
        refitting the default library's 132 templates stalled them ~4 s. The new models
        are installed by the first call after the thread ends, on the caller's thread, so
        nothing the caller reads changes under it; a refit's error is raised there too."""
        if self._pending is not None:
            if not self._pending.done():
                return
            refitted, self._pending = self._pending, None
            self._install(refitted.result())
        if not self.stale:
            return
        future: Future[_Fitted] = Future()

        def refit() -> None:
            try:
                fitted = self._refit()
                future.set_result(replace(fitted, axes=_axes_of(fitted.models)))
            except Exception as exc:  # handed to the caller's thread
                future.set_exception(exc)

        self._pending = future
        threading.Thread(target=refit, name="kinefit-coach-refit", daemon=True).start()

    def _refit(self) -> _Fitted:
        """New models for the library as it is: only the exercises whose templates changed
        are refitted (features are cached per template), then the separations between
        exercises, which depend on all of them. Reads nothing the caller's thread writes."""
        version = self.library.version
        models = {}
        for name in self.library.exercises():
            templates = self.library.templates(name)
            old = self._models.get(name)
            if old is not None and old.templates == templates:
                models[name] = old
                continue
            values = [self._template_features(t) for t in templates]
            models[name] = build_model(name, templates, values, self.config)
        known = {t.id for t in self.library.templates()}
        self._features = {k: v for k, v in self._features.items() if k in known}
        return _Fitted(version, models, self._separate(models))

    def _install(self, fitted: _Fitted) -> None:
        self._recognition = fitted.recognition
        self._axes = None if fitted.axes is None else (fitted.models, fitted.axes)
        self._models, self._version = fitted.models, fitted.version

    def _separate(
        self, models: dict[str, ExerciseModel]
    ) -> tuple[dict[str, ExerciseModel], list[str], TemplateBank]:
        """The separations between the models' exercises, measured in the bank recognition
        then searches (built once for both), and that bank."""
        everything = _template_bank(models)
        _set_separations(models, self.config, everything)
        return (models, *everything)

    @property
    def stale(self) -> bool:
        """Whether the library changed since the models were built, so that the next call
        of :meth:`models` refits them: seconds to minutes for a large library (UI-PRMD's
        500 correct reps: about 20 s), which a caller that must stay responsive does first
        or leaves to a ``background`` coach's thread."""
        return self.library is not None and self.library.version != self._version

    def _template_features(self, template: Template) -> np.ndarray:
        if template.id not in self._features:
            seq = self.library.sequence(template)
            self._features[template.id] = on_grid(compute_features(*_k15(seq)).values, seq.fps)
        return self._features[template.id]

    def motion_axes(self) -> list[MotionAxis]:
        """The exercises' motion axes for rep segmentation (rebuilt with the models)."""
        models = self.models()
        if self._axes is None or self._axes[0] is not models:
            self._axes = (models, _axes_of(models))
        return self._axes[1]

    def recognise(
        self, values: np.ndarray, *, strict: bool = True, fps: float | None = None
    ) -> Recognition:
        """Which exercise a feature sequence (T, C) is, whether it was done mirrored (with
        the other limb than the templates) and how near (:class:`Recognition`); no exercise
        when nothing is close (``strict``) or nothing is enrolled. With ``fps``, also none
        when the sequence takes far longer or shorter than any rep of the exercise it is
        nearest (:meth:`_plausible_tempo`, as a rep is scored): the segmenter's spans may
        set its focus only so. A simulated
        shoulder press's set-up, the dumbbells lifted to the shoulders in 0.8 s, was
        nearest a shoulder abduction (90-116 frames) and held the focus for two reps."""
        models = self.models()
        if not models or len(values) < 2 or not np.isfinite(values).any():
            return Recognition(None)
        found = self._recognise(Features(with_motion(fill_gaps(values))), models, strict=strict)
        if found.name and fps and not self._plausible_tempo(models[found.name], len(values) / fps):
            return Recognition(None)
        return found

    def score_sequence(
        self, seq: SkeletonSequence, start: int = 0, end: int | None = None
    ) -> RepResult:
        """Score frames ``start``..``end`` (inclusive) of ``seq`` as one rep (the caller's
        word: its duration is not checked, see :meth:`score_features`)."""
        end = seq.n_frames - 1 if end is None else end
        positions, confidence = _k15(seq)
        features = compute_features(positions[start : end + 1], confidence[start : end + 1])
        on_coach_grid = Features(on_grid(features.values, seq.fps))
        return self.score_features(on_coach_grid, start, end, seq.fps, one_rep=True)

    def score_features_array(self, values: np.ndarray, fps: float = 30.0) -> RepResult:
        """Score a feature sequence (T, C) as one rep."""
        return self.score_features(Features(values), 0, len(values) - 1, fps)

    def score_features(
        self,
        features: Features,
        start: int,
        end: int,
        fps: float,
        context: str | None = None,
        one_rep: bool = False,
    ) -> RepResult:
        """Score one rep. ``context``: the exercise the person is doing (the live
        segmenter's focus); a rep too far from every template to be recognised on its own is
        still judged as that exercise when it is nearer to it than to any other (a shallow
        squat in a set of squats is a bad squat, not an unknown movement). A span the
        segmenter cut is no rep of an exercise whose references take a very different time
        (:meth:`_plausible_tempo`); ``one_rep``: the caller knows it is one (``--whole``, a
        labelled rep), so its duration is not checked."""
        models = self.models()
        tempo = (end - start + 1) / fps
        if not models:
            return _unknown(start, end, tempo, "no templates enrolled")
        raw = features
        if features.n_frames < 2 or not np.isfinite(features.values).any():
            return _unknown(start, end, tempo, "too little of the body was seen")
        features = Features(with_motion(fill_gaps(features.values)))
        found = self._recognise(features, models)
        if found.name is None and context in models:
            guess = self._recognise(features, models, strict=False)
            found = guess if guess.name == context else found
        if found.name is None:
            return _unknown(start, end, tempo, "not like any enrolled exercise")
        model = models[found.name]
        if not one_rep and not self._plausible_tempo(model, tempo):
            return _unknown(start, end, tempo, f"not a rep of {model.name}: {tempo:.1f} s long")
        rep = features.mirrored() if found.mirrored else features
        result = self._judge(model, rep, found.mirrored, start, end, tempo, raw)
        return replace(result, nearness=found.nearness)

    def _plausible_tempo(self, model: ExerciseModel, tempo: float) -> bool:
        """Whether a rep of ``tempo`` seconds can be one of ``model``'s: one person's reps
        take up to 3× longer or shorter than the templates' (issue #5; UI-PRMD: every
        held-out rep within 1.95× of the other subjects' range). A trunk rotation held for
        33 s with the arms out, scored against arm lifts, is no slow arm lift."""
        references = [model.templates[i] for i in (model.correct or range(len(model.templates)))]
        durations = [t.n_frames / t.fps for t in references if t.fps > 0]
        if not durations:
            return True
        factor = self.config.tempo_factor
        return min(durations) / factor <= tempo <= max(durations) * factor

    def _recognise(
        self, features: Features, models: dict[str, ExerciseModel], *, strict: bool = True
    ) -> Recognition:
        names, values = self._bank(models)
        k = min(self.config.neighbours, len(values))
        candidates: list[tuple[float, str, bool]] = []
        for mirrored, rep in ((False, features), (True, features.mirrored())):
            for match in nearest(
                rep.values, values, UNIFORM, k=k, keep=max(k, min(self.config.keep, len(values))),
                window=self.config.window,
            ):  # fmt: skip
                candidates.append((match.alignment.value, names[match.index], mirrored))
        if not candidates:
            return Recognition(None)
        candidates.sort()
        votes: dict[str, float] = {}
        for value, name, _ in candidates[:k]:
            votes[name] = votes.get(name, 0.0) + 1.0 / max(value, 1e-12)
        name = max(votes, key=votes.get)
        value, _, mirrored = next(c for c in candidates if c[1] == name)
        model = models[name]
        beyond = max(self.config.unknown_factor * model.spread, 0.5 * model.separation)
        far = value > beyond
        if far and len(models) > 1:  # unless clearly nearer this exercise than any other
            rivals = [c[0] for c in candidates if c[1] != name]
            rival = rivals[0] if rivals else candidates[-1][0]  # none among them: beyond all
            far = value * self.config.clear_margin > rival
        if strict and far:
            return Recognition(None)
        return Recognition(name, mirrored, value / beyond if beyond > 0 else math.inf)

    def _bank(self, models: dict[str, ExerciseModel]) -> tuple[list[str], TemplateBank]:
        """Every template's exercise and features, for recognition: built once per set of
        models (a new one comes when the library changes), not for every rep."""
        if self._recognition is None or self._recognition[0] is not models:
            self._recognition = (models, *_template_bank(models))
        return self._recognition[1], self._recognition[2]

    def _judge(
        self,
        model: ExerciseModel,
        rep: Features,
        mirrored: bool,
        start: int,
        end: int,
        tempo: float,
        raw: Features,
    ) -> RepResult:
        w, window = model.weights, self.config.window
        correct = model.correct
        best_correct = nearest(rep.values, model.correct_bank, w, k=1, keep=len(correct),
                               window=window)  # fmt: skip
        alignment = best_correct[0].alignment
        template_index = correct[best_correct[0].index]
        template = model.templates[template_index]
        value = alignment.value
        nearest_error = None
        if model.errors:
            errs = model.errors
            match = nearest(rep.values, model.error_bank, w, k=1, keep=len(errs), window=window)
            if match and match[0].alignment.value < value:
                nearest_error = model.templates[errs[match[0].index]]
        turned = moving_like(rep.values, model.form_movement)
        summary = form_summary(turned[:, LIMB_CHANNELS], model.form.two_class)
        standard = model.form.standard(summary)
        if standard:
            nearest_error = None  # a standard rep is not "like a mistake"
        score = model.form.score(summary)
        c = len(CHANNELS)  # cue from the absolute half of with_motion's channels
        said = describe(
            alignment.mean_diff[:c],
            model.usual,
            mirrored=mirrored,
            error=nearest_error,
            standard=standard,
            excursion=_excursions(rep.values[:, :c])
            - _excursions(model.values[template_index][:, :c]),
        )
        return RepResult(
            start,
            end,
            model.name,
            template.id,
            value,
            score,
            standard,
            [cue.text for cue in said],
            tempo,
            _rom(raw),
            _side(model, mirrored),
            tuple(cue.joints for cue in said),
            tuple(cue.sides for cue in said),
        )


def _side(model: ExerciseModel, mirrored: bool) -> str:
    """Which limb did the rep, as the result reports it: for a symmetric exercise (a squat)
    "both", whichever way recognition happened to match it."""
    if not one_sided(model.form_movement):
        return "both"
    return "mirrored" if mirrored else "as_template"


def _unknown(start: int, end: int, tempo: float, why: str) -> RepResult:
    return RepResult(start, end, UNKNOWN, "", math.inf, 0.0, False, [why], tempo)


def _excursions(values: np.ndarray) -> np.ndarray:
    """(2, C) how far each channel rises and falls from its start over a rep: the form
    summary's rise and fall (NaN for a channel never seen)."""
    _, rise, fall = summarise(values).reshape(3, -1)
    return np.stack([rise, -fall])


def _rom(features: Features) -> dict[str, float]:
    """Range of motion (degrees) of the joint angles that moved most."""
    out = {}
    for name, column in ANGLE_COLUMNS.items():
        values = features.values[:, column]
        if np.isfinite(values).any():
            out[name.removesuffix("_angle")] = float(
                np.degrees(np.nanmax(values) - np.nanmin(values))
            )
    top = sorted(out.items(), key=lambda kv: -kv[1])[:3]
    return dict(top)
