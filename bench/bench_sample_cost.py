"""Per-sample cost of the one-field composite loop, taken apart (a kernel timing harness).

Marches straight rays through one synthetic field (``volpipe.synth.generate``, v02) with the
renderer's own device functions (``volpipe.render.kernels``: ``sample``, ``lut_pos``,
``lut_index``, ``step_alpha``, ``lerp``, ``over_mix``), no skipping, no early termination, in
three loops that add one stage at a time:

* ``sample``: the trilinear stencil and interpolation only (a running maximum keeps it alive);
* ``composite``: ``sample`` plus front-to-back compositing of a value-proportional opacity
  (no transfer-function look-up);
* ``classify``: the real one-field loop: LUT coordinate, entry, opacity of the step, three
  colour lerps and compositing (``composite.run_samples`` with
  ``march_composite.classify_one``, without the skipping driver).

Figures are trilinear samples per second of one thread's CPU time (``time.process_time``, the
best of ``--repeat``), so they hold on a loaded machine better than wall time; the difference
between two rows is what that stage costs. Usage::

    .venv/bin/python bench/bench_sample_cost.py [--size 128] [--rays 20000] [--repeat 5]
"""
from __future__ import annotations

import argparse
import time

import numpy as np
from numba import njit

from volpipe.render.kernels.classify import L_B, L_G, L_R, lerp, lut_index, lut_pos
from volpipe.render.kernels.composite import over_mix, step_alpha, u_at
from volpipe.render.kernels.inputs import MarchVolume
from volpipe.render.kernels.sampling import FASTMATH, sample


@njit(fastmath=FASTMATH, error_model="numpy")
def _origin(r, n):
    # ray r's entry point: a 100 × 100 lattice over the x-y face, at z = 0.5
    return (np.float32(1.0 + (r % 100) * (n - 3) / 100.0),
            np.float32(1.0 + (r // 100 % 100) * (n - 3) / 100.0), np.float32(0.5))


@njit(fastmath=FASTMATH, error_model="numpy")
def loop_sample(vol, lut, lo, inv, nr, step, dx, dy, dz, length):
    best = np.float32(-1e30)
    count = 0
    for r in range(nr):
        gx, gy, gz = _origin(r, vol.nx)
        u = step - step
        k = 0
        while u < length:
            v = sample(vol, 0, gx + u * dx, gy + u * dy, gz + u * dz, False)
            if v > best:
                best = v
            k += 1
            count += 1
            u = np.float32(k) * step
    return np.float64(best), count


@njit(fastmath=FASTMATH, error_model="numpy")
def loop_composite(vol, lut, lo, inv, nr, step, dx, dy, dz, length):
    acc = 0.0
    count = 0
    j = np.float32(1.0)
    for r in range(nr):
        gx, gy, gz = _origin(r, vol.nx)
        u = step - step
        k = 0
        T, A, cr, cg, cb = 1.0, 0.0, 0.0, 0.0, 0.0
        while u < length:
            u_next = u_at(k + 1, j, step)
            v = sample(vol, 0, gx + u * dx, gy + u * dy, gz + u * dz, False)
            T, A, cr, cg, cb = over_mix(T, A, cr, cg, cb, np.float32(0.01) * v, 1.0, v, v, v)
            k += 1
            count += 1
            u = u_next
        acc += cr + cg + cb + A
    return acc, count


@njit(fastmath=FASTMATH, error_model="numpy")
def loop_classify(vol, lut, lo, inv, nr, step, dx, dy, dz, length):
    acc = 0.0
    count = 0
    n = lut.shape[0]
    j = np.float32(1.0)
    for r in range(nr):
        gx, gy, gz = _origin(r, vol.nx)
        u = step - step
        k = 0
        T, A, cr, cg, cb = 1.0, 0.0, 0.0, 0.0, 0.0
        depth_u = np.float32(-1.0)
        while u < length:
            u_next = u_at(k + 1, j, step)
            v = sample(vol, 0, gx + u * dx, gy + u * dy, gz + u * dz, False)
            p = lut_pos(v, lo, inv, False, n)
            if p >= 0:
                li, lf = lut_index(p, n, step)
                full = (k > 0 or j == np.float32(1.0)) and u_next < length
                alpha = step_alpha(lut, li, lf, full, u, u_next, length)
                T, A, cr, cg, cb = over_mix(T, A, cr, cg, cb, alpha, 1.0, lerp(lut, li, lf, L_R),
                                            lerp(lut, li, lf, L_G), lerp(lut, li, lf, L_B))
                if depth_u < 0 and A >= 0.5:
                    depth_u = u
            k += 1
            count += 1
            u = u_next
        acc += cr + cg + cb + A + depth_u
    return acc, count


LOOPS = {"sample": loop_sample, "composite": loop_composite, "classify": loop_classify}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--size", type=int, default=128)
    ap.add_argument("--rays", type=int, default=20000)
    ap.add_argument("--repeat", type=int, default=5)
    a = ap.parse_args(argv)
    from volpipe.render.transfer import LUT_SIZE
    from volpipe.synth import generate
    from volpipe.render.api import prepare
    from volpipe import Scene
    ts = generate("yA31", 24095, resolution=a.size, fields=["v02"])
    n = a.size
    d = np.ascontiguousarray(ts["v02"].data, dtype=np.float32).reshape(-1)
    nx, ny, nz = ts.grid.dims
    vol = MarchVolume(d, 1, nx, ny, nz, (0.0, 0.0, 0.0), (nx - 1.0, ny - 1.0, nz - 1.0),
                      (1.0, 1.0, 1.0), True)
    # the water transfer function of bench/scenes.py's dense class, as the renderer bakes it
    scene = Scene.from_dict({"fields": ["v02"], "render": {"step": 0.5, "jitter": False},
                             "transfer": {"v02": {"range": [0, 1.0157], "colormap": "volpipe:water",
                                                  "opacity": [[0, 0], [0.05, 0.02], [1, 0.08]]}}})
    prep = prepare(scene, ts)
    lut = np.ascontiguousarray(prep.chans.lut[0])
    lo, inv = float(prep.chans.norm[0, 0]), float(prep.chans.norm[0, 1])
    step = np.float32(0.5)
    length = np.float32(nz - 2.0)
    print(f"{n}³ v02, LUT {lut.shape[0]} entries (LUT_SIZE {LUT_SIZE}), step 0.5 voxel, "
          f"{a.rays} rays, CPU time of one thread, best of {a.repeat}")
    for dname, direction in (("axis", (0.0, 0.0, 1.0)), ("oblique", (0.3, 0.2, 0.93))):
        dx, dy, dz = (np.float32(x) for x in direction)
        for name, fn in LOOPS.items():
            fn(vol, lut, lo, inv, 10, step, dx, dy, dz, length)  # compile
            best = np.inf
            for _ in range(a.repeat):
                t = time.process_time()
                _, count = fn(vol, lut, lo, inv, a.rays, step, dx, dy, dz, length)
                best = min(best, time.process_time() - t)
            print(f"  {dname:8s} {name:10s} {count / best / 1e6:7.1f} M samples/s/thread "
                  f"({best / count * 1e9:5.1f} ns a sample)", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
