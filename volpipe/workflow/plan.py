"""Job planning: which files each stage reads and writes, for a validated config.

Everything here is pure bookkeeping on the config (plus a glob of the input
directory and one file header for sizes), so the Snakefile can ask it for rule
inputs, outputs, params and resources without holding logic itself.

Layout (``D`` = ``data_dir``, ``R`` = ``reports_dir/<name>``, ``L`` = ``logs_dir/<name>``)::

    D/<run>/input/pv_insitu_NxNxN_<id>.vti            synthetic inputs (source: synth)
    D/<run>/store/<variant>/<id>/<field>.npy|.json     volume store (variant: full, ds2-box, crop-…)
    D/<run>/store/<variant>/stats.json                 pooled statistics over the run's timesteps
    R/<scene>/<run>/frames/<id>.png|.exr               renders (orbits: <id>_c<k>.png)
    R/<scene>/<run>/<scene>_<run>.mp4|.gif             animations
    R/<scene>/<run>/<scene>_<run>_sheet.png            contact sheet
    L/<stage>/....log                                  one log per job

Common parameters: ``cfg`` (mapping) is a validated workflow config
(:func:`volpipe.workflow.config.load_config`); ``sname`` (str) a key of its ``scenes``;
``run`` (str) a key of its ``runs`` (with ``sname``, one of :func:`scene_runs`); ``tid``
(int) a timestep id (one of :func:`run_ids`); ``field`` (str) a field name. The functions'
own entries say only what these select.
"""
from __future__ import annotations

import glob
import hashlib
import json
import math
import os
import re
from functools import lru_cache
from pathlib import Path
from typing import Any, Mapping

from .config import ConfigError, read_yaml
from .keyframes import apply_overrides, scene_at

__all__ = ["TIMESTEP_FMT", "stable_hash", "run_ids", "input_path", "input_files",
           "fields_for_run", "store_variant", "store_dir", "store_file", "stats_path",
           "scene_base", "scene_runs", "scene_ids", "scene_cameras", "scene_fields",
           "job_spec", "frame_path", "frame_paths", "sheet_path", "animation_path",
           "stats_percentiles", "grid_points", "mem_mb_convert", "mem_mb_gradients", "mem_mb_render",
           "synth_ids", "gradient_fields", "gradient_fields_for_run", "gradient_stats_path",
           "compare_settings", "compare_ids", "compare_camera", "compare_path", "compare_targets",
           "figure_timestep", "transfer_fields", "figure_paths", "colormap_names", "colormap_path",
           "gradient_cache_path", "report_path"]

TIMESTEP_FMT = "{:05d}"
_DIGITS = re.compile(r"(\d+)(?!.*\d)")


def stable_hash(obj: Any, *, length: int = 16) -> str:
    """SHA-256 of the canonical JSON of ``obj`` (sorted keys, no spaces), truncated.

    Parameters
    ----------
    obj : JSON-like
        The value to hash; what JSON cannot encode is hashed by its ``str``.
    length : int
        Hex digits kept.

    Returns
    -------
    str
        The first ``length`` hex digits; equal objects give equal hashes in every process.
    """
    text = json.dumps(obj, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:length]


# ----------------------------------------------------------------------------- timesteps

def synth_ids(n_timesteps: int) -> list[int]:
    """Timestep ids the synthetic generator writes for ``n_timesteps`` steps.

    Parameters
    ----------
    n_timesteps : int
        Number of timesteps (``runs.<run>.synth.timesteps``).

    Returns
    -------
    list of int
        Ascending ids (:func:`volpipe.synth.timestep_ids`).
    """
    from .. import synth
    return [int(i) for i in synth.timestep_ids(n_timesteps)]


def _select(ids: list[int], sel, *, where: str) -> list[int]:
    """Apply a selection mapping (``ids`` or ``first``/``last``/``stride``/``count``)."""
    ids = sorted(ids)
    sel = sel or {}
    if sel.get("ids") is not None:
        others = [k for k in ("first", "last", "count") if sel.get(k) is not None]
        if others or sel.get("stride", 1) != 1:
            raise ConfigError(f"{where}: got 'ids' together with {others or ['stride']}, "
                              "expected either an id list ('ids') or first/last/stride/count")
        have = set(ids)
        missing = [i for i in sel["ids"] if i not in have]
        if missing:
            shown = ids if len(ids) <= 12 else ids[:6] + ["..."] + ids[-6:]
            raise ConfigError(f"{where}.ids: got timestep id(s) {missing} that are not "
                              f"available, expected ids from {shown}")
        return sorted(sel["ids"])
    first = sel.get("first")
    last = sel.get("last")
    out = [i for i in ids if (first is None or i >= first) and (last is None or i <= last)]
    out = out[::int(sel.get("stride", 1))]
    count = sel.get("count")
    if count is not None and len(out) > count:
        if count == 1:
            out = [out[0]]
        else:
            # Evenly spread, always keeping the first and the last.
            out = [out[round(k * (len(out) - 1) / (count - 1))] for k in range(count)]
    if not out:
        if not ids:
            raise ConfigError(f"{where}: got {dict(sel)}, expected a selection of timesteps, "
                              "but there are none to select from")
        raise ConfigError(f"{where}: got {dict(sel)}, which keeps none of the {len(ids)} "
                          f"available timesteps (ids {ids[0]}..{ids[-1]}), expected a selection "
                          "that keeps at least one")
    return out


