"""``volpipe tf2d-histogram INPUT --field F [--scene SCENE.yaml] --out hist.png``:
the 2-D histogram of value against |∇f| (log counts) with the scene's Levoy
surfaces and triangle widgets drawn over it — where to place a 2-D transfer
function."""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "tf2d-histogram", help="2-D histogram of value vs |grad f| with the scene's 2-D TF widgets",
        description="Histogram of (value, gradient magnitude in world units) of one field, log10 "
                    "counts, as a PNG; the Levoy isovalue surfaces (wedges) and triangle widgets of "
                    "transfer.FIELD in --scene are drawn over it in their colours.")
    p.add_argument("input", metavar="INPUT", help="volume file or volume-store entry")
    p.add_argument("--field", required=True, metavar="F", help="field to histogram")
    p.add_argument("--scene", metavar="SCENE.yaml", default=None,
                   help="scene whose transfer.F levoy/triangles are drawn")
    p.add_argument("--out", required=True, metavar="HIST.png")
    p.add_argument("--bins", type=int, nargs=2, default=(256, 256), metavar=("NV", "NG"),
                   help="bins along value and |grad f| (default 256 256)")
    p.add_argument("--value-range", type=float, nargs=2, default=None, metavar=("LO", "HI"),
                   help="value axis (default: the field's finite min and max)")
    p.add_argument("--gradient-max", type=float, default=None, metavar="G",
                   help="top of the |grad f| axis (default: the 99.9th percentile)")
    p.set_defaults(func=run)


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


def _srgb(c):
    from volpipe.colormaps._srgb import linear_to_srgb
    return tuple(linear_to_srgb(np.clip(np.asarray(c, dtype=float), 0, 1)))


def write_histogram_png(counts, value_edges, gradient_edges, path, *, tf2d=None, field="",
                        units="", unit_length="world unit"):
    """Plot log10 counts (value on x, |∇f| on y) with the 2-D TF widgets; atomic write."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon

    fig, ax = plt.subplots(figsize=(7.5, 5.5), dpi=120)
    with np.errstate(divide="ignore"):
        logc = np.where(counts > 0, np.log10(np.maximum(counts, 1)), np.nan)
    extent = (value_edges[0], value_edges[-1], gradient_edges[0], gradient_edges[-1])
    im = ax.imshow(logc.T, origin="lower", extent=extent, aspect="auto", cmap="viridis",
                   interpolation="nearest")
    fig.colorbar(im, ax=ax, label="log10(count)")
    gtop = gradient_edges[-1]
    if tf2d:
        for k, s in enumerate(tf2d.levoy):
            # support of eq. 3: |f − f_v| ≤ r·|∇f|, a wedge with apex (f_v, 0)
            poly = [(s.value, 0.0), (s.value + s.radius * gtop, gtop), (s.value - s.radius * gtop, gtop)]
            col = _srgb(s.color)
            ax.add_patch(Polygon(poly, closed=True, facecolor=(*col, 0.15 + 0.25 * s.opacity),
                                 edgecolor=col, linewidth=1.5))
            ax.plot([s.value, s.value], [0, gtop], color=col, linewidth=0.8, linestyle="--")
            ax.annotate(f"levoy[{k}] f={s.value:g}", (s.value, 0.97 * gtop), color=col, fontsize=8,
                        ha="center", va="top")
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
            ax.annotate(f"triangles[{k}]", (t.value, 0.97 * g1), color=col, fontsize=8, ha="center",
                        va="top")
    ax.set_xlim(extent[0], extent[1])
    ax.set_ylim(extent[2], extent[3])
    u = f" [{units}]" if units else ""
    ax.set_xlabel(f"{field}{u}")
    ax.set_ylabel(f"|∇{field}| [{units or 'value'} / {unit_length}]")
    ax.set_title(f"{field}: value vs gradient magnitude ({int(counts.sum())} points)")
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    try:
        fig.savefig(tmp, format="png")
        os.replace(tmp, path)
    finally:
        plt.close(fig)
        if tmp.exists():
            tmp.unlink()
    return path


def scene_tf2d(scene_path, field, grid):
    """The 2-D transfer function of ``transfer.<field>`` in a scene file (may be empty);
    the scene is validated as ``volpipe render`` would."""
    from ..scene import Scene
    from ..render.transfer2d import scene_tf2d as _scene_tf2d
    scene = Scene.from_yaml(scene_path)
    if field not in scene.transfer:
        raise ValueError(f"{scene_path}: transfer.{field}: not in the scene (transfer has "
                         f"{sorted(scene.transfer)})")
    return _scene_tf2d(scene, grid)[field]


def run(args) -> int:
    from ..io import read
    ts = read(args.input, fields=[args.field])
    vol = ts[args.field]
    tf2d = scene_tf2d(args.scene, args.field, vol.grid) if args.scene else None
    counts, ve, ge = value_gradient_histogram(vol, bins=args.bins, value_range=args.value_range,
                                              gradient_max=args.gradient_max)
    write_histogram_png(counts, ve, ge, args.out, tf2d=tf2d, field=args.field, units=vol.units)
    return 0
