"""1-D transfer functions: value → (linear RGB colour, opacity per unit length), baked to LUTs.

A :class:`TransferFunction` maps a field value ``v`` to a LUT coordinate
``x = (s(v) − s(lo)) / (s(hi) − s(lo))`` with ``s`` the identity (``scale:
linear``) or ``log10`` (``scale: log10``; values ≤ 0 — whose log10 is −∞ — map to
the bottom of the range, ``x = 0``). Values outside the range clamp to its ends,
as VTK's transfer functions do; non-finite values are empty (no opacity).

Opacity is the sum of piecewise-linear control points ``[[value, opacity], …]``
(linear in ``s``, constant beyond the first and last point) and primitives,
clipped to [0, 1]:

* ``gaussian``: ``height · exp(−½ ((s(v) − s(center)) / width)²)``
* ``tent``: ``height · max(0, 1 − |s(v) − s(center)| / width)`` (width: half base)
* ``step``: ``height`` where ``v ≥ at`` (``direction: up``) or ``v ≤ at`` (``down``)
* ``ramp``: 0 at ``start`` rising linearly (in ``s``) to ``height`` at ``end``, constant beyond

Positions (values, centres, ``at``, ``start``, ``end``) are data values; widths
are in scale units (data units for linear, decades for log10). Opacity is *per
opacity unit length* ``opacity_unit`` (world units): a segment of length Δs has
``α = 1 − (1 − a)^(Δs / unit)``. The baked LUT therefore stores, besides the
colour and ``a``, the extinction ``σ = −ln(1 − a) / unit`` (per world length;
capped at :data:`SIGMA_MAX` so ``a = 1`` stays finite for interpolation).

Colour and opacity may also be given as data (:mod:`volpipe.colormaps.sources`):
``colormap`` a mapping of control points, a ParaView preset file or a LUT file;
``opacity`` a mapping of ``[x, y, midpoint, sharpness]`` points or a preset's ``Points``.
Both are interpolated as VTK does (:mod:`volpipe.colormaps.interp`) in scale units, as
``vtkColorTransferFunction`` does with ``SetScaleToLog10``. A preset's NaN, below-range and
above-range colours are kept (:attr:`TransferFunction.nan_color` …) and used by
:meth:`TransferFunction.color_of`.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Literal, Mapping

import numpy as np

from ..errors import TransferError

__all__ = ["TransferFunction", "TransferError", "colormap_lut", "SIGMA_MAX", "LUT_SIZE"]

LUT_SIZE = 1024
#: Cap of the extinction (per world unit): opaque for any step ≥ 1e-28 world units.
SIGMA_MAX = 1e30
PRIMITIVES = ("gaussian", "tent", "step", "ramp")


def colormap_lut(name: str, n: int = LUT_SIZE) -> np.ndarray:
    """``(n, 3)`` float64 linear RGB table of a colormap (volpipe's, matplotlib's, colorcet's
    or cmocean's; see :func:`volpipe.colormaps.lut`).

    Parameters
    ----------
    name : str
        The colormap's name (``'viridis'``, ``'volpipe:water'``, ...).
    n : int
        Entries, evenly spaced over [0, 1].

    Returns
    -------
    ndarray, shape (n, 3), float64
        Linear RGB in [0, 1].

    Raises
    ------
    ValueError
        For an unknown name (the message lists close matches).

    Examples
    --------
    >>> colormap_lut("viridis", 4).shape
    (4, 3)
    """
    from volpipe.colormaps import lut  # colour-science loads only when a map is designed

    return np.asarray(lut(name, n), dtype=np.float64)


def _err(key: str, value, expected: str) -> TransferError:
    return TransferError(f"{key}: got {value!r}, expected {expected}")


@dataclass(frozen=True)
class TransferFunction:
    """A 1-D transfer function (see the module docstring for the exact rules).

    Parameters
    ----------
    range : (float, float)
        ``[lo, hi]`` data values, ``lo < hi`` (both > 0 for log10).
    scale : {"linear", "log10"}
    colormap : str or mapping, optional
        Colormap name, or a mapping of control points / preset file / LUT file (see
        :mod:`volpipe.colormaps.sources`; relative paths against the working directory);
        ignored when ``color`` is given. Default ``"viridis"``.
    color : (r, g, b), optional
        Constant linear RGB in [0, 1].
    opacity : sequence of (value, opacity), or mapping
        Control points, values strictly increasing, opacities in [0, 1]; or a mapping
        ``{points: [[x, y, midpoint, sharpness], ...], relative}`` or ``{file, name,
        rescale}`` (a ParaView preset's ``Points``), with VTK's piecewise-function rules.
    primitives : sequence of dict
        ``{"type": "gaussian"|"tent", "center", "width", "height"}``,
        ``{"type": "step", "at", "height", "direction": "up"|"down"}``,
        ``{"type": "ramp", "start", "end", "height"}``.
    opacity_unit : float
        World length per which opacities are given, > 0.
    key : str
        Key path for error messages (e.g. ``"transfer.v02"``).

    Raises
    ------
    TransferError
        For a value outside its domain; the message names ``key`` and the sub-key.

    Examples
    --------
    >>> tf = TransferFunction(range=(0.0, 1.0), colormap="viridis",
    ...                       opacity=[[0.0, 0.0], [1.0, 0.5]])
    >>> tf.bake(4).shape[0]
    4
    """

    range: tuple[float, float]
    scale: Literal["linear", "log10"] = "linear"
    colormap: str | Mapping | None = "viridis"
    color: tuple[float, float, float] | None = None
    opacity: tuple = ()
    primitives: tuple = ()
    opacity_unit: float = 1.0
    key: str = "transfer"
    _colormap_table: np.ndarray | None = field(default=None, repr=False, compare=False)
    _color_nodes: object = field(default=None, repr=False, compare=False)
    _opacity_nodes: object = field(default=None, repr=False, compare=False)

    def __post_init__(self) -> None:
        k = self.key
        try:
            lo, hi = (float(x) for x in self.range)
        except (TypeError, ValueError):
            raise _err(f"{k}.range", self.range, "[lo, hi], two numbers") from None
        if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
            raise _err(f"{k}.range", self.range, "finite [lo, hi] with lo < hi")
        if self.scale not in ("linear", "log10"):
            raise _err(f"{k}.scale", self.scale, "one of ['linear', 'log10']")
        if self.scale == "log10" and lo <= 0:
            raise _err(f"{k}.range", self.range, "lo > 0 with scale log10")
        object.__setattr__(self, "range", (lo, hi))
        if self.color is not None:
            c = np.asarray(self.color, dtype=np.float64)
            if c.shape != (3,) or not np.all((c >= 0) & (c <= 1)):
                raise _err(f"{k}.color", self.color, "[r, g, b] linear values in [0, 1]")
            object.__setattr__(self, "color", tuple(float(x) for x in c))
        elif isinstance(self.colormap, Mapping):
            object.__setattr__(self, "_colormap_table", self._node_table(k))
        elif self.colormap is not None:
            try:
                table = colormap_lut(str(self.colormap), LUT_SIZE)
            except (ValueError, KeyError) as exc:
                raise TransferError(f"{k}.colormap: {exc}") from None
            object.__setattr__(self, "_colormap_table", table)
        else:
            raise _err(f"{k}.colormap", None, "a colormap name or a constant color")
        pts = []
        if isinstance(self.opacity, Mapping):
            object.__setattr__(self, "_opacity_nodes", self._opacity_function(k))
        for i, p in enumerate(() if isinstance(self.opacity, Mapping) else self.opacity):
            try:
                v, a = (float(x) for x in p)
            except (TypeError, ValueError):
                raise _err(f"{k}.opacity[{i}]", p, "[value, opacity]") from None
            if not np.isfinite(v):
                raise _err(f"{k}.opacity[{i}]", p, "a finite value")
            if not 0 <= a <= 1:
                raise _err(f"{k}.opacity[{i}]", p, "an opacity in [0, 1]")
            if self.scale == "log10" and v <= 0:
                raise _err(f"{k}.opacity[{i}]", p, "a value > 0 with scale log10")
            if pts and v <= pts[-1][0]:
                raise _err(f"{k}.opacity[{i}]", p, f"values strictly increasing (after {pts[-1][0]})")
            pts.append((v, a))
        if not isinstance(self.opacity, Mapping):
            object.__setattr__(self, "opacity", tuple(pts))
        prims = []
        for i, p in enumerate(self.primitives):
            prims.append(self._check_primitive(dict(p), f"{k}.primitives[{i}]"))
        object.__setattr__(self, "primitives", tuple(prims))
        u = self.opacity_unit
        if not (isinstance(u, (int, float)) and np.isfinite(u) and u > 0):
            raise _err(f"{k}.opacity_unit", u, "a finite length > 0 (world units)")
        object.__setattr__(self, "opacity_unit", float(u))

    def _node_positions(self, nodes, key: str) -> np.ndarray:
        """Node positions in scale units (see :func:`volpipe.colormaps.sources.place`)."""
        from volpipe.colormaps.sources import place
        x = nodes.x
        if nodes.placement == "data" and self.scale == "log10" and np.any(x <= 0):
            raise _err(key, float(x[x <= 0][0]), "node x values > 0 with scale log10 "
                       "(or relative: true / rescale: true)")
        lo, hi = float(self.s(self.range[0])), float(self.s(self.range[1]))
        return place(x, nodes.placement, lo, hi, self.s)

    @staticmethod
    def _resolved(resolve, spec, key: str):
        """``resolve(spec, key=key)`` with its errors as TransferErrors naming ``key``."""
        try:
            return resolve(spec, key=key)
        except FileNotFoundError as exc:
            raise TransferError(f"{key}.file: {exc}") from None
        except ValueError as exc:
            raise TransferError(str(exc)) from None

    def _node_table(self, k: str) -> np.ndarray:
        """The LUT_SIZE linear-RGB table of a colormap mapping over the range."""
        from volpipe.colormaps import srgb_to_linear
        from volpipe.colormaps.sources import resolve_colormap
        nodes = self._resolved(resolve_colormap, self.colormap, f"{k}.colormap")
        object.__setattr__(self, "_color_nodes", nodes)
        xs = self._node_positions(nodes, f"{k}.colormap")
        lo, hi = float(self.s(self.range[0])), float(self.s(self.range[1]))
        q = lo + np.linspace(0.0, 1.0, LUT_SIZE) * (hi - lo)
        srgb = np.clip(replace(nodes, x=xs, placement="data").srgb(q), 0, 1)
        return srgb_to_linear(srgb)

    def _opacity_function(self, k: str):
        """Opacity mapping → OpacityNodes with x in scale units."""
        from volpipe.colormaps.sources import resolve_opacity
        nodes = self._resolved(resolve_opacity, self.opacity, f"{k}.opacity")
        xs = self._node_positions(nodes, f"{k}.opacity")
        return replace(nodes, x=xs, placement="data")

    def _special(self, name: str):
        nodes = self._color_nodes
        c = None if nodes is None else getattr(nodes, name)
        if c is None:
            return None
        from volpipe.colormaps import srgb_to_linear
        return srgb_to_linear(np.asarray(c, dtype=np.float64))

    @property
    def nan_color(self) -> np.ndarray | None:
        """Linear RGB (3,) for NaN values where the colormap defines one (a preset's NanColor)."""
        return self._special("nan_color")

    @property
    def below_color(self) -> np.ndarray | None:
        """Linear RGB (3,) for values below the range where the colormap defines one."""
        return self._special("below_color")

    @property
    def above_color(self) -> np.ndarray | None:
        """Linear RGB (3,) for values above the range where the colormap defines one."""
        return self._special("above_color")

    def color_of(self, v) -> np.ndarray:
        """Linear RGB of data values, honouring the colormap's special colours.

        Values below / above the range take ``below_color`` / ``above_color`` where defined
        (else the end colours, clamped); NaN takes ``nan_color`` where defined, else the
        colour at the bottom of the range.

        Parameters
        ----------
        v : array_like
            Data values; NaN allowed.

        Returns
        -------
        float64 array v.shape + (3,)
            Linear RGB.
        """
        v = np.asarray(v, dtype=np.float64)
        nan = np.isnan(v)
        rgb = self.color_at(self.coordinate(np.where(nan, self.range[0], v)))
        lo, hi = self.s(self.range[0]), self.s(self.range[1])
        with np.errstate(invalid="ignore"):
            sv = self.s(np.where(nan, self.range[0], v))
            for mask, c in ((sv < lo, self.below_color), (sv > hi, self.above_color),
                            (nan, self.nan_color)):
                if c is not None:
                    rgb = np.where(mask[..., None], c, rgb)
        return rgb

    def _check_primitive(self, p: dict, key: str) -> dict:
        t = p.get("type")
        if t not in PRIMITIVES:
            raise _err(f"{key}.type", t, f"one of {list(PRIMITIVES)}")
        need = {"gaussian": ("center", "width"), "tent": ("center", "width"),
                "step": ("at",), "ramp": ("start", "end")}[t]
        allowed = set(need) | {"type", "height"} | ({"direction"} if t == "step" else set())
        extra = set(p) - allowed
        if extra:
            raise _err(f"{key}", sorted(extra), f"only the keys {sorted(allowed)} for a {t}")
        out = {"type": t, "height": p.get("height", 1.0)}
        h = out["height"]
        if not (isinstance(h, (int, float)) and 0 <= h <= 1):
            raise _err(f"{key}.height", h, "a number in [0, 1]")
        for n in need:
            if n not in p:
                raise _err(f"{key}.{n}", None, f"a number (required for {t})")
            v = p[n]
            if not (isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v)):
                raise _err(f"{key}.{n}", v, "a finite number")
            if n == "width" and not v > 0:
                raise _err(f"{key}.width", v, "a width > 0 (scale units)")
            if n != "width" and self.scale == "log10" and v <= 0:
                raise _err(f"{key}.{n}", v, "a value > 0 with scale log10")
            out[n] = float(v)
        if t == "step":
            d = p.get("direction", "up")
            if d not in ("up", "down"):
                raise _err(f"{key}.direction", d, "one of ['up', 'down']")
            out["direction"] = d
        if t == "ramp" and out["start"] == out["end"]:
            raise _err(f"{key}.end", out["end"], "a value different from start")
        return out

    # -- evaluation -------------------------------------------------------------------------
    def s(self, v) -> np.ndarray:
        """The scale function ``s`` of data values.

        Parameters
        ----------
        v : array_like
            Data values.

        Returns
        -------
        ndarray
            ``v`` itself (linear) or ``log10(v)`` (log10; −inf for values ≤ 0), float64, in
            scale units.
        """
        v = np.asarray(v, dtype=np.float64)
        if self.scale == "log10":
            with np.errstate(divide="ignore", invalid="ignore"):
                return np.where(v > 0, np.log10(np.where(v > 0, v, 1.0)), -np.inf)
        return v

    def coordinate(self, v) -> np.ndarray:
        """LUT coordinate of data values.

        Parameters
        ----------
        v : array_like
            Data values, any shape (NaN stays NaN).

        Returns
        -------
        float64 ndarray of the shape of ``v``
            ``x = (s(v) − s(lo)) / (s(hi) − s(lo))`` clamped to [0, 1].
        """
        lo, hi = self.s(self.range[0]), self.s(self.range[1])
        x = (self.s(v) - lo) / (hi - lo)
        return np.clip(x, 0.0, 1.0)

    def value_at(self, x) -> np.ndarray:
        """Data value at LUT coordinates: the inverse of :meth:`coordinate` on the range.

        Parameters
        ----------
        x : array_like
            LUT coordinates in [0, 1].

        Returns
        -------
        ndarray
            Data values, float64 (``10 ** s`` for log10).
        """
        lo, hi = self.s(self.range[0]), self.s(self.range[1])
        sv = lo + np.asarray(x, dtype=np.float64) * (hi - lo)
        return 10.0 ** sv if self.scale == "log10" else sv

    def opacity_of(self, v) -> np.ndarray:
        """Opacity per opacity unit of data values, exact (not tabulated).

        Parameters
        ----------
        v : array_like
            Data values, clamped to the range first.

        Returns
        -------
        float64 ndarray like ``v``
            ``a`` in [0, 1]: control points plus primitives, clipped.
        """
        x = self.coordinate(v)
        sv = self.s(self.value_at(x))  # clamped to the range, in scale units
        a = np.zeros_like(sv)
        if self._opacity_nodes is not None:
            a = a + self._opacity_nodes(sv)
        elif self.opacity:
            pv = self.s([p[0] for p in self.opacity])
            pa = np.array([p[1] for p in self.opacity])
            a = a + np.interp(sv, pv, pa)
        for p in self.primitives:
            t, h = p["type"], p["height"]
            if t == "gaussian":
                a = a + h * np.exp(-0.5 * ((sv - self.s(p["center"])) / p["width"]) ** 2)
            elif t == "tent":
                a = a + h * np.maximum(0.0, 1.0 - np.abs(sv - self.s(p["center"])) / p["width"])
            elif t == "step":
                at = self.s(p["at"])
                a = a + h * ((sv >= at) if p["direction"] == "up" else (sv <= at))
            else:
                s0, s1 = self.s(p["start"]), self.s(p["end"])
                a = a + h * np.clip((sv - s0) / (s1 - s0), 0.0, 1.0)
        return np.clip(a, 0.0, 1.0)

    def color_at(self, x) -> np.ndarray:
        """Linear RGB at LUT coordinates (the colormap interpolated linearly, or the constant).

        Parameters
        ----------
        x : array_like
            Coordinates, 0 at ``lo`` and 1 at ``hi``.

        Returns
        -------
        float64 array x.shape + (3,)
            Linear RGB, no special colours (see :meth:`color_of`).
        """
        x = np.asarray(x, dtype=np.float64)
        if self.color is not None:
            return np.broadcast_to(np.asarray(self.color), x.shape + (3,)).copy()
        tab = self._colormap_table
        pos = np.linspace(0.0, 1.0, tab.shape[0])
        return np.stack([np.interp(x, pos, tab[:, c]) for c in range(3)], axis=-1)

    def bake(self, n: int = LUT_SIZE) -> np.ndarray:
        """The LUT at ``n`` evenly spaced coordinates ``x = k / (n − 1)``.

        Parameters
        ----------
        n : int
            Entries, >= 2.

        Returns
        -------
        float64 array (n, 5)
            Columns ``r, g, b`` (linear), ``a`` (opacity per opacity unit) and
            ``sigma = −ln(1 − a) / opacity_unit`` (extinction per world unit, capped at
            SIGMA_MAX; no channel weight).

        Raises
        ------
        TransferError
            For ``n < 2``.
        """
        if n < 2:
            raise _err(f"{self.key}: LUT size", n, "at least 2 entries")
        x = np.linspace(0.0, 1.0, n)
        a = self.opacity_of(self.value_at(x))
        with np.errstate(divide="ignore"):
            sigma = np.minimum(-np.log1p(-a) / self.opacity_unit, SIGMA_MAX)
        return np.column_stack([self.color_at(x), a, sigma])

    def normalisation(self, n: int = LUT_SIZE) -> tuple[float, float, bool]:
        """The map from data values to positions in an ``n``-entry LUT.

        Parameters
        ----------
        n : int
            LUT entries.

        Returns
        -------
        lo_s : float
            ``s(lo)`` (scale units).
        inv : float
            ``(n − 1) / (s(hi) − s(lo))``: LUT position = ``(s(v) − lo_s) · inv`` (entries).
        is_log : bool
            Whether ``s`` is log10.
        """
        lo, hi = float(self.s(self.range[0])), float(self.s(self.range[1]))
        return lo, (n - 1) / (hi - lo), self.scale == "log10"

    @classmethod
    def from_dict(cls, d: dict, *, key: str, default_unit: float) -> "TransferFunction":
        """From a scene's ``transfer.<field>`` mapping (already schema-checked).

        Parameters
        ----------
        d : dict
            The mapping: ``range``, ``scale``, ``colormap``, ``color``, ``opacity``,
            ``primitives``, ``opacity_unit`` (other keys are ignored here).
        key : str
            Key path for error messages (``"transfer.v02"``).
        default_unit : float
            Opacity unit (world units) where ``d`` has none: the scene uses the smallest
            grid spacing.

        Returns
        -------
        TransferFunction

        Raises
        ------
        TransferError
            For a value outside its domain, naming ``key`` and the sub-key.
        """
        unit = d.get("opacity_unit")
        return cls(range=tuple(d["range"]), scale=d.get("scale", "linear"),
                   colormap=d.get("colormap", "viridis"), color=d.get("color"),
                   opacity=(d["opacity"] if isinstance(d.get("opacity"), Mapping)
                            else tuple(tuple(p) for p in d.get("opacity", []))),
                   primitives=tuple(d.get("primitives", [])),
                   opacity_unit=default_unit if unit is None else unit, key=key)
