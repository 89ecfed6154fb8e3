"""Report figures: a 1-D transfer function drawn over its field's histogram."""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..render.transfer import TransferFunction

__all__ = ["plot_transfer_function"]


def plot_transfer_function(tf: TransferFunction, path: str | os.PathLike, *,
                           counts=None, edges=None, binning: str = "linear",
                           title: str | None = None) -> Path:
    """Draw a transfer function over a histogram of its field and save it (PNG/PDF/SVG).

    The x axis is the transfer function's own coordinate: data values for
    ``scale: linear``, log10 of them for ``scale: log10`` (histogram bins at or
    below 0 are then left out, since the LUT maps them to the bottom). Grey bars:
    the histogram (log count axis); black curve: opacity per opacity unit (right
    axis); the strip below: the colour the LUT gives each value.

    Parameters
    ----------
    tf : TransferFunction
    path : path-like
    counts, edges : array_like, optional
        Histogram counts (n,) and bin edges (n + 1,) in data units, or in log10
        units when ``binning == "log10"`` (the store's sidecar ``histogram``).
    binning : {"linear", "log10"}
        How ``edges`` are given.
    title : str, optional
        Text above the plot.

    Returns
    -------
    pathlib.Path
        ``path`` (written atomically; the suffix picks the format).

    Raises
    ------
    ValueError
        A bad ``binning`` or suffix, or ``counts`` / ``edges`` of mismatched shapes.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    from ..io._common import atomic_path

    if binning not in ("linear", "log10"):
        raise ValueError(f"binning: got {binning!r}, expected 'linear' or 'log10'")
    path = Path(path)
    fmt = path.suffix.lstrip(".").lower()
    if fmt not in ("png", "pdf", "svg"):
        raise ValueError(f"figure {str(path)!r}: suffix must be .png, .pdf or .svg")
    lo_s, inv, is_log = tf.normalisation(1024)
    hi_s = lo_s + 1023 / inv
    fig = Figure(figsize=(6.0, 3.2), dpi=110, layout="constrained")
    gs = fig.add_gridspec(2, 1, height_ratios=[5, 1])
    ax = fig.add_subplot(gs[0])
    strip = fig.add_subplot(gs[1], sharex=ax)
    xs = np.linspace(lo_s, hi_s, 512)
    values = 10.0 ** xs if is_log else xs
    if counts is not None:
        c = np.asarray(counts, dtype=np.float64)
        e = np.asarray(edges, dtype=np.float64)
        if c.ndim != 1 or e.shape != (c.size + 1,):
            raise ValueError(f"histogram: counts shape {c.shape} and edges shape {e.shape} "
                             "do not fit (expected n and n + 1)")
        if binning == "log10":
            e_s = e if is_log else 10.0 ** e
        elif is_log:
            keep = e[:-1] > 0
            c, e_lo, e_hi = c[keep], np.log10(e[:-1][keep]), np.log10(e[1:][keep])
            e_s = None
        else:
            e_s = e
        hax = ax.twinx()
        hax.set_zorder(ax.get_zorder() - 1)
        ax.patch.set_visible(False)
        if e_s is not None:
            hax.bar(e_s[:-1], c, width=np.diff(e_s), align="edge", color="0.8", linewidth=0)
        else:
            hax.bar(e_lo, c, width=e_hi - e_lo, align="edge", color="0.8", linewidth=0)
        if c.size and c.max() > 0:
            hax.set_yscale("log")
        hax.set_ylabel("voxels", color="0.45")
        hax.tick_params(axis="y", colors="0.45")
        hax.yaxis.set_label_position("left")
        hax.yaxis.tick_left()
        ax.yaxis.set_label_position("right")
        ax.yaxis.tick_right()
    ax.plot(xs, tf.opacity_of(values), color="k", lw=1.5)
    ax.set_ylim(0, 1.02)
    ax.set_ylabel(f"opacity per {tf.opacity_unit:.3g}")
    ax.set_xlim(lo_s, hi_s)
    from ..colormaps import linear_to_srgb
    rgb = np.clip(linear_to_srgb(np.clip(tf.color_at(tf.coordinate(values)), 0, 1)), 0, 1)
    strip.imshow(rgb[None], aspect="auto", extent=(lo_s, hi_s, 0, 1))
    strip.set_yticks([])
    strip.set_xlabel("log10 value" if is_log else "value")
    ax.tick_params(labelbottom=False)
    if title:
        ax.set_title(title, fontsize=10)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format=fmt)
    return path
