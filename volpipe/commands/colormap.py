"""``volpipe colormap``: verify, design and export perceptual colormaps.

Examples::

    volpipe colormap list
    volpipe colormap verify viridis
    volpipe colormap verify volpipe:heat --plot heat.png --json
    volpipe colormap design --point 20,19,262 --point 96,7,210 -o blues.npy
    volpipe colormap design --config mymap.yaml -o mymap.csv
    volpipe colormap design --write            # refresh volpipe's shipped map tables
    volpipe colormap export volpipe:water --format paraview -o water.json
    volpipe colormap import presets.json --name "SciVis2018_prs_a" --verify --scene-fragment prs.yaml

``verify`` exits 0 when the map passes, 1 when it fails a check, 2 on bad input.
"""
from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import numpy as np

from ..errors import UserError

_DESIGN_KEYS = {"points", "space", "lightness", "hue", "chroma", "positions", "n", "name"}
_FORMATS = ("vtk-json", "paraview", "csv")


def register(subparsers) -> None:
    """Add ``volpipe colormap`` and its options to ``subparsers``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        Subcommand table of :func:`volpipe.cli.build_parser`; each action sets ``func``.
    """
    p = subparsers.add_parser("colormap", help="verify, design and export perceptual colormaps",
                              description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="colormap_command", metavar="ACTION")
    p.set_defaults(func=lambda args: (p.print_help(), 2)[1])

    q = sub.add_parser("list", help="list volpipe's colormaps (and matplotlib's with --all)")
    q.add_argument("--all", action="store_true", help="include every matplotlib colormap")
    q.set_defaults(func=_list)

    v = sub.add_parser("verify", help="measure a colormap against the perceptual pass thresholds")
    v.add_argument("name", help="volpipe:<map> or any matplotlib colormap name")
    v.add_argument("--kind", choices=("sequential", "diverging", "isoluminant"),
                   help="design to check against (default: the volpipe map's own, else sequential)")
    v.add_argument("--n", type=int, default=256, help="entries to sample (default 256)")
    v.add_argument("--plot", metavar="FILE.png", help="draw swatches, J' and ΔE' curves to a PNG")
    v.add_argument("--json", action="store_true", help="print the full report as JSON")
    v.set_defaults(func=_verify)

    c = sub.add_parser("compare", help="verify several colormaps and print one table")
    c.add_argument("names", nargs="+", metavar="NAME[@KIND]",
                   help="colormap names; append @diverging or @isoluminant to check a "
                        "non-volpipe map as that kind (e.g. coolwarm@diverging)")
    c.add_argument("--markdown", action="store_true", help="print a Markdown table")
    c.set_defaults(func=_compare)

    d = sub.add_parser("design", help="design a colormap from control points",
                       description="Design a colormap from control points (CLI or a YAML file "
                                   f"with keys {', '.join(sorted(_DESIGN_KEYS))}); or, with "
                                   "--write, design volpipe's own maps into the tables the "
                                   "package ships (volpipe/data/colormaps/<map>.csv).")
    d.add_argument("--write", nargs="*", metavar="MAP", default=None,
                   help="design volpipe's maps (all, or the MAPs named) from "
                        "volpipe/colormaps/maps.py and write their shipped tables")
    d.add_argument("--point", action="append", metavar="J,C,h|#rrggbb",
                   help="a control point: lightness,chroma,hue-degrees or an sRGB hex colour "
                        "(repeat, in order)")
    d.add_argument("--config", metavar="FILE.yaml", help="YAML file with the design")
    d.add_argument("--space", choices=("CAM16UCS", "CIELab", "Oklab"))
    d.add_argument("--lightness", choices=("linear", "piecewise", "constant"))
    d.add_argument("--hue", help="short, cw or ccw, or one per segment comma-separated")
    d.add_argument("--chroma", choices=("linear", "pchip"))
    d.add_argument("--positions", help="comma-separated positions in [0, 1], one per point")
    d.add_argument("--n", type=int, help="entries (default 256)")
    d.add_argument("--verify", dest="kind", choices=("sequential", "diverging", "isoluminant"),
                   help="also verify the result as this kind and print the summary")
    d.add_argument("-o", "--output", metavar="OUT.npy|OUT.json|OUT.csv",
                   help=".npy: (n, 3) linear RGB; .json: linear and sRGB tables with the design; "
                        ".csv: x, linear and sRGB columns")
    d.set_defaults(func=_design)

    e = sub.add_parser("export", help="export a colormap for VTK, ParaView or as CSV")
    e.add_argument("name")
    e.add_argument("--format", required=True, choices=_FORMATS,
                   help="vtk-json: linear-RGB CTF nodes; paraview: preset with sRGB nodes; "
                        "csv: x, linear and sRGB columns")
    e.add_argument("--n", type=int, default=256, help="nodes / rows (default 256)")
    e.add_argument("--range", nargs=2, type=float, default=(0.0, 1.0), metavar=("LOW", "HIGH"),
                   help="scalar range of the nodes (vtk-json, paraview)")
    e.add_argument("-o", "--output", help="output file (default: standard output)")
    e.set_defaults(func=_export)

    i = sub.add_parser("import", help="list a ParaView preset file (or LUT file), verify it, "
                                      "write a scene fragment",
                       description="List the presets of a ParaView preset file (or a .csv/.txt "
                                   "LUT file), optionally verify them and write the transfer-entry "
                                   "keys that use one. Exit status 1 when a verified map fails a check.")
    i.add_argument("file", metavar="presets.json|lut.csv")
    i.add_argument("--name", help="only this preset (required for --scene-fragment when the file "
                                  "holds several)")
    i.add_argument("--verify", action="store_true",
                   help="run volpipe's perceptual verifier on each preset's colours")
    i.add_argument("--kind", choices=("sequential", "diverging", "isoluminant"),
                   help="design to verify against (default: diverging for Diverging presets, "
                        "else sequential)")
    i.add_argument("--n", type=int, default=256, help="entries sampled for --verify (default 256)")
    i.add_argument("--scene-fragment", metavar="OUT.yaml",
                   help="write the colormap (and opacity, if the preset has Points) keys of a "
                        "scene's transfer entry, the file path relative to OUT.yaml's directory")
    i.set_defaults(func=_import)


