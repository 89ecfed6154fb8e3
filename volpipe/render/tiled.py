"""Large renders in bands of rows, straight into the image files: memory bounded by the
band, not the image.

:func:`render_to_files` prepares the scene once, renders the image one window of rows at
a time (``volpipe.render.api.run_kernel(window=...)``, whose pixels are those of the whole
render bit for bit: jitter and rays follow the full image) and streams each band into the
PNG and EXR being written (``volpipe.io.images.image_stream``). Their pixels equal those
of ``render`` + ``write_png`` / ``write_exr``, bit for bit (the files' attributes lack the
whole render's sample count, which is known only at the end: it is in the returned stats).
"""
from __future__ import annotations

import time

import numpy as np

from ..scene import Scene
from ..volume import Timestep

__all__ = ["render_to_files", "BAND_BYTES"]

#: Working memory a band's buffers (RGBA + depth in the working precision, and their
#: encoded copies) may take.
BAND_BYTES = 64 << 20


def _band_rows_for(width: int, itemsize: int, *, budget: int = BAND_BYTES) -> int:
    """Rows per band so that a band's buffers stay within ``budget`` bytes: a multiple of
    the kernels' 16-pixel tile, at least one tile."""
    per_row = width * (5 * itemsize + 8 + 20)  # rgba + depth, uint16 RGBA, EXR float RGBAZ
    return max(16, (budget // max(1, per_row)) // 16 * 16)


def render_to_files(scene: Scene, timestep: Timestep, *, png=None, exr=None, band_rows=None,
                    metadata: dict | None = None, camera=None, gradients=None) -> dict:
    """Render ``scene`` on ``timestep`` band by band into ``png`` and/or ``exr``.

    Parameters
    ----------
    scene : Scene
    timestep : Timestep
    png, exr : path-like, optional
        The outputs: sRGB PNG over ``image.background`` (16-bit straight-alpha RGBA when
        the background's alpha is below 1) and linear premultiplied float32 EXR with Z.
    band_rows : int, optional
        Rows per band (pixels, >= 1); default a multiple of 16 whose buffers take about
        ``BAND_BYTES`` (64 MiB).
    metadata : dict, optional
        Extra image attributes (as ``write_png``'s).
    camera : Camera, optional
        As :func:`volpipe.render.api.render`.
    gradients : dict of {str: array (3, nz, ny, nx)}, optional
        As :func:`volpipe.render.api.render`.

    Returns
    -------
    dict
        The render's statistics: ``samples``, ``samples_skipped``, ``samples_closed_form``,
        ``render_s`` and ``compile_s`` (seconds, summed over the bands), ``rays``,
        ``width``, ``height``, ``supersample``, ``bands``, ``band_rows``, ``wall_s``
        (seconds), ``kernel``, ``mode``, ``precision``.

    Raises
    ------
    ValueError
        Without ``png`` and ``exr``, or for a ``band_rows`` that is not an integer >= 1.
    """
    from .. import __version__
    from ..io.images import image_stream, png_pixels
    from .api import prepare, run_kernel
    if png is None and exr is None:
        raise ValueError("render_to_files: give png= and/or exr=")
    img = scene.image
    w, h = int(img["width"]), int(img["height"])
    itemsize = 4 if scene.render["precision"] == "float32" else 8
    if band_rows is not None and (isinstance(band_rows, bool) or not isinstance(band_rows, int)
                                  or band_rows < 1):
        raise ValueError(f"render_to_files: band_rows must be an integer >= 1, got {band_rows!r}")
    rows = min(h, band_rows or _band_rows_for(w, itemsize))
    prep = prepare(scene, timestep, camera=camera, gradients=gradients, buffer_rows=rows)
    meta = {"volpipe:version": __version__, "volpipe:scene_hash": scene.hash(),
            "volpipe:timestep": str(timestep.timestep), "volpipe:source": str(timestep.source)}
    meta.update(metadata or {})
    background = img["background"]
    total = {"samples": 0, "skipped": 0, "closed_form": 0, "render_s": 0.0, "compile_s": 0.0}
    t_all = time.perf_counter()
    with _streams(png, exr, w, h, background, meta, image_stream, png_pixels) as (put_png, put_exr):
        for r0 in range(0, h, rows):
            bh = min(rows, h - r0)
            run = run_kernel(prep, window=(r0, 0, bh, w))
            rgba, depth = run.rgba, run.depth
            for key in ("samples", "skipped", "closed_form", "render_s", "compile_s"):
                total[key] += getattr(run, key)
            if put_png is not None:
                put_png(r0, r0 + bh, png_pixels(rgba, background)[0])
            if put_exr is not None:
                put_exr(r0, r0 + bh, np.concatenate([rgba.astype(np.float32),
                                                     depth.astype(np.float32)[..., None]], axis=2))
    ss = int(img["supersample"])
    return {"samples": total["samples"], "samples_skipped": total["skipped"],
            "samples_closed_form": total["closed_form"],
            "render_s": total["render_s"], "compile_s": total["compile_s"],
            "rays": w * h * ss * ss, "width": w, "height": h, "supersample": ss,
            "bands": -(-h // rows), "band_rows": rows, "wall_s": time.perf_counter() - t_all,
            "kernel": type(prep.kind).__name__, "mode": scene.render["mode"],
            "precision": scene.render["precision"]}


class _streams:
    """Both outputs open at once (either may be absent); closes both."""

    def __init__(self, png, exr, w, h, background, meta, image_stream, png_pixels):
        from contextlib import ExitStack
        self._stack = ExitStack()
        self._args = (png, exr, w, h, background, meta, image_stream, png_pixels)

    def __enter__(self):
        png, exr, w, h, background, meta, image_stream, png_pixels = self._args
        put_png = put_exr = None
        try:
            if png is not None:
                _, chans, fmt = png_pixels(np.zeros((1, 1, 4), np.float32), background)
                put_png = self._stack.enter_context(image_stream(png, w, h, chans, fmt, meta))
            if exr is not None:
                put_exr = self._stack.enter_context(
                    image_stream(exr, w, h, ("R", "G", "B", "A", "Z"), "float", meta))
        except BaseException:
            self._stack.close()
            raise
        return put_png, put_exr

    def __exit__(self, *exc):
        return self._stack.__exit__(*exc)
