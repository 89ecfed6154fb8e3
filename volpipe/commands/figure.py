"""``volpipe figure SCENE.yaml INPUT... --out fig.pdf``: renders, their legends and labels
composed into one figure file (PDF, SVG or PNG) at a physical width and DPI."""
from __future__ import annotations

import argparse

from . import add_set_option, load_scene


def register(subparsers) -> None:
    """Add ``volpipe figure`` and its options to ``subparsers``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        Subcommand table of :func:`volpipe.cli.build_parser`; ``figure`` sets ``func``.
    """
    p = subparsers.add_parser(
        "figure", help="compose renders, legends and labels into a PDF/SVG/PNG figure",
        description="Render each INPUT (volume file or volume-store entry) with SCENE.yaml and "
                    "compose the renders in a row with the scene's legends (colour ramp under the "
                    "opacity curve, over the data's histogram; the value x |grad f| plot for 2-D "
                    "transfer functions) and their labels. PDF and SVG keep text and legends as "
                    "vectors. Annotations: the scene's `annotations` when it turns any on, else a "
                    "run/timestep label and a scale bar; the flags below override either.")
    p.add_argument("scene", metavar="SCENE.yaml", help="scene file (see docs/figures.md)")
    p.add_argument("inputs", metavar="INPUT", nargs="+", help="volume files or volume-store entries")
    p.add_argument("--out", required=True, metavar="FIG.pdf", help="figure file: .pdf, .svg or .png")
    p.add_argument("--width-mm", type=float, default=180.0, metavar="MM",
                   help="figure width in millimetres (default 180, a two-column journal page)")
    p.add_argument("--dpi", type=float, default=300.0, help="resolution of a PNG (default 300)")
    p.add_argument("--columns", type=int, default=None, metavar="N",
                   help="renders per row (default all in one row)")
    p.add_argument("--title", default=None, help="figure title")
    p.add_argument("--label", action=argparse.BooleanOptionalAction, default=None,
                   help="run/timestep (and time) label on each render")
    p.add_argument("--scale-bar", action=argparse.BooleanOptionalAction, default=None,
                   help="scale bar on each render")
    p.add_argument("--box", action=argparse.BooleanOptionalAction, default=None,
                   help="the grid's box outline with axis labels")
    p.add_argument("--histogram", action=argparse.BooleanOptionalAction, default=True,
                   help="draw legends over the data's histogram (default on)")
    add_set_option(p)
    p.set_defaults(func=run)


def figure_annotations(scene, *, label=None, scale_bar=None, box=None):
    """The scene's annotations (or, when it turns none on, label and scale bar), with the
    command's flags applied.

    Parameters
    ----------
    scene : Scene
        The scene (its ``annotations`` key).
    label : bool, optional
        ``--label`` / ``--no-label``: the scene's label text (else the default) or none;
        ``None`` keeps the scene's.
    scale_bar : bool, optional
        Force the scale bar on or off; ``None`` keeps the scene's.
    box : bool, optional
        Force the box outline on or off; ``None`` keeps the scene's.

    Returns
    -------
    volpipe.report.annotate.Annotations
    """
    from dataclasses import replace

    from ..report.annotate import DEFAULT_LABEL, Annotations
    ann = Annotations.from_config(scene.annotations)
    if not ann.any:
        ann = replace(ann, label=DEFAULT_LABEL, scale_bar=True)
    kw = {}
    if label is not None:
        kw["label"] = (ann.label or DEFAULT_LABEL) if label else None
    if scale_bar is not None:
        kw["scale_bar"] = scale_bar
    if box is not None:
        kw["box"] = box
    return replace(ann, **kw)


def run(args) -> int:
    """Run ``volpipe figure``: compose renders, legends and labels into a PDF/SVG/PNG figure.

    Parameters
    ----------
    args : argparse.Namespace
        The ``volpipe figure`` options (:func:`register`).

    Returns
    -------
    int
        Exit status of ``volpipe figure``: 0 (errors are raised, and :func:`volpipe.cli.main` prints them).
    """
    from ..io import read
    from ..render import render
    from pathlib import Path

    from ..report.compose import FORMATS, scene_panels, write_figure

    if Path(args.out).suffix.lstrip(".").lower() not in FORMATS:  # before any rendering
        raise ValueError(f"--out {args.out!r}: expected a .pdf, .svg or .png file")

    scene = load_scene(args)
    ann = figure_annotations(scene, label=args.label, scale_bar=args.scale_bar, box=args.box)
    items = []
    for inp in args.inputs:
        ts = read(inp, fields=scene.fields)
        items.append((ts, render(scene, ts)))
    panels = scene_panels(scene, items, annotations=ann, histogram=args.histogram)
    write_figure(panels, args.out, annotations=ann, width_mm=args.width_mm, dpi=args.dpi,
                 columns=args.columns, title=args.title)
    return 0
