"""Compositing and the sample model shared by the composite marches.

The sample model (the same in ``tests/naive.py``)
--------------------------------------------------
A ray ``o + t d`` (``|d| = 1``) meets the box of grid points in the chord
``[t0, t1]`` (``t0 >= 0``, float64, per ray). Along it the sample parameter
``u = t - t0`` runs over ``[0, L]``, ``L = t1 - t0``. Sample 0 is at ``u_0 = 0`` and
sample ``k >= 1`` at ``u_k = (j + k - 1) Δs`` while ``u_k < L``, with ``j = 1`` (no
jitter) or ``j = 1 - h``, ``h`` in [0, 1) a seeded hash of (pixel, sub-sample, seed).
Sample ``k`` stands for the segment ``[u_k, min(u_{k+1}, L)]``, the last one of its
true partial length, so the segments tile the chord exactly.

Precision: ``u``, the grid position ``g(u) = g_entry + u · d_index`` and every
per-sample quantity are in the working precision; the accumulators that sum over up
to millions of steps (transmittance ``T``, opacity ``A``, the colour sums, the
average's sums) are float64 in both precisions: a float32 product of 1e6 factors
loses the closed form by per cent.

Compositing keeps both ``T`` and ``A = sum T_k alpha_k``: ``T`` stays accurate near
opaque, ``A`` for opacities far below the resolution of numbers near 1.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit
from numba.extending import overload

from ..macrocells import UNIFORM_BASE, cell_of, cube_exit_t, octant_of, steps_to_skip
from .classify import L_ASTEP, L_SIGMA, lerp
from .sampling import FASTMATH, ft


@njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def ray_frame(vol, ray, ox, oy, oz, dx, dy, dz, t0, t1, h):
    """Per-ray set-up, computed in float64 and returned in the working precision.

    Parameters
    ----------
    vol : MarchVolume
        Its box and reciprocal spacing.
    ray : RayIn
        Its ``step`` sets the working precision.
    ox, oy, oz : float64
        Ray origin (world units).
    dx, dy, dz : float64
        Unit ray direction (world coordinates).
    t0, t1 : float64
        The ray's chord through the box (ray parameter, world units; ``t1 > t0 >= 0``).
    h : float64
        Jitter hash in [0, 1) (0 without jitter).

    Returns
    -------
    gex, gey, gez : float
        Grid index coordinates of the chord's entry point (voxels).
    gdx, gdy, gdz : float
        Ray direction in index units per world length (voxels per world unit).
    L : float
        Chord length ``t1 − t0`` (world units).
    j : float
        Jitter offset ``1 − h`` (module docstring).
    """
    step = ray.step
    gex = ft((ox + t0 * dx - vol.box_lo[0]) * vol.inv_sp[0], step)
    gey = ft((oy + t0 * dy - vol.box_lo[1]) * vol.inv_sp[1], step)
    gez = ft((oz + t0 * dz - vol.box_lo[2]) * vol.inv_sp[2], step)
    gdx = ft(dx * vol.inv_sp[0], step)
    gdy = ft(dy * vol.inv_sp[1], step)
    gdz = ft(dz * vol.inv_sp[2], step)
    return gex, gey, gez, gdx, gdy, gdz, ft(t1 - t0, step), ft(1.0 - h, step)


@njit(cache=True, inline="always")
def u_at(k, j, step):
    """Sample parameter ``u_k`` (module docstring).

    Parameters
    ----------
    k : int
        Sample index (>= 0).
    j : float
        Jitter offset ``1 − h`` (working precision).
    step : float
        Step ``Δs`` (world units, working precision).

    Returns
    -------
    float
        0 for ``k = 0``, else ``(j + k − 1) Δs`` (world units along the chord), in the
        working precision.
    """
    if k == 0:
        return step - step
    return (j + ft(k - 1, step)) * step


@njit(cache=True, inline="always")
def u_after(k, j, step):
    """Sample parameter ``u_{k+1}`` of a sample index ``k >= 0``.

    :func:`u_at` without its ``k = 0`` case, which ``k + 1`` never is: the same value (the
    same rounding), and no select in a sample loop.

    Parameters
    ----------
    k : int
        Sample index (>= 0).
    j, step : float
        Jitter offset and step (working precision; world units).

    Returns
    -------
    float
        ``(j + k) Δs`` (world units along the chord), in the working precision.
    """
    return (j + ft(k, step)) * step


@njit(cache=True, inline="always")
def first_full(j, step):
    """The first sample index whose segment can be a full step.

    Sample 0's segment is the jittered ``j Δs``, a full step only when ``j = 1`` (no jitter).

    Parameters
    ----------
    j, step : float
        Jitter offset and step (working precision).

    Returns
    -------
    int
        0 when ``j = 1``, else 1.
    """
    return 0 if j == ft(1.0, step) else 1


@njit(cache=True, forceinline=True)
def last_k(k, L, j, step):
    """The last sample index ``K >= k`` with ``u_K < L``.

    Parameters
    ----------
    k : int
        A sample index with ``u_k < L``.
    L, j, step : float
        Chord length, jitter offset and step (working precision; lengths in world units).

    Returns
    -------
    int
        ``K``, found from a float64 estimate and corrected with :func:`u_at` itself, so
        it agrees with the march's own parameters.
    """
    # an estimate by the reciprocal, which LLVM hoists out of a ray's loop (a division
    # per run cost more than the run's first sample); the loops below make it exact
    kl = int(np.float64(L) * (1.0 / np.float64(step)) - np.float64(j)) + 1
    if kl < k:
        kl = k
    while kl > k and not u_at(kl, j, step) < L:
        kl -= 1
    while u_at(kl + 1, j, step) < L:
        kl += 1
    return kl


@njit(cache=True)
def overlap(a, b, c, d):
    """Number of integers in both ``[a, b]`` and ``[c, d]``.

    Parameters
    ----------
    a, b, c, d : int
        Inclusive bounds.

    Returns
    -------
    int
        ``max(0, min(b, d) − max(a, c) + 1)``.
    """
    n = min(b, d) - max(a, c) + 1
    return n if n > 0 else 0


@njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def over_mix(T, A, cr, cg, cb, alpha, sig, sr, sg, sb):
    """One segment composited front to back into the float64 accumulators.

    Parameters
    ----------
    T, A, cr, cg, cb : float64
        Transmittance, opacity and premultiplied colour sums so far.
    alpha : float (working precision)
        The segment's opacity.
    sig, sr, sg, sb : float
        A mix of media: the total extinction and the extinction-weighted colour sums
        (linear RGB). One medium passes ``sig = 1.0`` and its straight colour: the
        division by the constant 1 compiles away.

    Returns
    -------
    (T, A, cr, cg, cb) : float64
        The accumulators after the segment.
    """
    ta = T * np.float64(alpha)
    w = ta / np.float64(sig)
    return T - ta, A + ta, cr + w * np.float64(sr), cg + w * np.float64(sg), cb + w * np.float64(sb)


@njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def skip_empty(empty, block, vol, k, u, L, j, step, gex, gey, gez, gdx, gdy, gdz):
    """Empty-space skipping at sample k (``volpipe.render.macrocells``).

    A sample in a cell whose value range is transparent in every channel jumps a whole
    number of steps to the first sample not guaranteed inside the box of empty cells
    ahead of the ray (``cell_runs``), never past the last sample. In a visible cell, the
    next look-up waits until the ray may have left the box of visible cells. In a box of
    uniform cells (``<= UNIFORM_BASE``: every component that matters constant, the same
    in the whole box) the samples ``k … k'-1`` guaranteed inside it are the same sample:
    the caller takes the first and adds the others in closed form (:func:`uniform_tail`).

    Parameters
    ----------
    empty : int32 array (ncz, ncy, ncx)
        ``CellsIn.empty[o]``: the ``cell_runs`` codes of the ray's octant ``o``.
    block : int
        Voxels per cell edge.
    vol : MarchVolume
    k : int
        Current sample index.
    u : float
        Its parameter ``u_k`` (working precision).
    L : float
        Chord length (world units, working precision).
    j : float
        Jitter offset (working precision).
    step : float
        Step (world units, working precision).
    gex, gey, gez : float
        Grid index coordinates of the chord's entry point (voxels, working precision).
    gdx, gdy, gdz : float
        Ray direction in index units per world length (voxels per world unit, working).

    Returns
    -------
    k', u' : int, float
        After a jump, the next sample to take (``k' > k``); in a uniform cube, the first
        sample past it (``k' > k + 1``); otherwise ``k`` and ``u`` themselves.
    recheck : float
        Parameter of the next look-up (``u'`` after a jump: the landing sample's cell
        is looked up too).
    skipped : int
        Samples jumped over.
    uniform : bool
        Samples ``k … k'−1`` lie in a cube of uniform cells.
    """
    gx = gex + u * gdx
    gy = gey + u * gdy
    gz = gez + u * gdz
    ncz, ncy, ncx = empty.shape[0], empty.shape[1], empty.shape[2]
    cx, cy, cz = cell_of(gx, gy, gz, block, ncx, ncy, ncz)
    run = empty[cz, cy, cx]
    uniform = run <= UNIFORM_BASE
    if uniform:
        rad = UNIFORM_BASE - run - 1
    else:
        rad = (run if run > 0 else -run) - 1
    dist = cube_exit_t(gx, gy, gz, gdx, gdy, gdz, cx, cy, cz, rad, block,
                       ncx, ncy, ncz, vol.nx, vol.ny, vol.nz)
    if (run < 0 and not uniform) or (uniform and not dist > step):
        return k, u, u + ft(dist, step), 0, False
    kn = k + steps_to_skip(dist, step)
    un = u_at(kn, j, step)
    if not un < L:  # land on the last sample instead (it is always evaluated)
        kn = last_k(k, L, j, step)
        un = u_at(kn, j, step)
    if uniform:
        if kn > k + 1:
            return kn, un, un, 0, True
        return k, u, un, 0, False
    if kn > k:
        return kn, un, un, kn - k, False
    return k, u, u + ft(dist, step), 0, False


@njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def _first_reaching(A, T, level, lq):
    """Smallest i >= 1 with ``A + T (1 - q^i) >= level`` (``lq = ln q < 0``), or a huge
    number when the run can never reach it."""
    rest = 1.0 - (level - A) / T  # q^i <= rest
    if not rest > 0.0:
        return 1 << 62
    x = math.log(rest) / lq
    if not x < 1e18:
        return 1 << 62
    i = int(math.ceil(x))
    return i if i >= 1 else 1


@njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def uniform_tail(T0, A0, c0r, c0g, c0b, T, A, cr, cg, cb, m, et):
    """Samples 2 … m+1 of a run of identical full-step samples in closed form.

    ``(T0, A0, c0)`` are the accumulators before the run's first sample and ``(T, A,
    c)`` after it; each further sample multiplies ``T`` by the same ``q = T / T0`` and
    adds the same straight colour ``(c - c0) / (A - A0)`` weighted by its ``T α``, so
    after i more: ``T q^i``, ``A + T (1 - q^i)``, ``c + colour · T (1 - q^i)`` (the
    sums of :func:`over_mix`, which keep ``A + T`` constant). Stops
    after the sample that reaches ``et``. All float64.

    Parameters
    ----------
    T0, A0 : float64
        Transmittance and opacity before the run's first sample.
    c0r, c0g, c0b : float64
        Premultiplied colour before it.
    T, A : float64
        Transmittance and opacity after it.
    cr, cg, cb : float64
        Premultiplied colour after it.
    m : int
        Further samples in the run.
    et : float
        Early-termination opacity (1 disables).

    Returns
    -------
    T, A, cr, cg, cb : float64
        The accumulators after the further samples composited.
    i : int
        Number of further samples composited (``<= m``).
    ih : int
        Index (1-based) of the further sample that first reached ``A >= 1/2``; 0 for
        none.
    """
    dA = A - A0
    if not dA > 0.0 or not T > 0.0:
        return T, A, cr, cg, cb, m, 0  # the run composites to nothing more
    a = dA / T0
    if not a < 1.0:
        return 0.0, A + T, cr, cg, cb, m, 0
    lq = math.log1p(-a)
    n = m
    if et < 1.0:
        ie = _first_reaching(A, T, np.float64(et), lq)
        if ie < n:
            n = ie
    Tn = T * math.exp(n * lq)
    d = T - Tn
    ih = 0
    if A < 0.5 and A + d >= 0.5:
        ih = _first_reaching(A, T, 0.5, lq)
        if ih > n:
            ih = n
    inv = 1.0 / dA
    return (Tn, A + d, cr + (cr - c0r) * inv * d, cg + (cg - c0g) * inv * d,
            cb + (cb - c0b) * inv * d, n, ih)


@njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def partial_alpha(sigma, seg):
    """Opacity of a segment of other than a full step (the first jittered or last partial one).

    Parameters
    ----------
    sigma : float
        Extinction (per world unit, working precision).
    seg : float
        The segment's length (world units).

    Returns
    -------
    float
        ``1 − exp(−sigma · seg)``, in the working precision of ``sigma``.
    """
    return -math.expm1(-sigma * seg)


@njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def step_alpha(lut, li, lf, full, u, u_next, L):
    """Opacity of a sample's segment from one LUT row.

    Parameters
    ----------
    lut : working float array (n, 6)
        One channel's LUT (columns of :mod:`.classify`).
    li, lf : int, float (working precision)
        The entry and fraction of the sample's LUT coordinate.
    full : bool
        A full step: the baked ``alpha_step``; otherwise (the first, jittered, and the
        last, partial, segment) ``1 - exp(-sigma · length)``.
    u, u_next, L : float (working precision)
        Sample parameter of this and the next sample and the chord length (world units):
        the partial segment is ``min(u_next, L) - u`` long.

    Returns
    -------
    float (working precision)
        The segment's opacity in [0, 1].
    """
    if full:
        return lerp(lut, li, lf, L_ASTEP)
    return partial_alpha(lerp(lut, li, lf, L_SIGMA), min(u_next, L) - u)


@njit(cache=True, inline="always")
def write_out(out, cr, cg, cb, A, t0, depth_u, nskip, nuni):
    """A composite march's results into the driver's ``out`` slots.

    Parameters
    ----------
    out : working float array (8,)
        Slots 0–6: premultiplied r, g, b, opacity, depth (world units along the ray; inf
        when the opacity never reached 1/2), samples skipped, samples in closed form.
    cr, cg, cb, A : float64
        The ray's colour sums and opacity.
    t0 : float64
        Ray parameter of the chord's entry (world units).
    depth_u : float (working precision)
        Sample parameter where the opacity first reached 1/2, or < 0.
    nskip, nuni : int
        Samples skipped as empty and composited in closed form.
    """
    out[0] = cr
    out[1] = cg
    out[2] = cb
    out[3] = A
    out[4] = t0 + depth_u if depth_u >= 0 else np.inf
    out[5] = nskip
    out[6] = nuni


@njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def composite_sample(T, A, cr, cg, cb, alpha, sig, r, g, b, depth_u, u, et):
    """One classified sample composited (:func:`over_mix`), the depth marked and early
    termination tested: the common tail of every composite sample loop (scalars only:
    arrays passed to an inlined function cost a reference-count call each per sample).

    Parameters
    ----------
    T, A, cr, cg, cb : float64
        The ray's accumulators.
    alpha, sig, r, g, b : float
        The segment's opacity, extinction and (extinction-weighted) colour sums, as for
        :func:`over_mix`.
    depth_u : float (working precision)
        Where the opacity first reached 1/2, or < 0.
    u : float (working precision)
        This sample's parameter (world units).
    et : float (working precision)
        Early termination opacity (>= 1: off).

    Returns
    -------
    (T, A, cr, cg, cb, depth_u, terminated)
        The accumulators after the sample, the depth mark and whether A reached ``et``.
    """
    T, A, cr, cg, cb = over_mix(T, A, cr, cg, cb, alpha, sig, r, g, b)
    if depth_u < 0 and A >= 0.5:
        depth_u = u
    return T, A, cr, cg, cb, depth_u, et < 1.0 and A >= et


def run_segment(kind, payload, vol, nearest, dx, dy, dz, gex, gey, gez, gdx, gdy, gdz, L, j,
                step, et, k, u, lim, T, A, cr, cg, cb,
                depth_u):  # pragma: no cover - resolved by the overload
    """The kind's tight sample loop, from one macrocell look-up to the next.

    Resolved at compile time to ``march_composite.run_one`` or ``march_mix.run_mix`` /
    ``run_multi``, which LLVM inlines (``forceinline``) at the one call site in
    :func:`composite_ray`. Inlining in Numba's IR instead (``inline="always"``) gives the
    same kernel but compiled the first render of ``configs/scenes/water_asteroid.yaml`` in
    63.7 s instead of 17 s; a call per run of samples costs the mixed kinds 28 % of their
    time and the one-field kind 7 %.

    Parameters
    ----------
    kind : CompositeOne, CompositeOneShaded, CompositeMix or CompositeMulti
    payload : tuple
        What the loop reads besides the volume (the march module's docstring).
    vol, nearest, dx, dy, dz, gex, gey, gez, gdx, gdy, gdz, L, j, step, et, k, u, lim, T, A, cr, cg, cb, depth_u
        As :func:`.march_composite.run_one`.

    Returns
    -------
    tuple
        ``k, u, T, A, cr, cg, cb, depth_u, samples taken, terminated``.
    """
    raise NotImplementedError


@overload(run_segment, inline="always")
def _run_segment_overload(kind, payload, vol, nearest, dx, dy, dz, gex, gey, gez, gdx, gdy, gdz,
                          L, j, step, et, k, u, lim, T, A, cr, cg, cb, depth_u):
    """The kind's tight sample loop (from one macrocell look-up to the next):
    ``(k, u, T, A, cr, cg, cb, depth_u, samples, terminated)``, see
    :func:`.march_composite.run_one`."""
    from . import march_composite, march_mix
    from .inputs import CompositeMix, CompositeMulti, CompositeOne, CompositeOneShaded
    cls = getattr(kind, "instance_class", None)
    fn = {CompositeOne: march_composite.run_one, CompositeOneShaded: march_composite.run_one,
          CompositeMix: march_mix.run_mix, CompositeMulti: march_mix.run_multi}.get(cls)
    if fn is None:
        return None

    def impl(kind, payload, vol, nearest, dx, dy, dz, gex, gey, gez, gdx, gdy, gdz, L, j, step,
             et, k, u, lim, T, A, cr, cg, cb, depth_u):
        return fn(payload, vol, nearest, dx, dy, dz, gex, gey, gez, gdx, gdy, gdz, L, j, step,
                  et, k, u, lim, T, A, cr, cg, cb, depth_u)
    return impl


@njit(cache=True, forceinline=True, error_model="numpy", fastmath=FASTMATH)
def composite_ray(kind, vol, payload, empty, block, rayin, ox, oy, oz, dx, dy, dz, t0, t1, h, out):
    """March one ray of a composite kind over its chord ``[t0, t1]``.

    Empty-space skipping and uniform cubes between runs of the kind's sample loop
    (:func:`run_segment`). It takes only the arrays it reads: each array passed costs
    two reference-count calls per ray.

    Parameters
    ----------
    kind : CompositeOne, CompositeOneShaded, CompositeMix or CompositeMulti
    vol : MarchVolume
    payload : tuple
        What the kind's sample loop reads besides the volume.
    empty : int32 array (8, ncz, ncy, ncx)
        ``CellsIn.empty``: ``cell_runs`` codes per octant (size 1: no skipping).
    block : int
        Voxels per cell edge.
    rayin : RayIn
    ox, oy, oz, dx, dy, dz, t0, t1, h : float64
        The ray, its chord and jitter hash, as :func:`ray_frame` takes them.
    out : working float array (8,)
        Written: ``out[0:4]`` premultiplied r, g, b and alpha, ``out[4]`` the depth (ray
        parameter of the first sample with ``A >= 1/2``, world units; inf for none),
        ``out[5]`` samples skipped, ``out[6]`` samples added in closed form.

    Returns
    -------
    int
        Samples taken.
    """
    gex, gey, gez, gdx, gdy, gdz, L, j = ray_frame(vol, rayin, ox, oy, oz, dx, dy, dz, t0, t1, h)
    step = rayin.step
    skipping = empty.size > 1
    runs = empty[octant_of(gdx, gdy, gdz) if skipping else 0]  # the boxes ahead of this ray
    recheck = -ft(np.inf, step)
    T = 1.0
    A = 0.0
    cr = 0.0
    cg = 0.0
    cb = 0.0
    depth_u = -ft(1.0, step)
    nsamp = 0
    nskip = 0
    nuni = 0
    k = np.int64(0)  # not a literal 0: the sample loop is compiled for one signature
    u = step - step
    one = ft(1.0, step)
    kn = k
    T0 = A0 = c0r = c0g = c0b = 0.0
    while u < L:
        run = False  # samples k … kn-1 lie in a cube of uniform cells: take the first only
        if skipping and u >= recheck:
            kn, un, recheck, sk, uniform = skip_empty(runs, block, vol, k, u, L, j, step, gex,
                                                      gey, gez, gdx, gdy, gdz)
            if sk > 0:
                nskip += sk
                k = kn
                u = un
                continue  # look the landing sample's cell up too
            if uniform:
                if k > 0 or j == one:
                    run = True
                else:  # the jittered first segment is shorter: take it alone, look again
                    recheck = u_at(k + 1, j, step)
        # one call site of the kind's loop, for a uniform run or up to the next look-up
        lim = recheck if skipping and recheck < L else L
        if run:
            T0, A0, c0r, c0g, c0b = T, A, cr, cg, cb
            lim = u_at(k + 1, j, step)
        k1, u1, T, A, cr, cg, cb, depth_u, ns, done = run_segment(
            kind, payload, vol, rayin.nearest, ft(dx, step), ft(dy, step), ft(dz, step),
            gex, gey, gez, gdx, gdy, gdz, L, j, step, rayin.et, k, u, lim, T, A, cr, cg, cb,
            depth_u)
        nsamp += ns
        if done:
            break
        if not run:
            k = k1
            u = u1
            continue
        # the others in closed form
        T, A, cr, cg, cb, n, ih = uniform_tail(T0, A0, c0r, c0g, c0b, T, A, cr, cg, cb,
                                               kn - k1, rayin.et)
        nuni += n
        if ih > 0 and depth_u < 0:
            depth_u = u_at(k1 + ih - 1, j, step)
        k = k1 + n
        u = u_at(k, j, step)
        if rayin.et < one and A >= rayin.et:
            break  # early termination inside the run
    write_out(out, cr, cg, cb, A, t0, depth_u, nskip, nuni)
    return nsamp
