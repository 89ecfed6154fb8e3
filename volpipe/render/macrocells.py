"""Min/max macrocells for empty-space skipping.

Cell layout: with ``B`` voxels per cell (default 8), cell ``c`` along an axis of
``n`` points covers the point indices ``c·B … min((c+1)·B, n−1)`` — ``B + 1``
points, sharing its last plane with the next cell. A sample at continuous index
coordinate ``i`` belongs to cell ``min(floor(i) // B, ncell − 1)``; its trilinear
(or nearest) interpolation uses points ``floor(i)`` and ``floor(i) + 1`` (or
``round(i)``), all inside that range, so the cell's min/max bounds every sample
value it holds. ``ncell = max(1, ceil((n − 1) / B))``.

A cell with a non-finite value gets the range ``[−inf, +inf]`` (it is empty only
if the whole transfer function is).

Emptiness: :func:`empty_cells` marks a cell empty when *every* field's transfer
function is zero over the cell's value range (1-D opacity tables through a
range-max "sparse table", O(1) per query; the range is widened by a relative
1e-5 and 1e-3 entries so that float32 rounding in the kernel cannot reach a
nonzero entry the test missed) and, for 2-D transfer functions, over the
(value, |∇f|) box ``[min, max] × [0, max |∇f| of the cell]`` (exact for Levoy
wedges and triangles). The ``|∇f|`` bound holds because the renderer samples the
gradient *vector* trilinearly and ``|Σ w_k g_k| ≤ max_k |g_k|``.

Skipping (:func:`cube_exit_t`, :func:`steps_to_skip`; whole
boxes of empty cells through :func:`cell_runs`, of cells that cannot beat a MIP
extreme through :func:`forward_max`, both the boxes ahead of a ray): a ray at sample ``k``
(``t_k = t0 + k·Δs``) in an empty cell jumps to sample ``k + steps_to_skip(...)``,
an integer number of steps, so the samples it does take are exactly the ones it
takes without skipping, and the image does not change. The skip stops ``1e-3``
index units short of the cell's exit plane so that rounding in ``o + t·d`` never
lets a skipped sample belong to the next cell. The renderer must compute sample
positions as ``o + t_k·d`` (not by accumulating), clamp the jump to its last
sample (the partial last step is always evaluated) and, in isosurface mode,
re-evaluate the sample before the landing point (a crossing test needs it).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit, prange

from ._numba_cache import install as _install_cache

_install_cache()  # cached kernels keyed by all renderer sources (see _numba_cache)

__all__ = ["n_cells", "build_minmax", "build_gradient_max", "range_max_table", "range_max",
           "lut_empty", "FieldCells", "empty_cells", "cell_of",
           "steps_to_skip", "cube_exit_t", "cell_runs", "build_constant", "build_uniform",
           "uniform_labels", "octant_of", "block_for", "AUTO_MAX_CELLS",
           "UNIFORM_BASE", "forward_max", "SKIP_MARGIN", "VALUE_SLACK", "INDEX_SLACK",
           "SCALE_LINEAR", "SCALE_LOG10"]

SKIP_MARGIN = 1e-3  # index units kept between a skipped sample and the cell's exit plane
VALUE_SLACK = 1e-5  # relative widening of a cell's value / |grad| range before the emptiness test
INDEX_SLACK = 1e-3  # LUT entries added on each side of the mapped range
SCALE_LINEAR, SCALE_LOG10 = 0, 1
# cell_runs codes at or below UNIFORM_BASE: a visible cell in which every component is
# constant, heading a box of such cells with the same constants (edge UNIFORM_BASE - code)
UNIFORM_BASE = -(1 << 24)


def n_cells(n: int, block: int) -> int:
    """Cells along an axis of ``n`` points (module docstring's layout).

    Parameters
    ----------
    n : int
        Grid points along the axis.
    block : int
        Voxels per cell edge.

    Returns
    -------
    int
        ``max(1, ceil((n − 1) / block))``.
    """
    return max(1, -(-(n - 1) // block))


#: ``render.macrocell: auto`` takes edge 4 while its grid has at most this many cells, else 8.
#: Finer cells skip closer to what is visible, but the grids that depend on the transfer
#: function are built per render, in time that grows with the cell count. Measured with
#: ``bench/bench_render.py``'s classes (docs/renderer.md, Speed): edge 4 was 10-19 % faster
#: on the dense and three-field scenes of a 128³ volume (32³ cells), and no faster at 200³
#: (50³ cells) or 300³ (75³).
AUTO_MAX_CELLS = 40 ** 3


def block_for(setting, shape) -> int:
    """The macrocell edge of a ``render.macrocell`` setting on a grid.

    Parameters
    ----------
    setting : int or 'auto'
        The scene's ``render.macrocell``.
    shape : tuple of int
        Grid points (nz, ny, nx).

    Returns
    -------
    int
        ``setting`` itself, or for ``'auto'`` 4 when the grid has at most
        :data:`AUTO_MAX_CELLS` cells of edge 4, else 8.
    """
    if setting == "auto":
        cells = 1
        for n in shape[:3]:
            cells *= n_cells(int(n), 4)
        return 4 if cells <= AUTO_MAX_CELLS else 8
    return int(setting)


# --------------------------------------------------------------------------- building

# The macrocell kernels run on one thread: a 300³ field's min/max takes tens of ms, while
# loading a cached parallel kernel costs each process ~1 s (the threading layer).
@njit(cache=True, nogil=True, inline="always")
def _cell_box(c, cells, block, shape):
    """Cell ``c`` (flat C-order index into a cell grid of shape ``cells``) as its
    (cz, cy, cx) and the point ranges ``(z0, z1, y0, y1, x0, x1)`` (half-open) it covers
    in a grid of ``shape`` (nz, ny, nx) points: the module docstring's layout."""
    ncy, ncx = cells[1], cells[2]
    cz = c // (ncy * ncx)
    cy = (c // ncx) % ncy
    cx = c % ncx
    box = (cz * block, min((cz + 1) * block, shape[0] - 1) + 1,
           cy * block, min((cy + 1) * block, shape[1] - 1) + 1,
           cx * block, min((cx + 1) * block, shape[2] - 1) + 1)
    return (cz, cy, cx), box


@njit(cache=True, nogil=True, inline="always")
def _box_minmax(f, box):
    # (min, max) of f over the box; (-inf, +inf) if it holds a non-finite value
    z0, z1, y0, y1, x0, x1 = box
    lo = math.inf
    hi = -math.inf
    for k in range(z0, z1):
        for j in range(y0, y1):
            for i in range(x0, x1):
                v = f[k, j, i]
                if not math.isfinite(v):
                    return -math.inf, math.inf
                if v < lo:
                    lo = v
                if v > hi:
                    hi = v
    return lo, hi


@njit(cache=True, nogil=True)
def _minmax_kernel(f, block, mn, mx):
    for c in range(mn.size):
        cell, box = _cell_box(c, mn.shape, block, f.shape)
        mn[cell], mx[cell] = _box_minmax(f, box)


@njit(cache=True, nogil=True, inline="always")
def _box_constant(vox, box, c):
    # component c at every point of the box equals its value at the box's first point
    z0, z1, y0, y1, x0, x1 = box
    first = vox[z0, y0, x0, c]
    for k in range(z0, z1):
        for j in range(y0, y1):
            for i in range(x0, x1):
                # != is true for NaN: a cell holding one is never constant
                if vox[k, j, i, c] != first:
                    return False
    return True


@njit(cache=True, nogil=True)
def _constant_kernel(vox, block, out):
    ncells = out.shape[0] * out.shape[1] * out.shape[2]
    for c in range(ncells):
        cell, box = _cell_box(c, out.shape[:3], block, vox.shape[:3])
        for comp in range(vox.shape[3]):
            out[cell[0], cell[1], cell[2], comp] = _box_constant(vox, box, comp)


def _check_vox(vox, who):
    v = np.asarray(vox)
    if v.ndim != 4 or min(v.shape[:3]) < 2:
        raise ValueError(f"{who}: expected an array (nz, ny, nx, nc) with at least 2 "
                         f"points per axis, got shape {v.shape}")
    return v


def build_constant(vox, *, block: int = 8) -> np.ndarray:
    """Per cell and component: whether the component is the same (bit for bit) at every
    point of the cell.

    Parameters
    ----------
    vox : float array (nz, ny, nx, nc)
        The interleaved voxel components the kernel samples.
    block : int
        Voxels per cell edge.

    Returns
    -------
    bool array (ncz, ncy, ncx, nc)
        True where the cell's component is constant (never where it holds a NaN).

    Raises
    ------
    ValueError
        As :func:`build_uniform`.
    """
    block = _check_block(block)
    v = _check_vox(vox, "build_constant")
    out = np.empty(tuple(n_cells(n, block) for n in v.shape[:3]) + (v.shape[3],), dtype=np.bool_)
    _constant_kernel(v, block, out)
    return out


def build_uniform(vox, *, block: int = 8, constant=None, relevant=None) -> np.ndarray:
    """Cells in which every component that matters is the same (bit for bit) at every point.

    Inside such a cell every trilinear or nearest sample of every such component (fields,
    gradients) equals that constant up to the interpolation's rounding, so its samples
    all classify, shade and composite alike: the composite marches take one and add
    the cell's other full steps in closed form (``volpipe.render.kernels.composite``).

    Parameters
    ----------
    vox, block
        As :func:`build_constant`.
    constant : bool array (ncz, ncy, ncx, nc), optional
        :func:`build_constant` of ``vox`` (computed when not given).
    relevant : bool array (ncz, ncy, ncx, nc), optional
        The components that matter in each cell (default: all). A component that only a
        channel transparent in the cell reads changes no sample there: the renderer
        (``volpipe.render.api``) leaves it out.

    Returns
    -------
    bool array (ncz, ncy, ncx)
        True where the cell is uniform.

    Raises
    ------
    ValueError
        For an array that is not (nz, ny, nx, nc) with at least 2 points per axis, a
        block that is not an integer >= 1, or ``constant`` / ``relevant`` of another
        shape than the cells × components.
    """
    block = _check_block(block)
    v = _check_vox(vox, "build_uniform")
    const = build_constant(v, block=block) if constant is None else np.asarray(constant, bool)
    want = tuple(n_cells(n, block) for n in v.shape[:3]) + (v.shape[3],)
    if const.shape != want:
        raise ValueError(f"build_uniform: constant has shape {const.shape}, expected {want}")
    if relevant is None:
        return np.all(const, axis=3)
    rel = np.asarray(relevant, dtype=bool)
    if rel.shape != want:
        raise ValueError(f"build_uniform: relevant has shape {rel.shape}, expected {want}")
    return np.all(const | ~rel, axis=3)


def uniform_labels(vox, uniform, *, block: int = 8, relevant=None) -> np.ndarray:
    """Labels of uniform cells: equal labels read the same components and hold the same
    constants in them.

    Parameters
    ----------
    vox : float array (nz, ny, nx, nc)
        The interleaved voxel components.
    uniform : bool array (ncz, ncy, ncx)
        :func:`build_uniform` of ``vox``.
    block : int
        Voxels per cell edge.
    relevant : bool array (ncz, ncy, ncx, nc), optional
        The components that matter per cell (:func:`build_uniform`; default all).

    Returns
    -------
    int32 array (ncz, ncy, ncx)
        0 where not uniform; ``1, 2, …`` where uniform, the same for two cells exactly
        when they read the same components and hold the same values (bit for bit, with
        −0 taken as +0) in them. A cell's constants are its values at its first point.

    Raises
    ------
    ValueError
        When ``uniform``'s or ``relevant``'s shape is not the cell grid of ``vox`` with
        ``block``.
    """
    block = _check_block(block)
    u = np.ascontiguousarray(uniform, dtype=np.bool_)
    # each cell's constants: the values at its first point
    cval = np.asarray(vox)[::block, ::block, ::block][:u.shape[0], :u.shape[1], :u.shape[2]]
    if cval.shape[:3] != u.shape:
        raise ValueError(f"uniform_labels: uniform grid shape {u.shape} does not match the "
                         f"cells {cval.shape[:3]} of vox with block {block}")
    if relevant is None:
        rel = np.ones(cval.shape, dtype=np.bool_)
    else:
        rel = np.asarray(relevant, dtype=np.bool_)
        if rel.shape != cval.shape:
            raise ValueError(f"uniform_labels: relevant has shape {rel.shape}, expected "
                             f"{cval.shape}")
    out = np.zeros(u.shape, dtype=np.int32)
    if not u.any():
        return out
    # the key of a cell: which components matter, and their values' bits (others 0)
    val = np.where(rel[u], cval[u], np.zeros((), cval.dtype)) + cval.dtype.type(0.0)
    bits = np.ascontiguousarray(val).view(np.dtype(f"u{val.dtype.itemsize}"))
    key = np.concatenate([bits.astype(np.uint64), rel[u].astype(np.uint64)], axis=1)
    # equal rows, by a lexicographic sort of the columns (np.unique(axis=0) sorts the rows
    # as opaque bytes: 37 ms for the 32³ cells of a 128³ volume with block 4, this 2 ms)
    order = np.lexsort(key.T[::-1])
    srt = key[order]
    first = np.ones(len(srt), dtype=np.bool_)
    first[1:] = np.any(srt[1:] != srt[:-1], axis=1)
    lab = np.empty(len(srt), dtype=np.int32)
    lab[order] = np.cumsum(first, dtype=np.int32)
    out[u] = lab
    return out


@njit(cache=True, nogil=True, inline="always")
def _box_gradient_max(g, box):
    # max |g| over the box in float64; NaN → inf (a cell is never empty by its gradient)
    z0, z1, y0, y1, x0, x1 = box
    hi = 0.0
    for k in range(z0, z1):
        for j in range(y0, y1):
            for i in range(x0, x1):
                a = np.float64(g[0, k, j, i])
                b = np.float64(g[1, k, j, i])
                c = np.float64(g[2, k, j, i])
                m = math.sqrt(a * a + b * b + c * c)
                if not (m <= hi):
                    hi = m if math.isfinite(m) else math.inf
    return hi


@njit(cache=True, nogil=True)
def _gmax_kernel(g, block, mx):
    for c in range(mx.size):
        cell, box = _cell_box(c, mx.shape, block, g.shape[1:])
        mx[cell] = _box_gradient_max(g, box)


def _check_block(block):
    if isinstance(block, bool) or not isinstance(block, (int, np.integer)) or block < 1:
        raise ValueError(f"macrocell block: expected an integer >= 1 (voxels per cell), got {block!r}")
    return int(block)


def build_minmax(data, *, block: int = 8):
    """Per-cell min and max of a field.

    Parameters
    ----------
    data : float array (nz, ny, nx)
        The field, indexed ``[z, y, x]``.
    block : int
        Voxels per cell edge (>= 1).

    Returns
    -------
    mn, mx : float64 arrays (ncz, ncy, ncx)
        Minimum and maximum over each cell's ``block + 1`` points per axis (data values);
        ``−inf`` / ``+inf`` for a cell holding a non-finite value.

    Raises
    ------
    ValueError
        For data that is not 3-D or a block that is not an integer >= 1.
    """
    block = _check_block(block)
    f = np.asarray(data)
    if f.ndim != 3:
        raise ValueError(f"build_minmax: data must be 3-D [z, y, x], got shape {f.shape}")
    shape = tuple(n_cells(n, block) for n in f.shape)
    mn = np.empty(shape)
    mx = np.empty(shape)
    _minmax_kernel(np.ascontiguousarray(f), block, mn, mx)
    return mn, mx


def build_gradient_max(g, *, block: int = 8) -> np.ndarray:
    """Per-cell maximum of ``|g|`` of a gradient, for the 2-D transfer functions' emptiness.

    Parameters
    ----------
    g : float array (3, nz, ny, nx)
        Gradient components (x, y, z) per voxel, as the renderer samples them (value
        units per world unit).
    block : int
        Voxels per cell edge (>= 1).

    Returns
    -------
    float64 array (ncz, ncy, ncx)
        ``max |g|`` over each cell's points, computed in float64; ``inf`` where one is
        non-finite.

    Raises
    ------
    ValueError
        For another shape or a block that is not an integer >= 1.
    """
    block = _check_block(block)
    g = np.asarray(g)
    if g.ndim != 4 or g.shape[0] != 3:
        raise ValueError(f"build_gradient_max: expected shape (3, nz, ny, nx), got {g.shape}")
    mx = np.empty(tuple(n_cells(n, block) for n in g.shape[1:]))
    _gmax_kernel(np.ascontiguousarray(g), block, mx)
    return mx


# --------------------------------------------------------------------------- queries

def range_max_table(values) -> np.ndarray:
    """Sparse table for O(1) range maxima (:func:`range_max`).

    Parameters
    ----------
    values : array_like (n,)
        The values (raveled), ``n >= 1``.

    Returns
    -------
    float64 array (levels, n)
        ``levels = floor(log2 n) + 1``; ``t[p, i] = max(values[i : i + 2^p])``, ``−inf``
        where the window passes the end.

    Raises
    ------
    ValueError
        For an empty ``values``.
    """
    v = np.asarray(values, dtype=np.float64).ravel()
    if v.size == 0:
        raise ValueError("range_max_table: empty table")
    levels = int(np.floor(np.log2(v.size))) + 1
    t = np.full((levels, v.size), -np.inf)
    t[0] = v
    for p in range(1, levels):
        h = 1 << (p - 1)
        t[p, : v.size - (1 << p) + 1] = np.maximum(t[p - 1, : v.size - (1 << p) + 1],
                                                    t[p - 1, h: h + v.size - (1 << p) + 1])
    return t


@njit(cache=True, inline="always")
def range_max(table, i0, i1):
    """Maximum of ``values[i0 … i1]`` (inclusive) from its sparse table; a device function.

    Parameters
    ----------
    table : float64 array (levels, n)
        :func:`range_max_table` of ``values``.
    i0, i1 : int
        Entry indices, ``0 <= i0 <= i1 < n``.

    Returns
    -------
    float64
    """
    span = i1 - i0 + 1
    p = 0
    while (2 << p) <= span:
        p += 1
    a = table[p, i0]
    b = table[p, i1 - (1 << p) + 1]
    return a if a > b else b


@njit(cache=True, inline="always")
def _lut_coord(v, lo, hi, n, scale):
    # continuous LUT coordinate of value v; the same map as a 1-D LUT over [lo, hi]
    # (log10 of v for scale log10; v ≤ 0 maps below the table, i.e. to entry 0)
    if scale == SCALE_LOG10:
        if not (v > 0.0):
            return -math.inf
        v = math.log10(v)
        lo = math.log10(lo)
        hi = math.log10(hi)
    return (v - lo) / (hi - lo) * (n - 1)


@njit(cache=True, inline="always")
def _widen(lo, hi):
    # A float32 trilinear sample can exceed its corners' range by a few ulps, and the
    # kernel maps values to LUT positions in its own precision: widen before testing.
    # A constant cell too: the kernel's weight form c·(1 − f) + c·f is c only to an ulp
    # (except c = 0, whose widening is 0).
    e = VALUE_SLACK * max(abs(lo), abs(hi))
    return lo - e, hi + e


@njit(cache=True, inline="always")
def lut_empty(table, vmin, vmax, lo, hi, scale):
    """Whether a 1-D opacity table is 0 for every value in ``[vmin, vmax]``; a device function.

    The table has ``n`` entries over ``[lo, hi]``, clamped outside, linear between
    entries. Conservative against rounding: the value range is widened by VALUE_SLACK
    (relative; a constant cell too, except 0) and its entry range by INDEX_SLACK entries
    on each side. Values at or beyond an end of the range read exactly the end entry
    (the kernel clamps the position), so those need no slack.

    Parameters
    ----------
    table : float64 array (levels, n)
        :func:`range_max_table` of the opacity entries.
    vmin, vmax : float
        The cell's value range (data values); NaN is never empty.
    lo, hi : float
        Data values of the first and last entry (``lo > 0`` for log10).
    scale : int
        SCALE_LINEAR or SCALE_LOG10 (log10: values <= 0 read the first entry).

    Returns
    -------
    bool
        True when no value of the range can get a non-zero opacity.
    """
    n = table.shape[1]
    if math.isnan(vmin) or math.isnan(vmax):
        return False
    vmin, vmax = _widen(vmin, vmax)
    x0 = _lut_coord(vmin, lo, hi, n, scale)
    x1 = _lut_coord(vmax, lo, hi, n, scale)
    if math.isnan(x0) or math.isnan(x1):
        return False
    if x1 <= 0.0:
        i0 = 0
        i1 = 0
    elif x0 >= n - 1:
        i0 = n - 1
        i1 = n - 1
    else:
        x0 -= INDEX_SLACK
        x1 += INDEX_SLACK
        i0 = 0 if not (x0 > 0.0) else int(math.floor(x0))
        i1 = n - 1 if x1 >= n - 1 else int(math.ceil(x1))
    return not (range_max(table, i0, i1) > 0.0)


@njit(cache=True, inline="always")
def _interval_dist(x, lo, hi):
    if x < lo:
        return lo - x
    if x > hi:
        return x - hi
    return 0.0


@njit(cache=True, inline="always")
def _tf2d_box_empty(levoy, tris, vmin, vmax, gmax):
    """Whether the exact 2-D TF is 0 on [vmin, vmax] × [0, gmax] (conservative)."""
    if math.isnan(vmin) or math.isnan(vmax) or math.isnan(gmax):
        return False
    vmin, vmax = _widen(vmin, vmax)
    gmax = gmax * (1.0 + VALUE_SLACK)
    for i in range(levoy.shape[0]):
        if levoy[i, 2] > 0.0:
            d = _interval_dist(levoy[i, 0], vmin, vmax)
            if d <= levoy[i, 1] * gmax:
                return False
    for i in range(tris.shape[0]):
        if tris[i, 5] > 0.0:
            ghi = min(tris[i, 4], gmax)
            if ghi >= tris[i, 3]:
                d = _interval_dist(tris[i, 0], vmin, vmax)
                if d <= tris[i, 1] * ghi / tris[i, 2]:
                    return False
    return True


@njit(cache=True, nogil=True)
def _classify_field(mn, mx, gmx, table, lo, hi, scale, has1d, levoy, tris, empty):
    ncz, ncy, ncx = mn.shape
    for cz in prange(ncz):
        for cy in range(ncy):
            for cx in range(ncx):
                if not empty[cz, cy, cx]:
                    continue
                a = mn[cz, cy, cx]
                b = mx[cz, cy, cx]
                e = True
                if has1d:
                    e = lut_empty(table, a, b, lo, hi, scale)
                if e and (levoy.shape[0] + tris.shape[0]) > 0:
                    e = _tf2d_box_empty(levoy, tris, a, b, gmx[cz, cy, cx])
                if not e:
                    empty[cz, cy, cx] = False


@dataclass(frozen=True)
class FieldCells:
    """What :func:`empty_cells` needs of one field that contributes opacity.

    Parameters
    ----------
    mn, mx : float arrays (ncz, ncy, ncx)
        Per-cell value range from :func:`build_minmax`.
    opacity : 1-D array, optional
        The field's 1-D opacity table (``a`` per entry, any length ≥ 1), entries
        at equal steps of the scaled value over ``range``, clamped outside,
        linear in between (as :meth:`volpipe.render.transfer.TransferFunction.bake`).
        ``None``: the field has no 1-D opacity.
    range : (lo, hi)
        Data values of the first and last table entry.
    scale : {"linear", "log10"}
        log10: values ≤ 0 read the first entry.
    tf2d : TransferFunction2D, optional
        The field's 2-D primitives.
    gmax : float array (ncz, ncy, ncx), optional
        Per-cell max |∇f| from :func:`build_gradient_max` (required with ``tf2d``).
    """

    mn: np.ndarray
    mx: np.ndarray
    opacity: np.ndarray | None = None
    range: tuple = (0.0, 1.0)
    scale: str = "linear"
    tf2d: object = None
    gmax: np.ndarray | None = None

    @classmethod
    def build(cls, data, *, block: int = 8, opacity=None, range=(0.0, 1.0), scale="linear",
              tf2d=None, gradient=None) -> "FieldCells":
        """Build the cells of one field (and of its gradient when ``tf2d`` has primitives).

        Parameters
        ----------
        data : float array (nz, ny, nx)
            The field.
        block : int
            Voxels per cell edge.
        opacity, range, scale, tf2d
            As the class's attributes.
        gradient : float array (3, nz, ny, nx), optional
            The gradient the renderer samples; required with a non-empty ``tf2d``.

        Returns
        -------
        FieldCells

        Raises
        ------
        ValueError
            For a non-empty ``tf2d`` without ``gradient``, or as :func:`build_minmax`.
        """
        mn, mx = build_minmax(data, block=block)
        gmax = None
        if tf2d:
            if gradient is None:
                raise ValueError("FieldCells.build: a 2-D transfer function needs the gradient")
            gmax = build_gradient_max(gradient, block=block)
        return cls(mn, mx, opacity=opacity, range=tuple(range), scale=scale, tf2d=tf2d, gmax=gmax)


def empty_cells(fields) -> np.ndarray:
    """Cells in which every field is transparent.

    Parameters
    ----------
    fields : sequence of FieldCells
        One per field that contributes opacity (leave out fields of weight 0 and
        colour-only fields). A cell is empty only if it is empty in all of them.

    Returns
    -------
    bool array (ncz, ncy, ncx)
        True where the cell can be skipped.

    Raises
    ------
    ValueError
        For no fields, an item that is not a FieldCells, mismatched cell shapes, an
        unknown scale, an empty or NaN opacity table, a range not valid for its scale,
        or a 2-D transfer function without ``gmax``.
    """
    from .transfer2d import LEVOY_COLS, TRIANGLE_COLS, TransferFunction2D
    fields = list(fields)
    if not fields:
        raise ValueError("empty_cells: no fields given")
    empty = None
    for k, fd in enumerate(fields):
        if not isinstance(fd, FieldCells):
            raise ValueError(f"empty_cells: item {k} is a {type(fd).__name__}, expected FieldCells")
        mn = np.ascontiguousarray(fd.mn, dtype=np.float64)
        mx = np.ascontiguousarray(fd.mx, dtype=np.float64)
        if empty is None:
            empty = np.ones(mn.shape, dtype=np.bool_)
        if mn.ndim != 3 or mn.shape != empty.shape or mx.shape != empty.shape:
            raise ValueError(f"empty_cells: field {k} has cell shapes {mn.shape}/{mx.shape}, "
                             f"expected {empty.shape}")
        has1d = fd.opacity is not None
        if fd.scale not in ("linear", "log10"):
            raise ValueError(f"empty_cells: field {k} scale {fd.scale!r}, expected 'linear' or 'log10'")
        scale = SCALE_LINEAR if fd.scale == "linear" else SCALE_LOG10
        if has1d:
            op = np.asarray(fd.opacity, dtype=np.float64).ravel()
            if op.size == 0 or np.any(np.isnan(op)):
                raise ValueError(f"empty_cells: field {k} opacity table is empty or has NaN")
            table = range_max_table(op)
            lo, hi = (float(x) for x in fd.range)
            if not hi > lo or (scale == SCALE_LOG10 and not lo > 0):
                raise ValueError(f"empty_cells: field {k} range {fd.range!r} is not valid for "
                                 f"scale {fd.scale!r}")
        else:
            table, lo, hi = np.zeros((1, 1)), 0.0, 1.0
        tf2d = fd.tf2d if fd.tf2d is not None else TransferFunction2D()
        if not isinstance(tf2d, TransferFunction2D):
            raise ValueError(f"empty_cells: field {k} tf2d must be a TransferFunction2D, got {tf2d!r}")
        if tf2d:
            if fd.gmax is None:
                raise ValueError(f"empty_cells: field {k} has a 2-D transfer function but no gmax cells")
            gmx = np.ascontiguousarray(fd.gmax, dtype=np.float64)
            if gmx.shape != empty.shape:
                raise ValueError(f"empty_cells: field {k} gmax shape {gmx.shape}, expected {empty.shape}")
        else:
            gmx = np.zeros(empty.shape)
        levoy = tf2d.levoy_array() if tf2d else np.zeros((0, LEVOY_COLS))
        tris = tf2d.triangle_array() if tf2d else np.zeros((0, TRIANGLE_COLS))
        _classify_field(mn, mx, gmx, table, lo, hi, scale, has1d, levoy, tris, empty)
    return empty


# --------------------------------------------------------------------------- marching

@njit(cache=True, inline="always")
def cell_of(ix, iy, iz, block, ncx, ncy, ncz):
    """Cell of a sample at continuous grid index coordinates; a device function.

    Parameters
    ----------
    ix, iy, iz : float
        Index coordinates (x, y, z order; voxels from the first grid point), any
        precision; below 0 maps to cell 0.
    block : int
        Voxels per cell edge.
    ncx, ncy, ncz : int
        Cells per axis; the last cell takes every index past its start.

    Returns
    -------
    tuple of int (cx, cy, cz)
    """
    return (_cell1(ix, block, ncx), _cell1(iy, block, ncy), _cell1(iz, block, ncz))


@njit(cache=True, inline="always")
def _cell1(p, block, nc):
    # floor(max(floor(p), 0) / block) without a 64-bit integer division (the costly part
    # of a look-up): (i + 0.5) / block is at least 0.5 / block from an integer, so
    # rounding (or a reciprocal multiply, hoisted out of the ray loop) cannot cross one.
    # int() truncates toward zero: for p < 0 both forms clamp to cell 0.
    i = max(int(p), 0)
    return min(int((i + 0.5) / block), nc - 1)


@njit(cache=True, inline="always")
def _axis_exit(p, d, c, r, block, nc, n):
    # parameter distance along one axis to the (margin-shrunk) exit plane of the run of
    # cells c - r … c + r (clipped to the grid). Times the reciprocal, which LLVM hoists
    # out of a ray's loop: its extra rounding (a few ulps of a distance of at most the
    # grid) lies far inside SKIP_MARGIN
    if d > 0.0:
        hi = (c + r + 1) * block if c + r < nc - 1 else n - 1
        return (hi - SKIP_MARGIN - p) * (1.0 / d)
    if d < 0.0:
        lo = (c - r) * block if c > r else 0
        return (lo + SKIP_MARGIN - p) * (1.0 / d)
    return math.inf


@njit(cache=True, inline="always")
def cube_exit_t(ix, iy, iz, dix, diy, diz, cx, cy, cz, r, block, ncx, ncy, ncz, nx, ny, nz):
    """Ray-parameter distance to the exit of a cube of cells; a device function.

    The cube is the cells within Chebyshev radius ``r`` of cell (cx, cy, cz), clipped to
    the grid (``r = 0``: the cell itself); its faces are moved SKIP_MARGIN index units
    inwards. The last cell along an axis ends at the last grid point. Only the faces the
    ray heads for count, so this is also the exit of the box ``c + (a, b, e) · s``,
    ``0 <= a, b, e <= r``, ahead of a ray of signs ``s`` (:func:`cell_runs`).

    Parameters
    ----------
    ix, iy, iz : float
        The sample's grid index coordinates (voxels, x, y, z order).
    dix, diy, diz : float
        Ray direction in index units per unit of the ray parameter (world direction
        divided by spacing, voxels per world unit).
    cx, cy, cz : int
        The sample's cell (:func:`cell_of`).
    r : int
        Chebyshev radius of the cube (cells, >= 0).
    block : int
        Voxels per cell edge.
    ncx, ncy, ncz : int
        Cells per axis.
    nx, ny, nz : int
        Grid points per axis.

    Returns
    -------
    float
        Distance in the renderer's ray parameter ``t`` (world units along the unit
        direction), in the arguments' precision (float64 when they mix); ``inf`` for
        a zero direction; ≤ 0 at or past the shrunk exit plane.
    """
    tx = _axis_exit(ix, dix, cx, r, block, ncx, nx)
    ty = _axis_exit(iy, diy, cy, r, block, ncy, ny)
    tz = _axis_exit(iz, diz, cz, r, block, ncz, nz)
    return min(tx, min(ty, tz))


def forward_max(cellval, *, levels: int = 4) -> np.ndarray:
    """Maxima of a cell grid over growing boxes ahead of a ray, per octant of directions.

    Parameters
    ----------
    cellval : float array (ncz, ncy, ncx)
        A value per cell (the renderer's widened max or −min).
    levels : int
        Number of levels ``L`` (>= 1).

    Returns
    -------
    float64 array (8, L, ncz, ncy, ncx)
        ``[o, l, c]``: the maximum over the box of cells ``c + (a, b, e) · s``,
        ``0 <= a, b, e < 2^l`` (clipped to the grid), ``s`` the signs of octant ``o``
        (:func:`octant_of`); level 0 is ``cellval`` itself. A ray heading into the octant
        leaves that box at :func:`cube_exit_t` with radius ``2^l − 1``. Built by doubling,
        one axis at a time: the box of edge 2h is the maximum of the box of edge h and
        the one h cells ahead.

    Raises
    ------
    ValueError
        For a grid that is not 3-D or ``levels`` that is not an integer >= 1.
    """
    v = np.asarray(cellval, dtype=np.float64)
    if v.ndim != 3:
        raise ValueError(f"forward_max: expected a 3-D cell grid, got shape {v.shape}")
    if isinstance(levels, bool) or not isinstance(levels, (int, np.integer)) or levels < 1:
        raise ValueError(f"forward_max: levels must be an integer >= 1, got {levels!r}")
    out = np.empty((8, int(levels)) + v.shape)
    for o in range(8):
        signs = (-1 if o & 4 else 1, -1 if o & 2 else 1, -1 if o & 1 else 1)  # z, y, x
        cur = v.copy()
        out[o, 0] = cur
        for lev in range(1, int(levels)):
            h = 1 << (lev - 1)
            for axis, sgn in enumerate(signs):
                n = cur.shape[axis]
                if h >= n:
                    continue  # the box ahead already reaches the grid's end
                near = [slice(None)] * 3
                far = [slice(None)] * 3
                if sgn > 0:  # cell i takes i + h
                    near[axis], far[axis] = slice(0, n - h), slice(h, n)
                else:  # cell i takes i - h
                    near[axis], far[axis] = slice(h, n), slice(0, n - h)
                np.maximum(cur[tuple(near)], cur[tuple(far)], out=cur[tuple(near)])
            out[o, lev] = cur
    return out


@njit(cache=True, nogil=True)
def _forward_runs_kernel(label, sz, sy, sx, cap, out):
    # out[c] = the largest r (<= cap) such that the box of cells c + (a, b, e) · s,
    # 0 <= a, b, e < r, clipped to the grid, holds one label: a largest-square dynamic
    # programme, from the far end of the octant back (the box of r + 1 at c is c and the
    # boxes of r at its 7 forward neighbours; a neighbour outside the grid asks nothing)
    ncz, ncy, ncx = label.shape
    for a in range(ncz):
        z = ncz - 1 - a if sz > 0 else a
        for b in range(ncy):
            y = ncy - 1 - b if sy > 0 else b
            for c in range(ncx):
                x = ncx - 1 - c if sx > 0 else c
                lab = label[z, y, x]
                r = cap
                for o in range(1, 8):
                    zz = z + sz * ((o >> 2) & 1)
                    yy = y + sy * ((o >> 1) & 1)
                    xx = x + sx * (o & 1)
                    if 0 <= zz < ncz and 0 <= yy < ncy and 0 <= xx < ncx:
                        rn = out[zz, yy, xx] + 1 if label[zz, yy, xx] == lab else 1
                        if rn < r:
                            r = rn
                out[z, y, x] = r


@njit(cache=True, inline="always")
def octant_of(dx, dy, dz):
    """The :func:`cell_runs` octant of a ray direction; a device function too.

    Parameters
    ----------
    dx, dy, dz : float
        Ray direction (any units).

    Returns
    -------
    int
        Bit 0 set for ``dx < 0``, bit 1 for ``dy < 0``, bit 2 for ``dz < 0`` (a zero
        component counts as positive: the ray never leaves its cell along that axis).
    """
    return (1 if dx < 0 else 0) | (2 if dy < 0 else 0) | (4 if dz < 0 else 0)


def constant_labels(mn, mx) -> np.ndarray:
    """Labels of the cells where one field is a single finite constant.

    Parameters
    ----------
    mn, mx : float array (ncz, ncy, ncx)
        The field's per-cell minimum and maximum (:func:`build_minmax`: over every point a
        sample in the cell reads; a cell with NaN or ±inf has ``mn < mx``).

    Returns
    -------
    int32 array (ncz, ncy, ncx)
        0 where the field varies (or is infinite), else a label > 0, equal in two cells
        exactly when their constants are: the ``uniform`` of :func:`cell_runs` for one field.
    """
    mn = np.asarray(mn)
    mx = np.asarray(mx)
    if mn.shape != mx.shape:
        raise ValueError(f"constant_labels: min grid {mn.shape} and max grid {mx.shape} differ")
    const = (mn == mx) & np.isfinite(mn)
    labels = np.zeros(mn.shape, dtype=np.int32)
    if const.any():
        _, inv = np.unique(mn[const], return_inverse=True)
        labels[const] = inv.reshape(-1).astype(np.int32) + 1
    return labels


def cell_runs(empty, uniform=None) -> np.ndarray:
    """Signed run lengths of an emptiness grid ahead of a ray, per octant of directions.

    A ray in cell ``c`` heading into octant ``o`` (:func:`octant_of`) stays, until it
    leaves it, in the box of cells ``c + (a, b, e) · s`` with ``0 <= a, b, e < r``, where
    ``s`` is the octant's sign per axis and ``r = |runs[o, c]|`` (the box clipped to the
    grid; :func:`cube_exit_t` with radius ``r - 1`` gives its exit, since a ray heading
    into the octant meets only the faces on its side). The box holds one kind of cell:

    * ``runs = r >= 1``: every cell in it is empty, so the ray may jump to its exit;
    * ``runs = -r`` (``-2^24 < -r <= -1``): every cell is visible and not uniform, so the
      ray needs no look-up before its exit;
    * ``runs = UNIFORM_BASE - r``: every cell is uniform with the same constants
      (``uniform``'s labels), whose samples the ray composites in closed form.

    ``r`` is the largest such box's edge, capped at the grid's largest dimension. A box
    ahead of the ray is larger than one centred on its cell, and a ray leaving a kind of
    cells behind meets a long box at once instead of a cube that grows by a cell a step.

    Parameters
    ----------
    empty : bool array (ncz, ncy, ncx)
        :func:`empty_cells`.
    uniform : int array (ncz, ncy, ncx), optional
        :func:`uniform_labels` (> 0 where uniform, equal where the constants are);
        ignored where ``empty``.

    Returns
    -------
    int32 array (8, ncz, ncy, ncx)
        The codes above, per octant.

    Raises
    ------
    ValueError
        For a grid that is not 3-D or a ``uniform`` of another shape.
    """
    e = np.asarray(empty, dtype=bool)
    if e.ndim != 3:
        raise ValueError(f"cell_runs: expected a 3-D emptiness grid, got shape {e.shape}")
    ur = np.zeros(e.shape, dtype=np.int32) if uniform is None else np.asarray(uniform)
    if ur.shape != e.shape:
        raise ValueError(f"cell_runs: uniform grid shape {ur.shape}, expected {e.shape}")
    u = (ur > 0) & ~e
    label = np.where(e, -1, np.where(u, ur, 0)).astype(np.int64)
    cap = max(e.shape)
    out = np.empty((8,) + e.shape, dtype=np.int32)
    run = np.empty(e.shape, dtype=np.int64)
    for o in range(8):
        _forward_runs_kernel(label, -1 if o & 4 else 1, -1 if o & 2 else 1,
                             -1 if o & 1 else 1, cap, run)
        out[o] = np.where(e, run, np.where(u, UNIFORM_BASE - run, -run))
    return out


@njit(cache=True, inline="always")
def steps_to_skip(dist, ds):
    """Whole steps from the current sample to the first one not guaranteed inside the cell.

    A device function: samples ``k+1 … k+n−1`` are skipped, ``k+n`` is evaluated.

    Parameters
    ----------
    dist : float
        :func:`cube_exit_t` of the current sample (ray parameter).
    ds : float
        The step (same parameter, > 0).

    Returns
    -------
    int
        ``n = max(1, ceil(dist / ds))``; 1 when ``dist`` is not > 0 (NaN included).
    """
    if not (dist > 0.0):
        return 1
    n = math.ceil(dist / ds)
    return max(1, int(n))
