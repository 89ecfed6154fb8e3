"""Colormap names → linear-RGB lookup tables (volpipe's own maps and matplotlib's).

A name is ``"volpipe:<map>"`` (designed here, see :mod:`volpipe.colormaps.maps`), any
matplotlib colormap name (``"viridis"``, ``"magma_r"``, …), a colorcet name as colorcet
registers it with matplotlib (``"cet_CET_L20"``, ``"cet_fire"``, ``"cet_bmy"``) or a cmocean
name (``"cmo.thermal"``, ``"cmo.deep"``). Any may end in ``_r`` for the reversed map.
Tables are float64 **linear** sRGB in [0, 1], shape (n, 3).
"""
from __future__ import annotations

import difflib
import functools
import warnings

import numpy as np

from ._srgb import linear_to_srgb, srgb_to_linear
from .tables import SAMPLES, load_table

PREFIX = "volpipe:"
#: Entries a volpipe map is designed at; other sizes interpolate this table.
DESIGN_SAMPLES = SAMPLES


def _volpipe_specs() -> dict:
    from .maps import MAPS
    return MAPS


def names(source: str = "volpipe") -> list[str]:
    """Available colormap names.

    Parameters
    ----------
    source : {"volpipe", "matplotlib", "colorcet", "cmocean", "all"}
        ``"volpipe"``: volpipe's maps (``volpipe:water`` …); ``"matplotlib"``: every map
        registered with matplotlib (reversed ``_r`` forms included, and colorcet's and
        cmocean's once imported); ``"colorcet"`` / ``"cmocean"``: that package's names
        (``cet_…`` / ``cmo.…``; importing it); ``"all"``: volpipe's and matplotlib's.

    Returns
    -------
    list of str
        Names :func:`lut` accepts (volpipe's in design order, the others sorted).

    Raises
    ------
    ValueError
        An unknown ``source``, or colorcet / cmocean not installed.
    """
    if source in ("colorcet", "cmocean"):
        prefix = {v: k for k, v in PACKAGES.items()}[source]
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", DeprecationWarning)  # see _matplotlib_srgb
                __import__(source)
        except ImportError:
            raise ValueError(f"names(source={source!r}): {source} is not installed") from None
        return _package_names(prefix)
    if source not in ("volpipe", "matplotlib", "all"):
        raise ValueError(f"names(source={source!r}): expected 'volpipe', 'matplotlib', "
                         "'colorcet', 'cmocean' or 'all'")
    out: list[str] = []
    if source in ("volpipe", "all"):
        out += [PREFIX + k for k in _volpipe_specs()]
    if source in ("matplotlib", "all"):
        import matplotlib
        out += sorted(n for n in matplotlib.colormaps if not n.startswith(PREFIX))
    return out


#: Name prefixes of the colormap packages whose maps register with matplotlib on import.
PACKAGES = {"cet_": "colorcet", "cmo.": "cmocean"}


def _package_names(prefix: str) -> list[str]:
    import matplotlib
    return sorted(n for n in matplotlib.colormaps if n.startswith(prefix))


def _unknown(name: str) -> ValueError:
    for prefix, module in PACKAGES.items():
        if name.startswith(prefix):
            known = _package_names(prefix)
            close = difflib.get_close_matches(name, known, n=4, cutoff=0.6)
            hint = f"; closest: {', '.join(close)}" if close else ""
            example = "cet_CET_L20, cet_fire, cet_CET_D1A" if module == "colorcet" \
                else "cmo.thermal, cmo.deep, cmo.balance"
            return ValueError(
                f"unknown {module} colormap {name!r}: expected one of the {len(known)} names "
                f"{module} registers with matplotlib, which start with {prefix!r} "
                f"(e.g. {example}){hint}")
    return ValueError(
        f"unknown colormap {name!r}; volpipe's maps are {', '.join(names('volpipe'))} "
        "(each also as <name>_r), and any matplotlib colormap name works "
        "(e.g. viridis, cividis, magma; see volpipe.colormaps.names('matplotlib'))")


@functools.lru_cache(maxsize=None)
def _volpipe_design(key: str) -> np.ndarray:
    """The sRGB-encoded table of one volpipe map (DESIGN_SAMPLES × 3), read-only, cached:
    the shipped table (volpipe/data/colormaps, see :mod:`volpipe.colormaps.tables`)."""
    return load_table(key, _volpipe_specs()[key])


