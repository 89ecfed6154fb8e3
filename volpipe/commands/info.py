"""``volpipe info PATH``: grid, fields, value ranges, NaN/Inf counts and histograms
of a volume file (any supported format) or a volume store entry."""
from __future__ import annotations

import json
import math
import sys
from pathlib import Path

HIST_ROWS = 16      # rows of the text histogram (the 256 bins summed in groups)
BAR_WIDTH = 40


def register(subparsers) -> None:
    """Add ``volpipe info`` and its options to ``subparsers``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        Subcommand table of :func:`volpipe.cli.build_parser`; ``info`` sets ``func``.
    """
    p = subparsers.add_parser(
        "info", help="describe a volume file or store entry (grid, fields, ranges, histograms)",
        description="Print dims, spacing, origin and bounds (x, y, z order, world units), and per "
                    "field min/max/mean of the finite values, NaN/Inf counts, percentiles and a "
                    "histogram. Formats: .vti, .fld, .mhd/.mha, .nhdr/.nrrd, name_WxHxD_dtype.raw, "
                    ".dat, a volume store entry directory.")
    p.add_argument("path", metavar="PATH", help="volume file or store entry directory")
    p.add_argument("--fields", metavar="A,B", default=None,
                   help="comma-separated fields to describe (default: all)")
    p.add_argument("--json", action="store_true",
                   help="print one JSON object (dims, spacing, origin, bounds, fields, ...)")
    p.add_argument("--plot", metavar="FILE.png", default=None,
                   help="write a histogram figure (log-count axis, one panel per field)")
    p.set_defaults(func=run)


def describe(path, *, fields=None) -> dict:
    """Everything ``volpipe info`` reports, as a JSON-ready dict.

    Parameters
    ----------
    path : path-like
        A volume file of any supported format or a volume store entry.
    fields : sequence of str, optional
        Fields to describe (default all).

    Returns
    -------
    dict
        ``path``, ``format``, ``run``, ``timestep``, ``dims``, ``spacing``,
        ``origin`` (x, y, z), ``bounds`` ``[xmin, xmax, ymin, ymax, zmin, zmax]``,
        ``points`` and ``fields``: name -> ``{units, min, max, mean, finite, nan,
        inf, positive, percentiles, histogram: {edges, counts}}`` (``None`` for values
        undefined because no value is finite).
    """
    from volpipe.io import detect_format, field_names, read
    from volpipe.io._common import select_names
    from volpipe.io.store import compute_field_stats, field_stats

    path = Path(path)
    fmt = detect_format(path)
    if isinstance(fields, str):
        fields = [f for f in fields.split(",") if f]
    names = field_names(path)
    out: dict = {"path": str(path), "format": fmt}
    stats: dict[str, dict] = {}
    ts = None
    if names is None:                      # single-field formats: one read
        ts = read(path, fields=fields)
        order = ts.names
    else:                                  # read one field at a time: bounded memory
        order = select_names(names, fields, path=path)
    if fmt == "store":                     # memory-mapped; statistics from the sidecars
        ts = read(path, fields=order)
    for name in order:
        if fmt == "store":
            side = field_stats(path, name)
            st = {k: side.get(k) for k in ("min", "max", "mean", "finite", "nan", "inf",
                                            "positive", "percentiles", "histogram")}
            st["units"] = side.get("units", "")
        else:
            if ts is None or name not in ts:
                ts = read(path, fields=[name])
            vol = ts[name]
            st = {"units": vol.units, **compute_field_stats(vol.data)}
        st["histogram"] = {"edges": st["histogram"]["edges"], "counts": st["histogram"]["counts"]}
        stats[name] = st
    g = ts.grid
    out.update({"run": ts.run, "timestep": ts.timestep, "dims": list(g.dims),
                "spacing": list(g.spacing), "origin": list(g.origin), "bounds": list(g.bounds),
                "points": g.n_points, "fields": stats})
    return out


def _clean(x):
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_clean(v) for v in x]
    return x


def _num(v) -> str:
    return "n/a" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:.6g}"


