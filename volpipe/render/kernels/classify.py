"""Classification device functions: a sample's value → its LUT row.

LUT columns (``ChannelsIn.lut``, built by ``volpipe.render.api.channel_luts``):
``r, g, b`` linear RGB, ``a`` opacity per unit length, ``sigma = -ln(1 - a) / unit``
(extinction per world length, times the entry's weight) and ``alpha_step =
1 - exp(-sigma · step)``, the opacity of one full step, so full steps need no exp.

The LUT coordinate is computed in float64 in both precisions (the factor
``(n-1)/(hi-lo)`` of a range as narrow as [0, 1e-39] exceeds float32's range, and
``hi - lo`` of a range near ±float32 max overflows it); the entry index and fraction
then return to the working precision.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from .sampling import ft

L_R, L_G, L_B, L_A, L_SIGMA, L_ASTEP = 0, 1, 2, 3, 4, 5
LUT_COLUMNS = 6


@njit(cache=True, inline="always")
def lut_pos(v, lo, inv, uselog, n):
    """Continuous LUT position (float64) in [0, n-1] of value v (clamped); -1 if v is
    not finite; log10 of values <= 0 clamps to the bottom of the range."""
    x = np.float64(v)
    if not math.isfinite(x):
        return -1.0
    if uselog:
        if x > 0:
            x = math.log10(x)
        else:
            return 0.0
    p = (x - lo) * inv
    if not p > 0:
        return 0.0
    top = np.float64(n - 1)
    if p > top:
        return top
    return p


@njit(cache=True, inline="always")
def lut_index(p, n, ref):
    """Entry and fraction (in the float type of ``ref``) of LUT position p in [0, n-1]."""
    i = int(p)
    if i > n - 2:
        i = n - 2
    return i, ft(p - np.float64(i), ref)


@njit(cache=True, inline="always")
def lerp(row, i, f, col):
    """Linear interpolation of column ``col`` of a 2-D LUT ``row`` (n, columns)
    between entries i and i+1 (i >= 0)."""
    iu = np.uint64(i)  # i >= 0: no negative-index wrap-around select
    a = row[iu, col]
    return a + f * (row[iu + np.uint64(1), col] - a)


@njit(cache=True, inline="always")
def lerp3(lut, c, i, f, col):
    """:func:`lerp` of channel c of a 3-D LUT (K, n, columns), without a per-sample view."""
    cu = np.uint64(c)
    iu = np.uint64(i)
    a = lut[cu, iu, col]
    return a + f * (lut[cu, iu + np.uint64(1), col] - a)


@njit(cache=True, inline="always")
def lut_at(row, p, col, ref):
    """Column ``col`` of LUT ``row`` at float64 position p >= 0."""
    i, f = lut_index(p, row.shape[0], ref)
    return lerp(row, i, f, col)


@njit(cache=True, inline="always")
def range_side(v, lo, inv, uselog, n):
    """-1 where value v lies below the colour range, 1 above it, 0 inside or not finite
    (strict comparisons, as VTK's: a value at an end keeps the LUT's end colour)."""
    x = np.float64(v)
    if not math.isfinite(x):
        return 0
    if uselog:
        if not x > 0:
            return -1
        x = math.log10(x)
    p = (x - lo) * inv
    if p < 0:
        return -1
    if p > n - 1:
        return 1
    return 0


@njit(cache=True, inline="always")
def range_color(crange, crgb, norm, log, n, c, v, r, g, b):
    """Channel c's colour (r, g, b) replaced by its below/above-range colour where the
    colour value v lies outside the colour range and the entry has one (``ChannelsIn``'s
    ``crange``, ``crgb``, ``norm``, ``log``; ``n`` LUT entries). Takes the arrays, not the
    inputs tuple: a tuple of arrays passed in the sample loop costs a reference count per
    array per sample."""
    fl = crange[c]
    if fl == 0:
        return r, g, b
    side = range_side(v, norm[c, 2], norm[c, 3], log[c, 1] != 0, n)
    if (side < 0 and (fl & 1) != 0) or (side > 0 and (fl & 2) != 0):
        e = 0 if side < 0 else 1
        return crgb[c, e, 0], crgb[c, e, 1], crgb[c, e, 2]
    return r, g, b
