"""Slow, obviously-correct NumPy/Python references for the shading, 2-D transfer
function, mixing and macrocell code (compared against the Numba versions)."""
from __future__ import annotations

import math

import numpy as np


def gradient(f, spacing):
    """(∂f/∂x, ∂f/∂y, ∂f/∂z) by numpy.gradient (first-order one-sided borders)."""
    dx, dy, dz = spacing
    f = np.asarray(f, dtype=np.float64)
    parts = []
    for axis, h in ((2, dx), (1, dy), (0, dz)):
        if f.shape[axis] == 1:
            parts.append(np.zeros_like(f))
        else:
            parts.append(np.gradient(f, h, axis=axis, edge_order=1))
    return np.stack(parts)


def phong(c, g, d, *, ka=0.1, kd=0.7, ks=0.2, p=10.0, light=None, model="phong", two_sided=True):
    """Shaded straight colour with explicit vectors (the docstring formula of shading.py)."""
    c = np.asarray(c, dtype=np.float64)
    g = np.asarray(g, dtype=np.float64)
    d = np.asarray(d, dtype=np.float64)
    if model == "none" or np.linalg.norm(g) == 0:
        return c.copy()
    n = g / np.linalg.norm(g)
    v = -d
    if two_sided:
        if n @ v < 0:
            n = -n
    else:
        n = -n
    l = v if light is None else -np.asarray(light, float) / np.linalg.norm(light)
    ndl = n @ l
    diff = max(0.0, ndl)
    if ndl <= 0:
        spec = 0.0
    elif model == "phong":
        r = 2 * ndl * n - l
        spec = max(0.0, r @ v) ** p
    else:
        h = l + v
        spec = 0.0 if np.linalg.norm(h) == 0 else max(0.0, n @ (h / np.linalg.norm(h))) ** p
    return c * (ka + kd * diff) + ks * spec


def levoy(f, gm, fv, r, av):
    """Levoy 1988 eq. 3, transcribed."""
    if gm == 0:
        return av if f == fv else 0.0
    if abs(fv - f) <= r * gm:
        return av * (1 - abs(fv - f) / (r * gm))
    return 0.0


def triangle(f, gm, v0, w, gtop, aw, gmin=0.0, gmax=None, falloff=0.0):
    """Kniss triangle widget opacity, transcribed."""
    gmax = gtop if gmax is None else gmax
    if gm < gmin or gm > gmax:
        return 0.0
    hw = w * gm / gtop
    if hw == 0:
        return aw if f == v0 else 0.0
    u = abs(f - v0) / hw
    if u > 1:
        return 0.0
    if u <= 1 - falloff:
        return aw
    return aw * (1 - u) / falloff


def combine(rgbas):
    """Several media (straight rgb, opacity) → one, by summed extinction."""
    taus, cols, opaque = [], [], []
    for r, g, b, a in rgbas:
        if a >= 1:
            opaque.append((r, g, b))
        elif a > 0:
            taus.append(-math.log(1 - a))
            cols.append((r, g, b))
    if opaque:
        return (*np.mean(opaque, axis=0), 1.0)
    if not taus:
        return (0.0, 0.0, 0.0, 0.0)
    t = np.array(taus)
    c = (t[:, None] * np.array(cols)).sum(0) / t.sum()
    return (*c, 1 - math.exp(-t.sum()))


def trilinear(data, ix, iy, iz):
    """Trilinear value at continuous index (x, y, z), the renderer's clamping."""
    nz, ny, nx = data.shape

    def ax(g, n):
        i = min(max(int(math.floor(g)), 0), n - 2) if n > 1 else 0
        t = min(max(g - i, 0.0), 1.0) if n > 1 else 0.0
        return i, t

    x0, tx = ax(ix, nx)
    y0, ty = ax(iy, ny)
    z0, tz = ax(iz, nz)
    x1, y1, z1 = min(x0 + 1, nx - 1), min(y0 + 1, ny - 1), min(z0 + 1, nz - 1)
    c = data.astype(np.float64)
    c00 = c[z0, y0, x0] * (1 - tx) + c[z0, y0, x1] * tx
    c01 = c[z0, y1, x0] * (1 - tx) + c[z0, y1, x1] * tx
    c10 = c[z1, y0, x0] * (1 - tx) + c[z1, y0, x1] * tx
    c11 = c[z1, y1, x0] * (1 - tx) + c[z1, y1, x1] * tx
    c0 = c00 * (1 - ty) + c01 * ty
    c1 = c10 * (1 - ty) + c11 * ty
    return c0 * (1 - tz) + c1 * tz


