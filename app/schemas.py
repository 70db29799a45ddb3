"""The REST API's request and response bodies (pydantic), apart from the store."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, Field, StrictBool

from app.sources import SourceSpec as SourceSpec
from app.store import SQLITE_INT_MAX
from pipeline.coach.templates import NAME_RULE


def plain_message(error: dict) -> str:
    """A pydantic error's message as a person reads it: a validator's own words without
    pydantic's "Value error, " in front, and FastAPI's "Expected UploadFile, received:
    <class 'str'>" (a form's file field sent as text) in words."""
    message = str(error.get("msg")).removeprefix("Value error, ")
    if message.startswith("Expected UploadFile"):
        return "must be a file (the form sent text in this field)"
    return message


class Health(BaseModel):
    """Up, and how well: the live pipeline's state and what the server had to leave out."""

    status: Literal["ok", "degraded"] = Field(
        description="ok: serving and the live source runs (or is off); degraded: serving, but"
        " the source is failing, stalled or the worker is restarting"
    )
    version: str
    state: str = Field(description="off | starting | running | stalled | error | restarting")
    source: str | None = Field(None, description="the live source's label")
    error: str | None = Field(None, description="why the source or worker is not running")
    person: bool | None = Field(None, description="someone is seen in most recent frames")
    worker_alive: bool
    restarts: int = Field(0, description="worker processes restarted since the server started")
    fps: float | None = None
    template_problems: list[str] = Field(
        description="template files skipped, and why (and the default enrolment, had it failed)"
    )
    enrolling_defaults: bool = Field(
        False,
        description="a first start's default templates are being enrolled (10-20 s, in the"
        " background); reps are scored against them once they are in",
    )
    auth: Literal["token", "loopback-only"]
    private: bool
    viser_port: int | None


class Exercise(BaseModel):
    name: str
    templates: int = Field(description="correct references enrolled")
    error_examples: int
    simulated: bool = Field(description="the simulator can perform it")
    form_errors: list[str] = Field(description="mistakes the simulator can make")


class TemplatePublic(BaseModel):
    id: str
    exercise: str
    correct: bool
    error: str | None
    n_frames: int
    fps: float
    source: str
    group: str


class Trim(BaseModel):
    recording_id: int = Field(ge=1, le=SQLITE_INT_MAX)
    start: int = Field(0, ge=0, description="first frame kept")
    end: int | None = Field(None, ge=0, description="last frame kept (default: the last)")


class TemplateCreate(BaseModel):
    """A template from a recorded take (``recording``) or a sequence in the body."""

    exercise: str = Field(description=NAME_RULE)
    correct: StrictBool = True  # "yes" is no answer
    error: str | None = Field(
        None, description="the mistake's name, for an error example (with correct: false)"
    )
    person: str | None = Field(
        None,
        description="who did the move (a name or number, in any script): one"
        " person's references are one group, and λ is calibrated across groups (when no"
        " two groups hold two references, the coach infers the persons from the reps)",
    )
    recording: Trim | None = None
    sequence: dict[str, Any] | None = Field(None, description="DESIGN.md's skeleton JSON")


class RecordCommand(BaseModel):
    action: Literal["start", "stop"]


class RecordState(BaseModel):
    recording: bool
    frames: int = 0
    recording_id: int | None = None
    fps: float | None = None
    angle_name: str | None = None
    angle: list[float | None] | None = Field(None, description="main angle per frame, degrees")


class Rep(BaseModel):
    start_frame: int
    end_frame: int
    exercise: str
    template: str
    distance: float
    score: float
    standard: bool
    cues: list[str]
    tempo_s: float = 0.0
    rom_deg: dict[str, float] = {}
    side: str = "as_template"


class ScoreResult(BaseModel):
    """``kinefit score --json``'s line for one file, field for field."""

    file: str
    reps: list[Rep]


class SessionPublic(BaseModel):
    id: int
    started_at: float
    ended_at: float | None
    source: dict[str, Any]
    n_reps: int
    mean_score: float | None


class StoredRep(Rep):
    id: int
    number: int
    at: float
    unseen: list[str] = Field(
        [],
        description="the body parts out of the camera's view in at least a fifth of the"
        " rep's frames, and the limbs hidden from it in half (cues about them are guesses)",
    )
    judged: bool = Field(
        True,
        description="false: the rep needed correction only where the camera saw nothing, so"
        " its score and verdict are no judgement (its cue asks to step into full view)",
    )


class Advice(BaseModel):
    advice: str = Field(description="a cue without its amounts, e.g. 'left knee: bend more'")
    reps: int = Field(description="how many of the exercise's reps needing correction got it")


class ExerciseSummary(BaseModel):
    exercise: str
    reps: int
    standard: int = Field(description="how many of them were standard")
    not_judged: int = Field(0, description="how many were not judged: out of the camera's view")
    mean_score: float | None = Field(description="over the judged reps (none: null)")
    work_on: list[Advice] = Field(
        description="the advice said most often (to at least a fifth of the reps), most first"
    )


class SessionSummary(BaseModel):
    exercises: list[ExerciseSummary] = Field(description="most reps first")
    unrecognised: int = Field(description="reps like no enrolled exercise")


class SessionDetail(SessionPublic):
    summary: SessionSummary
    reps: list[StoredRep]


class SourceChanged(BaseModel):
    session: int
    source: SourceSpec
