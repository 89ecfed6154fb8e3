"""Renderer benchmark: volpipe's ray caster against VTK's on the same scene, from one run.

Renders a synthetic asteroid timestep (``volpipe.synth.generate``, yA31 id 24095) at
128³ and/or 300³, 512² and/or 1024² pixels, step 0.5 voxel, float32, and prints per
scene: ms per frame (median of ``--repeat`` renders after a warm-up render), samples
taken and saved by empty-space skipping, volume samples per second (taken, and
"effective" = (taken + skipped) / time), and the same scene through pyvista/VTK with
``mapper='fixed_point'`` (CPU) and ``mapper='gpu'`` (EGL off-screen: a real GPU where
there is one, Mesa llvmpipe otherwise), timed in the same run, as ratios
``VTK ms / volpipe ms`` (> 1: volpipe is faster).

Scenes (``--scenes``, comma-separated keys):

* ``composite``  v02 water transfer function, empty-space skipping on;
* ``noskip``     the same with skipping off (volpipe only: shows what skipping saves);
* ``mip``        MIP of tev;
* ``shaded``     issue 4's three fields v02 / v03 / tev mixed per sample, Levoy surface
                 on v02, Phong headlight (``configs/scenes/asteroid_shaded.yaml``, jitter
                 off). VTK cannot mix media per sample nor do Levoy's 2-D opacity: its
                 figure is three separately shaded vtkVolumes (a cost reference only);
* ``unshaded``   the same three fields, ``shading.model: none``.

Usage (a quick run takes about a minute; the full matrix several)::

    NUMBA_CACHE_DIR=.numba_cache VTK_DEFAULT_OPENGL_WINDOW=vtkEGLRenderWindow \\
        .venv/bin/python bench/bench_render.py --sizes 128,300 --images 512,1024 \\
        --scenes composite,noskip,mip,shaded,unshaded --repeat 3 [--mappers fixed_point,gpu]
        [--no-vtk] [--threads 2] [--json out.json] [--markdown]

``--threads`` sets Numba's thread count (and VTK's) for a fair "N cores" comparison;
pin the process too (``taskset -c 0,1``). The load average is printed before and
after: on a shared machine absolute times follow the load, the same-run ratios less so.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")

SCENE_KEYS = ("composite", "noskip", "mip", "shaded", "unshaded")
MAPPERS = ("fixed_point", "gpu")
NO_VTK = {"noskip"}  # volpipe-only rows (the VTK casters have their own fixed skipping)


def scenes(keys=SCENE_KEYS, *, size=512):
    """``{key: Scene}`` for the requested keys at ``size``² pixels."""
    from volpipe import Scene
    common = {"image": {"width": size, "height": size},
              "camera": {"azimuth": 30, "elevation": 25, "distance": 2.8}}
    water = {"v02": {"range": [0.0, 1.0], "colormap": "viridis",
                     "opacity": [[0.0, 0.0], [0.1, 0.0], [0.5, 0.02], [1.0, 0.05]]}}
    out = {}
    for key in keys:
        if key in ("composite", "noskip"):
            out[key] = Scene.from_dict({**common, "fields": ["v02"], "transfer": water,
                                        "render": {"mode": "composite", "step": 0.5,
                                                   "precision": "float32",
                                                   "empty_space_skipping": key == "composite"}})
        elif key == "mip":
            out[key] = Scene.from_dict({**common, "fields": ["tev"],
                                        "render": {"mode": "mip", "step": 0.5, "precision": "float32"},
                                        "transfer": {"tev": {"range": [0.02, 0.7], "colormap": "inferno",
                                                             "opacity": [[0.02, 1.0], [0.7, 1.0]]}}})
        elif key in ("shaded", "unshaded"):
            shaded = Scene.from_yaml(Path(__file__).resolve().parents[1] / "configs" / "scenes"
                                     / "asteroid_shaded.yaml")
            ov = {"render.jitter": False, "image.width": size, "image.height": size}
            if key == "unshaded":
                ov["shading.model"] = "none"
            out[key] = shaded.with_overrides(ov)
        else:
            raise ValueError(f"--scenes: got {key!r}, expected some of {list(SCENE_KEYS)}")
    return out


def bench_volpipe(scene, ts, repeat):
    import volpipe
    first = volpipe.render(scene, ts)  # warm-up: kernel cache load, gradients, macrocells
    times, res = [], first
    for _ in range(repeat):
        res = volpipe.render(scene, ts)
        times.append(res.stats["render_s"])
    ms = statistics.median(times) * 1e3
    nominal = res.stats["samples"] + res.stats["samples_skipped"]
    return {"ms": ms, "samples": res.stats["samples"], "skipped": res.stats["samples_skipped"],
            "samples_per_s": res.stats["samples"] / (ms / 1e3),
            "effective_samples_per_s": nominal / (ms / 1e3),
            "compile_s": first.stats["compile_s"], "gradient_s": first.stats["gradient_s"],
            "skip_build_s": first.stats["skip_build_s"]}


def bench_vtk(scene, ts, mapper, repeat):
    from volpipe.reference import reference_render
    try:
        ref = reference_render(scene, ts, mapper=mapper, repeats=repeat)
    except Exception as exc:  # report, do not hide: VTK may lack a GL context here
        return {"error": f"{type(exc).__name__}: {exc}"}
    m = ref.metadata
    return {"ms": m["render_ms_median"], "first_ms": m["first_render_ms"],
            "window": m.get("render_window")}


def _list(text, conv=str):
    return [conv(x) for x in text.split(",") if x.strip()]


def markdown(rows, mappers) -> str:
    cols = ["volume, image", "scene", "volpipe ms", "samples taken", "skipped", "samples/s",
            "effective samples/s"] + [f"{m} ms (ratio)" for m in mappers]
    head = "| " + " | ".join(cols) + " |"
    lines = [head, "|" + "---|" * (7 + len(mappers))]
    for r in rows:
        vp = r["volpipe"]
        cells = [f"{r['size']}³, {r['image']}²", r["scene"], f"{vp['ms']:.0f}",
                 f"{vp['samples'] / 1e6:.1f} M", f"{vp['skipped'] / 1e6:.1f} M",
                 f"{vp['samples_per_s'] / 1e6:.0f} M", f"{vp['effective_samples_per_s'] / 1e6:.0f} M"]
        for m in mappers:
            v = r.get(m)
            if v is None:
                cells.append("")
            elif "error" in v:
                cells.append("error")
            else:
                cells.append(f"{v['ms']:.0f} (×{v['ms'] / vp['ms']:.2f})")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="128", help="volume sizes, comma-separated (128,300)")
    ap.add_argument("--images", default="512", help="image sizes, comma-separated (512,1024)")
    ap.add_argument("--scenes", default=",".join(SCENE_KEYS),
                    help=f"scene keys, comma-separated ({','.join(SCENE_KEYS)})")
    ap.add_argument("--mappers", default=",".join(MAPPERS), help="VTK mappers (fixed_point,gpu)")
    ap.add_argument("--big", action="store_true", help="same as --sizes 128,300")
    ap.add_argument("--only-big", action="store_true", help="same as --sizes 300")
    ap.add_argument("--threads", type=int, default=None, help="Numba/VTK threads")
    ap.add_argument("--repeat", type=int, default=5, help="timed renders per row (median)")
    ap.add_argument("--no-vtk", action="store_true", help="volpipe only")
    ap.add_argument("--json", default=None, help="also write the results as JSON here")
    ap.add_argument("--markdown", action="store_true", help="print a Markdown table at the end")
    args = ap.parse_args(argv)
    sizes = _list(args.sizes, int)
    if args.big:
        sizes = [128, 300]
    if args.only_big:
        sizes = [300]
    images = _list(args.images, int)
    keys = _list(args.scenes)
    mappers = [] if args.no_vtk else _list(args.mappers)
    for m in mappers:
        if m not in MAPPERS:
            ap.error(f"--mappers: got {m!r}, expected some of {list(MAPPERS)}")
    try:
        scenes(keys)  # validates the keys before any long work
    except ValueError as exc:
        ap.error(str(exc))
    import numba
    from volpipe.synth import generate
    if args.threads:
        numba.set_num_threads(args.threads)
        try:
            import vtk
            vtk.vtkMultiThreader.SetGlobalMaximumNumberOfThreads(args.threads)
        except Exception:
            pass
    rows = []
    load0 = os.getloadavg()
    print(f"volpipe bench: numba threads {numba.get_num_threads()}, cpus {os.cpu_count()}, "
          f"affinity {len(os.sched_getaffinity(0))}, load {load0[0]:.2f} {load0[1]:.2f} "
          f"{load0[2]:.2f}", flush=True)
    for n in sizes:
        t = time.perf_counter()
        ts = generate("yA31", 24095, resolution=n, fields=["v02", "v03", "tev"])
        print(f"  ({n}^3 generated in {time.perf_counter() - t:.1f} s)", flush=True)
        for px in images:
            for key, sc in scenes(keys, size=px).items():
                vp = bench_volpipe(sc, ts, args.repeat)
                row = {"size": n, "image": px, "scene": key, "volpipe": vp,
                       "load": os.getloadavg()[0]}
                if key not in NO_VTK:
                    for mapper in mappers:
                        row[mapper] = bench_vtk(sc, ts, mapper, args.repeat)
                rows.append(row)
                line = (f"{n}^3 {px}^2 {key:9s} volpipe {vp['ms']:8.1f} ms "
                        f"{vp['samples_per_s'] / 1e6:6.1f} M samples/s "
                        f"{vp['effective_samples_per_s'] / 1e6:6.1f} M eff. "
                        f"({vp['samples'] / 1e6:.1f} M taken, {vp['skipped'] / 1e6:.1f} M skipped)")
                for mapper in mappers:
                    r = row.get(mapper)
                    if r is None:
                        continue
                    if "error" in r:
                        line += f"  | {mapper}: {r['error'][:60]}"
                    else:
                        line += f"  | {mapper} {r['ms']:8.1f} ms (x{r['ms'] / vp['ms']:.2f})"
                print(line + f"  [load {row['load']:.1f}]", flush=True)
    load1 = os.getloadavg()
    print(f"load at the end {load1[0]:.2f} {load1[1]:.2f} {load1[2]:.2f}")
    if args.markdown:
        print(markdown(rows, mappers))
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"load_start": load0, "load_end": load1, "rows": rows}, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
