"""The stage functions the workflow rules call (through the ``volpipe`` CLI).

Each is an ordinary Python function, so the same code runs from Snakemake, the
shell and a notebook:

- :func:`convert_timestep` — input file → volume store entry (chosen fields, optional
  crop and downsampling);
- :func:`run_stats` — pooled per-field statistics of a run's store entries;
- :func:`render_job` — one frame from a job spec (see :func:`volpipe.workflow.plan.job_spec`).

Outputs are written atomically by the writers they use; progress goes to stderr
through tqdm (the job's log under Snakemake).
"""
from __future__ import annotations

import json
import math
import os
import platform
import sys
import time
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

__all__ = ["convert_timestep", "run_stats", "gradient_stats", "render_job", "job_scene",
           "load_gradient_cache", "reference_job", "transfer_figures", "colormap_figure",
           "versions", "write_json_atomic"]


def versions() -> dict:
    """Versions of volpipe and the libraries that shape its numbers.

    Returns
    -------
    dict of str to str
        ``volpipe``, ``python``, ``numpy``, plus ``numba`` and ``snakemake`` when imported.
    """
    from .. import __version__
    out = {"volpipe": __version__, "python": platform.python_version(), "numpy": np.__version__}
    for mod in ("numba", "snakemake"):
        m = sys.modules.get(mod)
        if m is not None:
            out[mod] = getattr(m, "__version__", "?")
    return out


def write_json_atomic(path: str | os.PathLike, obj) -> None:
    """Write strict JSON atomically (:func:`volpipe.io._common.write_json`).

    Parameters
    ----------
    path : path-like
        The file; replaced only once it is complete.
    obj : JSON-like
        The value; NumPy scalars and arrays are converted, non-finite floats refused.
    """
    from ..io._common import write_json
    write_json(path, obj)


# ----------------------------------------------------------------------------- convert

def convert_timestep(src: str | os.PathLike, out_dir: str | os.PathLike, *, fields: Sequence[str],
                     crop: Sequence[float] | None = None, downsample: int = 1,
                     method: str = "stride", run: str | None = None,
                     timestep: int | None = None) -> Path:
    """Read ``fields`` of one timestep file and write them as a store entry.

    Parameters
    ----------
    src : path
        A timestep file (any format :func:`volpipe.io.read` knows).
    out_dir : path
        The store entry directory.
    fields : sequence of str
        Fields to keep (only these are decoded).
    crop : [xmin, xmax, ymin, ymax, zmin, zmax], optional
        World-space box (snapped outwards to grid points).
    downsample : int
        Keep every n-th point (``method='stride'``) or average n³ blocks (``'box'``).
    method : {'stride', 'box'}
        Downsampling method (:func:`volpipe.workflow.resample.downsample`).
    run, timestep : optional
        Recorded in the entry (default: from the file).

    Returns
    -------
    Path
        The entry directory (:func:`volpipe.io.write_store`).
    """
    from tqdm import tqdm
    from ..io import read, write_store
    from ..volume import Timestep
    from .resample import crop as crop_ts, downsample as downsample_ts

    steps = tqdm(total=3, desc=f"convert {Path(src).name}", unit="step", file=sys.stderr)
    ts = read(src, fields=list(fields))
    steps.update()
    if run is not None or timestep is not None:
        ts = Timestep(ts.fields, timestep=timestep if timestep is not None else ts.timestep,
                      run=run if run is not None else ts.run, source=ts.source, time=ts.time)
    if crop:
        ts = crop_ts(ts, crop)
    if downsample > 1:
        ts = downsample_ts(ts, downsample, method=method)
    steps.update()
    out = write_store(ts, out_dir, source=str(src), fields=list(fields))
    steps.update()
    steps.close()
    return out


# ----------------------------------------------------------------------------- stats

