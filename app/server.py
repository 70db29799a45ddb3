"""The web app: FastAPI (REST, ``/ws/live``, the dashboard's files, offline ``/docs``) wired to
the store, the template library, the worker process and the viser avatar.

Everything a browser loads comes from this server or viser's (whose client is a single
prebuilt file in its wheel), so the app works with no internet: Swagger UI's files are
vendored in ``static/vendor/swagger-ui`` instead of FastAPI's CDN default. Who may call what
and how large a body may be is :mod:`app.security`'s job (a middleware around everything).
"""

from __future__ import annotations

import asyncio
import threading
from contextlib import asynccontextmanager
from dataclasses import asdict
from pathlib import Path

from fastapi import FastAPI, Request
from fastapi.exception_handlers import http_exception_handler
from fastapi.exceptions import RequestValidationError
from fastapi.openapi.docs import get_swagger_ui_html
from fastapi.responses import FileResponse, HTMLResponse, JSONResponse, Response
from fastapi.staticfiles import StaticFiles
from starlette.exceptions import HTTPException as StarletteHTTPException

from app.api.routes import health, live, report, score, sessions, source, templates
from app.defaults import DefaultEnrolment, has_defaults
from app.hub import Hub
from app.library import GuardedLibrary
from app.schemas import plain_message
from app.security import Guard
from app.settings import Settings
from app.sources import SourceSpec
from app.store import Store
from pipeline.coach.coach import Coach

STATIC = Path(__file__).resolve().parents[1] / "static"
# The two pages with the avatar ask to be keyed by origin, not by site. Ports do not make a
# site, so without this Chromium runs the page and viser's avatar iframe (the same host,
# another port) in one process, on one main thread. Where WebGL is drawn in software (no
# GPU) the avatar then took that thread: a click on the coach page waited ~18 s. Keyed by
# origin, the iframe gets a process of its own and the click takes 0.1 s. The header only
# forbids ``document.domain``, which the pages do not use.
PAGE_HEADERS = {"Origin-Agent-Cluster": "?1"}


def initial_source(settings: Settings) -> SourceSpec:
    if settings.source == "sim":
        return SourceSpec(kind="sim", exercise=settings.exercise)
    if settings.source == "webcam":
        return SourceSpec(kind="webcam", device=int(settings.source_arg or 0))
    return SourceSpec(kind=settings.source, path=settings.source_arg)


