"""``volpipe render SCENE.yaml INPUT --out image.png``: render one timestep with a scene."""
from __future__ import annotations

import sys
import time


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "render", help="render one timestep with a scene (PNG and/or EXR)",
        description="Ray-cast INPUT (any readable volume file or a volume-store entry) with the "
                    "scene SCENE.yaml. Only the fields the scene lists are read.")
    p.add_argument("scene", metavar="SCENE.yaml", help="scene file (see docs/renderer.md)")
    p.add_argument("input", metavar="INPUT", help="volume file or volume-store entry")
    p.add_argument("--out", metavar="IMAGE.png", default=None,
                   help="sRGB 8-bit PNG composited over the scene background")
    p.add_argument("--exr", metavar="IMAGE.exr", default=None,
                   help="linear float32 EXR: premultiplied RGBA + depth channel Z")
    p.add_argument("--annotated", metavar="IMAGE.png", default=None,
                   help="also write a copy of the PNG with the scene's annotations (run/timestep "
                        "label, scale bar, box outline; label and scale bar when the scene turns "
                        "none on); --out stays the plain render")
    p.add_argument("--set", metavar="KEY=VALUE", action="append", default=[], dest="overrides",
                   help="override a scene key, value parsed as YAML (repeatable), "
                        "e.g. --set render.step=0.25 --set camera.azimuth=45")
    p.add_argument("--timings", action="store_true",
                   help="print load, compile (or cache load) and render times separately")
    p.set_defaults(func=run)


def parse_overrides(items) -> dict:
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ValueError(f"--set {item!r}: expected KEY=VALUE, e.g. render.step=0.25")
        out[key.strip()] = value
    return out


def run(args) -> int:
    t_start = time.perf_counter()
    from ..io import read
    from ..io.images import write_exr, write_png
    from ..render import render
    from ..render.slices import bbox_overlay
    from ..scene import Scene
    if not args.out and not args.exr and not args.annotated:
        raise ValueError("give --out IMAGE.png, --exr IMAGE.exr and/or --annotated IMAGE.png")
    scene = Scene.from_yaml(args.scene)
    if args.overrides:
        scene = scene.with_overrides(parse_overrides(args.overrides))
    t0 = time.perf_counter()
    ts = read(args.input, fields=scene.fields)
    load_s = time.perf_counter() - t0
    res = render(scene, ts)
    meta = {"volpipe:scene": scene.source or "", "volpipe:input": str(args.input)}
    t0 = time.perf_counter()
    if args.exr:
        write_exr(res, args.exr, metadata=meta)
    if args.out:
        overlay = (bbox_overlay(res.grid, res.camera, scene.image["bbox_color"])
                   if scene.image["bbox"] else None)
        write_png(res, args.out, metadata=meta, overlay=overlay)
    if args.annotated:
        from .figure import figure_annotations
        from ..report.annotate import annotate_image, frame_label
        ann = figure_annotations(scene)
        label = (frame_label(ann.label, run=ts.run, timestep=ts.timestep,
                             time=getattr(ts, "time", None), scene=scene.name)
                 if ann.label else None)

        def annotated(px):
            if scene.image["bbox"]:
                px = bbox_overlay(res.grid, res.camera, scene.image["bbox_color"])(px)
            return annotate_image(px, ann, camera=res.camera, grid=res.grid, label=label)
        write_png(res, args.annotated, metadata=meta, overlay=annotated)
    write_s = time.perf_counter() - t0
    st = res.stats
    if args.timings:
        print(f"load {load_s:.3f} s  compile/cache {st['compile_s']:.3f} s  "
              f"render {st['render_s']:.3f} s  write {write_s:.3f} s  "
              f"total {time.perf_counter() - t_start:.3f} s", file=sys.stderr)
        print(f"{st['samples']} samples, {st['rays']} rays, "
              f"{st['samples_per_s'] / 1e6:.1f} Msamples/s, mode {st['mode']}, "
              f"{st['precision']}", file=sys.stderr)
    return 0
