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

import copy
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

__all__ = ["SweepError", "load_sweep", "scene_names", "select_scene", "points", "peers",
           "base_scene", "point_scene", "load_timestep", "run_reference", "run_point",
           "run_peer", "collect", "collect_scenes", "recommend", "cheapest", "pareto_front",
           "fit_order", "local_orders", "renderer_group", "SETTINGS", "MODE_KEYS", "SCHEMA_PATH"]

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
    """The sweep JSON schema (``volpipe/schemas/sweep.schema.json``, parsed once).

    Returns
    -------
    dict
    """
    return configkit.load_schema("sweep")


def load_sweep(config, *, source: str | None = None, scene: str | None = None) -> dict:
    """Validate a sweep config (mapping or YAML path) and fill its defaults.

    A config with ``scenes`` validates every scene; with ``scene`` (one of its names) it
    returns that scene's sweep (:func:`select_scene`), otherwise the whole config, whose
    :func:`scene_names` the workflow iterates over.

    Parameters
    ----------
    config : Mapping or str or os.PathLike
        The config, or a YAML file holding it.
    source : str, optional
        Names a mapping in errors (a path names itself).
    scene : str, optional
        For a multi-scene sweep: the scene whose one-scene sweep is returned.

    Returns
    -------
    dict
        The config with every default filled in (and ``_source``).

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
    # a scene's own peer keys and overrides are as given: they update the sweep's
    # (select_scene), so the schema's defaults must not stand in for keys left out
    for name, spec in (config.get("scenes") or {}).items():
        cfg["scenes"][name]["peers"] = copy.deepcopy(spec.get("peers") or {})
        cfg["scenes"][name]["overrides"] = copy.deepcopy(spec.get("overrides") or {})
    cfg["_source"] = source
    if "scenes" in cfg:
        if "scene" in cfg:
            raise SweepError(f"{where}sweep keys 'scene' and 'scenes': give one of them")
        for name in cfg["scenes"]:
            _check_scene(select_scene(cfg, name), where)
        return select_scene(cfg, scene) if scene is not None else cfg
    if scene is not None:
        raise SweepError(f"{where}--scene {scene!r}: the sweep has one scene (no 'scenes' key)")
    _check_scene(cfg, where)
    return cfg


def scene_names(cfg: Mapping) -> list[str]:
    """The names of a multi-scene sweep's scenes.

    Parameters
    ----------
    cfg : Mapping
        A loaded sweep (:func:`load_sweep`).

    Returns
    -------
    list of str
        In config order; ``[]`` for a one-scene sweep.
    """
    return list(cfg.get("scenes") or [])


def select_scene(cfg: Mapping, name: str) -> dict:
    """The one-scene sweep of scene ``name`` of a multi-scene sweep: its ``scene``, the
    sweep's overrides updated with its own, its peer keys over the sweep's; its outputs go
    under ``<out_dir>/<name of the sweep>/<scene name>``.

    Parameters
    ----------
    cfg : Mapping
        A loaded multi-scene sweep.
    name : str
        One of :func:`scene_names`.

    Returns
    -------
    dict
        A one-scene sweep (with ``scene_id`` = ``name``).

    Raises
    ------
    SweepError
        ``name`` is not one of the sweep's scenes.
    """
    if name not in (cfg.get("scenes") or {}):
        raise SweepError(f"{cfg.get('_source') or 'sweep'}: --scene {name!r} is not one of the "
                         f"sweep's scenes {scene_names(cfg)}")
    spec = cfg["scenes"][name]
    out = {k: copy.deepcopy(v) for k, v in cfg.items() if k != "scenes"}
    out["scene"] = copy.deepcopy(spec["scene"])
    out["overrides"] = {**out.get("overrides", {}), **spec.get("overrides", {})}
    for kind, keys in spec.get("peers", {}).items():
        out["peers"][kind] = {**out["peers"][kind], **keys}
    out["scene_id"] = name
    return out


def _check_scene(cfg: Mapping, where: str) -> None:
    """Checks of one scene's sweep that need the scene: it and the overrides make a valid
    scene, image sizes divide its edge, every point's settings make a valid scene."""
    scene = base_scene(cfg)  # the scene and the overrides must make a valid scene
    ref_w = scene.image["width"]
    for b, block in enumerate(cfg["grid"]):
        for size in block.get("image_size", []):
            if ref_w % size or scene.image["height"] != ref_w:
                raise SweepError(f"{where}grid[{b}].image_size: got {size}, expected a divisor "
                                 f"of the reference's square image edge {ref_w} (scene "
                                 f"image {ref_w}x{scene.image['height']})")
    for p in points(cfg):  # dotted grid keys must be scene keys with allowed values
        try:
            point_scene(cfg, p)
        except SweepError as exc:
            raise SweepError(f"{where}sweep point {p['id']!r}: {exc}") from None
    if cfg["input"]["kind"] == "file" and not cfg["input"]["path"]:
        raise SweepError(f"{where}input.path: missing, expected a path template with {{tid}} "
                         "for input.kind file")


