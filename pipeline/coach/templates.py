"""The template library: reference moves on disk, per exercise, correct and with errors.

Layout of a library folder (created by the first enrolment)::

    index.json              {"version": 1, "next": N, "templates": [{id, exercise,
                             correct, error, n_frames, fps, source, group}, ...]}
    templates/<id>.json     one rep as a kinefit15 skeleton sequence (DESIGN.md's JSON)

Templates are stored in kinefit15 whatever their source, so any capture can be compared
with any template. Writes are atomic (temporary file, then rename), so a crash never leaves
a half-written template or index, and one at a time across processes (an ``flock`` on
``.lock``, the index re-read under it): six ``kinefit enroll`` run at once had each
written the index as it had read it, and three of their templates were lost, one file
overwritten by another's rep. Readers re-read the index when its modification time
changes (at each listing, or only when they ask: ``auto_refresh=False``): adding or
removing a template needs no restart of anything.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import re
import tempfile
import threading
import warnings
from collections.abc import Iterable, Iterator
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import numpy as np

from pipeline.coach.features import compute_features
from pipeline.coach.hysteresis import SegmenterConfig
from pipeline.coach.segmentation import largest_turn
from pipeline.errors import KinefitError
from pipeline.io import read_sequence
from pipeline.io.json_sequence import sequence_to_dict
from pipeline.sequence import SkeletonSequence

NAME = re.compile(r"^[A-Za-z0-9](?:[A-Za-z0-9 _.-]{0,62}[A-Za-z0-9_.-])?$")
NAME_RULE = (
    "1-64 letters (A-Z, a-z), digits, spaces, '_', '-' or '.', beginning with a letter or digit"
)
PERSON = re.compile(r"^[^\W_](?:[\w .-]{0,62}[\w.-])?$")
PERSON_RULE = (
    "1-64 letters of any script, digits, spaces, '_', '-' or '.', beginning with a letter or digit"
)
INDEX = "index.json"
FOLDER = "templates"
LOCK = ".lock"  # held by a writer while it changes the folder


class TemplateError(KinefitError, ValueError):
    """A bad template request (unknown folder, bad name, missing template)."""


class DuplicateTemplate(TemplateError):
    """The rep is already a template of the exercise (``template``)."""

    def __init__(self, message: str, template: Template) -> None:
        super().__init__(message)
        self.template = template


@dataclass(frozen=True)
class Template:
    id: str
    exercise: str
    correct: bool
    error: str | None
    n_frames: int
    fps: float
    source: str
    group: str = ""  # the person/session it came from: spreads are measured across groups


TEMPLATE_FIELDS = tuple(f.name for f in fields(Template))


def group_of(source: str, subject: object = None, person: str | None = None) -> str:
    """Whose move a template is, for the calibration across persons: the person named, else
    the file's subject (UI-PRMD's sNN), else its file or take (``source``) as one person;
    :mod:`pipeline.coach.persons` infers the persons when these do not tell them apart."""
    if person:
        return f"person-{person}"
    return f"subject-{subject}" if subject is not None else source


def check_name(kind: str, name: str) -> str:
    """Exercise and error names are what people call them ("Deep squat", "lateral-raise",
    "Exercise1"), but never a path or markup: no slash, dot-dot or angle bracket can pass.
    A person's name may be in any script ("Zoë Müller", "李"): it names no file."""
    pattern, rule = (PERSON, PERSON_RULE) if kind == "person" else (NAME, NAME_RULE)
    if not isinstance(name, str) or not pattern.fullmatch(name) or ".." in name:
        raise TemplateError(f"{kind} name {name!r} must be {rule}")
    return name


def _slug(name: str) -> str:
    """A template id's stem: the name in lower case, anything but a-z0-9 as one '_'."""
    return re.sub(r"[^a-z0-9]+", "_", name.lower()).strip("_") or "exercise"


