"""``POST /api/score``: a skeleton sequence in, the same rep JSON as ``kinefit score --json``."""

from __future__ import annotations

import threading

from fastapi import APIRouter, HTTPException, Request
from fastapi.concurrency import run_in_threadpool

from app.api.deps import CoachDep, SettingsDep
from app.api.uploads import read_upload, request_file
from app.schemas import ScoreResult
from pipeline.coach.coach import Coach
from pipeline.coach.reps import NotScorable, score_file
from pipeline.sequence import SkeletonSequence

router = APIRouter(prefix="/api", tags=["score"])

BODY = {
    "requestBody": {
        "description": "a skeleton file (Kinefit JSON, CSV, NPZ, UI-PRMD, Kinect export, NTU"
        " RGB+D) as the body, or a multipart form with a `file` field",
        "content": {
            "application/json": {"schema": {"type": "object"}},
            "text/csv": {"schema": {"type": "string"}},
            "multipart/form-data": {
                "schema": {
                    "type": "object",
                    "properties": {"file": {"type": "string", "format": "binary"}},
                }
            },
        },
    }
}


@router.post("/score", openapi_extra=BODY)
async def score(
    request: Request, coach: CoachDep, settings: SettingsDep, whole: bool = False
) -> ScoreResult:
    """Cut the sequence into reps (or take it whole) and recognise and score each."""
    name, data = await request_file(request)
    limits = {"max_bytes": settings.max_upload_bytes, "max_frames": settings.max_frames}
    seq = await run_in_threadpool(read_upload, name, data, **limits)
    try:
        results = await run_in_threadpool(_score, request.app.state.coach_lock, coach, seq, whole)
    except NotScorable as exc:
        raise HTTPException(422, f"{name}: {exc}") from None
    return ScoreResult(file=name, reps=[r.to_json() for r in results])


def _score(lock: threading.Lock, coach: Coach, seq: SkeletonSequence, whole: bool) -> list:
    """In a worker thread: the lock is taken there, never on the event loop (which would
    stall every request, and deadlock when two scores overlap)."""
    with lock:
        return score_file(coach, seq, whole=whole)