def _input_glob(cfg: Mapping, run: str) -> list[tuple[int, str]]:
    rc = cfg["runs"][run]
    pattern = os.path.join(rc["dir"], rc.get("pattern", "pv_insitu_300x300x300_*.vti"))
    found = []
    for path in sorted(glob.glob(pattern)):
        m = _DIGITS.search(Path(path).name.split(".")[0])
        if m:
            found.append((int(m.group(1)), path))
    if not found:
        raise ConfigError(f"runs.{run}: got dir/pattern {pattern!r}, which matches no file, "
                          "expected timestep files like pv_insitu_300x300x300_04566.vti")
    ids = [i for i, _ in found]
    if len(set(ids)) != len(ids):
        dup = sorted({i for i in ids if ids.count(i) > 1})
        raise ConfigError(f"runs.{run}: got dir/pattern {pattern!r}, which matches several "
                          f"files for timestep id(s) {dup}, expected one file per timestep id")
    return found


def run_ids(cfg: Mapping, run: str) -> list[int]:
    """The run's selected timestep ids.

    Parameters
    ----------
    cfg, run : mapping, str
        The config, and the run whose ``select`` applies.

    Returns
    -------
    list of int
        Ascending ids after ``runs.<run>.select``: the synthetic ids, or those of the files
        matching ``dir``/``pattern``.

    Raises
    ------
    ConfigError
        When no file matches, two files share an id, or the selection keeps none.
    """
    rc = cfg["runs"][run]
    if rc["source"] == "synth":
        ids = synth_ids(rc["synth"]["timesteps"])
    else:
        ids = [i for i, _ in _input_glob(cfg, run)]
    return _select(ids, rc.get("select"), where=f"runs.{run}.select")


def _synth_name(cfg: Mapping, run: str, tid: int) -> str:
    n = cfg["runs"][run]["synth"]["resolution"]
    return f"pv_insitu_{n}x{n}x{n}_{TIMESTEP_FMT.format(tid)}.vti"


def input_path(cfg: Mapping, run: str, tid: int) -> str:
    """The input timestep file of ``run`` at id ``tid``.

    Parameters
    ----------
    cfg, run, tid : mapping, str, int
        The config, run and timestep id.

    Returns
    -------
    str
        ``<data_dir>/<run>/input/pv_insitu_NxNxN_<id>.vti`` for a synthetic run (written by
        the ``synth`` stage), else the matching file of ``runs.<run>.dir``.

    Raises
    ------
    ConfigError
        When no input file has that id.
    """
    rc = cfg["runs"][run]
    if rc["source"] == "synth":
        return os.path.join(cfg["data_dir"], run, "input", _synth_name(cfg, run, tid))
    for i, path in _input_glob(cfg, run):
        if i == tid:
            return path
    raise ConfigError(f"runs.{run}: got timestep {tid}, expected one of the run's input "
                      f"timesteps {[i for i, _ in _input_glob(cfg, run)]}")


def input_files(cfg: Mapping, run: str) -> list[str]:
    """Input files of every selected timestep of ``run`` (what ``synth`` writes).

    Parameters
    ----------
    cfg, run : mapping, str
        The config and the run; its ``source`` (synth or files) says where the inputs are.

    Returns
    -------
    list of str
        One path per id of :func:`run_ids`, in that order.
    """
    return [input_path(cfg, run, t) for t in run_ids(cfg, run)]


# ----------------------------------------------------------------------------- scenes

@lru_cache(maxsize=64)
def _scene_file(path: str, mtime: float) -> str:
    from ..scene import absolute_file_paths  # preset / LUT files: against the scene's directory
    d = read_yaml(path, what="scene file")
    return json.dumps(absolute_file_paths(d, os.path.dirname(os.path.abspath(path))))


