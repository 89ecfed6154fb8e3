"""Composite march over segments: pre-integrated classification
(``render.integration: preintegrated``) and/or a step per macrocell
(``render.step_mode: adaptive``), for one or several channels mixed as media
(kind :class:`.inputs.CompositeSegments`; docs/renderer.md).

Segments. The samples lie on the post-classified march's lattice (:mod:`.composite`:
``u_0 = 0``, ``u_k = (j + k − 1) Δs``, the last segment ends at the chord's exit). With
fixed steps every lattice sample is taken. With adaptive steps each macrocell has a
level ``l`` (``volpipe.render.adaptive``): from the sample where the ray enters the cell
it takes every ``2^l``-th lattice sample, and a segment that would leave the cell ends at
the first lattice sample past the cell's exit instead. So level 0 everywhere is the
fixed-step march, and a step overshoots its cell by less than one base step. Every
segment's opacity uses its true length.

Classification. Post: the front sample's extinction and colour, ``tau = sigma ·
length``. Pre-integrated: the segment's optical depth and mean colour from the front
and back samples (:mod:`.preint`); the back sample is the next segment's front, so a
segment costs one new sample. Both: per channel ``tau_k``, straight colour ``c_k``
(shaded by the gradient at the front sample: ``c·m + s``); the channels mix as media,
``tau = Σ tau_k``, colour ``Σ tau_k c_k / tau``, ``alpha = 1 − exp(−tau)``.

Empty-space skipping stays exact: segments whose two ends lie in one cube of empty
cells pass only through transparent values (the field along the path is continuous and
stays inside the cells' ranges), so pre-integration contributes nothing over them
either; the march jumps to the last such sample and integrates the segment that leaves
the cube. With adaptive steps a ray jumps over an empty cell's samples along the
same positions it would otherwise take.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..macrocells import cell_of, cube_exit_t, octant_of
from ..shading import MODEL_NONE, P_MODEL
from .lighting import lighting_terms
from .classify import L_B, L_G, L_R, L_SIGMA, lerp3, lut_index, lut_pos, range_color
from .composite import last_k, over_mix, ray_frame, skip_empty, u_at, write_out
from .march_mix import add_medium
from .preint import clamp_pos, raw_pos, segment_tau, table_color
from .sampling import FASTMATH, borrow, ft, sample_all


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def ray(kind, vol, chans, cells, rayin, extra, ox, oy, oz, dx, dy, dz, t0, t1, h, out, vals):
    """March one ray over its chord ``[t0, t1]`` segment by segment (module docstring).

    Parameters
    ----------
    kind : CompositeSegments
        Its tables and levels.
    vol, chans, cells, rayin, extra
        The borrowed named inputs (:mod:`.inputs`): every channel, ``cells.empty``
        (``cell_runs`` per octant; size 1: no skipping) and ``extra.shade`` (2-D primitives are
        refused before).
    ox, oy, oz, dx, dy, dz, t0, t1, h : float64
        Origin, unit direction, chord and jitter hash (:func:`.composite.ray_frame`).
    out : working float array (8,)
        Written: ``out[0:4]`` premultiplied r, g, b and alpha; ``out[4]`` the depth, the ray
        parameter of the front of the segment that first brings ``A`` to 1/2 (world units,
        inf for none); ``out[5]`` the segments skipped.
    vals : working float array (>= 2 · vol.nc,)
        Scratch for the front and back samples' components.

    Returns
    -------
    int
        Segments integrated (each costs one new sample).
    """
    gex, gey, gez, gdx, gdy, gdz, L, j = ray_frame(vol, rayin, ox, oy, oz, dx, dy, dz, t0, t1, h)
    step = rayin.step
    one = ft(1.0, step)
    zero = step - step
    wdx = ft(dx, step)
    wdy = ft(dy, step)
    wdz = ft(dz, step)
    nc = vol.nc
    pre = kind.preint
    adaptive = kind.adaptive
    cum = borrow(kind.cum)
    opq = borrow(kind.opq)
    sigs = borrow(kind.sig)
    ctab = borrow(kind.ctab)
    tscale = kind.tscale
    levels = borrow(kind.levels)
    lblock = kind.lblock
    comp, ccomp, gcomp, norm, log = chans.comp, chans.ccomp, chans.gcomp, chans.norm, chans.log
    diffnorm, lut, crange, crgb = chans.diffnorm, chans.lut, chans.crange, chans.crgb
    shade = extra.shade
    shaded = shade[P_MODEL] != MODEL_NONE
    n = lut.shape[1]
    nk = comp.shape[0]
    block = cells.block
    skipping = cells.empty.size > 1 and not adaptive
    empty = cells.empty[octant_of(gdx, gdy, gdz) if skipping else 0]  # boxes ahead of the ray
    ncz, ncy, ncx = levels.shape[0], levels.shape[1], levels.shape[2]
    T, A, cr, cg, cb = 1.0, 0.0, 0.0, 0.0, 0.0  # float64 accumulators (composite.py)
    depth_u = -ft(1.0, step)
    nseg, nskip = 0, 0
    k = np.int64(0)
    u = zero
    recheck = -ft(np.inf, step)
    fo = 0
    bo = nc
    have = False
    # adaptive: the current cell's exit (parameter and first lattice sample past it), stride
    cell_end = -ft(np.inf, step)
    k_exit = np.int64(0)
    stride = np.int64(1)
    while u < L:
        kn = k + 1
        if adaptive:
            if u >= cell_end:
                gx = gex + u * gdx
                gy = gey + u * gdy
                gz = gez + u * gdz
                cx, cy, cz = cell_of(gx, gy, gz, lblock, ncx, ncy, ncz)
                lev = np.int64(levels[cz, cy, cx])
                is_empty = lev < 0
                if is_empty:
                    lev = -1 - lev
                stride = np.int64(1) << lev
                dist = cube_exit_t(gx, gy, gz, gdx, gdy, gdz, cx, cy, cz, 0, lblock, ncx, ncy,
                                   ncz, vol.nx, vol.ny, vol.nz)
                cell_end = u + ft(max(dist, 0.0), step)
                k_exit = k + 1
                if u < cell_end:
                    k_exit = last_k(k, cell_end, j, step) + 1
                if is_empty:
                    if pre:  # to the chain's last sample inside the cell
                        kl = k + ((k_exit - 1 - k) // stride) * stride
                        if kl > k:
                            nskip += (kl - k) // stride
                            k = kl
                            u = u_at(k, j, step)
                            have = False
                    else:  # every chain sample inside the cell is transparent
                        nskip += (k_exit - 1 - k) // stride + 1
                        k = k_exit
                        u = u_at(k, j, step)
                        have = False
                        continue
            kn = min(k + stride, k_exit)
            un = u_at(kn, j, step)
        else:
            if skipping and u >= recheck:
                # a uniform cell (the last value) is marched as any visible one here
                ks, us, recheck, sk, _ = skip_empty(empty, block, vol, k, u, L, j, step, gex,
                                                    gey, gez, gdx, gdy, gdz)
                if sk > 0:
                    if pre:
                        # integrate the segment that leaves the empty cube: from sample ks − 1
                        if ks - 1 > k:
                            nskip += ks - 1 - k
                            k = ks - 1
                            u = u_at(k, j, step)
                            have = False
                        kn = k + 1
                    else:
                        nskip += sk
                        k = ks
                        u = us
                        have = False
                        continue
            un = u_at(kn, j, step)
        ue = min(un, L)
        seg = ue - u
        if not have:
            sample_all(vol, gex + u * gdx, gey + u * gdy, gez + u * gdz, rayin.nearest,
                       vals[fo:fo + nc])
        if pre:
            sample_all(vol, gex + ue * gdx, gey + ue * gdy, gez + ue * gdz, rayin.nearest,
                       vals[bo:bo + nc])
        nseg += 1
        tau_t = zero
        sr = zero
        sg = zero
        sb = zero
        for c in range(nk):
            cu = np.uint64(c)
            vf = vals[fo + comp[c]]
            if pre:
                pf = raw_pos(vf, norm[c, 0], norm[c, 1], log[c, 0] != 0)
                pb = raw_pos(vals[bo + comp[c]], norm[c, 0], norm[c, 1], log[c, 0] != 0)
                if not (math.isfinite(pf) and math.isfinite(pb)):
                    continue  # a segment touching a non-finite sample is empty
                tau = ft(segment_tau(cum[cu], opq[cu], sigs[cu], pf, pb, np.float64(seg)), step)
                if not tau > 0:
                    continue
                if abs(pb - pf) * tscale < 1.0:
                    li, lf = lut_index(clamp_pos(0.5 * (pf + pb), n), n, step)
                    qr = lerp3(lut, c, li, lf, L_R)
                    qg = lerp3(lut, c, li, lf, L_G)
                    qb = lerp3(lut, c, li, lf, L_B)
                else:
                    qr, qg, qb = table_color(ctab, c, clamp_pos(pf, n) * tscale,
                                             clamp_pos(pb, n) * tscale)
                    qr = ft(qr, step)
                    qg = ft(qg, step)
                    qb = ft(qb, step)
            else:
                p = lut_pos(vf, norm[c, 0], norm[c, 1], log[c, 0] != 0, n)
                if p < 0:
                    continue
                li, lf = lut_index(p, n, step)
                sc = lerp3(lut, c, li, lf, L_SIGMA)
                if not sc > 0:
                    continue
                tau = sc * seg
                if ccomp[c] != comp[c] or diffnorm[c] != 0:
                    pc = lut_pos(vals[fo + ccomp[c]], norm[c, 2], norm[c, 3], log[c, 1] != 0, n)
                    li, lf = lut_index(pc if pc >= 0 else 0.0, n, step)
                qr = lerp3(lut, c, li, lf, L_R)
                qg = lerp3(lut, c, li, lf, L_G)
                qb = lerp3(lut, c, li, lf, L_B)
                if crange[c] != 0:
                    qr, qg, qb = range_color(crange, crgb, norm, log, n, c, vals[fo + ccomp[c]],
                                             qr, qg, qb)
            gi = gcomp[c]
            if shaded and gi >= 0:
                m, sp = lighting_terms(shade, vals[fo + gi], vals[fo + gi + 1], vals[fo + gi + 2],
                                       wdx, wdy, wdz)
                qr, qg, qb = qr * m + sp, qg * m + sp, qb * m + sp
            tau_t, sr, sg, sb = add_medium(tau, qr, qg, qb, tau_t, sr, sg, sb)
        if tau_t > 0:
            alpha = -math.expm1(-tau_t)
            T, A, cr, cg, cb = over_mix(T, A, cr, cg, cb, alpha, tau_t, sr, sg, sb)
            if depth_u < 0 and A >= 0.5:
                depth_u = u
            if rayin.et < one and A >= rayin.et:
                break
        if pre:  # the back sample is the next segment's front
            fo, bo = bo, fo
            have = True
        else:
            have = False
        k = kn
        u = un
    write_out(out, cr, cg, cb, A, t0, depth_u, nskip, 0)
    return nseg
