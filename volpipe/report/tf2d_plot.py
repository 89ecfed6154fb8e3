"""The value × |∇f| plot of a 2-D transfer function: log10 counts of the field's
(value, gradient magnitude) histogram with the Levoy isovalue surfaces (wedges) and
triangle widgets drawn over it in their colours. :func:`draw_value_gradient` draws into
an axes (a figure's legend panel); :func:`plot_value_gradient` writes a figure file."""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .labels import LENGTH_UNITS, FieldLabel

__all__ = ["value_gradient_histogram", "ValueGradient", "value_gradient", "draw_value_gradient",
           "plot_value_gradient"]


def value_gradient_histogram(volume, *, bins=(256, 256), value_range=None, gradient_max=None):
    """Counts of (value, |∇f|) over the finite grid points of a field.

    Parameters
    ----------
    volume : Volume
    bins : (nv, ng)
    value_range : (lo, hi), optional — default the finite min and max
    gradient_max : float, optional — default the 99.9th percentile of |∇f|

    Returns
    -------
    counts : int64 (nv, ng); value_edges (nv + 1,); gradient_edges (ng + 1,)
    """
    from ..render.gradient import gradient_magnitude
    nv, ng = (int(b) for b in bins)
    if nv < 2 or ng < 2:
        raise ValueError(f"--bins {list(bins)}: expected two integers >= 2")
    gm = gradient_magnitude(volume)
    f = volume.data
    ok = np.isfinite(f) & np.isfinite(gm)
    if not ok.any():
        raise ValueError(f"field {volume.name!r}: no finite values to histogram")
    fv, gv = f[ok], gm[ok]
    if value_range is None:
        lo, hi = float(fv.min()), float(fv.max())
        if hi == lo:
            lo, hi = lo - 0.5, hi + 0.5
    else:
        lo, hi = (float(x) for x in value_range)
        if not (np.isfinite(lo) and np.isfinite(hi) and hi > lo):
            raise ValueError(f"--value-range {list(value_range)}: expected finite LO < HI")
    if gradient_max is None:
        gtop = float(np.quantile(gv, 0.999))
        if not gtop > 0:
            gtop = float(gv.max()) or 1.0
    else:
        gtop = float(gradient_max)
        if not (np.isfinite(gtop) and gtop > 0):
            raise ValueError(f"--gradient-max {gradient_max!r}: expected a finite number > 0")
    counts, ve, ge = np.histogram2d(fv, gv, bins=(nv, ng), range=((lo, hi), (0.0, gtop)))
    return counts.astype(np.int64), ve, ge



@dataclass(frozen=True)
class ValueGradient:
    """A 2-D transfer function's legend: the (value, |∇f|) histogram and the widgets.

    Attributes
    ----------
    counts : numpy.ndarray, shape (nv, ng), int64
        Grid points per (value, |∇f|) bin.
    value_edges : numpy.ndarray, shape (nv + 1,)
        Data units.
    gradient_edges : numpy.ndarray, shape (ng + 1,)
        Data units per world unit.
    tf2d : TransferFunction2D
        Its ``levoy`` and ``triangles`` widgets are drawn.
    label : FieldLabel
        Axis names and units.
    unit_length : str, default "world unit"
        The length |∇f| is per (``"cm"``).
    """

    counts: np.ndarray
    value_edges: np.ndarray
    gradient_edges: np.ndarray
    tf2d: object
    label: FieldLabel
    unit_length: str = "world unit"

    def same_as(self, other) -> bool:
        """Whether two legends show the same thing (so a figure can share one).

        Parameters
        ----------
        other : object

        Returns
        -------
        bool
            Same label, 2-D transfer function, counts and edges.
        """
        return (isinstance(other, ValueGradient) and self.label == other.label
                and self.tf2d == other.tf2d and np.array_equal(self.counts, other.counts)
                and np.array_equal(self.value_edges, other.value_edges)
                and np.array_equal(self.gradient_edges, other.gradient_edges))

    def draw(self, ax, *, fontsize: float = 7.0) -> None:
        """Draw into ``ax`` (:func:`draw_value_gradient`, with a colour bar).

        Parameters
        ----------
        ax : matplotlib.axes.Axes
        fontsize : float, default 7
            Points.
        """
        draw_value_gradient(ax, self.counts, self.value_edges, self.gradient_edges,
                            tf2d=self.tf2d, label=self.label, unit_length=self.unit_length,
                            fontsize=fontsize)


def value_gradient(volume, tf2d, label: FieldLabel, *, value_range=None, bins=(128, 96),
                   unit_length: str = "world unit") -> ValueGradient:
    """The :class:`ValueGradient` legend of one field's 2-D transfer function.

    Parameters
    ----------
    volume : Volume
        The field (its (value, |∇f|) histogram, :func:`value_gradient_histogram`).
    tf2d : TransferFunction2D
        The field's 2-D transfer function.
    label : FieldLabel
        Axis names and units.
    value_range : (float, float), optional
        The value axis, data units (default the finite min and max).
    bins : (int, int), default (128, 96)
        Bins along value and |∇f|.
    unit_length : str, default "world unit"
        The length |∇f| is per.

    Returns
    -------
    ValueGradient

    Raises
    ------
    ValueError
        Fewer than 2 bins, or a field without finite values.
    """
    counts, ve, ge = value_gradient_histogram(volume, bins=bins, value_range=value_range)
    return ValueGradient(counts, ve, ge, tf2d, label, unit_length)


def _srgb(c):
    from ..colormaps import linear_to_srgb
    return tuple(linear_to_srgb(np.clip(np.asarray(c, dtype=float), 0, 1)))


