"""Fill the Numba cache: render tiny scenes of the standard modes through the public API.

The renderer's kernels are compiled by Numba on first use and cached on disk
(``NUMBA_CACHE_DIR``, default ``__pycache__`` next to the sources); every later process
loads them in well under a second. :func:`warmup` pays the compilation once, ahead of a
workflow or on each cluster node type (docs/workflow.md, "Sharing the Numba cache"), by
rendering 16×16 images of small synthetic volumes through
:func:`volpipe.render.api.render` exactly as the CLI and the workflow call it: volumes in
memory and memory-mapped from a store entry, gradients computed and read from a
memory-mapped cache. So whatever specialisations the renderer compiles for a scene, the
same ones are compiled here.

:data:`STANDARD` lists the modes: composite over one field and over several, shaded
composite, MIP, MinIP, average and isosurface; each in float32 and float64.
"""
from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path
from typing import Iterable, Mapping, Sequence

import numpy as np

__all__ = ["STANDARD", "PRECISIONS", "standard_scenes", "warm_scene", "warmup"]

PRECISIONS = ("float32", "float64")
#: Edge of the synthetic volumes (points per axis) and of the images (pixels).
GRID_POINTS = 16
IMAGE_PIXELS = 16

_ONE = {"a": {"range": [0.0, 1.0], "colormap": "volpipe:water",
              "opacity": [[0.0, 0.0], [0.3, 0.0], [1.0, 0.5]]}}
_TWO = {**_ONE, "b": {"range": [0.0, 1.0], "colormap": "volpipe:asteroid",
                      "opacity": [[0.0, 0.0], [0.2, 0.0], [1.0, 0.8]]}}
#: name → scene (without precision and image): the standard modes.
STANDARD: dict[str, dict] = {
    "composite": {"fields": ["a"], "transfer": _ONE},
    "composite-fields": {"fields": ["a", "b"], "transfer": _TWO},
    "shaded": {"fields": ["a"], "transfer": _ONE, "shading": {"model": "phong"}},
    "mip": {"fields": ["a"], "transfer": _ONE, "render": {"mode": "mip"}},
    "minip": {"fields": ["a"], "transfer": _ONE, "render": {"mode": "minip"}},
    "average": {"fields": ["a"], "transfer": _ONE, "render": {"mode": "average"}},
    "isosurface": {"fields": ["a"], "transfer": _ONE,
                   "render": {"mode": "isosurface", "isovalue": 0.5}},
}


def standard_scenes(modes: Iterable[str] | None = None,
                    precisions: Sequence[str] = PRECISIONS) -> dict[str, dict]:
    """The scene dicts ``volpipe warmup`` compiles.

    Parameters
    ----------
    modes : iterable of str, optional
        Keys of :data:`STANDARD` (default all).
    precisions : sequence of str
        Render precisions, among :data:`PRECISIONS`.

    Returns
    -------
    dict of str to dict
        ``{"<mode>/<precision>": scene dict}``, modes then precisions in the given order.

    Raises
    ------
    ValueError
        For an unknown mode or precision.
    """
    modes = list(STANDARD) if modes is None else list(modes)
    bad = [m for m in modes if m not in STANDARD]
    if bad:
        raise ValueError(f"warmup: unknown mode(s) {bad}; expected some of {list(STANDARD)}")
    bad = [p for p in precisions if p not in PRECISIONS]
    if bad:
        raise ValueError(f"warmup: unknown precision(s) {bad}; expected some of {list(PRECISIONS)}")
    out = {}
    for m in modes:
        for p in precisions:
            d = {k: (dict(v) if isinstance(v, dict) else v) for k, v in STANDARD[m].items()}
            d["render"] = {**d.get("render", {}), "precision": p}
            out[f"{m}/{p}"] = d
    return out


def _tiny(scene: dict) -> dict:
    d = dict(scene)
    d["image"] = {**(d.get("image") or {}), "width": IMAGE_PIXELS, "height": IMAGE_PIXELS,
                  "supersample": 1}
    return d


def _volumes(scene) -> "Timestep":
    """A smooth blob per field on a GRID_POINTS³ grid, spanning each field's transfer range
    (positive for log-scaled entries), so that rays meet visible and empty cells."""
    from .volume import Grid, Timestep, Volume
    n = GRID_POINTS
    grid = Grid((n, n, n), (0.0, 0.0, 0.0), (1.0, 1.0, 1.0))
    z, y, x = np.meshgrid(*(np.linspace(-1.0, 1.0, n),) * 3, indexing="ij")
    blob = np.exp(-2.0 * (x * x + y * y + z * z))
    fields = {}
    for i, name in enumerate(scene.fields):
        tr = scene.transfer.get(name) or {}
        lo, hi = (tr.get("range") or (0.0, 1.0))
        if tr.get("scale") == "log10":
            lo = lo if lo and lo > 0 else 1e-3
            hi = hi if hi and hi > lo else lo * 1e3
            vals = lo * (hi / lo) ** np.roll(blob, i, axis=2)
        else:
            vals = lo + (hi - lo) * np.roll(blob, i, axis=2)
        fields[name] = Volume(vals.astype(np.float32), grid, name=name)
    return Timestep(fields, timestep=0, run="warmup")