def _write_text(path: str | None, text: str) -> None:
    if path is None:
        sys.stdout.write(text if text.endswith("\n") else text + "\n")
        return
    from ..io._common import atomic_write_text
    atomic_write_text(path, text)


def _list(args) -> int:
    from ..colormaps import MAPS, names
    for full in names("volpipe"):
        spec = MAPS[full.split(":", 1)[1]]
        print(f"{full:22s} {spec.kind:12s} {spec.field}")
    if args.all:
        print("matplotlib:", " ".join(names("matplotlib")))
    return 0


def _verify(args) -> int:
    from ..colormaps import plot_report, verify
    report = verify(args.name, kind=args.kind, n=args.n)
    if args.plot:
        plot_report(report, args.plot)
    print(report.to_json() if args.json else report.summary())
    return 0 if report.passed else 1


def _compare(args) -> int:
    from ..colormaps import verify
    from ..colormaps.verifier import comparison_table
    reports = []
    for item in args.names:
        name, _, kind = item.partition("@")
        reports.append(verify(name, kind=kind or None))
    print(comparison_table(reports, markdown=args.markdown))
    return 0 if all(r.passed for r in reports) else 1


def _parse_point(text: str, where: str):
    s = text.strip()
    if s.startswith("#"):
        return s
    try:
        vals = [float(v) for v in s.split(",")]
    except ValueError:
        vals = []
    if len(vals) != 3:
        raise UserError(f"{where}: {text!r} is not 'J,C,h' (three numbers) or '#rrggbb'")
    return tuple(vals)


