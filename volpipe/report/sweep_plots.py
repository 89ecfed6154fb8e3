"""The plots of a speed/accuracy sweep (:func:`volpipe.sweep.collect`): time against error
with the Pareto front and the peers, error against step with the fitted convergence
orders, error against image size. Each is written atomically as a PNG."""
from __future__ import annotations

import math
from pathlib import Path

__all__ = ["plot_pareto", "plot_error_vs_step", "plot_error_vs_size"]

#: Peer label → (marker, colour) on the Pareto plot.
PEER_MARKERS = {"VTK fixed_point": ("s", "tab:red"), "VTK gpu": ("^", "tab:orange"),
                "VTK smart": ("v", "tab:brown"), "yt": ("D", "tab:green")}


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


def plot_pareto(path, rows, full, front, recommended, *, metric: str, threshold: float,
                title: str) -> Path:
    """Time per frame against ``metric``: volpipe's points at the reference size (``full``),
    its Pareto ``front``, each peer's line, the ``recommended`` point and the threshold.

    Parameters
    ----------
    path : path-like
        The PNG.
    rows : list of dict
        Every record (volpipe and peers): ``kind``, ``label``, ``time_ms``, ``metric``.
    full, front : list of dict
        Volpipe's records at the reference's image size, and their Pareto front.
    recommended : dict or None
        The recommended record.
    metric : str
        The error metric (log axis).
    threshold : float
        The metric's threshold (a dotted line).
    title : str
        The plot title.

    Returns
    -------
    Path
    """
    fig, ax = _figure((7, 5))
    ax.scatter([r["time_ms"] for r in full], [r[metric] for r in full], s=18, c="0.6",
               label="volpipe points")
    ax.plot([r["time_ms"] for r in front], [r[metric] for r in front], "-o", c="tab:blue",
            ms=5, label="volpipe Pareto front")
    for label in sorted({r["label"] for r in rows if r["kind"] != "volpipe"}):
        rr = sorted([r for r in rows if r["label"] == label], key=lambda r: r["time_ms"])
        mk, col = PEER_MARKERS.get(label, ("x", "k"))
        ax.plot([r["time_ms"] for r in rr], [r[metric] for r in rr], mk + "--", c=col, ms=6,
                label=label + (" (not matched, see notes)" if label == "yt" else ""))
    if recommended:
        ax.scatter([recommended["time_ms"]], [recommended[metric]], s=120, facecolors="none",
                   edgecolors="k", label=f"recommended ({metric} ≤ {threshold:g})")
    ax.axhline(threshold, c="k", lw=0.5, ls=":")
    ax.set_xlabel("time per frame, ms (median)")
    ax.set_ylabel(metric.replace("_", " ") + " vs converged reference")
    ax.set_title(title)
    return _finish(fig, ax, path)


def plot_error_vs_step(path, rows, step_rows, orders, *, metric: str) -> Path:
    """``metric`` against the step (voxels) per precision, with the fitted orders, and the
    VTK peers' lines with theirs.

    Parameters
    ----------
    path : path-like
        The PNG.
    rows : list of dict
        Every record (the VTK peers are drawn from it).
    step_rows : list of dict
        Volpipe's records that vary the step only.
    orders : dict
        ``{precision: {metric: fitted order}}``.
    metric : str
        The error metric.

    Returns
    -------
    Path
    """
    from ..sweep import fit_order
    fig, ax = _figure((6, 4.5))
    for prec in sorted(orders):
        rr = sorted([r for r in step_rows if r.get("precision_used") == prec],
                    key=lambda r: r["step"])
        ax.plot([r["step"] for r in rr], [r[metric] for r in rr], "-o",
                label=f"volpipe {prec} (order {orders[prec].get(metric, math.nan):.2f})")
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
        The error metric.

    Returns
    -------
    Path
    """
    fig, ax = _figure((6, 4.5))
    ax.plot([r["image_size"] for r in size_rows], [r[metric] for r in size_rows], "-o")
    ax.set_xlabel("image edge, pixels")
    ax.set_ylabel(metric.replace("_", " ") + " (reference box-filtered to the size)")
    return _finish(fig, ax, path, log_x_minor=False, legend=False)
