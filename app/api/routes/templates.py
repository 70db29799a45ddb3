"""``/api/templates``: list, add (from a recorded take, a body or an upload), read, delete,
and record a take from the live source. The template library folder is the truth; the
store's index is re-synced after every change, and the worker's coach re-reads the folder
when it changes (no restart).

A request either adds everything it asks for or nothing: names and every rep (its length,
that the body moves) are checked before the first write, and a write that still fails (a
rep already enrolled: 409) takes back the ones before it.
The library refuses names that could be paths or markup (templates.NAME), and template
files are named by id, never by the name as given."""

from __future__ import annotations

import contextlib
from dataclasses import asdict

from fastapi import APIRouter, Form, HTTPException, Request, UploadFile
from fastapi.concurrency import run_in_threadpool

from app.angles import angle_name, joint_angles, main_angle
from app.api.deps import LibraryDep, LiveDep, SettingsDep, StoreDep
from app.api.uploads import (
    MAX_JSON_DEPTH,
    check_sequence,
    given_once,
    json_depth,
    label,
    read_upload,
)
from app.library import GuardedLibrary
from app.recorder import RecordingError
from app.schemas import RecordCommand, RecordState, TemplateCreate, TemplatePublic
from app.store import Store
from pipeline.coach.reps import split_reps
from pipeline.coach.templates import (
    NAME_RULE,
    DuplicateTemplate,
    TemplateError,
    check_name,
    check_reference,
    group_of,
)
from pipeline.errors import SequenceFormatError
from pipeline.io import sequence_from_dict, sequence_to_dict
from pipeline.sequence import SkeletonSequence

router = APIRouter(prefix="/api/templates", tags=["templates"])


def _sync(store: Store, library: GuardedLibrary) -> None:
    store.sync_templates((asdict(t) for t in library.templates()), library.version)


def _synced(store: Store, library: GuardedLibrary) -> Store:
    """``store``, its mirror brought up to date first if the index changed on disk since
    (``kinefit enroll`` into the server's folder, a file copied in): the folder is the
    source of truth, and before, such templates were missing from the listing until a
    restart while the coach and ``/api/exercises`` already used them."""
    if store.templates_version != library.version:
        _sync(store, library)
    return store


def _refuse(exc: TemplateError, library: GuardedLibrary) -> HTTPException:
    """409 while the index is corrupt (the library refuses writes) or for a rep already
    enrolled, else 422."""
    conflict = library.index_problem or isinstance(exc, DuplicateTemplate)
    return HTTPException(409 if conflict else 422, str(exc))


def _check(body: TemplateCreate) -> None:
    if body.error and body.correct:  # as ``kinefit enroll`` refuses --error without --incorrect
        raise HTTPException(422, "an error label names a mistake: send it with correct: false")
    try:
        check_name("exercise", body.exercise)
        if body.error:
            check_name("error", body.error)
        if body.person:
            check_name("person", body.person)
    except TemplateError as exc:
        raise HTTPException(422, str(exc)) from None


def _add_all(
    store: Store,
    library: GuardedLibrary,
    takes: list[tuple[SkeletonSequence, str]],
    body: TemplateCreate,
    max_frames: int,
    group: str,
) -> list[TemplatePublic]:
    """Add each (sequence, source) as a template of ``body``'s kind: all of them or none.

    They share one group (whose move it is, for λ's calibration across persons): the
    person named in ``body``, else ``group``, the take or file they came from, as
    ``kinefit enroll`` groups a file's reps."""
    _check(body)
    group = group_of(group, person=body.person)
    for seq, source in takes:
        check_sequence(source, seq, max_frames)
        try:
            check_reference(seq, source)
        except TemplateError as exc:
            raise HTTPException(422, str(exc)) from None
    added = []
    try:
        for seq, source in takes:
            kind = {"correct": body.correct, "error": body.error}
            added.append(library.add(seq, body.exercise, **kind, source=source, group=group))
    except BaseException as exc:  # take back what was added, whatever stopped us
        for template in added:
            with contextlib.suppress(TemplateError, OSError):
                library.remove(template.id)
        if isinstance(exc, TemplateError):
            raise _refuse(exc, library) from None
        raise
    finally:
        _sync(store, library)
    return [TemplatePublic(**asdict(t)) for t in added]


@router.get("")
def list_templates(
    store: StoreDep, library: LibraryDep, exercise: str | None = None
) -> list[TemplatePublic]:
    return [TemplatePublic(**t) for t in _synced(store, library).templates(exercise)]


