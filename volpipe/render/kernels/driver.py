"""The image driver: tiles of pixels in parallel, primary rays, supersampling, and
the dispatch to the march of the scene's kind (:mod:`.inputs`).

``render_bands`` is compiled once per kind type (and precision): the overload
:func:`march` resolves the kind to its module's ``ray`` at compile time, so a scene
compiles only the march it uses.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit
from numba.extending import overload

from ..shading import MODEL_NONE, P_MODEL
from .composite import composite_ray, last_k
from .inputs import (Average, CellsIn, ChannelsIn, CompositeMix, CompositeMulti, CompositeOne,
                     CompositeOneShaded, CompositeSegments, Extreme, ExtraIn, Isosurface, MarchVolume, RayIn)
from .sampling import FASTMATH, borrow, chord, ft, jitter_u

TILE = 16  # pixel tile edge: neighbouring rays reuse cached voxels


def march(kind, vol, chans, cells, rayin, extra, ox, oy, oz, dx, dy, dz, t0, t1, h, out,
          vals):  # pragma: no cover - resolved by the overload at compile time
    """March one ray with the march of ``kind``, resolved at compile time.

    Parameters
    ----------
    kind : one of the kind tuples of :mod:`.inputs`
    vol : MarchVolume
    chans : ChannelsIn
    cells : CellsIn
    rayin : RayIn
    extra : ExtraIn
        The named inputs, arrays borrowed.
    ox, oy, oz, dx, dy, dz : float64
        Ray origin (world units) and unit direction.
    t0, t1 : float64
        Its chord (ray parameter, world units; ``t1 > t0 >= 0``).
    h : float64
        Jitter hash in [0, 1), 0 without jitter.
    out : working float array (8,)
        The march's outputs (r, g, b, a, depth, skipped, closed form); ``out[7]`` carries
        the MIP seed from one ray to the next.
    vals : working float array (2 · nc,)
        Scratch for the sampled components.

    Returns
    -------
    int
        Samples (segments) taken.
    """
    raise NotImplementedError


@overload(march, inline="always")
def _march_overload(kind, vol, chans, cells, rayin, extra, ox, oy, oz, dx, dy, dz, t0, t1, h,
                    out, vals):
    # the marches' modules when a kind first compiles, not at import: a cache hit then
    # defines none of the ~30 jitted functions of the marches it does not use
    from . import march_average, march_extreme, march_iso, march_segments
    cls = getattr(kind, "instance_class", None)
    if cls is CompositeMix or cls is CompositeMulti:
        def impl(kind, vol, chans, cells, rayin, extra, ox, oy, oz, dx, dy, dz, t0, t1, h, out,
                 vals):
            return composite_ray(kind, vol, (chans, extra, extra.shade[P_MODEL] != MODEL_NONE,
                                             vals), cells.empty, cells.block, rayin, ox, oy, oz,
                                 dx, dy, dz, t0, t1, h, out)
        return impl
    if cls is CompositeOne or cls is CompositeOneShaded:
        # only the arrays the one-field loop reads: each array passed costs two
        # reference-count calls per ray; no shading parameters (None) when unshaded
        def impl(kind, vol, chans, cells, rayin, extra, ox, oy, oz, dx, dy, dz, t0, t1, h, out,
                 vals):
            return composite_ray(kind, vol, (chans.lut[0], chans.norm[0, 0], chans.norm[0, 1],
                                             chans.log[0, 0] != 0,
                                             shade_of(kind, extra)),
                                 cells.empty, cells.block, rayin, ox, oy, oz, dx, dy, dz, t0, t1,
                                 h, out)
        return impl
    if cls is CompositeSegments:
        seg = march_segments.ray

        def impl(kind, vol, chans, cells, rayin, extra, ox, oy, oz, dx, dy, dz, t0, t1, h, out,
                 vals):
            return seg(kind, vol, chans, cells, rayin, extra, ox, oy, oz, dx, dy, dz, t0, t1, h,
                       out, vals)
        return impl
    mod = {Extreme: march_extreme, Average: march_average, Isosurface: march_iso}.get(cls)
    if mod is None:
        return None
    fn = mod.ray

    def impl(kind, vol, chans, cells, rayin, extra, ox, oy, oz, dx, dy, dz, t0, t1, h, out,
             vals):
        return fn(kind, vol, chans, cells, rayin, extra, ox, oy, oz, dx, dy, dz, t0, t1, h, out)
    return impl


def shade_of(kind, extra):  # pragma: no cover - resolved by the overload at compile time
    """The shading parameters a one-field kind's loop reads.

    Parameters
    ----------
    kind : CompositeOne or CompositeOneShaded
        The march kind (:mod:`.inputs`).
    extra : ExtraIn
        The scene's extra inputs.

    Returns
    -------
    working float array (N_PARAMS,) or None
        ``extra.shade`` when shaded; ``None`` (no lighting compiled) otherwise.
    """
    raise NotImplementedError


@overload(shade_of, inline="always")
def _shade_of_overload(kind, extra):
    """The shading parameters a one-field kind reads: ``extra.shade`` when shaded,
    ``None`` (no lighting compiled) otherwise."""
    if getattr(kind, "instance_class", None) is CompositeOneShaded:
        return lambda kind, extra: extra.shade
    return lambda kind, extra: None


@njit(cache=True)
def _borrowed(vol, chans, cells, extra):
    """The inputs with every array borrowed (:func:`.sampling.borrow`)."""
    v = MarchVolume(borrow(vol.data), vol.nc, vol.nx, vol.ny, vol.nz,
                    (vol.box_lo[0], vol.box_lo[1], vol.box_lo[2]),
                    (vol.box_hi[0], vol.box_hi[1], vol.box_hi[2]),
                    (vol.inv_sp[0], vol.inv_sp[1], vol.inv_sp[2]), vol.finite)
    c = ChannelsIn(borrow(chans.comp), borrow(chans.ccomp), borrow(chans.gcomp),
                   borrow(chans.norm), borrow(chans.log), borrow(chans.diffnorm),
                   borrow(chans.lut), borrow(chans.wu), borrow(chans.crange),
                   borrow(chans.crgb))
    m = CellsIn(borrow(cells.empty), borrow(cells.cellval), cells.block)
    e = ExtraIn(borrow(extra.shade), borrow(extra.levoy), borrow(extra.lspan),
                borrow(extra.tris), borrow(extra.tspan))
    return v, c, m, e


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def primary_ray(view, i, jc, sx, sy):
    """Primary ray of one sub-sample of an image pixel (the camera's ray model).

    Parameters
    ----------
    view : ViewIn
        Camera frame and the full image's size.
    i, jc : int
        Row and column of the pixel in the full image.
    sx, sy : int
        Stratum column and row within the pixel, ``0 … ss − 1``.

    Returns
    -------
    ox, oy, oz, dx, dy, dz : float64
        Origin (world units) and unit direction.
    """
    f = view.frame
    ss = np.float64(view.ss)
    aspect = np.float64(view.width) / np.float64(view.height)
    uu = ((jc + (sx + 0.5) / ss) * 2.0 / view.width - 1.0) * aspect
    vv = 1.0 - (i + (sy + 0.5) / ss) * 2.0 / view.height
    scale = f[12]
    if view.perspective:
        dx = f[3] + scale * (uu * f[6] + vv * f[9])
        dy = f[4] + scale * (uu * f[7] + vv * f[10])
        dz = f[5] + scale * (uu * f[8] + vv * f[11])
        nrm = math.sqrt(dx * dx + dy * dy + dz * dz)
        return f[0], f[1], f[2], dx / nrm, dy / nrm, dz / nrm
    return (f[0] + scale * (uu * f[6] + vv * f[9]), f[1] + scale * (uu * f[7] + vv * f[10]),
            f[2] + scale * (uu * f[8] + vv * f[11]), f[3], f[4], f[5])


@njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def pixel_ray(view, vol, rayin, i, jc, sx, sy):
    """One sub-sample's primary ray, its chord through the box and its jitter hash.

    Parameters
    ----------
    view : ViewIn
    vol : MarchVolume
        Its box.
    rayin : RayIn
        Jitter switch and seed.
    i, jc : int
        Row and column of the pixel in the full image.
    sx, sy : int
        Stratum column and row within the pixel.

    Returns
    -------
    ox, oy, oz, dx, dy, dz, t0, t1, h : float64
        :func:`primary_ray`, ``sampling.chord`` (``t1 <= t0``: a miss) and
        ``sampling.jitter_u`` (0 without jitter).
    """
    ox, oy, oz, dx, dy, dz = primary_ray(view, i, jc, sx, sy)
    t0, t1 = chord(ox, oy, oz, dx, dy, dz, vol.box_lo, vol.box_hi)
    h = 0.0
    if rayin.jitter and t1 > t0:
        h = jitter_u(i * view.width + jc, sy * view.ss + sx, rayin.seed)
    return ox, oy, oz, dx, dy, dz, t0, t1, h


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def _culled_samples(view, vol, rayin, i, jc):
    """Samples the rays of pixel (i, jc) would take over their chords (the count the march
    reports as taken, skipped or closed form; ``composite.last_k``)."""
    step = rayin.step
    ss = view.ss
    n = 0
    for sy in range(ss):
        for sx in range(ss):
            _, _, _, _, _, _, t0, t1, h = pixel_ray(view, vol, rayin, i, jc, sx, sy)
            if not t1 > t0:
                continue
            L = ft(t1 - t0, step)
            if L > 0:
                n += last_k(0, L, ft(1.0 - h, step), step) + 1
    return n


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def _tile(kind, i0, i1, j0, j1, view, vol_, chans_, cells_, rayin, extra_, out_rgba, out_depth,
          scratch):
    """Output pixels [i0, i1) × [j0, j1) (window coordinates); returns samples taken,
    skipped and composited in closed form. ``scratch`` is the calling thread's row of
    :func:`render_bands`' scratch."""
    vol, chans, cells, extra = _borrowed(vol_, chans_, cells_, extra_)
    step = rayin.step
    ss = view.ss
    inv_n = ft(1.0 / (ss * ss), step)
    # the march's outputs (r, g, b, a, depth, skipped, closed form) and, in out[7], what one
    # ray hands the next (the MIP march: where its extreme was, to seed the next ray); then
    # the front and back samples of every channel
    out = borrow(scratch[:8])
    vals = borrow(scratch[8:8 + 2 * max(vol.nc, 1)])
    nsamp = 0
    nskip = 0
    nuni = 0
    out[7] = np.inf
    vis = view.visible
    for oi in range(i0, i1):
        i = oi + view.row0
        for oj in range(j0, j1):
            jc = oj + view.col0
            if i < vis[2] or i > vis[3] or jc < vis[0] or jc > vis[1]:
                # no ray of this pixel meets a visible cell: nothing to composite, and its
                # samples count as skipped, as the march would have skipped them
                nskip += _culled_samples(view, vol, rayin, i, jc)
                for q in range(4):
                    out_rgba[oi, oj, q] = 0.0
                out_depth[oi, oj] = np.inf
                continue
            r = 0.0
            g = 0.0
            b = 0.0
            a = 0.0
            dep = np.inf
            for sy in range(ss):
                for sx in range(ss):
                    ox, oy, oz, dx, dy, dz, t0, t1, h = pixel_ray(view, vol, rayin, i, jc, sx,
                                                                  sy)
                    if not t1 > t0:
                        continue  # a miss costs no call (nothing to add: depth stays inf)
                    for q in range(4):
                        out[q] = 0.0
                    out[4] = np.inf
                    out[5] = 0.0
                    out[6] = 0.0
                    nsamp += march(kind, vol, chans, cells, rayin, extra, ox, oy, oz, dx, dy,
                                   dz, t0, t1, h, out, vals)
                    nskip += int(out[5])
                    nuni += int(out[6])
                    r += out[0]
                    g += out[1]
                    b += out[2]
                    a += out[3]
                    if out[4] < dep:
                        dep = out[4]
            out_rgba[oi, oj, 0] = r * inv_n
            out_rgba[oi, oj, 1] = g * inv_n
            out_rgba[oi, oj, 2] = b * inv_n
            out_rgba[oi, oj, 3] = a * inv_n
            out_depth[oi, oj] = dep
    return nsamp, nskip, nuni


def scratch_shape(threads: int, nc: int) -> tuple[int, int]:
    """Shape of :func:`render_bands`' ``scratch``.

    Parameters
    ----------
    threads : int
        Calls of :func:`render_bands` running at once (its ``stride``).
    nc : int
        Channels of the volume (``MarchVolume.nc``).

    Returns
    -------
    tuple of int
        ``(threads, n)``: ``n`` is ``8 + 2 * max(nc, 1)`` rounded up to a multiple of 16,
        plus 16, so that no two threads' rows share a 64-byte cache line (the march
        writes its outputs there for every ray).
    """
    n = 8 + 2 * max(int(nc), 1)
    return int(threads), -(-n // 16) * 16 + 16


@njit(cache=True, nogil=True, error_model="numpy", fastmath=FASTMATH)
def render_bands(kind, view, vol, chans, cells, rayin, extra, out_rgba, out_depth, out_counts,
                 scratch, first, stride):
    """Render bands ``first, first + stride, …`` of the window ``out_rgba.shape[:2]``.

    The tiles (16 × 16 pixels) are dealt out interleaved, tile t to band t % nb, so that
    every thread gets a share of the busy middle of the image. Threads are started by
    the caller (:func:`volpipe.render.api.run_kernel`), each calling this function, which
    releases the GIL: no Numba ``parallel=True`` region, whose compilation would cost
    seconds per march kind.

    Parameters
    ----------
    kind : one of the kind tuples of :mod:`.inputs`
    view, vol, chans, cells, rayin, extra : the named inputs of :mod:`.inputs`
    out_rgba : working float (h, w, 4)
        Linear RGB premultiplied, and alpha; pixel (i, j) is image pixel
        (view.row0 + i, view.col0 + j).
    out_depth : working float (h, w)
        Ray parameter (world units) of each pixel's nearest depth over its sub-samples.
    out_counts : int64 (nb, 3)
        Per band: samples taken, skipped (empty space) and composited in closed form
        (uniform cells); ``nb`` (>= 1) is the number of bands.
    scratch : working float (stride, >= 8 + 2 * max(vol.nc, 1))
        Per calling thread (row ``first``): the march's outputs and one sample per channel
        at a segment's two ends (:func:`scratch_shape`). Allocated by the caller: an
        allocation in jitted code (``np.empty``) makes every process that loads this kernel
        from the cache import ``numba.np.arrayobj`` (0.09 s measured).
    first, stride : int
        The bands this call renders.
    """
    h = out_rgba.shape[0]
    w = out_rgba.shape[1]
    ntx = (w + TILE - 1) // TILE
    nty = (h + TILE - 1) // TILE
    ntiles = ntx * nty
    nb = out_counts.shape[0]
    for band in range(first, nb, stride):
        nsamp = 0
        nskip = 0
        nuni = 0
        for tile in range(band, ntiles, nb):
            ty = tile // ntx
            tx = tile - ty * ntx
            ns, nk, nu = _tile(kind, ty * TILE, min(h, ty * TILE + TILE), tx * TILE,
                           min(w, tx * TILE + TILE), view, vol, chans, cells, rayin, extra,
                           out_rgba, out_depth, scratch[first])
            nsamp += ns
            nskip += nk
            nuni += nu
        out_counts[band, 0] = nsamp
        out_counts[band, 1] = nskip
        out_counts[band, 2] = nuni