def scene_base(cfg: Mapping, sname: str) -> dict:
    """The scene file of ``sname`` with the config's global and per-scene ``set`` applied.

    Parameters
    ----------
    cfg, sname : mapping, str
        The config and the scene (``scenes.<sname>.file``, ``set``).

    Returns
    -------
    dict
        The scene dict (before keyframes); preset / LUT paths are absolute, resolved against
        the scene file's directory. The file is parsed once per modification time.
    """
    sc = cfg["scenes"][sname]
    path = sc["file"]
    base = json.loads(_scene_file(path, os.path.getmtime(path) if os.path.exists(path) else 0.0))
    base = apply_overrides(base, cfg.get("render", {}).get("set", {}))
    return apply_overrides(base, sc.get("set", {}))


def scene_fields(cfg: Mapping, sname: str) -> list[str]:
    """The fields scene ``sname`` renders (its ``fields`` key after the overrides).

    Parameters
    ----------
    cfg, sname : mapping, str
        The config and the scene.

    Returns
    -------
    list of str
    """
    return list(scene_base(cfg, sname)["fields"])


def scene_runs(cfg: Mapping, sname: str) -> list[str]:
    """The runs scene ``sname`` renders: its ``runs`` list, else every run of the config.

    Parameters
    ----------
    cfg, sname : mapping, str
        The config and the scene (``scenes.<sname>.runs``).

    Returns
    -------
    list of str
        Keys of ``runs``.
    """
    runs = cfg["scenes"][sname].get("runs")
    return list(runs) if runs else list(cfg["runs"])


def scene_ids(cfg: Mapping, sname: str, run: str) -> list[int]:
    """The timesteps of ``run`` that scene ``sname`` renders (``scenes.<sname>.timesteps``).

    Parameters
    ----------
    cfg, sname, run : mapping, str, str
        The config, the scene and one of its runs (:func:`scene_runs`).

    Returns
    -------
    list of int
        Ascending ids, a subset of :func:`run_ids`.

    Raises
    ------
    ConfigError
        For a selection naming unavailable ids or keeping none.
    """
    return _select(run_ids(cfg, run), cfg["scenes"][sname].get("timesteps"),
                   where=f"scenes.{sname}.timesteps")


def scene_cameras(cfg: Mapping, sname: str) -> int | None:
    """Number of orbit cameras of scene ``sname`` (``scenes.<sname>.orbit.cameras``).

    Parameters
    ----------
    cfg, sname : mapping, str
        The config and the scene whose ``orbit`` is read.

    Returns
    -------
    int or None
        The count, or ``None`` for a scene with one fixed camera.
    """
    n = int((cfg["scenes"][sname].get("orbit") or {}).get("cameras", 0))
    return n if n > 0 else None


def gradient_fields(cfg: Mapping, sname: str) -> list[str]:
    """Fields whose gradient the scene ``sname`` reads, by the renderer's own rule.

    Parameters
    ----------
    cfg, sname : mapping, str
        The config and the scene; its render mode and shading decide.

    Returns
    -------
    list of str
        :func:`volpipe.scene.gradient_fields` of :func:`scene_base`: none for MIP, MinIP and
        average renders.
    """
    from ..scene import gradient_fields as rule
    return rule(scene_base(cfg, sname))


def gradient_fields_for_run(cfg: Mapping, run: str) -> list[str]:
    """Union of :func:`gradient_fields` over the scenes that render ``run``.

    Parameters
    ----------
    cfg, run : mapping, str
        The config and the run the ``gradients`` stage caches for.

    Returns
    -------
    list of str
        Field names in first-seen order (scenes in config order); the ``gradients`` stage
        computes one cache per field.
    """
    out: list[str] = []
    for sname in cfg["scenes"]:
        if run in scene_runs(cfg, sname):
            out += [f for f in gradient_fields(cfg, sname) if f not in out]
    return out


def gradient_stats_path(cfg: Mapping, run: str, tid: int, field: str) -> str:
    """The gradient statistics JSON (``|∇f|`` ranges, 2-D histogram) of one store entry's field.

    Parameters
    ----------
    cfg, run, tid, field : mapping, str, int, str
        The config and the store entry (run, timestep id, field) whose gradient is measured.

    Returns
    -------
    str
        ``<store_dir>/<field>.gradient.json``.
    """
    return store_file(cfg, run, tid, field, "gradient.json")


