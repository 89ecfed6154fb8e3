"""The plots of a speed/accuracy sweep (:func:`volpipe.sweep.collect`) besides the trade
plot (:mod:`volpipe.report.trade`): error against step with the fitted convergence
orders, error against image size. Each is written atomically as a PNG."""
from __future__ import annotations

import math
from pathlib import Path

__all__ = ["plot_error_vs_step", "plot_error_vs_size"]

def _figure(size):
    import matplotlib
    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure
    fig = Figure(figsize=size)
    return fig, fig.add_subplot()


def _finish(fig, ax, path, *, log_x_minor: bool = True, legend: bool = True) -> Path:
    import matplotlib.ticker

    from ..io._common import atomic_path
    ax.set_xscale("log")
    ax.set_yscale("log")
    if log_x_minor:
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    if legend:
        ax.legend(fontsize=7)
    ax.grid(True, which="both", lw=0.3)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    return Path(path)


def plot_error_vs_step(path, rows, series, orders, *, metric: str) -> Path:
    """``metric`` against the step (voxels) per series of volpipe points (one per
    integrator, step mode and precision), with the fitted orders, and the VTK peers' lines
    with theirs.

    Parameters
    ----------
    path : path-like
        The PNG.
    rows : list of dict
        Every record (the VTK peers are drawn from it).
    series : dict
        ``{label: records}``: volpipe's records that vary the step only, per series.
    orders : dict
        ``{label: {metric: fitted order}}``.
    metric : str
        The error metric.

    Returns
    -------
    Path
    """
    from ..sweep import fit_order
    fig, ax = _figure((6, 4.5))
    for lab, rr in series.items():
        rr = sorted(rr, key=lambda r: r["step"])
        ax.plot([r["step"] for r in rr], [r[metric] for r in rr], "-o",
                label=f"volpipe {lab} (order {orders[lab].get(metric, math.nan):.2f})")
    for label in sorted({r["label"] for r in rows if r["kind"] == "vtk"}):
        rr = sorted([r for r in rows if r["label"] == label], key=lambda r: r["step"])
        p_, _ = fit_order([r["step"] for r in rr], [r[metric] for r in rr])
        ax.plot([r["step"] for r in rr], [r[metric] for r in rr], "--s",
                label=f"{label} (order {p_:.2f})")
    ax.set_xlabel("step, voxels")
    ax.set_ylabel(metric.replace("_", " "))
    return _finish(fig, ax, path)


def plot_error_vs_size(path, size_rows, *, metric: str) -> Path:
    """``metric`` against the image edge (pixels), the reference box-filtered to each size.

    Parameters
    ----------
    path : path-like
        The PNG.
    size_rows : list of dict
        Volpipe's records that vary the image size only, by size.
    metric : str
        The error metric (a key of the records).

    Returns
    -------
    Path
    """
    fig, ax = _figure((6, 4.5))
    ax.plot([r["image_size"] for r in size_rows], [r[metric] for r in size_rows], "-o")
    ax.set_xlabel("image edge, pixels")
    ax.set_ylabel(metric.replace("_", " ") + " (reference box-filtered to the size)")
    return _finish(fig, ax, path, log_x_minor=False, legend=False)
