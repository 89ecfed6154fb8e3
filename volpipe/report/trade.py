"""The speed–accuracy trade plot of one sweep scene (docs/sweep.md).

Two panels side by side, error against time per frame on log–log axes: CIEDE2000 p95 and
FLIP (mean). Each shows volpipe's points at the scene's image size, the Pareto front of each
volpipe integrator (``post``, ``preintegrated``), the peers' points joined in time order,
the threshold (on the sweep's metric's panel) and the recommended point — the cheapest
volpipe point at or under the threshold (:func:`volpipe.sweep.recommend`) — circled on
both panels. The PNG is written atomically.
"""
from __future__ import annotations

import os
from pathlib import Path

__all__ = ["trade_plot", "PANELS"]

#: (row key, axis label) of the two panels.
PANELS = (("delta_e2000_p95", "ΔE00 p95 vs converged reference"),
          ("flip_mean", "FLIP (mean) vs converged reference"))
#: Marker and colour per peer label; unknown labels get black crosses.
_PEER_STYLE = {"VTK fixed_point": ("s", "tab:red"), "VTK gpu": ("^", "tab:orange"),
               "VTK smart": ("v", "tab:brown"), "yt": ("D", "tab:green")}
_SHORT = {"delta_e2000_p95": "ΔE00 p95", "delta_e2000_mean": "ΔE00 mean", "flip_mean": "FLIP",
          "rmse": "RMSE"}
_FRONT_COLOUR = {"volpipe post": "tab:blue", "volpipe preintegrated": "tab:purple"}


def trade_plot(rows, path: str | os.PathLike, *, threshold: float,
               metric: str = "delta_e2000_p95", title: str = "time against error",
               dpi: int = 110) -> Path:
    """Write the trade plot of one scene's sweep rows to ``path`` (PNG).

    Parameters
    ----------
    rows : sequence of dict
        Sweep records (:func:`volpipe.sweep.run_point` / ``run_peer``): ``kind``, ``label``,
        ``time_ms``, ``delta_e2000_p95``, ``flip_mean``, optional ``image_size``,
        ``integration`` and ``notes``.
    path : path-like
        The PNG written.
    threshold : float
        Error bound of the recommendation, in units of ``metric``.
    metric : str
        The metric the threshold and the recommendation are on (its panel gets the line).
    title : str
    dpi : int

    Returns
    -------
    Path
        ``path``.
    """
    import matplotlib
    import matplotlib.ticker
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..io._common import atomic_path
    from ..sweep import pareto_front, recommend, renderer_group

    full = [r for r in rows if r["kind"] == "volpipe" and r.get("image_size") in (None, "")]
    peers = [r for r in rows if r["kind"] != "volpipe"]
    rec = recommend(rows, metric=metric, threshold=threshold)
    groups = sorted({renderer_group(r) for r in full})
    fig, axes = plt.subplots(1, len(PANELS), figsize=(12, 4.8))
    for ax, (key, ylabel) in zip(axes, PANELS):
        ax.scatter([r["time_ms"] for r in full], [r[key] for r in full], s=16, c="0.65",
                   label="volpipe points")
        for g in groups:
            front = pareto_front([r for r in full if renderer_group(r) == g], metric=key)
            ax.plot([r["time_ms"] for r in front], [r[key] for r in front], "-o", ms=5,
                    c=_FRONT_COLOUR.get(g, "tab:cyan"), label=f"{g}: Pareto front")
        for label in sorted({r["label"] for r in peers}):
            rr = sorted([r for r in peers if r["label"] == label], key=lambda r: r["time_ms"])
            mk, col = _PEER_STYLE.get(label, ("x", "k"))
            flagged = any("not matched" in n for r in rr for n in (r.get("notes") or []))
            ax.plot([r["time_ms"] for r in rr], [r[key] for r in rr], mk + "--", c=col, ms=6,
                    label=label + (" (not matched, see notes)" if flagged else ""))
        if rec is not None:
            ax.scatter([rec["time_ms"]], [rec[key]], s=140, facecolors="none", edgecolors="k",
                       linewidths=1.5, label=f"recommended: {rec['id']} "
                       f"({_SHORT.get(metric, metric)} ≤ {threshold:g})")
        if key == metric:
            ax.axhline(threshold, c="k", lw=0.6, ls=":")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.set_xlabel("time per frame, ms (median)")
        ax.set_ylabel(ylabel)
        ax.grid(True, which="both", lw=0.3)
    axes[0].legend(fontsize=7)
    if rec is None:
        axes[0].set_title(f"no volpipe point at {_SHORT.get(metric, metric)} ≤ {threshold:g}",
                          fontsize=9)
    fig.suptitle(title)
    fig.tight_layout()
    path = Path(path)
    with atomic_path(path, keep_suffix=True) as tmp:
        fig.savefig(tmp, dpi=dpi, format="png")
    plt.close(fig)
    return path
