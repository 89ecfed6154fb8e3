"""Sampling device functions: working-precision helpers, the seeded jitter, the
ray–box chord and trilinear / nearest interpolation of the interleaved volume.

The trilinear stencil is computed once per sample (:func:`stencil`) and serves every
component of the voxel (:func:`trilerp`): fields and gradients interleaved per voxel
share the stencil's cache lines.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, types
from numba.extending import intrinsic, overload

# LLVM fast-math flags that keep NaN/inf semantics (isfinite tests stay valid)
FASTMATH = {"contract", "arcp", "nsz", "afn"}


def ft(x, ref):  # pragma: no cover - replaced by the overload inside jitted code
    """``x`` converted to the float type of ``ref``: how a device function writes a
    constant in the working precision.

    Parameters
    ----------
    x : number
        The value.
    ref : float32 or float64 scalar or array
        Whose float type (an array's dtype) to take.

    Returns
    -------
    float32 or float64
        ``x`` in that type (float64 for any other ``ref`` type).
    """
    return x


@overload(ft)
def _ft_overload(x, ref):
    dt = ref.dtype if isinstance(ref, types.Array) else ref
    if dt == types.float32:
        return lambda x, ref: np.float32(x)
    return lambda x, ref: np.float64(x)


@intrinsic
def borrow(typingctx, arr):
    """A view of an array without its memory-info pointer (NULL); a Numba intrinsic.

    Passing the view to a function costs no reference-count atomics (a count every
    thread shares, which per ray costs more than a short ray's samples).

    Parameters
    ----------
    typingctx : numba typing context
        Supplied by ``@intrinsic``; jitted callers write ``borrow(arr)``.
    arr : array
        Any Numba array; the view is valid only while ``arr`` is alive.

    Returns
    -------
    array
        The same type, data, shape and strides as ``arr``, owning nothing.
    """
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


@njit(cache=True)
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
    """Seeded per-ray offset in [0, 1): a lowbias32 hash of (pixel, sub-sample, seed).

    Parameters
    ----------
    pixel : int
        Pixel index in the full image, ``row · width + column``.
    sub : int
        Sub-sample index within the pixel, ``sy · ss + sx``.
    seed : int
        ``render.seed``.

    Returns
    -------
    float64
        ``u`` in [0, 1), a multiple of 2⁻³².
    """
    h = _hash32(_hash32(seed) ^ _hash32(pixel * 64 + sub))
    return h / 4294967296.0


@njit(cache=True, inline="always")
def _slab(o, d, lo, hi, tmin, tmax):
    """Clip [tmin, tmax] by one slab; axis-parallel rays (d == 0) handled exactly."""
    if d == 0:
        if o < lo or o > hi:
            return tmin, tmin - 1.0  # empty, and stays empty through later slabs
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
def chord(ox, oy, oz, dx, dy, dz, box_lo, box_hi):
    """Ray–box chord by the slab test (axis-parallel rays handled without dividing by zero).

    Parameters
    ----------
    ox, oy, oz : float64
        Ray origin (world units).
    dx, dy, dz : float64
        Ray direction (world units; unit length in the renderer).
    box_lo, box_hi : float64 array (3,) or tuple of 3 float64
        Box of grid points (x, y, z, world units); faces inclusive.

    Returns
    -------
    t0, t1 : float64
        The chord ``[t0, t1]`` in the ray parameter (world units along a unit direction),
        ``t0 >= 0``; ``t1 <= t0`` means no chord (an edge or corner alone is none).
    """
    t0, t1 = _slab(ox, dx, box_lo[0], box_hi[0], 0.0, np.inf)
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
    # min/max (not branches) compile to minss/maxss
    return i, min(max(g - ft(i, g), g - g), ft(1.0, g))


@njit(cache=True, inline="always")
def nearest_index(g, n):
    """Index of the grid point nearest to a continuous index coordinate, clamped to the grid.

    Parameters
    ----------
    g : float
        Continuous index coordinate (voxels, working precision; >= −0.5 inside the box).
    n : int
        Grid points along the axis.

    Returns
    -------
    int
        ``floor(g + 0.5)`` clamped to ``[0, n − 1]``.
    """
    i = int(g + ft(0.5, g))  # g >= -0.5 inside the box: truncation is floor
    if i < 0:
        i = 0
    elif i > n - 1:
        i = n - 1
    return i


@njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def stencil(vol, gx, gy, gz):
    """The trilinear stencil at a continuous index position, shared by every component.

    Parameters
    ----------
    vol : MarchVolume
        The volume (its ``nx``, ``ny``, ``nz``, ``nc``).
    gx, gy, gz : float
        Continuous index coordinates (voxels from the first grid point, working
        precision); a coordinate slightly below 0 reads cell 0 with fraction 0.

    Returns
    -------
    b : int
        Element offset in ``vol.data`` of component 0 of the stencil's lower corner.
    fx, fy, fz : float
        Fractions in [0, 1] along x, y, z, in the float type of ``gx``.
    """
    x0, fx = _axis(gx, vol.nx)
    y0, fy = _axis(gy, vol.ny)
    z0, fz = _axis(gz, vol.nz)
    nc = vol.nc
    sy = vol.nx * nc  # loop-invariant strides: three independent products, not a chain
    return z0 * (vol.ny * sy) + y0 * sy + x0 * nc, fx, fy, fz


@njit(cache=True, inline="always")
def nearest_offset(vol, gx, gy, gz):
    """Element offset of component 0 of the voxel nearest to an index position.

    Parameters
    ----------
    vol : MarchVolume
    gx, gy, gz : float
        Continuous index coordinates (voxels, working precision).

    Returns
    -------
    int
        Offset into ``vol.data`` (:func:`nearest_index` per axis).
    """
    return ((nearest_index(gz, vol.nz) * vol.ny + nearest_index(gy, vol.ny)) * vol.nx
            + nearest_index(gx, vol.nx)) * vol.nc


@njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def trilerp(data, b, sx, sy, sz, fx, fy, fz):
    """Trilinear mix of the 8 values at element offsets ``b + {0, sx} + {0, sy} + {0, sz}``.

    The weight form ``(1 - f) a + f b`` (as cheap as ``a + f (b - a)``) cannot
    overflow: its result lies between a and b, whereas ``b - a`` of two values of
    opposite sign near float32's maximum is infinite. So the float32 working
    precision interpolates the float32 data in float32 (no conversions).

    Parameters
    ----------
    data : float32 array (N,)
        The flat interleaved volume (``MarchVolume.data``).
    b : int
        Offset of the lower corner's value (:func:`stencil`'s ``b`` plus the component).
    sx, sy, sz : int
        Element strides along x, y, z (``nc``, ``nx · nc``, ``nx · ny · nc``).
    fx, fy, fz : float
        Fractions in [0, 1] (working precision).

    Returns
    -------
    float
        The interpolated value in the float type of ``fx``.
    """
    one = ft(1.0, fx)
    ux = one - fx
    uy = one - fy
    uz = one - fz
    # unsigned indices (all are >= 0): numba then omits the negative-index wraparound
    # compare-and-select on each of the 8 loads
    c00 = ft(data[np.uint64(b)], fx) * ux + ft(data[np.uint64(b + sx)], fx) * fx
    c01 = ft(data[np.uint64(b + sy)], fx) * ux + ft(data[np.uint64(b + sy + sx)], fx) * fx
    c10 = ft(data[np.uint64(b + sz)], fx) * ux + ft(data[np.uint64(b + sz + sx)], fx) * fx
    c11 = ft(data[np.uint64(b + sz + sy)], fx) * ux + ft(data[np.uint64(b + sz + sy + sx)], fx) * fx
    c0 = c00 * uy + c01 * fy
    c1 = c10 * uy + c11 * fy
    return c0 * uz + c1 * fz


@njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def sample(vol, c, gx, gy, gz, nearest):
    """One component of the volume at a continuous index position.

    Parameters
    ----------
    vol : MarchVolume
    c : int
        Component (``0 … nc − 1``).
    gx, gy, gz : float
        Continuous index coordinates (voxels, working precision).
    nearest : bool
        Nearest-neighbour instead of trilinear interpolation.

    Returns
    -------
    float
        The sample, in the float type of ``gx``.
    """
    if nearest:
        return ft(vol.data[np.uint64(nearest_offset(vol, gx, gy, gz) + c)], gx)
    b, fx, fy, fz = stencil(vol, gx, gy, gz)
    nc = vol.nc
    return trilerp(vol.data, b + c, nc, vol.nx * nc, vol.nx * vol.ny * nc, fx, fy, fz)


@njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def sample4(vol, c, gx, gy, gz, nearest):
    """Components ``c … c+3`` (a value and its gradient) from one stencil.

    Parameters
    ----------
    vol, c : MarchVolume, int
        The volume and the first component (``c + 3 < nc``).
    gx, gy, gz, nearest
        Position and interpolation, as :func:`sample`.

    Returns
    -------
    tuple of 4 float
        Components ``c … c+3`` in the float type of ``gx`` (a field's value and its
        gradient x, y, z where the layout puts them there).
    """
    if nearest:
        o = nearest_offset(vol, gx, gy, gz) + c
        d = vol.data
        return (ft(d[np.uint64(o)], gx), ft(d[np.uint64(o + 1)], gx),
                ft(d[np.uint64(o + 2)], gx), ft(d[np.uint64(o + 3)], gx))
    b, fx, fy, fz = stencil(vol, gx, gy, gz)
    nc = vol.nc
    sy = vol.nx * nc
    sz = vol.nx * vol.ny * nc
    b += c
    d = vol.data
    return (trilerp(d, b, nc, sy, sz, fx, fy, fz), trilerp(d, b + 1, nc, sy, sz, fx, fy, fz),
            trilerp(d, b + 2, nc, sy, sz, fx, fy, fz), trilerp(d, b + 3, nc, sy, sz, fx, fy, fz))


@njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def sample_all(vol, gx, gy, gz, nearest, vals):
    """Every component at an index position into ``vals[:nc]``, from one stencil.

    Parameters
    ----------
    vol, gx, gy, gz, nearest
        As :func:`sample`.
    vals : working float array (>= nc,)
        Written in place: component ``c`` into ``vals[c]``.
    """
    nc = vol.nc
    d = vol.data
    if nearest:
        o = nearest_offset(vol, gx, gy, gz)
        for c in range(nc):
            vals[c] = d[np.uint64(o + c)]
        return
    b, fx, fy, fz = stencil(vol, gx, gy, gz)
    sy = vol.nx * nc
    sz = vol.nx * vol.ny * nc
    for c in range(nc):
        vals[c] = trilerp(d, b + c, nc, sy, sz, fx, fy, fz)
