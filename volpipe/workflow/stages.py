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

__all__ = ["convert_timestep", "run_stats", "gradient_stats", "render_job", "versions",
           "write_json_atomic"]


def versions() -> dict:
    """Versions of volpipe and the libraries that shape its numbers."""
    from .. import __version__
    out = {"volpipe": __version__, "python": platform.python_version(), "numpy": np.__version__}
    for mod in ("numba", "snakemake"):
        m = sys.modules.get(mod)
        if m is not None:
            out[mod] = getattr(m, "__version__", "?")
    return out


def write_json_atomic(path: str | os.PathLike, obj) -> None:
    from ..io._common import atomic_path
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(obj, indent=1, allow_nan=False) + "\n")
        os.chmod(tmp, 0o644)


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
    run, timestep : optional
        Recorded in the entry (default: from the file).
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
                      run=run if run is not None else ts.run, source=ts.source)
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

    Minimum, maximum, mean and non-finite counts come exactly from the entries'
    sidecars. Percentiles come from one histogram of ``bins`` equal bins over the
    pooled [min, max], filled with every finite value of every timestep (memory
    mapped, in chunks): a percentile lies within one bin, ``(max − min) / bins``, of
    the order statistics that bracket its rank (for millions of values, of the exact
    percentile). A second histogram over log10 of the positive values
    gives ``percentiles_positive`` for log-scaled transfer functions (relative
    error at most ``10**((log10 max − log10 min_pos) / bins) − 1``).

    Returns
    -------
    dict
        What is written to ``out``: ``{'run', 'timesteps', 'fields': {name: {...}}, 'versions'}``.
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
                   bins: int = 128, percentiles: Sequence[float] = (50, 90, 99, 99.9, 100)) -> dict:
    """Gradient-magnitude statistics of one field of a store entry → JSON.

    ``|∇f|`` in value units per world unit (central differences, volpipe.gradient).
    Records its min/max/mean and percentiles, and the joint histogram of
    (value, |∇f|) — ``bins`` × ``bins`` counts over [min f, max f] × [0, 99.9th
    percentile of |∇f|] (larger magnitudes go to the last row) — the plane on which
    Levoy and 2-D triangle transfer functions are drawn.
    """
    from tqdm import tqdm
    from ..gradient import gradient_magnitude
    from ..io import read_store

    bar = tqdm(total=3, desc=f"gradient {field} {Path(entry).name}", unit="step", file=sys.stderr)
    ts = read_store(entry, fields=[field])
    vol = ts[field]
    bar.update()
    t0 = time.perf_counter()
    gm = gradient_magnitude(vol)
    grad_s = time.perf_counter() - t0
    bar.update()
    v = np.asarray(vol.data, dtype=np.float64).reshape(-1)
    g = np.asarray(gm, dtype=np.float64).reshape(-1)
    ok = np.isfinite(v) & np.isfinite(g)
    res = {"field": field, "timestep": ts.timestep, "run": ts.run, "entry": str(entry),
           "units": f"({vol.units}) per world unit" if vol.units else "per world unit",
           "finite": int(ok.sum()), "gradient_s": grad_s, "versions": versions()}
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

def render_job(spec: Mapping, store_dir: str | os.PathLike, out_png: str | os.PathLike, *,
               out_exr: str | os.PathLike | None = None, stats: str | os.PathLike | None = None,
               out_json: str | os.PathLike | None = None) -> dict:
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

    Returns
    -------
    dict
        The sidecar content.
    """
    from tqdm import tqdm
    from .. import render as render_mod
    from ..io import read_store
    from ..io.images import write_exr, write_png
    from ..scene import Scene
    from .ranges import apply_ranges

    bar = tqdm(total=4, desc=f"render {spec['scene_name']} {spec['run']} {spec['timestep']:05d}",
               unit="step", file=sys.stderr)
    t0 = time.perf_counter()
    where = f"scene {spec['scene_name']!r}"
    # Validate (and complete with defaults) before touching ranges: clear errors first.
    scene_d = Scene.from_dict(spec["scene"], source=where).to_dict()
    ts = read_store(store_dir, fields=list(scene_d["fields"]))
    bar.update()
    st = json.loads(Path(stats).read_text()) if stats else None
    scene_d, used = apply_ranges(scene_d, spec.get("ranges") or {}, stats=st, timestep=ts)
    scene = Scene.from_dict(scene_d, source=where)
    orbit = spec.get("orbit")
    if orbit:
        scene = scene.with_overrides({"camera.azimuth": scene.camera.get("azimuth", 0.0)
                                      + orbit["azimuth_offset"]})
    bar.update()
    result = render_mod.render(scene, ts)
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
            "job_s": time.perf_counter() - t0, "versions": versions()}
    side["stats"] = {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                     for k, v in side["stats"].items()}
    if out_json:
        write_json_atomic(out_json, side)
    print(f"rendered {out_png} in {side['job_s']:.2f} s "
          f"(kernel {result.stats.get('render_s', float('nan')):.2f} s, "
          f"compile/load {result.stats.get('compile_s', float('nan')):.2f} s)", file=sys.stderr)
    return side
