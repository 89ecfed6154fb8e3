"""Composite march of one field through one channel (the common scene): colour by
the field's own LUT coordinate, no 2-D primitives, shaded or not.

The samples between two macrocell look-ups run in one tight loop
(:func:`_run_plain` / :func:`_run_shaded`) whose per-channel tests and LUT row are
hoisted; the classification and compositing are the general march's
(:mod:`.march_mix`) for one medium, without its division.
"""
from __future__ import annotations

import numpy as np
from numba import njit
from numba.extending import overload

from ..shading import lighting_terms
from .classify import L_ASTEP, L_B, L_G, L_R, L_SIGMA, lerp, lut_index, lut_pos
from .composite import over1, partial_alpha, skip_empty, u_at
from .inputs import CompositeOneShaded
from .sampling import FASTMATH, ft, sample, sample4


@njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def ray_frame(vol, ray, ox, oy, oz, dx, dy, dz, t0, t1, h):
    """Per-ray set-up in float64, returned in the working precision: the grid index of
    the chord's entry point, the ray direction in index units per world length, the
    chord length L and the jitter offset j = 1 - h (see :mod:`.composite`)."""
    step = ray.step
    gex = ft((ox + t0 * dx - vol.box_lo[0]) * vol.inv_sp[0], step)
    gey = ft((oy + t0 * dy - vol.box_lo[1]) * vol.inv_sp[1], step)
    gez = ft((oz + t0 * dz - vol.box_lo[2]) * vol.inv_sp[2], step)
    gdx = ft(dx * vol.inv_sp[0], step)
    gdy = ft(dy * vol.inv_sp[1], step)
    gdz = ft(dz * vol.inv_sp[2], step)
    return gex, gey, gez, gdx, gdy, gdz, ft(t1 - t0, step), ft(1.0 - h, step)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def _run_plain(vol, lut, lo, inv, uselog, nearest, shade, dx, dy, dz, gex, gey, gez, gdx, gdy,
               gdz, L, j, step, et, k, u, lim, T, A, cr, cg, cb, depth_u):
    """Samples k, k+1, … at u, … until u >= lim (at least one) or early termination;
    returns k, u, T, A, cr, cg, cb, depth_u, samples taken, terminated."""
    n = lut.shape[0]
    one = ft(1.0, step)
    half = np.float64(0.5)
    ns = 0
    while True:
        u_next = u_at(k + 1, j, step)
        ns += 1
        v = sample(vol, 0, gex + u * gdx, gey + u * gdy, gez + u * gdz, nearest)
        p = lut_pos(v, lo, inv, uselog, n)
        if p >= 0:
            li, lf = lut_index(p, n, step)
            if (k > 0 or j == one) and u_next < L:  # full step: baked opacity
                alpha = lerp(lut, li, lf, L_ASTEP)
            else:
                alpha = partial_alpha(lerp(lut, li, lf, L_SIGMA), min(u_next, L) - u)
            # no test of alpha > 0: a zero opacity composites to nothing, and the
            # branch it would save mispredicts at every edge of the transfer function
            T, A, cr, cg, cb = over1(T, A, cr, cg, cb, alpha, lerp(lut, li, lf, L_R),
                                     lerp(lut, li, lf, L_G), lerp(lut, li, lf, L_B))
            if depth_u < 0 and A >= half:
                depth_u = u
            if et < one and A >= et:
                return k, u, T, A, cr, cg, cb, depth_u, ns, True
        k += 1
        u = u_next
        if not u < lim:
            return k, u, T, A, cr, cg, cb, depth_u, ns, False


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def _run_shaded(vol, lut, lo, inv, uselog, nearest, shade, dx, dy, dz, gex, gey, gez, gdx, gdy,
                gdz, L, j, step, et, k, u, lim, T, A, cr, cg, cb, depth_u):
    """:func:`_run_plain` with the value and its gradient (components 0–3) from one
    stencil and the sample's colour lit (``volpipe.render.shading.lighting_terms``)."""
    n = lut.shape[0]
    one = ft(1.0, step)
    half = np.float64(0.5)
    ns = 0
    while True:
        u_next = u_at(k + 1, j, step)
        ns += 1
        v, gxv, gyv, gzv = sample4(vol, 0, gex + u * gdx, gey + u * gdy, gez + u * gdz, nearest)
        p = lut_pos(v, lo, inv, uselog, n)
        if p >= 0:
            li, lf = lut_index(p, n, step)
            if (k > 0 or j == one) and u_next < L:
                alpha = lerp(lut, li, lf, L_ASTEP)
            else:
                alpha = partial_alpha(lerp(lut, li, lf, L_SIGMA), min(u_next, L) - u)
            if alpha > 0:  # lighting costs more than a branch
                m, sp = lighting_terms(shade, gxv, gyv, gzv, dx, dy, dz)
                T, A, cr, cg, cb = over1(T, A, cr, cg, cb, alpha,
                                         lerp(lut, li, lf, L_R) * m + sp,
                                         lerp(lut, li, lf, L_G) * m + sp,
                                         lerp(lut, li, lf, L_B) * m + sp)
                if depth_u < 0 and A >= half:
                    depth_u = u
                if et < one and A >= et:
                    return k, u, T, A, cr, cg, cb, depth_u, ns, True
        k += 1
        u = u_next
        if not u < lim:
            return k, u, T, A, cr, cg, cb, depth_u, ns, False


