"""volpipe: a scientific volume-rendering pipeline.

The public API is re-exported here lazily so that ``import volpipe`` stays cheap
(NumPy loads with the first data type used, numba and VTK only when a renderer or
reference is used; ``volpipe --help`` imports none of them).
"""
from __future__ import annotations

import importlib

__version__ = "0.1.0"

from .colormaps import mpl as _colormaps_mpl  # noqa: E402

# volpipe:* maps in matplotlib's registry, as cmocean does, without importing matplotlib
_colormaps_mpl.install()

_LAZY = {
    **{name: ("volpipe.volume", name) for name in ("FieldStats", "Grid", "Timestep", "Volume",
                                                    "VolumeError")},
    "read": ("volpipe.io", "read"),
    "Scene": ("volpipe.scene", "Scene"),
    "render": ("volpipe.render", "render"),
}

__all__ = ["__version__", *_LAZY]


def __getattr__(name: str):
    if name in _LAZY:
        mod, attr = _LAZY[name]
        return getattr(importlib.import_module(mod), attr)
    raise AttributeError(f"module 'volpipe' has no attribute {name!r}")
