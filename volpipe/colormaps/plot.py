"""The verifier's figure: swatches (normal and CVD), lightness and ΔE' curves."""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ._srgb import linear_to_srgb
from .verifier import CVD_TYPES, Report

_STYLE = {"normal": ("k", "normal vision"), "Protanomaly": ("tab:red", "protanomaly"),
          "Deuteranomaly": ("tab:green", "deuteranomaly"), "Tritanomaly": ("tab:blue", "tritanomaly")}


def plot_report(report: Report, path: str | os.PathLike) -> Path:
    """Draw ``report`` to a PNG at ``path`` (written to a temporary name, then renamed).

    Top: the map and its three CVD simulations as swatches. Middle: CAM16-UCS J' along the
    map. Bottom: neighbour ΔE' along the map. Each curve for normal vision and each CVD.

    Parameters
    ----------
    report : Report
        What :func:`volpipe.colormaps.verifier.verify` returned (its ``curves``).
    path : str or os.PathLike
        A ``.png`` file.

    Returns
    -------
    pathlib.Path
        ``path``, the written PNG.

    Raises
    ------
    ValueError
        ``path`` does not end in ``.png``.
    """
    import matplotlib
    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    path = Path(path)
    if path.suffix.lower() != ".png":
        raise ValueError(f"--plot {str(path)!r}: expected a .png file name")
    fig = Figure(figsize=(8.0, 8.0), dpi=110, layout="constrained")
    gs = fig.add_gridspec(3, 1, height_ratios=[1.0, 1.6, 1.6])
    sub = gs[0].subgridspec(4, 1, hspace=0.05)
    for k, key in enumerate(("normal", *CVD_TYPES)):
        ax = fig.add_subplot(sub[k])
        srgb = linear_to_srgb(report.curves[key]["linear"])
        ax.imshow(srgb[None, :, :], aspect="auto", interpolation="nearest",
                  extent=(0.0, 1.0, 0.0, 1.0))
        ax.set_yticks([])
        ax.set_ylabel(_STYLE[key][1], rotation=0, ha="right", va="center", fontsize=8)
        if k < 3:
            ax.set_xticks([])
        if k == 0:
            ax.set_title(f"{report.name} ({report.kind}): {'PASS' if report.passed else 'FAIL'}"
                         + ("" if report.passed else f" — {', '.join(report.failures()[:4])}"),
                         fontsize=9)
    n = report.n
    t = np.linspace(0.0, 1.0, n)
    tm = 0.5 * (t[1:] + t[:-1])
    axj = fig.add_subplot(gs[1])
    axd = fig.add_subplot(gs[2], sharex=axj)
    for key in ("normal", *CVD_TYPES):
        c, label = _STYLE[key]
        lw = 2.0 if key == "normal" else 1.0
        axj.plot(t, report.curves[key]["J"], color=c, lw=lw, label=label)
        axd.plot(tm, report.curves[key]["deltaE"], color=c, lw=lw, label=label)
    axj.set_ylabel("CAM16-UCS J'")
    axj.set_ylim(0, 100)
    axj.legend(fontsize=7, loc="best")
    axj.grid(alpha=0.3)
    axd.set_ylabel(f"neighbour ΔE' (n = {n})")
    axd.set_xlabel("position along the map")
    axd.set_ylim(bottom=0)
    axd.grid(alpha=0.3)
    from ..io._common import atomic_path
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png")
    return path
