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

from ..macrocells import cell_of, cube_exit_t, steps_to_skip
from .sampling import FASTMATH, ft


@njit(cache=True, inline="always")
def u_at(k, j, step):
    """Sample parameter u_k (working precision; see the module docstring)."""
    if k == 0:
        return step - step
    return (j + ft(k - 1, step)) * step


@njit(cache=True)
def last_k(k, L, j, step):
    """The last sample index K >= k with u_K < L (given u_k < L)."""
    kl = int(np.float64(L) / np.float64(step) - np.float64(j)) + 1
    if kl < k:
        kl = k
    while kl > k and not u_at(kl, j, step) < L:
        kl -= 1
    while u_at(kl + 1, j, step) < L:
        kl += 1
    return kl


@njit(cache=True)
def overlap(a, b, c, d):
    """Number of integers in both [a, b] and [c, d]."""
    n = min(b, d) - max(a, c) + 1
    return n if n > 0 else 0


@njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def over1(T, A, cr, cg, cb, alpha, r, g, b):
    """One segment of one medium (straight colour r, g, b; opacity alpha) composited
    front to back into the float64 accumulators; returns T, A, cr, cg, cb."""
    a = np.float64(alpha)
    ta = T * a
    return T - ta, A + ta, cr + ta * np.float64(r), cg + ta * np.float64(g), cb + ta * np.float64(b)


@njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def over_mix(T, A, cr, cg, cb, alpha, sig, sr, sg, sb):
    """One segment of a mix of media: opacity ``alpha``, extinction ``sig`` and the
    extinction-weighted colour sums (sr, sg, sb); returns T, A, cr, cg, cb."""
    ta = T * np.float64(alpha)
    w = ta / np.float64(sig)
    return T - ta, A + ta, cr + w * np.float64(sr), cg + w * np.float64(sg), cb + w * np.float64(sb)


@njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def skip_empty(empty, block, vol, k, u, L, j, step, gex, gey, gez, gdx, gdy, gdz):
    """Empty-space skipping at sample k (``volpipe.render.macrocells``).

    A sample in a cell whose value range is transparent in every channel jumps a whole
    number of steps to the first sample not guaranteed inside the cube of empty cells
    around it (``cell_runs``), never past the last sample. In a visible cell, the next
    look-up waits until the ray may have left the cube of visible cells.

    Returns ``(k', u', recheck, skipped)``: the next sample to take (k' > k after a
    jump, whose cell must be looked up too: ``recheck = u'``), or k itself with the
    parameter of the next look-up.
    """
    gx = gex + u * gdx
    gy = gey + u * gdy
    gz = gez + u * gdz
    ncz, ncy, ncx = empty.shape[0], empty.shape[1], empty.shape[2]
    cx, cy, cz = cell_of(gx, gy, gz, block, ncx, ncy, ncz)
    run = empty[cz, cy, cx]
    rad = (run if run > 0 else -run) - 1
    dist = cube_exit_t(gx, gy, gz, gdx, gdy, gdz, cx, cy, cz, rad, block,
                       ncx, ncy, ncz, vol.nx, vol.ny, vol.nz)
    if run <= 0:
        return k, u, u + dist, 0
    kn = k + steps_to_skip(dist, step)
    un = u_at(kn, j, step)
    if not un < L:  # land on the last sample instead (it is always evaluated)
        kn = last_k(k, L, j, step)
        un = u_at(kn, j, step)
    if kn > k:
        return kn, un, un, kn - k
    return k, u, u + dist, 0


@njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def partial_alpha(sigma, seg):
    """Opacity ``1 - exp(-sigma · seg)`` of a segment of length ``seg`` (first jittered
    or last partial one), in the working precision of ``sigma``."""
    return -math.expm1(-sigma * seg)