def _run(kind, *args):  # pragma: no cover - resolved by the overload at compile time
    raise NotImplementedError


@overload(_run)
def _run_overload(kind, *args):
    if getattr(kind, "instance_class", None) is CompositeOneShaded:
        return lambda kind, *args: _run_shaded(*args)
    return lambda kind, *args: _run_plain(*args)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def ray(kind, vol, lut, lo, inv, uselog, empty, block, rayin, shade, ox, oy, oz, dx, dy, dz, t0,
        t1, h, out):
    """March one ray over its chord [t0, t1]; writes (r, g, b, a, depth, skipped) into
    ``out`` (working precision); returns samples taken.

    Takes the one channel's LUT row (``ChannelsIn.lut[0]``) and coordinate (``lo``,
    ``inv``, ``uselog``), the macrocells' ``empty`` grid and ``block``, not the whole
    inputs: each array passed costs two reference-count calls per ray (the driver
    unpacks them, :func:`volpipe.render.kernels.driver.march`).
    """
    gex, gey, gez, gdx, gdy, gdz, L, j = ray_frame(vol, rayin, ox, oy, oz, dx, dy, dz, t0, t1, h)
    step = rayin.step
    wdx = ft(dx, step)
    wdy = ft(dy, step)
    wdz = ft(dz, step)
    skipping = empty.size > 1
    recheck = -ft(np.inf, step)
    T = 1.0
    A = 0.0
    cr = 0.0
    cg = 0.0
    cb = 0.0
    depth_u = -ft(1.0, step)
    nsamp = 0
    nskip = 0
    k = 0
    u = step - step
    while u < L:
        if skipping and u >= recheck:
            k, u, recheck, sk = skip_empty(empty, block, vol, k, u, L, j, step, gex, gey, gez,
                                           gdx, gdy, gdz)
            if sk > 0:
                nskip += sk
                continue  # look the landing sample's cell up too
        lim = recheck if skipping and recheck < L else L
        k, u, T, A, cr, cg, cb, depth_u, ns, done = _run(
            kind, vol, lut, lo, inv, uselog, rayin.nearest, shade, wdx, wdy, wdz,
            gex, gey, gez, gdx, gdy, gdz, L, j, step, rayin.et, k, u, lim, T, A, cr, cg, cb,
            depth_u)
        nsamp += ns
        if done:
            break
    out[0] = cr
    out[1] = cg
    out[2] = cb
    out[3] = A
    out[4] = t0 + depth_u if depth_u >= 0 else np.inf
    out[5] = nskip
    return nsamp
