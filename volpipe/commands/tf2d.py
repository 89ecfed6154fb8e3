"""``volpipe tf2d-histogram INPUT --field F [--scene SCENE.yaml] --out hist.png``:
the 2-D histogram of value against |∇f| (log counts) with the scene's Levoy
surfaces and triangle widgets drawn over it — where to place a 2-D transfer
function."""
from __future__ import annotations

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
    from ..report.labels import field_label
    from ..report.tf2d_plot import plot_value_gradient
    entry = None
    if args.scene:
        from ..scene import Scene
        entry = Scene.from_yaml(args.scene).transfer.get(args.field)
    plot_value_gradient(counts, ve, ge, args.out, tf2d=tf2d,
                        label=field_label(args.field, file_unit=vol.units, entry=entry))
    return 0
