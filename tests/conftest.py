"""Shared fixtures: the real recordings in ../shared/data, skipped with a reason when absent."""

from __future__ import annotations

import os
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
