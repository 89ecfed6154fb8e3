"""The same scene through yt's volume renderer (``yt.load_uniform_grid`` + ``Scene``).

What is matched
---------------
* **Camera**: yt's perspective lens with the scene's position, focal point and view up;
  yt casts its rays through ``linspace(-0.5, 0.5, n)`` of the image width (the image's
  *edges*), so the width is shrunk by ``(n − 1) / n`` to put them through volpipe's pixel
  centres. The image is flipped and transposed into volpipe's row-0-at-top order.
* **Grid**: volpipe's values are point samples; yt's uniform grids hold cell values. yt gets
  the ``(n − 1)³`` cells between volpipe's points over exactly volpipe's box, each holding the
  mean of its 8 corner points (a non-finite corner makes the cell empty).
* **Transfer function**: volpipe's baked LUT (1024 entries over the scene's range, in scale
  space: log10 data are handed to yt as log10 values) becomes a grey-opacity
  ``ColorTransferFunction`` with absorption ``σ`` (volpipe's extinction per world length)
  and emission ``c σ``, the emission–absorption model volpipe integrates exactly.

What cannot be matched (stated in the result's ``notes``)
--------------------------------------------------------
* yt integrates to first order: each sample attenuates by ``max(0, 1 − k dt)`` instead of
  ``exp(−σ Δs)``, so coarse sampling is biased towards more opacity.
* yt samples ``num_samples`` midpoints per *cell* crossed (no world-space step, no jitter,
  no early termination).
* yt interpolates trilinearly between *vertex* values it derives by averaging the 8
  surrounding cells; with the cell means above that is volpipe's field smoothed twice by a
  2×2×2 box (a [1 2 1]/4 filter per axis), not volpipe's point values.
* yt's ray parameter ``t`` runs over a per-pixel vector of length ``L_max √(1 + r²)``
  (``r`` the pixel's offset over the image-plane distance), so an opacity per unit ``t``
  is per world length only on the centre ray; the TF is scaled for the centre ray and the
  image corners get ``1/√(1 + r²)`` of the extinction (≈ 7 % less at 30° view angle).
* **Compositing order** (measured, yt 4.4.3, perspective lens): a 16³ field of two slabs
  (z < 8 and z ≥ 8, one colour each, opacity 0.3 per voxel) seen along the z axis from either
  side shows the *far* slab's colour in yt (from −z: yt (0.89, 0.74, 0.03) = the far slab,
  volpipe (0.11, 0.05, 0.09) = the near one) and alpha 0.963 against the closed form
  0.995. yt marches each brick front to back but composites each new sample *over* the
  accumulated colour (``rgba = dt·e + (1 − dt·k)·rgba``, back-to-front algebra), so inside
  a brick the order is reversed. yt's colours are therefore not comparable pixel for
  pixel with volpipe's or VTK's wherever the medium is not uniform; the points are shown,
  flagged.
* Perspective only (the scene's ``orthographic`` is refused), composite mode only, one
  transfer entry, no shading, no supersampling.
"""
from __future__ import annotations

import math
import time

import numpy as np

from ..scene import Scene
from ..render.transfer import LUT_SIZE
from ..volume import Timestep

__all__ = ["yt_render", "available"]


def available() -> bool:
    """Whether yt can be imported.

    Returns
    -------
    bool
    """
    try:
        import yt  # noqa: F401
    except ImportError:
        return False
    return True


def _check(scene: Scene) -> str:
    r, cam = scene.render, scene.camera
    if len(scene.transfer) != 1:
        raise ValueError(f"yt peer: the scene has {len(scene.transfer)} transfer entries "
                         f"{list(scene.transfer)}; yt renders one field per source")
    if r["mode"] != "composite":
        raise ValueError(f"yt peer: render.mode {r['mode']!r} is not reproduced; expected composite")
    name = next(iter(scene.transfer))
    if scene.transfer[name].get("color_field"):
        raise ValueError("yt peer: transfer.*.color_field (colour from another field) is not "
                         "reproduced")
    return name


