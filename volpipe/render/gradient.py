"""Gradients of scalar fields in world units (for shading and 2-D transfer functions).

The gradient is the central difference per axis divided by that axis's spacing,
one-sided (first order) at the borders: the same numbers as
``numpy.gradient(f, dz, dy, dx, edge_order=1)``, computed by a parallel Numba
kernel in one pass. An axis with a single point has a zero derivative.

Component order is the world vector order **(x, y, z)**, like positions, spacing
and ray directions (docs/architecture.md), not the array axis order: ``g[0]`` is
∂f/∂x (along array axis 2), ``g[2]`` is ∂f/∂z (along array axis 0).

Memory: a (3, nz, ny, nx) float32 gradient is three times the field — 324 MB for
a 300³ contest timestep (108 MB per component) — so compute it only when a scene
shades or uses a gradient-based transfer function; :func:`gradient_magnitude`
alone costs one field (108 MB at 300³).

``|∇f| = 0`` (a constant region) is an ordinary value, never NaN; non-finite
input values propagate to the derivatives that use them.
"""
from __future__ import annotations

import numpy as np

from ..volume import Volume, VolumeError

__all__ = ["gradient", "gradient_magnitude", "magnitude"]


def _prepare(data, spacing):
    if isinstance(data, Volume):
        if spacing is not None:
            raise ValueError("gradient: pass spacing only with a plain array; a Volume carries "
                             f"its own spacing {data.grid.spacing}")
        return data.data, data.grid.spacing, data.name
    arr = np.asarray(data)
    if arr.ndim != 3:
        raise VolumeError(f"gradient: data must be 3-D [z, y, x], got shape {arr.shape}")
    if arr.dtype.kind not in "fiub":
        raise VolumeError(f"gradient: data must be numeric, got dtype {arr.dtype}")
    if spacing is None:
        spacing = (1.0, 1.0, 1.0)
    sp = tuple(float(s) for s in np.ravel(spacing))
    if len(sp) != 3 or not all(np.isfinite(sp)) or any(s <= 0 for s in sp):
        raise ValueError(f"gradient: spacing must be three finite numbers > 0 (x, y, z), got {spacing!r}")
    if arr.dtype not in (np.float32, np.float64):
        arr = arr.astype(np.float32)
    return np.ascontiguousarray(arr), sp, "array"


def gradient(data, *, spacing=None, dtype=np.float32, out=None) -> np.ndarray:
    """Gradient of a scalar field in world units.

    Parameters
    ----------
    data : Volume or array_like, shape (nz, ny, nx)
        The field, indexed ``[z, y, x]``. A :class:`~volpipe.volume.Volume`
        brings its grid spacing.
    spacing : tuple of float (dx, dy, dz), optional
        World spacing per axis for a plain array (default 1, 1, 1).
    dtype : {numpy.float32, numpy.float64}
        Output type; differences are always formed in float64.
    out : numpy.ndarray, shape (3, nz, ny, nx), optional
        Written in place (e.g. a slice of a stack of several fields' gradients);
        its dtype (float32 or float64) overrides ``dtype``.

    Returns
    -------
    numpy.ndarray, shape (3, nz, ny, nx)
        ``(∂f/∂x, ∂f/∂y, ∂f/∂z)`` in value units per world unit, components in
        **x, y, z** order.

    Raises
    ------
    VolumeError
        For data that is not 3-D or not numeric.
    ValueError
        For a bad ``spacing``, ``dtype`` or ``out``, or ``spacing`` given with a Volume.
    """
    from ._gradient_kernels import gradient_kernel
    arr, (dx, dy, dz), _ = _prepare(data, spacing)
    dtype = np.dtype(dtype)
    if dtype not in (np.float32, np.float64):
        raise ValueError(f"gradient: dtype must be float32 or float64, got {dtype}")
    if out is None:
        out = np.empty((3,) + arr.shape, dtype=dtype)
    elif (not isinstance(out, np.ndarray) or out.shape != (3,) + arr.shape
          or out.dtype not in (np.float32, np.float64) or not out.flags.c_contiguous):
        raise ValueError(f"gradient: out must be a C-contiguous float32/float64 array of shape "
                         f"{(3,) + arr.shape}, got "
                         f"{getattr(out, 'shape', type(out).__name__)} {getattr(out, 'dtype', '')}")
    gradient_kernel(arr, dx, dy, dz, out)
    return out


def gradient_magnitude(data, *, spacing=None, dtype=np.float32) -> np.ndarray:
    """|∇f| per voxel in world units, without storing the three components.

    This is the value a 2-D transfer function's gradient axis and
    ``volpipe tf2d-histogram`` use at the grid points. Note that the renderer
    samples the gradient *vector* trilinearly and takes the norm, which between
    grid points is ≤ the interpolated norm (the norm is convex).

    Parameters
    ----------
    data : Volume or array_like, shape (nz, ny, nx)
        As :func:`gradient`.
    spacing : tuple of float (dx, dy, dz), optional
        As :func:`gradient`.
    dtype : {numpy.float32, numpy.float64}
        Output type.

    Returns
    -------
    ndarray, shape (nz, ny, nx)
        Field units per world unit.

    Raises
    ------
    ValueError
        For another dtype or data that is not 3-D.

    Examples
    --------
    >>> import numpy as np
    >>> z, y, x = np.mgrid[0:4, 0:4, 0:4].astype(np.float32)
    >>> float(gradient_magnitude(3 * x + 4 * y, spacing=(1, 1, 1))[1, 1, 1])
    5.0
    """
    from ._gradient_kernels import gradient_magnitude_kernel
    arr, (dx, dy, dz), _ = _prepare(data, spacing)
    dtype = np.dtype(dtype)
    if dtype not in (np.float32, np.float64):
        raise ValueError(f"gradient_magnitude: dtype must be float32 or float64, got {dtype}")
    out = np.empty(arr.shape, dtype=dtype)
    gradient_magnitude_kernel(arr, dx, dy, dz, out)
    return out


def magnitude(g: np.ndarray) -> np.ndarray:
    """Per-voxel norm of a (3, nz, ny, nx) gradient array (float32 out, float64 inside).

    Parameters
    ----------
    g : ndarray, shape (3, nz, ny, nx)
        A :func:`gradient` result.

    Returns
    -------
    ndarray, shape (nz, ny, nx), float32

    Raises
    ------
    ValueError
        For another shape.

    Examples
    --------
    >>> import numpy as np
    >>> g = np.zeros((3, 1, 1, 2), np.float32); g[0], g[1] = 3.0, 4.0
    >>> magnitude(g).tolist()
    [[[5.0, 5.0]]]
    """
    from ._gradient_kernels import magnitude_of_kernel
    g = np.asarray(g)
    if g.ndim != 4 or g.shape[0] != 3:
        raise ValueError(f"magnitude: expected a gradient of shape (3, nz, ny, nx), got {g.shape}")
    out = np.empty(g.shape[1:], dtype=np.float32)
    magnitude_of_kernel(np.ascontiguousarray(g), out)
    return out
