"""Legends of volume renders: colour *and* opacity of a transfer function, in data units.

A 1-D legend is a colour ramp over the transfer function's range with the opacity
curve drawn over it: the colour fills the area under the curve (what the render can
show at that opacity), the full ramp runs along the bottom, the curve itself is black.
The x axis is in data units, logarithmic for ``scale: log10``, with ticks at both
ends of the range; the y axis is opacity *per opacity unit* (the scene's
``opacity_unit``, stated on the axis). Optionally the field's histogram is drawn
behind (grey, log counts). :func:`legend_data` computes every number a legend
shows (the tests check them against the transfer function); :func:`draw_legend`
draws them into a matplotlib axes, vector in PDF and SVG.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..render.transfer import TransferFunction
from .labels import FieldLabel, length_text

__all__ = ["LegendData", "legend_data", "legend_ticks", "draw_legend", "field_histogram",
           "opacity_axis_top"]

#: Samples of the colour ramp and opacity curve.
SAMPLES = 256
#: The opacity axis of render modes that take one value per ray, whose alpha is the raw
#: opacity of that value (not per unit length).
EXTREME_LABELS = {"mip": "alpha of the\nmaximum", "minip": "alpha of the\nminimum",
                  "average": "alpha of the\nmean"}


@dataclass(frozen=True)
class LegendData:
    """Everything a 1-D legend shows.

    Attributes
    ----------
    label : FieldLabel
    range : (lo, hi)
        The transfer function's range, data units.
    scale : {"linear", "log10"}
    values : ndarray (n,)
        Sample positions, data units, from ``lo`` to ``hi`` (log-spaced for log10).
    colour : ndarray (n, 3)
        sRGB-encoded colour in [0, 1] at ``values``.
    opacity : ndarray (n,) or None
        Opacity per opacity unit at ``values`` (:meth:`TransferFunction.opacity_of`); None
        for a colour-only legend (the colour of an entry with ``color_field``).
    ticks : ndarray (k,)
        Tick positions, data units; the first and last are ``lo`` and ``hi``.
    tick_labels : list of str
    opacity_unit : float
        World length the opacities are per.
    opacity_label : str
        The y axis: ``opacity per⏎93.8 m (1 voxel)`` (two lines).
    histogram : (counts, edges) or None
        Drawn behind the curve (:func:`field_histogram`).
    """

    label: FieldLabel
    range: tuple
    scale: str
    values: np.ndarray
    colour: np.ndarray
    opacity: np.ndarray
    ticks: np.ndarray
    tick_labels: list
    opacity_unit: float
    opacity_label: str
    histogram: tuple | None = None

    def with_histogram(self, counts, edges) -> "LegendData":
        """A copy drawn over a histogram.

        Parameters
        ----------
        counts : array_like, shape (n,)
            Counts per bin.
        edges : array_like, shape (n + 1,)
            Bin edges, data units.

        Returns
        -------
        LegendData
        """
        from dataclasses import replace
        return replace(self, histogram=(np.asarray(counts, dtype=np.float64),
                                        np.asarray(edges, dtype=np.float64)))

    def same_as(self, other: "LegendData") -> bool:
        """Whether two legends show the same thing (so a figure can share one).

        Parameters
        ----------
        other : LegendData

        Returns
        -------
        bool
            Same label, range, scale, opacity unit, colours and opacities (histograms
            are not compared).
        """
        return (self.label == other.label and self.range == other.range
                and self.scale == other.scale and self.opacity_unit == other.opacity_unit
                and (self.opacity is None) == (other.opacity is None)
                and (self.opacity is None or np.array_equal(self.opacity, other.opacity))
                and np.array_equal(self.colour, other.colour))


def _fmt(v: float) -> str:
    if v == 0:
        return "0"
    a = abs(v)
    if 1e-3 <= a < 1e4:
        return f"{v:.4g}"
    m, e = f"{v:.2e}".split("e")
    m = m.rstrip("0").rstrip(".")
    return f"{m}e{int(e)}"


def legend_ticks(lo: float, hi: float, scale: str, *, n: int = 5) -> np.ndarray:
    """Ticks of a legend axis, data units: ``lo``, round values inside, ``hi``.

    Linear: matplotlib's MaxNLocator steps (1, 2, 2.5, 5 × 10^k); log10: whole decades
    (or 1-2-5 steps within one decade). Interior ticks closer than 12 % of the axis to
    an end are dropped so labels do not collide.

    Parameters
    ----------
    lo, hi : float
        The axis range, data units (> 0 for log10).
    scale : {"linear", "log10"}
    n : int, default 5
        About how many ticks.

    Returns
    -------
    numpy.ndarray, shape (k,), float64
        Increasing, first ``lo`` and last ``hi``.
    """
    from matplotlib.ticker import LogLocator, MaxNLocator
    if scale == "log10":
        inner = LogLocator(base=10.0, subs=(1.0,), numticks=n + 2).tick_values(lo, hi)
        if np.count_nonzero((inner > lo) & (inner < hi)) < 1:
            inner = LogLocator(base=10.0, subs=(1.0, 2.0, 5.0), numticks=n + 2).tick_values(lo, hi)
        span, pos = np.log10(hi) - np.log10(lo), lambda v: np.log10(v) - np.log10(lo)
    else:
        inner = MaxNLocator(nbins=n, steps=[1, 2, 2.5, 5, 10]).tick_values(lo, hi)
        span, pos = hi - lo, lambda v: v - lo
    inner = np.asarray([v for v in inner if lo < v < hi and 0.12 < pos(v) / span < 0.88])
    return np.concatenate([[lo], inner, [hi]]).astype(np.float64)


def legend_data(tf: TransferFunction, label: FieldLabel, *, world_unit: str | None = "cm",
                voxel: float | None = None, n: int = SAMPLES, colour: bool = True,
                opacity: bool = True, mode: str = "composite") -> LegendData:
    """The numbers of a transfer function's legend.

    Parameters
    ----------
    tf : TransferFunction
    label : FieldLabel
        Field name and unit (:func:`volpipe.report.labels.field_label`).
    world_unit : str or None
        The grid's length unit (``"cm"`` for the contest data), for the opacity axis.
    voxel : float, optional
        The smallest grid spacing; when the opacity unit equals it the axis says so.
    n : int
        Samples of the ramp and the curve.
    colour : bool
        False: a neutral grey instead of the colormap (the opacity legend of an entry whose
        colour comes from another field, ``color_field``).
    opacity : bool
        False: a colour-only legend (that other field's ramp).
    mode : str
        The scene's ``render.mode``: opacity is per unit length only when compositing; MIP,
        MinIP and average use the raw opacity of one value as alpha (docs/renderer.md), and
        the axis says so.

    Returns
    -------
    LegendData
        Without a histogram (see :meth:`LegendData.with_histogram`).
    """
    from ..colormaps import linear_to_srgb
    lo, hi = tf.range
    x = np.linspace(0.0, 1.0, n)
    values = tf.value_at(x)
    values[0], values[-1] = lo, hi  # exact ends (10 ** log10(v) may differ in the last bit)
    rgb = np.clip(linear_to_srgb(np.clip(tf.color_at(x), 0.0, 1.0)), 0.0, 1.0)
    if not colour:
        rgb = np.full_like(rgb, 0.62)
    a = tf.opacity_of(values) if opacity else None
    ticks = legend_ticks(lo, hi, tf.scale)
    unit = length_text(tf.opacity_unit, world_unit)
    if voxel is not None and np.isclose(tf.opacity_unit, voxel, rtol=1e-9):
        unit += " (1 voxel)"
    ylabel = EXTREME_LABELS.get(mode, f"opacity per\n{unit}")
    return LegendData(label=label, range=(lo, hi), scale=tf.scale, values=values, colour=rgb,
                      opacity=a, ticks=ticks, tick_labels=[_fmt(t) for t in ticks],
                      opacity_unit=tf.opacity_unit,
                      opacity_label=ylabel if opacity else "")


def opacity_axis_top(opacity) -> float:
    """Top of a legend's opacity axis.

    Parameters
    ----------
    opacity : array_like
        The opacity curve, values in [0, 1].

    Returns
    -------
    float
        The smallest of 1, 2, 2.5, 5 × 10^k at or above the curve's maximum, at most 1
        (1 for an empty or all-zero curve).
    """
    m = float(np.max(opacity)) if np.size(opacity) else 0.0
    if not m > 0:
        return 1.0
    k = np.floor(np.log10(m))
    for f in (1.0, 2.0, 2.5, 5.0, 10.0):
        if f * 10.0 ** k >= m * (1 - 1e-12):
            return float(min(1.0, f * 10.0 ** k))
    return 1.0


def field_histogram(tf: TransferFunction, values, *, bins: int = 96):
    """Histogram of the finite ``values`` inside the transfer function's range.

    Parameters
    ----------
    tf : TransferFunction
        Its range and scale set the bins: equal in its scale (log-spaced for log10).
    values : array_like
        The field's values, any shape.
    bins : int, default 96

    Returns
    -------
    counts : numpy.ndarray, shape (bins,), float64
    edges : numpy.ndarray, shape (bins + 1,), float64
        Data units, first and last exactly the range.
    """
    edges = tf.value_at(np.linspace(0.0, 1.0, int(bins) + 1))
    edges[0], edges[-1] = tf.range
    v = np.asarray(values).ravel()
    v = v[np.isfinite(v)]
    counts, _ = np.histogram(v, bins=edges)
    return counts.astype(np.float64), edges


def draw_legend(ax, data: LegendData, *, histogram=None, fontsize: float = 7.0,
                show_opacity_axis: bool = True) -> None:
    """Draw a legend into ``ax`` (a matplotlib Axes, horizontal ramp).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    data : LegendData
    histogram : (counts, edges), optional
        Counts (n,) and edges (n + 1,) in data units (see :func:`field_histogram`; default
        ``data.histogram``), drawn behind in grey on a log count axis (bins outside the range are left out).
    fontsize : float
        Points.
    show_opacity_axis : bool
        Label the y axis with the opacity unit (else only its ticks).
    """
    lo, hi = data.range
    log = data.scale == "log10"
    histogram = data.histogram if histogram is None else histogram
    if log:
        ax.set_xscale("log")
    ax.set_xlim(lo, hi)
    # the opacity axis runs to a round number above the curve's maximum (opacities per
    # unit length are often a few percent), the full ramp sits in a strip below 0
    if data.opacity is None:  # colour only: the ramp fills the axes
        _ramp(ax, data, 0.0, 1.0)
        ax.set_ylim(0.0, 1.0)
        ax.set_yticks([])
        _x_axis(ax, data, fontsize, log)
        ax.set_ylabel("colour", fontsize=fontsize)
        return
    top = opacity_axis_top(data.opacity)
    strip = 0.14 * top
    ax.set_ylim(-strip * 1.08, 1.04 * top)
    if histogram is not None:
        c, e = histogram
        keep = (e[1:] > lo) & (e[:-1] < hi) & (c > 0)
        if log:
            keep &= e[:-1] > 0
        if keep.any():
            hax = ax.twinx()
            hax.set_zorder(ax.get_zorder() - 1)
            ax.patch.set_visible(False)
            idx = np.flatnonzero(keep)
            left, right = np.clip(e[idx], lo, hi), np.clip(e[idx + 1], lo, hi)
            hax.bar(left, c[idx], width=right - left, align="edge", color="0.85", linewidth=0)
            hax.set_yscale("log")
            hax.set_ylim(0.5, c[keep].max() * 1.3)
            hax.set_yticks([])
            hax.minorticks_off()
            hax.set_xlim(lo, hi)
            for side in ("top", "right", "left"):
                hax.spines[side].set_visible(False)
    _ramp(ax, data, -strip * 1.08, -0.04 * strip)
    area = ax.fill_between(data.values, 0.0, data.opacity, facecolor="none", edgecolor="none")
    mesh = _ramp(ax, data, 0.0, top)
    mesh.set_clip_path(area.get_paths()[0], ax.transData)
    ax.plot(data.values, data.opacity, color="k", linewidth=1.0)
    ax.axhline(0.0, color="0.3", linewidth=0.4)
    ax.set_yticks([0.0, 0.5 * top, top])
    ax.set_yticklabels(["0", f"{0.5 * top:.3g}", f"{top:.3g}"], fontsize=fontsize)
    _x_axis(ax, data, fontsize, log)
    if show_opacity_axis:
        ax.set_ylabel(data.opacity_label, fontsize=fontsize)


def _ramp(ax, data: LegendData, y0: float, y1: float):
    """The colour ramp as a vector mesh between heights y0 and y1 (cells centred on the
    samples; geometric midpoints on a log axis)."""
    from matplotlib.colors import ListedColormap
    lo, hi = data.range
    v = data.values
    mids = np.sqrt(v[1:] * v[:-1]) if data.scale == "log10" else 0.5 * (v[1:] + v[:-1])
    edges = np.concatenate([[lo], mids, [hi]])
    z = np.arange(len(v))[None, :]
    return ax.pcolormesh(edges, [y0, y1], z, cmap=ListedColormap(data.colour), shading="flat",
                         vmin=0, vmax=len(v) - 1)


def _x_axis(ax, data: LegendData, fontsize: float, log: bool) -> None:
    ax.set_xticks(data.ticks)
    ax.set_xticklabels(data.tick_labels, fontsize=fontsize)
    ax.minorticks_off()
    ax.set_xlabel(data.label.text + ("  (log scale)" if log else ""), fontsize=fontsize + 0.5)
    for side in ("top", "right"):
        ax.spines[side].set_visible(False)
    ax.tick_params(length=2.5, width=0.6, pad=1.5)
