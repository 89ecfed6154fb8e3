"""Pre-integrated segments: device functions (tables built by
``volpipe.render.preintegration``).

A segment from LUT position ``pf`` (front sample) to ``pb`` (back sample), the
coordinate assumed linear along it: its optical depth from the channel's cumulative
extinction integral (exact for the LUT's piecewise-linear extinction, the parts
beyond the LUT's ends at the end entries' extinction), and its mean colour from the
channel's (front, back) table, or the LUT's colour at the mid value when the two
positions are less than one table bin apart (the single-value closed form: a
constant field gives what post-classification gives).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..transfer import SIGMA_MAX

#: Optical depth of an opaque segment: finite, so that extinction-weighted colours
#: (``tau · colour / tau``) stay defined.
TAU_OPAQUE = SIGMA_MAX


@njit(cache=True, inline="always")
def raw_pos(v, lo, inv, uselog):
    """LUT position of a value, not clamped, in float64.

    Parameters
    ----------
    v, lo, inv, uselog
        As :func:`.classify.lut_pos`; log10 of values <= 0 gives position 0, as the
        look-up does.

    Returns
    -------
    float64
        ``(s(v) − lo) · inv`` (entries; may lie outside [0, n − 1]); NaN for a non-finite
        ``v``.
    """
    x = np.float64(v)
    if not math.isfinite(x):
        return np.nan
    if uselog:
        if x > 0:
            x = math.log10(x)
        else:
            return 0.0
    return (x - lo) * inv


@njit(cache=True, inline="always")
def clamp_pos(p, n):
    """A LUT position clamped to the table.

    Parameters
    ----------
    p : float64
        Position (entries).
    n : int
        LUT entries.

    Returns
    -------
    float64
        ``min(max(p, 0), n − 1)``.
    """
    return min(max(p, 0.0), np.float64(n - 1))


@njit(cache=True, inline="always")
def _sig(sig, p, n):
    i = min(int(p), n - 2)
    a = sig[i]
    return a + (p - i) * (sig[i + 1] - a)


@njit(cache=True, inline="always")
def _inside(cum, sig, a, b, n):
    """∫_a^b sigma dp for 0 <= a <= b <= n − 1 crossing no opaque interval; the
    partial intervals at both ends integrated locally (no cancellation when b − a
    is tiny)."""
    ia = min(int(a), n - 2)
    ib = min(int(b), n - 2)
    sa = _sig(sig, a, n)
    sb = _sig(sig, b, n)
    if ia == ib:
        return (b - a) * 0.5 * (sa + sb)
    return ((ia + 1 - a) * 0.5 * (sa + sig[ia + 1]) + (cum[ib] - cum[ia + 1])
            + (b - ib) * 0.5 * (sig[ib] + sb))


@njit(cache=True)
def segment_tau(cum, opq, sig, pf, pb, length):
    """Optical depth of a segment whose LUT position runs linearly from ``pf`` to ``pb``.

    Parameters
    ----------
    cum : float64 array (n,)
        The channel's ``PreintTable.cum`` (cumulative extinction integral).
    opq : int64 array (n,)
        Its ``PreintTable.opq`` (opaque intervals below each entry).
    sig : float64 array (n,)
        Its extinction per world length at the LUT entries.
    pf, pb : float64
        Front and back LUT positions (:func:`raw_pos`: finite, not clamped).
    length : float
        The segment's length (world units).

    Returns
    -------
    float64
        ``τ`` (dimensionless), at most :data:`TAU_OPAQUE`; an opaque segment (any overlap
        with an ``a = 1`` interval) gives :data:`TAU_OPAQUE`.
    """
    n = sig.shape[0]
    top = np.float64(n - 1)
    lo = min(pf, pb)
    hi = max(pf, pb)
    inside_one = lo >= 0.0 and hi <= top and min(int(lo), n - 2) == min(int(hi), n - 2)
    if hi <= 0.0 or lo >= top or inside_one:
        # one linear piece of sigma: the integral is the mid value's (exact)
        s = _sig(sig, clamp_pos(0.5 * (lo + hi), n), n)
        return min(s * length, TAU_OPAQUE) if s < SIGMA_MAX else TAU_OPAQUE
    below = min(hi, 0.0) - min(lo, 0.0)
    above = max(hi, top) - max(lo, top)
    if (below > 0 and sig[0] >= SIGMA_MAX) or (above > 0 and sig[n - 1] >= SIGMA_MAX):
        return TAU_OPAQUE
    clo = clamp_pos(lo, n)
    chi = clamp_pos(hi, n)
    ins = 0.0
    if chi > clo:
        if opq[int(math.ceil(chi))] - opq[int(clo)] > 0:
            return TAU_OPAQUE
        ins = _inside(cum, sig, clo, chi, n)
    tau = length * (sig[0] * below + ins + sig[n - 1] * above) / (hi - lo)
    return min(tau, TAU_OPAQUE)


@njit(cache=True, inline="always")
def table_color(ctab, c, x, y):
    """Bilinear mean colour from one channel's (front, back) table.

    Parameters
    ----------
    ctab : working float array (K, N, N, 3)
        ``CompositeSegments.ctab``.
    c : int
        Channel.
    x, y : float64
        Table coordinates of the front and back samples, in [0, N − 1].

    Returns
    -------
    tuple of 3 float64
        The segment's mean straight linear colour ``C / alpha``.
    """
    nt = ctab.shape[1]
    i = min(int(x), nt - 2)
    jj = min(int(y), nt - 2)
    fx = x - i
    fy = y - jj
    cu = np.uint64(c)
    iu = np.uint64(i)
    ju = np.uint64(jj)
    one = np.uint64(1)
    out0 = 0.0
    out1 = 0.0
    out2 = 0.0
    for ch in range(3):
        chu = np.uint64(ch)
        a = ctab[cu, iu, ju, chu] * (1 - fy) + ctab[cu, iu, ju + one, chu] * fy
        b = ctab[cu, iu + one, ju, chu] * (1 - fy) + ctab[cu, iu + one, ju + one, chu] * fy
        v = a * (1 - fx) + b * fx
        if ch == 0:
            out0 = v
        elif ch == 1:
            out1 = v
        else:
            out2 = v
    return out0, out1, out2
