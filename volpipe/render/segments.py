"""Inputs of the segment march (``render.integration: preintegrated`` and
``render.step_mode: adaptive``; :class:`volpipe.render.kernels.inputs.CompositeSegments`):
the pre-integration tables per channel, the adaptive step levels, and the mean step
taken for the render statistics."""
from __future__ import annotations

import time

import numpy as np

from ..scene import Scene, SceneError
from .kernels import inputs as KI
from .kernels.classify import L_B, L_R, L_SIGMA
from .macrocells import block_for
from .preintegration import TABLE_SIZE, build_table

__all__ = ["uses_segments", "segment_kind", "chord_length_sum"]


def uses_segments(scene: Scene) -> bool:
    """Whether the scene renders through the segment march.

    Parameters
    ----------
    scene : Scene

    Returns
    -------
    bool
        True in composite mode with ``render.integration: preintegrated`` or
        ``render.step_mode: adaptive``.
    """
    r = scene.render
    return r["mode"] == "composite" and (r["integration"] == "preintegrated"
                                         or r["step_mode"] == "adaptive")


def _check(scene: Scene, tfs: dict, t2: dict, diff_colour: np.ndarray) -> None:
    r = scene.render
    for c, name in enumerate(tfs):
        if t2[name]:
            raise SceneError(f"transfer.{name}: 2-D primitives (levoy / triangles) with "
                             f"render.integration {r['integration']!r} and render.step_mode "
                             f"{r['step_mode']!r}: expected integration post with step_mode fixed "
                             "(the segment march integrates 1-D transfer functions only)")
        if r["integration"] == "preintegrated" and diff_colour[c]:
            raise SceneError(f"transfer.{name}: colour from another field, range, scale or a "
                             "preset's below/above-range colours with render.integration "
                             "preintegrated: expected the colour of the entry's own coordinate "
                             "(the table integrates opacity and colour of one value along the "
                             "segment), or integration post")


def segment_kind(scene: Scene, tfs: dict, lut: np.ndarray, t2: dict, diff_colour: np.ndarray,
                 *, dtype, step: float, grid, minmax, timestep, empty=None, block: int = 8):
    """The :class:`~volpipe.render.kernels.inputs.CompositeSegments` kind and its statistics.

    Parameters
    ----------
    scene : Scene
    tfs : dict of {str: TransferFunction}
        The kernel's transfer functions (``api.kernel_transfer``), one per channel K.
    lut : float array (K, n, 6)
        ``api.channel_luts``'s LUT rows (columns of ``kernels.classify``).
    t2 : dict of {str: TransferFunction2D}
        The 2-D primitives per entry; any is an error here.
    diff_colour : bool or int array (K,)
        Non-zero where an entry's colour does not come from its own coordinate.
    dtype : {numpy.float32, numpy.float64}
        Working precision (the colour table's type).
    step : float
        Base step (world units); the pre-integration tables are built for it.
    grid : Grid
        The (thickened) grid rendered.
    minmax : callable (data, block) -> (mn, mx)
        The cached macrocell min/max builder.
    timestep : Timestep
    empty : int32 array (8, ncz, ncy, ncx), optional
        ``cell_runs`` of the empty cells (> 0 empty) when skipping is on.
    block : int
        Macrocell edge (voxels); unused, the adaptive levels take ``render.macrocell``.

    Returns
    -------
    kind : CompositeSegments
    stats : dict
        ``integration``, ``step_mode``; with pre-integration ``preint_build_s``
        (seconds), ``preint_bytes``, ``preint_table``; with adaptive steps
        ``adaptive_build_s`` (seconds) and ``adaptive_levels`` (cells per level).

    Raises
    ------
    SceneError
        For 2-D primitives, or colour from another field, range or scale with
        pre-integration.
    """
    _check(scene, tfs, t2, diff_colour)
    r = scene.render
    pre = r["integration"] == "preintegrated"
    adaptive = r["step_mode"] == "adaptive"
    nk, n = lut.shape[0], lut.shape[1]
    sig = np.ascontiguousarray(lut[:, :, L_SIGMA], dtype=np.float64)
    stats = {"integration": r["integration"], "step_mode": r["step_mode"]}
    if pre:
        t = time.perf_counter()
        tabs = [_table(sig[c], lut[c, :, L_R:L_B + 1], step) for c in range(nk)]
        cum = np.stack([tb.cum for tb in tabs])
        opq = np.stack([tb.opq for tb in tabs])
        ctab = np.ascontiguousarray(np.stack([tb.color for tb in tabs]), dtype=dtype)
        stats["preint_build_s"] = time.perf_counter() - t  # ~0 when cached
        stats["preint_bytes"] = int(cum.nbytes + opq.nbytes + ctab.nbytes + sig.nbytes)
        stats["preint_table"] = [TABLE_SIZE, TABLE_SIZE]
    else:
        cum = np.zeros((nk, 2))
        opq = np.zeros((nk, 2), dtype=np.int64)
        ctab = np.zeros((nk, 2, 2, 3), dtype=dtype)
    levels = np.zeros((1, 1, 1), dtype=np.int8)
    lblock = 1
    if adaptive:
        from .adaptive import cell_variation, step_levels
        t = time.perf_counter()
        ad = r["adaptive"]
        lblock = block_for(r["macrocell"], grid.shape)
        var = None
        for c, (name, tf) in enumerate(tfs.items()):
            mn, mx = minmax(timestep[name].data, lblock)
            opacity = -np.expm1(-sig[c] * tf.opacity_unit)
            spec = scene.transfer[name]
            cf = spec.get("color_field") or name
            cm = {}
            if diff_colour[c]:
                cmn, cmx = minmax(timestep[cf].data, lblock)
                ctf = _colour_norm(tf, spec)
                cm = {"cmn": cmn, "cmx": cmx, "cnorm": ctf}
            v = cell_variation(mn, mx, opacity=opacity, rgb=lut[c, :, L_R:L_B + 1],
                               norm=tf.normalisation(n), **cm)
            var = v if var is None else np.maximum(var, v)
        emp = None
        if empty is not None and empty.size > 1 and empty.shape[1:] == var.shape:
            emp = empty[0] > 0
        levels = step_levels(var, step_vox=r["step"], block=lblock, max_change=ad["max_change"],
                             max_step_vox=ad["max_step"], empty=emp)
        lv = np.where(levels < 0, -1 - levels.astype(np.int64), levels)
        stats["adaptive_build_s"] = time.perf_counter() - t
        stats["adaptive_levels"] = np.bincount(lv.ravel(), minlength=int(lv.max()) + 1).tolist()
    kind = KI.CompositeSegments(pre, adaptive, sig, cum, opq, ctab, float((TABLE_SIZE - 1) / (n - 1)),
                                levels, lblock)
    return kind, stats


