"""Colormaps and opacity functions given as data, not names: control points, ParaView
preset files and LUT files (the mapping forms of a scene's ``colormap`` and ``opacity``).

``colormap`` mappings
---------------------
* ``{points: [[x, r, g, b], ...], space: rgb|hsv|lab|diverging|step, relative: false}`` —
  colours are display (sRGB-encoded) values in [0, 1], as in ParaView; a point may carry a
  fifth and sixth number, its segment's midpoint and sharpness. ``x`` is a data value, or a
  fraction of the transfer function's range with ``relative: true``. Optional
  ``nan_color``, ``below_color``, ``above_color`` (sRGB).
* ``{file: presets.json, name: N, rescale: true}`` — a ParaView preset (see
  :mod:`volpipe.colormaps.presets`); ``rescale`` maps the preset's first and last x onto the
  range (what ParaView does when it applies a preset), false keeps its x as data values.
* ``{file: lut.csv, values: auto|0-1|0-255}`` — rows of r, g, b spaced evenly over the
  range (see :mod:`volpipe.colormaps.lutfile`).

``opacity`` mappings
--------------------
* ``{file: presets.json, name: N, rescale: true}`` — the preset's ``Points``;
* ``{points: [[x, y], [x, y, midpoint, sharpness], ...], relative: false}``.

Interpolation is VTK's (:mod:`volpipe.colormaps.interp`), in whatever position units the
caller passes (volpipe's transfer functions pass their scale's units: data values, or
decades for ``scale: log10``). A relative file path resolves against ``base_dir`` (the
scene file's directory), else the working directory.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

import numpy as np

from .interp import SPACES, color_function, piecewise_function
from .lutfile import LUT_SUFFIXES, VALUE_RANGES, read_lut_file
from .presets import find_preset

__all__ = ["ColorNodes", "OpacityNodes", "SpecError", "resolve_colormap", "resolve_opacity",
           "resolve_path", "place", "PLACEMENTS", "preset_colors", "preset_opacity", "spec_files", "lut", "lut_srgb", "COLORMAP_KEYS", "OPACITY_KEYS"]

COLORMAP_KEYS = {"points": ("points", "space", "relative", "nan_color", "below_color", "above_color"),
                 "preset": ("file", "name", "rescale"),
                 "lut": ("file", "values")}
OPACITY_KEYS = {"points": ("points", "relative"), "preset": ("file", "name", "rescale")}
PRESET_SUFFIXES = (".json",)
#: How node x values sit on a range: ``data`` values, ``relative`` fractions of the range,
#: or ``rescale`` (the first node at the bottom, the last at the top, as ParaView applies a
#: preset; see :func:`place`).
PLACEMENTS = ("data", "relative", "rescale")


class SpecError(ValueError):
    """A colormap or opacity mapping that cannot be used; the message names the key path."""


@dataclass(frozen=True)
class ColorNodes:
    """A colour transfer function: nodes, interpolation space and special colours.

    Attributes
    ----------
    x : numpy.ndarray, shape (n,), float64
        Node positions, non-decreasing, placed on a transfer function's range as
        ``placement`` says.
    rgb : numpy.ndarray, shape (n, 3), float64
        Node colours, sRGB-encoded in [0, 1].
    space : {"rgb", "hsv", "lab", "diverging", "step"}, default "rgb"
        Interpolation space (:data:`volpipe.colormaps.interp.SPACES`).
    midpoint, sharpness : numpy.ndarray, shape (n,), optional
        VTK's per-segment midpoint and sharpness (None: 0.5 and 0).
    placement : {"data", "relative", "rescale"}, default "relative"
        How ``x`` sits on a range (:data:`PLACEMENTS`, :func:`place`).
    nan_color, below_color, above_color : tuple of 3 floats, optional
        sRGB-encoded colours for NaN and for values below / above the range.
    description : str
        One line saying where it came from.
    """

    x: np.ndarray
    rgb: np.ndarray
    space: str = "rgb"
    midpoint: np.ndarray | None = None
    sharpness: np.ndarray | None = None
    placement: str = "relative"
    nan_color: tuple | None = None
    below_color: tuple | None = None
    above_color: tuple | None = None
    description: str = ""

    def srgb(self, q) -> np.ndarray:
        """sRGB-encoded colours at positions ``q``, interpolated as VTK does.

        Parameters
        ----------
        q : array_like
            Positions in the units of ``x`` (clamped to the end nodes).

        Returns
        -------
        numpy.ndarray, shape q.shape + (3,), float64
            sRGB-encoded colours in [0, 1].
        """
        return color_function(self.x, self.rgb, q, space=self.space, midpoint=self.midpoint,
                              sharpness=self.sharpness)

    def table(self, n: int) -> np.ndarray:
        """The colours at ``n`` evenly spaced positions from the first node to the last.

        Parameters
        ----------
        n : int
            Entries (>= 2).

        Returns
        -------
        numpy.ndarray, shape (n, 3), float64
            sRGB-encoded colours in [0, 1].
        """
        return self.srgb(np.linspace(self.x[0], self.x[-1], n))


@dataclass(frozen=True)
class OpacityNodes:
    """A piecewise opacity function (VTK's ``vtkPiecewiseFunction``); call it with positions.

    Attributes
    ----------
    x : numpy.ndarray, shape (n,), float64
        Node positions, non-decreasing.
    y : numpy.ndarray, shape (n,), float64
        Opacity at the nodes, in [0, 1].
    midpoint, sharpness : numpy.ndarray, shape (n,), float64
        VTK's per-segment midpoint and sharpness.
    placement : {"data", "relative", "rescale"}, default "data"
        As for :class:`ColorNodes`.
    description : str
        One line saying where it came from.
    """

    x: np.ndarray
    y: np.ndarray
    midpoint: np.ndarray
    sharpness: np.ndarray
    placement: str = "data"
    description: str = ""

    def __call__(self, q) -> np.ndarray:
        return piecewise_function(self.x, self.y, q, midpoint=self.midpoint, sharpness=self.sharpness)


def resolve_path(file, base_dir=None) -> str:
    """An absolute, normalised path for a colormap / opacity file.

    Parameters
    ----------
    file : str or os.PathLike
        The file as written (``~`` expanded).
    base_dir : str or os.PathLike, optional
        What a relative ``file`` is under (default: the working directory).

    Returns
    -------
    str
    """
    p = Path(os.path.expanduser(os.fspath(file)))
    if not p.is_absolute():
        p = Path(base_dir if base_dir is not None else os.getcwd()) / p
    return os.path.normpath(str(p))


def spec_files(spec) -> list[str]:
    """The file a colormap / opacity mapping refers to.

    Parameters
    ----------
    spec : str or Mapping
        A scene's ``colormap`` or ``opacity`` value.

    Returns
    -------
    list of str
        ``[spec["file"]]`` as written, or ``[]`` for names and points.
    """
    if isinstance(spec, Mapping) and isinstance(spec.get("file"), str):
        return [spec["file"]]
    return []


def _keys(spec, key: str, forms: dict, what: str, *, bare: str) -> str:
    """The form (``'points'``, ``'preset'`` or ``'lut'``) of a colormap / opacity mapping;
    ``bare`` names the other thing ``spec`` may be (the error for a non-mapping)."""
    if not isinstance(spec, Mapping):
        raise SpecError(f"{key}: got {spec!r}, expected {bare} or a mapping")
    if "points" in spec and "file" in spec:
        raise SpecError(f"{key}: got both points and file; expected one of them")
    if "points" in spec:
        form = "points"
    elif "file" in spec:
        f = spec["file"]
        if not isinstance(f, str) or not f:
            raise SpecError(f"{key}.file: got {f!r}, expected a file name (string)")
        suffix = Path(f).suffix.lower()
        if suffix in PRESET_SUFFIXES:
            form = "preset"
        elif suffix in LUT_SUFFIXES and "lut" in forms:
            form = "lut"
        else:
            allowed = list(PRESET_SUFFIXES) + (list(LUT_SUFFIXES) if "lut" in forms else [])
            raise SpecError(f"{key}.file: {f!r} has suffix {suffix or '(none)'!r}; expected one of "
                            f"{allowed} ({what})")
    else:
        raise SpecError(f"{key}: got {dict(spec)!r}, expected a mapping with points or file")
    extra = sorted(set(spec) - set(forms[form]))
    if extra:
        raise SpecError(f"{key}: unknown key(s) {extra} for the {form} form; allowed keys are "
                        f"{sorted(forms[form])}")
    return form


def _bool(spec, name, key, default):
    v = spec.get(name, default)
    if not isinstance(v, bool):
        raise SpecError(f"{key}.{name}: got {v!r}, expected true or false")
    return v


def _rgb(value, key):
    if value is None:
        return None
    ok = isinstance(value, (list, tuple)) and len(value) == 3 and all(
        isinstance(v, (int, float)) and not isinstance(v, bool) and 0 <= v <= 1 for v in value)
    if not ok:
        raise SpecError(f"{key}: got {value!r}, expected [r, g, b] display (sRGB) values in [0, 1]")
    return tuple(float(v) for v in value)


def _point_rows(points, key, *, width: int, names: str, value_range) -> np.ndarray:
    if not isinstance(points, (list, tuple)) or len(points) == 0:
        raise SpecError(f"{key}: got {points!r}, expected a non-empty list of {names}")
    rows = []
    for i, p in enumerate(points):
        ok = isinstance(p, (list, tuple)) and len(p) in (width, width + 2) and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v) for v in p)
        if not ok:
            raise SpecError(f"{key}[{i}]: got {p!r}, expected {names} (optionally followed by "
                            "midpoint, sharpness), finite numbers")
        vals = list(p)
        if not all(value_range[0] <= v <= value_range[1] for v in vals[1:]):
            raise SpecError(f"{key}[{i}]: got {p!r}, expected {names} with every value after x in [0, 1]")
        if rows and vals[0] < rows[-1][0]:
            raise SpecError(f"{key}[{i}]: x = {vals[0]:g} after x = {rows[-1][0]:g}; expected "
                            "x values increasing (a repeat is a jump)")
        rows.append(vals + ([0.5, 0.0] if len(p) == width else []))
    return np.asarray(rows, dtype=np.float64)


def place(x, placement: str, lo: float, hi: float, s=None) -> np.ndarray:
    """Node positions in a range's scale units ``[lo, hi]`` (``s``: the scale function).

    ``data``: ``s(x)``; ``relative``: ``lo + x (hi − lo)``; ``rescale``: the nodes' own span
    mapped onto [lo, hi], measured in the scale's units where ``s(x)`` is finite for every
    node (else linearly in x, e.g. a preset spanning zero put on a log10 range).

    Parameters
    ----------
    x : array_like, shape (n,)
        Node positions (data values, or fractions for ``relative``).
    placement : {"data", "relative", "rescale"}
        See :data:`PLACEMENTS`.
    lo, hi : float
        The range in scale units (data values, or decades for ``scale: log10``).
    s : callable, optional
        Data value → scale units (default: identity).

    Returns
    -------
    numpy.ndarray, shape (n,), float64
        Positions in scale units.

    Raises
    ------
    ValueError
        An unknown ``placement``.
    """
    x = np.asarray(x, dtype=np.float64)
    s = (lambda v: v) if s is None else s
    if placement == "data":
        return np.asarray(s(x), dtype=np.float64)
    if placement == "relative":  # lo (1 − x) + hi x: the ends land exactly on lo and hi
        return lo * (1.0 - x) + hi * x
    if placement != "rescale":
        raise ValueError(f"placement {placement!r}: expected one of {list(PLACEMENTS)}")
    with np.errstate(divide="ignore", invalid="ignore"):
        sx = np.asarray(s(x), dtype=np.float64)
    u = sx if np.all(np.isfinite(sx)) else x
    span = u[-1] - u[0]
    f = np.zeros_like(u) if span == 0 else (u - u[0]) / span
    return lo * (1.0 - f) + hi * f


def _preset(spec: Mapping, path: str, key: str):
    """The preset a ``{file, name, rescale}`` mapping picks, and its ``rescale``."""
    name = spec.get("name")
    if name is not None and not isinstance(name, str):
        raise SpecError(f"{key}.name: got {name!r}, expected a preset name (string)")
    rescale = _bool(spec, "rescale", key, True)
    try:
        return find_preset(path, name), rescale
    except ValueError as exc:
        raise SpecError(f"{key}: {exc}") from None


def resolve_colormap(spec: Mapping, *, base_dir=None, key: str = "colormap") -> ColorNodes:
    """The :class:`ColorNodes` of a colormap mapping (see the module docstring).

    Parameters
    ----------
    spec : Mapping
        ``{points, ...}``, ``{file: preset.json, ...}`` or ``{file: lut.csv, ...}``.
    base_dir : str or os.PathLike, optional
        What a relative file is under (the scene file's directory; default cwd).
    key : str, default "colormap"
        The key path errors name.

    Returns
    -------
    ColorNodes

    Raises
    ------
    SpecError
        Naming ``key`` (and the file, preset and preset key for preset errors).
    FileNotFoundError
        For a missing file.
    """
    form = _keys(spec, key, COLORMAP_KEYS, "a ParaView preset .json or a LUT .csv/.txt",
                 bare="a colormap name")
    if form == "points":
        space = spec.get("space", "rgb")
        if space not in SPACES:
            raise SpecError(f"{key}.space: got {space!r}, expected one of {list(SPACES)}")
        a = _point_rows(spec["points"], f"{key}.points", width=4, names="[x, r, g, b]",
                        value_range=(0.0, 1.0))
        rel = _bool(spec, "relative", key, False)
        return ColorNodes(x=a[:, 0], rgb=a[:, 1:4], space=space, midpoint=a[:, 4], sharpness=a[:, 5],
                          placement="relative" if rel else "data", nan_color=_rgb(spec.get("nan_color"), f"{key}.nan_color"),
                          below_color=_rgb(spec.get("below_color"), f"{key}.below_color"),
                          above_color=_rgb(spec.get("above_color"), f"{key}.above_color"),
                          description=f"{len(a)} control points, {space}, "
                                      f"{'relative' if rel else 'data values'}")
    path = resolve_path(spec["file"], base_dir)
    if form == "lut":
        values = spec.get("values", "auto")
        if values not in VALUE_RANGES:
            raise SpecError(f"{key}.values: got {values!r}, expected one of {list(VALUE_RANGES)}")
        try:
            lf = read_lut_file(path, values=values)
        except ValueError as exc:
            raise SpecError(f"{key}: {exc}") from None
        n = len(lf.srgb)
        return ColorNodes(x=np.linspace(0.0, 1.0, n), rgb=lf.srgb, placement="relative",
                          description=lf.note)
    pr, rescale = _preset(spec, path, key)
    if pr.rgb_points is None:
        raise SpecError(f"{key}: {path}: preset {pr.name!r}: RGBPoints: missing (it holds only "
                        "opacity Points); expected x, r, g, b quadruples for a colormap")
    return preset_colors(pr, rescale=rescale)


def preset_colors(pr, *, rescale: bool = True) -> ColorNodes:
    """The :class:`ColorNodes` of a preset's ``RGBPoints``.

    Parameters
    ----------
    pr : volpipe.colormaps.presets.Preset
        A preset with ``rgb_points``.
    rescale : bool, default True
        Place the nodes' span onto the range (ParaView applying a preset), else take x as
        data values.

    Returns
    -------
    ColorNodes
    """
    a = pr.rgb_points
    return ColorNodes(x=a[:, 0], rgb=a[:, 1:4], space=pr.space,
                      placement="rescale" if rescale else "data", nan_color=pr.nan_color,
                      below_color=pr.below_color, above_color=pr.above_color,
                      description=f"{pr.file or 'preset'}: {pr.name!r}, {len(a)} points, {pr.space}, "
                                  f"{'rescaled to the range' if rescale else 'x as data values'}")


def preset_opacity(pr, *, rescale: bool = True) -> OpacityNodes:
    """The :class:`OpacityNodes` of a preset's ``Points``.

    Parameters
    ----------
    pr, rescale : volpipe.colormaps.presets.Preset, bool
        As for :func:`preset_colors`; ``pr`` has ``opacity_points``.

    Returns
    -------
    OpacityNodes
    """
    a = pr.opacity_points
    return OpacityNodes(x=a[:, 0], y=a[:, 1], midpoint=a[:, 2], sharpness=a[:, 3],
                        placement="rescale" if rescale else "data",
                        description=f"{pr.file or 'preset'}: {pr.name!r} opacity, {len(a)} points")


def resolve_opacity(spec: Mapping, *, base_dir=None, key: str = "opacity") -> OpacityNodes:
    """The :class:`OpacityNodes` of an opacity mapping (see the module docstring).

    Parameters
    ----------
    spec : Mapping
        ``{points: [[x, y], ...], relative}`` or ``{file: preset.json, name, rescale}``.
    base_dir : str or os.PathLike, optional
        What a relative file is under (default cwd).
    key : str, default "opacity"
        The key path errors name.

    Returns
    -------
    OpacityNodes

    Raises
    ------
    SpecError
        Naming ``key`` (and the file and preset for preset errors).
    FileNotFoundError
        For a missing file.
    """
    form = _keys(spec, key, OPACITY_KEYS, "a ParaView preset .json", bare="control points")
    if form == "points":
        a = _point_rows(spec["points"], f"{key}.points", width=2, names="[x, opacity]",
                        value_range=(0.0, 1.0))
        rel = _bool(spec, "relative", key, False)
        return OpacityNodes(x=a[:, 0], y=a[:, 1], midpoint=a[:, 2], sharpness=a[:, 3],
                            placement="relative" if rel else "data",
                            description=f"{len(a)} opacity points")
    path = resolve_path(spec["file"], base_dir)
    pr, rescale = _preset(spec, path, key)
    if pr.opacity_points is None:
        raise SpecError(f"{key}: {path}: preset {pr.name!r}: Points: missing; expected the scalar "
                        "opacity function as x, y, midpoint, sharpness quadruples")
    return preset_opacity(pr, rescale=rescale)


def lut_srgb(spec, n: int = 1024, *, base_dir=None) -> np.ndarray:
    """sRGB-encoded (n, 3) table of any colormap form a scene accepts.

    A name goes to :func:`volpipe.colormaps.registry.lut_srgb`; a mapping is sampled at n
    positions from its first node to its last (its own x span, data values or relative).

    Parameters
    ----------
    spec : str or Mapping
        A colormap name or mapping.
    n : int, default 1024
        Entries (>= 2).
    base_dir : str or os.PathLike, optional
        What a relative file is under.

    Returns
    -------
    numpy.ndarray, shape (n, 3), float64
        sRGB-encoded colours, a mapping's clipped to [0, 1].

    Raises
    ------
    ValueError
        An unknown name, a bad ``n`` or a bad mapping (:class:`SpecError`).
    """
    if isinstance(spec, str):
        from .registry import lut_srgb as by_name
        return by_name(spec, n)
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 2:
        raise ValueError(f"colormap: n must be an integer >= 2, got {n!r}")
    return np.clip(resolve_colormap(spec, base_dir=base_dir).table(int(n)), 0.0, 1.0)


def lut(spec, n: int = 1024, *, base_dir=None) -> np.ndarray:
    """Linear-RGB table of any colormap form a scene accepts (see :func:`lut_srgb`).

    Parameters
    ----------
    spec, n, base_dir
        As :func:`lut_srgb`.

    Returns
    -------
    numpy.ndarray, shape (n, 3), float64
        Linear sRGB in [0, 1].
    """
    from ._srgb import srgb_to_linear
    return srgb_to_linear(lut_srgb(spec, n, base_dir=base_dir))