def draw_value_gradient(ax, counts, value_edges, gradient_edges, *, tf2d=None,
                        label: FieldLabel | None = None, unit_length: str = "world unit",
                        fontsize: float = 8.0, colorbar: bool = True):
    """Draw the histogram (value on x, |∇f| on y, log10 counts) and the 2-D TF widgets.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    counts : array (nv, ng)
    value_edges : array (nv + 1,), data units
    gradient_edges : array (ng + 1,), data units per ``unit_length``
    tf2d : TransferFunction2D, optional
        Its ``levoy`` and ``triangles`` are drawn.
    label : FieldLabel, optional
        Axis names and units.
    unit_length : str
        The length |∇f| is per (``"cm"``).
    fontsize : float, default 8
        Points.
    colorbar : bool
        Add a log10(count) colour bar beside ``ax``.

    Returns
    -------
    matplotlib.image.AxesImage
        The histogram's image.
    """
    from matplotlib.patches import Polygon

    counts = np.asarray(counts, dtype=np.float64)
    with np.errstate(divide="ignore"):
        logc = np.where(counts > 0, np.log10(np.maximum(counts, 1)), np.nan)
    extent = (value_edges[0], value_edges[-1], gradient_edges[0], gradient_edges[-1])
    im = ax.imshow(logc.T, origin="lower", extent=extent, aspect="auto", cmap="viridis",
                   interpolation="nearest")
    if colorbar:
        cb = ax.figure.colorbar(im, ax=ax)
        cb.set_label("log10(count)", fontsize=fontsize)
        cb.ax.tick_params(labelsize=fontsize)
    gtop = gradient_edges[-1]
    if tf2d:
        for k, s in enumerate(tf2d.levoy):
            # support of Levoy's eq. 3: |f − f_v| ≤ r·|∇f|, a wedge with apex (f_v, 0)
            poly = [(s.value, 0.0), (s.value + s.radius * gtop, gtop), (s.value - s.radius * gtop, gtop)]
            col = _srgb(s.color)
            ax.add_patch(Polygon(poly, closed=True, facecolor=(*col, 0.15 + 0.25 * s.opacity),
                                 edgecolor=col, linewidth=1.5))
            ax.plot([s.value, s.value], [0, gtop], color=col, linewidth=0.8, linestyle="--")
            ax.annotate(f"levoy[{k}] f={s.value:g}", (s.value, 0.97 * gtop), color=col,
                        fontsize=fontsize, ha="center", va="top")
        for k, t in enumerate(tf2d.triangles):
            g0, g1 = t.gradient_range
            g1 = min(g1, gtop)
            if g0 >= g1:  # the widget's band lies above the plotted range
                continue
            h0, h1 = t.width * g0 / t.gradient, t.width * g1 / t.gradient
            poly = [(t.value - h0, g0), (t.value + h0, g0), (t.value + h1, g1), (t.value - h1, g1)]
            col = _srgb(t.color)
            ax.add_patch(Polygon(poly, closed=True, facecolor=(*col, 0.15 + 0.25 * t.opacity),
                                 edgecolor=col, linewidth=1.5))
            ax.annotate(f"triangles[{k}]", (t.value, 0.97 * g1), color=col, fontsize=fontsize,
                        ha="center", va="top")
    ax.set_xlim(extent[0], extent[1])
    ax.set_ylim(extent[2], extent[3])
    label = label or FieldLabel("f", "", "")
    ax.set_xlabel(label.text, fontsize=fontsize)
    per = unit_length
    if unit_length in LENGTH_UNITS and unit_length != "km":
        # gradients per cm of 46 km wide data are ~1e-5: label them per km (ticks only;
        # the widgets stay in the data's own units)
        from matplotlib.ticker import FuncFormatter
        f = LENGTH_UNITS["km"] / LENGTH_UNITS[unit_length]
        ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _pos: f"{v * f:.3g}"))
        per = "km"
    ax.set_ylabel(f"|∇{label.field}| [{label.unit or 'value'} / {per}]", fontsize=fontsize)
    ax.tick_params(labelsize=fontsize)
    return im


def plot_value_gradient(counts, value_edges, gradient_edges, path: str | os.PathLike, *,
                        tf2d=None, label: FieldLabel | None = None,
                        unit_length: str = "world unit") -> Path:
    """:func:`draw_value_gradient` as a figure file (PNG, PDF or SVG by suffix); atomic.

    Parameters
    ----------
    counts, value_edges, gradient_edges
        As :func:`draw_value_gradient`.
    path : str or os.PathLike
        The figure (its folder is created).
    tf2d, label, unit_length
        As :func:`draw_value_gradient`.

    Returns
    -------
    pathlib.Path
        ``path``, once the figure is written.

    Raises
    ------
    ValueError
        A suffix other than .png, .pdf or .svg.
    """
    import matplotlib
    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    from ..io._common import atomic_path
    path = Path(path)
    fmt = path.suffix.lstrip(".").lower()
    if fmt not in ("png", "pdf", "svg"):
        raise ValueError(f"figure {str(path)!r}: suffix must be .png, .pdf or .svg")
    fig = Figure(figsize=(7.5, 5.5), dpi=120, layout="constrained")
    ax = fig.add_subplot()
    draw_value_gradient(ax, counts, value_edges, gradient_edges, tf2d=tf2d, label=label,
                        unit_length=unit_length)
    field = (label or FieldLabel("f", "", "")).field
    ax.set_title(f"{field}: value vs gradient magnitude ({int(np.sum(counts))} points)")
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format=fmt)
    return path