_TABLES: dict = {}  # (sigma, rgb, length) digest -> PreintTable: the last few built


def _table(sig, rgb, length):
    """:func:`build_table` of one channel, cached: re-rendering a scene (another camera, a
    window, the explorer) does not rebuild it."""
    import hashlib
    h = hashlib.sha256(np.ascontiguousarray(sig).tobytes())
    h.update(np.ascontiguousarray(rgb).tobytes())
    key = (h.hexdigest(), float(length), TABLE_SIZE)
    hit = _TABLES.get(key)
    if hit is None:
        if len(_TABLES) >= 8:
            _TABLES.clear()
        hit = _TABLES[key] = build_table(sig, rgb, length=length, size=TABLE_SIZE)
    return hit


def _colour_norm(tf, spec):
    from .transfer import LUT_SIZE, TransferFunction
    ctf = TransferFunction(range=tuple(spec.get("color_range") or spec["range"]),
                           scale=spec.get("color_scale") or spec.get("scale", "linear"),
                           colormap=spec.get("colormap", "viridis"), color=spec.get("color"),
                           opacity=((tf.range[0], 0.0),), key="color")
    return ctf.normalisation(LUT_SIZE)


def chord_length_sum(camera, grid, width: int, height: int, ss: int, window=None) -> float:
    """Sum over the render's rays of their chord through the box of grid points.

    Divided by the segments (integrated and skipped), it gives the mean step.

    Parameters
    ----------
    camera : Camera
    grid : Grid
        The grid rendered (its box of grid points).
    width, height : int
        Image size (pixels).
    ss : int
        Supersampling factor (``ss × ss`` rays per pixel).
    window : tuple (row0, col0, height, width), optional
        The rectangle rendered (pixels); default the whole image.

    Returns
    -------
    float
        Sum of ``max(t1 − max(t0, 0), 0)`` over the rays (world units).
    """
    o, d = camera.rays(width, height, supersample=ss)
    if window is not None:
        r0, c0, h, w = window
        o, d = o[r0:r0 + h, c0:c0 + w], d[r0:r0 + h, c0:c0 + w]
    lo = np.asarray(grid.origin, dtype=np.float64)
    hi = lo + (np.asarray(grid.dims) - 1) * np.asarray(grid.spacing)
    with np.errstate(divide="ignore", invalid="ignore"):
        a = (lo - o) / d
        b = (hi - o) / d
    inside = (o >= lo) & (o <= hi)
    tmin = np.where(d == 0, np.where(inside, -np.inf, np.inf), np.minimum(a, b))
    tmax = np.where(d == 0, np.where(inside, np.inf, -np.inf), np.maximum(a, b))
    t0 = np.maximum(tmin.max(axis=-1), 0.0)
    t1 = tmax.min(axis=-1)
    return float(np.clip(t1 - t0, 0.0, None).sum())
