"""Slow, obviously-correct NumPy references for the Numba kernels (float64 throughout).

One Python loop per ray; each step written the plain way. The sample model is
the one documented in ``volpipe/render/kernels/composite.py``.
"""
from __future__ import annotations

import math

import numpy as np

from volpipe.render.camera import Camera
from volpipe.render.transfer import LUT_SIZE

M32 = 0xFFFFFFFF


def hash32(x: int) -> int:
    """lowbias32 on Python ints."""
    x &= M32
    x ^= x >> 16
    x = (x * 0x7FEB352D) & M32
    x ^= x >> 15
    x = (x * 0x846CA68B) & M32
    x ^= x >> 16
    return x


def jitter_u(pixel: int, sub: int, seed: int) -> float:
    return hash32(hash32(seed) ^ hash32(pixel * 64 + sub)) / 4294967296.0


def chord(o, d, lo, hi):
    """Entry/exit [t0, t1] (t0 >= 0) of the ray o + t d through the box; None if missed."""
    t0, t1 = 0.0, math.inf
    for a in range(3):
        if d[a] == 0.0:
            if o[a] < lo[a] or o[a] > hi[a]:
                return None
            continue
        ta, tb = sorted(((lo[a] - o[a]) / d[a], (hi[a] - o[a]) / d[a]))
        t0, t1 = max(t0, ta), min(t1, tb)
    return (t0, t1) if t1 > t0 else None


def samples(t0, t1, step, u=0.0):
    """Sample positions s_k and segment lengths (the last one partial)."""
    j = 1.0 - u
    s = [t0]
    k = 1
    while True:
        nxt = t0 + (j + k - 1) * step
        if not nxt < t1:
            break
        s.append(nxt)
        k += 1
    s = np.array(s)
    ends = np.append(s[1:], t1)
    return s, ends - s


def interp_field(data, grid, p, interpolation="trilinear"):
    """Value of data[z, y, x] at world point p = (x, y, z), clamped to the box."""
    g = (np.asarray(p) - np.asarray(grid.origin)) / np.asarray(grid.spacing)
    dims = np.asarray(grid.dims)
    if interpolation == "nearest":
        i = np.clip(np.floor(g + 0.5).astype(int), 0, dims - 1)
        return float(data[i[2], i[1], i[0]])
    i0 = np.clip(np.floor(g).astype(int), 0, dims - 2)
    f = np.clip(g - i0, 0.0, 1.0)
    v = 0.0
    for dz in (0, 1):
        for dy in (0, 1):
            for dx in (0, 1):
                w = ((f[0] if dx else 1 - f[0]) * (f[1] if dy else 1 - f[1])
                     * (f[2] if dz else 1 - f[2]))
                v += w * float(data[i0[2] + dz, i0[1] + dy, i0[0] + dx])
    return v


def lut_lookup(tf, lut, v, col):
    """Linear interpolation of a baked LUT column at data value v (clamped coordinate)."""
    x = float(tf.coordinate(v))
    return float(np.interp(x * (LUT_SIZE - 1), np.arange(LUT_SIZE), lut[:, col]))


def classify(tfs, luts, vals, color_tfs, color_fields):
    """(sigma, transmittance of one full step, sigma-weighted colour sum) of the mix."""
    sig, tstep, rgb = 0.0, 1.0, np.zeros(3)
    for (name, tf), lut in zip(tfs.items(), luts):
        v = vals[name]
        if not np.isfinite(v):
            continue
        s = lut_lookup(tf, lut, v, 4)
        if s <= 0:
            continue
        tstep *= 1.0 - lut_lookup(tf, lut, v, 5)
        cv = vals[color_fields[name]]
        ctf = color_tfs[name]
        c = np.array([lut_lookup(ctf, lut, cv if np.isfinite(cv) else ctf.range[0], k)
                      for k in range(3)])
        sig += s
        rgb += s * c
    return sig, tstep, rgb


