"""What one render job may cost, checked before any work: samples and memory.

* :func:`samples_bound` is an upper bound on the volume samples a render takes:
  every ray (``image.width`` × ``image.height`` × ``image.supersample``²) crosses
  the volume's box along at most its diagonal, taking at most
  ``diagonal / (render.step × smallest spacing) + 2`` samples. :func:`check_budget`
  refuses a scene whose bound exceeds ``render.max_samples`` (default 1e11, a few
  minutes at the renderer's measured 2–4e8 samples/s on 2 cores even if every ray
  crossed the whole diagonal; ``null`` lifts the cap).
* :func:`estimate_job_memory` adds to the renderer's own buffers (RGBA + depth in
  the working precision, gradient volumes, the interleaved copy of several fields)
  what encoding and writing the outputs allocate (PNG: the 8-bit image, its overlay
  copy and the encoder's buffer; EXR: strips; the explorer: the PNG in memory), and
  :func:`check_job_memory` refuses a job that does not fit the memory this process
  can still allocate (``ulimit -v`` included), naming ``image.width``/``image.height``.

Both raise :class:`volpipe.scene.SceneError` naming the scene keys, the values, the
estimate and the limit. See ``docs/hostile.md``.
"""
from __future__ import annotations

import math
from typing import Iterable

import numpy as np

from ..scene import Scene, SceneError
from ..volume import Grid

__all__ = ["samples_bound", "check_budget", "estimate_job_memory", "check_job_memory",
           "ENCODE_BYTES_PER_PIXEL"]

#: Bytes per output pixel that encoding and writing allocate beyond the render's buffers:
#: PNG = 8-bit RGB (3) + the bbox overlay's copy (3) + the encoder's row buffers and
#: compressed stream (≤ 3); EXR is written in strips (a few rows) → rounded to 1; the
#: explorer's PNG lives in memory (8-bit RGB, PIL's copy, the compressed bytes).
ENCODE_BYTES_PER_PIXEL = {"png": 9, "exr": 1, "explorer": 9}
#: Fixed slack per job (strip buffers, encoder state, Python objects).
ENCODE_SLACK = 64 << 20


def _where(scene: Scene) -> str:
    return f"{scene.source}: " if scene.source else ""


def samples_bound(scene: Scene, grid: Grid) -> int:
    """Upper bound on the samples one render of ``scene`` on ``grid`` takes (module docstring).

    Parameters
    ----------
    scene : Scene
        Its ``image.width``, ``image.height``, ``image.supersample`` and ``render.step``
        (voxels of the smallest spacing) count.
    grid : Grid
        The volume's grid (its box diagonal, world units).

    Returns
    -------
    int
        ``rays · (floor(diagonal / step) + 2)`` samples; ``2**63`` for a step of 0.
    """
    img, r = scene.image, scene.render
    ss = int(img["supersample"])
    rays = int(img["width"]) * int(img["height"]) * ss * ss
    diag = float(np.linalg.norm(grid.extent))
    step = float(r["step"]) * grid.min_spacing
    per_ray = math.floor(diag / step) + 2 if step > 0 else math.inf
    return rays * per_ray if math.isfinite(per_ray) else 2 ** 63


def check_budget(scene: Scene, grid: Grid) -> int:
    """Refuse, before rendering, a scene whose :func:`samples_bound` exceeds ``render.max_samples``.

    Parameters
    ----------
    scene : Scene
        ``render.max_samples`` (default 1e11; ``None`` lifts the cap) is the limit.
    grid : Grid
        The volume's grid.

    Returns
    -------
    int
        The bound (samples).

    Raises
    ------
    SceneError
        When the bound exceeds ``render.max_samples``, naming ``render.step``,
        ``image.width``, ``image.height``, ``image.supersample``, the bound and the cap.
    """
    bound = samples_bound(scene, grid)
    cap = scene.render.get("max_samples", 1e11)
    if cap is not None and bound > cap:
        img, r = scene.image, scene.render
        raise SceneError(
            f"{_where(scene)}render.step {r['step']:g}, image.width {img['width']}, image.height "
            f"{img['height']} (image.supersample {img['supersample']}) on a grid of dims "
            f"{grid.dims} may take up to {bound:.3g} samples, more than render.max_samples "
            f"{cap:.3g}; expected a larger render.step or a smaller image (or set "
            f"render.max_samples higher, or null, if you mean it)")
    return bound


