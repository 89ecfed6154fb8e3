"""Shared fixtures: the real sample data beside the project, temporary dirs."""
from __future__ import annotations

import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("VOLPIPE_SHARED", ROOT.parent / "shared"))
SHARED_DATA = SHARED / "data"

os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
os.environ.setdefault("MPLBACKEND", "Agg")


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """``../shared/data`` (real sample files); skips when it is absent."""
    if not SHARED_DATA.is_dir():
        pytest.skip(f"real sample data not found at {SHARED_DATA} (../shared is absent)")
    return SHARED_DATA


@pytest.fixture(scope="session")
def pig8(shared_data) -> Path:
    path = shared_data / "pig8.fld"
    if not path.is_file():
        pytest.skip(f"{path} not found")
    return path
