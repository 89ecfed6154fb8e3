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
import os
from pathlib import Path

from numba.core import caching

ROOT = Path(__file__).resolve().parent


@functools.lru_cache(maxsize=4)
def _stamp(key) -> bytes:
    h = hashlib.sha256()
    for path, _, _ in key:
        h.update(path.encode())
        h.update(Path(path).read_bytes())
    return h.digest()


def renderer_stamp() -> bytes:
    """SHA-256 over the renderer's sources (re-read when a file's mtime or size changes)."""
    files = sorted(str(p) for p in ROOT.rglob("*.py"))
    key = tuple((f, os.stat(f).st_mtime_ns, os.stat(f).st_size) for f in files)
    return _stamp(key)


class _RendererStampMixin:
    def get_source_stamp(self):
        return renderer_stamp()

    @classmethod
    def from_function(cls, py_func, py_file):
        try:
            inside = Path(py_file).resolve().is_relative_to(ROOT)
        except (OSError, ValueError):
            inside = False
        return super().from_function(py_func, py_file) if inside else None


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
