"""MIP / MinIP march: the extreme of the first entry's field along the ray.

Skipping (``volpipe.render.macrocells``): each ray first takes a *seed*, the samples
of about one macrocell around where the previous ray of its tile found its extreme
(neighbouring rays see nearly the same structures), or, for a tile's first ray, around
the most promising macrocell met at one-cell intervals along the chord; then it
marches jumping every cube of cells whose (widened, dilated) extreme cannot beat the
one found so far, and without a look-up through every cube none of whose cells can be
skipped yet (a cell there that later could be is sampled: exact, a little more work). Exact: the march still visits every cell that could hold a sample
at least as extreme as the seed, and ties keep the first sample along the ray. The
seed goes through the same loop, so the same arithmetic gives the same samples.

Uniform boxes (cells where the field is one constant, ``macrocells.cell_runs``): as in the
composite march, the samples of a box are its first one. That sample is taken and the
others, which would differ from it by rounding alone (a constant stencil interpolates to
its constant within a few ulps), are not: they are counted in closed form. So a plateau at
the ray's extreme costs one sample a box, and the extreme found differs from the one
without skipping by at most that rounding (its depth: the first sample of the plateau's box,
or of a cell at its edge whose rounding lies above the constant).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..macrocells import UNIFORM_BASE, cell_of, cube_exit_t, octant_of, steps_to_skip
from .classify import L_A, L_B, L_G, L_R, lut_at, lut_pos, range_color
from .composite import ray_frame, last_k, overlap, u_after, u_at
from .sampling import FASTMATH, ft, sample


@njit(cache=True, forceinline=True, error_model="numpy", fastmath=FASTMATH)
def _run(vol, c, nearest, is_max, finite, gex, gey, gez, gdx, gdy, gdz, j, step, k, u, lim,
         stop_k, best, best_u):
    """Samples k, k+1, … at u, … until u >= lim or k reaches ``stop_k`` (at least one);
    returns k, u, best, best_u, samples taken.

    ``finite``: the field has no NaN/Inf voxel, so no sample needs the test (a NaN never
    compares true anyway; only an infinite sample must be kept out). A sample equal to
    the extreme so far takes its place when it lies before it (``u < best_u``): only a
    sample before the seed's can, so ties keep the first sample along the ray.
    """
    ns = 0
    while True:
        ns += 1
        v = sample(vol, c, gex + u * gdx, gey + u * gdy, gez + u * gdz, nearest)
        # without branches on the sample (a rising field makes "better" unpredictable):
        # selects, and & | that do not short-circuit
        ok = finite | math.isfinite(v)
        better = ok & ((v > best) if is_max else (v < best))
        first = better | (ok & (v == best) & (u < best_u))
        best_u = u if first else best_u
        best = v if better else best
        u = u_after(k, j, step)
        k += 1
        if not u < lim or k == stop_k:
            return k, u, best, best_u, ns


@njit(cache=True, forceinline=True, error_model="numpy", fastmath=FASTMATH)
def _run_as(vol, c, nearest, is_max, finite, gex, gey, gez, gdx, gdy, gdz, j, step, k, u,
            lim, stop_k, best, best_u):
    """:func:`_run` with ``is_max`` and ``finite`` as constants in each of four inlined
    copies, so that LLVM drops their tests from the loop (it does not unswitch it itself)."""
    if is_max:
        if finite:
            return _run(vol, c, nearest, True, True, gex, gey, gez, gdx, gdy, gdz, j, step,
                        k, u, lim, stop_k, best, best_u)
        return _run(vol, c, nearest, True, False, gex, gey, gez, gdx, gdy, gdz, j, step,
                    k, u, lim, stop_k, best, best_u)
    if finite:
        return _run(vol, c, nearest, False, True, gex, gey, gez, gdx, gdy, gdz, j, step,
                    k, u, lim, stop_k, best, best_u)
    return _run(vol, c, nearest, False, False, gex, gey, gez, gdx, gdy, gdz, j, step,
                k, u, lim, stop_k, best, best_u)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def _seed_range(cellval, block, gex, gey, gez, gdx, gdy, gdz, L, j, step):
    """Sample indices [lo, hi] spanning about one macrocell around the cell of largest
    ``cellval`` among those met at one-cell intervals along the chord; (-1, -2) if the
    chord is shorter than half a cell (a heuristic: any seed keeps MIP exact); ``cellval``
    is the ray's octant of ``CellsIn.cellval``."""
    ncz, ncy, ncx = cellval.shape[1], cellval.shape[2], cellval.shape[3]
    speed = math.sqrt(np.float64(gdx) ** 2 + np.float64(gdy) ** 2 + np.float64(gdz) ** 2)
    if not speed > 0:
        return -1, -2
    du = ft(block / speed, step)
    up = ft(0.5, step) * du
    top = -np.inf
    ub = up - up
    while up < L:
        cx, cy, cz = cell_of(gex + up * gdx, gey + up * gdy, gez + up * gdz, block, ncx, ncy, ncz)
        cv = cellval[0, cz, cy, cx]
        if cv > top:
            top = cv
            ub = up
        up += du
    if top == -np.inf:
        return -1, -2
    half = int(0.5 * du / step) + 1
    kc = int(ub / step - j) + 1
    lo = kc - half
    return (lo if lo > 0 else 0), kc + half


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def _seed_near(uh, cells, gdx, gdy, gdz, L, j, step):
    """Sample indices [lo, hi] spanning about one macrocell around parameter ``uh`` (the
    previous ray's extreme, in this ray's parameter); (-1, -2) if ``uh`` is off the chord."""
    if not (uh >= 0 and uh < L):
        return -1, -2
    speed = math.sqrt(np.float64(gdx) ** 2 + np.float64(gdy) ** 2 + np.float64(gdz) ** 2)
    if not speed > 0:
        return -1, -2
    half = int(0.5 * cells.block / speed / step) + 1
    kc = int(uh / step - j) + 1
    lo = kc - half
    return (lo if lo > 0 else 0), kc + half


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def ray(kind, vol, chans, cells, rayin, extra, ox, oy, oz, dx, dy, dz, t0, t1, h, out):
    """March one ray over its chord ``[t0, t1]`` for its extreme (module docstring).

    Parameters
    ----------
    kind : Extreme
        ``is_max``: MIP or MinIP.
    vol, chans, cells, rayin, extra : NamedTuple
        Borrowed named inputs; reads the first channel, ``cells.cellval`` (size 1: no
        skipping), ``cells.empty`` (the ``cell_runs`` codes of the field's uniform cells;
        size 1: none) and ``cells.block``.
    ox, oy, oz, dx, dy, dz, t0, t1, h : float64
        The ray (:func:`.composite.ray_frame`).
    out : working float array (8,)
        ``out[0:4]``: the extreme's colour and opacity (premultiplied, :func:`project`);
        ``out[4]``: its depth (ray parameter of its first sample, world units); ``out[5]``:
        samples skipped, ``out[6]`` samples of uniform boxes not taken. ``out[7]`` holds
        the previous ray's extreme (ray parameter, inf for none) on entry and this ray's on
        return.

    Returns
    -------
    int
        Samples taken (seed included).
    """
    gex, gey, gez, gdx, gdy, gdz, L, j = ray_frame(vol, rayin, ox, oy, oz, dx, dy, dz, t0, t1, h)
    step = rayin.step
    is_max = kind.is_max
    c = chans.comp[0]
    nearest = rayin.nearest
    finite = vol.finite
    skipping = cells.cellval.size > 1
    octant = octant_of(gdx, gdy, gdz) if skipping else 0
    cellval = cells.cellval[octant]  # boxes ahead
    # uniform boxes (``cell_runs`` codes <= UNIFORM_BASE; size 1: none): a box's samples are
    # its first, as the composite march's, so one is taken and the others are not
    uni = skipping and cells.empty.size > 1
    runs = cells.empty[octant if uni else 0]
    nlev = cellval.shape[0] // 2  # maxima over boxes, then minima (``CellsIn``)
    ncz, ncy, ncx = cellval.shape[1], cellval.shape[2], cellval.shape[3]
    inf = ft(np.inf, step)
    best = -inf if is_max else inf
    best_u = inf
    nsamp = 0
    nskip = 0
    nuni = 0
    jump = np.int64(-1)  # after this run's one sample, go on at sample ``jump`` (a uniform box)
    seed_lo = -1  # sample indices taken before the march (none)
    seed_hi = -2
    seeding = False  # the next run is the seed's
    k = np.int64(0)  # not a literal 0: the march's loop is compiled for one signature
    u = step - step
    seed_lim = u
    if skipping:
        hint = np.float64(out[7])
        if hint < np.inf:
            seed_lo, seed_hi = _seed_near(hint - t0, cells, gdx, gdy, gdz, L, j, step)
        if seed_lo < 0:
            seed_lo, seed_hi = _seed_range(cellval, cells.block, gex, gey, gez, gdx, gdy, gdz,
                                           L, j, step)
        if seed_lo >= 0:
            seed_lim = u_at(seed_hi + 1, j, step)
            if seed_lim > L:
                seed_lim = L
            seeding = u_at(seed_lo, j, step) < L
            if not seeding:
                seed_lo, seed_hi = -1, -2
    recheck = -inf
    while seeding or u < L:
        if seeding:
            # the seed's samples first, through the march's own loop (the one call site
            # below, inlined: the same code gives the same samples); it stops at seed_lim
            k0, u0 = k, u
            k = np.int64(seed_lo)
            u = u_at(k, j, step)
            lim = seed_lim
            stop_k = seed_lo - seed_lo - 1
        else:
            if skipping and u >= recheck:
                gx = gex + u * gdx
                gy = gey + u * gdy
                gz = gez + u * gdz
                cx, cy, cz = cell_of(gx, gy, gz, cells.block, ncx, ncy, ncz)
                # the largest box ahead (edge 2^l) whose extreme cannot beat the one so far
                thr = np.float64(best if is_max else -best)
                skip = cellval[0, cz, cy, cx] < thr
                code = runs[cz, cy, cx] if uni else -1
                flat = not skip and code <= UNIFORM_BASE
                rad = 0
                if skip:
                    for lev in range(1, nlev):
                        if not cellval[lev, cz, cy, cx] < thr:
                            break
                        rad = (1 << lev) - 1
                elif flat:  # the box of uniform cells ahead
                    rad = UNIFORM_BASE - code - 1
                else:  # the largest box none of whose cells can be skipped yet: march it whole
                    for lev in range(1, nlev):
                        if not cellval[nlev + lev, cz, cy, cx] >= thr:
                            break
                        rad = (1 << lev) - 1
                    if uni and -code - 1 < rad:
                        rad = -code - 1  # and look again where a uniform box may begin
                dist = cube_exit_t(gx, gy, gz, gdx, gdy, gdz, cx, cy, cz, rad, cells.block,
                                   ncx, ncy, ncz, vol.nx, vol.ny, vol.nz)
                if flat:
                    # samples k … kn-1 lie in the box (every remaining one if it reaches
                    # past the chord's end): take k, the others are k's value
                    kn = k + steps_to_skip(dist, step)
                    if not u_at(kn, j, step) < L:
                        kn = last_k(k, L, j, step) + 1
                    recheck = u_at(kn, j, step)
                    if kn > k + 1:
                        if k >= seed_lo and k <= seed_hi:  # k was the seed's
                            nuni += kn - k - overlap(k, kn - 1, seed_lo, seed_hi)
                            k = kn
                            u = recheck
                            continue
                        jump = kn
                elif not skip:
                    recheck = u + ft(dist, step)  # working precision: one type for _run
                else:
                    kn = k + steps_to_skip(dist, step)
                    un = u_at(kn, j, step)
                    if not un < L:
                        kn = last_k(k, L, j, step)
                        un = u_at(kn, j, step)
                    if kn > k:
                        nskip += kn - k - overlap(k, kn - 1, seed_lo, seed_hi)
                        k = kn
                        u = un
                        continue
            if k >= seed_lo and k <= seed_hi:  # taken already by the seed
                k = seed_hi + 1
                u = u_at(k, j, step)
                continue
            lim = recheck if skipping and recheck < L else L
            stop_k = seed_lo
            if jump >= 0:
                lim = u_after(k, j, step)  # the box's first sample alone
        kk, uu, best, best_u, ns = _run_as(vol, c, nearest, is_max, finite, gex, gey,
                                           gez, gdx, gdy, gdz, j, step, k, u, lim, stop_k, best,
                                           best_u)
        nsamp += ns
        if seeding:
            seeding = False
            seed_hi = kk - 1
            k, u = k0, u0  # the march starts from the chord's entry
        elif jump >= 0:
            nuni += jump - kk - overlap(kk, jump - 1, seed_lo, seed_hi)
            k = jump
            u = u_at(k, j, step)
            jump = -1
        else:
            k, u = kk, uu
    out[5] = nskip
    out[6] = nuni
    if not math.isfinite(best):
        out[7] = np.inf
        return nsamp
    out[7] = t0 + best_u
    project(chans, rayin, best, t0 + best_u, out)
    return nsamp


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def project(chans, rayin, best, depth, out):
    """The first entry's colour and opacity of a projected value (MIP, MinIP, average).

    Parameters
    ----------
    chans : ChannelsIn
        Its first channel's LUT, coordinates and range colours.
    rayin : RayIn
        Its ``step`` sets the working precision.
    best : float
        The projected value (data units).
    depth : float64
        Its depth (ray parameter, world units).
    out : working float array (8,)
        Written: ``out[0:4]`` ``(a·r, a·g, a·b, a)`` with the raw opacity ``a`` of the
        value, ``out[4]`` the depth; untouched where the value is not finite.
    """
    lut = chans.lut[0]
    n = lut.shape[0]
    step = rayin.step
    p = lut_pos(best, chans.norm[0, 0], chans.norm[0, 1], chans.log[0, 0] != 0, n)
    if p < 0:
        return
    pc = lut_pos(best, chans.norm[0, 2], chans.norm[0, 3], chans.log[0, 1] != 0, n)
    if pc < 0:
        pc = 0.0
    a = lut_at(lut, p, L_A, step)
    r, g, b = range_color(chans.crange, chans.crgb, chans.norm, chans.log, n, 0, best,
                          lut_at(lut, pc, L_R, step), lut_at(lut, pc, L_G, step),
                          lut_at(lut, pc, L_B, step))
    out[0] = a * r
    out[1] = a * g
    out[2] = a * b
    out[3] = a
    out[4] = depth