def fields_for_run(cfg: Mapping, run: str) -> list[str]:
    """Union of the fields of every scene that renders ``run`` (what ``convert`` keeps).

    Parameters
    ----------
    cfg, run : mapping, str
        The config and the run; each scene that renders it adds its fields.

    Returns
    -------
    list of str
        Field names in first-seen order.
    """
    out: list[str] = []
    for sname in cfg["scenes"]:
        if run in scene_runs(cfg, sname):
            for f in scene_fields(cfg, sname):
                if f not in out:
                    out.append(f)
    return out


# ----------------------------------------------------------------------------- store

def store_variant(cfg: Mapping) -> str:
    """Directory name of the volume store for the config's crop and downsampling.

    Parameters
    ----------
    cfg : mapping
        Validated workflow config; reads ``convert.crop``, ``convert.downsample`` and
        ``convert.downsample_method``.

    Returns
    -------
    str
        ``'full'`` without either, else ``'crop-<hash8>'`` and/or ``'ds<k>-<method>'``
        joined by ``_``.
    """
    cv = cfg.get("convert", {})
    parts = []
    if cv.get("crop"):
        parts.append("crop-" + stable_hash(cv["crop"], length=8))
    if cv.get("downsample", 1) > 1:
        parts.append(f"ds{cv['downsample']}-{cv.get('downsample_method', 'stride')}")
    return "_".join(parts) or "full"


def store_dir(cfg: Mapping, run: str, tid: int) -> str:
    """The volume-store entry directory of one timestep.

    Parameters
    ----------
    cfg, run, tid : mapping, str, int
        The config and the entry's run and timestep id.

    Returns
    -------
    str
        ``<data_dir>/<run>/store/<variant>/<id:05d>``.
    """
    return os.path.join(cfg["data_dir"], run, "store", store_variant(cfg), TIMESTEP_FMT.format(tid))


def store_file(cfg: Mapping, run: str, tid: int, field: str, ext: str = "npy") -> str:
    """A file of one store entry: ``<store_dir>/<field>.<ext>``.

    Parameters
    ----------
    cfg, run, tid, field : mapping, str, int, str
        The config and the store entry (run, timestep id, field).
    ext : str
        Suffix without the dot: ``'npy'`` (the array), ``'json'`` (its metadata), ...

    Returns
    -------
    str
    """
    return os.path.join(store_dir(cfg, run, tid), f"{field}.{ext}")


def stats_path(cfg: Mapping, run: str) -> str:
    """The pooled statistics file of ``run`` over its selected timesteps.

    Parameters
    ----------
    cfg, run : mapping, str
        The config and the pooled run.

    Returns
    -------
    str
        ``<data_dir>/<run>/store/<variant>/stats.json``.
    """
    return os.path.join(cfg["data_dir"], run, "store", store_variant(cfg), "stats.json")


def stats_percentiles(cfg: Mapping) -> list[float]:
    """Percentiles ``stats.json`` records: the configured ones plus every ``'global'`` range's.

    Parameters
    ----------
    cfg : mapping
        Validated workflow config (``stats.percentiles``, ``scenes.*.ranges``).

    Returns
    -------
    list of float
        Ascending, without repeats, in percent (0 to 100).
    """
    ps = set(float(p) for p in cfg["stats"]["percentiles"])
    for sc in cfg["scenes"].values():
        for rng in sc.get("ranges", {}).values():
            if rng["mode"] == "global":
                ps.update(float(p) for p in rng.get("percentiles", [0, 100]))
    return sorted(ps)


# ----------------------------------------------------------------------------- render jobs

def job_spec(cfg: Mapping, sname: str, run: str, tid: int, camera: int | None = None) -> dict:
    """Everything one render job needs, as plain JSON data.

    The concrete scene (file + overrides + keyframes at ``tid``) plus the range modes, orbit
    camera and provenance. Its hash is the job's ``params``: editing a scene changes only the
    hashes of that scene's jobs.

    Parameters
    ----------
    cfg, sname, run, tid : mapping, str, str, int
        The config and the job: scene, run and timestep id.
    camera : int, optional
        Orbit camera index (``0 <= camera < cameras``); ``None`` for the scene's own camera.

    Returns
    -------
    dict
        ``config``, ``scene_name``, ``run``, ``timestep``, ``scene`` (the dict at ``tid``),
        ``ranges``, ``orbit`` (``camera``, ``cameras``, ``azimuth_offset`` in degrees, or
        ``None``), ``exr``, ``files`` (SHA-256 of referenced preset / LUT files, when any)
        and ``hash`` (:func:`stable_hash` of the rest).
    """
    sc = cfg["scenes"][sname]
    scene = scene_at(scene_base(cfg, sname), tid, keyframes=sc.get("keyframes"))
    orbit = None
    if camera is not None:
        o = sc["orbit"]
        n = int(o["cameras"])
        span = float(o.get("azimuth_span", 360.0))
        orbit = {"camera": int(camera), "cameras": n,
                 "azimuth_offset": float(o.get("azimuth_start", 0.0)) + span * camera / n}
    ranges = {f: dict(r) for f, r in sc.get("ranges", {}).items()}
    spec = {"config": cfg["name"], "scene_name": sname, "run": run, "timestep": int(tid),
            "scene": scene, "ranges": ranges, "orbit": orbit,
            "exr": bool(cfg.get("render", {}).get("exr", True))}
    files = _file_digests(scene)
    if files:  # an edited preset / LUT file re-renders the scenes that use it
        spec["files"] = files
    spec["hash"] = stable_hash(spec)
    return spec


