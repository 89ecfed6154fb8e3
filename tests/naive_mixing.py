"""Naive reference: mixing several fields' transfer-function results at one sample.

The renderer applies this rule inline in its kernels (volpipe/render/kernels/classify.py,
on per-world-length extinctions from its LUTs); this module is the rule written out on its
own, checked against closed forms in tests/test_mixing.py. It was volpipe.render.mixing,
which nothing in the package used.

The fields are treated as physically separate media sharing the sample's volume
(extinction adds, emission is extinction-weighted). For field ``i`` with straight
linear colour ``c_i``, opacity ``α_i`` over the step ``Δs`` and weight ``w_i ≥ 0``::

    σ_i = −ln(1 − α_i) / Δs              (extinction coefficient)
    σ   = Σ w_i σ_i
    c   = Σ w_i σ_i c_i / σ               (extinction-weighted mean colour)
    α   = 1 − exp(−σ Δs)

``Δs`` cancels: with optical depths ``τ_i = σ_i Δs = −ln(1 − α_i)`` the rule is
``τ = Σ w_i τ_i``, ``c = Σ w_i τ_i c_i / τ``, ``α = 1 − exp(−τ)``; so the kernels work
on optical depths of the step and never divide by Δs. With per-unit opacities
``a_i`` (docs/architecture.md), ``τ_i = −(Δs/unit_i)·ln(1 − a_i)`` (:func:`optical_depth`), which
equals ``−ln(1 − α_i)`` for the corrected ``α_i = 1 − (1 − a_i)^(Δs/unit_i)``.

A weight scales a field's density: ``w = 2`` turns its step opacity into
``1 − (1 − α)^2``; ``w = 0`` switches the field off. Levoy's rule for several
isovalue surfaces, ``α = 1 − Π(1 − α_n)``, is this rule with unit weights.

Edge cases (never NaN):

- ``α_i = 1`` (``τ_i = ∞``, opaque) with ``w_i > 0``: the result is opaque
  (``α = 1``) and its colour is the ``w``-weighted mean of the opaque fields'
  colours only (the limit in which their extinctions grow at equal rates); the
  non-opaque fields do not tint it.
- ``σ = 0`` (every field transparent or off): ``α = 0`` and colour ``(0, 0, 0)``.
- ``α_i ≤ 0`` or ``w_i ≤ 0`` adds nothing; ``α_i`` is clipped to ``[0, 1]``.

"Opacity from one field, colour from another" is not a different mixing rule: the
field entry takes ``c_i`` from the other field's colour map at the same sample and
``α_i`` from its own opacity (scene key ``color_from``); it then mixes as above.

The accumulator is a float64 array of length :data:`ACC_SIZE` that a kernel
allocates once per thread (or row) and resets per sample with :func:`mix_reset`.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["ACC_SIZE", "optical_depth", "alpha_to_depth", "mix_reset", "mix_add",
           "mix_result", "combine_two", "mix_extinction"]

# acc layout: τ sum, Σ wτc (rgb), opaque weight sum, Σ w c over opaque (rgb)
ACC_SIZE = 8


@njit(cache=True, inline="always")
def optical_depth(a, ds_over_unit):
    """τ of a step of ``ds_over_unit`` opacity units at per-unit opacity ``a``
    (``inf`` for ``a ≥ 1``, 0 for ``a ≤ 0``)."""
    a = np.float64(a)
    if not (a > 0.0):
        return 0.0
    if a >= 1.0:
        return math.inf
    return -np.float64(ds_over_unit) * math.log1p(-a)


@njit(cache=True, inline="always")
def alpha_to_depth(alpha):
    """τ = −ln(1 − α) of a step opacity (``inf`` at 1, 0 at ≤ 0)."""
    return optical_depth(alpha, 1.0)


@njit(cache=True, inline="always")
def mix_reset(acc):
    for i in range(ACC_SIZE):
        acc[i] = 0.0


@njit(cache=True, inline="always")
def mix_add(acc, r, g, b, tau, w):
    """Add a medium of straight colour (r, g, b), optical depth ``tau`` and weight ``w``."""
    if not (w > 0.0) or not (tau > 0.0):
        return
    if math.isinf(tau):
        acc[4] += w
        acc[5] += w * r
        acc[6] += w * g
        acc[7] += w * b
    else:
        wt = w * tau
        acc[0] += wt
        acc[1] += wt * r
        acc[2] += wt * g
        acc[3] += wt * b


@njit(cache=True, inline="always")
def mix_result(acc):
    """(r, g, b, α) of the mixture: straight colour and step opacity."""
    if acc[4] > 0.0:
        inv = 1.0 / acc[4]
        return acc[5] * inv, acc[6] * inv, acc[7] * inv, 1.0
    tau = acc[0]
    if tau > 0.0:
        inv = 1.0 / tau
        return acc[1] * inv, acc[2] * inv, acc[3] * inv, -math.expm1(-tau)
    return 0.0, 0.0, 0.0, 0.0


@njit(cache=True, inline="always")
def combine_two(r1, g1, b1, a1, r2, g2, b2, a2):
    """Mix two media given by straight colour and opacity (of the same step or the
    same opacity unit): α = 1 − (1 − a1)(1 − a2), colour extinction-weighted.
    Used to combine a field's 1-D transfer function with its 2-D primitives."""
    t1 = alpha_to_depth(a1)
    t2 = alpha_to_depth(a2)
    o1 = math.isinf(t1)
    o2 = math.isinf(t2)
    if o1 or o2:
        if o1 and o2:
            return 0.5 * (r1 + r2), 0.5 * (g1 + g2), 0.5 * (b1 + b2), 1.0
        if o1:
            return r1, g1, b1, 1.0
        return r2, g2, b2, 1.0
    t = t1 + t2
    if not (t > 0.0):
        return 0.0, 0.0, 0.0, 0.0
    inv = 1.0 / t
    return ((t1 * r1 + t2 * r2) * inv, (t1 * g1 + t2 * g2) * inv, (t1 * b1 + t2 * b2) * inv,
            -math.expm1(-t))


