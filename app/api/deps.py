"""What routes depend on, as ``Annotated`` aliases (set up by :func:`app.server.create_app`)."""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, HTTPException, Request

from app.library import GuardedLibrary
from app.live import Live
from app.settings import Settings
from app.store import Store
from pipeline.coach.coach import Coach


def _store(request: Request) -> Store:
    return request.app.state.store


def _settings(request: Request) -> Settings:
    return request.app.state.settings


def _library(request: Request) -> GuardedLibrary:
    return request.app.state.library


def _coach(request: Request) -> Coach:
    return request.app.state.coach


def _live(request: Request) -> Live:
    live = request.app.state.live
    if live is None:
        raise HTTPException(503, "the live worker is not running on this server")
    return live


SettingsDep = Annotated[Settings, Depends(_settings)]
StoreDep = Annotated[Store, Depends(_store)]
LibraryDep = Annotated[GuardedLibrary, Depends(_library)]
CoachDep = Annotated[Coach, Depends(_coach)]
LiveDep = Annotated[Live, Depends(_live)]
