"""``volpipe compare A B``: image-difference metrics between two renders."""
from __future__ import annotations

import argparse
import json
import math
import sys


def register(subparsers) -> None:
    """Add ``volpipe compare`` and its options to ``subparsers``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        Subcommand table of :func:`volpipe.cli.build_parser`; ``compare`` sets ``func``.
    """
    p = subparsers.add_parser(
        "compare", help="image-difference metrics (RMSE, PSNR, SSIM, CIEDE2000, FLIP) of two images",
        description="Compare image B (test) against image A (reference). PNG is read as sRGB "
                    "with straight alpha, EXR as linear premultiplied RGBA; both are composited "
                    "over --background before measuring (see docs/compare.md).")
    p.add_argument("a", metavar="A", help="reference image (PNG, EXR, ...)")
    p.add_argument("b", metavar="B", help="test image, the same size as A")
    p.add_argument("--json", action="store_true",
                   help="print the metrics as one JSON object (PSNR of identical images is \"inf\")")
    p.add_argument("--save", metavar="METRICS.json",
                   help="also write the metrics as JSON to this file (atomically)")
    p.add_argument("--heatmap", metavar="PATH",
                   help="write the per-pixel CIEDE2000 map with a colour bar (.png/.pdf/.svg)")
    p.add_argument("--lightness-map", metavar="PATH",
                   help="write the signed per-pixel CIE L* difference B - A (diverging colours)")
    p.add_argument("--background", metavar="R,G,B", default="0,0,0", type=_parse_rgb,
                   help="linear RGB in [0, 1] under transparent pixels (default 0,0,0)")
    p.add_argument("--ppd", type=float, default=None,
                   help="pixels per degree of visual angle for FLIP (default FLIP's 67)")
    p.set_defaults(func=run)


def _parse_rgb(text: str) -> tuple[float, float, float]:
    parts = text.split(",")
    try:
        values = tuple(float(v) for v in parts)
    except ValueError:
        values = ()
    if len(values) != 3 or not all(math.isfinite(v) and 0 <= v <= 1 for v in values):
        raise argparse.ArgumentTypeError(
            f"--background must be three numbers in [0, 1] separated by commas, got {text!r}")
    return values


def jsonable(metrics: dict) -> dict:
    """Metrics with non-finite floats as strings (``"inf"``), for strict JSON.

    Parameters
    ----------
    metrics : dict
        :func:`volpipe.metrics.compare`'s result.

    Returns
    -------
    dict
        A copy; NaN and infinite floats replaced by their ``repr``.
    """
    return {k: (repr(v) if isinstance(v, float) and not math.isfinite(v) else v)
            for k, v in metrics.items()}


def run(args) -> int:
    """Run ``volpipe compare``: image-difference metrics (RMSE, PSNR, SSIM, CIEDE2000, FLIP) of two images.

    Parameters
    ----------
    args : argparse.Namespace
        The ``volpipe compare`` options (:func:`register`).

    Returns
    -------
    int
        Exit status of ``volpipe compare``: 0 (errors are raised, and :func:`volpipe.cli.main` prints them).
    """
    from volpipe.metrics import FLIP_DEFAULT_PPD, compare

    ppd = FLIP_DEFAULT_PPD if args.ppd is None else args.ppd
    metrics = compare(args.a, args.b, background=args.background, ppd=ppd,
                      heatmap=args.heatmap, lightness_map=args.lightness_map)
    if args.save:
        from volpipe.io._common import write_json
        record = dict(jsonable(metrics), a=str(args.a), b=str(args.b))
        write_json(args.save, record, indent=2)
    if args.json:
        json.dump(jsonable(metrics), sys.stdout, allow_nan=False)
        sys.stdout.write("\n")
        return 0
    rows = [
        ("size", f"{metrics['width']}x{metrics['height']}"),
        ("RMSE (linear RGB)", f"{metrics['rmse']:.6g}"),
        ("PSNR (linear RGB, peak 1)", f"{metrics['psnr_db']:.4g} dB"),
        ("SSIM (CIE L*)", f"{metrics['ssim']:.6f}"),
        ("CIEDE2000 mean", f"{metrics['delta_e2000_mean']:.4g}"),
        ("CIEDE2000 p95", f"{metrics['delta_e2000_p95']:.4g}"),
        ("CIEDE2000 max", f"{metrics['delta_e2000_max']:.4g}"),
        ("FLIP mean (LDR)", f"{metrics['flip_mean']:.4g}"),
    ]
    width = max(len(name) for name, _ in rows)
    for name, value in rows:
        print(f"{name:<{width}}  {value}")
    if args.heatmap:
        print(f"{'heatmap':<{width}}  {args.heatmap}")
    return 0