@njit(cache=True)
def _mix_arrays(colors, alphas, weights, out_rgb, out_a):
    nf, n = alphas.shape
    acc = np.zeros(ACC_SIZE)
    for j in range(n):
        mix_reset(acc)
        for i in range(nf):
            mix_add(acc, colors[i, j, 0], colors[i, j, 1], colors[i, j, 2],
                    alpha_to_depth(alphas[i, j]), weights[i])
        r, g, b, a = mix_result(acc)
        out_rgb[j, 0] = r
        out_rgb[j, 1] = g
        out_rgb[j, 2] = b
        out_a[j] = a


def mix_extinction(colors, alphas, weights=None):
    """Mix per-field samples by summed extinction (array form of the kernel rule).

    Parameters
    ----------
    colors : array_like, shape (n_fields, ..., 3)
        Straight linear RGB per field and sample.
    alphas : array_like, shape (n_fields, ...)
        Step opacities in [0, 1] (values outside are clipped).
    weights : array_like, shape (n_fields,), optional
        Per-field weights ≥ 0 (default 1).

    Returns
    -------
    rgb : ndarray, shape (..., 3), float64 — straight colour of the mixture
    alpha : ndarray, shape (...), float64 — step opacity of the mixture
    """
    a = np.asarray(alphas, dtype=np.float64)
    c = np.asarray(colors, dtype=np.float64)
    if a.ndim < 1 or c.shape != a.shape + (3,):
        raise ValueError(f"mix_extinction: colors must have shape alphas.shape + (3,) = "
                         f"{a.shape + (3,)}, got {c.shape}")
    nf = a.shape[0]
    w = np.ones(nf) if weights is None else np.asarray(weights, dtype=np.float64).ravel()
    if w.shape != (nf,) or not np.all(np.isfinite(w)) or np.any(w < 0):
        raise ValueError(f"mix_extinction: weights must be {nf} finite numbers >= 0, got {weights!r}")
    if np.any(np.isnan(a)) or np.any(np.isnan(c)):
        raise ValueError("mix_extinction: NaN in colors or alphas")
    rest = a.shape[1:]
    a2 = np.clip(a, 0.0, 1.0).reshape(nf, -1)
    c2 = np.ascontiguousarray(c.reshape(nf, -1, 3))
    rgb = np.empty((a2.shape[1], 3))
    alpha = np.empty(a2.shape[1])
    _mix_arrays(np.ascontiguousarray(c2), np.ascontiguousarray(a2), w, rgb, alpha)
    return rgb.reshape(rest + (3,)), alpha.reshape(rest)
