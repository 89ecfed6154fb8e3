"""Renderer benchmark: volpipe's ray caster against VTK's on the same scene, from one run.

Renders a synthetic asteroid timestep (``volpipe.synth``, yA31 id 24095) at 128³
(and 300³ with ``--big``), 512×512, step 0.5 voxel, in composite (v02 water
transfer function) and MIP (tev), and prints per scene: ms per frame (median
of ``--repeat`` renders after a warm-up), volume samples per second, and the same
scene through pyvista/VTK with ``mapper='fixed_point'`` (CPU) and ``mapper='gpu'``
(EGL off-screen: a real GPU where there is one, Mesa llvmpipe otherwise) as
ratios ``VTK ms / volpipe ms`` (> 1: volpipe is faster).

Usage::

    NUMBA_CACHE_DIR=.numba_cache VTK_DEFAULT_OPENGL_WINDOW=vtkEGLRenderWindow \\
        .venv/bin/python bench/bench_render.py [--big] [--threads 2] [--repeat 5] [--no-vtk]

``--threads`` sets Numba's thread count (and VTK's fixed-point threads) for a
fair "N cores" comparison; pin the process too (``taskset -c 0,1``).
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time


os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")


def scenes(skip=True):
    from volpipe import Scene
    common = {"image": {"width": 512, "height": 512},
              "camera": {"azimuth": 30, "elevation": 25, "distance": 2.8}}
    comp = Scene.from_dict({**common, "fields": ["v02"],
                            "render": {"mode": "composite", "step": 0.5, "precision": "float32",
                                       "empty_space_skipping": skip},
                            "transfer": {"v02": {"range": [0.0, 1.0], "colormap": "viridis",
                                                 "opacity": [[0.0, 0.0], [0.1, 0.0],
                                                             [0.5, 0.02], [1.0, 0.05]]}}})
    mip = Scene.from_dict({**common, "fields": ["tev"],
                           "render": {"mode": "mip", "step": 0.5, "precision": "float32"},
                           "transfer": {"tev": {"range": [0.02, 0.7], "colormap": "inferno",
                                                "opacity": [[0.02, 1.0], [0.7, 1.0]]}}})
    out = {"composite v02": comp, "mip tev": mip}
    if skip:
        out["composite noskip"] = scenes(skip=False)["composite v02"]
        # issue 4's scene: three fields mixed, Levoy surface on v02, Phong (volpipe only:
        # VTK does not mix volumes per sample)
        from pathlib import Path
        shaded = Scene.from_yaml(Path(__file__).resolve().parents[1] / "configs" / "scenes"
                                 / "asteroid_shaded.yaml")
        out["shaded 3-field"] = shaded.with_overrides({"render.jitter": False})
        out["unshaded 3-field"] = shaded.with_overrides({"render.jitter": False,
                                                         "shading.model": "none"})
    return out


def bench_volpipe(scene, ts, repeat):
    import volpipe
    first = volpipe.render(scene, ts)
    times, res = [], first
    for _ in range(repeat):
        res = volpipe.render(scene, ts)
        times.append(res.stats["render_s"])
    ms = statistics.median(times) * 1e3
    nominal = res.stats["samples"] + res.stats["samples_skipped"]
    return {"ms": ms, "samples": res.stats["samples"], "skipped": res.stats["samples_skipped"],
            "samples_per_s": res.stats["samples"] / (ms / 1e3),
            "effective_samples_per_s": nominal / (ms / 1e3),
            "compile_s": first.stats["compile_s"]}


def bench_vtk(scene, ts, mapper, repeat):
    from volpipe.reference import reference_render
    try:
        ref = reference_render(scene, ts, mapper=mapper, repeats=repeat)
    except Exception as exc:  # report, do not hide: VTK may lack a GL context here
        return {"error": f"{type(exc).__name__}: {exc}"}
    m = ref.metadata
    return {"ms": m["render_ms_median"], "first_ms": m["first_render_ms"],
            "window": m.get("render_window")}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--big", action="store_true", help="also 300^3")
    ap.add_argument("--only-big", action="store_true", help="only 300^3")
    ap.add_argument("--threads", type=int, default=None, help="Numba/VTK threads")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--no-vtk", action="store_true", help="volpipe only")
    ap.add_argument("--json", default=None, help="also write the results as JSON here")
    args = ap.parse_args(argv)
    import numba
    from volpipe.synth import generate
    if args.threads:
        numba.set_num_threads(args.threads)
        try:
            import vtk
            vtk.vtkMultiThreader.SetGlobalMaximumNumberOfThreads(args.threads)
        except Exception:
            pass
    sizes = [300] if args.only_big else ([128, 300] if args.big else [128])
    rows = []
    print(f"volpipe bench: numba threads {numba.get_num_threads()}, cpus {os.cpu_count()}, "
          f"affinity {len(os.sched_getaffinity(0))}, load {os.getloadavg()[0]:.1f}")
    for n in sizes:
        t = time.perf_counter()
        ts = generate("yA31", 24095, resolution=n, fields=["v02", "v03", "tev"])
        gen_s = time.perf_counter() - t
        for name, sc in scenes().items():
            vp = bench_volpipe(sc, ts, args.repeat)
            row = {"size": n, "scene": name, "volpipe": vp}
            if not args.no_vtk and "noskip" not in name and "3-field" not in name:
                for mapper in ("fixed_point", "gpu"):
                    row[mapper] = bench_vtk(sc, ts, mapper, args.repeat)
            rows.append(row)
            line = (f"{n}^3 {name:14s} volpipe {vp['ms']:8.1f} ms  "
                    f"{vp['effective_samples_per_s'] / 1e6:7.1f} M eff. samples/s  "
                    f"({vp['samples'] / 1e6:.1f} M taken, {vp['skipped'] / 1e6:.1f} M skipped)")
            for mapper in ("fixed_point", "gpu"):
                r = row.get(mapper)
                if r is None:
                    continue
                if "error" in r:
                    line += f"  | {mapper}: {r['error'][:60]}"
                else:
                    line += f"  | {mapper} {r['ms']:8.1f} ms (x{r['ms'] / vp['ms']:.2f})"
            print(line, flush=True)
        print(f"  ({n}^3 generated in {gen_s:.1f} s)")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
