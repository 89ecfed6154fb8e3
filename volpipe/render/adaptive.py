"""Adaptive steps (``render.step_mode: adaptive``): a step per macrocell from how much
the transfer function changes over the cell's value range.

For channel k and a macrocell with (widened) value range ``[mn, mx]``, the variation
``V_k`` is the largest of the range of the opacity of one opacity unit, ``1 − exp(−sigma ·
unit)`` (weight included), and that opacity's maximum times the range of each colour
component, over the LUT entries the range touches. Assuming the field changes by at most
``mx − mn`` across the cell's ``block`` voxels, a step ``Δs · 2^l`` changes the TF by at most
``V · Δs 2^l / (block · h)`` (``h`` the smallest spacing); the level is the largest
``l <= L`` keeping that within ``render.adaptive.max_change``, ``L`` the largest with
``Δs · 2^L <= render.adaptive.max_step`` voxels. ``V = 0`` (a constant TF over the range,
where any step gives the exact integral) takes ``L``.
"""
from __future__ import annotations

import numpy as np

from .macrocells import VALUE_SLACK

__all__ = ["max_level", "cell_variation", "step_levels"]


def max_level(step_vox: float, max_step_vox: float) -> int:
    """Largest step level ``l`` with ``step · 2^l <= max_step``.

    Parameters
    ----------
    step_vox : float
        Base step (voxels of the smallest spacing, ``render.step``).
    max_step_vox : float
        Largest step allowed (voxels, ``render.adaptive.max_step``).

    Returns
    -------
    int
        ``l`` in 0 … 30; 0 when ``max_step_vox <= step_vox``.
    """
    if max_step_vox <= step_vox:
        return 0
    return int(min(np.floor(np.log2(max_step_vox / step_vox) + 1e-12), 30))


def _sparse_max(v: np.ndarray) -> np.ndarray:
    """Sparse table: row r holds the maxima over windows of 2^r entries (−inf padded)."""
    n = v.shape[0]
    rows = [v.astype(np.float64)]
    w = 1
    while 2 * w <= n:
        prev = rows[-1]
        nxt = np.full(n, -np.inf)
        nxt[:n - w] = np.maximum(prev[:n - w], prev[w:])
        rows.append(nxt)
        w *= 2
    return np.stack(rows)


def _range(tab: np.ndarray, i0: np.ndarray, i1: np.ndarray) -> np.ndarray:
    """Maximum over entries [i0, i1] (inclusive) per element."""
    r = np.floor(np.log2(np.maximum(i1 - i0 + 1, 1))).astype(np.int64)
    return np.maximum(tab[r, i0], tab[r, i1 - (1 << r) + 1])


def _entries(mn, mx, lo, inv, is_log, n):
    """LUT entries [i0, i1] touched by values in [mn, mx] (widened as for skipping)."""
    e = VALUE_SLACK * np.maximum(np.abs(mn), np.abs(mx))
    a, b = mn - e, mx + e
    if is_log:
        with np.errstate(divide="ignore", invalid="ignore"):
            a = np.where(a > 0, np.log10(np.maximum(a, 1e-300)), -np.inf)
            b = np.where(b > 0, np.log10(np.maximum(b, 1e-300)), -np.inf)
    with np.errstate(invalid="ignore"):
        pa = np.clip((a - lo) * inv, 0, n - 1)
        pb = np.clip((b - lo) * inv, 0, n - 1)
    pa = np.where(np.isfinite(pa), pa, 0)
    pb = np.where(np.isfinite(pb), pb, n - 1)
    i0 = np.clip(np.floor(pa).astype(np.int64) - 1, 0, n - 1)
    i1 = np.clip(np.ceil(pb).astype(np.int64) + 1, 0, n - 1)
    return i0, np.maximum(i1, i0)


def cell_variation(mn, mx, *, opacity, rgb, norm, cmn=None, cmx=None, cnorm=None) -> np.ndarray:
    """TF variation ``V`` per cell of one channel (module docstring).

    Parameters
    ----------
    mn, mx : float arrays (ncz, ncy, ncx)
        The channel field's cell minima / maxima (data values; non-finite cells read
        the whole table).
    opacity : float64 array (n,)
        Opacity of one opacity unit at the LUT entries, weight included.
    rgb : float array (n, 3)
        Linear RGB colour at the LUT entries.
    norm : tuple (lo, inv, is_log)
        The opacity coordinate's normalisation (:meth:`TransferFunction.normalisation`
        of ``n`` entries).
    cmn, cmx : float arrays (ncz, ncy, ncx), optional
        The colour field's cell range, where the colour comes from another field or
        range (default: the channel's own cells).
    cnorm : tuple (lo, inv, is_log), optional
        The colour coordinate's normalisation; required with ``cmn``.

    Returns
    -------
    float64 array (ncz, ncy, ncx)
        ``max(ΔA, max(A) · max_c Δrgb_c)`` over the LUT entries each cell's widened range
        touches (dimensionless, 0 … 1 for opacities and colours in [0, 1]).
    """
    n = opacity.shape[0]
    i0, i1 = _entries(mn, mx, *norm, n)
    amax = _range(_sparse_max(opacity), i0, i1)
    da = amax + _range(_sparse_max(-opacity), i0, i1)
    if cmn is not None:
        i0, i1 = _entries(cmn, cmx, *cnorm, n)
    dc = np.zeros_like(da)
    for ch in range(3):
        dc = np.maximum(dc, _range(_sparse_max(rgb[:, ch]), i0, i1)
                        + _range(_sparse_max(-rgb[:, ch]), i0, i1))
    return np.maximum(da, amax * dc)


def step_levels(variation: np.ndarray, *, step_vox: float, block: int, max_change: float,
                max_step_vox: float, empty=None) -> np.ndarray:
    """Step level per cell: the cell's step is ``step_vox · 2^l`` (module docstring).

    Parameters
    ----------
    variation : float64 array (ncz, ncy, ncx)
        Largest :func:`cell_variation` over the channels.
    step_vox : float
        Base step (voxels of the smallest spacing, ``render.step``).
    block : int
        Macrocell edge (voxels, ``render.macrocell``).
    max_change : float
        Bound on the TF change per step (``render.adaptive.max_change``).
    max_step_vox : float
        Largest step (voxels, ``render.adaptive.max_step``): caps ``l`` at
        :func:`max_level`.
    empty : bool array (ncz, ncy, ncx), optional
        Cells transparent in every channel (``volpipe.render.macrocells.empty_cells``).

    Returns
    -------
    int8 array (ncz, ncy, ncx)
        ``l >= 0`` per cell, ``−1 − l`` where ``empty``.
    """
    top = max_level(step_vox, max_step_vox)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = max_change * block / (variation * step_vox)
        lev = np.where(variation > 0, np.floor(np.log2(np.maximum(ratio, 1e-300))), top)
    lev = np.clip(np.nan_to_num(lev, nan=0.0), 0, top).astype(np.int8)
    if empty is not None:
        lev = np.where(empty, -1 - lev, lev).astype(np.int8)
    return lev