def base_scene(cfg: Mapping):
    """The sweep's scene after ``overrides``.

    Parameters
    ----------
    cfg : Mapping
        A loaded one-scene sweep.

    Returns
    -------
    Scene

    Raises
    ------
    SweepError
        A multi-scene sweep, or a scene (file or mapping) that is missing or invalid.
    """
    from .scene import Scene, SceneError
    where = f"{cfg.get('_source')}: " if cfg.get("_source") else ""
    if "scene" not in cfg:
        raise SweepError(f"{where}the sweep has several scenes {scene_names(cfg)}; choose one "
                         "(--scene NAME, volpipe.sweep.select_scene)")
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
    """The sweep's volpipe points: ``{"id", "settings"}`` in config order, duplicates once.

    Settings are the names of :data:`SETTINGS` and dotted scene keys; a dotted key's part of
    the id is its last component and the value (``integration-preintegrated``).

    Parameters
    ----------
    cfg : Mapping
        A loaded sweep; each ``grid`` block is a product of its settings' values.

    Returns
    -------
    list of dict
        ``{"id": "ffloat32_s0.5", "settings": {name: value}}``; the id joins each setting's
        abbreviation and value, sorted by setting name.
    """
    out, seen = [], set()
    for block in cfg["grid"]:
        names = [n for n in SETTINGS if n in block] + sorted(n for n in block if "." in n)
        for combo in itertools.product(*(block[n] for n in names)):
            settings = dict(zip(names, combo))
            pid = "_".join(f"{_ABBR[n]}{_fmt(v)}" if n in _ABBR else
                           f"{n.rsplit('.', 1)[1]}-{_fmt(v)}" for n, v in sorted(settings.items()))
            if pid not in seen:
                seen.add(pid)
                out.append({"id": pid, "settings": settings})
    return out


def peers(cfg: Mapping) -> list[dict]:
    """The peer renders the sweep asks for.

    Parameters
    ----------
    cfg : Mapping
        A loaded sweep (its ``peers``).

    Returns
    -------
    list of dict
        ``{"id": "vtk-<mapper>-s<step>", "kind": "vtk", "mapper", "step"}`` per VTK mapper
        and step (voxels), then ``{"id": "yt-n<n>", "kind": "yt", "num_samples"}``.
    """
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
            ov[SETTINGS.get(n, n)] = v
    return ov


def point_scene(cfg: Mapping, point: Mapping):
    """The scene of one point (the base scene with the point's settings).

    Parameters
    ----------
    cfg, point : Mapping, Mapping
        The sweep, as for :func:`base_scene`, and one of :func:`points` (its ``settings``).

    Returns
    -------
    Scene
        :func:`base_scene` with the point's settings as overrides.

    Raises
    ------
    SweepError
        The settings do not make a valid scene.
    """
    from .scene import SceneError
    try:
        return base_scene(cfg).with_overrides(_overrides(point["settings"]))
    except SceneError as exc:
        raise SweepError(str(exc)) from None


