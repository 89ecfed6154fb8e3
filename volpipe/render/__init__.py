"""volpipe's own ray caster: everything a render needs, and nothing else.

Modules: ``camera`` (views), ``transfer`` / ``transfer2d`` (1-D and 2-D transfer
functions), ``shading`` (Phong / Blinn–Phong), ``gradient`` (central differences),
``macrocells`` (empty-space skipping), the Numba kernels (``kernels``), the validating
API (``api``: :func:`render`, :class:`RenderResult`) and ``slices``.

``volpipe.render`` is both this package and the function: the module itself is made
callable (``volpipe.render(scene, timestep)`` calls :func:`render`). The API loads
lazily, so importing ``volpipe.render.camera`` (as the scene loader does) costs no
Numba import.
"""
from __future__ import annotations

import importlib
import sys
import types

__all__ = ["render", "RenderResult", "prepare"]


class _CallableModule(types.ModuleType):
    def __call__(self, *args, **kwargs):
        from .api import render
        return render(*args, **kwargs)

    def __getattr__(self, name):
        if name in __all__:
            return getattr(importlib.import_module(".api", __name__), name)
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


sys.modules[__name__].__class__ = _CallableModule
