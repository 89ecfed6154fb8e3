"""The validating Python API around the Numba kernels: ``render(scene, timestep)``.

Everything the kernels need is prepared here once per scene × grid, as the named
inputs of :mod:`volpipe.render.kernels.inputs`: the fields (and the gradients that
shading or 2-D transfer functions read) interleaved voxel by voxel, one LUT per
transfer entry (a "channel"), the macrocells, the camera frame and the box; and the
march *kind* the scene needs, so that only that march is compiled. See
:mod:`volpipe.render.kernels.composite` for the exact sample model.
"""
from __future__ import annotations

import os
import threading
import time
import weakref
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

# first: the renderer's cache set-up imports Numba the way volpipe/startup.py says
from ._numba_cache import install as _install_cache
import numba  # noqa: E402

from .camera import Camera
from ..scene import Scene, SceneError
from .transfer import LUT_SIZE, SIGMA_MAX, TransferFunction
from ..volume import Grid, Timestep, Volume
from .kernels import inputs as KI
from .kernels.classify import L_ASTEP, L_SIGMA, LUT_COLUMNS
from .kernels.driver import render_bands, scratch_shape
from .macrocells import block_for

__all__ = ["render", "RenderResult", "RenderCancelled", "prepare", "channel_luts"]

_install_cache()  # cached kernels keyed by all renderer sources (see _numba_cache)

_WARM: set = set()  # kernel signatures already compiled/loaded in this process


@dataclass
class RenderResult:
    """One rendered image.

    Attributes
    ----------
    rgba : ndarray, shape (height, width, 4), float32 (or float64 with precision float64)
        Linear RGB premultiplied by alpha, and alpha; no background.
    depth : ndarray, shape (height, width), dtype as rgba
        Distance along the ray (from the camera position, or the image plane for
        orthographic) to the first sample with accumulated opacity >= 0.5, to
        the MIP/MinIP extreme, or to the isosurface; ``inf`` where there is none.
    stats : dict
        ``samples`` (volume samples taken), ``rays``, ``render_s`` (kernel wall
        time), ``compile_s`` (kernel compile or cache load in this process, 0
        when already warm), ``samples_per_s``, ``step_world``, ``mode``,
        ``precision``, ``width``, ``height``, ``supersample``, ``samples_skipped``
        (samples empty-space skipping did not take), ``samples_closed_form``
        (samples of uniform cells added in closed form, not sampled),
        ``effective_samples_per_s`` ((taken + skipped + closed form) / render_s),
        ``empty_cells`` (fraction of macrocells skipped), ``uniform_cells`` (fraction
        of macrocells visible with every component constant), ``skip_build_s`` (min/max grid and classification time),
        ``shading`` (model), ``gradient_fields`` (fields whose gradient was
        needed), ``gradient_s`` (gradient computation, 0 when cached),
        ``nonfinite`` ({field: count of NaN/Inf voxels} of the fields used; such
        voxels are empty: a sample whose interpolation stencil touches one is skipped).
    scene : Scene
    camera : Camera
    grid : Grid
    metadata : dict
        Free-form provenance the writers store with the image.

    Examples
    --------
    With ``s`` and ``ts`` as in :func:`render`'s example:

    >>> r = volpipe.render(s, ts)  # doctest: +SKIP
    >>> r.rgba.shape, r.stats["rays"]  # doctest: +SKIP
    ((4, 4, 4), 16)
    """

    rgba: np.ndarray
    depth: np.ndarray
    stats: dict
    scene: Scene
    camera: Camera
    grid: Grid
    metadata: dict = field(default_factory=dict)


@dataclass
class Prepared:
    """Kernel inputs for one scene and grid (see ``kernels.driver.render_bands``).

    Attributes
    ----------
    kind : NamedTuple
        The march kind (``kernels.inputs``: ``CompositeOne`` … ``CompositeSegments``).
    view, vol, chans, cells, ray, extra : NamedTuple
        The named inputs ``ViewIn``, ``VolumeIn``, ``ChannelsIn``, ``CellsIn``, ``RayIn``,
        ``ExtraIn``.
    width, height : int
        The full image (pixels).
    dtype : {numpy.float32, numpy.float64}
        Working precision.
    camera : Camera
    grid : Grid
        The grid rendered (thickened where an axis has one point, :func:`thicken`).
    transfer : dict of {str: TransferFunction}
        The kernel's transfer functions (:func:`kernel_transfer`).
    skip_build_s : float
        Seconds spent building the macrocell grids.
    empty_fraction, uniform_fraction : float
        Fractions of macrocells empty / uniform (0 with skipping off).
    shading : str
        The shading model.
    gradient_fields : list of str
        Fields whose gradient the kernel reads.
    gradient_s : float
        Seconds spent computing gradients (0 when cached or given).
    nonfinite : dict of {str: int}
        NaN/Inf voxels per used field.
    segments : dict
        Statistics of the segment march (``segments.segment_kind``); empty otherwise.
    """

    kind: tuple
    view: KI.ViewIn
    vol: KI.VolumeIn
    chans: KI.ChannelsIn
    cells: KI.CellsIn
    ray: KI.RayIn
    extra: KI.ExtraIn
    width: int
    height: int
    dtype: type
    camera: Camera
    grid: Grid
    transfer: dict
    skip_build_s: float = 0.0
    empty_fraction: float = 0.0
    shading: str = "none"
    gradient_fields: list = field(default_factory=list)
    gradient_s: float = 0.0
    nonfinite: dict = field(default_factory=dict)
    uniform_fraction: float = 0.0
    segments: dict = field(default_factory=dict)  # segment march statistics (segments.py)


def _view(cam: Camera, width: int, height: int, ss: int) -> KI.ViewIn:
    if cam.projection == "perspective":
        scale, persp = np.tan(np.radians(cam.view_angle) / 2.0), True
    else:
        scale, persp = cam.parallel_scale, False
    frame = np.concatenate([cam.position, cam.forward, cam.right, cam.up, [scale]]).astype(np.float64)
    return KI.ViewIn(frame, persp, int(width), int(height), 0, 0, int(ss), _ALL_VISIBLE.copy())


_ALL_VISIBLE = np.array([-(1 << 62), 1 << 62, -(1 << 62), 1 << 62], dtype=np.int64)
_NONE_VISIBLE = np.array([0, -1, 0, -1], dtype=np.int64)
_CULLED_KINDS = (KI.CompositeOne, KI.CompositeOneShaded, KI.CompositeMix, KI.CompositeMulti)


