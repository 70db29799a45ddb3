"""``/report/``: the evaluation report that ``kinefit eval sim --report DIR`` wrote.

Served from ``<data_dir>/report`` (write it with ``kinefit eval sim --report
kinefit-data/report``), read-only; a path that leaves the folder is a 404, as is a
missing report: with the command that makes one, as a page for a browser (the nav's Report
link on a fresh install) and as JSON for anything else.
"""

from __future__ import annotations

import html
from pathlib import Path

from fastapi import APIRouter, HTTPException, Request
from fastapi.responses import FileResponse, HTMLResponse, RedirectResponse, Response

router = APIRouter(tags=["report"], include_in_schema=False)
COMMAND = "kinefit eval sim --report {folder}"
MISSING = f"no report yet: run `{COMMAND}`"
PAGE = Path(__file__).resolve().parents[3] / "static" / "no-report.html"


def _folder(request: Request) -> Path:
    return (Path(request.app.state.settings.data_dir) / "report").resolve()


@router.get("/report")
def report_root() -> RedirectResponse:
    return RedirectResponse("/report/")


@router.get("/report/{path:path}")
def report_file(request: Request, path: str = "") -> Response:
    """A file of the report folder; the folder itself is its ``index.html``."""
    folder = _folder(request)
    target = (folder / (path or "index.html")).resolve()
    if target.is_relative_to(folder) and target.is_file():
        return FileResponse(target)
    if path:
        raise HTTPException(404, "not in the report")
    if "text/html" in request.headers.get("accept", ""):
        page = PAGE.read_text().replace("{command}", html.escape(COMMAND.format(folder=folder)))
        return HTMLResponse(page, status_code=404)
    raise HTTPException(404, MISSING.format(folder=folder))
