"""Composite march, the general case: K channels mixed per sample as separate media
(the ray's loop is :func:`.composite.composite_ray`, the payload
``(ChannelsIn, ExtraIn, shaded, vals)``).

Per sample, one stencil interpolates every component of the voxel (fields and
gradients, :func:`.sampling.sample_all`). Each channel maps its value to its LUT
row (:mod:`.classify`); the exact 2-D primitives (``volpipe.render.transfer2d``,
float64) over (value, |∇f|) add one more medium to the channel (extinction added,
colour extinction-weighted); shading (``volpipe.render.shading.lighting_terms``)
turns its straight colour ``c`` into ``c·m + s``. The channels then mix as media:
``sigma = sum sigma_k``, colour ``sum sigma_k c_k / sigma``, and the segment's opacity
is ``1 - exp(-sigma Δs)``; for a full step the product of the channels' baked
``alpha_step`` instead (``a += (1 - a) alpha_k``), so no exp is taken per sample.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..shading import lighting_terms
from ..transfer import SIGMA_MAX
from ..transfer2d import tf2d_eval_rows
from .classify import L_ASTEP, L_B, L_G, L_R, L_SIGMA, lerp3, lut_index, lut_pos, range_color
from .composite import over_mix, partial_alpha, u_at
from .sampling import FASTMATH, ft, nearest_offset, stencil, trilerp


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def run_mix(payload, vol, nearest, dx, dy, dz, gex, gey, gez, gdx, gdy, gdz, L, j, step, et,
            k, u, lim, T, A, cr, cg, cb, depth_u):
    """Samples k, k+1, … at u, … until u >= lim (at least one) or early termination.

    Parameters
    ----------
    payload : tuple
        ``(ChannelsIn, ExtraIn, shaded, vals)``: the channels and 2-D primitives
        (borrowed), whether shading is on, and a working-precision scratch array of at
        least ``vol.nc`` components.
    vol, nearest, dx, dy, dz, gex, gey, gez, gdx, gdy, gdz, L, j, step, et, k, u, lim, T, A, cr, cg, cb, depth_u
        The ray's state, as for :func:`.march_composite.run_plain`.

    Returns
    -------
    k, u, T, A, cr, cg, cb, depth_u, ns, done
        The state after the samples taken, as :func:`.march_composite.run_plain` returns it.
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
    zero = step - step
    n = lut.shape[1]
    ns = 0
    while True:
        u_next = u_at(k + 1, j, step)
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
        full = (k > 0 or j == one) and u_next < L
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
            has2d = lspan1 > lspan0 or tspan1 > tspan0
            li, lf = lut_index(p, n, step)
            sc = lerp3(lut, c, li, lf, L_SIGMA)
            if not sc > 0:
                if not has2d:
                    continue
                sc = zero
            elif full:
                astep += (one - astep) * lerp3(lut, c, li, lf, L_ASTEP)
            if ccomp[c] != comp[c] or diffnorm[c] != 0:
                pc = lut_pos(vals[ccomp[c]], norm[c, 2], norm[c, 3], log[c, 1] != 0, n)
                li, lf = lut_index(pc if pc >= 0 else 0.0, n, step)
            qr = lerp3(lut, c, li, lf, L_R)
            qg = lerp3(lut, c, li, lf, L_G)
            qb = lerp3(lut, c, li, lf, L_B)
            if crange[c] != 0:  # tested here: an inlined call taking arrays costs references
                qr, qg, qb = range_color(crange, crgb, norm, log, n, c, vals[ccomp[c]], qr, qg,
                                         qb)
            gi = gcomp[c]
            gxv = zero
            gyv = zero
            gzv = zero
            if gi >= 0:  # the entry's gradient rides in three components (world units)
                gxv = vals[gi]
                gyv = vals[gi + 1]
                gzv = vals[gi + 2]
            if has2d:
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
            if shaded:
                m, sp = lighting_terms(shade, gxv, gyv, gzv, dx, dy, dz)
                qr = qr * m + sp
                qg = qg * m + sp
                qb = qb * m + sp
            sig += sc
            sr += sc * qr
            sg += sc * qg
            sb += sc * qb
        if sig > 0:
            alpha = astep if full else partial_alpha(sig, min(u_next, L) - u)
            T, A, cr, cg, cb = over_mix(T, A, cr, cg, cb, alpha, sig, sr, sg, sb)
            if depth_u < 0 and A >= 0.5:
                depth_u = u
            if et < one and A >= et:
                return k, u, T, A, cr, cg, cb, depth_u, ns, True
        k += 1
        u = u_next
        if not u < lim:
            return k, u, T, A, cr, cg, cb, depth_u, ns, False


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def run_multi(payload, vol, nearest, dx, dy, dz, gex, gey, gez, gdx, gdy, gdz, L, j, step, et,
              k, u, lim, T, A, cr, cg, cb, depth_u):
    """:func:`run_mix` for channels that each colour by their own value through their own
    1-D LUT (no 2-D primitives, colour fields or range colours; shaded or not): the
    same arithmetic in the same order, without the general case's per-channel tests.

    Parameters
    ----------
    payload : tuple
        ``(ChannelsIn, ExtraIn, shaded, vals)``, read as by :func:`run_mix`.
    vol, nearest, dx, dy, dz, gex, gey, gez, gdx, gdy, gdz, L, j, step, et, k, u, lim, T, A, cr, cg, cb, depth_u
        As :func:`run_mix`.

    Returns
    -------
    k, u, T, A, cr, cg, cb, depth_u, ns, done
        As :func:`run_mix`.
    """
    chans, extra, shaded, vals = payload
    comp, gcomp, norm, log, lut = chans.comp, chans.gcomp, chans.norm, chans.log, chans.lut
    shade = extra.shade
    data = vol.data
    nc = vol.nc
    sy = vol.nx * nc
    sz = vol.nx * vol.ny * nc
    one = ft(1.0, step)
    zero = step - step
    n = lut.shape[1]
    ns = 0
    while True:
        u_next = u_at(k + 1, j, step)
        ns += 1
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
        full = (k > 0 or j == one) and u_next < L
        sig = zero
        astep = zero
        sr = zero
        sg = zero
        sb = zero
        for c in range(comp.shape[0]):
            p = lut_pos(vals[comp[c]], norm[c, 0], norm[c, 1], log[c, 0] != 0, n)
            if p < 0:
                continue  # a non-finite sample is empty
            li, lf = lut_index(p, n, step)
            sc = lerp3(lut, c, li, lf, L_SIGMA)
            if not sc > 0:
                continue
            if full:
                astep += (one - astep) * lerp3(lut, c, li, lf, L_ASTEP)
            qr = lerp3(lut, c, li, lf, L_R)
            qg = lerp3(lut, c, li, lf, L_G)
            qb = lerp3(lut, c, li, lf, L_B)
            if shaded:
                gi = gcomp[c]
                gxv = zero
                gyv = zero
                gzv = zero
                if gi >= 0:
                    gxv = vals[gi]
                    gyv = vals[gi + 1]
                    gzv = vals[gi + 2]
                m, sp = lighting_terms(shade, gxv, gyv, gzv, dx, dy, dz)
                qr = qr * m + sp
                qg = qg * m + sp
                qb = qb * m + sp
            sig += sc
            sr += sc * qr
            sg += sc * qg
            sb += sc * qb
        if sig > 0:
            alpha = astep if full else partial_alpha(sig, min(u_next, L) - u)
            T, A, cr, cg, cb = over_mix(T, A, cr, cg, cb, alpha, sig, sr, sg, sb)
            if depth_u < 0 and A >= 0.5:
                depth_u = u
            if et < one and A >= et:
                return k, u, T, A, cr, cg, cb, depth_u, ns, True
        k += 1
        u = u_next
        if not u < lim:
            return k, u, T, A, cr, cg, cb, depth_u, ns, False