def visible_rect(cam: Camera, grid: Grid, empty: np.ndarray, block: int, width: int,
                 height: int) -> np.ndarray:
    """The image pixels whose rays may meet a visible macrocell.

    The visible cells' bounding box, widened by one voxel, is projected (its 8 corners,
    :meth:`Camera.project`); the rays of a pixel lie inside the pixel, so a pixel whose
    square lies outside the corners' bounding rectangle, widened by one pixel, has no ray
    that meets a visible cell, and its composite is exactly empty.

    Parameters
    ----------
    cam : Camera
    grid : Grid
    empty : int32 array (8, ncz, ncy, ncx)
        ``macrocells.cell_runs`` codes (> 0: empty); size 1: no skipping, every pixel.
    block : int
        Voxels per cell edge.
    width, height : int
        The full image (pixels).

    Returns
    -------
    int64 array (4,)
        ``[col_lo, col_hi, row_lo, row_hi]``, inclusive (``ViewIn.visible``); every pixel
        when a corner lies at or behind a perspective camera.
    """
    if empty.size <= 1:
        return _ALL_VISIBLE.copy()
    cz, cy, cx = np.nonzero(empty[0] <= 0)  # a cell's kind is the same in every octant
    if cz.size == 0:
        return _NONE_VISIBLE.copy()
    dims = np.asarray(grid.dims)  # (nx, ny, nz)
    lo = np.array([cx.min(), cy.min(), cz.min()]) * block - 1.0
    hi = np.minimum((np.array([cx.max(), cy.max(), cz.max()]) + 1) * block, dims - 1) + 1.0
    idx = np.array([[(hi if (k >> a) & 1 else lo)[a] for a in range(3)] for k in range(8)])
    corners = np.asarray(grid.origin) + idx * np.asarray(grid.spacing)
    rc = cam.project(corners, width, height)
    if not np.all(np.isfinite(rc)):
        return _ALL_VISIBLE.copy()  # a corner at or behind the camera: no bound
    rc = np.clip(rc, -2.0 ** 52, 2.0 ** 52)  # a corner just in front projects far out
    r0, c0 = np.floor(rc.min(axis=0)) - 1
    r1, c1 = np.floor(rc.max(axis=0)) + 1
    return np.array([c0, c1, r0, r1], dtype=np.int64)


_VOX_CACHE: dict = {}  # identities of the source arrays -> (weakrefs, interleaved array)


def _root(a: np.ndarray) -> np.ndarray:
    """The array that owns ``a``'s memory (``a`` itself if it owns it)."""
    while isinstance(a.base, np.ndarray):
        a = a.base
    return a


