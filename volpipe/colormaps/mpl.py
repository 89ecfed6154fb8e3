"""volpipe's maps in matplotlib's colormap registry, without importing matplotlib.

``import volpipe`` calls :func:`install`: when matplotlib is already imported the
``volpipe:*`` maps (and their ``_r`` reverses) are registered at once; otherwise a
one-shot import hook registers them right after ``import matplotlib`` finishes, so
``matplotlib.colormaps["volpipe:water"]`` works as it does for cmocean and colorcet,
while a render that never touches matplotlib never loads it. The registered maps
are lazy: a table is built on its first use, not at registration.
"""
from __future__ import annotations

import functools
import importlib.abc
import sys
import warnings

__all__ = ["install", "register", "N_ENTRIES"]

#: Entries of each registered matplotlib map (matplotlib's own default size).
N_ENTRIES = 256


@functools.lru_cache(maxsize=1)
def _lazy_class():
    from matplotlib.colors import Colormap, ListedColormap

    class LazyListedColormap(ListedColormap):
        """A ListedColormap whose colours come from :func:`volpipe.colormaps.lut_srgb` on
        first use (the registry copies and resamples maps as ListedColormap does)."""

        def __init__(self, name: str, n: int = N_ENTRIES) -> None:
            self._source = name
            self._colors = None
            Colormap.__init__(self, name, n)

        @property
        def colors(self):
            if self._colors is None:
                from .registry import lut_srgb
                self._colors = lut_srgb(self._source, self.N)
            return self._colors

        @colors.setter
        def colors(self, value):
            self._colors = value

    return LazyListedColormap


def register(n: int = N_ENTRIES) -> list[str]:
    """Register volpipe's maps (and ``_r`` reverses) with matplotlib.

    Registering again replaces the entries silently. Imports matplotlib; each map's table
    is computed on its first use, not here.

    Parameters
    ----------
    n : int, default N_ENTRIES
        Entries of each ``ListedColormap`` (sRGB-encoded, from :func:`lut_srgb`).

    Returns
    -------
    list of str
        The registered names (``volpipe:<map>``, ``volpipe:<map>_r``).
    """
    import matplotlib

    from .registry import names
    cls = _lazy_class()
    done = []
    for full in names("volpipe"):
        for nm in (full, full + "_r"):
            if nm in matplotlib.colormaps:  # re-registration: replace without a warning
                matplotlib.colormaps.unregister(nm)
            matplotlib.colormaps.register(cls(nm, n), name=nm)
            done.append(nm)
    return done


def _register_quietly() -> None:
    try:
        register()
    except Exception as exc:  # never break the user's `import matplotlib`
        warnings.warn(f"volpipe: registering colormaps with matplotlib failed: {exc}",
                      RuntimeWarning, stacklevel=2)


class _Loader(importlib.abc.Loader):
    """Runs matplotlib's own loader, then registers the maps."""

    def __init__(self, inner) -> None:
        self.inner = inner

    def __getattr__(self, name):  # resource readers, get_filename, ... : matplotlib's own
        return getattr(self.inner, name)

    def create_module(self, spec):
        return self.inner.create_module(spec)

    def exec_module(self, module) -> None:
        self.inner.exec_module(module)
        _register_quietly()


class _Finder(importlib.abc.MetaPathFinder):
    """Finds ``matplotlib`` through the other finders and wraps its loader (once)."""

    def find_spec(self, fullname, path=None, target=None):
        if fullname != "matplotlib":
            return None
        _uninstall_finder()
        for finder in sys.meta_path:  # the finders after this one, editable installs included
            find = getattr(finder, "find_spec", None)
            spec = find(fullname, path, target) if find is not None else None
            if spec is not None:
                break
        else:
            return None
        if spec.loader is None or not hasattr(spec.loader, "exec_module"):
            return spec
        spec.loader = _Loader(spec.loader)
        return spec


def _uninstall_finder() -> None:
    sys.meta_path[:] = [f for f in sys.meta_path if not isinstance(f, _Finder)]


def install() -> None:
    """Register now if matplotlib is imported, else when it is (see the module docstring)."""
    mpl = sys.modules.get("matplotlib")
    if mpl is not None and hasattr(mpl, "colormaps"):
        _register_quietly()
    elif mpl is None and not any(isinstance(f, _Finder) for f in sys.meta_path):
        sys.meta_path.insert(0, _Finder())