def lut_opacity(table, v, lo, hi):
    """Linear LUT over [lo, hi] (entries at equal steps), clamped outside."""
    n = len(table)
    x = min(max((v - lo) / (hi - lo) * (n - 1), 0.0), n - 1.0)
    i = min(int(x), n - 2)
    t = x - i
    return table[i] * (1 - t) + table[i + 1] * t


# --------------------------------------------------------------------------- full renders

def lighting(g, d, sh):
    """(m, s) of the shading rule for gradient g and ray direction d (Shading sh)."""
    if sh.model == "none":
        return 1.0, 0.0
    g = np.asarray(g, float)
    gn = np.linalg.norm(g)
    if not gn > sh.min_gradient or gn == 0:
        return 1.0, 0.0
    light = None if sh.light == "headlight" else sh.light
    white = phong(np.ones(3), g, d, ka=sh.ambient, kd=sh.diffuse, ks=sh.specular, p=sh.shininess,
                  light=light, model=sh.model, two_sided=sh.two_sided)
    black = phong(np.zeros(3), g, d, ka=sh.ambient, kd=sh.diffuse, ks=sh.specular,
                  p=sh.shininess, light=light, model=sh.model, two_sided=sh.two_sided)
    return float(white[0] - black[0]), float(black[0])


def tf2d_naive(tf2d, f, gm):
    """(rgb, a) of a field's 2-D primitives, transcribed rules, combined as media."""
    parts = [(*s.color, levoy(f, gm, s.value, s.radius, s.opacity)) for s in tf2d.levoy]
    parts += [(*t.color, triangle(f, gm, t.value, t.width, t.gradient, t.opacity,
                                  t.gradient_range[0], t.gradient_range[1], t.falloff))
              for t in tf2d.triangles]
    r, g, b, a = combine(parts)
    return np.array([r, g, b]), a


