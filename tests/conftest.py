"""Shared fixtures: the real recordings in ../shared/data, skipped with a reason when absent."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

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