def _interleave(arrays: list) -> np.ndarray:
    """``(nz, ny, nx, C)`` float32 with ``arrays[c]`` (each (nz, ny, nx)) as component c: a
    sample's stencil then touches the same cache lines for every component. A view (no
    copy) for one array; the last result is cached (once per timestep and scene kind).

    The cache key is each array's owner, address, shape and strides, not the array object:
    the gradient components come as fresh views of the cached gradients on every call."""
    if len(arrays) == 1:
        return np.ascontiguousarray(arrays[0], dtype=np.float32)[..., None]
    roots = [_root(a) for a in arrays]
    key = tuple((id(r), a.__array_interface__["data"][0], a.shape, a.strides, a.dtype.str)
                for r, a in zip(roots, arrays))
    hit = _VOX_CACHE.get(key)
    if hit is not None and all(w() is r for w, r in zip(hit[0], roots)):
        return hit[1]
    _VOX_CACHE.clear()  # drop the old copy before allocating a new one
    nc = len(arrays)
    out = np.empty(arrays[0].shape + (nc,), dtype=np.float32)
    # in chunks of ~256 kB of the output, every component in turn: the chunk stays in the
    # cache while its components are written (component by component over the whole array
    # read and wrote every output line nc times: 213 -> ~75 ms for three 300³ fields)
    flat = out.reshape(-1, nc)
    src = [a.reshape(-1) for a in arrays]
    chunk = max(1024, (1 << 16) // nc)
    for s in range(0, flat.shape[0], chunk):
        for c in range(nc):
            flat[s:s + chunk, c] = src[c][s:s + chunk]
    try:
        _VOX_CACHE[key] = (tuple(weakref.ref(r) for r in roots), out)
    except TypeError:  # an array that takes no weak reference: not cached
        pass
    return out


def _components(timestep: Timestep, used: list, gnames: list, grads: np.ndarray):
    """The interleaved voxel components: each used field, then the three gradient
    components of each field in ``gnames``; returns (vox, {field: component},
    {field: first gradient component})."""
    arrays = []
    for n in used:
        try:
            arrays.append(timestep[n].data)
        except KeyError as exc:
            raise SceneError(f"fields: {exc.args[0]}") from None
    comp = {n: i for i, n in enumerate(used)}
    gcomp = {}
    for gi, n in enumerate(gnames):
        gcomp[n] = len(arrays)
        arrays.extend(grads[gi, a] for a in range(3))
    return _interleave(arrays), comp, gcomp


def _kind(scene: Scene, tfs: dict, shaded: bool, t2: dict, comp: dict, gcomp: dict,
          diffnorm: np.ndarray) -> tuple:
    """The march a scene needs (one compiled driver each, :mod:`.kernels.inputs`)."""
    mode = scene.render["mode"]
    if mode in ("mip", "minip"):
        return KI.Extreme(mode == "mip")
    if mode == "average":
        return KI.Average()
    if mode == "isosurface":
        return KI.Isosurface()
    names = list(tfs)
    one = (len(names) == 1 and len(comp) == 1 and not t2[names[0]] and not diffnorm[0]
           and (scene.transfer[names[0]].get("color_field") or names[0]) == names[0])
    if one and not shaded:
        return KI.CompositeOne()
    if one and shaded and gcomp.get(names[0]) == 1:
        return KI.CompositeOneShaded()
    own = all(not t2[n] and not diffnorm[i]
              and (scene.transfer[n].get("color_field") or n) == n for i, n in enumerate(names))
    if own:
        return KI.CompositeMulti()
    return KI.CompositeMix()


def kernel_transfer(scene: Scene, grid: Grid) -> dict:
    """The transfer functions of the entries the kernel reads.

    Parameters
    ----------
    scene : Scene
    grid : Grid
        The grid rendered (its smallest spacing is the default opacity unit).

    Returns
    -------
    dict of {str: TransferFunction}
        All entries in composite mode, the first alone in the others (MIP, MinIP,
        average, isosurface).

    Raises
    ------
    SceneError
        For a transfer value the transfer function refuses.
    """
    tfs = scene.transfer_functions(grid)
    if scene.render["mode"] != "composite":
        first = next(iter(tfs))
        tfs = {first: tfs[first]}
    return tfs


def used_fields(scene: Scene, tfs: dict) -> list[str]:
    """The scene's fields the kernel samples.

    Parameters
    ----------
    scene : Scene
    tfs : dict
        The kernel's entries (:func:`kernel_transfer`).

    Returns
    -------
    list of str
        The fields of the entries in ``tfs`` and their colour fields, in the order of
        ``scene.fields``.
    """
    return [n for n in scene.fields if n in tfs or any(
        scene.transfer[t].get("color_field") == n for t in tfs)]


def thicken(timestep: Timestep) -> Timestep:
    """The stated rule for axes with a single point (1×1×1, 1×N×N volumes).

    A lone point along an axis stands for a slab one spacing thick, centred on it, with the
    value constant across the slab: the axis gets two points at ``origin ∓ spacing / 2``
    holding the same values. The chord through it, the closed-form transmittance
    ``(1 − a)^(L / unit)`` and a zero gradient across the slab then hold as for any box.

    Parameters
    ----------
    timestep : Timestep

    Returns
    -------
    Timestep
        The same fields on the thickened grid (the same statistics, run and source).
    """
    g = timestep.grid
    reps = tuple(2 if n == 1 else 1 for n in reversed(g.dims))  # [z, y, x] order
    dims = tuple(2 if n == 1 else n for n in g.dims)
    origin = tuple(o - s / 2 if n == 1 else o for o, s, n in zip(g.origin, g.spacing, g.dims))
    grid = Grid(dims, origin, g.spacing)
    fields = {}
    for name, v in timestep.fields.items():
        vol = Volume(np.tile(v.data, reps), grid, name=v.name, units=v.units, source=v.source)
        vol._stats = v._stats  # same values, same statistics
        fields[name] = vol
    return Timestep(fields, timestep=timestep.timestep, run=timestep.run, source=timestep.source)


def prepare(scene: Scene, timestep: Timestep, *, camera: Camera | None = None,
            gradients=None, buffer_rows: int | None = None) -> Prepared:
    """Validate ``scene`` against ``timestep`` and build the kernel inputs.

    Parameters
    ----------
    scene : Scene
    timestep : Timestep
    camera : Camera, optional
        As :func:`render`.
    gradients : dict of {str: array (3, nz, ny, nx)}, optional
        As :func:`render`.
    buffer_rows : int, optional
        The image buffers hold that many rows at a time (as in ``volpipe.render.tiled``),
        for the memory check.

    Returns
    -------
    Prepared

    Raises
    ------
    TypeError
        For a scene or timestep of another type.
    SceneError
        As :func:`render`.
    ValueError
        For given gradients of the wrong shape.
    """
    if not isinstance(scene, Scene):
        raise TypeError(f"render: scene must be a volpipe.Scene, got {type(scene).__name__}")
    if not isinstance(timestep, Timestep):
        raise TypeError(f"render: timestep must be a volpipe.Timestep, got {type(timestep).__name__}")
    if min(timestep.grid.dims) < 2:
        timestep = thicken(timestep)
        gradients = None  # computed for the thickened grid (zero across the slab)
    grid = timestep.grid
    r, img = scene.render, scene.image
    dtype = np.float32 if r["precision"] == "float32" else np.float64
    tfs = kernel_transfer(scene, grid)
    used = used_fields(scene, tfs)
    from .shading import Shading
    from .transfer2d import pack, scene_tf2d
    sh = scene.shading
    shading = Shading.from_config(sh if sh["model"] != "none" else None)
    t2 = scene_tf2d(scene, grid)
    nonfinite = _check_nonfinite(scene, timestep, used)
    gnames = gradient_fields(scene)
    from .budget import check_budget
    check_budget(scene, grid)  # samples bound against render.max_samples, before any work
    check_memory(scene, grid, dtype, len(gnames), n_fields=len(used),
                 rows=buffer_rows)  # before any allocation
    step = r["step"] * grid.min_spacing
    lut, ch_norm, ch_log, ch_diffnorm = channel_luts(scene, tfs, step)
    crange, crgb = range_colors(scene, tfs)
    t = time.perf_counter()
    grads = _gradients(timestep, gnames, gradients)
    gradient_s = time.perf_counter() - t
    vox, comp, gcomp = _components(timestep, used, gnames, grads)
    cam = camera if camera is not None else scene.camera_for(grid)
    lo = np.asarray(grid.origin, dtype=np.float64)
    hi = lo + (np.asarray(grid.dims) - 1) * np.asarray(grid.spacing)
    nz, ny, nx, nc = vox.shape
    vol = KI.VolumeIn(vox.reshape(-1), nc, nx, ny, nz, lo, hi,
                      1.0 / np.asarray(grid.spacing, dtype=np.float64),
                      not any(nonfinite.values()))
    levoy, lspan, tris, tspan = pack([t2[n] for n in tfs])
    chans = KI.ChannelsIn(
        np.array([comp[n] for n in tfs], dtype=np.int64),
        np.array([comp[scene.transfer[n].get("color_field") or n] for n in tfs], dtype=np.int64),
        np.array([gcomp.get(n, -1) for n in tfs], dtype=np.int64),
        ch_norm, ch_log, ch_diffnorm, lut.astype(dtype),
        np.array([[scene.transfer[n].get("weight", 1.0), 1.0 / tf.opacity_unit]
                  for n, tf in tfs.items()], dtype=np.float64),
        crange, crgb.astype(dtype))
    iso = r["isovalue"] if r["isovalue"] is not None else 0.0
    ray = KI.RayIn(dtype(step), dtype(r["early_termination"]), bool(r["jitter"]), int(r["seed"]),
                   r["interpolation"] == "nearest", dtype(iso))
    extra = KI.ExtraIn(shading.to_array().astype(dtype), levoy, lspan, tris, tspan)
    t = time.perf_counter()
    empty, block = _empty_cells(scene, timestep, tfs, lut, t2, grads, gnames, vox, comp,
                                gcomp)
    cellval, flat, vblock = _extreme_cells(scene, timestep, next(iter(tfs)))
    if cellval.size > 1:
        empty, block = flat, vblock  # the field's uniform boxes (march_extreme)
    skip_build_s = time.perf_counter() - t
    skip_fraction = float((empty[0] > 0).mean()) if empty.size > 1 else 0.0
    from .macrocells import UNIFORM_BASE
    uniform_fraction = float((empty[0] <= UNIFORM_BASE).mean()) if empty.size > 1 else 0.0
    cells = KI.CellsIn(empty, cellval, int(block))
    kind = _kind(scene, tfs, shading.enabled, t2, comp, gcomp, ch_diffnorm | crange)
    seg_stats = {}
    from .segments import segment_kind, uses_segments
    if uses_segments(scene):  # render.integration / render.step_mode (march_segments.py)
        kind, seg_stats = segment_kind(
            scene, tfs, lut, t2, ch_diffnorm | crange | (chans.ccomp != chans.comp), dtype=dtype,
            step=step, grid=grid, minmax=_minmax, timestep=timestep, empty=empty,
            block=block_for(r["macrocell"], grid.shape))
    view = _view(cam, img["width"], img["height"], img["supersample"])
    if isinstance(kind, _CULLED_KINDS):  # the marches that skip empty cells per ray
        view = view._replace(visible=visible_rect(cam, grid, empty, int(block), img["width"],
                                                  img["height"]))
    return Prepared(kind, view, vol, chans, cells, ray, extra, int(img["width"]),
                    int(img["height"]), dtype, cam, grid, tfs, skip_build_s, skip_fraction,
                    shading.model, gnames, gradient_s, nonfinite, uniform_fraction, seg_stats)


def gradient_fields(scene: Scene) -> list[str]:
    """The transfer entries whose field gradient the kernel reads (nothing else is computed).

    Parameters
    ----------
    scene : Scene

    Returns
    -------
    list of str
        :func:`volpipe.scene.gradient_fields`, the rule the workflow caches by too.
    """
    from ..scene import gradient_fields as rule
    return rule(scene)


def _check_nonfinite(scene: Scene, timestep: Timestep, used: list[str]) -> dict:
    """``{field: NaN/Inf voxel count}`` of the used fields (``Volume.stats``, cached; the
    store reader fills it from the sidecar). Non-finite voxels are empty to the kernels;
    with ``strict: true`` any is an error naming the field, its source and the count."""
    counts = {}
    for n in used:
        try:
            vol = timestep[n]
        except KeyError as exc:
            raise SceneError(f"fields: {exc.args[0]}") from None
        st = vol.stats
        counts[n] = int(st.nonfinite)
        if scene.strict and st.nonfinite:
            src = vol.source or timestep.source or "<in memory>"
            raise SceneError(f"strict: field {n!r} of {src} has {st.nonfinite} non-finite voxel(s) "
                             f"({st.nan} NaN, {st.inf} Inf); expected none with strict: true "
                             "(set strict: false to render them as empty)")
    return counts


def available_memory() -> int:
    """Bytes this process can still allocate.

    Returns
    -------
    int
        The machine's available memory (Linux's ``MemAvailable``, else ``psutil``),
        lowered by an address-space limit (``ulimit -v``, RLIMIT_AS) less this process's
        size when one is set.
    """
    avail = _meminfo_available()
    if avail is None:  # pragma: no cover - not Linux
        try:
            import psutil
            avail = int(psutil.virtual_memory().available)
        except Exception:  # psutil is a snakemake dependency
            avail = int(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    try:
        import resource
        soft = resource.getrlimit(resource.RLIMIT_AS)[0]
        if soft != resource.RLIM_INFINITY:
            with open("/proc/self/statm") as fh:
                used = int(fh.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
            avail = min(avail, max(0, soft - used))
    except (OSError, ValueError, ImportError):  # pragma: no cover - non-Linux
        pass
    return avail


def _meminfo_available() -> int | None:
    """Linux's estimate of the memory available to new processes (``MemAvailable`` of
    ``/proc/meminfo``, what ``psutil.virtual_memory().available`` reads there, without
    psutil's import in every process); None elsewhere."""
    try:
        with open("/proc/meminfo", "rb") as fh:
            for line in fh:
                if line.startswith(b"MemAvailable:"):
                    return int(line.split()[1]) * 1024  # kB
    except (OSError, ValueError, IndexError):
        pass
    return None


def _fmt_bytes(n: float) -> str:
    return f"{n / 2**30:.2f} GiB ({int(n)} bytes)"


def check_memory(scene: Scene, grid: Grid, dtype, n_gradients: int, *, n_fields: int = 1,
                 rows: int | None = None) -> int:
    """Refuse, *before* allocating, a render whose buffers exceed :func:`available_memory`.

    The estimate: image RGBA + depth in the working precision, float32 gradient
    volumes, and the interleaved float32 copy of the fields and gradient components
    when there is more than one component.

    Parameters
    ----------
    scene : Scene
        Its ``image.width``, ``image.height`` and ``render.precision`` count.
    grid : Grid
        The grid rendered.
    dtype : {numpy.float32, numpy.float64}
        Working precision (unused: the estimate reads ``render.precision``).
    n_gradients : int
        Gradient volumes computed.
    n_fields : int
        Fields sampled.
    rows : int, optional
        The image is rendered that many rows at a time.

    Returns
    -------
    int
        The estimate (bytes).

    Raises
    ------
    SceneError
        (a ``ValueError``) When it exceeds the available memory, naming
        ``image.width/image.height``, the supersampling, the precision, the estimate and
        the available bytes.
    """
    from .budget import estimate_job_memory
    img = scene.image
    w, h = int(img["width"]), int(img["height"])
    parts = estimate_job_memory(scene, grid, outputs=(), n_fields=n_fields,
                                n_gradients=n_gradients)
    image_b, grad_b, fields_b = parts["render"], parts["gradients"], parts["fields"]
    if rows is not None:  # rendered band by band: the buffers of one band
        image_b = image_b * min(int(rows), h) // max(1, h)
    comps = n_fields + 3 * n_gradients
    need = image_b + grad_b + fields_b
    avail = available_memory()
    if need > avail:
        where = f"{scene.source}: " if scene.source else ""
        raise SceneError(
            f"{where}image.width/image.height: {w}x{h} (image.supersample "
            f"{img['supersample']}, precision {scene.render['precision']}) needs about "
            f"{_fmt_bytes(image_b)} for the image buffers"
            + (f" plus {_fmt_bytes(grad_b)} for {n_gradients} gradient volume(s)" if grad_b else "")
            + (f" plus {_fmt_bytes(fields_b)} for {comps} interleaved components" if fields_b else "")
            + f", but only {_fmt_bytes(avail)} of memory is available; expected a smaller image "
            "(or float32 precision, or fewer shaded fields)")
    return need


_GRAD_CACHE: dict = {}  # id(array) -> (weakref, gradient): once per field and timestep


def _gradients(timestep: Timestep, names: list[str], given=None) -> np.ndarray:
    """(G, 3, nz, ny, nx) float32 world-unit gradients of the named fields, written by
    ``volpipe.render.gradient.gradient(..., out=)`` into one preallocated array (no stacking
    copy: peak memory is the result itself); the last few results are cached.
    ``given`` ({field: (3, nz, ny, nx) array}, e.g. the workflow's memory-mapped gradient
    cache) is copied in instead of computing those fields."""
    if not names:
        return np.zeros((0, 3, 1, 1, 1), dtype=np.float32)
    from .gradient import gradient
    vols = [timestep[n] for n in names]
    given = {n: g for n, g in (given or {}).items() if n in names}
    for n, g in given.items():
        want = (3,) + timestep[n].data.shape
        if getattr(g, "shape", None) != want:
            raise ValueError(f"gradients[{n!r}]: got shape {getattr(g, 'shape', type(g).__name__)}, "
                             f"expected {want} (x, y, z components of field {n!r}, world units)")
    if given:
        out = np.empty((len(vols), 3) + vols[0].data.shape, dtype=np.float32)
        for i, (n, v) in enumerate(zip(names, vols)):
            if n in given:
                out[i] = given[n]
            else:
                gradient(v, out=out[i])
        return out
    key = tuple(id(v.data) for v in vols)
    hit = _GRAD_CACHE.get(key)
    if hit is not None and all(r() is v.data for r, v in zip(hit[0], vols)) \
            and hit[2] == vols[0].grid.spacing:
        return hit[1]
    if len(_GRAD_CACHE) > 2:
        _GRAD_CACHE.clear()  # drop old gradients before allocating new ones
    out = np.empty((len(vols), 3) + vols[0].data.shape, dtype=np.float32)
    for i, v in enumerate(vols):
        gradient(v, out=out[i])
    _GRAD_CACHE[key] = (tuple(weakref.ref(v.data) for v in vols), out, vols[0].grid.spacing)
    return out


_MINMAX_CACHE: dict = {}  # (id(array), block) -> (weakref, (mn, mx)): once per field and step


def _minmax(data: np.ndarray, block: int):
    from .macrocells import build_minmax
    return _cached(_MINMAX_CACHE, (id(data), block), data,
                   lambda: build_minmax(data, block=block), limit=16)


MIP_LEVELS = 4  # boxes of edge 1, 2, 4, 8 cells ahead of the ray


def _extreme_cells(scene: Scene, timestep: Timestep, name: str):
    """MIP/MinIP skip grids (8, 2 L, ncz, ncy, ncx), per octant of ray directions: per-cell
    max (or −min) widened so that no interpolated sample of the cell can exceed it, its
    maxima over boxes of cells ahead of the ray (``volpipe.render.macrocells.forward_max``,
    levels 0 … L−1) and its minima over the same boxes (levels L … 2L−1: a box no cell of
    which can be skipped yet needs no look-up), (1, 1, 1, 1, 1) when off; the int32
    (8, ncz, ncy, ncx) ``cell_runs`` of the cells where the field is one finite constant
    (:func:`volpipe.render.macrocells.constant_labels`), (1, 1, 1, 1) when off; the block."""
    r = scene.render
    off = np.zeros((1, 1, 1, 1, 1)), np.zeros((1, 1, 1, 1), dtype=np.int32)
    if r["mode"] not in ("mip", "minip") or not r["empty_space_skipping"]:
        return off + (1,)
    data = timestep[name].data
    block = block_for(r["macrocell"], data.shape)
    mn, mx = _minmax(data, block)
    if mn.size <= 1:
        return off + (1,)
    from .macrocells import cell_runs, constant_labels
    # a property of the data, block and mode: built once per field, like its min/max (an
    # orbit or the explorer renders one timestep many times; 28 MB at 300³, so few are kept)
    grids = _cached(_EXTREME_CACHE, (id(data), block, r["mode"]), data,
                    lambda: _extreme_grids(mn, mx, r["mode"]), limit=4)
    flat = _cached(_FLAT_CACHE, (id(data), block), data, lambda: cell_runs(
        np.zeros(mn.shape, dtype=bool), constant_labels(mn, mx)), limit=4)
    return grids, flat, block


_EXTREME_CACHE: dict = {}  # (id(array), block, mode) -> (weakref, MIP/MinIP skip grids)
_FLAT_CACHE: dict = {}  # (id(array), block) -> (weakref, cell_runs of the uniform cells)


def _extreme_grids(mn: np.ndarray, mx: np.ndarray, mode: str) -> np.ndarray:
    """:func:`_extreme_cells`' grids from a field's per-cell min and max (ncz, ncy, ncx)."""
    # float32 trilinear rounding can leave [mn, mx] by a few ulps: widen by 1e-5 relative
    # (VALUE_SLACK of volpipe.render.macrocells) plus float32's smallest normal
    with np.errstate(invalid="ignore"):
        e = 1e-5 * np.maximum(np.abs(mn), np.abs(mx)) + 1.2e-38
        v = mx + e if mode == "mip" else -(mn - e)
    v = np.where(np.isnan(v), np.inf, v)  # cells with NaN are never skipped
    from .macrocells import forward_max
    return np.concatenate([forward_max(v, levels=MIP_LEVELS),
                           -forward_max(-v, levels=MIP_LEVELS)], axis=1)


def _empty_cells(scene: Scene, timestep: Timestep, tfs: dict, lut: np.ndarray, t2: dict,
                 grads: np.ndarray, gnames: list, vox: np.ndarray, comp: dict, gcomp: dict):
    """int32 (8, ncz, ncy, ncx) ``volpipe.render.macrocells.cell_runs`` of the macrocells
    transparent in every channel (> 0 where empty) and of the visible ones whose components
    ``vox`` (nz, ny, nx, nc) that matter there are constant (``<= UNIFORM_BASE``): those
    read by a channel visible in the cell (:func:`_relevant`); (1, 1, 1, 1) zeros if off.

    Cached per interleaved array, block, transfer entries and LUT extinctions: a camera
    path over one timestep (an orbit, the explorer's drag) builds them once (3 ms a render
    at 128³ with cells of 4). Scenes with 2-D transfer functions build them every time."""
    r = scene.render
    if r["mode"] != "composite" or not r["empty_space_skipping"]:
        return np.zeros((1, 1, 1, 1), dtype=np.int32), 1
    block = block_for(r["macrocell"], vox.shape)

    def build():
        return _build_empty_cells(scene, timestep, tfs, lut, t2, grads, gnames, vox, comp,
                                  gcomp, block)

    if any(t2.values()):
        return build()
    import hashlib
    root = _root(vox)
    h = hashlib.blake2b(digest_size=16)
    h.update(repr((vox.shape, block, sorted(comp.items()), sorted(gcomp.items()),
                   [(n, scene.transfer[n]) for n in tfs],
                   [id(timestep[n].data) for n in tfs])).encode())
    h.update(np.ascontiguousarray(lut[:, :, L_SIGMA]).tobytes())
    return _cached(_EMPTY_CACHE, (id(root), h.digest()), root, build, limit=4)


_EMPTY_CACHE: dict = {}  # (id(array), scene digest) -> (weakref, (cell_runs codes, block))


def _build_empty_cells(scene: Scene, timestep: Timestep, tfs: dict, lut: np.ndarray, t2: dict,
                       grads: np.ndarray, gnames: list, vox: np.ndarray, comp: dict,
                       gcomp: dict, block: int):
    """:func:`_empty_cells` built, for a composite scene with skipping on and cells of
    ``block`` voxels."""
    off = np.zeros((1, 1, 1, 1), dtype=np.int32)
    from .macrocells import FieldCells, build_gradient_max, cell_runs, empty_cells
    names, transparent = [], []
    for c, (name, tf) in enumerate(tfs.items()):
        has1d = bool(np.any(lut[c, :, L_SIGMA] > 0))
        has2d = bool(t2[name]) and scene.transfer[name].get("weight", 1.0) > 0
        if not (has1d or has2d):
            continue  # a channel with no opacity (or weight 0) never stops a skip
        mn, mx = _minmax(timestep[name].data, block)
        gmax = build_gradient_max(grads[gnames.index(name)], block=block) if has2d else None
        cells = FieldCells(mn=mn, mx=mx, opacity=lut[c, :, L_SIGMA] if has1d else None,
                           range=tf.range, scale=tf.scale, tf2d=t2[name] if has2d else None,
                           gmax=gmax)
        names.append(name)
        transparent.append(empty_cells([cells]))  # this channel's transparent cells
    if not names:
        return off, 1  # nothing is visible anywhere; the rays find that out cheaply
    empty = np.logical_and.reduce(transparent)  # = empty_cells of all the channels at once
    if empty.size <= 1:
        return off, 1
    relevant = _relevant(scene, names, transparent, comp, gcomp, vox.shape[3])
    if relevant is not None and relevant[~empty].all():
        # every visible cell reads every component (one channel, say): the labels of the
        # data alone are the same, cached per timestep
        relevant = None
    fields = [None] * vox.shape[3]  # per component: its field, None for a gradient's
    for name, c in comp.items():
        fields[c] = timestep[name].data
    return cell_runs(empty, _uniform_labels(vox, block, relevant, fields=fields)), block


def _relevant(scene: Scene, names: list, transparent: list, comp: dict, gcomp: dict,
              nc: int):
    """bool (ncz, ncy, ncx, nc): per cell, the components that some channel visible there
    reads (its value, its colour field, its gradient); None when that is every component
    in every cell.

    A channel transparent in a cell has zero extinction at every sample there (both LUT
    entries of its interpolation are 0), so it adds nothing whatever its values: a cell
    whose visible channels' components are constant is uniform, however the others vary."""
    rel = np.zeros(transparent[0].shape + (nc,), dtype=bool)
    for name, tr in zip(names, transparent):
        spec = scene.transfer[name]
        reads = {comp[name], comp[spec.get("color_field") or name]}
        if name in gcomp:
            reads |= {gcomp[name], gcomp[name] + 1, gcomp[name] + 2}
        for i in reads:
            rel[..., i] |= ~tr
    return None if rel.all() else rel


_CONSTANT_CACHE: dict = {}  # (id(array), shape, block) -> (weakref, constant grid)
_UNIFORM_CACHE: dict = {}  # (id(array), shape, block, relevance digest) -> (weakref, labels)


def _cached(cache: dict, key: tuple, root: np.ndarray, build, *, limit: int = 8):
    """``build()`` cached under ``key`` while ``root`` (``key[0]`` is its id) is alive; the
    cache is emptied when it holds more than ``limit`` entries."""
    hit = cache.get(key)
    if hit is not None and hit[0]() is root:
        return hit[1]
    val = build()
    if len(cache) > limit:
        cache.clear()
    try:
        cache[key] = (weakref.ref(root), val)
    except TypeError:  # pragma: no cover - arrays support weak references
        pass
    return val


def _constant_cells(vox: np.ndarray, block: int, fields: list | None) -> np.ndarray:
    """bool (ncz, ncy, ncx, nc): per cell and component of ``vox``, whether the component
    is the same at every point of the cell.

    Where every component is a field (``fields[c]`` its array, as interleaved), from the
    fields' min/max grids, which the empty-space test has built (and cached) already: a
    component is constant where its field's min equals its max. A cell holding NaN or ±inf
    has min −inf and max inf there (``macrocells.build_minmax``), so it is never constant,
    and a float64 field constant in a cell is constant as the float32 ``vox`` too: the grid
    claims no cell that ``macrocells.build_constant`` would not (it may leave out a cell of
    equal infinities, or of float64 values that round to one float32), and a cell left out
    is sampled as any other. With gradients among the components, ``build_constant`` scans
    the voxels (0.17 s for three 300³ fields, against nothing here)."""
    from .macrocells import build_constant
    if fields is None or any(f is None for f in fields):
        return build_constant(vox, block=block)
    grids = [_minmax(f, block) for f in fields]
    return np.stack([mn == mx for mn, mx in grids], axis=-1)


def _uniform_labels(vox: np.ndarray, block: int, relevant=None, *,
                    fields: list | None = None) -> np.ndarray:
    """``volpipe.render.macrocells.uniform_labels`` of ``vox`` (nz, ny, nx, nc) over the
    ``relevant`` components (:func:`_relevant`; None: all); ``fields`` as
    :func:`_constant_cells`. Which components are constant per cell is a property of the
    data alone, built once per interleaved array; the labels are cached per array and
    relevance (an animation's frames share them)."""
    import hashlib
    from .macrocells import build_uniform, uniform_labels
    root = _root(vox)
    base = (id(root), vox.shape, block)
    const = _cached(_CONSTANT_CACHE, base, root, lambda: _constant_cells(vox, block, fields))
    digest = None if relevant is None else hashlib.blake2b(
        np.packbits(relevant).tobytes(), digest_size=16).digest()
    return _cached(_UNIFORM_CACHE, base + (digest,), root, lambda: uniform_labels(
        vox, build_uniform(vox, block=block, constant=const, relevant=relevant), block=block,
        relevant=relevant))


def channel_luts(scene: Scene, tfs: dict, step: float):
    """Per channel (entry of ``scene.transfer``): the LUT and its normalisations.

    Parameters
    ----------
    scene : Scene
    tfs : dict of {str: TransferFunction}
        The kernel's transfer functions (:func:`kernel_transfer`), one per channel K.
    step : float
        The step (world units) of the ``alpha_step`` column.

    Returns
    -------
    lut : float64 ndarray (K, LUT_SIZE, 6)
        ``r, g, b`` (the colour transfer function's), ``a`` (opacity per unit),
        ``sigma = weight · −ln(1 − a) / unit`` and ``alpha_step = −expm1(−sigma · step)``,
        the opacity of one full step (so full steps need no exp per sample).
    ch_norm : float64 ndarray (K, 4)
        ``lo, inv`` of the opacity then the colour coordinate.
    ch_log : int64 ndarray (K, 2)
        1 where the opacity / colour scale is log10.
    ch_diffnorm : int64 ndarray (K,)
        1 where the colour coordinate differs from the opacity one.
    """
    nk = len(tfs)
    lut = np.empty((nk, LUT_SIZE, LUT_COLUMNS), dtype=np.float64)
    ch_norm = np.empty((nk, 4), dtype=np.float64)
    ch_log = np.zeros((nk, 2), dtype=np.int64)
    ch_diffnorm = np.zeros(nk, dtype=np.int64)
    for c, (name, tf) in enumerate(tfs.items()):
        spec = scene.transfer[name]
        ctf = _color_tf(tf, spec, name)
        base = tf.bake(LUT_SIZE)
        lut[c, :, :5] = base
        lut[c, :, :3] = ctf.bake(LUT_SIZE)[:, :3]
        lut[c, :, L_SIGMA] = np.minimum(base[:, 4] * spec.get("weight", 1.0), SIGMA_MAX)
        lut[c, :, L_ASTEP] = -np.expm1(-lut[c, :, L_SIGMA] * step)
        lo, inv, lg = tf.normalisation(LUT_SIZE)
        clo, cinv, clg = ctf.normalisation(LUT_SIZE)
        ch_norm[c] = (lo, inv, clo, cinv)
        ch_log[c] = (lg, clg)
        ch_diffnorm[c] = int((lo, inv, lg) != (clo, cinv, clg))
    return lut, ch_norm, ch_log, ch_diffnorm


def range_colors(scene: Scene, tfs: dict) -> tuple[np.ndarray, np.ndarray]:
    """Per channel: the colours that values outside the colour range take, where the entry's
    colour map has them (a ParaView preset's ``UseBelowRangeColor`` / ``UseAboveRangeColor``).

    Parameters
    ----------
    scene : Scene
    tfs : dict of {str: TransferFunction}
        The kernel's transfer functions, one per channel K.

    Returns
    -------
    flags : int64 ndarray (K,)
        Bit 0: a below-range colour; bit 1: an above-range colour.
    rgb : float64 ndarray (K, 2, 3)
        The below- and above-range linear RGB (0 where absent).
    """
    flags = np.zeros(len(tfs), dtype=np.int64)
    rgb = np.zeros((len(tfs), 2, 3), dtype=np.float64)
    for c, (name, tf) in enumerate(tfs.items()):
        ctf = _color_tf(tf, scene.transfer[name], name)
        for e, col in enumerate((ctf.below_color, ctf.above_color)):
            if col is not None:
                flags[c] |= 1 << e
                rgb[c, e] = col
    return flags, rgb


def _color_tf(tf: TransferFunction, spec: dict, name: str) -> TransferFunction:
    """The transfer function whose colour column is used (colour from another field)."""
    if spec.get("color_field") is None and spec.get("color_range") is None \
            and spec.get("color_scale") is None:
        return tf
    return TransferFunction(range=tuple(spec.get("color_range") or spec["range"]),
                            scale=spec.get("color_scale") or spec.get("scale", "linear"),
                            colormap=spec.get("colormap", "viridis"), color=spec.get("color"),
                            opacity=((tf.range[0], 0.0),), key=f"transfer.{name}.color_range")


def _check_window(window, width: int, height: int) -> tuple[int, int, int, int]:
    if window is None:
        return 0, 0, height, width
    try:
        r0, c0, h, w = (int(x) for x in window)
        ok = all(float(x) == int(x) for x in window)
    except (TypeError, ValueError):
        ok, r0, c0, h, w = False, 0, 0, 0, 0
    if not ok or r0 < 0 or c0 < 0 or h < 1 or w < 1 or r0 + h > height or c0 + w > width:
        raise ValueError(f"render: window must be (row0, col0, height, width) integers inside the "
                         f"{width}x{height} image, got {window!r}")
    return r0, c0, h, w


def _run_threads(n: int, fn) -> None:
    """``fn(0)``, …, ``fn(n - 1)`` on n threads (the kernels release the GIL); the first on
    this thread. An exception in any is raised here."""
    if n == 1:
        fn(0)
        return
    errors = []

    def run(i):
        try:
            fn(i)
        except BaseException as exc:  # noqa: BLE001 - re-raised on the caller's thread
            errors.append(exc)
    threads = [threading.Thread(target=run, args=(i,), daemon=True) for i in range(1, n)]
    for th in threads:
        th.start()
    run(0)
    for th in threads:
        th.join()
    if errors:
        raise errors[0]


def _kernel_threads() -> int:
    """Threads a render uses: ``numba.get_num_threads()`` once Numba's threading layer runs
    (``numba.set_num_threads`` lowers it), else ``NUMBA_NUM_THREADS``. The kernels run on
    volpipe's own threads, so asking Numba before its layer started would start it
    (0.05–0.09 s per process measured) for nothing."""
    try:
        numba.threading_layer()
    except ValueError:  # no threading layer started in this process
        return int(numba.config.NUMBA_NUM_THREADS)
    return numba.get_num_threads()


class KernelRun(NamedTuple):
    """What :func:`run_kernel` returns.

    Attributes
    ----------
    rgba : ndarray (h, w, 4), working precision
        Linear RGB premultiplied by alpha, and alpha.
    depth : ndarray (h, w), working precision
        Ray parameter (world units) of the depth sample; inf for none.
    samples : int
        Trilinear (or nearest) samples taken (segments in the segment march).
    skipped : int
        Samples jumped over in empty space.
    closed_form : int
        Samples of uniform cells composited in closed form.
    render_s : float
        Wall time of the ray casting (seconds).
    compile_s : float
        Compile or cache load in this process (seconds; 0 when already warm).
    """

    rgba: np.ndarray  # working float (h, w, 4), linear premultiplied
    depth: np.ndarray  # working float (h, w)
    samples: int  # trilinear (or nearest) samples taken
    skipped: int  # samples jumped over in empty space
    closed_form: int  # samples of uniform cells composited in closed form
    render_s: float
    compile_s: float


def run_kernel(prep: Prepared, *, window=None) -> KernelRun:
    """Run the kernel over the image, or over a window of it.

    Parameters
    ----------
    prep : Prepared
        :func:`prepare`'s inputs.
    window : tuple (row0, col0, height, width), optional
        The rectangle (pixels); its pixels equal those of the whole image bit for bit.

    Returns
    -------
    KernelRun

    Raises
    ------
    ValueError
        For a window that is not four integers inside the image.
    """
    ft = prep.dtype
    r0, c0, h, w = _check_window(window, prep.width, prep.height)
    view = prep.view._replace(row0=r0, col0=c0)
    args = (prep.kind, view, prep.vol, prep.chans, prep.cells, prep.ray, prep.extra)
    sig = (type(prep.kind), ft)  # one compiled specialisation per kind and precision
    compile_s = 0.0
    if sig not in _WARM:
        # Compile (or load from the on-disk cache) on a 1x1 window so the timing of the
        # real render below is the ray casting alone.
        t = time.perf_counter()
        render_bands(*args, np.zeros((1, 1, 4), ft), np.zeros((1, 1), ft),
                     np.zeros((1, 3), np.int64), np.zeros(scratch_shape(1, prep.vol.nc), ft),
                     0, 1)
        compile_s = time.perf_counter() - t
        _WARM.add(sig)
    rgba = np.zeros((h, w, 4), dtype=ft)
    depth = np.zeros((h, w), dtype=ft)
    nthreads = max(1, _kernel_threads())
    nb = 4 * nthreads  # interleaved bands of tiles (the parallel grain)
    counts = np.zeros((nb, 3), dtype=np.int64)
    scratch = np.zeros(scratch_shape(nthreads, prep.vol.nc), dtype=ft)
    t = time.perf_counter()
    _run_threads(nthreads, lambda i: render_bands(*args, rgba, depth, counts, scratch, i,
                                                  nthreads))
    render_s = time.perf_counter() - t
    ns, nk, nu = (int(x) for x in counts.sum(axis=0))
    return KernelRun(rgba, depth, ns, nk, nu, render_s, compile_s)


class RenderCancelled(Exception):
    """Raised by :func:`render` when its ``cancel`` callable returned true between bands."""


#: Rows per band when a render can be cancelled (a check between bands).
CANCEL_BAND_ROWS = 32


def _run_cancellable(prep: Prepared, cancel, window=None):
    """:func:`run_kernel` band by band of rows, calling ``cancel()`` before each band
    (windows are bit-identical to the whole render, so the image is the same)."""
    r0, c0, h, w = _check_window(window, prep.width, prep.height)
    rgba = np.zeros((h, w, 4), dtype=prep.dtype)
    depth = np.zeros((h, w), dtype=prep.dtype)
    counts = np.zeros(3, dtype=np.int64)
    render_s = compile_s = 0.0
    for b0 in range(0, h, CANCEL_BAND_ROWS):
        if cancel():
            raise RenderCancelled("render cancelled")
        bh = min(CANCEL_BAND_ROWS, h - b0)
        run = run_kernel(prep, window=(r0 + b0, c0, bh, w))
        rgba[b0:b0 + bh] = run.rgba
        depth[b0:b0 + bh] = run.depth
        counts += (run.samples, run.skipped, run.closed_form)
        render_s, compile_s = render_s + run.render_s, compile_s + run.compile_s
    return KernelRun(rgba, depth, int(counts[0]), int(counts[1]), int(counts[2]), render_s,
                     compile_s)


def render(scene: Scene, timestep: Timestep, *, camera: Camera | None = None,
           gradients=None, window=None, cancel=None) -> RenderResult:
    """Render one timestep with a scene.

    Parameters
    ----------
    scene : Scene
    timestep : Timestep
        Must hold every field the scene's transfer functions use.
    camera : Camera, optional
        Overrides the scene's camera (e.g. for an orbit animation).
    gradients : dict {field: ndarray (3, nz, ny, nx)}, optional
        Precomputed ``volpipe.render.gradient.gradient`` results (the workflow's gradient
        cache, memory-mapped) used instead of computing them; only fields whose gradient
        the scene needs are read (``stats['gradient_fields']``).
    window : (row0, col0, height, width), optional
        Render only this rectangle of the ``image.width`` × ``image.height`` image
        (pixels identical to the whole render's: jitter and rays follow the full
        image); ``rgba`` and ``depth`` then have the window's shape.
    cancel : callable () -> bool, optional
        Checked before each band of :data:`CANCEL_BAND_ROWS` rows; when it returns true
        the render stops with :class:`RenderCancelled` (the explorer drops a render a
        newer request supersedes). The image is the same as without it.

    Returns
    -------
    RenderResult
        ``rgba`` (height, width, 4) linear premultiplied, ``depth`` (height, width), in
        the working precision; ``stats``.

    Raises
    ------
    SceneError
        For a field the timestep lacks, non-finite voxels with ``strict: true``, a render
        above ``render.max_samples``, or buffers that do not fit in memory (before any
        allocation).
    RenderCancelled
        When ``cancel`` returns true.

    Examples
    --------
    >>> import numpy as np, volpipe
    >>> g = volpipe.Grid((8, 8, 8), (0.0, 0.0, 0.0), (1.0, 1.0, 1.0))
    >>> ts = volpipe.Timestep({"f": volpipe.Volume(np.full(g.shape, 0.5, np.float32), g, name="f")})
    >>> s = volpipe.Scene.from_dict({"fields": ["f"], "image": {"width": 4, "height": 4},
    ...                              "transfer": {"f": {"range": [0, 1]}}})
    >>> volpipe.render(s, ts).rgba.shape  # doctest: +SKIP
    (4, 4, 4)
    """
    prep = prepare(scene, timestep, camera=camera, gradients=gradients)
    run = (run_kernel(prep, window=window) if cancel is None
           else _run_cancellable(prep, cancel, window))
    rgba, depth, samples, skipped = run.rgba, run.depth, run.samples, run.skipped
    render_s, compile_s = run.render_s, run.compile_s
    ss = scene.image["supersample"]
    rays = rgba.shape[0] * rgba.shape[1] * ss * ss
    stats = {"samples": samples, "rays": rays, "render_s": render_s, "compile_s": compile_s,
             "samples_per_s": samples / render_s if render_s > 0 else float("nan"),
             "step_world": float(prep.ray.step), "mode": scene.render["mode"],
             "precision": scene.render["precision"], "width": prep.width, "height": prep.height,
             "supersample": ss, "samples_skipped": skipped,
             "samples_closed_form": run.closed_form, "uniform_cells": prep.uniform_fraction,
             "effective_samples_per_s": ((samples + skipped + run.closed_form) / render_s
                                         if render_s > 0 else float("nan")),
             "empty_cells": prep.empty_fraction, "skip_build_s": prep.skip_build_s,
             "shading": prep.shading, "gradient_fields": list(prep.gradient_fields),
             "gradient_s": prep.gradient_s, "nonfinite": dict(prep.nonfinite),
             "kernel": type(prep.kind).__name__}
    if prep.segments:  # the segment march counts segments: samples + skipped of them
        from .segments import chord_length_sum
        stats.update(prep.segments)
        win = None if window is None else _check_window(window, prep.width, prep.height)
        total = chord_length_sum(prep.camera, prep.grid, prep.width, prep.height, ss, win)
        nseg = samples + skipped
        stats["mean_step"] = total / nseg / prep.grid.min_spacing if nseg else float("nan")
    from .. import __version__
    meta = {"volpipe:version": __version__, "volpipe:scene_hash": scene.hash(),
            "volpipe:render_s": f"{render_s:.6f}", "volpipe:samples": str(samples),
            "volpipe:rays": str(rays), "volpipe:timestep": str(timestep.timestep),
            "volpipe:source": str(timestep.source)}
    # rgba/depth keep the working precision: float32 by default, float64 when asked for
    return RenderResult(rgba, depth, stats, scene, prep.camera, prep.grid, meta)