def render_naive(scene, timestep, *, order="front"):
    """Reference render: (rgba (H, W, 4), depth (H, W)) in float64.

    ``order="back"`` composites back-to-front (composite mode only), which must
    give the same image when early termination is disabled.
    """
    from volpipe.render.api import _color_tf, channel_luts
    grid = timestep.grid
    cam: Camera = scene.camera_for(grid)
    img, r = scene.image, scene.render
    W, H, ss = img["width"], img["height"], img["supersample"]
    tfs = scene.transfer_functions(grid)
    ctfs = {n: _color_tf(tf, scene.transfer[n], n) for n, tf in tfs.items()}
    step = r["step"] * grid.min_spacing
    luts = list(channel_luts(scene, tfs, step)[0])  # columns r, g, b, a, sigma, alpha_step
    cfields = {n: scene.transfer[n].get("color_field") or n for n in tfs}
    first = next(iter(tfs))
    lo = np.asarray(grid.origin, float)
    hi = lo + (np.asarray(grid.dims) - 1) * np.asarray(grid.spacing)
    et = r["early_termination"]
    mode = r["mode"]
    origins, dirs = cam.rays(W, H, supersample=ss)
    rgba = np.zeros((H, W, 4))
    depth = np.full((H, W), np.inf)
    used = set(tfs) | set(cfields.values())
    for i in range(H):
        for jc in range(W):
            for sidx in range(ss * ss):
                o, d = origins[i, jc, sidx], dirs[i, jc, sidx]
                out, dep = np.zeros(4), np.inf
                c = chord(o, d, lo, hi)
                if c is not None:
                    u = jitter_u(i * W + jc, sidx, r["seed"]) if r["jitter"] else 0.0
                    s, seg = samples(c[0], c[1], step, u)
                    vals = [{n: interp_field(timestep[n].data, grid, o + t * d, r["interpolation"])
                             for n in used} for t in s]
                    if mode == "composite":
                        full = [(k > 0 or u == 0.0) and k < len(s) - 1 for k in range(len(s))]
                        out, dep = _composite(tfs, luts, vals, ctfs, cfields, s, seg, full,
                                              et, order)
                    else:
                        out, dep = _project(mode, tfs[first], luts[0], ctfs[first], vals, first,
                                            s, seg, r, timestep, grid, o, d)
                rgba[i, jc] += out / (ss * ss)
                depth[i, jc] = min(depth[i, jc], dep)
    return rgba, depth


def _composite(tfs, luts, vals, ctfs, cfields, s, seg, full, et, order):
    """Full steps take the LUT's per-step opacity; partial ones 1 − exp(−σ Δs)."""
    alphas, colors = [], []
    for v, ds, fs in zip(vals, seg, full):
        sig, tstep, rgb = classify(tfs, luts, v, ctfs, cfields)
        if sig > 0:
            alphas.append(1.0 - tstep if fs else 1.0 - math.exp(-sig * ds))
            colors.append(rgb / sig)
        else:
            alphas.append(0.0)
            colors.append(np.zeros(3))
    dep = np.inf
    if order == "back":
        out = np.zeros(4)
        for a, c in zip(reversed(alphas), reversed(colors)):
            out[:3] = a * c + (1 - a) * out[:3]
            out[3] = a + (1 - a) * out[3]
        return out, dep
    T, C = 1.0, np.zeros(3)
    for k, (a, c) in enumerate(zip(alphas, colors)):
        if a == 0.0:
            continue
        C += T * a * c
        T *= 1 - a
        if dep == np.inf and 1 - T >= 0.5:
            dep = s[k]
        if et < 1 and 1 - T >= et:
            break
    return np.array([*C, 1 - T]), dep


def _project(mode, tf, lut, ctf, vals, name, s, seg, r, timestep, grid, o, d):
    v = np.array([x[name] for x in vals])
    fin = np.isfinite(v)
    if mode in ("mip", "minip"):
        if not fin.any():
            return np.zeros(4), np.inf
        vv = np.where(fin, v, -np.inf if mode == "mip" else np.inf)
        k = int(np.argmax(vv) if mode == "mip" else np.argmin(vv))
        best, t = v[k], s[k]
    elif mode == "average":
        if not fin.any():
            return np.zeros(4), np.inf
        best, t = float(np.sum(v[fin] * seg[fin]) / np.sum(seg[fin])), s[0]
    else:  # isosurface: first sign change, bisection to the crossing
        iso = r["isovalue"]
        best, t = None, np.inf
        for k in range(1, len(v)):
            if fin[k - 1] and fin[k] and ((v[k - 1] < iso) != (v[k] < iso)):
                a, b, low = s[k - 1], s[k], v[k - 1] < iso
                for _ in range(40):
                    m = 0.5 * (a + b)
                    fm = interp_field(timestep[name].data, grid, o + m * d, r["interpolation"])
                    a, b = (m, b) if (fm < iso) == low else (a, m)
                best, t = iso, 0.5 * (a + b)
                break
        if best is None:
            return np.zeros(4), np.inf
    alpha = 1.0 if mode == "isosurface" else lut_lookup(tf, lut, best, 3)
    col = np.array([lut_lookup(ctf, lut, best, k) for k in range(3)])
    return np.array([*(alpha * col), alpha]), t
