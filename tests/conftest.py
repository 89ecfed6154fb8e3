"""Shared fixtures: the real sample data beside the project, temporary dirs."""
from __future__ import annotations

import atexit
import os
import shutil
import tempfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("VOLPIPE_SHARED", ROOT.parent / "shared"))
SHARED_DATA = SHARED / "data"

os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
# volpipe's user cache (the validation memo, volpipe/validated.py): one per test session,
# inherited by the processes the tests start, never the user's own
if "VOLPIPE_CACHE_DIR" not in os.environ:
    os.environ["VOLPIPE_CACHE_DIR"] = tempfile.mkdtemp(prefix="volpipe-test-cache-")
    atexit.register(shutil.rmtree, os.environ["VOLPIPE_CACHE_DIR"], ignore_errors=True)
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