@router.post("", status_code=201)
def create_template(
    body: TemplateCreate, store: StoreDep, library: LibraryDep, settings: SettingsDep
) -> TemplatePublic:
    """From a recorded take (trimmed to ``start``-``end``) or a sequence in the body."""
    if (body.recording is None) == (body.sequence is None):
        raise HTTPException(422, "give exactly one of 'recording' (a take) or 'sequence'")
    _check(body)
    if body.recording is not None:
        trim = body.recording
        stored = store.recording(trim.recording_id)
        if stored is None:
            raise HTTPException(404, f"no recording {trim.recording_id}")
        seq = sequence_from_dict(stored)
        end = seq.n_frames - 1 if trim.end is None else trim.end
        if trim.start >= seq.n_frames:  # said "the end must come after the start"
            raise HTTPException(
                422, f"trim start {trim.start} is outside the take's frames 0-{seq.n_frames - 1}"
            )
        if end >= seq.n_frames:
            raise HTTPException(
                422, f"trim {trim.start}-{end} is outside the take's frames 0-{seq.n_frames - 1}"
            )
        if trim.start >= end:
            raise HTTPException(
                422,
                f"trim {trim.start}-{end}: the end must come after the start",
            )
        seq = seq.slice(trim.start, end + 1)
        source = f"recording {trim.recording_id}:{trim.start}-{end}"
        group = f"recording {trim.recording_id}"
    else:
        if json_depth(body.sequence) > MAX_JSON_DEPTH:
            raise HTTPException(422, f"sequence: nested deeper than {MAX_JSON_DEPTH} levels")
        try:
            seq = sequence_from_dict(body.sequence)
        except (SequenceFormatError, ValueError) as exc:
            raise HTTPException(422, f"sequence: {exc}") from None
        source = group = "api"
    return _add_all(store, library, [(seq, source)], body, settings.max_template_frames, group)[0]


@router.post("/upload", status_code=201)
async def upload_template(
    request: Request,
    file: UploadFile,
    store: StoreDep,
    library: LibraryDep,
    settings: SettingsDep,
    exercise: str = Form(description=NAME_RULE),
    correct: bool = Form(True),
    error: str | None = Form(None),
    split: bool = Form(False, description="cut a file with several reps into reps"),
    person: str | None = Form(None, description="who did the move (see TemplateCreate)"),
) -> list[TemplatePublic]:
    """A skeleton file (any format Kinefit reads) as one template, or one per rep."""
    fields = ("file", "exercise", "correct", "error", "split", "person")
    given_once(await request.form(), *fields)  # parsed once: FastAPI read this form already
    name = label(file.filename)
    body = TemplateCreate(
        exercise=exercise, correct=correct, error=error or None, person=person or None
    )
    _check(body)  # before reading: a bad name costs no parsing
    limits = {"max_bytes": settings.max_upload_bytes, "max_frames": settings.max_frames}
    seq = await run_in_threadpool(read_upload, name, await file.read(), **limits)
    spans = split_reps(seq) if split else [(0, seq.n_frames - 1)]
    if not spans:
        raise HTTPException(422, f"{name}: no rep found to cut (send it whole: split=false)")
    takes = [(seq.slice(a, b + 1), f"{name}:{a}-{b}") for a, b in spans]
    group = group_of(name, seq.metadata.get("subject"))
    return _add_all(store, library, takes, body, settings.max_template_frames, group)


@router.post("/record")
def record(command: RecordCommand, live: LiveDep, store: StoreDep) -> RecordState:
    """Start, or stop and keep, a take of the live source (a kinefit15 sequence in the
    store); the answer to ``stop`` has the take's main angle per frame, for trimming."""
    try:
        if command.action == "start":
            live.recorder.start()
            return RecordState(recording=True)
        take = live.recorder.stop()
    except RecordingError as exc:
        raise HTTPException(409, str(exc)) from None
    recording_id = store.add_recording(take)
    seq = sequence_from_dict(take)
    index = main_angle(seq.positions)
    angles = joint_angles(seq.positions)[:, index]
    return RecordState(
        recording=False,
        frames=seq.n_frames,
        recording_id=recording_id,
        fps=seq.fps,
        angle_name=angle_name(index),
        angle=[round(float(a), 1) if a == a else None for a in angles],
    )


@router.get("/{template_id}")
def get_template(template_id: str, store: StoreDep, library: LibraryDep) -> dict:
    """The template's index entry and its skeleton sequence (DESIGN.md's JSON)."""
    entry = _synced(store, library).template(template_id)
    match = [t for t in library.templates() if t.id == template_id]
    if entry is None or not match:
        raise HTTPException(404, f"no template {template_id!r}")
    return {**entry, "sequence": sequence_to_dict(library.sequence(match[0]))}


@router.delete("/{template_id}", status_code=204)
def delete_template(template_id: str, store: StoreDep, library: LibraryDep) -> None:
    library.refresh()  # an index repaired (or broken) since the last request counts
    if library.index_problem:
        raise HTTPException(409, f"{library.index_problem}: repair or remove it first")
    try:
        library.remove(template_id)
    except TemplateError:  # its message names the folder, which is the server's business
        raise HTTPException(404, f"no template {template_id!r}") from None
    _sync(store, library)