def _numpy_gradient(vol) -> np.ndarray:
    """(3, nz, ny, nx) float32 (x, y, z) gradient by ``numpy.gradient``: the numbers of
    :func:`volpipe.render.gradient.gradient`, without its parallel kernel."""
    dx, dy, dz = vol.grid.spacing
    gz, gy, gx = np.gradient(np.asarray(vol.data, dtype=np.float64), dz, dy, dx, edge_order=1)
    return np.ascontiguousarray(np.stack([gx, gy, gz]), dtype=np.float32)


def warm_scene(scene_dict: Mapping, *, workdir: str | os.PathLike, source: str = "warmup",
               parallel: bool = True) -> dict:
    """Render one scene (at 16×16 on synthetic data) as the CLI and the workflow would.

    Renders from volumes in memory, then from a memory-mapped store entry written under
    ``workdir``, then with memory-mapped cached gradients (what the workflow's gradients
    stage hands the render jobs).

    Parameters
    ----------
    scene_dict : mapping
        A scene (its image size is replaced by the tiny one).
    workdir : path-like
        An existing directory for the store entry and gradient files.
    source : str
        What to call the scene in errors.
    parallel : bool
        False: call no parallel kernel (the gradients rendered with come from
        ``numpy.gradient``), since the first parallel call starts Numba's threading layer
        (OpenMP), which a process that forks afterwards (the job server,
        volpipe/jobserver.py) must not have started.

    Returns
    -------
    dict
        ``{"seconds": wall time, "compile_s": compile or cache-load time the renderer
        reported, summed over the renders}``, in seconds.

    Raises
    ------
    SceneError
        For a scene the schema refuses.
    """
    from .io import read_store, write_store
    from .render import api
    from .render.gradient import gradient
    from .scene import Scene

    t0 = time.perf_counter()
    scene = Scene.from_dict(_tiny(dict(scene_dict)), source=source)
    ts = _volumes(scene)
    # In memory, the renderer computes the gradients it needs (in the same array type)
    kw = {} if parallel else {"gradients": {f: _numpy_gradient(ts[f]) for f in scene.fields}}
    compile_s = api.render(scene, ts, **kw).stats["compile_s"]
    entry = Path(workdir) / "store"
    write_store(ts, entry, source=source)
    mapped = read_store(entry, fields=list(scene.fields))
    compile_s += api.render(scene, mapped, **kw).stats["compile_s"]
    # As the workflow's render jobs: gradients from memory-mapped caches (the renderer
    # takes those of the fields it shades or gives 2-D transfer functions, ignores others).
    grads = {}
    for f in scene.fields:
        path = Path(workdir) / f"{f}.grad.npy"
        np.save(path, gradient(mapped[f], dtype=np.float32) if parallel
                else _numpy_gradient(mapped[f]))
        grads[f] = np.load(path, mmap_mode="r")
    compile_s += api.render(scene, mapped, gradients=grads).stats["compile_s"]
    return {"seconds": time.perf_counter() - t0, "compile_s": float(compile_s)}


def warmup(scenes: Mapping[str, Mapping], *, progress=None,
           parallel: bool = True) -> dict[str, dict]:
    """Render every scene of ``{name: scene dict}`` with :func:`warm_scene`.

    Parameters
    ----------
    scenes : mapping of str to mapping
        Name → scene dict (e.g. :func:`standard_scenes`).
    progress : callable, optional
        ``progress(name, result)``, called after each scene.
    parallel : bool
        As :func:`warm_scene`.

    Returns
    -------
    dict of str to dict
        ``{name: result}`` of :func:`warm_scene`, in order.
    """
    out = {}
    with tempfile.TemporaryDirectory(prefix="volpipe-warmup-") as tmp:
        for i, (name, d) in enumerate(scenes.items()):
            work = Path(tmp) / str(i)
            work.mkdir()
            out[name] = warm_scene(d, workdir=work, source=f"warmup scene {name!r}",
                                   parallel=parallel)
            if progress is not None:
                progress(name, out[name])
    return out
