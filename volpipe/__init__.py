"""volpipe: a scientific volume-rendering pipeline.

The public API (``__all__``), re-exported here lazily so that ``import volpipe`` stays
cheap (NumPy loads with the first data type used, numba and VTK only when a renderer or
reference is used; ``volpipe --help`` imports none of them):

- data: :func:`read`, :func:`write`, :class:`Grid`, :class:`Volume`, :class:`Timestep`,
  :class:`FieldStats`;
- what to render: :class:`Scene`, :class:`Camera`, :class:`TransferFunction`;
- rendering: :func:`render` (``volpipe.render(scene, timestep)``) and its
  :class:`RenderResult`;
- errors: :mod:`volpipe.errors` (``VolumeError`` is also here).

``volpipe.render`` is the render *package* (``volpipe.render.api``, ``.camera``, ...) and is
callable: ``volpipe.render(scene, timestep, ...)`` is :func:`volpipe.render.api.render`
(see :mod:`volpipe.render`). See docs/architecture.md.
"""
from __future__ import annotations

import importlib

__version__ = "0.1.0"

from .colormaps import mpl as _colormaps_mpl  # noqa: E402

# volpipe:* maps in matplotlib's registry, as cmocean does, without importing matplotlib
_colormaps_mpl.install()

#: Public name → (module, attribute); attribute None: the module itself.
_LAZY = {
    "read": ("volpipe.io", "read"),
    "write": ("volpipe.io", "write"),
    "Scene": ("volpipe.scene", "Scene"),
    "render": ("volpipe.render", None),
    "RenderResult": ("volpipe.render.api", "RenderResult"),
    "Camera": ("volpipe.render.camera", "Camera"),
    "TransferFunction": ("volpipe.render.transfer", "TransferFunction"),
    **{name: ("volpipe.volume", name) for name in ("FieldStats", "Grid", "Timestep", "Volume",
                                                    "VolumeError")},
}

__all__ = ["__version__", *_LAZY]


def __getattr__(name: str):
    if name in _LAZY:
        mod, attr = _LAZY[name]
        module = importlib.import_module(mod)
        return module if attr is None else getattr(module, attr)
    raise AttributeError(f"module 'volpipe' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