def create_app(settings: Settings | None = None) -> FastAPI:
    settings = settings or Settings()

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        settings.data_dir.mkdir(parents=True, exist_ok=True)
        store = Store(settings.database)
        library = GuardedLibrary(settings.templates_dir, create=True)
        app.state.defaults = None
        if settings.enroll_defaults and not has_defaults(library):
            print(
                "kinefit: first start: enrolling the simulator's exercises as templates"
                " (10-20 s, in the background)",
                flush=True,
            )
            app.state.defaults = DefaultEnrolment(settings.templates_dir)
            app.state.defaults.start()
        store.sync_templates((asdict(t) for t in library.templates()), library.version)
        app.state.store, app.state.library, app.state.hub = (
            store,
            library,
            Hub(settings.client_queue),
        )
        app.state.coach, app.state.coach_lock = Coach(library), threading.Lock()
        app.state.avatar = app.state.live = None
        if settings.avatar:
            from app.avatar import Avatar

            # viser has no auth of its own: a private server shows the avatar to this machine
            host = "127.0.0.1" if settings.private else settings.host
            app.state.avatar = Avatar(host, settings.viser_port, settings.avatar_hz)
        if settings.worker:
            from app.live import Live

            app.state.live = Live(
                store=store,
                hub=app.state.hub,
                templates_dir=str(settings.templates_dir),
                spec=initial_source(settings),
                frame_queue=settings.frame_queue,
                silent_s=settings.worker_silent_s,
                on_frame=app.state.avatar.offer if app.state.avatar else None,
                pose_model=str(settings.pose_model) if settings.pose_model else None,
            )
            app.state.live.start(asyncio.get_running_loop())
        try:
            yield
        finally:
            if app.state.defaults is not None:
                app.state.defaults.stop()
            if app.state.live is not None:
                app.state.live.stop()
            if app.state.avatar is not None:
                app.state.avatar.close()
            store.close()

    app = FastAPI(
        title="Kinefit",
        summary="Real-time fitness coach: live skeleton, rep counts, scores and cues.",
        version="0.1.0",
        docs_url=None,
        redoc_url=None,
        lifespan=lifespan,
    )
    app.state.settings = settings
    app.add_middleware(
        Guard,
        token=settings.bearer_token(),
        private=settings.private,
        origins=settings.cors_origins,
        max_bytes=settings.max_upload_bytes,
    )
    if settings.cors_origins:
        from fastapi.middleware.cors import CORSMiddleware

        app.add_middleware(
            CORSMiddleware,
            allow_origins=settings.cors_origins,
            allow_methods=["*"],
            allow_headers=["Authorization", "Content-Type"],
        )
    for module in (health, source, templates, score, sessions, live, report):
        app.include_router(module.router)

    @app.exception_handler(StarletteHTTPException)
    async def http_error(request: Request, exc: StarletteHTTPException) -> Response:
        """Our own 422s (a file too short to score, a still template) in the shape of the
        validation 422s below, ``errors`` and all, so a client reads every 422 one way."""
        if exc.status_code != 422:
            return await http_exception_handler(request, exc)
        message = str(exc.detail)
        error = {"type": "value_error", "loc": [], "msg": message}
        return JSONResponse(
            {"detail": message, "errors": [error]}, status_code=422, headers=exc.headers
        )

    @app.exception_handler(RequestValidationError)
    async def validation_error(request: Request, exc: RequestValidationError) -> JSONResponse:
        """422 with one readable message besides pydantic's details."""
        parts, errors = [], []
        for error in exc.errors():
            where = ".".join(str(p) for p in error.get("loc", ()) if p != "body")
            said = plain_message(error)
            if error.get("type") == "json_invalid":  # loc ("body", N): N a character's place
                why = error.get("ctx", {}).get("error", "")
                where, said = "", f"the body is not JSON ({why})" if why else "the body is not JSON"
            parts.append(f"{where}: {said}" if where else said)
            errors.append({**error, "msg": said})
            if "error" in error.get("ctx", {}):  # a validator's exception: its words, as said
                errors[-1]["ctx"] = {**error["ctx"], "error": said}
        return JSONResponse(
            {"detail": "; ".join(parts), "errors": jsonable(errors)}, status_code=422
        )

    @app.get("/docs", include_in_schema=False)
    def docs() -> HTMLResponse:
        return get_swagger_ui_html(
            openapi_url=app.openapi_url,
            title="Kinefit API",
            swagger_js_url="/static/vendor/swagger-ui/swagger-ui-bundle.js",
            swagger_css_url="/static/vendor/swagger-ui/swagger-ui.css",
            swagger_favicon_url="/static/vendor/swagger-ui/favicon-32x32.png",
        )

    @app.get("/", include_in_schema=False)
    def dashboard() -> FileResponse:
        return FileResponse(STATIC / "index.html", headers=PAGE_HEADERS)

    @app.get("/coach", include_in_schema=False)
    def coach_page() -> FileResponse:
        return FileResponse(STATIC / "coach.html", headers=PAGE_HEADERS)

    app.mount("/static", StaticFiles(directory=STATIC), name="static")
    app.openapi = lambda: _with_bearer(app, private=settings.private)
    return app


def _with_bearer(app: FastAPI, *, private: bool) -> dict:
    """The OpenAPI schema with the Bearer scheme on every write (and read, when private), so
    Swagger UI's "Authorize" button sends the token."""
    if app.openapi_schema is None:
        from fastapi.openapi.utils import get_openapi

        schema = get_openapi(title=app.title, version=app.version, summary=app.summary,
                             routes=app.routes)  # fmt: skip
        schema.setdefault("components", {})["securitySchemes"] = {
            "bearer": {"type": "http", "scheme": "bearer"}
        }
        for path, operations in schema["paths"].items():
            for method, operation in operations.items():
                if method != "get" or (private and path != "/api/health"):
                    operation["security"] = [{"bearer": []}]
        schemas = schema["components"].get("schemas", {})
        if "HTTPValidationError" in schemas:
            schemas["HTTPValidationError"] = VALIDATION_ERROR
        app.openapi_schema = schema
    return app.openapi_schema


VALIDATION_ERROR = {
    "title": "HTTPValidationError",
    "type": "object",
    "description": "Every 422: one readable message, and each problem in pydantic's shape"
    " (the handlers in create_app; FastAPI's default would be an array in detail)",
    "properties": {
        "detail": {"type": "string", "title": "Detail"},
        "errors": {
            "type": "array",
            "title": "Errors",
            "items": {"$ref": "#/components/schemas/ValidationError"},
        },
    },
    "required": ["detail", "errors"],
}  # the 422 body as sent


def jsonable(errors: list[dict]) -> list[dict]:
    """pydantic's error dicts without the input, and ``ctx``'s values (a validator's
    exception among them) as text: ``{"error": "must be ..."}``, not the Python repr
    ``"{'error': ValueError('must be ...')}"`` of the whole."""
    return [
        {
            k: ({key: str(value) for key, value in v.items()} if k == "ctx" else v)
            for k, v in e.items()
            if k != "input"
        }
        for e in errors
    ]
