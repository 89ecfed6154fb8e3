"""``volpipe reference SCENE INPUT --out ref.png``: the same scene through pyvista/VTK."""
from __future__ import annotations

import json
import sys
from pathlib import Path

from . import add_scene_input, add_set_option, load_scene


def register(subparsers) -> None:
    """Add ``volpipe reference`` and its options to ``subparsers``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        Subcommand table of :func:`volpipe.cli.build_parser`; ``reference`` sets ``func``.
    """
    from volpipe.peers.vtkrender import MAPPERS

    p = subparsers.add_parser(
        "reference", help="VTK render: the scene through pyvista/VTK (off-screen), for comparison",
        description="Render INPUT with the scene SCENE.yaml through pyvista/VTK, with the same "
                    "camera, image size, transfer-function LUTs, opacity unit and sample "
                    "distance as volpipe render (see docs/compare.md). Writes an sRGB PNG "
                    "composited over the scene background, optionally a linear premultiplied "
                    "EXR, and a JSON sidecar (OUT with suffix .json) with the VTK timings.")
    add_scene_input(p, scene_help="scene file")
    p.add_argument("--out", metavar="REF.png", required=True, help="sRGB 8-bit PNG")
    p.add_argument("--exr", metavar="REF.exr", nargs="?", const="", default=None,
                   help="also write a float32 EXR (linear premultiplied RGBA); without a path: "
                        "OUT with suffix .exr")
    p.add_argument("--mapper", choices=MAPPERS, default="gpu",
                   help="VTK volume mapper (default gpu)")
    p.add_argument("--repeats", type=int, default=5,
                   help="timed renders after the first; the median is reported (default 5)")
    add_set_option(p)
    p.add_argument("--json", action="store_true", help="print the metadata as JSON to stdout")
    p.set_defaults(func=run)


def run(args) -> int:
    """Run ``volpipe reference``: render a scene with pyvista/VTK (off-screen) for comparison.

    Parameters
    ----------
    args : argparse.Namespace
        The ``volpipe reference`` options (:func:`register`).

    Returns
    -------
    int
        Exit status of ``volpipe reference``: 0 (errors are raised, and :func:`volpipe.cli.main` prints them).
    """
    from volpipe.io import read
    from volpipe.io._common import write_json
    from volpipe.io.images import write_exr, write_png
    from volpipe.peers.vtkrender import vtk_render

    if args.repeats < 1:
        raise ValueError(f"--repeats: got {args.repeats}, expected an integer >= 1")
    out = Path(args.out)
    if out.suffix.lower() != ".png":
        raise ValueError(f"--out {args.out!r}: expected a .png file name")
    scene = load_scene(args)
    ts = read(args.input, fields=scene.fields)
    res = vtk_render(scene, ts, mapper=args.mapper, repeats=args.repeats)
    meta = dict(res.metadata, scene=scene.source, input=str(args.input))
    attrs = {"volpipe:reference_mapper": args.mapper,
             "volpipe:vtk_version": meta["vtk_version"],
             "volpipe:scene_hash": meta["scene_hash"],
             "volpipe:vtk_render_ms_median": f"{meta['render_ms_median']:.4f}",
             "volpipe:input": str(args.input)}
    if args.exr is not None:
        exr = Path(args.exr) if args.exr else out.with_suffix(".exr")
        write_exr(res.rgba, exr, metadata=attrs)
        meta["exr"] = str(exr)
    write_png(res.rgba, out, background=scene.image["background"], metadata=attrs)
    meta["png"] = str(out)
    sidecar = out.with_suffix(".json")
    write_json(sidecar, meta, indent=2)
    if args.json:
        json.dump(meta, sys.stdout, allow_nan=False)
        sys.stdout.write("\n")
    else:
        print(f"{args.mapper} ({meta['mapper_class']}, VTK {meta['vtk_version']}): "
              f"median {meta['render_ms_median']:.2f} ms over {args.repeats} renders "
              f"(first {meta['first_render_ms']:.1f} ms) -> {out}", file=sys.stderr)
        for note in meta["notes"]:
            print(f"note: {note}", file=sys.stderr)
    return 0