def yt_render(scene: Scene, timestep: Timestep, *, num_samples: int = 4, repeats: int = 5,
              warmup: int = 1, threads: int | None = None) -> dict:
    """Render ``scene`` with yt and time it like volpipe's points.

    Parameters
    ----------
    scene : Scene
        Composite, perspective, one transfer entry.
    timestep : Timestep
    num_samples : int
        yt samples per cell crossed.
    repeats, warmup : int
        Timed renders (median reported) after ``warmup`` untimed ones.
    threads : int, optional
        OpenMP threads of yt's ray caster (``num_threads``).

    Returns
    -------
    dict
        ``rgba`` float32 (height, width, 4) linear premultiplied; ``render_ms`` (list),
        ``render_ms_median``, ``setup_s`` (dataset, kd-tree and TF construction), ``notes``,
        ``yt_version``.
    """
    import yt
    from yt.visualization.volume_rendering.api import Scene as YTScene
    from yt.visualization.volume_rendering.api import create_volume_source
    from yt.visualization.volume_rendering.transfer_functions import ColorTransferFunction

    name = _check(scene)
    t_setup = time.perf_counter()
    grid = timestep.grid
    tfs = scene.transfer_functions(grid)
    tf = tfs[name]
    spec = scene.transfer[name]
    data = np.asarray(timestep[name].data, dtype=np.float64)
    lo_s, inv, is_log = tf.normalisation(LUT_SIZE)
    hi_s = lo_s + (LUT_SIZE - 1) / inv
    if is_log:  # yt's own log would drop values <= 0; volpipe puts them at the bottom
        with np.errstate(divide="ignore", invalid="ignore"):
            data = np.where(data > 0, np.log10(np.where(data > 0, data, 1.0)), lo_s)
    # Non-finite voxels are empty in volpipe: they go to `below`, where yt's table is empty.
    # yt's table must reach past both ends of volpipe's range: yt interpolates between bins
    # and returns nothing for values outside its bounds, so a value exactly at lo or hi
    # would otherwise get half or none of its opacity.
    span = hi_s - lo_s
    below = lo_s - 0.5 * span
    data = np.where(np.isfinite(data), np.clip(data, lo_s, hi_s), np.nan)
    # cells between volpipe's points, holding the mean of their 8 corners, over exactly
    # volpipe's box (yt then rebuilds vertex values by averaging the cells around them)
    cells = 0.125 * sum(data[i:data.shape[0] - 1 + i, j:data.shape[1] - 1 + j,
                             k:data.shape[2] - 1 + k]
                        for i in (0, 1) for j in (0, 1) for k in (0, 1))
    cells = np.where(np.isfinite(cells), cells, below)
    xyz = np.ascontiguousarray(cells.transpose(2, 1, 0))  # [z, y, x] -> [x, y, z]
    origin = np.asarray(grid.origin)
    sp = np.asarray(grid.spacing)
    hi = origin + (np.asarray(grid.dims) - 1) * sp
    bbox = np.stack([origin, hi], axis=1)
    yt.set_log_level(40)
    ds = yt.load_uniform_grid({name: (xyz, "")}, xyz.shape, bbox=bbox, length_unit=1.0, nprocs=1)

    cam_v = scene.camera_for(grid)
    img = scene.image
    w, h = int(img["width"]), int(img["height"])
    position = np.asarray(cam_v.position)
    focus = np.asarray(cam_v.focal_point)
    dist = float(np.linalg.norm(focus - position))
    center = (origin + hi) / 2
    dom_w = bbox[:, 1] - bbox[:, 0]
    max_length = float(np.linalg.norm(position - center) + 0.5 * np.linalg.norm(dom_w))
    ortho = cam_v.projection == "orthographic"
    if ortho:
        # plane-parallel: every ray runs over the same length `depth` centred on the focal
        # point, so an extinction per unit of yt's t is per world length on every ray
        corners = np.stack(np.meshgrid(*bbox, indexing="ij"), axis=-1).reshape(-1, 3)
        depth = 2.0 * float(np.max(np.linalg.norm(corners - focus, axis=1))) * (1 + 1e-6)
        max_length = depth

    lut = tf.bake(LUT_SIZE)
    wgt = float(spec.get("weight", 1.0))
    # per unit of yt's t (perspective: the centre ray; plane-parallel: every ray)
    sigma = np.minimum(lut[:, 4] * wgt, 1e30) * max_length
    # yt's first-order sample, 1 - k dt, goes below 0 (and its alpha above 1) once k dt > 1:
    # cap k at one optical unit per sample along a cell's diagonal (an opaque medium then
    # reaches alpha 1 within a cell, as it does in volpipe within a step)
    k_cap = num_samples * max_length / float(np.linalg.norm(sp))
    capped = bool(np.any(sigma > k_cap))
    sigma = np.minimum(sigma, k_cap)
    # yt's table spans [below, hi_s + span / 4]: constant (clamped) beyond volpipe's ends,
    # empty below lo_s - span / 4 (the non-finite marker)
    top = hi_s + 0.25 * span
    nb = 4 * LUT_SIZE
    ctf = ColorTransferFunction((below, top), nbins=nb, grey_opacity=True)
    xb = np.linspace(below, top, nb)
    xs = np.linspace(lo_s, hi_s, LUT_SIZE)
    sig_b = np.interp(xb, xs, sigma)  # np.interp clamps at both ends
    sig_b[xb < lo_s - 0.25 * span] = 0.0
    for k, ch in enumerate((ctf.red, ctf.green, ctf.blue)):
        ch.y[:] = np.interp(xb, xs, lut[:, k])  # yt weights colour by the alpha table: c·k
    ctf.alpha.y[:] = sig_b

    sc = YTScene()
    src = create_volume_source(ds, field=("stream", name))
    src.set_log(False)
    src.set_transfer_function(ctf)
    src.num_samples = int(num_samples)
    sc.add_source(src)
    cam = sc.add_camera(ds, lens_type="plane-parallel" if ortho else "perspective")
    cam.resolution = (w, h)
    if ortho:  # yt puts rays on the image's edges: shrink to volpipe's pixel centres
        half_h = cam_v.parallel_scale
        cam.set_width(ds.arr([2 * half_h * (w / h) * (w - 1) / w, 2 * half_h * (h - 1) / h,
                              depth], "code_length"))
    else:
        half_w = dist * math.tan(math.radians(cam_v.view_angle) / 2) * (w / h)
        cam.set_width(ds.arr([2 * half_w * (w - 1) / w, 2 * half_w * (w - 1) / w * h / w,
                              dist], "code_length"))
    cam.focus = ds.arr(focus, "code_length")
    # yt composites each new sample in front of what it holds while it marches away from its
    # camera (docs/sweep.md, the two-slab reproducer), so its plane-parallel view from the
    # opposite side, mirrored left–right, is volpipe's view with the samples in the right
    # order; parallel rays make that exact. A perspective view has no such twin.
    yt_position = 2.0 * focus - position if ortho else position
    cam.set_position(ds.arr(yt_position, "code_length"), north_vector=np.asarray(cam_v.up))
    setup_s = time.perf_counter() - t_setup

    def once():
        t = time.perf_counter()
        im = sc.render()
        return np.asarray(im, dtype=np.float64), time.perf_counter() - t

    for _ in range(warmup):
        arr, first_s = once()
    times = []
    for _ in range(repeats):
        arr, t = once()
        times.append(t)
    # yt's image is indexed [x, y]; the orientation that matches volpipe's [row 0 = top,
    # col 0 = left] was measured (an asymmetric scene under all 8 flips/transposes; this one
    # gives ΔE00 p95 15 against 83-87 for the others)
    rgba = arr[:, :, :4].transpose(1, 0, 2)
    if ortho:
        rgba = rgba[:, ::-1]
    notes = ["first-order opacity max(0, 1 - k dt) per sample",
             f"{num_samples} midpoint samples per cell crossed (no world-space step)",
             "cell means of the points, re-averaged to vertices by yt ([1 2 1]/4 smoothing per axis)",
             "extinction per unit of yt's ray parameter: exact on the centre ray, "
             "1/sqrt(1 + r^2) of it off-axis",
             "no jitter, no early termination, no supersampling"]
    if capped:
        notes.append("extinction capped at num_samples optical units per cell diagonal "
                     "(yt's 1 - k dt must stay >= 0)")
    notes.append("plane-parallel lens viewing from the opposite side, image mirrored: yt's "
                 "reversed compositing order then gives the front-to-back result" if ortho else
                 "not matched: compositing order reversed (two-slab reproducer, docs/sweep.md)")
    if img["supersample"] > 1:
        notes.append(f"scene supersample {img['supersample']} not reproduced (1 ray per pixel)")
    return {"rgba": np.clip(rgba, 0.0, None).astype(np.float32), "render_ms": [t * 1e3 for t in times],
            "render_ms_median": float(np.median(times) * 1e3), "first_render_ms": first_s * 1e3,
            "setup_s": setup_s, "notes": notes, "yt_version": yt.__version__,
            "num_samples": int(num_samples)}
