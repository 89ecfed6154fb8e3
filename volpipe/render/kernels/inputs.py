"""The named inputs of the ray-casting kernels, built once per scene × grid by
:mod:`volpipe.render.api` (typed ``NamedTuple`` s of arrays and scalars, which Numba
passes as structs: nothing indexes an argument tuple by position).

The floating type of every ``float`` field and array marked "working" is the render's
precision (float32 or float64); the volume data is always float32.

The *kind* tuples pick the ray march: each is its own Numba type, so the driver
(:func:`volpipe.render.kernels.driver.render_bands`) is compiled once per kind that a
scene uses, and only that march is compiled into it. The kinds without parameters
(``CompositeOne`` … ``Isosurface``) subclass one tuple whose ``tag`` field is unused: the
subclass itself is the kind.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np


class VolumeIn(NamedTuple):
    """The grid and its samples.

    Attributes
    ----------
    data : float32 (nz * ny * nx * nc,)
        Flat C-order view of ``vox[z, y, x, c]``: the used fields and, for shaded or 2-D
        classified scenes, their gradients (x, y, z, world units) interleaved voxel by
        voxel, so one trilinear stencil serves every component.
    nc, nx, ny, nz : int
        Components per voxel and grid points per axis.
    box_lo, box_hi, inv_sp : float64 (3,)
        Box of grid points (x, y, z, world units) and reciprocal spacing (voxels per
        world unit).
    finite : bool
        No component holds a NaN/Inf voxel.
    """

    data: np.ndarray
    nc: int
    nx: int
    ny: int
    nz: int
    box_lo: np.ndarray
    box_hi: np.ndarray
    inv_sp: np.ndarray
    finite: bool


class MarchVolume(NamedTuple):
    """:class:`VolumeIn` as the marches see it (built per tile by the driver).

    The box travels as tuples, not arrays, so that passing the volume to a function
    costs one reference count, not four.

    Attributes
    ----------
    data : float32 (nz * ny * nx * nc,)
        ``VolumeIn.data``, borrowed (``sampling.borrow``: no reference count).
    box_lo, box_hi, inv_sp : tuple of 3 float64
        As ``VolumeIn``'s (x, y, z; world units, and voxels per world unit).
    nc, nx, ny, nz, finite : int, int, int, int, bool
        As ``VolumeIn``'s.
    """

    data: np.ndarray
    nc: int
    nx: int
    ny: int
    nz: int
    box_lo: tuple
    box_hi: tuple
    inv_sp: tuple
    finite: bool


class ViewIn(NamedTuple):
    """Camera and image window.

    Attributes
    ----------
    frame : float64 (13,)
        position(3), forward(3), right(3), up(3), scale (tan(view_angle/2) for
        perspective, the parallel scale for orthographic).
    perspective : bool
        Perspective (True) or orthographic rays.
    width, height : int
        The full image (jitter and ray directions follow the full image's pixels).
    row0, col0 : int
        Window origin: output pixel (i, j) is image pixel (row0 + i, col0 + j).
    ss : int
        Supersampling: ss × ss strata per pixel.
    visible : int64 (4,)
        Image columns ``[visible[0], visible[1]]`` and rows ``[visible[2], visible[3]]``
        (inclusive, full-image pixels) outside which no ray meets a visible macrocell: the
        driver marches no ray there (``volpipe.render.api.visible_rect``).
    """

    frame: np.ndarray
    perspective: bool
    width: int
    height: int
    row0: int
    col0: int
    ss: int
    visible: np.ndarray


class RayIn(NamedTuple):
    """Per-ray options.

    Attributes
    ----------
    step : working float
        Step length, world units.
    et : working float
        Early-termination opacity (1 disables).
    jitter : bool
        Offset each ray's samples by a seeded fraction of a step (``sampling.jitter_u``).
    seed : int
        Jitter seed.
    nearest : bool
        Nearest-neighbour instead of trilinear sampling.
    iso : working float
        Isovalue (isosurface mode).
    """

    step: float
    et: float
    jitter: bool
    seed: int
    nearest: bool
    iso: float


class ChannelsIn(NamedTuple):
    """One channel per transfer entry (see ``volpipe.render.api.channel_luts``).

    Attributes
    ----------
    comp, ccomp : int64 (K,)
        Component of ``VolumeIn.data`` read for opacity / for colour.
    gcomp : int64 (K,)
        First of the three gradient components of the entry's field, -1 for none.
    norm : float64 (K, 4)
        ``lo, inv`` of the LUT coordinate for opacity, then colour (float64: the factor
        ``(n-1)/(hi-lo)`` of a denormal range exceeds float32).
    log : int64 (K, 2)
        1 where the opacity / colour scale is log10.
    diffnorm : int64 (K,)
        1 where the colour coordinate differs from the opacity one.
    lut : working (K, n, 6)
        ``r, g, b, a, sigma, alpha_step`` (``volpipe.render.kernels.classify``).
    wu : float64 (K, 2)
        Weight and 1 / opacity_unit (the 2-D primitives' extinction).
    crange : int64 (K,)
        Bit 0: values below the colour range take ``crgb[k, 0]``; bit 1: values above
        it take ``crgb[k, 1]`` (a preset's below/above-range colours); 0: clamped.
    crgb : working (K, 2, 3)
        The below- and above-range colours, linear RGB.
    """

    comp: np.ndarray
    ccomp: np.ndarray
    gcomp: np.ndarray
    norm: np.ndarray
    log: np.ndarray
    diffnorm: np.ndarray
    lut: np.ndarray
    wu: np.ndarray
    crange: np.ndarray
    crgb: np.ndarray


class CellsIn(NamedTuple):
    """Macrocells for empty-space skipping (``volpipe.render.macrocells``).

    Attributes
    ----------
    empty : int32 (8, ncz, ncy, ncx)
        Composite: ``cell_runs`` (per octant of ray directions) of the cells transparent
        in every channel; (1, 1, 1, 1) disables.
    cellval : float64 (8, 2 L, ncz, ncy, ncx)
        MIP / MinIP, per octant of ray directions: per-cell max (or −min) widened, its
        maxima (levels l < L) and minima (levels L + l) over the boxes of edge ``2^l``
        ahead of the ray (``macrocells.forward_max``); (1, 1, 1, 1, 1) disables.
    block : int
        Voxels per cell edge.
    """

    empty: np.ndarray
    cellval: np.ndarray
    block: int


class ExtraIn(NamedTuple):
    """Shading and 2-D transfer functions.

    Attributes
    ----------
    shade : working (volpipe.render.shading.N_PARAMS,)
        ``Shading.to_array()``; model none disables.
    levoy, lspan, tris, tspan : float64 (L, 6), int64 (K, 2), float64 (M, 10), int64 (K, 2)
        2-D primitives and each channel's rows of them (``volpipe.render.transfer2d.pack``).
    """

    shade: np.ndarray
    levoy: np.ndarray
    lspan: np.ndarray
    tris: np.ndarray
    tspan: np.ndarray


# --- ray-march kinds (one compiled driver each) -----------------------------------

class _Kind(NamedTuple):
    """A march kind without parameters; its subclasses differ only by type.

    Attributes
    ----------
    tag : int
        Unused (a NamedTuple needs a field); the type itself is the kind.
    """

    tag: int = 0


class CompositeOne(_Kind):
    """Composite, one field and channel, colour by its own coordinate, no 2-D
    primitives, unshaded: :mod:`volpipe.render.kernels.march_composite`."""

    __slots__ = ()


class CompositeOneShaded(_Kind):
    """:class:`CompositeOne` with shading; the gradient rides in components 1–3."""

    __slots__ = ()


class CompositeMix(_Kind):
    """Composite, the general case: several channels mixed as media, colour from
    another field or range, 2-D primitives, shading: :mod:`.march_mix`."""

    __slots__ = ()


class CompositeMulti(_Kind):
    """:class:`CompositeMix` where every channel colours by its own value through its own
    1-D LUT (no 2-D primitives, colour fields or range colours), shaded or not:
    :func:`.march_mix.run_multi`, the same arithmetic without the per-channel tests."""

    __slots__ = ()


class Extreme(NamedTuple):
    """MIP or MinIP: :mod:`.march_extreme`.

    Attributes
    ----------
    is_max : bool
        True for MIP (the maximum sample), False for MinIP (the minimum).
    """

    is_max: bool = True


class Average(_Kind):
    """Length-weighted average of the first entry's field: :mod:`.march_average`."""

    __slots__ = ()


class Isosurface(_Kind):
    """First crossing of the isovalue, bisected: :mod:`.march_iso`."""

    __slots__ = ()


class CompositeSegments(NamedTuple):
    """Composite over segments, pre-integrated and/or with a step per macrocell
    (``render.integration``, ``render.step_mode``): :mod:`.march_segments`. Any number
    of channels, shaded or not; no 2-D primitives. The kind carries its own tables.

    Attributes
    ----------
    preint, adaptive : bool
        Pre-integrated classification; a step level per macrocell.
    sig : float64 (K, n)
        Extinction per world length at the LUT entries (the LUT's ``sigma`` column).
    cum, opq : float64 (K, n), int64 (K, n)
        ``volpipe.render.preintegration.PreintTable`` cumulative extinction and opaque
        interval counts ((1, 2) when not pre-integrated).
    ctab : working (K, N, N, 3)
        Mean colour per (front, back) table node.
    tscale : float
        Table nodes per LUT entry, ``(N − 1) / (n − 1)``.
    levels : int8 (ncz, ncy, ncx)
        Adaptive: per macrocell the step level ``l`` (step ``Δs · 2^l``), ``−1 − l`` where
        the cell is empty (skipped); (1, 1, 1) with fixed steps.
    lblock : int
        Voxels per macrocell edge of ``levels``.
    """

    preint: bool
    adaptive: bool
    sig: np.ndarray
    cum: np.ndarray
    opq: np.ndarray
    ctab: np.ndarray
    tscale: float
    levels: np.ndarray
    lblock: int
