"""Crop to a world-space box and downsample (stride or box filter) a timestep.

Both keep the grid honest: a crop keeps whole grid points (the box is snapped
outwards to the points that enclose it) and moves the origin; a stride keeps
every n-th point and multiplies the spacing by n; a box filter averages n×n×n
blocks of points (finite values only; a block with none is NaN) and puts the mean
at the block's centre, so the origin moves by (n − 1)/2 spacings. Trailing points
that do not fill a whole block are dropped by the box filter (the reported grid
says so exactly).
"""
from __future__ import annotations

import math
from typing import Literal, Sequence

import numpy as np

from ..volume import Grid, Timestep, Volume

__all__ = ["crop_indices", "crop", "downsample"]


def crop_indices(grid: Grid, box: Sequence[float]) -> tuple[slice, slice, slice]:
    """Array slices of the grid points enclosing a world-space box.

    Parameters
    ----------
    grid : Grid
        The grid to cut.
    box : sequence of 6 float
        ``[xmin, xmax, ymin, ymax, zmin, zmax]`` in world units.

    Returns
    -------
    tuple of 3 slice
        ``(z, y, x)`` index slices (array order), snapped outwards to whole points and
        clipped to the grid.

    Raises
    ------
    ValueError
        When the box is not six finite numbers, not increasing, or misses the grid.
    """
    box = [float(b) for b in box]
    if len(box) != 6 or not all(math.isfinite(b) for b in box):
        raise ValueError(f"crop box {box!r}: expected six finite numbers [xmin, xmax, ymin, ymax, zmin, zmax]")
    out = []
    for axis, name in enumerate("xyz"):
        lo, hi = box[2 * axis], box[2 * axis + 1]
        if not lo < hi:
            raise ValueError(f"crop box {name}: [{lo}, {hi}] is not increasing; expected {name}min < {name}max")
        o, s, n = grid.origin[axis], grid.spacing[axis], grid.dims[axis]
        eps = 1e-9
        i0 = max(0, math.floor((lo - o) / s + eps))
        i1 = min(n - 1, math.ceil((hi - o) / s - eps))
        if i0 > n - 1 or i1 < 0 or i0 > i1:
            b = grid.bounds
            raise ValueError(f"crop box {name}: [{lo}, {hi}] does not overlap the grid's "
                             f"{name} bounds [{b[2 * axis]}, {b[2 * axis + 1]}]")
        out.append(slice(i0, i1 + 1))
    sx, sy, sz = out
    return sz, sy, sx


def crop(ts: Timestep, box: Sequence[float]) -> Timestep:
    """The part of ``ts`` inside the world-space ``box`` (snapped outwards to grid points).

    Parameters
    ----------
    ts : Timestep
        The timestep; every field is cropped.
    box : sequence of 6 float
        ``[xmin, xmax, ymin, ymax, zmin, zmax]`` in world units.

    Returns
    -------
    Timestep
        Contiguous copies of the enclosed points, dtypes kept, with the origin moved to the
        first kept point and the spacing unchanged.

    Raises
    ------
    ValueError
        As :func:`crop_indices`.
    """
    sz, sy, sx = crop_indices(ts.grid, box)
    g = ts.grid
    origin = (g.origin[0] + sx.start * g.spacing[0], g.origin[1] + sy.start * g.spacing[1],
              g.origin[2] + sz.start * g.spacing[2])
    dims = (sx.stop - sx.start, sy.stop - sy.start, sz.stop - sz.start)
    grid = Grid(dims, origin, g.spacing)
    fields = {n: Volume(np.ascontiguousarray(v.data[sz, sy, sx]), grid, name=n, units=v.units,
                        source=v.source) for n, v in ts.fields.items()}
    return Timestep(fields, timestep=ts.timestep, run=ts.run, source=ts.source, time=ts.time)


def _box_mean(data: np.ndarray, n: int) -> np.ndarray:
    nz, ny, nx = (d // n for d in data.shape)
    out = np.empty((nz, ny, nx), dtype=np.float32)
    for k in range(nz):  # one slab of n z-planes at a time: bounded temporaries
        slab = np.asarray(data[k * n:(k + 1) * n, :ny * n, :nx * n], dtype=np.float64)
        blocks = slab.reshape(n, ny, n, nx, n)
        fin = np.isfinite(blocks)
        total = np.where(fin, blocks, 0.0).sum(axis=(0, 2, 4))
        count = fin.sum(axis=(0, 2, 4))
        with np.errstate(invalid="ignore", divide="ignore"):
            out[k] = np.where(count > 0, total / np.maximum(count, 1), np.nan)
    return out


def downsample(ts: Timestep, factor: int, *, method: Literal["stride", "box"] = "stride") -> Timestep:
    """Reduce the resolution of every field by ``factor`` per axis.

    Parameters
    ----------
    ts : Timestep
        The timestep.
    factor : int
        >= 1; 1 returns ``ts`` unchanged.
    method : {'stride', 'box'}
        'stride': points ``0, n, 2n, …`` (dims ``ceil(d / n)``); 'box': means of the finite
        values of whole n×n×n blocks (dims ``d // n``, at least one block per axis needed).

    Returns
    -------
    Timestep
        Spacing times ``factor``; 'stride' keeps the origin and dtypes, 'box' moves the
        origin by ``(factor - 1) / 2`` spacings and stores float32 (NaN for a block without
        finite values).

    Raises
    ------
    ValueError
        For a factor below 1, another method, or a box filter larger than an axis.
    """
    factor = int(factor)
    if factor < 1:
        raise ValueError(f"downsample factor {factor}; expected an integer >= 1")
    if method not in ("stride", "box"):
        raise ValueError(f"downsample method {method!r}; expected 'stride' or 'box'")
    if factor == 1:
        return ts
    g = ts.grid
    spacing = tuple(s * factor for s in g.spacing)
    if method == "stride":
        dims = tuple(math.ceil(d / factor) for d in g.dims)
        grid = Grid(dims, g.origin, spacing)
        arrays = {n: np.ascontiguousarray(v.data[::factor, ::factor, ::factor]) for n, v in ts.fields.items()}
    else:
        if any(d < factor for d in g.dims):
            raise ValueError(f"box downsampling by {factor} needs at least {factor} points per axis; "
                             f"grid dims are {g.dims}")
        dims = tuple(d // factor for d in g.dims)
        origin = tuple(o + 0.5 * (factor - 1) * s for o, s in zip(g.origin, g.spacing))
        grid = Grid(dims, origin, spacing)
        arrays = {n: _box_mean(v.data, factor) for n, v in ts.fields.items()}
    fields = {n: Volume(a, grid, name=n, units=ts.fields[n].units, source=ts.fields[n].source)
              for n, a in arrays.items()}
    return Timestep(fields, timestep=ts.timestep, run=ts.run, source=ts.source, time=ts.time)
