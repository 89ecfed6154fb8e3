"""Composite classification, the general case: K channels mixed per sample as separate
media (the ray's loop is :func:`.composite.composite_ray`, the payload
``(ChannelsIn, ExtraIn, shaded, vals)``).

Per sample, one stencil interpolates every component of the voxel (fields and
gradients, :func:`.sampling.sample_all`). Each channel maps its value to its LUT
row (:mod:`.classify`); the exact 2-D primitives (``volpipe.render.transfer2d``,
float64) over (value, |∇f|) add one more medium to the channel (extinction added,
colour extinction-weighted); shading (``volpipe.render.kernels.lighting.lighting_terms``)
turns its straight colour ``c`` into ``c·m + s``. The channels then mix as media:
``sigma = sum sigma_k``, colour ``sum sigma_k c_k / sigma``, and the segment's opacity
is ``1 - exp(-sigma Δs)``; for a full step the product of the channels' baked
``alpha_step`` instead (``a += (1 - a) alpha_k``), so no exp is taken per sample.

The kind ``CompositeMulti`` (every channel colours by its own value through its own 1-D
LUT) compiles the same loop (:func:`media_loop`) with ``general`` false
(:func:`run_multi`): the tests for 2-D primitives, colour fields and range colours fold
away, the arithmetic and its order unchanged.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from .lighting import lighting_terms
from ..transfer import SIGMA_MAX
from .tf2d import tf2d_eval_rows
from .classify import L_ASTEP, L_B, L_G, L_R, L_SIGMA, lerp3, lut_index, lut_pos, range_color
from .composite import composite_sample, first_full, partial_alpha, u_after
from .sampling import FASTMATH, ft, nearest_offset, stencil, trilerp


@njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def add_medium(w, qr, qg, qb, sig, sr, sg, sb):
    """Add one medium of weight ``w`` (extinction per world length, or optical depth over
    the segment) and straight colour (qr, qg, qb) to a sample's sums (scalars only: arrays
    passed to an inlined function cost a reference-count call each per sample).

    Parameters
    ----------
    w, qr, qg, qb : float (working precision)
        The medium's weight and colour (linear RGB, lit where shaded).
    sig, sr, sg, sb : float (working precision)
        The sums so far: total weight and weighted colour.

    Returns
    -------
    (sig, sr, sg, sb)
        The sums with the medium added.
    """
    return sig + w, sr + w * qr, sg + w * qg, sb + w * qb


@njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def media_loop(payload, general, vol, nearest, dx, dy, dz, gex, gey, gez, gdx, gdy, gdz, L, j,
               step, et, k, u, lim, T, A, cr, cg, cb, depth_u):
    """Samples k, k+1, … until u >= lim (at least one) or early termination, every
    channel classified as a medium.

    Parameters
    ----------
    payload : tuple
        ``(ChannelsIn, ExtraIn, shaded, vals)`` (:mod:`.inputs`); ``vals`` a scratch of
        ``vol.nc`` components (working precision).
    general : bool (a compile-time constant)
        Whether channels may have 2-D primitives, colour fields or range colours
        (``CompositeMix``); false for ``CompositeMulti``.
    vol, nearest, dx, dy, dz, gex, gey, gez, gdx, gdy, gdz, L, j, step, et, k, u, lim, T, A, cr, cg, cb, depth_u
        As for :func:`.march_composite.run_one`.

    Returns
    -------
    (k, u, T, A, cr, cg, cb, depth_u, ns, terminated)
        As for :func:`.march_composite.run_one`.
    """
    chans, extra, shaded, vals = payload
    comp, ccomp, gcomp, norm, log = chans.comp, chans.ccomp, chans.gcomp, chans.norm, chans.log
    diffnorm, lut, wu = chans.diffnorm, chans.lut, chans.wu
    crange, crgb = chans.crange, chans.crgb
    shade, levoy, lspan, tris, tspan = (extra.shade, extra.levoy, extra.lspan, extra.tris,
                                        extra.tspan)
    data = vol.data
    nc = vol.nc
    sy = vol.nx * nc
    sz = vol.nx * vol.ny * nc
    one = ft(1.0, step)
    kf = first_full(j, step)
    zero = step - step
    n = lut.shape[1]
    ns = 0
    while True:
        u_next = u_after(k, j, step)
        ns += 1
        # every component from one stencil (sampling.sample_all, written out: an inlined
        # function with a loop, taking arrays, counts their references at every sample)
        gx = gex + u * gdx
        gy = gey + u * gdy
        gz = gez + u * gdz
        if nearest:
            o = nearest_offset(vol, gx, gy, gz)
            for c in range(nc):
                vals[c] = data[np.uint64(o + c)]
        else:
            b, fx, fy, fz = stencil(vol, gx, gy, gz)
            for c in range(nc):
                vals[c] = trilerp(data, b + c, nc, sy, sz, fx, fy, fz)
        full = (k >= kf) & (u_next < L)
        # classification of every channel, written out here rather than called: an inlined
        # function taking the arrays would count a reference per array per sample
        sig = zero
        astep = zero
        sr = zero
        sg = zero
        sb = zero
        for c in range(comp.shape[0]):
            v = vals[comp[c]]
            p = lut_pos(v, norm[c, 0], norm[c, 1], log[c, 0] != 0, n)
            if p < 0:
                continue  # a non-finite sample is empty
            lspan0 = lspan[c, 0]
            lspan1 = lspan[c, 1]
            tspan0 = tspan[c, 0]
            tspan1 = tspan[c, 1]
            has2d = general and (lspan1 > lspan0 or tspan1 > tspan0)
            li, lf = lut_index(p, n, step)
            sc = lerp3(lut, c, li, lf, L_SIGMA)
            if not sc > 0:
                if not has2d:
                    continue
                sc = zero
            elif full:
                astep += (one - astep) * lerp3(lut, c, li, lf, L_ASTEP)
            if general and (ccomp[c] != comp[c] or diffnorm[c] != 0):
                pc = lut_pos(vals[ccomp[c]], norm[c, 2], norm[c, 3], log[c, 1] != 0, n)
                li, lf = lut_index(pc if pc >= 0 else 0.0, n, step)
            qr = lerp3(lut, c, li, lf, L_R)
            qg = lerp3(lut, c, li, lf, L_G)
            qb = lerp3(lut, c, li, lf, L_B)
            if general and crange[c] != 0:  # tested here: an inlined call taking arrays costs
                qr, qg, qb = range_color(crange, crgb, norm, log, n, c, vals[ccomp[c]], qr, qg,
                                         qb)
            gi = gcomp[c]
            if has2d:
                gxv = zero
                gyv = zero
                gzv = zero
                if gi >= 0:  # the entry's gradient rides in three components (world units)
                    gxv = vals[gi]
                    gyv = vals[gi + 1]
                    gzv = vals[gi + 2]
                gm = math.sqrt(np.float64(gxv) ** 2 + np.float64(gyv) ** 2
                               + np.float64(gzv) ** 2)
                r2, g2, b2, a2 = tf2d_eval_rows(levoy, lspan0, lspan1, tris, tspan0, tspan1, v,
                                                gm)
                if a2 > 0:
                    s2 = SIGMA_MAX
                    if a2 < 1:
                        s2 = min(-math.log1p(-a2) * wu[c, 1], SIGMA_MAX)
                    s2 = ft(wu[c, 0] * s2, step)
                    if s2 > 0:
                        inv = one / (sc + s2)
                        qr = (sc * qr + s2 * ft(r2, step)) * inv
                        qg = (sc * qg + s2 * ft(g2, step)) * inv
                        qb = (sc * qb + s2 * ft(b2, step)) * inv
                        sc += s2
                        if full:
                            astep += (one - astep) * partial_alpha(s2, step)
                if not sc > 0:
                    continue
            if shaded and gi >= 0:
                m, sp = lighting_terms(shade, vals[gi], vals[gi + 1], vals[gi + 2], dx, dy, dz)
                qr, qg, qb = qr * m + sp, qg * m + sp, qb * m + sp
            sig, sr, sg, sb = add_medium(sc, qr, qg, qb, sig, sr, sg, sb)
        if sig > 0:
            alpha = astep if full else partial_alpha(sig, min(u_next, L) - u)
            T, A, cr, cg, cb, depth_u, term = composite_sample(T, A, cr, cg, cb, alpha, sig, sr,
                                                               sg, sb, depth_u, u, et)
            if term:
                return k, u, T, A, cr, cg, cb, depth_u, ns, True
        k += 1
        u = u_next
        if not u < lim:
            return k, u, T, A, cr, cg, cb, depth_u, ns, False


@njit(cache=True, forceinline=True, error_model="numpy", fastmath=FASTMATH)
def run_mix(payload, vol, nearest, dx, dy, dz, gex, gey, gez, gdx, gdy, gdz, L, j, step, et,
            k, u, lim, T, A, cr, cg, cb, depth_u):
    """:func:`media_loop` for ``CompositeMix``.

    Parameters
    ----------
    payload, vol, nearest, dx, dy, dz, gex, gey, gez, gdx, gdy, gdz, L, j, step, et, k, u, lim, T, A, cr, cg, cb, depth_u
        As for :func:`media_loop`.

    Returns
    -------
    tuple
        As :func:`media_loop`.
    """
    return media_loop(payload, True, vol, nearest, dx, dy, dz, gex, gey, gez, gdx, gdy, gdz, L,
                      j, step, et, k, u, lim, T, A, cr, cg, cb, depth_u)


@njit(cache=True, forceinline=True, error_model="numpy", fastmath=FASTMATH)
def run_multi(payload, vol, nearest, dx, dy, dz, gex, gey, gez, gdx, gdy, gdz, L, j, step, et,
              k, u, lim, T, A, cr, cg, cb, depth_u):
    """:func:`media_loop` for ``CompositeMulti``, whose every channel colours by its
    own value through its own 1-D LUT.

    Parameters
    ----------
    payload, vol, nearest, dx, dy, dz, gex, gey, gez, gdx, gdy, gdz, L, j, step, et, k, u, lim, T, A, cr, cg, cb, depth_u
        As for :func:`media_loop` (``general`` false).

    Returns
    -------
    tuple
        As there.
    """
    return media_loop(payload, False, vol, nearest, dx, dy, dz, gex, gey, gez, gdx, gdy, gdz,
                      L, j, step, et, k, u, lim, T, A, cr, cg, cb, depth_u)
