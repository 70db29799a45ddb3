"""Shared fixtures: the real recordings in ../shared/data, skipped with a reason when absent."""

from __future__ import annotations

import fcntl
import os
import shutil
from pathlib import Path

import pytest
from threadpoolctl import threadpool_limits

# One BLAS thread per process, unless asked otherwise: pytest-xdist runs a worker per core,
# and the servers, workers and simulators the tests start run beside them. OpenBLAS's own
# threads (one per core by default) then spin against each other in the coach's many small
# matrix products: tests/pipeline/coach/test_live.py alone took 29 s of CPU in 20 s, and
# 19 s of CPU with one thread in the same 20 s; beside two busy cores, 44 s against 31 s
# (session 36). The variable reaches the processes the tests start; threadpoolctl sets this
# one, whose BLAS may have been loaded already.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
threadpool_limits(int(os.environ["OPENBLAS_NUM_THREADS"]), user_api="blas")

REPO = Path(__file__).resolve().parents[1]
SHARED_DATA = Path(os.environ.get("KINEFIT_SHARED_DATA", REPO.parent / "shared" / "data"))


@pytest.fixture(scope="session")
def default_templates(tmp_path_factory, worker_id: str) -> Path:
    """The default enrolment (:func:`app.defaults.enroll_defaults`), made once per run and
    shared by pytest-xdist's workers: a module copies it (:func:`copy_of_defaults`) rather
    than simulating the 108 sessions again, ~9 s of CPU each."""
    from app.defaults import MARKER, enroll_defaults
    from pipeline.coach.templates import TemplateLibrary

    # with xdist, every worker's base folder sits in the run's own; alone, keep to ours
    root = tmp_path_factory.getbasetemp()
    if worker_id != "master":
        root = root.parent
    folder = root / "default-templates"
    with open(root / "default-templates.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # one worker enrols, the others wait for it
        if not (folder / MARKER).exists():
            partial = root / "default-templates.partial"
            shutil.rmtree(partial, ignore_errors=True)
            enroll_defaults(TemplateLibrary(partial, create=True))
            partial.rename(folder)
    return folder


def library_of(defaults: Path, folder: Path, exercises: set[str]) -> Path:
    """A library at ``folder`` holding only the default enrolment's templates of
    ``exercises``: a worker fits 16 of them in a tenth of the time it takes for all 132."""
    from pipeline.coach.templates import NewTemplate, TemplateLibrary

    source = TemplateLibrary(defaults)
    TemplateLibrary(folder, create=True).add_many(
        NewTemplate(source.sequence(t), t.exercise, t.correct, t.error, t.source, t.group)
        for t in source.templates()
        if t.exercise in exercises
    )
    return folder


def copy_of_defaults(defaults: Path, folder: Path) -> Path:
    """A folder of its own holding the default enrolment (the marker too, so a server
    started on it does not enrol them again)."""
    shutil.copytree(defaults, folder, dirs_exist_ok=True)
    return folder


@pytest.fixture(scope="session")
def uiprmd_dir() -> Path:
    path = SHARED_DATA / "ui-prmd"
    if not path.is_dir():
        pytest.skip(f"UI-PRMD data not found at {path} (set KINEFIT_SHARED_DATA)")
    return path


@pytest.fixture(scope="session")
def kimore_dir() -> Path:
    path = SHARED_DATA / "kimore-sample"
    if not path.is_dir():
        pytest.skip(f"KIMORE sample not found at {path} (set KINEFIT_SHARED_DATA)")
    return path
