"""Numba ray-casting kernels: arrays and scalars in, image arrays out.

Everything here is prepared and validated by :mod:`volpipe.render.api`; nothing
here raises for user input. One source serves float32 and float64: every
floating scalar and array except the volume data (always float32) arrives in the
working precision and constants are made with :func:`_ft`; the per-ray state is
nonetheless float64 in both (see the comment at ``one`` in :func:`_ray`: the
extremes tests rely on it).

The sample model (the same in ``tests/naive.py``)
--------------------------------------------------
A ray ``o + t d`` (``|d| = 1``, ``t >= 0``) meets the box of grid points in the
chord ``[t0, t1]``. Its samples are at ``s_0 = t0`` and ``s_k = t0 + (j + k - 1) Δs``
for ``k >= 1`` while ``s_k < t1``, with ``j = 1`` (no jitter) or ``j = 1 - u``
with ``u`` in [0, 1) a seeded hash of (pixel, sub-sample, seed). Sample ``k``
stands for the segment ``[s_k, min(s_{k+1}, t1)]`` of length ``Δs_k`` — the last
one is the true partial length — so the segments tile the chord exactly.

Classification: each of ``K`` channels reads one field's value for opacity and
one (possibly another) field's value for colour, maps them to LUT positions
(linear or log10 scale; log10 of values <= 0 clamps to the bottom of the range;
non-finite samples are empty), and linearly interpolates its LUT
``[r, g, b, a, sigma]`` (linear RGB, opacity per unit length ``a`` and its
extinction ``sigma = -ln(1 - a) / unit`` per world length). Channels mix as
separate media: ``sigma = sum w_k sigma_k`` and colour
``c = sum w_k sigma_k c_k / sigma``; the segment's opacity is
``alpha = 1 - exp(-sigma Δs) = -expm1(-sigma Δs)`` — for one channel exactly
``1 - (1 - a)^(Δs / unit)``. For a full step (Δs = step) the LUT's baked
``alpha_step`` column is interpolated instead (``1 - prod(1 - alpha_step,k)``
over the channels, accumulated as ``a += (1 - a) alpha_k``), so no exp is
taken per sample; only the first (jittered) and last (partial) segments use
``expm1``. Compositing keeps both the transmittance ``T`` and the opacity
``A = sum T_k alpha_k`` (accurate near opaque and for opacities far below the
resolution of numbers near 1, respectively).

Issue-4 features ride on the same loop: per channel, the gradient of its field
is sampled trilinearly where shading or a 2-D transfer function needs it; the
exact 2-D primitives (``volpipe.render.transfer2d.tf2d_eval`` over (value, |∇f|)) add
one more medium to the channel (extinction added, colour extinction-weighted);
shading (``volpipe.render.shading.lighting_terms``) turns the channel's straight colour
``c`` into ``c·m + s``; and in composite mode a macrocell grid
(``volpipe.render.macrocells``) lets a ray jump a whole number of steps over cubes of
cells that are transparent in every channel, which leaves the image unchanged.
MIP / MinIP jump cubes of cells whose extreme cannot beat the ray's so far, after
a seed: the samples of the most promising cell on the ray, taken first.

Structure: ``render_image`` (parallel over tiles) → ``_tile`` (one tile's rays) →
``_ray`` (one ray) → ``_march_simple`` / ``_march_extreme`` (the common sample
loops, up to the next macrocell look-up) or the general per-sample loop.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange, types
from numba.extending import intrinsic, overload

from .macrocells import cell_of, cube_exit_t, steps_to_skip
from .shading import P_MODEL, MODEL_NONE, lighting_terms
from .transfer import SIGMA_MAX
from .transfer2d import tf2d_eval_rows

# Mode and option codes shared with api.py and tests/naive.py.
MODE_COMPOSITE, MODE_MIP, MODE_MINIP, MODE_AVERAGE, MODE_ISO = 0, 1, 2, 3, 4
MODES = {"composite": MODE_COMPOSITE, "mip": MODE_MIP, "minip": MODE_MINIP,
         "average": MODE_AVERAGE, "isosurface": MODE_ISO}
INTERP_TRILINEAR, INTERP_NEAREST = 0, 1
INTERPS = {"trilinear": INTERP_TRILINEAR, "nearest": INTERP_NEAREST}
PROJ_PERSPECTIVE, PROJ_ORTHO = 0, 1
# LUT columns
L_R, L_G, L_B, L_A, L_SIGMA, L_ASTEP = 0, 1, 2, 3, 4, 5
LUT_COLUMNS = 6
ISO_BISECTIONS = 40
TILE = 16  # pixel tile edge
# LLVM fast-math flags that keep NaN/inf semantics (isfinite tests stay valid)
FASTMATH = {"contract", "arcp", "nsz", "afn"}


def _ft(x, ref):  # pragma: no cover - replaced by the overload inside jitted code
    """``x`` converted to the float type of ``ref`` (a float scalar or array)."""
    return x


@overload(_ft)
def _ft_overload(x, ref):
    dt = ref.dtype if isinstance(ref, types.Array) else ref
    if dt == types.float32:
        return lambda x, ref: np.float32(x)
    return lambda x, ref: np.float64(x)


@intrinsic
def _borrow(typingctx, arr):
    """A view of array ``arr`` without its memory-info pointer (NULL), valid while
    ``arr`` is alive: passing it to a function costs no reference-count atomics."""
    if not isinstance(arr, types.Array):
        return None

    def codegen(context, builder, sig, args):
        aryty = sig.args[0]
        src = context.make_array(aryty)(context, builder, value=args[0])
        dst = context.make_array(aryty)(context, builder)
        context.populate_array(dst, data=src.data, shape=src.shape, strides=src.strides,
                               itemsize=src.itemsize, meminfo=None, parent=None)
        return dst._getvalue()
    return arr(arr), codegen


@njit(cache=True, inline="always")
def _hash32(x):
    """lowbias32 integer hash on the low 32 bits (wrapping int64 arithmetic)."""
    m = 0xFFFFFFFF
    x = x & m
    x ^= x >> 16
    x = (x * 0x7FEB352D) & m
    x ^= x >> 15
    x = (x * 0x846CA68B) & m
    x ^= x >> 16
    return x


@njit(cache=True)
def jitter_u(pixel, sub, seed):
    """Seeded per-ray offset in [0, 1): hash of (pixel index, sub-sample, seed)."""
    h = _hash32(_hash32(seed) ^ _hash32(pixel * 64 + sub))
    return h / 4294967296.0


@njit(cache=True, inline="always")
def _slab(o, d, lo, hi, tmin, tmax):
    """Clip [tmin, tmax] by one slab; axis-parallel rays (d == 0) handled exactly."""
    if d == 0:
        if o < lo or o > hi:
            return tmin, tmin - _ft(1.0, tmin)  # empty, and stays empty through later slabs
        return tmin, tmax
    a = (lo - o) / d
    b = (hi - o) / d
    if a > b:
        a, b = b, a
    if a > tmin:
        tmin = a
    if b < tmax:
        tmax = b
    return tmin, tmax


@njit(cache=True, inline="always")
def _chord(ox, oy, oz, dx, dy, dz, box_lo, box_hi):
    """Ray-box chord [t0, t1] with t0 >= 0; t1 <= t0 means no chord."""
    t0 = ox - ox  # zero in the working type
    t1 = _ft(np.inf, ox)
    t0, t1 = _slab(ox, dx, box_lo[0], box_hi[0], t0, t1)
    t0, t1 = _slab(oy, dy, box_lo[1], box_hi[1], t0, t1)
    t0, t1 = _slab(oz, dz, box_lo[2], box_hi[2], t0, t1)
    return t0, t1


@njit(cache=True, inline="always")
def _axis(g, n):
    """Lower cell index and fraction of continuous index g on an axis of n points.

    ``int()`` truncates, which equals floor for g >= 0; a g slightly below 0
    (rounding at the entry face) gives cell 0 with the fraction clamped to 0.
    """
    i = min(int(g), n - 2)
    # min/max (not branches) compile to minsd/maxsd
    return i, min(max(g - _ft(i, g), g - g), g - g + 1)


@njit(cache=True, inline="always")
def _nearest(g, n):
    i = int(g + _ft(0.5, g))  # g >= -0.5 inside the box: truncation is floor
    if i < 0:
        i = 0
    elif i > n - 1:
        i = n - 1
    return i


@njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def sample_field(flat, nx, ny, nz, f, gx, gy, gz, interp, vt):
    """Field ``f`` of the flat C-order buffer of ``data[f, z, y, x]`` at continuous
    index (gx, gy, gz), in the float type of ``vt`` (the working precision).

    One base offset serves the 8 corners (base + {0, 1, nx, nx+1}, the same +
    nx·ny). The flat view is made once per thread by the caller: creating array
    views per sample costs reference-count atomics that threads fight over.
    """
    if interp == INTERP_NEAREST:
        return _ft(flat[np.uint64(((f * nz + _nearest(gz, nz)) * ny + _nearest(gy, ny)) * nx
                                  + _nearest(gx, nx))], vt)
    b, fx, fy, fz = _corners(gx, gy, gz, nx, ny, nz)
    return _trilerp(flat, f * nz * ny * nx + b, 1, nx, nx * ny, fx, fy, fz, vt)


@njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def _corners(gx, gy, gz, nx, ny, nz):
    """Voxel index of the lower corner of the trilinear stencil and the three fractions."""
    x0, fx = _axis(gx, nx)
    y0, fy = _axis(gy, ny)
    z0, fz = _axis(gz, nz)
    return (z0 * ny + y0) * nx + x0, fx, fy, fz


@njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def _trilerp(flat, b, sx, sy, sz, fx, fy, fz, vt):
    """Trilinear mix of the 8 values at element offsets b + {0, sx} + {0, sy} + {0, sz},
    computed in the float type of ``vt``.

    The weight form ``(1 - f) a + f b`` (as cheap as ``a + f (b - a)``) cannot
    overflow: its result lies between a and b, whereas ``b - a`` of two values of
    opposite sign near float32's maximum is infinite. So the float32 working
    precision interpolates the float32 data in float32 (no conversions).
    """
    wx = _ft(fx, vt)
    wy = _ft(fy, vt)
    wz = _ft(fz, vt)
    one = _ft(1.0, vt)
    ux = one - wx
    uy = one - wy
    uz = one - wz
    # unsigned indices (all are >= 0): numba then omits the negative-index wraparound
    # compare-and-select on each of the 8 loads
    c00 = _ft(flat[np.uint64(b)], vt) * ux + _ft(flat[np.uint64(b + sx)], vt) * wx
    c01 = _ft(flat[np.uint64(b + sy)], vt) * ux + _ft(flat[np.uint64(b + sy + sx)], vt) * wx
    c10 = _ft(flat[np.uint64(b + sz)], vt) * ux + _ft(flat[np.uint64(b + sz + sx)], vt) * wx
    c11 = _ft(flat[np.uint64(b + sz + sy)], vt) * ux + _ft(flat[np.uint64(b + sz + sy + sx)], vt) * wx
    c0 = c00 * uy + c01 * wy
    c1 = c10 * uy + c11 * wy
    return c0 * uz + c1 * wz


@njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def sample_vox(flat, nf, nx, ny, nz, f, gx, gy, gz, interp, vt):
    """Field ``f`` of the flat C-order buffer of voxel-interleaved ``data[z, y, x, f]``
    (``nf`` fields) at continuous index (gx, gy, gz): the same numbers as
    :func:`sample_field` on ``data[f, z, y, x]``."""
    if interp == INTERP_NEAREST:
        return _ft(flat[np.uint64(((_nearest(gz, nz) * ny + _nearest(gy, ny)) * nx
                                   + _nearest(gx, nx)) * nf + f)], vt)
    b, fx, fy, fz = _corners(gx, gy, gz, nx, ny, nz)
    return _trilerp(flat, b * nf + f, nf, nx * nf, nx * ny * nf, fx, fy, fz, vt)


@njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def sample_all(flat, nf, nx, ny, nz, gx, gy, gz, interp, vals):
    """Every field of voxel-interleaved ``data[z, y, x, f]`` at (gx, gy, gz) into
    ``vals[:nf]`` (whose dtype is the working precision): one stencil computation,
    and the fields of a corner share a cache line."""
    if interp == INTERP_NEAREST:
        b = ((_nearest(gz, nz) * ny + _nearest(gy, ny)) * nx + _nearest(gx, nx)) * nf
        for f in range(nf):
            vals[f] = flat[np.uint64(b + f)]
        return
    b, fx, fy, fz = _corners(gx, gy, gz, nx, ny, nz)
    b *= nf
    sy = nx * nf
    sz = nx * ny * nf
    for f in range(nf):
        vals[f] = _trilerp(flat, b + f, nf, sy, sz, fx, fy, fz, vals)


@njit(cache=True, inline="always")
def _lut_pos(v, lo, inv, uselog, n):
    """Continuous LUT position in [0, n-1] of value v (clamped); -1 if v is not finite."""
    if not math.isfinite(v):
        return _ft(-1.0, lo)
    x = v
    if uselog:
        if v > 0:
            x = math.log10(v)
        else:
            return lo - lo  # log10 of values <= 0: bottom of the range
    p = (x - lo) * inv
    if not p > 0:
        return lo - lo
    top = _ft(n - 1, lo)
    if p > top:
        return top
    return p


@njit(cache=True, inline="always")
def _lut_pos64(v, lo, inv, uselog, n):
    """``_lut_pos`` in float64 (``lo``/``inv`` are float64: a range of [0, 1e-39] makes
    ``inv`` overflow float32), returned in the working type of ``v``."""
    return _ft(_lut_pos(np.float64(v), lo, inv, uselog, n), v)


@njit(cache=True, inline="always")
def _lut_idx(p, n):
    """Entry and fraction of LUT position p in [0, n-1]."""
    i = int(p)
    if i > n - 2:
        i = n - 2
    return i, p - _ft(i, p)


@njit(cache=True, inline="always")
def _lerp(lut, k, i, f, col):
    iu = np.uint64(i)  # i >= 0: no negative-index wrap-around select (as in _trilerp)
    a = lut[k, iu, col]
    return a + f * (lut[k, iu + np.uint64(1), col] - a)


@njit(cache=True, inline="always")
def _lut_at(lut, k, p, col):
    """Linear interpolation of LUT column ``col`` of channel k at position p >= 0."""
    i, f = _lut_idx(p, lut.shape[1])
    return _lerp(lut, k, i, f, col)


@njit(cache=True, inline="always")
def _bad(p):
    return p < 0


@njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def _over(T, A, cr, cg, cb, alpha, sig, sr, sg, sb):
    """One segment composited front to back: opacity ``alpha`` of a mix of extinction
    ``sig`` and extinction-weighted colour sums ``(sr, sg, sb)``; returns T, A, cr, cg, cb."""
    ta = T * alpha
    w = ta / sig
    return T * (1.0 - alpha), A + ta, cr + w * sr, cg + w * sg, cb + w * sb


@njit(cache=True, inline="always")
def _s_at(k, t0, j, step):
    """Ray parameter of sample k (see the sample model in the module docstring)."""
    if k == 0:
        return t0 + 0.0
    return t0 + (j + np.float64(k - 1)) * step


@njit(cache=True, inline="always")
def _last_k(k, t0, t1, j, step):
    """The last sample index K >= k with s_K < t1 (given s_k < t1)."""
    kl = int((t1 - t0) / step - j) + 1
    if kl < k:
        kl = k
    while kl > k and not _s_at(kl, t0, j, step) < t1:
        kl -= 1
    while _s_at(kl + 1, t0, j, step) < t1:
        kl += 1
    return kl


@njit(cache=True, inline="always")
def _overlap(a, b, c, d):
    """Number of integers in both [a, b] and [c, d]."""
    n = min(b, d) - max(a, c) + 1
    return n if n > 0 else 0


@njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def _seed_range(gx0, gy0, gz0, gdx, gdy, gdz, t0, t1, j, step, cellval, block, ncx, ncy, ncz):
    """Sample indices [lo, hi] spanning about one macrocell around the cell of largest
    ``cellval`` among those met at one-cell intervals along the chord; (-1, -2) if
    the chord is shorter than half a cell (a heuristic: any seed keeps MIP exact)."""
    speed = math.sqrt(gdx * gdx + gdy * gdy + gdz * gdz)  # index units per unit t
    if not speed > 0:
        return -1, -2
    dt = block / speed
    tp = t0 + 0.5 * dt
    top = -np.inf
    tb = t0
    while tp < t1:
        cx, cy, cz = cell_of(gx0 + tp * gdx, gy0 + tp * gdy, gz0 + tp * gdz, block, ncx, ncy, ncz)
        cv = cellval[0, cz, cy, cx]
        if cv > top:
            top = cv
            tb = tp
        tp += dt
    if top == -np.inf:
        return -1, -2
    half = int(0.5 * dt / step) + 1
    kc = int((tb - t0) / step - j) + 1
    lo = kc - half
    return (lo if lo > 0 else 0), kc + half


@njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def _over1(T, A, cr, cg, cb, alpha, r, g, b):
    """:func:`_over` for one medium of straight colour (r, g, b): no division."""
    ta = T * alpha
    return T * (1.0 - alpha), A + ta, cr + ta * r, cg + ta * g, cb + ta * b


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def _march_extreme(flat, nf, f0, nx, ny, nz, interp, is_max, finite, tie, gx0, gy0, gz0,
                   gdx, gdy, gdz, t0, j, step, k, s, lim, seed_lo, best, best_t):
    """MIP (``is_max``) / MinIP samples k, k+1, … at s, … of field ``f0`` until s >= lim
    or k reaches ``seed_lo`` (at least one); returns k, s, best, best_t, samples taken.

    ``finite``: the field has no NaN/Inf voxel, so no sample needs the test (a NaN
    never compares true anyway; only an infinite sample must be kept out).
    ``tie``: these samples precede the seed's (k < seed_lo), so one equal to the
    extreme found by the seed is the first along the ray and takes its place.
    """
    ns = 0
    while True:
        ns += 1
        v = sample_vox(flat, nf, nx, ny, nz, f0, gx0 + s * gdx, gy0 + s * gdy, gz0 + s * gdz,
                       interp, step)
        if finite or math.isfinite(v):
            if (v > best) if is_max else (v < best):
                best = v
                best_t = s
            elif tie and v == best and s < best_t:
                best_t = s
        k += 1
        s = _s_at(k, t0, j, step)
        if not s < lim or k == seed_lo:
            return k, s, best, best_t, ns


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def _march_simple(flat, nx, ny, nz, interp, gx0, gy0, gz0, gdx, gdy, gdz, t0, t1, j, step, et,
                  k, s, lim, lut, lo0, inv0, log0, T, A, cr, cg, cb, depth):
    """Composite samples k, k+1, … of the one field through channel 0 (no shading, no
    2-D primitives) until s >= lim (at least one) or early termination; returns k, s,
    T, A, cr, cg, cb, depth, samples taken, terminated."""
    n = lut.shape[1]
    one = j - j + 1
    ns = 0
    while True:
        s_next = _s_at(k + 1, t0, j, step)
        ns += 1
        v0 = sample_vox(flat, 1, nx, ny, nz, 0, gx0 + s * gdx, gy0 + s * gdy, gz0 + s * gdz,
                        interp, step)
        p = _lut_pos64(v0, lo0, inv0, log0, n)
        if not _bad(p):
            li, lf = _lut_idx(p, n)
            if (k > 0 or j == one) and s_next < t1:  # full step: baked opacity
                alpha = one * _lerp(lut, 0, li, lf, L_ASTEP)
            else:
                alpha = -math.expm1(-_lerp(lut, 0, li, lf, L_SIGMA)
                                    * ((s_next if s_next < t1 else t1) - s))
            if alpha > 0:
                T, A, cr, cg, cb = _over1(T, A, cr, cg, cb, alpha,
                                          _lerp(lut, 0, li, lf, L_R),
                                          _lerp(lut, 0, li, lf, L_G),
                                          _lerp(lut, 0, li, lf, L_B))
                if depth == np.inf and A >= 0.5:
                    depth = s
                if et < one and A >= et:
                    return k, s, T, A, cr, cg, cb, depth, ns, True
        k += 1
        s = s_next
        if not s < lim:
            return k, s, T, A, cr, cg, cb, depth, ns, False


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def _ray(ox, oy, oz, dx, dy, dz, t0, t1, u, mode, interp, step, et, iso, vol, chans, cells,
         extra, vals, out):
    """March one ray over its chord [t0, t1] (t1 > t0, from :func:`_chord`); writes
    (r, g, b, a, depth, skipped) into ``out``; returns samples taken.

    The arrays come grouped in tuples (``vol``, ``chans``, ``cells``, ``extra``; see
    :func:`_tile`), borrowed (:func:`_borrow`).
    """
    flat, nf, nx, ny, nz, box_lo, inv_sp, finite = vol
    ch_field, ch_cfield, ch_norm, ch_log, ch_diffnorm, lut = chans
    empty, cellval, block = cells
    gflat, ch_grad, shade, levoy, lspan, tris, tspan, ch_wu = extra
    zero = step - step
    # float32 + int64 unifies to float64 in numba: `one`, and with it the ray state (s, T,
    # A, the colour sums and the grid position, hence the trilinear weights), is float64
    # in both precisions. That is relied upon: a truly float32 state fails the extremes
    # suite (1e6-step transmittance, 1e-4-voxel steps, values near float32 max). The LUT
    # rows, the baked alpha_step and the outputs stay in the working precision.
    one = zero + 1
    for c in range(4):
        out[c] = zero
    out[4] = _ft(np.inf, step)
    out[5] = zero
    if mode == MODE_COMPOSITE:
        ncz, ncy, ncx = empty.shape[0], empty.shape[1], empty.shape[2]
    else:
        ncz, ncy, ncx = cellval.shape[1], cellval.shape[2], cellval.shape[3]
    # composite: skip cells transparent in every channel; MIP / MinIP: skip cells whose
    # (widened) max / -min, in `cellval`, cannot beat the extreme found so far
    skipping = (mode == MODE_COMPOSITE and empty.size > 1) or \
        ((mode == MODE_MIP or mode == MODE_MINIP) and cellval.size > 1)
    recheck = -_ft(np.inf, step)  # ray parameter from which the macrocell must be looked up
    shaded = shade[P_MODEL] != MODEL_NONE
    # The common composite case (one field and channel, colour by the opacity field's
    # position, no shading, no 2-D primitives) runs `_march_simple`: the same helpers and
    # arithmetic as the general classification below, its per-channel tests and loads
    # hoisted, compositing without the division (one medium).
    simple = (mode == MODE_COMPOSITE and nf == 1 and ch_field.shape[0] == 1 and not shaded
              and ch_cfield[0] == ch_field[0] and ch_diffnorm[0] == 0
              and not lspan[0, 1] > lspan[0, 0] and not tspan[0, 1] > tspan[0, 0])
    extreme = mode == MODE_MIP or mode == MODE_MINIP
    f0 = ch_field[0]  # the field of MIP / MinIP / average / isosurface
    lo0 = ch_norm[0, 0]
    inv0 = ch_norm[0, 1]
    log0 = ch_log[0, 0]
    gxv = zero
    gyv = zero
    gzv = zero
    nskipped = 0
    nk = ch_field.shape[0]
    n = lut.shape[1]
    j = one - u
    # continuous grid index along the ray: g(s) = g0 + s * gd
    gx0 = (ox - box_lo[0]) * inv_sp[0]
    gy0 = (oy - box_lo[1]) * inv_sp[1]
    gz0 = (oz - box_lo[2]) * inv_sp[2]
    gdx = dx * inv_sp[0]
    gdy = dy * inv_sp[1]
    gdz = dz * inv_sp[2]
    # running state per mode
    T = one  # transmittance (composite)
    A = zero  # accumulated opacity (composite)
    cr = zero
    cg = zero
    cb = zero
    best = -_ft(np.inf, step) if mode == MODE_MIP else _ft(np.inf, step)
    best_t = _ft(np.inf, step)
    vsum = zero
    lsum = zero
    prev_v = zero
    prev_t = zero
    have_prev = False
    depth = _ft(np.inf, step)
    nsamp = 0
    seed_lo = -1  # sample indices taken before the march (none)
    seed_hi = -2
    if skipping and extreme:
        # Seed the extreme with the samples around the most promising cell on the ray,
        # so that the march can skip every cell that cannot beat it from the start.
        # Exact: the march still visits every cell that could hold a sample >= the
        # seed (ties keep the first sample along the ray).
        seed_lo, seed_hi = _seed_range(gx0, gy0, gz0, gdx, gdy, gdz, t0, t1, j, step,
                                       cellval, block, ncx, ncy, ncz)
        if seed_lo >= 0:
            # through the march's own loop: the same arithmetic gives the same samples
            s = _s_at(seed_lo, t0, j, step)
            lim = _s_at(seed_hi + 1, t0, j, step)
            if lim > t1:
                lim = t1
            if s < t1:
                kk, s, best, best_t, ns = _march_extreme(
                    flat, nf, f0, nx, ny, nz, interp, mode == MODE_MIP, finite, False, gx0, gy0,
                    gz0, gdx, gdy, gdz, t0, j, step, seed_lo, s, lim, -1, best, best_t)
                nsamp += ns
                seed_hi = kk - 1
            else:
                seed_lo, seed_hi = -1, -2
    k = 0
    s = t0
    done = False
    while s < t1:
        if skipping and s >= recheck:
            gx = gx0 + s * gdx
            gy = gy0 + s * gdy
            gz = gz0 + s * gdz
            # Empty-space skipping (volpipe.render.macrocells): a sample in a cell whose value
            # range is transparent in every channel jumps a whole number of steps to the
            # first sample not guaranteed inside the cube of empty cells around it
            # (`cell_runs`), never past the last sample. In a visible cell, the next
            # look-up waits until the ray may have left the cube of visible cells.
            cx, cy, cz = cell_of(gx, gy, gz, block, ncx, ncy, ncz)
            rad = 0
            if mode == MODE_COMPOSITE:
                run = empty[cz, cy, cx]
                skip = run > 0
                rad = (run if skip else -run) - 1
            else:
                # MIP / MinIP: the largest cube (radius 2^L - 1) whose extreme cannot beat
                # the one found so far
                thr = best if mode == MODE_MIP else -best
                skip = cellval[0, cz, cy, cx] < thr
                if skip:
                    for lev in range(1, cellval.shape[0]):
                        if not cellval[lev, cz, cy, cx] < thr:
                            break
                        rad = (1 << lev) - 1
            dist = cube_exit_t(gx, gy, gz, gdx, gdy, gdz, cx, cy, cz, rad, block,
                               ncx, ncy, ncz, nx, ny, nz)
            if not skip:
                recheck = s + dist
            else:
                kn = k + steps_to_skip(dist, step)
                sn = _s_at(kn, t0, j, step)
                if sn >= t1:  # land on the last sample instead (it is always evaluated)
                    kn = _last_k(k, t0, t1, j, step)
                    sn = _s_at(kn, t0, j, step)
                if kn > k:
                    nskipped += kn - k - _overlap(k, kn - 1, seed_lo, seed_hi)
                    k = kn
                    s = sn
                    continue  # look the landing sample's cell up too
        if k >= seed_lo and k <= seed_hi:  # taken already by the MIP/MinIP seed
            k = seed_hi + 1
            s = _s_at(k, t0, j, step)
            continue
        # the samples up to the next look-up (or the end) in one tight loop
        lim = recheck if skipping and recheck < t1 else t1
        if extreme:
            k, s, best, best_t, ns = _march_extreme(
                flat, nf, f0, nx, ny, nz, interp, mode == MODE_MIP, finite, k < seed_lo, gx0, gy0,
                gz0, gdx, gdy, gdz, t0, j, step, k, s, lim, seed_lo, best, best_t)
            nsamp += ns
            continue
        if simple:
            k, s, T, A, cr, cg, cb, depth, ns, done = _march_simple(
                flat, nx, ny, nz, interp, gx0, gy0, gz0, gdx, gdy, gdz, t0, t1, j, step, et,
                k, s, lim, lut, lo0, inv0, log0, T, A, cr, cg, cb, depth)
            nsamp += ns
            if done:
                break
            continue
        gx = gx0 + s * gdx
        gy = gy0 + s * gdy
        gz = gz0 + s * gdz
        s_next = _s_at(k + 1, t0, j, step)
        seg = (s_next if s_next < t1 else t1) - s
        nsamp += 1
        if mode == MODE_COMPOSITE:
            # one field: keep the value in a register (a store to `vals` that may alias the
            # LUT loads costs as much again as the sample)
            if nf == 1:
                v0 = sample_vox(flat, 1, nx, ny, nz, 0, gx, gy, gz, interp, step)
            else:
                v0 = zero
                sample_all(flat, nf, nx, ny, nz, gx, gy, gz, interp, vals)
            # Full steps use the LUT's per-step opacity (no exp per sample); the first
            # (jittered) and last segments use their true length through sigma.
            full = (k > 0 or j == one) and s_next < t1
            sig = zero
            astep = zero  # full-step opacity of the mix, 1 - prod(1 - alpha_k), kept directly
            sr = zero
            sg = zero
            sb = zero
            for c in range(nk):
                v = v0 if nf == 1 else vals[ch_field[c]]
                p = _lut_pos64(v, ch_norm[c, 0], ch_norm[c, 1], ch_log[c, 0], n)
                if _bad(p):
                    continue
                has2d = lspan[c, 1] > lspan[c, 0] or tspan[c, 1] > tspan[c, 0]
                li, lf = _lut_idx(p, n)
                sc = _lerp(lut, c, li, lf, L_SIGMA)
                if not sc > 0:
                    if not has2d:
                        continue
                    sc = zero
                elif full:
                    astep += (one - astep) * _lerp(lut, c, li, lf, L_ASTEP)
                if ch_cfield[c] != ch_field[c] or ch_diffnorm[c]:
                    cv = v0 if nf == 1 else vals[ch_cfield[c]]
                    pc = _lut_pos64(cv, ch_norm[c, 2], ch_norm[c, 3], ch_log[c, 1], n)
                    if _bad(pc):
                        pc = zero
                    li, lf = _lut_idx(pc, n)
                qr = _lerp(lut, c, li, lf, L_R)
                qg = _lerp(lut, c, li, lf, L_G)
                qb = _lerp(lut, c, li, lf, L_B)
                gi = ch_grad[c]
                if gi >= 0:  # gradient of this entry's field, sampled trilinearly (world units)
                    gxv = sample_field(gflat, nx, ny, nz, 3 * gi, gx, gy, gz, interp, step)
                    gyv = sample_field(gflat, nx, ny, nz, 3 * gi + 1, gx, gy, gz, interp, step)
                    gzv = sample_field(gflat, nx, ny, nz, 3 * gi + 2, gx, gy, gz, interp, step)
                if has2d:
                    # exact 2-D primitives over (value, |grad f|): one more medium
                    gm = math.sqrt(gxv * gxv + gyv * gyv + gzv * gzv)
                    r2, g2, b2, a2 = tf2d_eval_rows(levoy, lspan[c, 0], lspan[c, 1],
                                                    tris, tspan[c, 0], tspan[c, 1], v, gm)
                    if a2 > 0:
                        s2 = SIGMA_MAX
                        if a2 < 1:
                            s2 = min(-math.log1p(-a2) * ch_wu[c, 1], SIGMA_MAX)
                        s2 = _ft(ch_wu[c, 0] * s2, step)
                        if s2 > 0:
                            inv = one / (sc + s2)
                            qr = (sc * qr + s2 * _ft(r2, step)) * inv
                            qg = (sc * qg + s2 * _ft(g2, step)) * inv
                            qb = (sc * qb + s2 * _ft(b2, step)) * inv
                            sc += s2
                            if full:
                                astep += (one - astep) * _ft(-math.expm1(-s2 * step), step)
                    if not sc > 0:
                        continue
                if shaded:
                    m, sp = lighting_terms(shade, gxv, gyv, gzv, dx, dy, dz)
                    qr = _ft(qr * m + sp, step)
                    qg = _ft(qg * m + sp, step)
                    qb = _ft(qb * m + sp, step)
                sig += sc
                sr += sc * qr
                sg += sc * qg
                sb += sc * qb
            if sig > 0:
                # Both the transmittance T and the opacity A = sum T_k alpha_k are kept:
                # T stays accurate near opaque, A for opacities far below the resolution
                # of numbers near 1 (1e-17 per step), which 1 - T would round away.
                if full:
                    alpha = astep
                else:
                    alpha = -math.expm1(-sig * seg)
                T, A, cr, cg, cb = _over(T, A, cr, cg, cb, alpha, sig, sr, sg, sb)
                if depth == _ft(np.inf, step) and A >= _ft(0.5, step):
                    depth = s
                if et < one and A >= et:
                    break
        else:  # one field: the first transfer entry's
            v = sample_vox(flat, nf, nx, ny, nz, f0, gx, gy, gz, interp, step)
            if math.isfinite(v):
                if mode == MODE_AVERAGE:
                    vsum += v * seg
                    lsum += seg
                else:  # MODE_ISO: first sign change of v - iso between samples
                    if have_prev and ((prev_v < iso) != (v < iso)):
                        a_t = prev_t
                        b_t = s
                        a_low = prev_v < iso
                        for _ in range(ISO_BISECTIONS):
                            m_t = (a_t + b_t) * _ft(0.5, step)
                            mv = sample_vox(flat, nf, nx, ny, nz, ch_field[0], gx0 + m_t * gdx,
                                              gy0 + m_t * gdy, gz0 + m_t * gdz, interp, step)
                            if (mv < iso) == a_low:
                                a_t = m_t
                            else:
                                b_t = m_t
                        best_t = (a_t + b_t) * _ft(0.5, step)
                        best = iso
                        break
                    prev_v = v
                    prev_t = s
                    have_prev = True
            else:
                have_prev = False
        k += 1
        s = s_next
    out[5] = _ft(nskipped, step)
    if mode == MODE_COMPOSITE:
        out[0] = cr
        out[1] = cg
        out[2] = cb
        out[3] = A
        out[4] = depth
        return nsamp
    if mode == MODE_AVERAGE:
        if lsum > 0:
            best = vsum / lsum
            best_t = t0
        else:
            return nsamp
    if not math.isfinite(best):
        return nsamp
    p = _lut_pos64(best, ch_norm[0, 0], ch_norm[0, 1], ch_log[0, 0], n)
    if _bad(p):
        return nsamp
    pc = _lut_pos64(best, ch_norm[0, 2], ch_norm[0, 3], ch_log[0, 1], n)
    if _bad(pc):
        pc = zero
    a = one if mode == MODE_ISO else _lut_at(lut, 0, p, L_A)
    qr = _lut_at(lut, 0, pc, L_R)
    qg = _lut_at(lut, 0, pc, L_G)
    qb = _lut_at(lut, 0, pc, L_B)
    if mode == MODE_ISO and shaded and ch_grad[0] >= 0:
        gx = gx0 + best_t * gdx
        gy = gy0 + best_t * gdy
        gz = gz0 + best_t * gdz
        gi = ch_grad[0]
        m, sp = lighting_terms(shade, sample_field(gflat, nx, ny, nz, 3 * gi, gx, gy, gz, interp, step),
                               sample_field(gflat, nx, ny, nz, 3 * gi + 1, gx, gy, gz, interp, step),
                               sample_field(gflat, nx, ny, nz, 3 * gi + 2, gx, gy, gz, interp, step),
                               dx, dy, dz)
        qr = _ft(qr * m + sp, step)
        qg = _ft(qg * m + sp, step)
        qb = _ft(qb * m + sp, step)
    out[0] = a * qr
    out[1] = a * qg
    out[2] = a * qb
    out[3] = a
    out[4] = best_t
    return nsamp


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def _tile(i0, i1, j0, j1, mode, interp, projection, cam, width, height, ss,
          data, box_lo, box_hi, inv_sp, ch_field, ch_cfield, ch_norm, ch_log, ch_diffnorm, lut,
          step, et, jitter, seed, iso, finite, empty, cellval, block, grads, ch_grad, shade,
          levoy, lspan, tris, tspan, ch_wu, out_rgba, out_depth):
    """Pixels [i0, i1) x [j0, j1) of :func:`render_image`; returns samples taken, skipped.

    Every array goes to the ray march borrowed (:func:`_borrow`): a call that passes
    an array increments and decrements its reference count, atomics on a count that
    every thread shares, which per ray cost more than a short ray's samples.
    """
    aspect = _ft(width, step) / _ft(height, step)
    scale = cam[12]
    inv_n = _ft(1.0, step) / _ft(ss * ss, step)
    nz, ny, nx, nf = data.shape[0], data.shape[1], data.shape[2], data.shape[3]
    flat = data.reshape(nz * ny * nx * nf)  # one view per call (see sample_field)
    gflat = grads.reshape(grads.size)
    vals_ = np.empty(nf, dtype=box_lo.dtype)
    out_ = np.empty(6, dtype=box_lo.dtype)
    vals = _borrow(vals_)
    out = _borrow(out_)
    vol = (_borrow(flat), nf, nx, ny, nz, _borrow(box_lo), _borrow(inv_sp), finite != 0)
    chans = (_borrow(ch_field), _borrow(ch_cfield), _borrow(ch_norm), _borrow(ch_log),
             _borrow(ch_diffnorm), _borrow(lut))
    cells = (_borrow(empty), _borrow(cellval), block)
    extra = (_borrow(gflat), _borrow(ch_grad), _borrow(shade), _borrow(levoy), _borrow(lspan),
             _borrow(tris), _borrow(tspan), _borrow(ch_wu))
    nsamp = 0
    nskip = 0
    for i in range(i0, i1):
        for jcol in range(j0, j1):
            r = step - step
            g = r
            b = r
            a = r
            dep = _ft(np.inf, step)
            for sy in range(ss):
                for sx in range(ss):
                    uu = ((_ft(jcol, step) + (_ft(sx, step) + _ft(0.5, step)) / _ft(ss, step))
                          * _ft(2.0, step) / _ft(width, step) - _ft(1.0, step)) * aspect
                    vv = _ft(1.0, step) - (_ft(i, step) + (_ft(sy, step) + _ft(0.5, step)) / _ft(ss, step)) \
                        * _ft(2.0, step) / _ft(height, step)
                    if projection == PROJ_PERSPECTIVE:
                        dx = cam[3] + scale * (uu * cam[6] + vv * cam[9])
                        dy = cam[4] + scale * (uu * cam[7] + vv * cam[10])
                        dz = cam[5] + scale * (uu * cam[8] + vv * cam[11])
                        nrm = math.sqrt(dx * dx + dy * dy + dz * dz)
                        dx /= nrm
                        dy /= nrm
                        dz /= nrm
                        ox = cam[0]
                        oy = cam[1]
                        oz = cam[2]
                    else:
                        dx = cam[3]
                        dy = cam[4]
                        dz = cam[5]
                        ox = cam[0] + scale * (uu * cam[6] + vv * cam[9])
                        oy = cam[1] + scale * (uu * cam[7] + vv * cam[10])
                        oz = cam[2] + scale * (uu * cam[8] + vv * cam[11])
                    t0, t1 = _chord(ox, oy, oz, dx, dy, dz, box_lo, box_hi)
                    if not t1 > t0:
                        continue  # a miss costs no call (nothing to add: depth stays inf)
                    u = step - step
                    if jitter:
                        u = _ft(jitter_u(i * width + jcol, sy * ss + sx, seed), step)
                    nsamp += _ray(ox, oy, oz, dx, dy, dz, t0, t1, u, mode, interp, step, et, iso,
                                  vol, chans, cells, extra, vals, out)
                    nskip += int(out[5])
                    r += out[0]
                    g += out[1]
                    b += out[2]
                    a += out[3]
                    if out[4] < dep:
                        dep = out[4]
            out_rgba[i, jcol, 0] = r * inv_n
            out_rgba[i, jcol, 1] = g * inv_n
            out_rgba[i, jcol, 2] = b * inv_n
            out_rgba[i, jcol, 3] = a * inv_n
            out_depth[i, jcol] = dep
    return nsamp, nskip


@njit(cache=True, parallel=True, error_model="numpy", fastmath=FASTMATH)
def render_image(mode, interp, projection, cam, width, height, ss,
                 data, box_lo, box_hi, inv_sp,
                 ch_field, ch_cfield, ch_norm, ch_log, ch_diffnorm, lut,
                 step, et, jitter, seed, iso, finite, empty, cellval, block,
                 grads, ch_grad, shade, levoy, lspan, tris, tspan, ch_wu,
                 out_rgba, out_depth, out_samples, out_skipped):
    """Render all pixels (parallel over rows).

    Parameters
    ----------
    mode, interp, projection : int
        Codes ``MODE_*``, ``INTERP_*``, ``PROJ_*``.
    cam : ndarray (13,)
        position(3), forward(3), right(3), up(3), scale: tan(view_angle/2) for
        perspective or parallel_scale for orthographic.
    width, height, ss : int
        Image size and supersampling (ss × ss strata per pixel).
    data : float32 ndarray (nz, ny, nx, F)
        The fields interleaved voxel by voxel (one gather fetches every field).
    box_lo, box_hi, inv_sp : ndarray (3,)
        Box of grid points (x, y, z) and reciprocal spacing.
    ch_field, ch_cfield : int64 ndarray (K,)
        Per channel: field index for opacity and for colour.
    ch_norm : float64 ndarray (K, 4)
        ``lo, (n-1)/(hi-lo)`` in scale space for opacity, then for colour (float64
        in both precisions: the factor can exceed float32's range).
    ch_log : int64 ndarray (K, 2)
        1 where the opacity / colour scale is log10.
    ch_diffnorm : int64 ndarray (K,)
        1 where the colour LUT position differs from the opacity one (other range/scale).
    lut : ndarray (K, n, 6)
        ``r, g, b, a, sigma, alpha_step`` per entry: linear RGB, opacity per unit,
        weighted extinction per world length and the opacity of one full step.
    step : float
        Step length in world units.
    et : float
        Early-termination opacity (1 disables).
    jitter, seed : int
    iso : float
        Isovalue (isosurface mode).
    finite : int
        1 when no field has a NaN/Inf voxel (MIP / MinIP then test no sample).
    out_rgba : ndarray (height, width, 4); out_depth : (height, width);
    empty : int32 ndarray (ncz, ncy, ncx)
        ``volpipe.render.macrocells.cell_runs`` of the macrocells transparent in every
        channel (composite only): > 0 empty, < 0 visible, the magnitude the Chebyshev
        radius + 1 of the cube of cells of the same kind; shape (1, 1, 1) disables
        skipping.
    cellval : float64 ndarray (L, ncz, ncy, ncx)
        MIP: per-cell max widened up; MinIP: minus the per-cell min widened down;
        level ``l`` holds the extreme over the cube of cells within Chebyshev radius
        ``2^l - 1`` (``volpipe.render.macrocells.dilate_max``); shape (1, 1, 1, 1)
        disables. A cube whose value cannot beat the ray's extreme so far is skipped
        like an empty one (the result is unchanged).
    block : int
        Voxels per macrocell edge.
    grads : float32 ndarray (G, 3, nz, ny, nx)
        Gradients (x, y, z components, world units) of the fields that need them.
    ch_grad : int64 ndarray (K,)
        Index into ``grads`` per channel, -1 for none.
    shade : float64 ndarray (volpipe.render.shading.N_PARAMS,)
        ``Shading.to_array()``; model none disables shading.
    levoy, lspan, tris, tspan : float64 (L, 6), int64 (K, 2), float64 (M, 10), int64 (K, 2)
        2-D transfer-function primitives and each channel's rows of them
        (``volpipe.render.transfer2d.pack``).
    ch_wu : float64 ndarray (K, 2)
        Weight and 1 / opacity_unit per channel (for the 2-D primitives' extinction).
    out_samples, out_skipped : int64 ndarray (nb,)
        Samples taken and skipped per band of tiles; ``nb`` (>= 1) sets how
        many interleaved bands the tiles are dealt into (the parallel grain).
    """
    # TILE x TILE pixel tiles (neighbouring rays reuse cached voxels), dealt out
    # interleaved (tile t to band t % nb) so the static schedule of prange gives
    # every thread a share of the busy middle of the image.
    ntx = (width + TILE - 1) // TILE
    nty = (height + TILE - 1) // TILE
    ntiles = ntx * nty
    nb = out_samples.shape[0]
    for band in prange(nb):
        nsamp = 0
        nskip = 0
        for tile in range(band, ntiles, nb):
            ty = tile // ntx
            tx = tile - ty * ntx
            ns, nk = _tile(ty * TILE, min(height, ty * TILE + TILE), tx * TILE,
                           min(width, tx * TILE + TILE), mode, interp, projection, cam, width,
                           height, ss, data, box_lo, box_hi, inv_sp, ch_field, ch_cfield, ch_norm,
                           ch_log, ch_diffnorm, lut, step, et, jitter, seed, iso, finite, empty,
                           cellval, block, grads, ch_grad, shade, levoy, lspan, tris, tspan,
                           ch_wu, out_rgba, out_depth)
            nsamp += ns
            nskip += nk
        out_samples[band] = nsamp
        out_skipped[band] = nskip