@lru_cache(maxsize=64)
def _digest(path: str, mtime_ns: int, size: int) -> str:
    import hashlib
    with open(path, "rb") as fh:
        return hashlib.sha256(fh.read()).hexdigest()


def _file_digests(scene: Mapping) -> dict:
    """``{path: sha256}`` of the preset / LUT files a scene dict refers to (missing: "")."""
    from ..scene import referenced_files
    out = {}
    for f in referenced_files(scene):
        try:
            st = os.stat(f)
        except OSError:
            out[f] = ""  # the scene check reports it
            continue
        out[f] = _digest(f, st.st_mtime_ns, st.st_size)
    return out


def _scene_dir(cfg: Mapping, sname: str, run: str) -> str:
    return os.path.join(cfg["reports_dir"], cfg["name"], sname, run)


def frame_path(cfg: Mapping, sname: str, run: str, tid: int, camera: int | None = None,
               ext: str = "png") -> str:
    """The rendered frame of one job.

    Parameters
    ----------
    cfg, sname, run, tid : mapping, str, str, int
        The config and the job (scene, run, timestep id) of the frame.
    camera : int, optional
        Orbit camera index; ``None`` for a fixed camera.
    ext : str
        ``'png'`` or ``'exr'``.

    Returns
    -------
    str
        ``<reports_dir>/<name>/<sname>/<run>/frames/<id:05d>[_c<camera:03d>].<ext>``.
    """
    stem = TIMESTEP_FMT.format(tid) + ("" if camera is None else f"_c{camera:03d}")
    return os.path.join(_scene_dir(cfg, sname, run), "frames", f"{stem}.{ext}")


def frame_paths(cfg: Mapping, sname: str, run: str, *, ext: str = "png",
                first_camera_only: bool = False) -> list[str]:
    """All frames of a scene and run in animation order (timestep, then camera).

    Parameters
    ----------
    cfg, sname, run : mapping, str, str
        The config, scene and run (orbits list every camera).
    ext : str
        ``'png'`` or ``'exr'``.
    first_camera_only : bool
        For an orbit, only camera 0 of each timestep.

    Returns
    -------
    list of str
        :func:`frame_path` of each (timestep, camera).
    """
    n = scene_cameras(cfg, sname)
    cams = [None] if n is None else ([0] if first_camera_only else list(range(n)))
    return [frame_path(cfg, sname, run, t, c, ext) for t in scene_ids(cfg, sname, run) for c in cams]


def animation_path(cfg: Mapping, sname: str, run: str, fmt: str) -> str:
    """The animation of a scene and run.

    Parameters
    ----------
    cfg, sname, run : mapping, str, str
        The config, and the scene and run animated.
    fmt : str
        ``'mp4'`` or ``'gif'``.

    Returns
    -------
    str
        ``<reports_dir>/<name>/<sname>/<run>/<sname>_<run>.<fmt>``.
    """
    return os.path.join(_scene_dir(cfg, sname, run), f"{sname}_{run}.{fmt}")


def sheet_path(cfg: Mapping, sname: str, run: str) -> str:
    """The contact sheet of a scene and run.

    Parameters
    ----------
    cfg, sname, run : mapping, str, str
        The config, and the scene and run whose frames the sheet tiles.

    Returns
    -------
    str
        ``<reports_dir>/<name>/<sname>/<run>/<sname>_<run>_sheet.png``.
    """
    return os.path.join(_scene_dir(cfg, sname, run), f"{sname}_{run}_sheet.png")


# ----------------------------------------------------------------------------- resources

