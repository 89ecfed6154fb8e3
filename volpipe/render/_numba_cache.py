"""Numba's on-disk cache for the renderer, keyed by *all* of the renderer's sources.

Numba stamps a cached function with a hash of its own source file only, while the
machine code it stores contains the device functions it calls from other files (the
marches, sampling, shading, macrocells, ...). Edit ``kernels/sampling.py`` and
``kernels/driver.py``'s cached ``render_bands`` would keep the old sampling. The locators
registered here stamp every function of ``volpipe/render/`` with one hash of every
``.py`` file under it, so any change to the renderer recompiles what depends on it.
Installed by ``volpipe/render/__init__.py`` before any kernel module is imported.
"""
from __future__ import annotations

import functools
import hashlib
from pathlib import Path

from ..startup import numba_import

with numba_import():  # the first import of Numba on the render path (volpipe/startup.py)
    from numba.core import caching

ROOT = Path(__file__).resolve().parent


@functools.cache
def renderer_stamp() -> bytes:
    """The stamp of every cached renderer function.

    Returns
    -------
    bytes
        SHA-256 over the paths and contents of the ``.py`` files under
        ``volpipe/render/``, read once per process (as Numba reads its own stamp once
        per function, when the function is defined).
    """
    h = hashlib.sha256()
    for path in sorted(str(p) for p in ROOT.rglob("*.py")):
        h.update(path.encode())
        h.update(Path(path).read_bytes())
    return h.digest()


@functools.lru_cache(maxsize=None)
def _in_renderer(py_file: str) -> bool:
    """Whether source file ``py_file`` lies under ``volpipe/render/`` (asked once per file:
    the renderer decorates 90 functions from 20 files)."""
    try:
        return Path(py_file).resolve().is_relative_to(ROOT)
    except (OSError, ValueError):
        return False


_WRITABLE: set = set()  # cache directories found writable in this process


class _RendererStampMixin:
    def get_source_stamp(self):
        return renderer_stamp()

    def ensure_cache_path(self):
        # Numba checks by creating a temporary file, for every decorated function; once per
        # directory and process is enough (0.02 s of each process's import measured).
        path = self.get_cache_path()
        if path not in _WRITABLE:
            super().ensure_cache_path()
            _WRITABLE.add(path)

    @classmethod
    def from_function(cls, py_func, py_file):
        return super().from_function(py_func, py_file) if _in_renderer(py_file) else None


class RendererUserLocator(_RendererStampMixin, caching.UserProvidedCacheLocator):
    """``NUMBA_CACHE_DIR`` locator with the renderer-wide stamp."""


class RendererInTreeLocator(_RendererStampMixin, caching.InTreeCacheLocator):
    """``__pycache__`` locator with the renderer-wide stamp."""


def install() -> None:
    """Put the renderer's locators first (once), and apply the command line's start-up
    skips when it asked for them (``volpipe/startup.py``)."""
    from ..startup import apply
    apply()
    classes = caching.CacheImpl._locator_classes
    for cls in (RendererInTreeLocator, RendererUserLocator):
        if cls not in classes:
            classes.insert(0, cls)