def format_text(info: dict) -> str:
    """Human-readable report of :func:`describe`'s result.

    Parameters
    ----------
    info : dict
        :func:`describe`'s result.

    Returns
    -------
    str
        Grid lines (x, y, z order) then, per field, its statistics and a text histogram,
        newline-separated.
    """
    b = info["bounds"]
    lines = [f"{info['path']}  ({info['format']})"]
    if info["run"] is not None or info["timestep"] is not None:
        lines.append(f"run {info['run'] or '-'}  timestep {info['timestep'] if info['timestep'] is not None else '-'}")
    lines += [f"dims     (x, y, z)  {' x '.join(str(d) for d in info['dims'])}  ({info['points']} points)",
              f"spacing  (x, y, z)  {', '.join(_num(v) for v in info['spacing'])}",
              f"origin   (x, y, z)  {', '.join(_num(v) for v in info['origin'])}",
              f"bounds   x [{_num(b[0])}, {_num(b[1])}]  y [{_num(b[2])}, {_num(b[3])}]  "
              f"z [{_num(b[4])}, {_num(b[5])}]"]
    for name, st in info["fields"].items():
        units = f" [{st['units']}]" if st.get("units") else ""
        lines.append("")
        lines.append(f"field {name}{units}: min {_num(st['min'])}  max {_num(st['max'])}  "
                     f"mean {_num(st['mean'])}  finite {st['finite']}  NaN {st['nan']}  Inf {st['inf']}")
        if st.get("positive") is not None and info["points"]:
            lines.append(f"  values > 0: {st['positive']} ({100 * st['positive'] / info['points']:.2f}% "
                         f"of the points)")
        pct = st.get("percentiles") or {}
        if any(v is not None for v in pct.values()):
            lines.append("  percentiles " + "  ".join(f"p{k} {_num(v)}" for k, v in pct.items()))
        h = st["histogram"]
        if h["edges"] is None:
            lines.append("  histogram: no finite values")
            continue
        counts, edges = h["counts"], h["edges"]
        group = max(1, len(counts) // HIST_ROWS)
        rows = [(edges[i], edges[min(i + group, len(counts))], sum(counts[i:i + group]))
                for i in range(0, len(counts), group)]
        top = max(c for _, _, c in rows) or 1
        lines.append(f"  histogram ({len(rows)} bins, bar length ~ log count):")
        for lo, hi, c in rows:
            bar = "#" * (round(BAR_WIDTH * math.log1p(c) / math.log1p(top)) if c else 0)
            lines.append(f"  [{lo:>12.5g}, {hi:>12.5g})  {c:>11d}  {bar}")
    return "\n".join(lines)


def plot_histograms(info: dict, path) -> Path:
    """Write a figure with one log-count histogram panel per field (Agg backend).

    Parameters
    ----------
    info : dict
        :func:`describe`'s result.
    path : path-like
        The figure file (atomically); its suffix picks the format (default PNG), 100 dpi.

    Returns
    -------
    Path
        ``path``.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from volpipe.io._common import atomic_path

    path = Path(path)
    names = list(info["fields"])
    fig, axes = plt.subplots(len(names), 1, figsize=(7, 2.6 * len(names)), squeeze=False)
    for ax, name in zip(axes[:, 0], names):
        st = info["fields"][name]
        h = st["histogram"]
        if h["edges"] is None:
            ax.text(0.5, 0.5, "no finite values", ha="center", va="center", transform=ax.transAxes)
        else:
            ax.stairs(h["counts"], h["edges"], fill=True, alpha=0.8)
            ax.set_yscale("log")
        units = f" [{st['units']}]" if st.get("units") else ""
        ax.set_xlabel(f"{name}{units}")
        ax.set_ylabel("count (log)")
        ax.set_title(f"{name}: NaN {st['nan']}, Inf {st['inf']}", fontsize=9)
    fig.suptitle(Path(info["path"]).name, fontsize=10)
    fig.tight_layout()
    fmt = path.suffix.lstrip(".").lower() or "png"
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        fig.savefig(fh, format=fmt, dpi=100)
    plt.close(fig)
    return path


def run(args) -> int:
    """Run ``volpipe info``: describe a volume file or store entry (grid, fields, ranges, histograms).

    Parameters
    ----------
    args : argparse.Namespace
        The ``volpipe info`` options (:func:`register`).

    Returns
    -------
    int
        Exit status of ``volpipe info``: 0 (errors are raised, and :func:`volpipe.cli.main` prints them).
    """
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        info = describe(args.path, fields=args.fields)
    # Reader warnings (e.g. an .fld whose trailing extents disagree) are reported, not hidden.
    info["warnings"] = [str(w.message) for w in caught]
    for msg in info["warnings"]:
        print(f"volpipe info: warning: {msg}", file=sys.stderr)
    if args.plot:
        plot_histograms(info, args.plot)
    if args.json:
        json.dump(_clean(info), sys.stdout, allow_nan=False)
        sys.stdout.write("\n")
    else:
        print(format_text(info))
        if args.plot:
            print(f"\nhistogram figure: {args.plot}")
    return 0