def _load_config(path: str) -> dict:
    from ..configkit import read_mapping
    p = Path(path)
    data = read_mapping(p, what="design config", error=UserError)
    unknown = set(data) - _DESIGN_KEYS
    if unknown:
        raise UserError(f"{path}: unknown key(s) {sorted(unknown)}; expected {sorted(_DESIGN_KEYS)}")
    pts = data.get("points")
    if not isinstance(pts, list):
        raise UserError(f"{path}: key 'points' must be a list of [J, C, h] or '#rrggbb', got {pts!r}")
    out = dict(data)
    parsed = []
    for i, p_ in enumerate(pts):
        if isinstance(p_, str):
            parsed.append(p_ if p_.startswith("#") else _parse_point(p_, f"{path}: points[{i}]"))
        elif isinstance(p_, (list, tuple)):
            parsed.append(tuple(p_))
        else:
            raise UserError(f"{path}: points[{i}] = {p_!r}; expected [J, C, h] or '#rrggbb'")
    out["points"] = parsed
    return out


def _write_tables(args) -> int:
    from ..colormaps.tables import TABLE_DIR, write_tables
    if args.point or args.config or args.output:
        raise UserError("colormap design --write: designs volpipe's own maps; give no --point, "
                        "--config or -o with it")
    names = [n.removeprefix("volpipe:") for n in args.write]
    for path in write_tables(names or None):
        print(f"wrote {path}")
    print(f"tables in {TABLE_DIR}")
    return 0


def _design(args) -> int:
    from ..colormaps import design, verify
    if args.write is not None:
        return _write_tables(args)
    if not args.output:
        raise UserError("colormap design: give -o OUT.npy|OUT.json|OUT.csv (or --write)")
    cfg = _load_config(args.config) if args.config else {}
    if args.point:
        cfg["points"] = [_parse_point(t, "--point") for t in args.point]
    if "points" not in cfg:
        raise UserError("colormap design: give control points with --point (repeat) or --config FILE.yaml")
    for key in ("space", "lightness", "chroma", "n"):
        if getattr(args, key) is not None:
            cfg[key] = getattr(args, key)
    if args.hue is not None:
        parts = [h.strip() for h in args.hue.split(",")]
        cfg["hue"] = parts[0] if len(parts) == 1 else parts
    if args.positions is not None:
        try:
            cfg["positions"] = [float(v) for v in args.positions.split(",")]
        except ValueError:
            raise UserError(f"--positions {args.positions!r}: expected comma-separated numbers") from None
    name = cfg.pop("name", None) or Path(args.output).stem
    result = design(cfg.pop("points"), **cfg)
    out = Path(args.output)
    suffix = out.suffix.lower()
    out.parent.mkdir(parents=True, exist_ok=True)
    if suffix == ".npy":
        from ..io._common import atomic_path
        with atomic_path(out) as tmp, open(tmp, "wb") as fh:
            np.save(fh, result.linear)
    elif suffix == ".json":
        _write_text(str(out), json.dumps({
            "name": name, "design": result.params, "n": len(result.linear),
            "linear": result.linear.tolist(), "srgb": result.srgb.tolist(),
            "gamut_reduced": int(result.gamut_reduced.sum())}, indent=1))
    elif suffix == ".csv":
        x = np.linspace(0.0, 1.0, len(result.linear))
        rows = ["x,r_linear,g_linear,b_linear,r_srgb,g_srgb,b_srgb"]
        rows += [",".join(f"{v:.9f}" for v in (x[i], *result.linear[i], *result.srgb[i]))
                 for i in range(len(x))]
        _write_text(str(out), "\n".join(rows))
    else:
        raise UserError(f"-o {args.output!r}: expected a .npy, .json or .csv file name")
    print(f"wrote {out} ({len(result.linear)} entries, {int(result.gamut_reduced.sum())} "
          "chroma-reduced to fit sRGB)")
    if args.kind:
        report = verify(result.linear, kind=args.kind)
        report.name = name
        print(report.summary())
        return 0 if report.passed else 1
    return 0


