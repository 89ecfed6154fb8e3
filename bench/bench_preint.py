"""Speed–accuracy of pre-integrated transfer functions and adaptive steps (issue 16).

A sharp transfer function — a narrow Gaussian opacity peak (Levoy-like, 1-D) at the
water/air interface of v02 — on one synthetic timestep (yA31 id 24095,
``volpipe.synth.generate``), orbit camera azimuth 30 / elevation 25 / distance 3.2 radii,
float32, no jitter. Each row's image is compared with a converged reference (post, fine
step; its own convergence is the first row: the reference at twice its step) by
CIEDE2000 (``volpipe.metrics.compare``, p95) and FLIP; times are the median kernel time
(``stats['render_s']``) of ``--repeat`` renders after one warm-up.

    NUMBA_CACHE_DIR=.numba_cache .venv/bin/python bench/bench_preint.py --size 128 \\
        --image 256 --repeat 3 --markdown --json bench/results/preint.json
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import time

import volpipe
from volpipe.metrics import compare
from volpipe.synth import generate

ROWS = ([("post", "fixed", st) for st in (0.25, 0.5, 1.0, 2.0)]
        + [("preintegrated", "fixed", st) for st in (0.5, 1.0, 2.0, 4.0)]
        + [("post", "adaptive", st) for st in (0.25, 0.5)]
        + [("preintegrated", "adaptive", st) for st in (0.5, 1.0)])


def sharp_scene(image: int, *, center: float, width: float, height: float) -> volpipe.Scene:
    return volpipe.Scene.from_dict({
        "fields": ["v02"],
        "image": {"width": image, "height": image},
        "camera": {"azimuth": 30, "elevation": 25, "distance": 3.2},
        "render": {"precision": "float32"},
        "transfer": {"v02": {"range": [0.0, 1.0], "colormap": "volpipe:water",
                             "primitives": [{"type": "gaussian", "center": center,
                                             "width": width, "height": height}]}}})


def timed(scene, ts, repeat):
    res = volpipe.render(scene, ts)  # warm-up: compile or cache load, tables
    build_s = res.stats.get("preint_build_s", 0.0)
    times = [res.stats["render_s"]]
    for _ in range(repeat - 1):
        res = volpipe.render(scene, ts)
        times.append(res.stats["render_s"])
    res.stats["preint_build_s"] = build_s  # the first render's (later ones are cached)
    return res, statistics.median(times)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=128, help="volume points per axis")
    ap.add_argument("--image", type=int, default=256, help="image width = height")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--ref-step", type=float, default=0.05, help="reference step (post), voxels")
    ap.add_argument("--center", type=float, default=0.5)
    ap.add_argument("--width", type=float, default=0.02, help="peak width (v02 units)")
    ap.add_argument("--height", type=float, default=0.6, help="peak opacity per voxel")
    ap.add_argument("--markdown", action="store_true")
    ap.add_argument("--json", default=None)
    a = ap.parse_args(argv)
    ts = generate("yA31", 24095, resolution=a.size, fields=["v02"])
    base = sharp_scene(a.image, center=a.center, width=a.width, height=a.height)
    t = time.perf_counter()
    ref = volpipe.render(base.with_overrides({"render.step": a.ref_step}), ts)
    ref_s = time.perf_counter() - t
    half = volpipe.render(base.with_overrides({"render.step": 2 * a.ref_step}), ts)
    conv = compare(ref, half)
    rows = [{"integration": "post", "step_mode": "fixed", "step": 2 * a.ref_step,
             "role": "reference check", "delta_e2000_p95": conv["delta_e2000_p95"],
             "flip_mean": conv["flip_mean"], "render_ms": half.stats["render_s"] * 1e3}]
    for integ, mode, st in ROWS:
        sc = base.with_overrides({"render.step": st, "render.integration": integ,
                                  "render.step_mode": mode})
        res, med = timed(sc, ts, a.repeat)
        m = compare(ref, res)
        rows.append({"integration": integ, "step_mode": mode, "step": st,
                     "delta_e2000_p95": m["delta_e2000_p95"], "flip_mean": m["flip_mean"],
                     "render_ms": med * 1e3, "samples": res.stats["samples"],
                     "mean_step": res.stats.get("mean_step", st),
                     "preint_build_ms": res.stats.get("preint_build_s", 0.0) * 1e3,
                     "preint_bytes": res.stats.get("preint_bytes", 0)})
    meta = {"size": a.size, "image": a.image, "ref_step": a.ref_step, "ref_s": ref_s,
            "peak": {"center": a.center, "width": a.width, "height": a.height},
            "load": os.getloadavg(), "utc": time.strftime("%Y-%m-%d %H:%M:%S", time.gmtime())}
    if a.markdown:
        print(f"{a.size}³, {a.image}², reference post step {a.ref_step}, load "
              f"{meta['load'][0]:.1f}, {meta['utc']} UTC\n")
        print("| integration | step mode | step | mean step | ΔE00 p95 | FLIP | kernel ms | table ms |")
        print("|---|---|---|---|---|---|---|---|")
        for r in rows:
            print(f"| {r['integration']}{' (ref. check)' if r.get('role') else ''} | "
                  f"{r['step_mode']} | {r['step']:g} | {r.get('mean_step', r['step']):.2f} | "
                  f"{r['delta_e2000_p95']:.3f} | {r['flip_mean']:.4f} | {r['render_ms']:.0f} | "
                  f"{r.get('preint_build_ms', 0):.0f} |")
    else:
        for r in rows:
            print(r)
    if a.json:
        from volpipe.io._common import atomic_path
        with atomic_path(a.json) as tmp:
            with open(tmp, "w") as fh:
                json.dump({"meta": meta, "rows": rows}, fh, indent=1)


if __name__ == "__main__":
    main()
