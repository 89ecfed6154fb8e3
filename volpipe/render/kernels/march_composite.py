"""Composite march of one field through one channel (the common scene): colour by
the field's own LUT coordinate, no 2-D primitives, shaded or not.

The ray's loop is :func:`.composite.composite_ray`; the samples between two macrocell
look-ups run in one tight loop (:func:`run_plain` / :func:`run_shaded`) whose
per-channel tests and LUT row are hoisted. Its classification and compositing are the
general march's (:mod:`.march_mix`) for one medium, without its division. The payload
is ``(lut row (n, 6), lo, inv, uselog, shading parameters)``.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from ..shading import lighting_terms
from .classify import L_B, L_G, L_R, lerp, lut_index, lut_pos
from .composite import over1, step_alpha, u_at
from .sampling import FASTMATH, ft, sample, sample4


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def run_plain(payload, vol, nearest, dx, dy, dz, gex, gey, gez, gdx, gdy, gdz, L, j, step, et,
              k, u, lim, T, A, cr, cg, cb, depth_u):
    """Samples k, k+1, … at u, … until u >= lim (at least one) or early termination.

    Parameters
    ----------
    payload : tuple
        ``(lut, lo, inv, uselog, shade)``: the channel's LUT (n, 6) in the working
        precision, the float64 coordinate's ``lo`` and ``inv``, whether it is log10, and the
        shading parameters (unused here).
    vol : MarchVolume
    nearest : bool
        Nearest-neighbour instead of trilinear sampling.
    dx, dy, dz : float
        Unit ray direction (world coordinates, working precision; shading's view vector).
    gex, gey, gez : float
        Grid index coordinates of the chord's entry point (voxels, working precision).
    gdx, gdy, gdz : float
        Ray direction in voxels per world unit (working precision).
    L : float
        Chord length (world units, working precision).
    j : float
        Jitter offset ``1 − h`` (working precision).
    step : float
        Step (world units, working precision).
    et : float
        Early-termination opacity (1 disables).
    k : int
        First sample to take.
    u : float
        Its parameter ``u_k`` (working precision).
    lim : float
        Stop before the first sample with ``u >= lim`` (at least one sample is taken).
    T, A : float64
        Transmittance and opacity so far.
    cr, cg, cb : float64
        Premultiplied colour so far.
    depth_u : float
        Parameter of the first sample that reached ``A >= 1/2``; negative for none yet.

    Returns
    -------
    k, u : int, float
        The next sample to take and its parameter (the terminating one itself on early
        termination).
    T, A, cr, cg, cb : float64
        The accumulators.
    depth_u : float
        As the parameter.
    ns : int
        Samples taken.
    done : bool
        Early termination was reached.
    """
    lut, lo, inv, uselog, _ = payload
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
            alpha = step_alpha(lut, li, lf, k, j, u, u_next, L, step)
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
def run_shaded(payload, vol, nearest, dx, dy, dz, gex, gey, gez, gdx, gdy, gdz, L, j, step, et,
               k, u, lim, T, A, cr, cg, cb, depth_u):
    """:func:`run_plain` with the value and its gradient (components 0–3) from one
    stencil and the sample's colour lit (``volpipe.render.shading.lighting_terms``).

    Parameters
    ----------
    payload : tuple
        ``(lut, lo, inv, uselog, shade)``: as :func:`run_plain`'s, ``shade`` being the
        working-precision ``Shading.to_array()``.
    vol, nearest, dx, dy, dz, gex, gey, gez, gdx, gdy, gdz, L, j, step, et, k, u, lim, T, A, cr, cg, cb, depth_u
        As :func:`run_plain`.

    Returns
    -------
    k, u, T, A, cr, cg, cb, depth_u, ns, done
        As :func:`run_plain`'s, with the colours lit.
    """
    lut, lo, inv, uselog, shade = payload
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
            alpha = step_alpha(lut, li, lf, k, j, u, u_next, L, step)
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
