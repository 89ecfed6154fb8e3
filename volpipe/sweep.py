"""Speed/accuracy sweeps: one scene over a grid of settings, timed and scored against a
converged reference, with VTK and yt renders of the same scene as peers.

A sweep config (``configs/sweeps/*.yaml``, schema ``volpipe/schemas/sweep.schema.json``)
names a scene, its timesteps and blocks of settings. Every point, the reference and every
peer is its own job (``workflow/rules/sweep.smk``); each writes one JSON record, and
:func:`collect` turns the records into a CSV, a Markdown table, plots (time against error
with volpipe's Pareto front and the peers, error against step with the fitted convergence
order, error against image size) and :func:`recommend`'s answer.

Timing: ``warmup`` untimed renders (the first also loads or compiles the Numba kernel,
reported as ``compile_s``), then ``repeats`` (>= 5) timed renders whose median is
``time_ms``. Errors: :func:`volpipe.metrics.compare` of the point against the reference
(linear RGB over the scene background); a point smaller than the reference is scored
against the reference box-filtered to its size, which is exactly the converged render at
that size (the stratified sub-pixel centres nest).
"""
from __future__ import annotations

import csv
import itertools
import json
import math
import os
import time
from pathlib import Path
from typing import Mapping

import numpy as np

from . import configkit
from .errors import SweepError

__all__ = ["SweepError", "load_sweep", "points", "peers", "base_scene", "point_scene",
           "load_timestep", "run_reference", "run_point", "run_peer", "collect", "recommend",
           "pareto_front", "fit_order", "SETTINGS", "SCHEMA_PATH"]

SCHEMA_PATH = Path(__file__).resolve().parent / "schemas" / "sweep.schema.json"
#: Sweep setting name → scene key (image_size sets width and height).
SETTINGS = {"step": "render.step", "image_size": "image.width", "supersample": "image.supersample",
            "interpolation": "render.interpolation", "precision": "render.precision",
            "early_termination": "render.early_termination", "jitter": "render.jitter",
            "empty_space_skipping": "render.empty_space_skipping"}
_ABBR = {"step": "s", "image_size": "px", "supersample": "ss", "interpolation": "i",
         "precision": "f", "early_termination": "et", "jitter": "j", "empty_space_skipping": "ess"}
METRICS = ("delta_e2000_mean", "delta_e2000_p95", "delta_e2000_max", "rmse", "psnr_db", "ssim",
           "flip_mean")


def schema() -> dict:
    """The sweep JSON schema (``volpipe/schemas/sweep.schema.json``, parsed once)."""
    return configkit.load_schema("sweep")


def load_sweep(config, *, source: str | None = None) -> dict:
    """Validate a sweep config (mapping or YAML path) and fill its defaults.

    Raises
    ------
    SweepError
        Naming the key path, the value and what is allowed (the workflow config's style).
    """
    if isinstance(config, (str, os.PathLike)):
        source = str(config)
        config = configkit.read_mapping(config, what="sweep config", error=SweepError,
                                        missing_is_error=True)
    where = f"{source}: " if source else ""
    configkit.validate(dict(config), schema(), source=source, error=SweepError)
    cfg = configkit.fill_defaults(dict(config), schema())
    cfg["_source"] = source
    scene = base_scene(cfg)  # the scene and the overrides must make a valid scene
    ref_w = scene.image["width"]
    for b, block in enumerate(cfg["grid"]):
        for size in block.get("image_size", []):
            if ref_w % size or scene.image["height"] != ref_w:
                raise SweepError(f"{where}grid[{b}].image_size: got {size}, expected a divisor "
                                 f"of the reference's square image edge {ref_w} (scene "
                                 f"image {ref_w}x{scene.image['height']})")
    if cfg["input"]["kind"] == "file" and not cfg["input"]["path"]:
        raise SweepError(f"{where}input.path: missing, expected a path template with {{tid}} "
                         "for input.kind file")
    return cfg


