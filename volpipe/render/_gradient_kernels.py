"""Numba kernels for gradients (arrays and scalars only; validation lives in
:mod:`volpipe.render.gradient`).

Central differences in world units, one-sided (first order) at the borders,
exactly what ``numpy.gradient(f, dz, dy, dx, edge_order=1)`` computes, but
written in one pass without float64 temporaries of the whole volume. An axis
with a single point has a zero derivative along it.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from ._numba_cache import install as _install_cache

_install_cache()  # cached kernels keyed by all renderer sources (see _numba_cache)


@njit(cache=True, inline="always")
def _diff(a, b, h):
    # float64 difference: float32 inputs of large magnitude (prs ~1e9) would
    # otherwise lose digits in the subtraction before the division.
    return (np.float64(b) - np.float64(a)) / h


@njit(cache=True, inline="always")
def _deriv_at(f, k, j, i, nz, ny, nx, dx, dy, dz):
    """(df/dx, df/dy, df/dz) at voxel [k, j, i] as float64."""
    if nx == 1:
        gx = 0.0
    elif i == 0:
        gx = _diff(f[k, j, 0], f[k, j, 1], dx)
    elif i == nx - 1:
        gx = _diff(f[k, j, nx - 2], f[k, j, nx - 1], dx)
    else:
        gx = _diff(f[k, j, i - 1], f[k, j, i + 1], 2.0 * dx)
    if ny == 1:
        gy = 0.0
    elif j == 0:
        gy = _diff(f[k, 0, i], f[k, 1, i], dy)
    elif j == ny - 1:
        gy = _diff(f[k, ny - 2, i], f[k, ny - 1, i], dy)
    else:
        gy = _diff(f[k, j - 1, i], f[k, j + 1, i], 2.0 * dy)
    if nz == 1:
        gz = 0.0
    elif k == 0:
        gz = _diff(f[0, j, i], f[1, j, i], dz)
    elif k == nz - 1:
        gz = _diff(f[nz - 2, j, i], f[nz - 1, j, i], dz)
    else:
        gz = _diff(f[k - 1, j, i], f[k + 1, j, i], 2.0 * dz)
    return gx, gy, gz


@njit(cache=True, parallel=True)
def gradient_kernel(f, dx, dy, dz, out):
    """Fill ``out`` with the gradient of ``f`` in world units (module docstring).

    Parameters
    ----------
    f : float32 or float64 array (nz, ny, nx)
        The field, indexed ``[z, y, x]``.
    dx, dy, dz : float
        Grid spacing along x, y, z (world units).
    out : float32 or float64 array (3, nz, ny, nx)
        Written in place: ``out[c, k, j, i]`` is ∂f/∂x, ∂f/∂y, ∂f/∂z for c = 0, 1, 2 at
        voxel ``[k, j, i]`` (value units per world unit), formed in float64 and
        stored in ``out``'s dtype.
    """
    nz, ny, nx = f.shape
    for k in prange(nz):
        for j in range(ny):
            for i in range(nx):
                gx, gy, gz = _deriv_at(f, k, j, i, nz, ny, nx, dx, dy, dz)
                out[0, k, j, i] = gx
                out[1, k, j, i] = gy
                out[2, k, j, i] = gz


@njit(cache=True, parallel=True)
def gradient_magnitude_kernel(f, dx, dy, dz, out):
    """Fill ``out`` with ``|∇f|`` per voxel without storing the three components.

    Parameters
    ----------
    f, dx, dy, dz
        The field and its spacing, as :func:`gradient_kernel`.
    out : float32 or float64 array (nz, ny, nx)
        Written in place: ``|∇f|`` at voxel ``[k, j, i]`` (value units per world unit),
        formed in float64.
    """
    nz, ny, nx = f.shape
    for k in prange(nz):
        for j in range(ny):
            for i in range(nx):
                gx, gy, gz = _deriv_at(f, k, j, i, nz, ny, nx, dx, dy, dz)
                out[k, j, i] = np.sqrt(gx * gx + gy * gy + gz * gz)


@njit(cache=True, parallel=True)
def magnitude_of_kernel(g, out):
    """Fill ``out`` with the per-voxel norm of a gradient array, computed in float64.

    Parameters
    ----------
    g : float array (3, nz, ny, nx)
        Gradient components (x, y, z) per voxel, as :func:`gradient_kernel` writes them.
    out : float array (nz, ny, nx)
        Written in place: ``sqrt(gx² + gy² + gz²)`` per voxel.
    """
    _, nz, ny, nx = g.shape
    for k in prange(nz):
        for j in range(ny):
            for i in range(nx):
                gx = np.float64(g[0, k, j, i])
                gy = np.float64(g[1, k, j, i])
                gz = np.float64(g[2, k, j, i])
                out[k, j, i] = np.sqrt(gx * gx + gy * gy + gz * gz)