def _pool_histogram(arrays, lo: float, hi: float, bins: int, *, log: bool, chunk: int = 1 << 22):
    """Counts of all finite (log: positive) values of the arrays in ``bins`` equal bins
    over [lo, hi] (log: over [log10 lo, log10 hi])."""
    a, b = (math.log10(lo), math.log10(hi)) if log else (lo, hi)
    if not b > a:
        b = a + (abs(a) * 1e-6 or 1e-6)
    counts = np.zeros(bins, dtype=np.int64)
    for arr in arrays:
        flat = arr.reshape(-1)
        for start in range(0, flat.size, chunk):
            part = np.asarray(flat[start:start + chunk], dtype=np.float64)
            if log:
                part = part[part > 0]
                part = np.log10(part[np.isfinite(part)])
            else:
                part = part[np.isfinite(part)]
            if part.size:
                c, _ = np.histogram(part, bins=bins, range=(a, b))
                counts += c
    edges = np.linspace(a, b, bins + 1)
    return counts, edges


def _coarse(counts: np.ndarray, edges: np.ndarray, n: int = 256):
    """Sum groups of bins into about ``n`` bins (for the report's histogram)."""
    group = max(1, len(counts) // n)
    m = len(counts) // group * group
    c = counts[:m].reshape(-1, group).sum(axis=1)
    c[-1] += counts[m:].sum()
    e = np.concatenate([edges[:m:group], edges[-1:]])
    return c, e


def run_stats(entries: Sequence[str | os.PathLike], out: str | os.PathLike, *, fields: Sequence[str],
              percentiles: Sequence[float] = (0, 1, 50, 99, 100), bins: int = 16384,
              run: str | None = None) -> dict:
    """Pooled statistics of ``fields`` over store ``entries`` (one per timestep) → JSON.

    Minimum, maximum, mean and non-finite counts come exactly from the entries' sidecars.
    Percentiles come from one histogram of ``bins`` equal bins over the pooled [min, max],
    filled with every finite value of every timestep (memory mapped, in chunks): a
    percentile lies within one bin, ``(max − min) / bins``, of the order statistics that
    bracket its rank (for millions of values, of the exact percentile). A second histogram
    over log10 of the positive values gives ``percentiles_positive`` for log-scaled transfer
    functions (relative error at most ``10**((log10 max − log10 min_pos) / bins) − 1``).

    Parameters
    ----------
    entries : sequence of path
        Store entry directories.
    out : path
        The ``stats.json`` to write (atomically).
    fields : sequence of str
        Fields to pool.
    percentiles : sequence of float
        Percentiles to record, 0 to 100.
    bins : int
        Bins of the pooled histograms (the report's copy is coarsened to about 256).
    run : str, optional
        Recorded as ``run``.

    Returns
    -------
    dict
        What is written to ``out``: ``{'run', 'timesteps', 'fields': {name: {...}}, 'versions'}``.

    Raises
    ------
    ValueError
        When ``entries`` is empty.
    """
    from tqdm import tqdm
    from ..io import read_store
    from ..io.store import field_stats

    entries = [Path(e) for e in entries]
    if not entries:
        raise ValueError("stats: no store entries given")
    result = {"run": run, "timesteps": [], "entries": [str(e) for e in entries], "bins": int(bins),
              "fields": {}, "versions": versions()}
    stamps = []
    for e in entries:
        idx = json.loads((e / "timestep.json").read_text()) if (e / "timestep.json").is_file() else {}
        stamps.append(idx.get("timestep"))
    result["timesteps"] = stamps
    qs = sorted(set(float(q) for q in percentiles))
    for f in tqdm(list(fields), desc="stats fields", unit="field", file=sys.stderr):
        sides = [field_stats(e, f) for e in entries]
        per = []
        lo, hi, lo_pos, total, nfin, nnan, ninf = math.inf, -math.inf, math.inf, 0.0, 0, 0, 0
        for e, tid, s in zip(entries, stamps, sides):
            per.append({"timestep": tid, "min": s.get("min"), "max": s.get("max"),
                        "mean": s.get("mean"), "nan": s["nan"], "inf": s["inf"],
                        "percentiles": s.get("percentiles")})
            nnan += int(s["nan"])
            ninf += int(s["inf"])
            if s["finite"]:
                lo, hi = min(lo, float(s["min"])), max(hi, float(s["max"]))
                total += float(s["mean"]) * int(s["finite"])
                nfin += int(s["finite"])
        fres = {"units": sides[0].get("units", ""), "min": None, "max": None, "mean": None,
                "finite": nfin, "nan": nnan, "inf": ninf, "per_timestep": per,
                "percentiles": {}, "percentiles_positive": {}, "histogram": None,
                "histogram_positive": None}
        if nfin:
            fres.update(min=lo, max=hi, mean=total / nfin)
            arrays = [read_store(e, fields=[f])[f].data for e in entries]
            counts, edges = _pool_histogram(arrays, lo, hi, bins, log=False)
            from .ranges import percentile_from_histogram
            for q in qs:
                v = lo if q == 0 else hi if q == 100 else percentile_from_histogram(counts, edges, q)
                fres["percentiles"][f"{q:g}"] = float(min(max(v, lo), hi))
            c, e = _coarse(counts, edges)
            fres["histogram"] = {"binning": "linear", "counts": c.tolist(), "edges": e.tolist()}
            fres["percentile_error"] = (hi - lo) / bins
            # Smallest positive value: from the finite values' sidecar minima when positive,
            # else one more pass (cheap next to the histogram pass).
            if hi > 0:
                lo_pos = lo if lo > 0 else min(
                    (float(a[a > 0].min()) for a in arrays if np.any(a > 0)), default=math.inf)
            if math.isfinite(lo_pos):
                pc, pe = _pool_histogram(arrays, lo_pos, hi, bins, log=True)
                for q in qs:
                    if q == 0:
                        v = lo_pos
                    elif q == 100:
                        v = hi
                    else:
                        v = 10.0 ** percentile_from_histogram(pc, pe, q)
                    fres["percentiles_positive"][f"{q:g}"] = float(min(max(v, lo_pos), hi))
                c, e = _coarse(pc, pe)
                fres["histogram_positive"] = {"binning": "log10", "counts": c.tolist(),
                                              "edges": e.tolist()}
                fres["min_positive"] = lo_pos
            del arrays
        result["fields"][f] = fres
    write_json_atomic(out, result)
    return result


# ----------------------------------------------------------------------------- gradients

def gradient_stats(entry: str | os.PathLike, field: str, out: str | os.PathLike, *,
                   bins: int = 128, percentiles: Sequence[float] = (50, 90, 99, 99.9, 100),
                   cache_out: str | os.PathLike | None = None) -> dict:
    """Gradient-magnitude statistics of one field of a store entry → JSON.

    ``|∇f|`` in value units per world unit (central differences, volpipe.render.gradient).
    Records its min/max/mean and percentiles, and the joint histogram of (value, |∇f|) —
    ``bins`` × ``bins`` counts over [min f, max f] × [0, 99.9th percentile of |∇f|] (larger
    magnitudes go to the last row) — the plane on which Levoy and 2-D triangle transfer
    functions are drawn.

    Parameters
    ----------
    entry : path
        Store entry directory.
    field : str
        Field name.
    out : path
        The JSON to write (atomically).
    bins : int
        Bins per axis of the joint histogram.
    percentiles : sequence of float
        Percentiles of ``|∇f|`` to record (99.9 is always added), 0 to 100.
    cache_out : path, optional
        Also write the gradient itself (``<entry>/<field>.grad.npy``, atomically): (3, nz,
        ny, nx) float32, components (x, y, z) in value units per world unit, so render jobs
        reuse it instead of computing it again.

    Returns
    -------
    dict
        What is written to ``out``: ``field``, ``units``, ``finite``, ``min``/``max``/``mean``,
        ``percentiles``, ``histogram2d`` (``value_edges``, ``gradient_edges``, ``counts``),
        timings and versions (no statistics for a field without finite values).
    """
    from tqdm import tqdm
    from ..render.gradient import gradient
    from ..io import read_store
    from ..io._common import atomic_path

    bar = tqdm(total=3, desc=f"gradient {field} {Path(entry).name}", unit="step", file=sys.stderr)
    ts = read_store(entry, fields=[field])
    vol = ts[field]
    bar.update()
    t0 = time.perf_counter()
    grad = gradient(vol, dtype=np.float32)
    grad_s = time.perf_counter() - t0
    if cache_out is not None:
        with atomic_path(cache_out) as tmp:
            with open(tmp, "wb") as fh:  # np.save on a name would append '.npy'
                np.save(fh, grad)
            os.chmod(tmp, 0o644)
    gm = np.sqrt(np.einsum("i...,i...->...", grad, grad, dtype=np.float64))
    del grad
    bar.update()
    v = np.asarray(vol.data, dtype=np.float64).reshape(-1)
    g = np.asarray(gm, dtype=np.float64).reshape(-1)
    ok = np.isfinite(v) & np.isfinite(g)
    res = {"field": field, "timestep": ts.timestep, "run": ts.run, "entry": str(entry),
           "units": f"({vol.units}) per world unit" if vol.units else "per world unit",
           "finite": int(ok.sum()), "gradient_s": grad_s,
           "cache": str(cache_out) if cache_out is not None else None, "versions": versions()}
    if ok.any():
        v, g = v[ok], g[ok]
        qs = sorted(set(float(q) for q in percentiles) | {99.9})
        pv = np.percentile(g, qs)
        res.update(min=float(g.min()), max=float(g.max()), mean=float(g.mean()),
                   percentiles={f"{q:g}": float(x) for q, x in zip(qs, pv)})
        gtop = float(pv[qs.index(99.9)]) or float(g.max()) or 1.0
        vlo, vhi = float(v.min()), float(v.max())
        if not vhi > vlo:
            vhi = vlo + (abs(vlo) * 1e-6 or 1e-6)
        h, ve, ge = np.histogram2d(v, np.minimum(g, gtop), bins=bins, range=[[vlo, vhi], [0.0, gtop]])
        res["histogram2d"] = {"value_edges": ve.tolist(), "gradient_edges": ge.tolist(),
                              "counts": h.astype(np.int64).tolist()}
    write_json_atomic(out, res)
    bar.update()
    bar.close()
    return res


# ----------------------------------------------------------------------------- render

def job_scene(spec: Mapping, store_dir: str | os.PathLike, *, stats=None, progress=None):
    """The concrete :class:`~volpipe.scene.Scene` of a job spec for its timestep.

    Validates the spec's scene, reads only its fields from the store entry, resolves the
    range modes and turns an orbit camera.

    Parameters
    ----------
    spec, store_dir : mapping, path-like
        A job spec (:func:`volpipe.workflow.plan.job_spec`) and the store entry of its
        timestep.
    stats : path-like, optional
        The run's ``stats.json`` (for 'global' ranges).
    progress : tqdm.tqdm, optional
        Advanced by one step once the fields are read.

    Returns
    -------
    scene : Scene
        With resolved ranges and the orbit's azimuth.
    timestep : Timestep
        The scene's fields, memory mapped.
    used_ranges : dict of str to list of float
        ``{field: [lo, hi]}`` of the resolved ranges.

    Raises
    ------
    SceneError, RangeError
        For a scene value the schema refuses, or a range that cannot be resolved.
    """
    from ..io import read_store
    from ..scene import Scene
    from .ranges import apply_ranges

    where = f"scene {spec['scene_name']!r}"
    # Validate (and complete with defaults) before touching ranges: clear errors first.
    scene_d = Scene.from_dict(spec["scene"], source=where).to_dict()
    ts = read_store(store_dir, fields=list(scene_d["fields"]))
    if progress is not None:
        progress.update()
    st = json.loads(Path(stats).read_text()) if stats else None
    scene_d, used = apply_ranges(scene_d, spec.get("ranges") or {}, stats=st, timestep=ts)
    scene = Scene.from_dict(scene_d, source=where)
    orbit = spec.get("orbit")
    if orbit:
        scene = scene.with_overrides({"camera.azimuth": scene.camera.get("azimuth", 0.0)
                                      + orbit["azimuth_offset"]})
    return scene, ts, used


def load_gradient_cache(path: str | os.PathLike, volume) -> np.ndarray:
    """Memory-map a cached gradient and check it fits ``volume``.

    Parameters
    ----------
    path : path-like
        A ``.grad.npy`` written by :func:`gradient_stats`.
    volume : Volume
        The field it belongs to, data of shape (nz, ny, nx).

    Returns
    -------
    numpy.ndarray, shape (3, nz, ny, nx), float32
        Read-only memory map.

    Raises
    ------
    ValueError
        Naming the file, for another shape or dtype (a stale cache).
    """
    g = np.load(path, mmap_mode="r")
    want = (3,) + tuple(volume.data.shape)
    if g.shape != want or g.dtype != np.float32:
        raise ValueError(f"gradient cache {str(path)!r}: shape {g.shape} dtype {g.dtype}; expected "
                         f"{want} float32 for field {volume.name!r} (rerun the gradients stage)")
    return g


def _cached_gradients(render_fn, paths: Mapping, ts) -> dict:
    """``{'gradients': {field: array}}`` when the renderer takes cached gradients, else {}."""
    import inspect
    try:
        takes = "gradients" in inspect.signature(render_fn).parameters
    except (TypeError, ValueError):
        takes = False
    if not takes:
        print("gradient cache: this renderer computes its own gradients (no 'gradients=' "
              "keyword); the cached ones are not used", file=sys.stderr)
        return {}
    return {"gradients": {f: load_gradient_cache(p, ts[f]) for f, p in paths.items()}}


def render_job(spec: Mapping, store_dir: str | os.PathLike, out_png: str | os.PathLike, *,
               out_exr: str | os.PathLike | None = None, stats: str | os.PathLike | None = None,
               out_json: str | os.PathLike | None = None,
               gradients: Mapping[str, str | os.PathLike] | None = None) -> dict:
    """Render one frame from a job spec.

    Parameters
    ----------
    spec : mapping
        From :func:`volpipe.workflow.plan.job_spec`: the concrete scene, range modes,
        orbit camera, provenance and the spec ``hash``.
    store_dir : path
        The timestep's store entry (only the scene's fields are read, memory mapped).
    out_png, out_exr : path
        sRGB PNG and (optional) linear EXR.
    stats : path, optional
        The run's ``stats.json`` (needed for 'global' ranges).
    out_json : path, optional
        A sidecar with the resolved ranges, render statistics and provenance.
    gradients : {field: path}, optional
        Cached gradients (``<field>.grad.npy`` of the store entry, written by
        :func:`gradient_stats` with ``cache_out``), memory mapped and handed to the
        renderer when it accepts them (``volpipe.render(..., gradients=)``); otherwise
        the renderer computes its own.

    Returns
    -------
    dict
        The sidecar content.
    """
    from tqdm import tqdm
    from .. import render as render_mod
    from ..io.images import write_exr, write_png

    bar = tqdm(total=4, desc=f"render {spec['scene_name']} {spec['run']} {spec['timestep']:05d}",
               unit="step", file=sys.stderr)
    t0 = time.perf_counter()
    scene, ts, used = job_scene(spec, store_dir, stats=stats, progress=bar)
    from ..render.budget import check_budget, check_job_memory
    check_budget(scene, ts.grid)  # before any work: samples, then the whole job's memory
    check_job_memory(scene, ts.grid, outputs=["png"] + (["exr"] if out_exr else []))
    orbit = spec.get("orbit")
    bar.update()
    kw = {}
    if gradients:
        kw = _cached_gradients(render_mod.render, gradients, ts)
    result = render_mod.render(scene, ts, **kw)
    bar.update()
    meta = dict(result.metadata)
    meta.update({"volpipe:config": spec["config"], "volpipe:config_hash": spec["hash"],
                 "volpipe:scene_name": spec["scene_name"], "volpipe:run": spec["run"],
                 "volpipe:versions": json.dumps(versions(), sort_keys=True),
                 "volpipe:ranges": json.dumps(used, sort_keys=True)})
    if orbit:
        meta["volpipe:camera"] = str(orbit["camera"])
    result.metadata = meta
    write_png(result, out_png)
    if out_exr:
        write_exr(result, out_exr)
    bar.update()
    bar.close()
    side = {"config": spec["config"], "config_hash": spec["hash"], "scene_hash": scene.hash(),
            "scene_name": spec["scene_name"], "run": spec["run"], "timestep": spec["timestep"],
            "camera": orbit["camera"] if orbit else None, "ranges": used,
            "stats": {k: v for k, v in result.stats.items() if isinstance(v, (int, float, str))},
            "job_s": time.perf_counter() - t0, "gradients_cached": sorted(kw.get("gradients", {})),
            "versions": versions()}
    side["stats"] = {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                     for k, v in side["stats"].items()}
    if out_json:
        write_json_atomic(out_json, side)
    print(f"rendered {out_png} in {side['job_s']:.2f} s "
          f"(kernel {result.stats.get('render_s', float('nan')):.2f} s, "
          f"compile/load {result.stats.get('compile_s', float('nan')):.2f} s)", file=sys.stderr)
    return side


# ----------------------------------------------------------------------------- reference

def reference_job(spec: Mapping, store_dir: str | os.PathLike, out_png: str | os.PathLike, *,
                  mapper: str = "gpu", repeats: int = 3, out_exr: str | os.PathLike | None = None,
                  stats: str | os.PathLike | None = None,
                  out_json: str | os.PathLike | None = None) -> dict:
    """Render a job spec's frame through pyvista/VTK (:func:`volpipe.peers.vtkrender.vtk_render`).

    The same concrete scene as :func:`render_job` (overrides, keyframes, resolved ranges,
    orbit camera). Writes the sRGB PNG over the scene background, the linear premultiplied
    EXR and a JSON sidecar with the VTK timings and notes.

    Parameters
    ----------
    spec, store_dir : mapping, path-like
        A job spec (:func:`volpipe.workflow.plan.job_spec`) and the store entry of its
        timestep.
    out_png : path-like
        sRGB 8-bit PNG.
    mapper : str
        VTK volume mapper (:data:`volpipe.peers.vtkrender.MAPPERS`).
    repeats : int
        Timed renders after the first; the median is reported.
    out_exr : path-like, optional
        Linear premultiplied float32 EXR.
    stats : path-like, optional
        The run's ``stats.json`` (for 'global' ranges).
    out_json : path-like, optional
        The sidecar.

    Returns
    -------
    dict
        The sidecar content: the reference metadata (``render_ms_median`` in milliseconds,
        ``vtk_version``, ``notes``, ...) plus the job's provenance and ``job_s`` (seconds).
    """
    from ..io.images import write_exr, write_png
    from ..peers.vtkrender import vtk_render

    t0 = time.perf_counter()
    scene, ts, used = job_scene(spec, store_dir, stats=stats)
    res = vtk_render(scene, ts, mapper=mapper, repeats=repeats)
    meta = dict(res.metadata, scene_name=spec["scene_name"], run=spec["run"],
                timestep=spec["timestep"], config=spec["config"], config_hash=spec["hash"],
                ranges=used, input=str(store_dir))
    attrs = {"volpipe:reference_mapper": mapper, "volpipe:vtk_version": meta["vtk_version"],
             "volpipe:scene_hash": meta["scene_hash"], "volpipe:config": spec["config"],
             "volpipe:config_hash": spec["hash"],
             "volpipe:vtk_render_ms_median": f"{meta['render_ms_median']:.4f}"}
    if out_exr:
        write_exr(res.rgba, out_exr, metadata=attrs)
    write_png(res.rgba, out_png, background=scene.image["background"], metadata=attrs)
    meta["job_s"] = time.perf_counter() - t0
    if out_json:
        write_json_atomic(out_json, meta)
    print(f"{mapper} ({meta['mapper_class']}): median {meta['render_ms_median']:.1f} ms over "
          f"{repeats} renders -> {out_png}", file=sys.stderr)
    for note in meta.get("notes", []):
        print(f"note: {note}", file=sys.stderr)
    return meta


# ----------------------------------------------------------------------------- report figures

def transfer_figures(spec: Mapping, store_dir: str | os.PathLike, outputs: Mapping[str, str], *,
                     stats: str | os.PathLike, gradient_json: Mapping[str, str] | None = None
                     ) -> dict:
    """The report's transfer-function figures for one job spec's timestep.

    Parameters
    ----------
    spec, store_dir : mapping, path-like
        A job spec (:func:`volpipe.workflow.plan.job_spec`) and the store entry of its
        timestep.
    outputs : mapping of str to str
        ``{'tf:<field>': png}`` — the 1-D transfer function of that entry over its field's
        histogram pooled over the run (``stats.json``; the log10 histogram for ``scale:
        log10``); ``{'tf2d:<field>': png}`` — the (value, |∇f|) histogram of that timestep
        (``gradient_json[field]``) with the entry's Levoy / triangle widgets drawn over it.
    stats : path-like
        The run's ``stats.json``.
    gradient_json : mapping of str to str, optional
        Field → the gradients stage's JSON (needed for ``tf2d`` keys).

    Returns
    -------
    dict
        ``{'timestep', 'ranges', 'figures'}``: the ranges used and ``outputs``.

    Raises
    ------
    ValueError
        For a key of another form, a field without a transfer entry, or missing gradient
        statistics.
    """
    from ..report.labels import field_label
    from ..report.tf2d_plot import plot_value_gradient
    from ..report.figures import plot_transfer_function
    from ..render.transfer2d import scene_tf2d

    scene, ts, used = job_scene(spec, store_dir, stats=stats)
    st = json.loads(Path(stats).read_text())
    grid = ts.grid
    tfs = scene.transfer_functions(grid)
    t2 = None
    title_t = f"t = {spec['timestep']:05d}"
    for key, path in outputs.items():
        kind, _, field = key.partition(":")
        if kind == "tf":
            if field not in tfs:
                raise ValueError(f"transfer figure {key!r}: scene {spec['scene_name']!r} has no "
                                 f"transfer entry {field!r} (it has {sorted(tfs)})")
            tf = tfs[field]
            fs = st["fields"].get(field) or {}
            hist = fs.get("histogram_positive") if tf.scale == "log10" else fs.get("histogram")
            hist = hist or fs.get("histogram")
            kw = {}
            if hist:
                kw = {"counts": hist["counts"], "edges": hist["edges"], "binning": hist["binning"]}
            plot_transfer_function(tf, path, title=f"{field} ({spec['scene_name']}, {title_t}; "
                                   f"histogram over the run)", **kw)
        elif kind == "tf2d":
            src = (gradient_json or {}).get(field)
            if src is None:
                raise ValueError(f"transfer figure {key!r}: no gradient statistics given for "
                                 f"field {field!r}")
            g = json.loads(Path(src).read_text())
            h = g.get("histogram2d")
            if h is None:
                raise ValueError(f"{src}: no 'histogram2d' (field {field!r} has no finite values)")
            if t2 is None:
                t2 = scene_tf2d(scene, grid)
            plot_value_gradient(np.asarray(h["counts"], dtype=np.float64),
                                np.asarray(h["value_edges"]), np.asarray(h["gradient_edges"]),
                                path, tf2d=t2.get(field),
                                label=field_label(field, file_unit=ts[field].units,
                                                  entry=scene.transfer.get(field)))
        else:
            raise ValueError(f"transfer figure key {key!r}: expected 'tf:<field>' or "
                             "'tf2d:<field>'")
    return {"timestep": spec["timestep"], "ranges": used, "figures": dict(outputs)}


def colormap_figure(name: str, out_png: str | os.PathLike, out_json: str | os.PathLike) -> dict:
    """Verify a colormap (:func:`volpipe.colormaps.verify`), draw its report figure and write
    the verifier's numbers.

    Parameters
    ----------
    name : str
        Colormap name.
    out_png : path-like
        The report figure.
    out_json : path-like
        The numbers (written atomically).

    Returns
    -------
    dict
        What is written to ``out_json``: ``{'name', 'kind', 'passed', 'failures', 'summary',
        'numbers'}``, where ``numbers`` flattens the normal-vision metrics and each CVD
        type's lightness monotonicity and ΔE CV.
    """
    from ..colormaps import plot_report, verify

    rep = verify(name)
    plot_report(rep, out_png)
    d = rep.as_dict()
    numbers = {"passed": bool(d["passed"]), "kind": d["kind"]}
    for k, v in d["metrics"].get("normal", {}).items():
        numbers[k] = v
    for cvd, m in d["metrics"].items():
        if cvd != "normal" and isinstance(m, dict):
            for k in ("lightness_monotone", "deltaE_cv"):
                if k in m:
                    numbers[f"{cvd} {k}"] = m[k]
    out = {"name": name, "kind": d["kind"], "passed": bool(d["passed"]),
           "failures": list(rep.failures()), "summary": rep.summary(), "numbers": numbers}
    write_json_atomic(out_json, out)
    return out
