"""Device functions of local illumination (Phong and Blinn–Phong) for the marches.

The model and its conventions are documented in :mod:`volpipe.render.shading`, which
holds the Python side (:class:`~volpipe.render.shading.Shading`, the parameter layout
``P_*``); the marches inline these functions. They live here, apart from the
``Shading`` class, so that validating a scene or building a VTK render does not import
Numba.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from .._numba_cache import install as _install_cache

_install_cache()  # cached kernels keyed by all renderer sources (see _numba_cache)

from ..shading import (LIGHT_HEADLIGHT, MODEL_NONE, MODEL_PHONG, P_KA, P_KD, P_KS,  # noqa: E402
                       P_LIGHT, P_LX, P_LY, P_LZ, P_MIN_GRAD, P_MODEL, P_SHININESS,
                       P_TWO_SIDED)
from .sampling import ft  # noqa: E402

__all__ = ["lighting_terms", "shade_straight", "shade_premultiplied"]


@njit(cache=True, inline="always")
def _pow(base, p):
    """``base ** p`` for base > 0: exact repeated squaring when p is an integer up to 256
    (the usual shininess; a libm pow costs more than the whole sample), else pow."""
    ip = int(p) if p <= 256.0 else -1
    if ip == p:
        r = ft(1.0, base)
        b = base
        while ip > 0:
            if ip & 1:
                r *= b
            b *= b
            ip >>= 1
        return r
    return base ** p


@njit(cache=True, inline="always", error_model="numpy")
def lighting_terms(params, gx, gy, gz, dx, dy, dz):
    """Multiplier and specular term of one sample, in the float type of ``gx``.

    Parameters
    ----------
    params : float array (N_PARAMS,)
        From :meth:`Shading.to_array` (in the working precision inside the renderer).
    gx, gy, gz : float
        The (trilinearly sampled) gradient at the sample, world units, x/y/z order.
    dx, dy, dz : float
        Unit ray direction (eye → sample) in world coordinates.

    Returns
    -------
    (m, s) : floats of gx's type
        Straight colour out is ``c·m + s``; premultiplied is ``(α·c)·m + α·s``.
        ``(1, 0)`` for model none or ``|∇f| ≤ min_gradient``. The squared gradient
        norm is float64 in both precisions (it overflows float32 for |∇f| > 1.8e19).
    """
    one = ft(1.0, gx)
    zero = ft(0.0, gx)
    model = int(params[P_MODEL])
    if model == MODEL_NONE:
        return one, zero
    g2 = np.float64(gx) * np.float64(gx) + np.float64(gy) * np.float64(gy) \
        + np.float64(gz) * np.float64(gz)
    gmin = np.float64(params[P_MIN_GRAD])
    if not (g2 > gmin * gmin) or not (g2 > 0.0):  # also catches NaN gradients
        return one, zero
    g = math.sqrt(g2)
    nx = ft(np.float64(gx) / g, gx)
    ny = ft(np.float64(gy) / g, gx)
    nz = ft(np.float64(gz) / g, gx)
    vx = -ft(dx, gx)
    vy = -ft(dy, gx)
    vz = -ft(dz, gx)
    if params[P_LIGHT] == LIGHT_HEADLIGHT:
        lx, ly, lz = vx, vy, vz
    else:
        lx = -ft(params[P_LX], gx)
        ly = -ft(params[P_LY], gx)
        lz = -ft(params[P_LZ], gx)
    ndv = nx * vx + ny * vy + nz * vz
    if params[P_TWO_SIDED] != 0.0:
        if ndv < 0.0:
            nx, ny, nz, ndv = -nx, -ny, -nz, -ndv
    else:
        nx, ny, nz, ndv = -nx, -ny, -nz, -ndv
    ndl = nx * lx + ny * ly + nz * lz
    ka = ft(params[P_KA], gx)
    kd = ft(params[P_KD], gx)
    ks = ft(params[P_KS], gx)
    if ndl <= 0.0:
        return ka, zero
    if ks == 0.0:
        return ka + kd * ndl, zero
    if model == MODEL_PHONG:
        # r = 2(n·l)n − l; r·v = 2(n·l)(n·v) − l·v
        base = ft(2.0, gx) * ndl * ndv - (lx * vx + ly * vy + lz * vz)
    else:
        hx = lx + vx
        hy = ly + vy
        hz = lz + vz
        h2 = hx * hx + hy * hy + hz * hz
        if h2 > 0.0:
            base = (nx * hx + ny * hy + nz * hz) / math.sqrt(h2)
        else:  # light straight against the view: no half vector, no highlight
            base = zero
    spec = _pow(base, ft(params[P_SHININESS], gx)) if base > 0.0 else zero
    return ka + kd * ndl, ks * spec


@njit(cache=True, inline="always")
def shade_straight(params, r, g, b, gx, gy, gz, dx, dy, dz):
    """Shaded straight colour ``c·m + s`` of a sample (see :func:`lighting_terms`).

    A device function in the working precision (the float type of ``gx``).

    Parameters
    ----------
    params : float array (N_PARAMS,)
        From :meth:`Shading.to_array`.
    r, g, b : float
        Straight (not premultiplied) linear colour of the sample.
    gx, gy, gz : float
        Gradient at the sample (value units per world unit, x/y/z order).
    dx, dy, dz : float
        Unit ray direction (eye → sample), world coordinates.

    Returns
    -------
    tuple of float (r, g, b)
        The shaded straight colour, unclamped.
    """
    m, s = lighting_terms(params, gx, gy, gz, dx, dy, dz)
    return r * m + s, g * m + s, b * m + s


@njit(cache=True, inline="always")
def shade_premultiplied(params, pr, pg, pb, a, gx, gy, gz, dx, dy, dz):
    """Shaded premultiplied colour ``(α·c)·m + α·s`` of a sample of opacity ``a``.

    Parameters
    ----------
    params : float array (N_PARAMS,)
        As :func:`shade_straight`.
    pr, pg, pb : float
        Premultiplied linear colour ``α·c`` of the sample (working precision).
    a : float
        Its opacity ``α`` (weights the specular term).
    gx, gy, gz, dx, dy, dz : float
        Gradient and unit ray direction, as :func:`shade_straight`.

    Returns
    -------
    tuple of float (r, g, b)
        The shaded premultiplied colour, unclamped, in the float type of ``gx``.
    """
    m, s = lighting_terms(params, gx, gy, gz, dx, dy, dz)
    sa = s * a
    return pr * m + sa, pg * m + sa, pb * m + sa