def _export(args) -> int:
    from ..colormaps import to_csv, to_paraview_json, to_vtk_json
    if args.format == "vtk-json":
        text = to_vtk_json(args.name, args.n, scalar_range=args.range)
    elif args.format == "paraview":
        text = to_paraview_json(args.name, args.n, scalar_range=args.range)
    else:
        text = to_csv(args.name, args.n)
    _write_text(args.output, text)
    return 0


def _import(args) -> int:
    from ..colormaps import find_preset, lut, read_presets, verify
    from ..colormaps.lutfile import LUT_SUFFIXES, read_lut_file
    from ..colormaps.sources import resolve_path

    path = resolve_path(args.file)
    is_lut = Path(path).suffix.lower() in LUT_SUFFIXES
    if is_lut:
        if args.name:
            raise UserError(f"--name {args.name!r}: {args.file} is a LUT file (one map, no names)")
        lf = read_lut_file(path)
        entries = [({"file": path}, None, "lut")]
        print(lf.note)
    else:
        presets = [find_preset(path, args.name)] if args.name else read_presets(path)
        entries = []
        for pr in presets:
            rgb, op = pr.rgb_points, pr.opacity_points
            parts = [f"{pr.name!r}: ColorSpace {pr.space}"]
            if rgb is not None:
                parts.append(f"{len(rgb)} RGBPoints over [{rgb[0, 0]:g}, {rgb[-1, 0]:g}]")
            if op is not None:
                parts.append(f"{len(op)} opacity Points over [{op[0, 0]:g}, {op[-1, 0]:g}]")
            for label, c in (("NanColor", pr.nan_color), ("BelowRangeColor", pr.below_color),
                             ("AboveRangeColor", pr.above_color)):
                if c is not None:
                    parts.append(f"{label} {[round(v, 4) for v in c]}")
            print("; ".join(parts))
            entries.append(({"file": path, "name": pr.name}, pr, pr.space))
    failed = 0
    if args.verify:
        for spec, pr, space in entries:
            if pr is not None and pr.rgb_points is None:
                print(f"{pr.name!r}: opacity only, nothing to verify")
                continue
            kind = args.kind or ("diverging" if space == "diverging" else "sequential")
            report = verify(lut(spec, max(int(args.n), 4)), kind=kind, n=max(int(args.n), 4))
            report.name = pr.name if pr is not None else Path(path).name
            print(report.summary())
            failed += not report.passed
    if args.scene_fragment:
        if len(entries) != 1:
            names = [pr.name for _, pr, _ in entries]
            raise UserError(f"--scene-fragment: {args.file} holds {len(entries)} presets {names}; "
                            "pick one with --name")
        _write_fragment(args.scene_fragment, *entries[0])
    return 1 if failed else 0


def _write_fragment(out: str, spec: dict, preset, space) -> None:
    import yaml

    from ..io._common import atomic_path
    target = Path(out).resolve()
    rel = os.path.relpath(spec["file"], target.parent)
    entry = {"colormap": {**spec, "file": rel}}
    if preset is not None and preset.rgb_points is None:
        entry = {}
    if preset is not None and preset.opacity_points is not None:
        entry["opacity"] = {"file": rel, "name": preset.name}
    head = ("# transfer-entry keys written by `volpipe colormap import`; put them under\n"
            "# transfer.<field> (next to range) in a scene file in this directory. Preset x values\n"
            "# are rescaled onto the entry's range (rescale: false keeps them as data values).\n")
    with atomic_path(target) as tmp:
        tmp.write_text(head + yaml.safe_dump(entry, sort_keys=False, default_flow_style=False))
    print(f"wrote {target}")