def _resample(srgb: np.ndarray, n: int) -> np.ndarray:
    """Resample an (N, 3) encoded table to n entries, piecewise linear in encoded sRGB.

    Encoded sRGB is the space the tables were sampled in (close to perceptual), and the
    unit cube is convex, so interpolated entries stay in gamut without any clipping.
    """
    m = len(srgb)
    if m == n:
        return np.array(srgb, dtype=np.float64)
    x = np.linspace(0.0, 1.0, m)
    t = np.linspace(0.0, 1.0, n)
    return np.stack([np.interp(t, x, srgb[:, c]) for c in range(3)], axis=1)


def _matplotlib_srgb(name: str, n: int) -> np.ndarray | None:
    import matplotlib
    from matplotlib.colors import LinearSegmentedColormap, ListedColormap

    if name not in matplotlib.colormaps:
        # colorcet ("cet_…") and cmocean ("cmo.…") register their maps with matplotlib on
        # import; they are optional and not dependencies of volpipe.
        for prefix, module in PACKAGES.items():
            if name.startswith(prefix):
                try:
                    with warnings.catch_warnings():
                        # cmocean 3.0 registers with a ListedColormap argument that
                        # matplotlib 3.11 deprecates; harmless, and not the user's to fix
                        warnings.simplefilter("ignore", DeprecationWarning)
                        __import__(module)
                except ImportError:
                    raise ValueError(f"colormap {name!r} is a {module} name, but {module} is "
                                     f"not installed (pip install {module})") from None
    try:
        cmap = matplotlib.colormaps[name]
    except KeyError:
        return None
    if isinstance(cmap, ListedColormap):
        # The listed colours are samples of a continuous design: interpolate between them.
        table = np.asarray(cmap.colors, dtype=np.float64)[:, :3]
        if table.ndim != 2 or len(table) < 2:
            table = cmap(np.linspace(0.0, 1.0, cmap.N))[:, :3]
        return _resample(table, n)
    if isinstance(cmap, LinearSegmentedColormap):
        # Segment data define the map exactly at any resolution.
        return np.asarray(cmap.resampled(n)(np.arange(n)), dtype=np.float64)[:, :3]
    return np.asarray(cmap(np.linspace(0.0, 1.0, n)), dtype=np.float64)[:, :3]


def lut_srgb(name: str, n: int = 1024) -> np.ndarray:
    """Lookup table of a colormap, sRGB-encoded (what a PNG or matplotlib shows).

    Parameters
    ----------
    name : str
        As :func:`lut`.
    n : int, default 1024
        Number of entries (>= 2); entry i is the colour at i / (n − 1).

    Returns
    -------
    numpy.ndarray, shape (n, 3), float64
        sRGB-encoded values in [0, 1].

    Raises
    ------
    ValueError
        For an unknown name (the message lists volpipe's maps) or a bad ``n``.
    """
    if not isinstance(name, str) or not name:
        raise ValueError(f"colormap name must be a non-empty string, got {name!r}")
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 2:
        raise ValueError(f"colormap {name!r}: n must be an integer >= 2, got {n!r}")
    n = int(n)
    if name.startswith(PREFIX):
        key = name[len(PREFIX):]
        rev = False
        specs = _volpipe_specs()
        if key not in specs and key.endswith("_r") and key[:-2] in specs:
            key, rev = key[:-2], True
        if key not in specs:
            raise _unknown(name)
        out = _resample(_volpipe_design(key), n)
        out = out[::-1].copy() if rev else out
    else:
        out = _matplotlib_srgb(name, n)
        if out is None:
            raise _unknown(name)
    return np.clip(out, 0.0, 1.0)  # only removes float round-off (~1e-16) at the cube faces


def lut(name: str, n: int = 1024) -> np.ndarray:
    """Lookup table of a colormap in **linear** sRGB.

    Parameters
    ----------
    name : str
        ``"volpipe:<map>"`` (see :func:`names`), any matplotlib colormap name, a colorcet
        name (``"cet_CET_L20"``, ``"cet_fire"``) or a cmocean name (``"cmo.thermal"``); a
        trailing ``_r`` reverses the map. colorcet and cmocean are imported on first use.
    n : int, default 1024
        Number of entries (>= 2); entry i is the colour at i / (n − 1).

    Returns
    -------
    numpy.ndarray, shape (n, 3), float64
        Linear RGB in [0, 1] (sRGB primaries, D65), obtained from the map's encoded sRGB
        entries with the exact sRGB EOTF. Feed this to the renderer, which works in linear
        light.

    Raises
    ------
    ValueError
        For an unknown name (the message lists volpipe's maps) or a bad ``n``.
    """
    return srgb_to_linear(lut_srgb(name, n))


__all__ = ["lut", "lut_srgb", "names", "linear_to_srgb", "srgb_to_linear", "PREFIX"]