def render_naive_shaded(scene, timestep):
    """Reference composite / isosurface render with shading and 2-D primitives, float64.

    Mirrors the sample model of ``tests/naive.py`` (chord, samples, full-step opacity from
    the LUT's alpha_step column, partial segments through sigma) and adds, per channel,
    the exact 2-D primitives (extinction added to the channel's) and the illumination of
    its colour by the trilinearly sampled gradient of its opacity field.
    """
    import naive
    from volpipe.render.api import _color_tf, channel_luts
    from volpipe.render.shading import Shading
    from volpipe.render.transfer import LUT_SIZE, SIGMA_MAX
    from volpipe.render.transfer2d import scene_tf2d

    grid = timestep.grid
    cam = scene.camera_for(grid)
    img, r = scene.image, scene.render
    W, H, ss = img["width"], img["height"], img["supersample"]
    tfs = scene.transfer_functions(grid)
    names = list(tfs)
    ctfs = {n: _color_tf(tf, scene.transfer[n], n) for n, tf in tfs.items()}
    step = r["step"] * grid.min_spacing
    luts, _, _, _ = channel_luts(scene, tfs, step)
    sh = Shading.from_config(scene.to_dict().get("shading"))
    t2 = scene_tf2d(scene, grid)
    weights = {n: scene.transfer[n].get("weight", 1.0) for n in names}
    cfields = {n: scene.transfer[n].get("color_field") or n for n in names}
    need_g = {n for n in names if sh.enabled or t2[n]}
    grads = {n: gradient(timestep[n].data, grid.spacing) for n in need_g}
    lo = np.asarray(grid.origin, float)
    hi = lo + (np.asarray(grid.dims) - 1) * np.asarray(grid.spacing)
    et, mode, interp = r["early_termination"], r["mode"], r["interpolation"]
    origins, dirs = cam.rays(W, H, supersample=ss)
    rgba = np.zeros((H, W, 4))
    used = set(names) | set(cfields.values())

    def at(arr, p):
        return naive.interp_field(arr, grid, p, interp)

    for i in range(H):
        for jc in range(W):
            for sidx in range(ss * ss):
                o, d = origins[i, jc, sidx], dirs[i, jc, sidx]
                c = naive.chord(o, d, lo, hi)
                out = np.zeros(4)
                if c is not None and mode == "isosurface":
                    out = _iso_naive(scene, timestep, tfs, ctfs, luts, grads, sh, c, o, d, step, at)
                elif c is not None:
                    u = naive.jitter_u(i * W + jc, sidx, r["seed"]) if r["jitter"] else 0.0
                    s, seg = naive.samples(c[0], c[1], step, u)
                    T, C = 1.0, np.zeros(3)
                    for k, (t, ds) in enumerate(zip(s, seg)):
                        p = o + t * d
                        vals = {n: at(timestep[n].data, p) for n in used}
                        full = (k > 0 or u == 0.0) and k + 1 < len(s)
                        sig, tstep, rgb = 0.0, 1.0, np.zeros(3)
                        for ci, n in enumerate(names):
                            v = vals[n]
                            if not np.isfinite(v):
                                continue
                            s1 = naive.lut_lookup(tfs[n], luts[ci], v, 4)
                            if s1 > 0 and full:
                                tstep *= 1 - naive.lut_lookup(tfs[n], luts[ci], v, 5)
                            cv = vals[cfields[n]]
                            ctf = ctfs[n]
                            col = np.array([naive.lut_lookup(ctf, luts[ci], cv if np.isfinite(cv)
                                                             else ctf.range[0], q) for q in range(3)])
                            g = [at(grads[n][q], p) for q in range(3)] if n in grads else None
                            sc = s1 if s1 > 0 else 0.0
                            if t2[n]:
                                c2, a2 = tf2d_naive(t2[n], v, float(np.linalg.norm(g)))
                                if a2 > 0:
                                    s2 = weights[n] * min(-math.log1p(-a2) / tfs[n].opacity_unit
                                                          if a2 < 1 else math.inf, SIGMA_MAX)
                                    if s2 > 0:
                                        col = (sc * col + s2 * c2) / (sc + s2)
                                        sc += s2
                                        if full:
                                            tstep *= math.exp(-s2 * step)
                            if not sc > 0:
                                continue
                            if sh.enabled:
                                m, sp = lighting(g, d, sh)
                                col = col * m + sp
                            sig += sc
                            rgb += sc * col
                        if sig > 0:
                            a = 1 - tstep if full else -math.expm1(-sig * ds)
                            C += T * a * rgb / sig
                            T *= 1 - a
                            if et < 1 and 1 - T >= et:
                                break
                    out = np.array([*C, 1 - T])
                rgba[i, jc] += out / (ss * ss)
    return rgba


def _iso_naive(scene, timestep, tfs, ctfs, luts, grads, sh, c, o, d, step, at):
    import naive
    r = scene.render
    name = next(iter(tfs))
    iso = r["isovalue"]
    s, _ = naive.samples(c[0], c[1], step, 0.0)
    v = [at(timestep[name].data, o + t * d) for t in s]
    for k in range(1, len(v)):
        if np.isfinite(v[k - 1]) and np.isfinite(v[k]) and ((v[k - 1] < iso) != (v[k] < iso)):
            a, b, low = s[k - 1], s[k], v[k - 1] < iso
            for _ in range(40):
                m = 0.5 * (a + b)
                fm = at(timestep[name].data, o + m * d)
                a, b = (m, b) if (fm < iso) == low else (a, m)
            t = 0.5 * (a + b)
            col = np.array([naive.lut_lookup(ctfs[name], luts[0], iso, q) for q in range(3)])
            if sh.enabled and name in grads:
                g = [at(grads[name][q], o + t * d) for q in range(3)]
                m_, sp = lighting(g, d, sh)
                col = col * m_ + sp
            return np.array([*col, 1.0])
    return np.zeros(4)