def base_scene(cfg: Mapping):
    """The sweep's scene after ``overrides``."""
    from .scene import Scene, SceneError
    where = f"{cfg.get('_source')}: " if cfg.get("_source") else ""
    try:
        sc = Scene.from_yaml(cfg["scene"]) if isinstance(cfg["scene"], str) \
            else Scene.from_dict(cfg["scene"], source=f"{cfg.get('_source')}:scene")
        return sc.with_overrides(dict(cfg.get("overrides", {}))) if cfg.get("overrides") else sc
    except (SceneError, FileNotFoundError) as exc:
        raise SweepError(f"{where}scene: {exc}") from None


def _fmt(v) -> str:
    if isinstance(v, bool):
        return "1" if v else "0"
    if isinstance(v, float):
        return f"{v:g}"
    return str(v)


def points(cfg: Mapping) -> list[dict]:
    """The sweep's volpipe points: ``{"id", "settings"}`` in config order, duplicates once."""
    out, seen = [], set()
    for block in cfg["grid"]:
        names = [n for n in SETTINGS if n in block]
        for combo in itertools.product(*(block[n] for n in names)):
            settings = dict(zip(names, combo))
            pid = "_".join(f"{_ABBR[n]}{_fmt(v)}" for n, v in sorted(settings.items()))
            if pid not in seen:
                seen.add(pid)
                out.append({"id": pid, "settings": settings})
    return out


def peers(cfg: Mapping) -> list[dict]:
    """The peer renders: ``{"id", "kind": "vtk"|"yt", ...}``."""
    out = []
    v = cfg["peers"]["vtk"]
    if v["enabled"]:
        for m in v["mappers"]:
            for s in v["steps"]:
                out.append({"id": f"vtk-{m}-s{_fmt(float(s))}", "kind": "vtk", "mapper": m,
                            "step": float(s)})
    y = cfg["peers"]["yt"]
    if y["enabled"]:
        for n in y["num_samples"]:
            out.append({"id": f"yt-n{n}", "kind": "yt", "num_samples": int(n)})
    return out


def _overrides(settings: Mapping) -> dict:
    ov = {}
    for n, v in settings.items():
        if n == "image_size":
            ov["image.width"] = ov["image.height"] = int(v)
        elif n == "empty_space_skipping":
            ov[SETTINGS[n]] = bool(v)
        else:
            ov[SETTINGS[n]] = v
    return ov


def point_scene(cfg: Mapping, point: Mapping):
    """The scene of one point (the base scene with the point's settings)."""
    return base_scene(cfg).with_overrides(_overrides(point["settings"]))


def load_timestep(cfg: Mapping, tid: int, fields):
    """The timestep ``tid`` with only ``fields`` (synthetic or read from ``input.path``)."""
    inp = cfg["input"]
    if inp["kind"] == "synthetic":
        from .synth import generate
        return generate(inp["run"], int(tid), resolution=inp["resolution"], seed=inp["seed"],
                        fields=list(fields))
    from .io import read
    return read(inp["path"].format(tid=int(tid)), fields=list(fields))


def write_record(path, obj) -> None:
    """Write a sweep record atomically; NaN metrics stay NaN (read back by json.loads)."""
    from .io._common import write_json
    write_json(path, obj, nonfinite="allow")


def run_reference(cfg: Mapping, tid: int, out_exr, out_json, *, progress=print) -> dict:
    """Render and write the converged reference of one timestep (EXR + JSON record)."""
    from .converge import converged_reference
    from .io.images import write_exr
    scene = base_scene(cfg)
    ts = load_timestep(cfg, tid, scene.fields)
    r = cfg["reference"]
    t = time.perf_counter()
    ref = converged_reference(scene, ts, step=r["step"], supersample=r["supersample"],
                              epsilon=r["epsilon"], max_refinements=r["max_refinements"],
                              progress=progress)
    Path(out_exr).parent.mkdir(parents=True, exist_ok=True)
    write_exr(ref, out_exr,
              metadata={"volpipe:reference": "converged", "volpipe:converged": str(ref.converged)})
    rec = {"timestep": int(tid), "wall_s": time.perf_counter() - t, **ref.summary()}
    write_record(out_json, rec)
    return rec


