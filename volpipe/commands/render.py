"""``volpipe render SCENE.yaml INPUT --out image.png``: render one timestep with a scene."""
from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path

from ..startup import process_seconds
from . import add_scene_input, add_set_option, load_scene, parse_overrides  # noqa: F401 (API)


def register(subparsers) -> None:
    """Add ``volpipe render`` and its options to ``subparsers``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        Subcommand table of :func:`volpipe.cli.build_parser`; ``render`` sets ``func``.
    """
    p = subparsers.add_parser(
        "render", help="render one timestep with a scene (PNG and/or EXR)",
        description="Ray-cast INPUT (any readable volume file or a volume-store entry) with the "
                    "scene SCENE.yaml. Only the fields the scene lists are read. A JSON sidecar "
                    "(the PNG's name, else the EXR's, with suffix .json) holds the timings and "
                    "statistics; the images hold none, so the same scene, input and seed give "
                    "the same bytes.")
    add_scene_input(p)
    p.add_argument("--out", metavar="IMAGE.png", default=None,
                   help="sRGB 8-bit PNG composited over the scene background")
    p.add_argument("--exr", metavar="IMAGE.exr", default=None,
                   help="linear float32 EXR: premultiplied RGBA + depth channel Z")
    p.add_argument("--annotated", metavar="IMAGE.png", default=None,
                   help="also write a copy of the PNG with the scene's annotations (run/timestep "
                        "label, scale bar, box outline; label and scale bar when the scene turns "
                        "none on); --out stays the plain render")
    add_set_option(p)
    p.add_argument("--timings", action="store_true",
                   help="print load, compile (or cache load), render and write times "
                        "separately, and the total since the process started")
    p.set_defaults(func=run)


#: Images larger than this render in bands of rows straight into the files
#: (``volpipe.render.tiled``): memory bounded by the band, the same pixels.
BANDED_ABOVE_PIXELS = 4096 * 4096


def _run_banded(args, scene, ts, load_s: float) -> int:
    """``volpipe render`` of a large image: bands of rows streamed into the outputs."""
    from .. import __version__
    from ..io._common import atomic_paths
    from ..render.tiled import render_to_files
    side = sidecar_path(args.out, args.exr)
    finals = [p for p in (args.exr, args.out) if p] + [side]
    meta = {"volpipe:scene": scene.source or "", "volpipe:input": str(args.input)}
    t0 = time.perf_counter()
    with atomic_paths(*finals, keep_suffix=True) as tmps:
        paths = dict(zip(finals, tmps))
        st = render_to_files(scene, ts, png=paths.get(args.out) if args.out else None,
                             exr=paths.get(args.exr) if args.exr else None, metadata=meta)
        record = {"volpipe": __version__, "scene": scene.source, "scene_hash": scene.hash(),
                  "input": str(args.input), "png": args.out, "exr": args.exr,
                  "timings": {"load_s": load_s, "render_and_write_s": time.perf_counter() - t0,
                              "render_s": st["render_s"], "compile_s": st["compile_s"]},
                  "stats": st}
        paths[side].write_text(json.dumps(record, indent=1, default=str) + "\n")
    if args.timings:
        print(f"load {load_s:.3f} s  compile/cache {st['compile_s']:.3f} s  "
              f"render {st['render_s']:.3f} s in {st['bands']} bands of {st['band_rows']} rows  "
              f"total {process_seconds():.3f} s", file=sys.stderr)
    return 0


def sidecar_path(out: str | None, exr: str | None) -> Path:
    """The JSON sidecar of a render's outputs: beside the PNG (else the EXR), suffix .json.

    Parameters
    ----------
    out : str or None
        The ``--out`` PNG.
    exr : str or None
        The ``--exr`` EXR (used when ``out`` is None).

    Returns
    -------
    Path
    """
    return Path(out or exr).with_suffix(".json")