def load_timestep(cfg: Mapping, tid: int, fields):
    """The timestep ``tid`` with only ``fields`` (synthetic or read from ``input.path``).

    Parameters
    ----------
    cfg : Mapping
        A loaded sweep (its ``input``: synthetic, cached under ``out_dir`` when
        ``input.cache``, or a file path template with ``{tid}``).
    tid : int
        Timestep id.
    fields : iterable of str
        Field names.

    Returns
    -------
    Timestep
    """
    inp = cfg["input"]
    if inp["kind"] == "synthetic":
        if inp.get("cache"):
            return _cached_synthetic(cfg, int(tid), list(fields))
        from .synth import generate
        return generate(inp["run"], int(tid), resolution=inp["resolution"], seed=inp["seed"],
                        fields=list(fields))
    from .io import read
    return read(inp["path"].format(tid=int(tid)), fields=list(fields))


#: Scene keys that select the integrator (issue 16) and their defaults: rows are grouped by
#: them (convergence order per mode, one Pareto front and table row per integration).
MODE_KEYS = {"integration": ("render.integration", "post"), "step_mode": ("render.step_mode", "fixed")}


def _modes(scene) -> dict:
    return {n: scene.render.get(key.split(".", 1)[1], default)
            for n, (key, default) in MODE_KEYS.items()}


def _cached_synthetic(cfg: Mapping, tid: int, fields: list):
    """The synthetic timestep through a cache of one ``.npy`` per field under
    ``<out_dir>/<name>/_input/`` (generating a 300³ field takes seconds, every job needs it)."""
    from .io._common import atomic_path
    from .synth import UNITS, contest_grid, generate
    from .volume import Timestep, Volume
    inp = cfg["input"]
    d = Path(cfg["out_dir"]) / cfg["name"] / "_input"
    d.mkdir(parents=True, exist_ok=True)
    stem = f"{inp['run']}_t{tid}_n{inp['resolution']}_seed{inp['seed']}"
    missing = [f for f in fields if not (d / f"{stem}_{f}.npy").exists()]
    if missing:
        ts = generate(inp["run"], tid, resolution=inp["resolution"], seed=inp["seed"],
                      fields=missing)
        for f in missing:
            with atomic_path(d / f"{stem}_{f}.npy", keep_suffix=True) as tmp:
                np.save(tmp, ts[f].data)
    grid = contest_grid(inp["resolution"])
    vols = {f: Volume(np.load(d / f"{stem}_{f}.npy"), grid, name=f, units=UNITS[f])
            for f in fields}
    return Timestep(vols, run=inp["run"], timestep=tid)


def write_record(path, obj) -> None:
    """Write a sweep record atomically; NaN metrics stay NaN (read back by json.loads).

    Parameters
    ----------
    path : str or os.PathLike
        The JSON file.
    obj : dict
        The record (NumPy values converted).
    """
    from .io._common import write_json
    write_json(path, obj, nonfinite="allow")


def run_reference(cfg: Mapping, tid: int, out_exr, out_json, *, progress=print) -> dict:
    """Render and write the converged reference of one timestep (EXR + JSON record).

    Parameters
    ----------
    cfg : Mapping
        A loaded one-scene sweep (its ``reference`` settings).
    tid : int
        Timestep id.
    out_exr : str or os.PathLike
        The reference image: linear premultiplied RGBA EXR (its folder is created).
    out_json : str or os.PathLike
        The record.
    progress : callable or None, default print
        Called with a line per refinement.

    Returns
    -------
    dict
        The record: ``timestep``, ``wall_s``, ``started_unix``, ``finished_unix`` and
        :meth:`volpipe.converge.ConvergedReference.summary`.
    """
    from .converge import converged_reference
    from .io.images import write_exr
    scene = base_scene(cfg)
    ts = load_timestep(cfg, tid, scene.fields)
    r = cfg["reference"]
    started = time.time()
    t = time.perf_counter()
    ref = converged_reference(scene, ts, step=r["step"], supersample=r["supersample"],
                              epsilon=r["epsilon"], max_refinements=r["max_refinements"],
                              progress=progress)
    Path(out_exr).parent.mkdir(parents=True, exist_ok=True)
    write_exr(ref, out_exr,
              metadata={"volpipe:reference": "converged", "volpipe:converged": str(ref.converged)})
    rec = {"timestep": int(tid), "wall_s": time.perf_counter() - t, "started_unix": started,
           "finished_unix": time.time(), **ref.summary()}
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


