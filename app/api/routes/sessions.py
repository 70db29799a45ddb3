"""``/api/sessions``: training history, a session's reps, exports as JSON or CSV."""

from __future__ import annotations

import csv
import io
from datetime import UTC, datetime
from typing import Annotated, Literal

from fastapi import APIRouter, HTTPException, Path, Query
from fastapi.responses import JSONResponse, Response

from app.api.deps import StoreDep
from app.schemas import Advice, ExerciseSummary, SessionDetail, SessionPublic, SessionSummary
from app.store import SQLITE_INT_MAX
from pipeline.coach.session_summary import summarise_session

router = APIRouter(prefix="/api/sessions", tags=["sessions"])
CSV_FIELDS = (
    "number", "at", "exercise", "score", "standard", "judged", "tempo_s", "template", "cues",
    "unseen",
)  # fmt: skip


@router.get("")
def list_sessions(
    store: StoreDep,
    limit: int = Query(50, ge=1, le=1000),
    include_empty: bool = Query(False, description="also sessions that ended with no rep"),
) -> list[SessionPublic]:
    """The newest first; the open session always, ended ones only if they hold a rep."""
    return [SessionPublic(**s) for s in store.sessions(limit, include_empty=include_empty)]


def _detail(store: StoreDep, session_id: int) -> SessionDetail:
    session = store.session(session_id)
    if session is None:
        raise HTTPException(404, f"no session {session_id}")
    reps = store.reps(session_id)
    return SessionDetail(**session, summary=_summary(reps), reps=reps)


def _summary(reps: list[dict]) -> SessionSummary:
    exercises, unrecognised = summarise_session(reps)
    return SessionSummary(
        exercises=[
            ExerciseSummary(
                exercise=e.exercise, reps=e.reps, standard=e.standard, not_judged=e.not_judged,
                mean_score=None if e.mean_score is None else round(e.mean_score, 1),
                work_on=[Advice(advice=a, reps=n) for a, n in e.work_on],
            )
            for e in exercises
        ],
        unrecognised=unrecognised,
    )  # fmt: skip


SessionId = Annotated[int, Path(ge=1, le=SQLITE_INT_MAX, description="a session's id")]


@router.get("/{session_id}")
def get_session(session_id: SessionId, store: StoreDep) -> SessionDetail:
    return _detail(store, session_id)


def _spreadsheet_time(at: float) -> str:
    """A rep's time (Unix seconds, as the JSON keeps it) as ISO 8601 in UTC, which a
    spreadsheet reads as a date and time; 1797427551.48 read as a number."""
    return datetime.fromtimestamp(at, UTC).isoformat(timespec="seconds")


@router.get("/{session_id}/export")
def export_session(
    session_id: SessionId, store: StoreDep, format: Literal["json", "csv"] = "json"
) -> Response:
    """The session with every rep, as a JSON document or one CSV row per rep."""
    detail = _detail(store, session_id)
    name = f"kinefit-session-{session_id}.{format}"
    headers = {"Content-Disposition": f'attachment; filename="{name}"'}
    if format == "json":
        return JSONResponse(detail.model_dump(), headers=headers)
    out = io.StringIO()
    writer = csv.writer(out)
    writer.writerow(CSV_FIELDS)
    for rep in detail.reps:
        row = rep.model_dump()
        row["cues"], row["unseen"] = " | ".join(rep.cues), " | ".join(rep.unseen)
        row["at"] = _spreadsheet_time(rep.at)
        if not rep.judged:  # no verdict: a spreadsheet's mean of the column is the page's
            row["score"] = row["standard"] = ""
        writer.writerow([row[f] for f in CSV_FIELDS])
    return Response(out.getvalue(), media_type="text/csv", headers=headers)