def run(args) -> int:
    """Run ``volpipe render``: render one timestep with a scene (PNG and/or EXR).

    Parameters
    ----------
    args : argparse.Namespace
        The ``volpipe render`` options (:func:`register`).

    Returns
    -------
    int
        Exit status of ``volpipe render``: 0 (errors are raised, and :func:`volpipe.cli.main` prints them).
    """
    from .. import __version__
    from ..io import read
    from ..io._common import atomic_paths
    from ..io.images import write_exr, write_png
    from ..render import render
    from ..render.budget import check_budget, check_job_memory
    from ..render.slices import bbox_overlay
    if not args.out and not args.exr and not args.annotated:
        raise ValueError("give --out IMAGE.png, --exr IMAGE.exr and/or --annotated IMAGE.png")
    for opt, name, suffix in (("--out", args.out, ".png"), ("--exr", args.exr, ".exr"),
                              ("--annotated", args.annotated, ".png")):
        if name and Path(name).suffix.lower() != suffix:
            raise ValueError(f"{opt} {name!r}: expected a file name ending in {suffix}")
    scene = load_scene(args)
    t0 = time.perf_counter()
    ts = read(args.input, fields=scene.fields)
    load_s = time.perf_counter() - t0
    outputs = ((["png"] if args.out else []) + (["exr"] if args.exr else [])
               + (["png"] if args.annotated else []))
    check_budget(scene, ts.grid)  # before any work: samples, then the whole job's memory
    img = scene.image
    if (not args.annotated and not img["bbox"]
            and int(img["width"]) * int(img["height"]) > BANDED_ABOVE_PIXELS):
        return _run_banded(args, scene, ts, load_s)
    check_job_memory(scene, ts.grid, outputs=outputs)
    res = render(scene, ts)
    meta = {"volpipe:scene": scene.source or "", "volpipe:input": str(args.input)}
    side = sidecar_path(args.out or args.annotated, args.exr)
    if str(side) in (args.out, args.exr, args.annotated):
        raise ValueError(f"--out/--exr {str(side)!r}: the JSON sidecar takes that name; expected "
                         "an image name (.png, .exr)")
    finals = [p for p in (args.exr, args.out, args.annotated) if p] + [side]
    t0 = time.perf_counter()
    # PNG, EXR, the annotated copy and the sidecar appear together or not at all (the
    # sidecar last).
    with atomic_paths(*finals, keep_suffix=True) as tmps:
        paths = dict(zip(finals, tmps))
        if args.exr:
            write_exr(res, paths[args.exr], metadata=meta)
        if args.out:
            overlay = (bbox_overlay(res.grid, res.camera, scene.image["bbox_color"])
                       if scene.image["bbox"] else None)
            write_png(res, paths[args.out], metadata=meta, overlay=overlay)
        if args.annotated:
            from ..report.annotate import annotate_image, frame_label
            from .figure import figure_annotations
            ann = figure_annotations(scene)
            label = (frame_label(ann.label, run=ts.run, timestep=ts.timestep,
                                 time=getattr(ts, "time", None), scene=scene.name)
                     if ann.label else None)

            def annotated(px):
                if scene.image["bbox"]:
                    px = bbox_overlay(res.grid, res.camera, scene.image["bbox_color"])(px)
                return annotate_image(px, ann, camera=res.camera, grid=res.grid, label=label)
            write_png(res, paths[args.annotated], metadata=meta, overlay=annotated)
        write_s = time.perf_counter() - t0
        st = {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
              for k, v in res.stats.items() if isinstance(v, (int, float, str, type(None)))}
        record = {"volpipe": __version__, "scene": scene.source, "scene_hash": scene.hash(),
                  "input": str(args.input), "png": args.out, "exr": args.exr,
                  "annotated": args.annotated,
                  "image_metadata": dict(res.metadata, **meta),
                  "timings": {"load_s": load_s, "write_s": write_s,
                              "render_s": res.stats["render_s"],
                              "compile_s": res.stats["compile_s"]},
                  "stats": st}
        paths[side].write_text(json.dumps(record, indent=1, allow_nan=False,
                                          default=str) + "\n")
    st = res.stats
    if args.timings:
        print(f"load {load_s:.3f} s  compile/cache {st['compile_s']:.3f} s  "
              f"render {st['render_s']:.3f} s  write {write_s:.3f} s  "
              f"total {process_seconds():.3f} s", file=sys.stderr)
        print(f"{st['samples']} samples, {st['rays']} rays, "
              f"{st['samples_per_s'] / 1e6:.1f} Msamples/s, mode {st['mode']}, "
              f"{st['precision']}", file=sys.stderr)
    return 0