def _by_id(items, item_id: str, what: str) -> dict:
    """The point or peer (``what``) of ``items`` whose ``id`` is ``item_id``."""
    found = {p["id"]: p for p in items}
    if item_id not in found:
        raise SweepError(f"sweep {what} {item_id!r} is not in the sweep; it has {sorted(found)}")
    return found[item_id]


def _scored(rec: dict, ref_exr, rgba: np.ndarray, background, started: float, out_json) -> dict:
    """``rec`` with the errors of ``rgba`` against the reference in ``ref_exr`` and the
    job's start and end times, written to ``out_json``."""
    rec.update(_score(_read_reference(ref_exr), rgba, background))
    rec.update(started_unix=started, finished_unix=time.time())
    write_record(out_json, rec)
    return rec


def run_point(cfg: Mapping, point_id: str, tid: int, ref_exr, out_json) -> dict:
    """Time and score one volpipe point; writes and returns its record.

    Parameters
    ----------
    cfg : Mapping
        A loaded one-scene sweep (``repeats``, ``warmup``).
    point_id : str
        One of :func:`points`' ids.
    tid : int
        Timestep id.
    ref_exr : str or os.PathLike
        The converged reference of that timestep (:func:`run_reference`).
    out_json : str or os.PathLike
        The record.

    Returns
    -------
    dict
        Settings asked for and used, ``time_ms`` (median of the timed renders),
        ``time_ms_all``, ``kernel_ms_median``, ``compile_s``, ``samples``, ``rays``,
        ``wall_s`` (seconds), ``scene_hash``, the metrics against the reference (linear RGB
        over the background) and ``started_unix`` / ``finished_unix``.

    Raises
    ------
    SweepError
        ``point_id`` is not in the sweep.
    """
    from .render import render
    p = _by_id(points(cfg), point_id, "point")
    started = time.time()
    scene = point_scene(cfg, p)
    ts = load_timestep(cfg, tid, scene.fields)
    t = time.perf_counter()
    res, times, first = _timed(lambda: render(scene, ts), cfg["repeats"], cfg["warmup"])
    wall = time.perf_counter() - t
    rec = {"kind": "volpipe", "id": point_id, "timestep": int(tid), "label": "volpipe",
           **{n: p["settings"].get(n) for n in SETTINGS}, "settings": dict(p["settings"]),
           **_modes(scene), "step_used": scene.render["step"], "precision_used": scene.render["precision"],
           "image_size_used": scene.image["width"], "supersample_used": scene.image["supersample"],
           "time_ms": float(np.median(times) * 1e3), "time_ms_all": [x * 1e3 for x in times],
           "kernel_ms_median": None, "compile_s": first.stats["compile_s"],
           "samples": int(res.stats["samples"]), "rays": int(res.stats["rays"]),
           "wall_s": wall, "scene_hash": scene.hash(), "notes": []}
    return _scored(rec, ref_exr, res.rgba, scene.image["background"][:3], started, out_json)


def run_peer(cfg: Mapping, peer_id: str, tid: int, ref_exr, out_json) -> dict:
    """Time and score one peer render (VTK through pyvista, or yt); writes and returns its
    record.

    Parameters
    ----------
    cfg : Mapping
        A loaded one-scene sweep.
    peer_id : str
        One of :func:`peers`' ids.
    tid : int
        Timestep id.
    ref_exr : str or os.PathLike
        The converged reference of that timestep.
    out_json : str or os.PathLike
        The record.

    Returns
    -------
    dict
        As :func:`run_point`'s, with the peer's ``label``, its timings (``time_ms`` the
        median, ``first_render_ms``), version and ``notes`` on what it cannot match.

    Raises
    ------
    SweepError
        ``peer_id`` is not in the sweep, or yt is not installed.
    """
    p = _by_id(peers(cfg), peer_id, "peer")
    started = time.time()
    scene = base_scene(cfg)
    rec = {"kind": p["kind"], "id": peer_id, "timestep": int(tid), **{n: None for n in SETTINGS},
           "image_size_used": scene.image["width"], "samples": None, "compile_s": None}
    t = time.perf_counter()
    if p["kind"] == "vtk":
        from .peers.vtkrender import vtk_render
        sc = scene.with_overrides({"render.step": p["step"]})
        ts = load_timestep(cfg, tid, sc.fields)
        r = vtk_render(sc, ts, mapper=p["mapper"], repeats=cfg["repeats"])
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
    return _scored(rec, ref_exr, rgba, scene.image["background"], started, out_json)


