"""``/api/health``, ``/api/status``, ``/api/exercises``: up?, doing what?, knowing what?"""

from __future__ import annotations

from importlib.metadata import version
from typing import Any

from fastapi import APIRouter, Request

from app.api.deps import LibraryDep
from app.schemas import Exercise, Health

router = APIRouter(prefix="/api", tags=["status"])


@router.get("/health")
def health(request: Request) -> Health:
    """Always open (no token), for health checks; 200 whenever the server answers."""
    state = request.app.state
    live, avatar, settings = state.live, state.avatar, state.settings
    status = live.status() if live else {"state": "off"}
    defaults = state.defaults  # the first start's enrolment, if this start made one
    problems = state.library.problems
    if defaults and defaults.problem:
        problems.append(defaults.problem)
    return Health(
        status="ok" if status["state"] in ("off", "starting", "running") else "degraded",
        version=version("kinefit"),
        state=status["state"],
        source=status.get("label"),
        error=status.get("error") if status["state"] != "running" else None,
        person=status.get("person"),
        worker_alive=bool(live and live.worker_alive),
        restarts=live.restarts if live else 0,
        fps=status.get("fps"),
        template_problems=problems,
        enrolling_defaults=bool(defaults and defaults.running),
        auth="token" if settings.bearer_token() else "loopback-only",
        private=settings.private,
        viser_port=avatar.port if avatar else None,
    )


@router.get("/status")
def status(request: Request) -> dict[str, Any]:
    """The live source, its fps and cost per frame, this session's rep count and last rep."""
    live, avatar = request.app.state.live, request.app.state.avatar
    state = live.status() if live else {"state": "off"}
    return {
        **state,
        "template_problems": request.app.state.library.problems,
        "viser_port": avatar.port if avatar else None,
        "viewers": len(avatar.server.get_clients()) if avatar else 0,
        "last_rep": live.last_rep if live else None,
    }


@router.get("/exercises")
def exercises(library: LibraryDep) -> list[Exercise]:
    """Every exercise with templates, and every one the simulator can perform."""
    from pipeline.sim.exercises import EXERCISES

    templates = library.templates()
    names = sorted({t.exercise for t in templates} | set(EXERCISES))
    return [
        Exercise(
            name=name,
            templates=sum(t.exercise == name and t.correct for t in templates),
            error_examples=sum(t.exercise == name and not t.correct for t in templates),
            simulated=name in EXERCISES,
            form_errors=[e.name for e in EXERCISES[name].form_errors] if name in EXERCISES else [],
        )
        for name in names
    ]