def _job_parts(scene: Scene, grid: Grid) -> tuple[int, int]:
    """(fields used, gradient volumes) of a render, as the renderer decides them."""
    from ..scene import gradient_fields
    from .api import kernel_transfer, used_fields
    used = used_fields(scene, kernel_transfer(scene, grid))
    return len(used), len(gradient_fields(scene))


def estimate_job_memory(scene: Scene, grid: Grid, *, outputs: Iterable[str] = ("png",),
                        n_fields: int | None = None, n_gradients: int | None = None) -> dict:
    """Bytes a whole render job allocates, by part.

    Parameters
    ----------
    scene : Scene
    grid : Grid
        The volume's grid.
    outputs : iterable of {"png", "exr", "explorer"}
        What the job encodes and writes.
    n_fields, n_gradients : int, optional
        Fields used and gradient volumes; default: as the renderer decides them.

    Returns
    -------
    dict
        ``{"render": image buffers, "gradients": ..., "fields": interleaved copy,
        "encode": outputs, "total": sum}``, each in bytes.

    Raises
    ------
    ValueError
        For an output other than "png", "exr" or "explorer".
    """
    if n_fields is None or n_gradients is None:
        nf, ng = _job_parts(scene, grid)
        n_fields = nf if n_fields is None else n_fields
        n_gradients = ng if n_gradients is None else n_gradients
    outputs = list(outputs)
    unknown = sorted(set(outputs) - set(ENCODE_BYTES_PER_PIXEL))
    if unknown:
        raise ValueError(f"outputs: got {unknown}, expected some of {sorted(ENCODE_BYTES_PER_PIXEL)}")
    img = scene.image
    px = int(img["width"]) * int(img["height"])
    itemsize = 4 if scene.render["precision"] == "float32" else 8
    nvox = int(np.prod(grid.shape))
    parts = {"render": px * 5 * itemsize,  # rgba + depth; supersampling adds no buffer
             "gradients": n_gradients * 3 * nvox * 4,
             # the interleaved float32 copy of fields and gradient components (one field
             # alone is used in place): volpipe.render.api._components
             "fields": (n_fields + 3 * n_gradients) * nvox * 4 if n_fields + 3 * n_gradients > 1 else 0,
             "encode": (sum(ENCODE_BYTES_PER_PIXEL[o] for o in outputs) * px + ENCODE_SLACK
                        if outputs else 0)}
    parts["total"] = sum(parts.values())
    return parts


def _fmt(n: float) -> str:
    return f"{n / 2**30:.2f} GiB"


def check_job_memory(scene: Scene, grid: Grid, *, outputs: Iterable[str] = ("png",),
                     available: int | None = None, **counts) -> dict:
    """Refuse, before rendering, a job whose :func:`estimate_job_memory` does not fit in memory.

    Parameters
    ----------
    scene, grid, outputs
        As :func:`estimate_job_memory`.
    available : int, optional
        Bytes this process can still allocate; default
        :func:`volpipe.render.api.available_memory`.
    **counts
        ``n_fields``, ``n_gradients`` as :func:`estimate_job_memory`.

    Returns
    -------
    dict
        The estimate (bytes by part, as :func:`estimate_job_memory`).

    Raises
    ------
    SceneError
        When the total exceeds ``available``, naming ``image.width/image.height``, the
        precision, the estimate and the available bytes.
    ValueError
        For an unknown output.
    """
    outputs = list(outputs)
    est = estimate_job_memory(scene, grid, outputs=outputs, **counts)
    if available is None:
        from .api import available_memory
        available = available_memory()
    if est["total"] > available:
        img = scene.image
        extra = "".join(f" + {_fmt(est[k])} {label}" for k, label in
                        (("gradients", "gradient volumes"), ("fields", "interleaved fields"),
                         ("encode", f"encoding {'/'.join(outputs)}")) if est[k])
        raise SceneError(
            f"{_where(scene)}image.width/image.height: {img['width']}x{img['height']} (precision "
            f"{scene.render['precision']}) needs about {_fmt(est['total'])} for the whole job "
            f"({_fmt(est['render'])} image buffers{extra}), but only {_fmt(available)} of "
            "memory is available; expected a smaller image (or float32 precision, fewer "
            "shaded fields, or fewer outputs)")
    return est
