"""Device functions of the 2-D transfer functions: the exact per-sample evaluation of
Levoy contours and Kniss triangles (:mod:`volpipe.render.transfer2d` documents them and
holds the Python side and the parameter layouts). Apart from that module so that
validating a scene imports no Numba.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from .._numba_cache import install as _install_cache

_install_cache()  # cached kernels keyed by all renderer sources (see _numba_cache)

from ..transfer2d import (L_B, L_G, L_OPACITY, L_R, L_RADIUS, L_VALUE, T_B,  # noqa: E402
                          T_FALLOFF, T_G, T_GMAX, T_GMIN, T_GTOP, T_OPACITY, T_R, T_VALUE,
                          T_WIDTH)

__all__ = ["tf2d_eval", "tf2d_eval_rows", "eval_arrays"]


@njit(cache=True, inline="always")
def _levoy_opacity(f, gm, fv, r, av):
    """Levoy's eq. 3 for one surface (see the module docstring)."""
    d = abs(fv - f)
    if gm > 0.0:
        rg = r * gm
        if d <= rg:
            return av * (1.0 - d / rg)
        return 0.0
    if d == 0.0:
        return av
    return 0.0


@njit(cache=True, inline="always")
def _triangle_opacity(f, gm, v0, w, gtop, gmin, gmax, aw, falloff):
    """Opacity of one triangle widget (see the module docstring)."""
    if not (gm >= gmin and gm <= gmax):
        return 0.0
    hw = w * gm / gtop
    d = abs(f - v0)
    if hw > 0.0:
        u = d / hw
    elif d == 0.0:
        u = 0.0
    else:
        return 0.0
    if u > 1.0:
        return 0.0
    if u <= 1.0 - falloff:
        return aw
    return aw * (1.0 - u) / falloff


@njit(cache=True, inline="always")
def tf2d_eval(levoy, tris, f, gm):
    """Exact 2-D transfer function at one sample.

    Parameters
    ----------
    levoy : float64 array (n, LEVOY_COLS)
    tris : float64 array (m, TRIANGLE_COLS)
    f, gm : float
        Sample value (field units) and gradient magnitude ``|∇f|`` (field units per
        world unit), any precision; evaluated in float64.

    Returns
    -------
    r, g, b, a : float64
        Straight linear colour and opacity per opacity unit (0, 0, 0, 0 outside every
        primitive).
    """
    return tf2d_eval_rows(levoy, 0, levoy.shape[0], tris, 0, tris.shape[0], f, gm)


@njit(cache=True, inline="always")
def _add_medium(a, r, g, b, tau, sr, sg, sb, nop, orr, og, ob):
    """Fold one primitive of opacity ``a`` (> 0) and colour (r, g, b) into the mix sums:
    opaque ones are averaged apart, the others add optical depth ``-ln(1 - a)``."""
    if a >= 1.0:
        return tau, sr, sg, sb, nop + 1.0, orr + r, og + g, ob + b
    t = -math.log1p(-a)
    return tau + t, sr + t * r, sg + t * g, sb + t * b, nop, orr, og, ob


@njit(cache=True, inline="always")
def tf2d_eval_rows(levoy, l0, l1, tris, t0, t1, f, gm):
    """:func:`tf2d_eval` over some rows of the parameter arrays; a device function.

    Takes the row ranges instead of slices: a per-sample array view costs
    reference-count atomics that threads contend for.

    Parameters
    ----------
    levoy : float64 array (N, LEVOY_COLS)
        Levoy rows of all channels (:func:`pack`).
    l0, l1 : int
        Rows ``[l0, l1)`` of ``levoy`` to evaluate (one channel's span).
    tris : float64 array (M, TRIANGLE_COLS)
        Triangle rows of all channels.
    t0, t1 : int
        Rows ``[t0, t1)`` of ``tris``.
    f, gm : float
        Sample value (field units) and ``|∇f|`` (field units per world unit), any
        precision; evaluated in float64.

    Returns
    -------
    r, g, b, a : float64
        Straight linear colour and opacity per opacity unit of the primitives combined
        as media: any opaque primitive gives ``a = 1`` and the mean of the opaque ones'
        colours; else ``a = 1 − exp(−Σ τ_n)`` and the ``τ``-weighted mean colour.
    """
    f = np.float64(f)
    gm = np.float64(gm)
    tau = 0.0
    sr = 0.0
    sg = 0.0
    sb = 0.0
    nop = 0.0
    orr = 0.0
    og = 0.0
    ob = 0.0
    for i in range(l0, l1):
        a = _levoy_opacity(f, gm, levoy[i, L_VALUE], levoy[i, L_RADIUS], levoy[i, L_OPACITY])
        if a > 0.0:
            tau, sr, sg, sb, nop, orr, og, ob = _add_medium(
                a, levoy[i, L_R], levoy[i, L_G], levoy[i, L_B], tau, sr, sg, sb, nop, orr, og, ob)
    for i in range(t0, t1):
        a = _triangle_opacity(f, gm, tris[i, T_VALUE], tris[i, T_WIDTH], tris[i, T_GTOP],
                             tris[i, T_GMIN], tris[i, T_GMAX], tris[i, T_OPACITY],
                             tris[i, T_FALLOFF])
        if a > 0.0:
            tau, sr, sg, sb, nop, orr, og, ob = _add_medium(
                a, tris[i, T_R], tris[i, T_G], tris[i, T_B], tau, sr, sg, sb, nop, orr, og, ob)
    if nop > 0.0:
        return orr / nop, og / nop, ob / nop, 1.0
    if tau > 0.0:
        return sr / tau, sg / tau, sb / tau, -math.expm1(-tau)
    return 0.0, 0.0, 0.0, 0.0


@njit(cache=True)
def eval_arrays(levoy, tris, f, gm, out):
    """:func:`tf2d_eval` at every ``(f[j], gm[j])``, written to ``out[j]``.

    Parameters
    ----------
    levoy, tris : float64 ndarray (n, LEVOY_COLS), (m, TRIANGLE_COLS)
        The primitives' parameter rows (``volpipe.render.transfer2d`` layouts).
    f, gm : float64 ndarray (N,)
        Values and gradient magnitudes (field units per world unit).
    out : float64 ndarray (N, 4)
        Straight linear RGB and opacity per opacity unit, written in place.
    """
    for j in range(f.shape[0]):
        r, g, b, a = tf2d_eval(levoy, tris, f[j], gm[j])
        out[j, 0] = r
        out[j, 1] = g
        out[j, 2] = b
        out[j, 3] = a