def grid_points(cfg: Mapping, run: str) -> tuple[int, int]:
    """Grid points of one timestep of ``run``, after conversion and as read.

    Parameters
    ----------
    cfg, run : mapping, str
        The config and the run (its source, resolution or first file).

    Returns
    -------
    stored, raw : int
        Points per field in the store entry and in the input file (the first matching file's
        header for a files run).
    """
    rc = cfg["runs"][run]
    if rc["source"] == "synth":
        n = rc["synth"]["resolution"]
        dims = (n, n, n)
    else:
        from ..io.vti import scan_vti
        _, path = _input_glob(cfg, run)[0]
        dims = tuple(scan_vti(path).grid.dims)
    ds = cfg.get("convert", {}).get("downsample", 1)
    return int(math.prod(math.ceil(d / ds) for d in dims)), int(math.prod(dims))


def _mem(cfg: Mapping, nbytes: float) -> int:
    r = cfg.get("resources", {})
    return int(max(r.get("mem_min_mb", 1000), math.ceil(nbytes * r.get("mem_factor", 2.0) / 2**20)))


def mem_mb_convert(cfg: Mapping, run: str) -> int:
    """Memory of a convert job: the input fields read plus the converted copies (float32).

    Parameters
    ----------
    cfg, run : mapping, str
        The config and the run being converted.

    Returns
    -------
    int
        Megabytes (MiB) for the job's ``mem_mb`` resource.
    """
    stored, raw = grid_points(cfg, run)
    nf = max(1, len(fields_for_run(cfg, run)))
    return _mem(cfg, 4.0 * nf * (raw + stored) + 200e6)


def mem_mb_gradients(cfg: Mapping, run: str) -> int:
    """Memory of a gradients job (one field).

    The field (float32), its gradient (3 × float32), and the float64 magnitude, value and
    masked copies the statistics and the 2-D histogram use (5 × 8 B) plus the finite mask:
    57 B per stored point. (Measured at 300³: 2.24 GB peak RSS; this estimate before
    ``mem_factor``: 1.54 GB.)

    Parameters
    ----------
    cfg, run : mapping, str
        The config and the run of the job.

    Returns
    -------
    int
        Megabytes (MiB) for the job's ``mem_mb`` resource.
    """
    stored, _ = grid_points(cfg, run)
    return _mem(cfg, 57.0 * stored + 200e6)


def mem_mb_render(cfg: Mapping, sname: str, run: str) -> int:
    """Memory of a render job.

    The scene's fields, gradients (3 components) of shaded fields, and float32 RGBA + depth
    buffers for every sub-sample row of the image.

    Parameters
    ----------
    cfg, sname, run : mapping, str, str
        The config and the jobs' scene and run.

    Returns
    -------
    int
        Megabytes (MiB) for the job's ``mem_mb`` resource.
    """
    stored, _ = grid_points(cfg, run)
    scene = scene_base(cfg, sname)
    img = scene.get("image", {}) or {}
    w, h = int(img.get("width", 512)), int(img.get("height", 512))
    ss = int(img.get("supersample", 1))
    vol = 4.0 * stored * (len(scene["fields"]) + 3 * len(gradient_fields(cfg, sname)))
    image = 4.0 * 6 * w * h * ss * ss
    return _mem(cfg, vol + image + 300e6)


# ----------------------------------------------------------------------------- compare / report

_COMPARE_KEYS = ("enabled", "timesteps", "mappers")


def compare_settings(cfg: Mapping, sname: str) -> dict:
    """The config's ``compare`` section with the scene's own non-null overrides applied.

    Parameters
    ----------
    cfg, sname : mapping, str
        The config; the scene's ``compare`` overrides apply.

    Returns
    -------
    dict
        ``enabled``, ``timesteps`` (``'middle'``, ``'first'``, ``'last'``, ``'all'`` or a
        list of ids), ``mappers``, ``repeats`` and ``ppd``; the scene may override the first
        three.
    """
    out = dict(cfg.get("compare") or {})
    out.setdefault("enabled", True)
    out.setdefault("timesteps", "middle")
    out.setdefault("mappers", ["gpu", "fixed_point"])
    out.setdefault("repeats", 3)
    out.setdefault("ppd", None)
    own = cfg["scenes"][sname].get("compare") or {}
    for k in _COMPARE_KEYS:
        if own.get(k) is not None:
            out[k] = own[k]
    return out