def _atomic_write(path: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as handle:
            handle.write(text)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def check_movement(seq: SkeletonSequence, source: str) -> SkeletonSequence:
    """``seq`` if it can be a template: two frames or more in which some joint is seen
    (checked when a template is added and read; the API checks a batch before adding)."""
    if seq.n_frames < 2:
        raise TemplateError(f"{source}: a template needs at least 2 frames")
    seen = int(seen_frames(seq).sum())
    if seen < 2:
        raise TemplateError(
            f"{source}: no joint is seen in {'any frame' if not seen else 'more than one frame'};"
            " a template needs a body seen in 2 frames or more"
        )
    if _largest_span(seq) < MIN_BODY_M:
        raise TemplateError(
            f"{source}: no body: in every frame its joints lie within"
            f" {100 * MIN_BODY_M:.0f} cm of one another"
        )
    return seq


MIN_BODY_M = 0.05  # a body's joints lie further apart than this in some frame


def _largest_span(seq: SkeletonSequence) -> float:
    """The largest distance of a seen joint from its frame's seen joints' centroid (m): a
    template damaged on disk into one point (every joint at the same place) is read
    without error, but no feature of it can be measured, and its reps' statistics made
    every score of its exercise NaN."""
    body = seq.to_kinefit15()
    points = np.where(_seen_joints(body)[..., None], body.positions, np.nan)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a frame in which nothing is seen
        centre = np.nanmean(points, axis=1, keepdims=True)
        span = np.nanmax(np.linalg.norm(points - centre, axis=2))
    return float(span) if np.isfinite(span) else 0.0


def _seen_joints(body: SkeletonSequence) -> np.ndarray:
    """(T, J) the joints seen in each frame (present, confidence above 0)."""
    return np.isfinite(body.positions).all(axis=2) & (body.confidence > 0)


def seen_frames(seq: SkeletonSequence) -> np.ndarray:
    """(T,) the frames in which some joint is seen (present, confidence above 0)."""
    return _seen_joints(seq.to_kinefit15()).any(axis=1)


MIN_SECONDS = SegmenterConfig.min_seconds  # the shortest rep the coach counts
MIN_TURN = 0.1  # radians (≈ 6°): the smallest deviation a cue names (cues.MIN_DEVIATION)


def check_reference(seq: SkeletonSequence, source: str) -> SkeletonSequence:
    """``seq`` if it can be a new reference: a template (:func:`check_movement`) as long as
    the shortest rep the coach counts, whose body moves. A take of three frames or of a
    person standing still was enrolled, and a still take scored against it matched it at
    99. Of UI-PRMD's 1000 reps the one that
    moves least (an incorrect shoulder extension) turns 0.24 rad, the simulator's 0.81;
    KIMORE's sample, where its people rest, 0.02-0.06 over 20 frames. Checked when a
    template is added, not when read: a library enrolled before keeps working."""
    body = seq.to_kinefit15()
    check_movement(body, source)
    if seq.n_frames < MIN_SECONDS * seq.fps:
        raise TemplateError(
            f"{source}: {seq.n_frames} frames ({seq.n_frames / seq.fps:.2f} s) is too short"
            f" for a rep; a reference lasts at least {MIN_SECONDS:g} s"
        )
    turn = largest_turn(compute_features(body.positions, body.confidence).values)
    if turn < MIN_TURN:
        raise TemplateError(
            f"{source}: the body hardly moves (no part of it turns more than"
            f" {np.degrees(turn):.0f}°); a reference is one rep of the movement"
        )
    return seq


@dataclass(frozen=True)
class NewTemplate:
    """One rep for :meth:`TemplateLibrary.add_many`, labelled as :meth:`~TemplateLibrary.add`'s
    arguments are."""

    seq: SkeletonSequence
    exercise: str
    correct: bool = True
    error: str | None = None
    source: str = ""
    group: str = ""


class TemplateLibrary:
    """A folder of templates (see the module docstring)."""

    def __init__(
        self, root: str | Path, *, create: bool = False, auto_refresh: bool = True
    ) -> None:
        """``auto_refresh=False``: the index is re-read only at :meth:`refresh`, so a
        caller sees one version between its refreshes (the live worker: a frame whose
        library changed halfway had its coach refit inside the frame, unannounced)."""
        self.root = Path(root)
        self.auto_refresh = auto_refresh
        if self.root.exists() and not self.root.is_dir():
            raise TemplateError(f"{self.root}: not a folder (a template library is one)")
        if not (self.root / INDEX).is_file():
            if not create:
                if not self.root.exists():
                    raise TemplateError(f"{self.root}: no such folder (no template library)")
                raise TemplateError(f"{self.root}: not a template library (no {INDEX})")
            try:
                (self.root / FOLDER).mkdir(parents=True, exist_ok=True)
                _atomic_write(self.root / INDEX, json.dumps({"version": 1, "templates": []}))
            except OSError as exc:  # a file where a folder goes, a folder named index.json
                where = exc.filename or self.root
                raise TemplateError(
                    f"{self.root}: cannot make a template library here ({where}: {exc.strerror})"
                ) from None
        self._mtime: float | None = None
        self._templates: list[Template] = []
        self._next = 0  # the next template's number: a removed one's id is never reused
        self._sequences: dict[str, SkeletonSequence] = {}
        # one reader of a changed index at a time: a coach refitting on its thread and the
        # live worker's frame loop share a library, and neither may see half a refresh
        self._refreshing = threading.RLock()

    # ---- reading -------------------------------------------------------------------
    def refresh(self) -> bool:
        """Re-read the index if it changed on disk; True when it did."""
        with self._refreshing:
            return self._refresh()

    def _refresh(self) -> bool:
        mtime = (self.root / INDEX).stat().st_mtime_ns
        if mtime == self._mtime:
            return False
        try:
            data = json.loads((self.root / INDEX).read_text(encoding="utf-8"))
        except ValueError as exc:  # bad JSON, or not UTF-8
            raise TemplateError(f"{self.root / INDEX}: corrupt index ({exc})") from None
        try:
            self._templates = [Template(**t) for t in data["templates"]]
            self._next = int(data.get("next", 0))  # an index older than the counter has none
        except (ValueError, KeyError, TypeError, AttributeError):  # JSON, but not an index
            raise TemplateError(
                f'{self.root / INDEX}: corrupt index (not an object whose "templates" is a'
                f" list of objects with the fields {', '.join(TEMPLATE_FIELDS)})"
            ) from None
        self._mtime = mtime
        known = {t.id for t in self._templates}
        self._sequences = {k: v for k, v in self._sequences.items() if k in known}
        return True

    @property
    def version(self) -> float | None:
        """Changes whenever the library does (for caches built on it)."""
        if self.auto_refresh:
            self.refresh()
        return self._mtime

    def templates(self, exercise: str | None = None) -> list[Template]:
        if self.auto_refresh:
            self.refresh()
        return [t for t in self._templates if exercise is None or t.exercise == exercise]

    def exercises(self) -> list[str]:
        return sorted({t.exercise for t in self.templates()})

    def sequence(self, template: Template) -> SkeletonSequence:
        """The template's rep; one damaged on disk into no movement (every joint missing)
        is an error here as at :meth:`add`, not a reference that skews every score."""
        if template.id not in self._sequences:
            path = self.root / FOLDER / f"{template.id}.json"
            seq = check_movement(read_sequence(path), str(path))
            if seq.n_frames != template.n_frames:  # cut short, or another template's file
                raise TemplateError(
                    f"{path}: holds {seq.n_frames} frames where the index says {template.n_frames}"
                )
            self._sequences[template.id] = seq
        return self._sequences[template.id]

    def same_as(self, seq: SkeletonSequence, exercise: str) -> Template | None:
        """The template of ``exercise`` that holds exactly ``seq``'s frames, if any: the
        same file enrolled twice took two of the five nearest templates' votes and weighed
        twice in the form model's statistics. A template unreadable on disk is
        no match (the coach skips it too)."""
        body = seq.to_kinefit15()
        for template in self.templates(exercise):
            if template.n_frames != seq.n_frames or template.fps != seq.fps:
                continue
            try:
                stored = self.sequence(template)
            except (KinefitError, OSError, ValueError):
                continue
            if np.array_equal(stored.positions, body.positions, equal_nan=True):
                return template
        return None

    # ---- writing -------------------------------------------------------------------
    @contextlib.contextmanager
    def _writing(self) -> Iterator[None]:
        """One writer at a time, with the index as the last writer left it."""
        with open(self.root / LOCK, "a") as handle:
            fcntl.flock(handle, fcntl.LOCK_EX)
            try:
                self._mtime = None
                self.refresh()
                yield
            finally:
                fcntl.flock(handle, fcntl.LOCK_UN)

    def _write_index(self) -> None:
        data = {"version": 1, "next": self._next, "templates": [asdict(t) for t in self._templates]}
        _atomic_write(self.root / INDEX, json.dumps(data, indent=1))
        self._mtime = None
        self.refresh()

    def add(
        self,
        seq: SkeletonSequence,
        exercise: str,
        *,
        correct: bool = True,
        error: str | None = None,
        source: str = "",
        group: str = "",
    ) -> Template:
        """Store one rep as a template of ``exercise`` (an error example if not correct)."""
        return self.add_many([NewTemplate(seq, exercise, correct, error, source, group)])[0]

    def add_many(self, reps: Iterable[NewTemplate]) -> list[Template]:
        """Store several reps, all or none: each is checked as :meth:`add` checks it, and a
        bad or duplicate one leaves the library as it was. The index is written once, under
        one lock: the default enrolment's 132 reps rewrote and re-read a growing index 132
        times, a tenth of its time."""
        ready = []
        for rep in reps:
            seq = rep.seq.to_kinefit15()  # once: the checks, the duplicate search, the file
            check_name("exercise", rep.exercise)
            if rep.error is not None:
                check_name("error", rep.error)
            check_reference(seq, rep.source or "template")
            ready.append((seq, rep))
        with self._writing():
            before, next_id = list(self._templates), self._next
            try:
                added = [
                    self._add(seq, r.exercise, r.correct and r.error is None, r.error,
                              r.source, r.group)
                    for seq, r in ready
                ]  # fmt: skip
                self._write_index()
            except BaseException:
                for template in self._templates[len(before) :]:  # their ids may come again
                    (self.root / FOLDER / f"{template.id}.json").unlink(missing_ok=True)
                    self._sequences.pop(template.id, None)
                self._templates, self._next = before, next_id
                raise
            return added

    def _check_spelling(self, exercise: str, error: str | None) -> None:
        """Refuse a name that is another spelling of one enrolled ("Deep Squat" beside
        "deep_squat", "knees-caving" beside "knees caving"): the two would be two
        exercises (or mistakes) whose templates split the nearest templates' votes, and
        share an id stem besides."""
        mine = [t for t in self._templates if t.exercise == exercise]
        for kind, name, enrolled in (
            ("exercise", exercise, {t.exercise for t in self._templates}),
            ("error", error, {t.error for t in mine if t.error}),
        ):
            if name is None:
                continue
            other = sorted(e for e in enrolled if e != name and _slug(e) == _slug(name))
            if other:
                raise TemplateError(
                    f"{kind} {name!r} is enrolled already as {other[0]!r}: use that name"
                    f" (two spellings would be two {kind}s, splitting the votes of one)"
                )

    def _add(
        self,
        seq: SkeletonSequence,
        exercise: str,
        correct: bool,
        error: str | None,
        source: str,
        group: str,
    ) -> Template:
        self._check_spelling(exercise, error)
        same = self.same_as(seq, exercise)
        if same is not None:
            kind = "a reference" if same.correct else "an error example"
            kind += f" ({same.error})" if same.error else ""
            origin = f", from {same.source}" if same.source not in ("", source) else ""
            raise DuplicateTemplate(
                f"{source or 'template'}: already enrolled as {same.id}, {kind}{origin}", same
            )
        used = {t.id for t in self._templates}
        number, stem = max(self._next, len(self._templates)), _slug(exercise)
        while f"{stem}-{number:04d}" in used:
            number += 1
        self._next = number + 1  # the rep results of old sessions name ids: never reused
        template = Template(
            f"{stem}-{number:04d}",
            exercise,
            bool(correct),
            error,
            seq.n_frames,
            seq.fps,
            str(source),
            str(group or source),
        )
        path = self.root / FOLDER / f"{template.id}.json"
        # fsync'd before the index names it: a power cut leaves no empty template behind
        _atomic_write(
            path, json.dumps(sequence_to_dict(seq), separators=(",", ":"), allow_nan=False)
        )
        self._templates.append(template)  # the caller writes the index
        return template

    def remove(self, template_id: str) -> None:
        with self._writing():
            match = [t for t in self._templates if t.id == template_id]
            if not match:
                raise TemplateError(f"no template {template_id!r} in {self.root}")
            self._templates = [t for t in self._templates if t.id != template_id]
            self._write_index()
            (self.root / FOLDER / f"{template_id}.json").unlink(missing_ok=True)