def _read_reference(path) -> np.ndarray:
    from .io.images import read_image
    px, _ = read_image(path)
    return px[..., :4].astype(np.float32)


def _downsample(rgba: np.ndarray, size: int) -> np.ndarray:
    h, w = rgba.shape[:2]
    k = w // size
    return rgba.reshape(h // k, k, w // k, k, 4).mean(axis=(1, 3), dtype=np.float64).astype(np.float32)


def _score(ref: np.ndarray, img: np.ndarray, background) -> dict:
    from .metrics import compare
    if img.shape[:2] != ref.shape[:2]:
        ref = _downsample(ref, img.shape[1])
    m = compare(ref, img, space="linear", background=tuple(background))
    return {k: m[k] for k in METRICS}


def _timed(fn, repeats: int, warmup: int):
    """``(last result, [seconds] of the timed calls, first call's result)``."""
    first = fn()
    for _ in range(warmup - 1):
        fn()
    times, res = [], first
    for _ in range(repeats):
        t = time.perf_counter()
        res = fn()
        times.append(time.perf_counter() - t)
    return res, times, first


def run_point(cfg: Mapping, point_id: str, tid: int, ref_exr, out_json) -> dict:
    """Time and score one volpipe point; writes and returns its record."""
    from .render import render
    pts = {p["id"]: p for p in points(cfg)}
    if point_id not in pts:
        raise SweepError(f"sweep point {point_id!r} is not in the sweep; it has {sorted(pts)}")
    p = pts[point_id]
    scene = point_scene(cfg, p)
    ts = load_timestep(cfg, tid, scene.fields)
    t = time.perf_counter()
    res, times, first = _timed(lambda: render(scene, ts), cfg["repeats"], cfg["warmup"])
    wall = time.perf_counter() - t
    rec = {"kind": "volpipe", "id": point_id, "timestep": int(tid), "label": "volpipe",
           **{n: p["settings"].get(n) for n in SETTINGS},
           "step_used": scene.render["step"], "precision_used": scene.render["precision"],
           "image_size_used": scene.image["width"], "supersample_used": scene.image["supersample"],
           "time_ms": float(np.median(times) * 1e3), "time_ms_all": [x * 1e3 for x in times],
           "kernel_ms_median": None, "compile_s": first.stats["compile_s"],
           "samples": int(res.stats["samples"]), "rays": int(res.stats["rays"]),
           "wall_s": wall, "scene_hash": scene.hash(), "notes": []}
    rec.update(_score(_read_reference(ref_exr), res.rgba, scene.image["background"][:3]))
    write_record(out_json, rec)
    return rec


def run_peer(cfg: Mapping, peer_id: str, tid: int, ref_exr, out_json) -> dict:
    """Time and score one peer render (VTK through pyvista, or yt)."""
    pmap = {p["id"]: p for p in peers(cfg)}
    if peer_id not in pmap:
        raise SweepError(f"sweep peer {peer_id!r} is not in the sweep; it has {sorted(pmap)}")
    p = pmap[peer_id]
    scene = base_scene(cfg)
    rec = {"kind": p["kind"], "id": peer_id, "timestep": int(tid), **{n: None for n in SETTINGS},
           "image_size_used": scene.image["width"], "samples": None, "compile_s": None}
    t = time.perf_counter()
    if p["kind"] == "vtk":
        from .reference import reference_render
        sc = scene.with_overrides({"render.step": p["step"]})
        ts = load_timestep(cfg, tid, sc.fields)
        r = reference_render(sc, ts, mapper=p["mapper"], repeats=cfg["repeats"])
        rgba = np.asarray(r.rgba, dtype=np.float32)
        rec.update({"label": f"VTK {p['mapper']}", "step": p["step"], "step_used": p["step"],
                    "time_ms": r.metadata["render_ms_median"], "time_ms_all": r.metadata["render_ms"],
                    "first_render_ms": r.metadata["first_render_ms"],
                    "notes": list(r.metadata.get("notes", [])) + [
                        "8-bit RGBA read-back (steps of 1/255 in linear light)"]
                    + (["15-bit fixed-point scalars, 4x4x4 min/max space leaping"]
                       if p["mapper"] == "fixed_point" else
                       ["float32 textures; OpenGL through EGL (Mesa llvmpipe when no GPU)"]),
                    "vtk_version": r.metadata.get("vtk_version")})
    else:
        from .peers.ytrender import available, yt_render
        if not available():
            raise SweepError("yt peer: yt is not installed (pip install yt), or set "
                             "peers.yt.enabled: false")
        ts = load_timestep(cfg, tid, scene.fields)
        r = yt_render(scene, ts, num_samples=p["num_samples"], repeats=cfg["repeats"],
                      warmup=cfg["warmup"], threads=cfg["threads"])
        rgba = r["rgba"]
        rec.update({"label": "yt", "num_samples": p["num_samples"], "time_ms": r["render_ms_median"],
                    "time_ms_all": r["render_ms"], "first_render_ms": r["first_render_ms"],
                    "setup_s": r["setup_s"], "notes": r["notes"], "yt_version": r["yt_version"]})
    rec["wall_s"] = time.perf_counter() - t
    rec.update(_score(_read_reference(ref_exr), rgba, scene.image["background"]))
    write_record(out_json, rec)
    return rec


# --------------------------------------------------------------------------- analysis
def pareto_front(rows, *, metric: str = "delta_e2000_p95", time_key: str = "time_ms") -> list:
    """Rows not dominated in (time, error): sorted by time, each with a lower error than all
    faster ones (lower by more than 1e-6 relative: float32/float64 twins tie)."""
    out, best = [], math.inf
    for r in sorted(rows, key=lambda r: (r[time_key], r[metric])):
        if r[metric] < best * (1.0 - 1e-6):
            out.append(r)
            best = r[metric]
    return out


def recommend(rows, *, metric: str = "delta_e2000_p95", threshold: float = 1.0) -> dict | None:
    """The cheapest volpipe row whose ``metric`` is at most ``threshold`` (None if none).

    Only rows at the scene's own image size count (``image_size`` unset): a smaller image is
    scored against the reference box-filtered to its size, a different question.
    """
    ok = [r for r in rows if r["kind"] == "volpipe" and r.get("image_size") in (None, "")
          and r[metric] <= threshold]
    return min(ok, key=lambda r: r["time_ms"]) if ok else None


def fit_order(steps, errors) -> tuple[float, float]:
    """Least-squares ``error ≈ C · step^p`` in log–log: returns ``(p, C)``."""
    s, e = np.asarray(steps, float), np.asarray(errors, float)
    ok = (s > 0) & (e > 0)
    if ok.sum() < 2:
        return math.nan, math.nan
    p, c = np.polyfit(np.log(s[ok]), np.log(e[ok]), 1)
    return float(p), float(math.exp(c))


_COLUMNS = ["kind", "label", "id", "timestep", "step", "image_size", "supersample",
            "interpolation", "precision", "early_termination", "empty_space_skipping", "jitter",
            "num_samples", "time_ms", "compile_s", "samples", *METRICS, "notes"]


def _one_at_a_time(rows, name, allow=()):
    """Volpipe rows that set ``name`` and nothing else but ``allow`` (others at the scene's)."""
    return [r for r in rows if r["kind"] == "volpipe" and r.get(name) is not None
            and all(r.get(n) is None for n in SETTINGS if n != name and n not in allow)]


def collect(cfg: Mapping, records, out_dir) -> dict:
    """CSV, Markdown table, plots and the recommendation from the point/peer records.

    Writes ``results.csv``, ``table.md``, ``pareto.png``, ``error_vs_step.png``,
    ``error_vs_size.png`` (when the sweep varies the image size) and ``summary.json``
    (recommendation, fitted orders, Pareto ids) into ``out_dir``.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rows = [json.loads(Path(p).read_text()) if not isinstance(p, dict) else p for p in records]
    metric, thr = cfg["metric"], cfg["threshold"]
    # CSV
    from .io._common import atomic_path, atomic_write_text
    with atomic_path(out / "results.csv") as tmp, open(tmp, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=_COLUMNS, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({**r, "notes": "; ".join(r.get("notes") or [])})

    vp = [r for r in rows if r["kind"] == "volpipe"]
    full = [r for r in vp if r.get("image_size") is None]  # at the reference's image size
    front = pareto_front(full, metric=metric)
    rec = recommend(rows, metric=metric, threshold=thr)
    step_rows = _one_at_a_time(rows, "step", ("precision",))
    orders, local = {}, {}
    for prec in sorted({r.get("precision_used") for r in step_rows}):
        rr = sorted([r for r in step_rows if r.get("precision_used") == prec],
                    key=lambda r: -r["step"])
        orders[prec] = {m: fit_order([r["step"] for r in rr], [r[m] for r in rr])[0]
                        for m in ("delta_e2000_p95", "rmse")}
        # order between successive steps: where the error stops falling, a floor (pixel
        # sampling, the reference's own error) has taken over from the step
        local[prec] = [{"steps": [a["step"], b["step"]],
                        "order": math.log(a[metric] / b[metric]) / math.log(a["step"] / b["step"])}
                       for a, b in zip(rr, rr[1:]) if a[metric] > 0 and b[metric] > 0]
    # plots (volpipe/report/sweep_plots.py)
    from .report.sweep_plots import plot_error_vs_size, plot_error_vs_step, plot_pareto
    plot_pareto(out / "pareto.png", rows, full, front, rec, metric=metric, threshold=thr,
                title=f"sweep {cfg['name']}: time against error")
    plot_error_vs_step(out / "error_vs_step.png", rows, step_rows, orders, metric=metric)
    size_rows = sorted(_one_at_a_time(rows, "image_size"), key=lambda r: r["image_size"])
    if size_rows:
        plot_error_vs_size(out / "error_vs_size.png", size_rows, metric=metric)
    # table
    lines = ["| renderer | settings | time ms | samples | ΔE00 mean | ΔE00 p95 | RMSE | FLIP |",
             "|---|---|---:|---:|---:|---:|---:|---:|"]
    for r in sorted(rows, key=lambda r: (r["kind"] != "volpipe", r["label"], r["time_ms"])):
        sett = r["id"] + (" **(Pareto)**" if r in front else "") + (" **(recommended)**" if r is rec else "")
        lines.append(f"| {r['label']} | {sett} | {r['time_ms']:.1f} | "
                     f"{r['samples'] if r.get('samples') is not None else '–'} | "
                     f"{r['delta_e2000_mean']:.3f} | {r['delta_e2000_p95']:.3f} | "
                     f"{r['rmse']:.2e} | {r['flip_mean']:.4f} |")
    atomic_write_text(out / "table.md", "\n".join(lines))
    summary = {"name": cfg["name"], "metric": metric, "threshold": thr,
               "recommended": None if rec is None else {
                   "id": rec["id"], "time_ms": rec["time_ms"], metric: rec[metric],
                   "overrides": {k: v for k, v in _overrides(
                       {n: rec[n] for n in SETTINGS if rec.get(n) is not None}).items()}},
               "pareto": [r["id"] for r in front], "convergence_order": orders,
               "local_order": local,
               "points": len(vp), "peers": len(rows) - len(vp)}
    write_record(out / "summary.json", summary)
    return summary