def compare_ids(cfg: Mapping, sname: str, run: str) -> list[int]:
    """Timesteps of ``run`` compared with VTK for scene ``sname``.

    ``'middle'`` is the middle one of the scene's timesteps (the later of two), so one
    comparison per run and scene keeps the default study small.

    Parameters
    ----------
    cfg, sname, run : mapping, str, str
        The config, the compared scene and one of its runs.

    Returns
    -------
    list of int
        The ids; ``[]`` when comparison is disabled.

    Raises
    ------
    ConfigError
        For listed timesteps the scene does not render (naming ``compare.timesteps`` or
        ``scenes.<sname>.compare.timesteps``).
    """
    st = compare_settings(cfg, sname)
    if not st["enabled"]:
        return []
    ids = scene_ids(cfg, sname, run)
    sel = st["timesteps"]
    if not ids:
        return []
    if sel == "middle":
        return [ids[len(ids) // 2]]
    if sel == "first":
        return [ids[0]]
    if sel == "last":
        return [ids[-1]]
    if sel == "all":
        return list(ids)
    missing = [t for t in sel if t not in ids]
    if missing:
        where = (f"scenes.{sname}.compare.timesteps"
                 if (cfg["scenes"][sname].get("compare") or {}).get("timesteps") is not None
                 else "compare.timesteps")
        raise ConfigError(f"{where}: got timesteps {missing} that scene {sname!r} does not "
                          f"render for run {run!r}, expected some of {ids}")
    return [int(t) for t in sel]


def compare_camera(cfg: Mapping, sname: str) -> int | None:
    """The camera compared for scene ``sname``.

    Parameters
    ----------
    cfg, sname : mapping, str
        The config and the compared scene.

    Returns
    -------
    int or None
        ``0`` (the first orbit camera) for an orbiting scene, else ``None``.
    """
    return 0 if scene_cameras(cfg, sname) else None


def compare_path(cfg: Mapping, sname: str, run: str, tid: int, mapper: str, what: str) -> str:
    """A file of one VTK comparison.

    Parameters
    ----------
    cfg, sname, run, tid : mapping, str, str, int
        The config and the compared job: scene, run and timestep id.
    mapper : str
        VTK mapper (``'gpu'``, ``'fixed_point'``, ...).
    what : {'png', 'exr', 'json', 'metrics', 'heatmap'}
        The VTK render, its EXR and sidecar, the ``volpipe compare --save`` JSON, or the
        ΔE00 map PNG.

    Returns
    -------
    str
        ``<reports_dir>/<name>/<sname>/<run>/compare/<id:05d>_<mapper>[...]``.
    """
    stem = f"{TIMESTEP_FMT.format(tid)}_{mapper}"
    name = {"png": f"{stem}.png", "exr": f"{stem}.exr", "json": f"{stem}.json",
            "metrics": f"{stem}_metrics.json", "heatmap": f"{stem}_de2000.png"}[what]
    return os.path.join(_scene_dir(cfg, sname, run), "compare", name)


def compare_targets(cfg: Mapping) -> list[str]:
    """Every reference render and metrics/heatmap file the config asks for.

    Parameters
    ----------
    cfg : mapping
        Validated workflow config; the scenes with ``compare`` enabled count.

    Returns
    -------
    list of str
        :func:`compare_path` of each scene, run, compared timestep, mapper and kind.
    """
    out = []
    for s in cfg["scenes"]:
        mappers = compare_settings(cfg, s)["mappers"]
        for r in scene_runs(cfg, s):
            for t in compare_ids(cfg, s, r):
                for m in mappers:
                    out += [compare_path(cfg, s, r, t, m, w)
                            for w in ("png", "exr", "json", "metrics", "heatmap")]
    return out


def figure_timestep(cfg: Mapping, sname: str, run: str) -> int:
    """The timestep whose transfer functions the report draws.

    Parameters
    ----------
    cfg, sname, run : mapping, str, str
        The config, and the scene and run drawn.

    Returns
    -------
    int
        The first compared timestep, else the middle one of the scene's timesteps.
    """
    ids = compare_ids(cfg, sname, run) or scene_ids(cfg, sname, run)
    return ids[0] if compare_ids(cfg, sname, run) else ids[len(ids) // 2]


def transfer_fields(cfg: Mapping, sname: str) -> list[str]:
    """The fields with a 1-D transfer entry in scene ``sname``.

    Parameters
    ----------
    cfg, sname : mapping, str
        The config and the scene (its ``transfer`` mapping).

    Returns
    -------
    list of str
        Keys of the scene's ``transfer`` mapping, in its order.
    """
    return list((scene_base(cfg, sname).get("transfer") or {}))


def figure_paths(cfg: Mapping, sname: str, run: str) -> dict:
    """The transfer-function figures of a scene and run.

    Parameters
    ----------
    cfg, sname, run : mapping, str, str
        The config, and the scene and run whose ``transfer`` entries are drawn.

    Returns
    -------
    dict of str to str
        ``'tf:<field>'`` → PNG of the transfer function over the field's histogram (every
        transfer entry) and ``'tf2d:<field>'`` → PNG over the (value, |∇f|) histogram
        (every field with a gradient).
    """
    d = os.path.join(_scene_dir(cfg, sname, run), "figures")
    out = {f"tf:{f}": os.path.join(d, f"tf_{f}.png") for f in transfer_fields(cfg, sname)}
    out.update({f"tf2d:{f}": os.path.join(d, f"tf2d_{f}.png") for f in gradient_fields(cfg, sname)})
    return out


def scene_figure_ids(cfg: Mapping, sname: str, run: str) -> list[int]:
    """The timesteps a scene's composed figure shows (``figure.timesteps``).

    Parameters
    ----------
    cfg, sname, run : mapping, str, str
        The config, and the figure's scene and run.

    Returns
    -------
    list of int
        A selection of :func:`scene_ids` (default 4 spread evenly); ``[]`` when
        ``figure.enabled`` is false.

    Raises
    ------
    ConfigError
        For a selection naming unavailable ids or keeping none.
    """
    fc = cfg.get("figure") or {}
    if not fc.get("enabled", True):
        return []
    return _select(scene_ids(cfg, sname, run), fc.get("timesteps", {"count": 4}),
                   where="figure.timesteps")


def scene_figure_paths(cfg: Mapping, sname: str, run: str) -> list[str]:
    """The composed figure's files, one per ``figure.formats``.

    Parameters
    ----------
    cfg, sname, run : mapping, str, str
        The config, scene and run (``figure.formats`` decides).

    Returns
    -------
    list of str
        ``<reports_dir>/<name>/<sname>/<run>/<sname>_<run>_figure.<fmt>``; ``[]`` when
        figures are off.
    """
    fc = cfg.get("figure") or {}
    if not fc.get("enabled", True):
        return []
    return [os.path.join(_scene_dir(cfg, sname, run), f"{sname}_{run}_figure.{f}")
            for f in fc.get("formats", ["pdf", "png"])]


def legend_path(cfg: Mapping, sname: str, run: str) -> str:
    """The legend image animations and contact sheets append (``animate.legend``, ...).

    Parameters
    ----------
    cfg, sname, run : mapping, str, str
        Config, scene and run of the legend.

    Returns
    -------
    str
        ``<reports_dir>/<name>/<sname>/<run>/figures/legend.png``.
    """
    return os.path.join(_scene_dir(cfg, sname, run), "figures", "legend.png")


def colormap_names(cfg: Mapping) -> dict:
    """The named colormaps the scenes' transfer entries use.

    Parameters
    ----------
    cfg : mapping
        Validated workflow config; the scenes' transfer entries are read.

    Returns
    -------
    dict of str to str
        File-safe name (characters outside ``[A-Za-z0-9_-]`` replaced by ``_``) → colormap
        name.
    """
    out = {}
    for s in cfg["scenes"]:
        for tf in (scene_base(cfg, s).get("transfer") or {}).values():
            name = (tf or {}).get("colormap")
            if isinstance(name, str):
                out[re.sub(r"[^A-Za-z0-9_-]", "_", name)] = name
    return out


def colormap_path(cfg: Mapping, safe: str, ext: str) -> str:
    """A colormap's exported file in the report.

    Parameters
    ----------
    cfg : mapping
        Validated workflow config.
    safe : str
        File-safe colormap name (a key of :func:`colormap_names`).
    ext : str
        Suffix without the dot (``'png'``, ``'json'``, ...).

    Returns
    -------
    str
        ``<reports_dir>/<name>/colormaps/<safe>.<ext>``.
    """
    return os.path.join(cfg["reports_dir"], cfg["name"], "colormaps", f"{safe}.{ext}")


def gradient_cache_path(cfg: Mapping, run: str, tid: int, field: str) -> str:
    """The cached gradient of a store entry's field.

    Parameters
    ----------
    cfg, run, tid, field : mapping, str, int, str
        The config and the cached store entry (run, timestep id, field).

    Returns
    -------
    str
        ``<store_dir>/<field>.grad.npy``: a ``(3, nz, ny, nx)`` float32 array, components
        (x, y, z) in value units per world unit.
    """
    return store_file(cfg, run, tid, field, "grad.npy")


def report_path(cfg: Mapping, what: str = "html") -> str:
    """The report page or its manifest.

    Parameters
    ----------
    cfg : mapping
        Validated workflow config.
    what : {'html', 'manifest'}
        ``index.html`` or ``manifest.json``.

    Returns
    -------
    str
        A file in ``<reports_dir>/<name>/``.
    """
    base = os.path.join(cfg["reports_dir"], cfg["name"])
    return os.path.join(base, {"html": "index.html", "manifest": "manifest.json"}[what])
