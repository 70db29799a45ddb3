"""``POST /api/source``: switch the live source (and the simulator's exercise) at run time."""

from __future__ import annotations

from fastapi import APIRouter, HTTPException

from app.api.deps import LiveDep
from app.schemas import SourceChanged, SourceSpec
from app.sources import check_playable
from pipeline.errors import KinefitError

router = APIRouter(prefix="/api", tags=["live"])


@router.post("/source", responses={422: {"description": "a file the source cannot play"}})
def switch_source(spec: SourceSpec, live: LiveDep) -> SourceChanged:
    """Takes effect between two frames; a new session starts. A file that cannot be played
    is refused, and the running source goes on."""
    try:
        check_playable(spec)
    except (KinefitError, OSError) as exc:
        raise HTTPException(422, str(exc)) from None
    return SourceChanged(session=live.switch(spec), source=spec)