# --------------------------------------------------------------------------- analysis
def pareto_front(rows, *, metric: str = "delta_e2000_p95", time_key: str = "time_ms") -> list:
    """Rows not dominated in (time, error).

    Parameters
    ----------
    rows : iterable of dict
        Records with ``time_key`` and ``metric``.
    metric : str, default "delta_e2000_p95"
        The error.
    time_key : str, default "time_ms"
        The cost.

    Returns
    -------
    list of dict
        Sorted by time, each with a lower error than all faster ones (lower by more than
        1e-6 relative: float32/float64 twins tie).
    """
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

    Parameters
    ----------
    rows : iterable of dict
        Point and peer records.
    metric : str, default "delta_e2000_p95"
    threshold : float, default 1.0
        Largest acceptable ``metric``.

    Returns
    -------
    dict or None
        The fastest such record (``time_ms``).
    """
    ok = [r for r in rows if r["kind"] == "volpipe" and r.get("image_size") in (None, "")
          and r[metric] <= threshold]
    return min(ok, key=lambda r: r["time_ms"]) if ok else None


def renderer_group(row) -> str:
    """The row's renderer for the cheapest-time table.

    Parameters
    ----------
    row : dict
        A point or peer record.

    Returns
    -------
    str
        ``volpipe <integration>`` (``volpipe post``), or the peer's label (``VTK gpu``,
        ``yt``).
    """
    if row["kind"] == "volpipe":
        return f"volpipe {row.get('integration') or MODE_KEYS['integration'][1]}"
    return row["label"]


def cheapest(rows, *, metric: str = "delta_e2000_p95", thresholds=(1.0, 0.5)) -> dict:
    """Cheapest row per renderer group and threshold: ``{group: {threshold: row | None}}``.

    volpipe rows count only at the scene's own image size (as :func:`recommend`); a group
    with no row under a threshold gets ``None`` there. Groups are those of
    :func:`renderer_group`, in order of first appearance.

    Parameters
    ----------
    rows : iterable of dict
        Point and peer records.
    metric : str, default "delta_e2000_p95"
    thresholds : iterable of float, default (1.0, 0.5)

    Returns
    -------
    dict
        ``{group: {threshold (float): row or None}}``.
    """
    out: dict = {}
    for r in rows:
        if r["kind"] == "volpipe" and r.get("image_size") not in (None, ""):
            continue
        g = out.setdefault(renderer_group(r), {float(x): None for x in thresholds})
        for x in g:
            if r[metric] <= x and (g[x] is None or r["time_ms"] < g[x]["time_ms"]):
                g[x] = r
    return out


def fit_order(steps, errors) -> tuple[float, float]:
    """Least-squares fit of ``error ≈ C · step^p`` in log–log.

    Parameters
    ----------
    steps, errors : array_like, shape (n,)
        Steps (voxels) and their errors; pairs with a non-positive value are left out.

    Returns
    -------
    p : float
        The order (NaN with fewer than two usable pairs).
    C : float
        The constant (NaN likewise).
    """
    s, e = np.asarray(steps, float), np.asarray(errors, float)
    ok = (s > 0) & (e > 0)
    if ok.sum() < 2:
        return math.nan, math.nan
    p, c = np.polyfit(np.log(s[ok]), np.log(e[ok]), 1)
    return float(p), float(math.exp(c))


def local_orders(steps, errors) -> list[dict]:
    """The order between successive steps, ``log(e_i / e_j) / log(s_i / s_j)``, coarse to
    fine: ``[{"steps": [s_i, s_j], "order": p}]`` (pairs with a non-positive error skipped).

    Where it falls towards 0 a floor (pixel sampling, the reference's own error) has taken
    over from the step; an error ``C s^p`` gives ``p`` for every pair.

    Parameters
    ----------
    steps, errors : array_like, shape (n,)
        Steps (voxels) and their errors, any order.

    Returns
    -------
    list of dict
    """
    pairs = sorted(zip(map(float, steps), map(float, errors)), key=lambda x: -x[0])
    return [{"steps": [a, b], "order": math.log(ea / eb) / math.log(a / b)}
            for (a, ea), (b, eb) in zip(pairs, pairs[1:]) if ea > 0 and eb > 0 and a != b]


_COLUMNS = ["kind", "label", "id", "timestep", "step", "image_size", "supersample",
            "interpolation", "precision", "early_termination", "empty_space_skipping", "jitter",
            "integration", "step_mode",
            "num_samples", "time_ms", "compile_s", "samples", *METRICS, "notes"]


def _one_at_a_time(rows, name, allow=()):
    """Volpipe rows that set ``name`` and nothing else but ``allow`` (others at the scene's)."""
    return [r for r in rows if r["kind"] == "volpipe" and r.get(name) is not None
            and all(r.get(n) is None for n in SETTINGS if n != name and n not in allow)]


def _mode_label(integration, step_mode, precision) -> str:
    """``float32`` for the default integrator (the keys of earlier summaries), else
    ``preintegrated adaptive float32`` and the like."""
    if (integration, step_mode) == tuple(d for _, d in MODE_KEYS.values()):
        return precision
    return f"{integration} {step_mode} {precision}"


def _step_series(rows) -> dict:
    """Rows that vary only the step (and precision and the integrator keys), per
    ``_mode_label``, sorted coarse to fine; labels with fewer than two steps are left out."""
    allowed = {key for key, _ in MODE_KEYS.values()}
    rows = [r for r in _one_at_a_time(rows, "step", ("precision",))
            if all(k in allowed for k in (r.get("settings") or {}) if "." in k)]
    out: dict = {}
    for r in rows:
        lab = _mode_label(r.get("integration") or MODE_KEYS["integration"][1],
                          r.get("step_mode") or MODE_KEYS["step_mode"][1], r.get("precision_used"))
        out.setdefault(lab, []).append(r)
    # one step is no series (no order): a float64 twin at a single step, say
    return {k: sorted(v, key=lambda r: -r["step"]) for k, v in sorted(out.items())
            if len({r["step"] for r in v}) >= 2}


def _wall(rows, references) -> dict:
    """The sweep's time: ``span_s`` from the first job's start to the last one's end (what
    the run took, waits between jobs included) and ``jobs_s``, the sum of the jobs' own."""
    recs = [r for r in [*rows, *references] if r.get("started_unix") is not None]
    if not recs:
        return {"span_s": None, "jobs_s": None, "jobs": 0}
    first, last = min(r["started_unix"] for r in recs), max(r["finished_unix"] for r in recs)
    return {"span_s": last - first, "jobs_s": float(sum(r["wall_s"] for r in recs)),
            "jobs": len(recs), "first_start_unix": first, "last_end_unix": last}


def _reference_summary(refs) -> list[dict]:
    return [{"timestep": r["timestep"], "converged": r["converged"], "epsilon": r["epsilon"],
             "change_delta_e2000_p95": r["change_delta_e2000_p95"],
             # by how much the last refinement missed epsilon (0 when converged)
             "fails_by": max(0.0, r["change_delta_e2000_p95"] - r["epsilon"])
             if not r["converged"] else 0.0,
             "step": r["step"], "supersample": r["supersample"], "wall_s": r.get("wall_s"),
             "levels": [{k: lv.get(k) for k in ("step", "supersample", "render_s",
                                                 "delta_e2000_p95")} for lv in r["levels"]]}
            for r in refs]


def _best(rows) -> dict:
    """The lowest-ΔE00-p95 row per renderer group (full-size volpipe rows only)."""
    out: dict = {}
    for r in rows:
        if r["kind"] == "volpipe" and r.get("image_size") not in (None, ""):
            continue
        g = renderer_group(r)
        if g not in out or r["delta_e2000_p95"] < out[g]["delta_e2000_p95"]:
            out[g] = r
    return out


def _load(records) -> list[dict]:
    return [json.loads(Path(p).read_text()) if not isinstance(p, dict) else p for p in records]


def collect(cfg: Mapping, records, out_dir, *, references=()) -> dict:
    """CSV, Markdown table, plots and the recommendation from the point/peer records.

    Writes ``results.csv``, ``table.md``, ``pareto.png`` (time against ΔE00 p95 and FLIP,
    :func:`volpipe.report.trade.trade_plot`), ``error_vs_step.png``, ``error_vs_size.png``
    (when the sweep varies the image size) and ``summary.json`` (recommendation, fitted and
    local orders per integrator and precision, Pareto ids, the cheapest time per renderer at
    ΔE00 p95 1.0 and 0.5, the references' convergence and the sweep's wall time) into
    ``out_dir``.

    Parameters
    ----------
    cfg : Mapping
        A loaded one-scene sweep (``metric``, ``threshold``, ``name``).
    records : iterable of (str or os.PathLike or dict)
        The point and peer records (JSON files or loaded).
    out_dir : str or os.PathLike
        Created if missing.
    references : iterable of (str or os.PathLike or dict)
        The reference records of :func:`run_reference` (convergence, wall time).

    Returns
    -------
    dict
        What ``summary.json`` holds.
    """
    from .io._common import atomic_path, atomic_write_text
    from .report.sweep_plots import plot_error_vs_size, plot_error_vs_step
    from .report.trade import trade_plot

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rows = _load(records)
    refs = _load(references)
    metric, thr = cfg["metric"], cfg["threshold"]
    # CSV
    with atomic_path(out / "results.csv") as tmp, open(tmp, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=_COLUMNS, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({**r, "notes": "; ".join(r.get("notes") or [])})

    vp = [r for r in rows if r["kind"] == "volpipe"]
    full = [r for r in vp if r.get("image_size") is None]  # at the reference's image size
    front = pareto_front(full, metric=metric)
    rec = recommend(rows, metric=metric, threshold=thr)
    series = _step_series(rows)
    orders = {lab: {m: fit_order([r["step"] for r in rr], [r[m] for r in rr])[0]
                    for m in ("delta_e2000_p95", "rmse")} for lab, rr in series.items()}
    local = {lab: local_orders([r["step"] for r in rr], [r[metric] for r in rr])
             for lab, rr in series.items()}
    title = f"sweep {cfg['name']}" + (f" / {cfg['scene_id']}" if cfg.get("scene_id") else "")
    bad = [r for r in refs if not r["converged"]]
    if bad:  # errors below the reference's own last change are not resolved: say so on it
        title += (f" (reference NOT converged: last change ΔE00 p95 "
                  f"{max(r['change_delta_e2000_p95'] for r in bad):.2f} > ε {bad[0]['epsilon']:g})")
    trade_plot(rows, out / "pareto.png", threshold=thr, metric=metric,
               title=f"{title}: time against error")
    plot_error_vs_step(out / "error_vs_step.png", rows, series, orders, metric=metric)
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
    atomic_write_text(out / "table.md", "\n".join(lines) + "\n")
    summary = {"name": cfg["name"], "metric": metric, "threshold": thr,
               "recommended": None if rec is None else {
                   "id": rec["id"], "time_ms": rec["time_ms"], metric: rec[metric],
                   "overrides": _overrides(rec.get("settings") or
                                           {n: rec[n] for n in SETTINGS if rec.get(n) is not None})},
               "pareto": [r["id"] for r in front], "convergence_order": orders,
               "local_order": local,
               "cheapest": {g: {f"{x:g}": None if r is None else
                                {"id": r["id"], "time_ms": r["time_ms"],
                                 "delta_e2000_p95": r["delta_e2000_p95"]}
                                for x, r in by.items()}
                            for g, by in cheapest(rows, metric="delta_e2000_p95").items()},
               "best": {g: {"id": r["id"], "time_ms": r["time_ms"],
                            "delta_e2000_p95": r["delta_e2000_p95"]}
                        for g, r in _best(rows).items()},
               "reference": _reference_summary(refs), "wall": _wall(rows, refs),
               "points": len(vp), "peers": len(rows) - len(vp)}
    write_record(out / "summary.json", summary)
    return summary


#: Rows of the cheapest-time table, in order (volpipe's integrators, then the peers).
TABLE_GROUPS = ("volpipe post", "volpipe preintegrated", "VTK fixed_point", "VTK gpu", "yt")
TABLE_THRESHOLDS = (1.0, 0.5)


def _cell(summary: dict, group: str, thr: float, scene_cfg: Mapping) -> str:
    hit = (summary.get("cheapest", {}).get(group) or {}).get(f"{thr:g}")
    if hit is not None:
        return f"{hit['time_ms']:.0f} ms (`{hit['id']}`, {hit['delta_e2000_p95']:.2f})"
    best = summary.get("best", {}).get(group)
    if best is not None:
        return f"not reached (best {best['delta_e2000_p95']:.2f} in {best['time_ms']:.0f} ms)"
    if group == "yt" and not scene_cfg["peers"]["yt"]["enabled"]:
        return "not rendered (yt: one field, no shading)"
    if group.startswith("VTK") and not scene_cfg["peers"]["vtk"]["enabled"]:
        return "not rendered (VTK disabled)"
    return "no points"


def collect_scenes(cfg: Mapping, summaries: Mapping, out_dir, *, started_unix=None) -> dict:
    """The multi-scene sweep's ``summary.json`` and ``table.md`` from the scenes' summaries.

    Parameters
    ----------
    cfg : mapping
        The multi-scene sweep (:func:`load_sweep` without ``scene``).
    summaries : mapping
        Scene name → that scene's ``summary.json`` (path or dict), as :func:`collect` wrote.
    out_dir : path-like
    started_unix : float, optional
        When the run began; default the first job's start in the summaries.

    Returns
    -------
    dict
        ``wall_s`` (the run's start, or the first job's if earlier, to the last job's end),
        ``jobs_s``, per scene the cheapest time per
        renderer at ΔE00 p95 1.0 and 0.5 (``cheapest``), volpipe's cheapest time over the best
        peer's (``ratio_to_best_peer``), the local convergence orders per integrator and the
        reference's convergence; ``table`` (the Markdown written to ``table.md``).
    """
    sums = {n: (json.loads(Path(s).read_text()) if not isinstance(s, dict) else s)
            for n, s in summaries.items()}
    walls = [s["wall"] for s in sums.values() if s.get("wall", {}).get("span_s") is not None]
    # from the run's start (or the first job's, if earlier: a resumed run) to the last job's
    # end, so that collecting again later does not add the wait
    starts = [w["first_start_unix"] for w in walls] + \
        ([started_unix] if started_unix is not None else [])
    first = min(starts, default=time.time())
    last = max((w["last_end_unix"] for w in walls), default=time.time())
    scenes = {}
    lines = ["| scene | renderer | cheapest at ΔE00 p95 ≤ 1.0 | cheapest at ΔE00 p95 ≤ 0.5 |",
             "|---|---|---|---|"]
    for name, s in sums.items():
        sc_cfg = select_scene(cfg, name)
        ratio = {}
        for thr in TABLE_THRESHOLDS:
            key = f"{thr:g}"
            vp = [(s["cheapest"].get(g) or {}).get(key) for g in TABLE_GROUPS[:2]]
            pe = [(s["cheapest"].get(g) or {}).get(key) for g in s["cheapest"]
                  if not g.startswith("volpipe")]
            vp, pe = [h for h in vp if h], [h for h in pe if h]
            ratio[key] = (min(h["time_ms"] for h in vp) / min(h["time_ms"] for h in pe)
                          if vp and pe else None)
        scenes[name] = {"cheapest": s["cheapest"], "best": s.get("best", {}),
                        "ratio_to_best_peer": ratio, "local_order": s["local_order"],
                        "convergence_order": s["convergence_order"],
                        "recommended": s["recommended"], "reference": s.get("reference", []),
                        "wall": s.get("wall")}
        for g in TABLE_GROUPS:
            lines.append(f"| {name} | {g} | " + " | ".join(
                _cell(s, g, thr, sc_cfg) for thr in TABLE_THRESHOLDS) + " |")
    table = "\n".join(lines) + "\n"
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    from .io._common import atomic_write_text
    atomic_write_text(out / "table.md", table)
    summary = {"name": cfg["name"], "wall_s": last - first,
               "jobs_s": float(sum(w["jobs_s"] for w in walls)), "scenes": scenes,
               "table": table}
    write_record(out / "summary.json", summary)
    return summary
