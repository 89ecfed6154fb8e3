"""volpipe's own ray caster: :func:`render` (scene + timestep → image) and slice views.

``volpipe.render`` is both this package and the function: importing the package
binds it as the attribute ``volpipe.render``, so the module itself is made
callable (``volpipe.render(scene, timestep)`` calls :func:`render`).
"""
from __future__ import annotations

import sys
import types

from .api import RenderResult, prepare, render

__all__ = ["render", "RenderResult", "prepare"]


class _CallableModule(types.ModuleType):
    def __call__(self, *args, **kwargs):
        return render(*args, **kwargs)


sys.modules[__name__].__class__ = _CallableModule
