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
    """Continuous LUT position of a value, computed in float64 (module docstring).

    Parameters
    ----------
    v : float
        Sample value (data units, any precision).
    lo, inv : float64
        ``s(lo)`` and ``(n − 1) / (s(hi) − s(lo))`` (``ChannelsIn.norm``).
    uselog : bool
        ``s`` is log10 (values <= 0 clamp to the bottom of the range).
    n : int
        LUT entries.

    Returns
    -------
    float64
        Position in [0, n − 1] (entries, clamped); −1 for a non-finite ``v``.
    """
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
    """Entry and fraction of a LUT position.

    Parameters
    ----------
    p : float64
        Position in [0, n − 1] (:func:`lut_pos`).
    n : int
        LUT entries (>= 2).
    ref : float
        Sets the fraction's float type (the working precision).

    Returns
    -------
    i : int
        Lower entry, ``0 … n − 2``.
    f : float
        ``p − i`` in [0, 1], in the float type of ``ref``.
    """
    i = int(p)
    if i > n - 2:
        i = n - 2
    return i, ft(p - np.float64(i), ref)


@njit(cache=True, inline="always")
def lerp(row, i, f, col):
    """Linear interpolation of one column of a 2-D LUT between entries ``i`` and ``i + 1``.

    Parameters
    ----------
    row : working float array (n, columns)
        One channel's LUT (``ChannelsIn.lut[k]``).
    i : int
        Lower entry, ``0 … n − 2``.
    f : float
        Fraction in [0, 1] (working precision).
    col : int
        Column (``L_R`` … ``L_ASTEP``).

    Returns
    -------
    float
        ``row[i, col] + f (row[i + 1, col] − row[i, col])``, in the LUT's precision.
    """
    iu = np.uint64(i)  # i >= 0: no negative-index wrap-around select
    a = row[iu, col]
    return a + f * (row[iu + np.uint64(1), col] - a)


@njit(cache=True, inline="always")
def lerp3(lut, c, i, f, col):
    """:func:`lerp` of channel ``c`` of a 3-D LUT, without a per-sample view.

    Parameters
    ----------
    lut : working float array (K, n, columns)
        ``ChannelsIn.lut``.
    c : int
        Channel.
    i : int
        Lower entry, ``0 … n − 2``.
    f : float
        Fraction in [0, 1] (working precision).
    col : int
        Column.

    Returns
    -------
    float
        The interpolated entry, in the LUT's precision.
    """
    cu = np.uint64(c)
    iu = np.uint64(i)
    a = lut[cu, iu, col]
    return a + f * (lut[cu, iu + np.uint64(1), col] - a)


@njit(cache=True, inline="always")
def lut_at(row, p, col, ref):
    """One column of a 2-D LUT at a continuous position (:func:`lut_index` then :func:`lerp`).

    Parameters
    ----------
    row : working float array (n, columns)
        One channel's LUT.
    p : float64
        Position in [0, n − 1].
    col : int
        Column.
    ref : float
        Sets the fraction's float type (the working precision).

    Returns
    -------
    float
        The interpolated entry.
    """
    i, f = lut_index(p, row.shape[0], ref)
    return lerp(row, i, f, col)


@njit(cache=True, inline="always")
def range_side(v, lo, inv, uselog, n):
    """Which side of the colour range a value lies on.

    Comparisons are strict, as VTK's: a value at an end keeps the LUT's end colour.

    Parameters
    ----------
    v : float
        Colour value (data units, any precision; compared in float64).
    lo, inv : float64
        The colour coordinate's ``s(lo)`` and ``(n − 1) / (s(hi) − s(lo))``.
    uselog : bool
        ``s`` is log10 (values <= 0 lie below).
    n : int
        LUT entries.

    Returns
    -------
    int
        −1 below the range, 1 above it, 0 inside or for a non-finite ``v``.
    """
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
    """Channel ``c``'s colour, replaced by its below/above-range colour where it has one.

    Takes the arrays, not the inputs tuple: a tuple of arrays passed in the sample loop
    costs a reference count per array per sample.

    Parameters
    ----------
    crange : int64 array (K,)
        ``ChannelsIn.crange``: bit 0 below, bit 1 above.
    crgb : working float array (K, 2, 3)
        ``ChannelsIn.crgb``: the below- and above-range linear RGB.
    norm : float64 array (K, 4)
        ``ChannelsIn.norm`` (columns 2, 3: the colour coordinate).
    log : int64 array (K, 2)
        ``ChannelsIn.log`` (column 1: the colour scale).
    n : int
        LUT entries.
    c : int
        Channel.
    v : float
        The colour value (data units).
    r, g, b : float
        The LUT's colour of ``v`` (linear RGB, working precision).

    Returns
    -------
    tuple of 3 float
        ``(r, g, b)``, or the range colour where ``v`` lies outside the colour range
        on a side the entry has one for.
    """
    fl = crange[c]
    if fl == 0:
        return r, g, b
    side = range_side(v, norm[c, 2], norm[c, 3], log[c, 1] != 0, n)
    if (side < 0 and (fl & 1) != 0) or (side > 0 and (fl & 2) != 0):
        e = 0 if side < 0 else 1
        return crgb[c, e, 0], crgb[c, e, 1], crgb[c, e, 2]
    return r, g, b
