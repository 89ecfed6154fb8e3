"""volpipe's own ray caster: everything a render needs, and nothing else.

Modules: ``camera`` (views), ``transfer`` / ``transfer2d`` (1-D and 2-D transfer
functions), ``shading`` (Phong / Blinn–Phong), ``gradient`` (central differences),
``macrocells`` (empty-space skipping), the Numba kernels (``kernels``), the validating
API (``api``: :func:`render`, :class:`RenderResult`) and ``slices``.

``volpipe.render`` is this package, and the package is callable:
``volpipe.render(scene, timestep, ...)`` is :func:`volpipe.render.api.render` (same
signature and docstring, see :class:`RenderPackage`). One object, not a function that the
import system replaces by the package (it sets ``volpipe.render`` to this package as soon
as any ``volpipe.render.*`` module is imported, so a plain function of that name could not
stay). The API loads lazily, so importing ``volpipe.render.camera`` (as the scene loader
does) costs no Numba import. See docs/architecture.md ("Public API").
"""
from __future__ import annotations

import importlib
import sys
import types

__all__ = ["render", "RenderResult", "prepare"]


class RenderPackage(types.ModuleType):
    """The type of the ``volpipe.render`` package: a module that renders when called.

    Python lets a module's ``__class__`` be a subclass of :class:`types.ModuleType`
    (Python data model, "Customizing module attribute access"); this one adds
    ``__call__`` (= :func:`volpipe.render.api.render`) and loads ``render``,
    ``RenderResult`` and ``prepare`` from :mod:`volpipe.render.api` on first use.
    """

    def __call__(self, *args, **kwargs):
        from .api import render
        return render(*args, **kwargs)

    def __getattr__(self, name):
        if name in __all__:
            return getattr(importlib.import_module(".api", __name__), name)
        if name == "__signature__":  # inspect.signature(volpipe.render): render's
            import inspect
            return inspect.signature(importlib.import_module(".api", __name__).render)
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


sys.modules[__name__].__class__ = RenderPackage
