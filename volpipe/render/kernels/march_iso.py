"""Isosurface march: the first crossing of the isovalue by the first entry's field,
bisected to the working precision's resolution, coloured by the transfer function
(opacity 1) and lit by the field's gradient when shaded."""
from __future__ import annotations

import math

from numba import njit

from ..shading import P_MODEL, MODEL_NONE
from .lighting import lighting_terms
from .classify import L_B, L_G, L_R, lut_at, lut_pos, range_color
from .composite import ray_frame, u_at
from .sampling import FASTMATH, ft, sample

ISO_BISECTIONS = 40


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def ray(kind, vol, chans, cells, rayin, extra, ox, oy, oz, dx, dy, dz, t0, t1, h, out):
    """March one ray to the first crossing of ``rayin.iso``, bisected ISO_BISECTIONS times.

    Parameters
    ----------
    kind : Isosurface
    vol, chans, cells, rayin, extra : NamedTuple
        Borrowed named inputs: the first channel's field, gradient components and LUT,
        the isovalue and ``extra.shade`` (lights the crossing); ``cells`` is unused.
    ox, oy, oz, dx, dy, dz, t0, t1, h : float64
        As :func:`.composite.ray_frame`.
    out : working float array (8,)
        At a crossing ``out[0:4]`` gets the TF colour at the isovalue (shaded) with alpha 1
        and ``out[4]`` the crossing's ray parameter (world units); ``out[5]`` is set to 0.

    Returns
    -------
    int
        Samples taken, not counting the bisection's.
    """
    gex, gey, gez, gdx, gdy, gdz, L, j = ray_frame(vol, rayin, ox, oy, oz, dx, dy, dz, t0, t1, h)
    step = rayin.step
    iso = rayin.iso
    c = chans.comp[0]
    nearest = rayin.nearest
    half = ft(0.5, step)
    prev_v = step - step
    prev_u = prev_v
    have_prev = False
    hit = False
    hit_u = prev_v
    k = 0
    u = step - step
    out[5] = 0
    while u < L:
        v = sample(vol, c, gex + u * gdx, gey + u * gdy, gez + u * gdz, nearest)
        if math.isfinite(v):
            if have_prev and ((prev_v < iso) != (v < iso)):
                a_u = prev_u
                b_u = u
                a_low = prev_v < iso
                for _ in range(ISO_BISECTIONS):
                    m_u = (a_u + b_u) * half
                    mv = sample(vol, c, gex + m_u * gdx, gey + m_u * gdy, gez + m_u * gdz, nearest)
                    if (mv < iso) == a_low:
                        a_u = m_u
                    else:
                        b_u = m_u
                hit_u = (a_u + b_u) * half
                hit = True
                k += 1
                break
            prev_v = v
            prev_u = u
            have_prev = True
        else:
            have_prev = False
        k += 1
        u = u_at(k, j, step)
    if not hit:
        return k
    lut = chans.lut[0]
    n = lut.shape[0]
    pc = lut_pos(iso, chans.norm[0, 2], chans.norm[0, 3], chans.log[0, 1] != 0, n)
    if pc < 0:
        pc = 0.0
    qr, qg, qb = range_color(chans.crange, chans.crgb, chans.norm, chans.log, n, 0, iso,
                             lut_at(lut, pc, L_R, step),
                             lut_at(lut, pc, L_G, step), lut_at(lut, pc, L_B, step))
    p = lut_pos(iso, chans.norm[0, 0], chans.norm[0, 1], chans.log[0, 0] != 0, n)
    if p < 0:
        return k
    gi = chans.gcomp[0]
    if extra.shade[P_MODEL] != MODEL_NONE and gi >= 0:
        ux = gex + hit_u * gdx
        uy = gey + hit_u * gdy
        uz = gez + hit_u * gdz
        m, sp = lighting_terms(extra.shade, sample(vol, gi, ux, uy, uz, nearest),
                               sample(vol, gi + 1, ux, uy, uz, nearest),
                               sample(vol, gi + 2, ux, uy, uz, nearest),
                               ft(dx, step), ft(dy, step), ft(dz, step))
        qr = qr * m + sp
        qg = qg * m + sp
        qb = qb * m + sp
    out[0] = qr
    out[1] = qg
    out[2] = qb
    out[3] = 1.0
    out[4] = t0 + hit_u
    return k
