"""The input, params and output functions the rule files use (kept out of the ``.smk``
files so they hold rules only). Each factory takes the validated config ``cfg``
(:func:`volpipe.workflow.config.load_config`) and returns what Snakemake calls with the
job's wildcards ``w`` (``w.scene``, ``w.run``, ``w.tid``, ``w.cam``, ``w.field`` as the rule
has them)."""
from __future__ import annotations

import json
import os
from typing import Any, Callable, Mapping

from . import plan
from .config import ConfigError

__all__ = ["synth_runs", "synth_fields", "convert_options", "render_inputs", "render_spec",
           "render_outputs", "render_extra", "labels", "products_meta", "stats_entries",
           "compare_spec", "compared_frame", "compare_background", "figure_inputs", "figure_spec",
           "report_inputs", "all_targets", "gradient_outputs", "scene_figure_inputs",
           "scene_figure_args", "legend_input", "legend_arg"]


def synth_runs(cfg: Mapping) -> list[str]:
    """The runs whose timesteps the ``synth`` stage generates.

    Parameters
    ----------
    cfg : mapping
        Validated workflow config (:func:`volpipe.workflow.config.load_config`).

    Returns
    -------
    list of str
        Keys of ``runs`` with ``source: synth``, in config order.
    """
    return [r for r, rc in cfg["runs"].items() if rc["source"] == "synth"]


def synth_fields(cfg: Mapping, run: str) -> str:
    """Fields the generator writes for ``run``.

    The configured ones (or its defaults) plus every field a scene uses, so adding a scene
    over the same fields does not regenerate.

    Parameters
    ----------
    cfg : mapping
        Validated workflow config.
    run : str
        A synthetic run (a key of ``runs``).

    Returns
    -------
    str
        Comma-separated field names without repeats (``volpipe synth --fields``).
    """
    from ..synth import DEFAULT_FIELDS
    given = cfg["runs"][run]["synth"]["fields"] or list(DEFAULT_FIELDS)
    return ",".join(dict.fromkeys([*given, *plan.fields_for_run(cfg, run)]))


def convert_options(cfg: Mapping) -> str:
    """The ``volpipe workflow convert`` options for the config's ``convert`` section.

    Parameters
    ----------
    cfg : mapping
        Validated workflow config; its ``convert`` section is read.

    Returns
    -------
    str
        ``--crop`` with six world-unit bounds when a crop is set, then ``--downsample K
        --method M``.
    """
    cv = cfg["convert"]
    parts = ["--crop", *map(repr, map(float, cv["crop"]))] if cv["crop"] else []
    parts += ["--downsample", str(cv["downsample"]), "--method", cv["downsample_method"]]
    return " ".join(parts)


def stats_entries(cfg: Mapping) -> Callable[[Any], list[str]]:
    """Input function of the ``stats`` rule: every selected store entry of the run.

    Parameters
    ----------
    cfg : mapping
        Validated workflow config; ``runs.<run>.select`` picks the entries.

    Returns
    -------
    callable
        ``f(w)`` → list of the ``timestep.json`` files of ``w.run``'s timesteps.
    """
    def f(w):
        return [plan.store_file(cfg, w.run, t, "timestep", "json") for t in plan.run_ids(cfg, w.run)]
    return f


def render_inputs(cfg: Mapping, *, gradients: bool = False) -> Callable[[Any], dict]:
    """Input function of a render rule.

    Parameters
    ----------
    cfg : mapping
        Validated workflow config.
    gradients : bool
        Also ask for the cached gradients (when ``gradients.cache`` is on).

    Returns
    -------
    callable
        ``f(w)`` → ``{'store': ...}`` (the timestep's store entry), plus ``'stats'`` (the run's
        stats, when a range is ``'global'``) and ``'grad_<field>'`` (each cached gradient the
        scene reads).
    """
    def f(w):
        ranges = cfg["scenes"][w.scene].get("ranges", {})
        out = {"store": plan.store_file(cfg, w.run, int(w.tid), "timestep", "json")}
        if any(r["mode"] == "global" for r in ranges.values()):
            out["stats"] = plan.stats_path(cfg, w.run)
        if gradients and (cfg.get("gradients") or {}).get("cache", True):
            for fld in plan.gradient_fields(cfg, w.scene):
                out[f"grad_{fld}"] = plan.gradient_cache_path(cfg, w.run, int(w.tid), fld)
        return out
    return f


def render_spec(cfg: Mapping) -> Callable[[Any], str]:
    """Params function of a render rule: the job spec as canonical JSON.

    Parameters
    ----------
    cfg : mapping
        Validated workflow config, from which :func:`~volpipe.workflow.plan.job_spec`
        builds the spec.

    Returns
    -------
    callable
        ``f(w)`` → :func:`volpipe.workflow.plan.job_spec` of ``w.scene``, ``w.run``,
        ``w.tid`` (and ``w.cam`` for an orbit) as sorted-key JSON; its change decides reruns.
    """
    def f(w):
        cam = int(w.cam) if "cam" in w.keys() else None
        return json.dumps(plan.job_spec(cfg, w.scene, w.run, int(w.tid), cam), sort_keys=True)
    return f


def gradient_outputs(cfg: Mapping, stem: str) -> dict:
    """Outputs of a gradients job.

    Parameters
    ----------
    cfg : mapping
        Validated workflow config (``gradients.cache``).
    stem : str
        Path without suffix (``<store_dir>/<field>``, wildcards left in).

    Returns
    -------
    dict of str to str
        ``'json'`` → the statistics file, plus ``'cache'`` → the ``.grad.npy`` gradient when
        caching is on.
    """
    out = {"json": f"{stem}.gradient.json"}
    if (cfg.get("gradients") or {}).get("cache", True):
        out["cache"] = f"{stem}.grad.npy"
    return out


def render_outputs(cfg: Mapping, stem: str) -> dict:
    """Outputs of a render job.

    Parameters
    ----------
    cfg : mapping
        Validated workflow config; ``render.exr`` adds an EXR output.
    stem : str
        Frame path without suffix (wildcards left in).

    Returns
    -------
    dict of str to str
        ``'png'`` and ``'json'`` (sidecar), plus ``'exr'`` when EXR frames are on.
    """
    out = {"png": f"{stem}.png", "json": f"{stem}.json"}
    if cfg["render"]["exr"]:
        out["exr"] = f"{stem}.exr"
    return out


def render_extra(w, input, output) -> str:
    """Params function of a render rule: the optional arguments of ``volpipe workflow render``.

    Parameters
    ----------
    w : snakemake.io.Wildcards
        The job's wildcards (unused).
    input : snakemake.io.InputFiles
        The job's inputs (:func:`render_inputs`).
    output : snakemake.io.OutputFiles
        The job's outputs (:func:`render_outputs`).

    Returns
    -------
    str
        ``--exr``, ``--stats`` and ``--gradient FIELD=PATH`` as present, space-separated.
    """
    parts = []
    if "exr" in output.keys():
        parts += ["--exr", output.exr]
    if "stats" in input.keys():
        parts += ["--stats", input.stats]
    for k in input.keys():
        if k.startswith("grad_"):
            parts += ["--gradient", f"{k[5:]}={input[k]}"]
    return " ".join(parts)


def labels(cfg: Mapping, section: str) -> Callable[[Any, Any], str]:
    """Params function: the JSON list of burnt-in labels / captions for a scene's frames.

    Parameters
    ----------
    cfg : mapping
        Validated workflow config (its ``<section>.label`` format).
    section : {'animate', 'contact_sheet'}
        Config section whose ``label`` format is used (``{run}``, ``{scene}``,
        ``{timestep}``, ``{camera}``).

    Returns
    -------
    callable
        ``f(w, input)`` → JSON: one label per input frame, or ``null`` when the format is
        empty. It raises ConfigError naming ``<section>.label`` for a format that cannot be
        filled.
    """
    fmt = cfg[section]["label"]

    def f(w, input):
        if not fmt:
            return json.dumps(None)
        out = []
        for p in (input.frames if "frames" in input.keys() else input):
            stem = os.path.basename(p).rsplit(".", 1)[0]
            tid, _, cam = stem.partition("_c")
            try:
                out.append(fmt.format(run=w.run, scene=w.scene, timestep=int(tid),
                                      camera=int(cam or 0)))
            except (KeyError, ValueError, IndexError) as exc:
                raise ConfigError(f"{section}.label: got {fmt!r}, which cannot be formatted "
                                  f"({exc!r}), expected a format using {{run}}, {{scene}}, "
                                  "{timestep} and {camera}") from None
        return json.dumps(out)
    return f


def products_meta(cfg: Mapping) -> Callable[[Any], str]:
    """Params function: provenance of an animation / contact sheet.

    Parameters
    ----------
    cfg : mapping
        Validated workflow config (its ``name``; the scene's timesteps and cameras).

    Returns
    -------
    callable
        ``f(w)`` → sorted-key JSON of the config name, scene, run, the hash of the frames'
        spec hashes and the volpipe version.
    """
    def f(w):
        n = plan.scene_cameras(cfg, w.scene)
        cams = [None] if n is None else list(range(n))
        hashes = [plan.job_spec(cfg, w.scene, w.run, t, c)["hash"]
                  for t in plan.scene_ids(cfg, w.scene, w.run) for c in cams]
        from .stages import versions
        return json.dumps({"config": cfg["name"], "scene": w.scene, "run": w.run,
                           "frames_hash": plan.stable_hash(hashes),
                           "volpipe": versions()["volpipe"]}, sort_keys=True)
    return f


def compare_spec(cfg: Mapping) -> Callable[[Any], str]:
    """Params function: the job spec of the compared frame, as canonical JSON.

    Parameters
    ----------
    cfg : mapping
        Validated workflow config, for the scene's compared camera.

    Returns
    -------
    callable
        ``f(w)`` → the spec of ``w.scene``, ``w.run``, ``w.tid`` at camera 0 of an orbit (the
        scene's camera otherwise).
    """
    def f(w):
        cam = plan.compare_camera(cfg, w.scene)
        return json.dumps(plan.job_spec(cfg, w.scene, w.run, int(w.tid), cam), sort_keys=True)
    return f


def compared_frame(cfg: Mapping, ext: str) -> Callable[[Any], str]:
    """Input function: volpipe's frame that a comparison uses.

    Parameters
    ----------
    cfg : mapping
        Validated workflow config (the scene's compared camera and frame paths).
    ext : {'exr', 'png'}
        Which file of the frame.

    Returns
    -------
    callable
        ``f(w)`` → :func:`volpipe.workflow.plan.frame_path` of the compared camera.
    """
    def f(w):
        return plan.frame_path(cfg, w.scene, w.run, int(w.tid), plan.compare_camera(cfg, w.scene),
                               ext)
    return f


def compare_background(cfg: Mapping) -> Callable[[Any], str]:
    """Params function: the scene's background for ``volpipe compare``.

    Parameters
    ----------
    cfg : mapping
        Validated workflow config (``image.background`` after the keyframes).

    Returns
    -------
    callable
        ``f(w)`` → ``'R,G,B'``, the linear RGB background at ``w.tid`` (9 significant digits).
    """
    def f(w):
        from ..scene import Scene
        spec = plan.job_spec(cfg, w.scene, w.run, int(w.tid))
        bg = Scene.from_dict(spec["scene"], source=f"scene {w.scene!r}").image["background"]
        return ",".join(f"{float(c):.9g}" for c in bg[:3])
    return f


def figure_spec(cfg: Mapping) -> Callable[[Any], str]:
    """Params function: the job spec at the timestep the report draws transfer functions for.

    Parameters
    ----------
    cfg : mapping
        Validated workflow config (the figure timestep and the compared camera).

    Returns
    -------
    callable
        ``f(w)`` → sorted-key JSON of the spec at
        :func:`volpipe.workflow.plan.figure_timestep`.
    """
    def f(w):
        t = plan.figure_timestep(cfg, w.scene, w.run)
        return json.dumps(plan.job_spec(cfg, w.scene, w.run, t, plan.compare_camera(cfg, w.scene)),
                          sort_keys=True)
    return f


def figure_inputs(cfg: Mapping, kind: str) -> Callable[[Any], dict]:
    """Input function of a transfer-function figure rule.

    Parameters
    ----------
    cfg : mapping
        Validated workflow config, for the figure timestep's store entry and statistics.
    kind : {'tf', 'tf2d'}
        1-D figure (over the value histogram) or 2-D (over value and |∇f|).

    Returns
    -------
    callable
        ``f(w)`` → ``{'store', 'stats'}`` of the figure timestep, plus ``'gradient'`` (the
        gradient statistics of ``w.field``) for ``'tf2d'``.
    """
    def f(w):
        t = plan.figure_timestep(cfg, w.scene, w.run)
        out = {"store": plan.store_file(cfg, w.run, t, "timestep", "json"),
               "stats": plan.stats_path(cfg, w.run)}
        if kind == "tf2d":
            out["gradient"] = plan.gradient_stats_path(cfg, w.run, t, w.field)
        return out
    return f


def _figure_camera_frame(cfg: Mapping, s: str, r: str, t: int) -> str:
    n = plan.scene_cameras(cfg, s)
    return plan.frame_path(cfg, s, r, t, None if n is None else 0,
                           "exr" if cfg["render"]["exr"] else "png")


def scene_figure_inputs(cfg: Mapping) -> Callable[[Any], dict]:
    """Input function of a scene's composed figure.

    Parameters
    ----------
    cfg : mapping
        Validated workflow config (``figure.timesteps``, ``render.exr``, the ranges).

    Returns
    -------
    callable
        ``f(w)`` → ``{'frames': [...], 'stores': [...]}`` of the figure's timesteps (EXR when
        written, first camera of an orbit), plus ``'stats'`` for ``'global'`` ranges.
    """
    def f(w):
        ids = plan.scene_figure_ids(cfg, w.scene, w.run)
        out = {"frames": [_figure_camera_frame(cfg, w.scene, w.run, t) for t in ids],
               "stores": [plan.store_file(cfg, w.run, t, "timestep", "json") for t in ids]}
        ranges = cfg["scenes"][w.scene].get("ranges", {})
        if any(r["mode"] == "global" for r in ranges.values()):
            out["stats"] = plan.stats_path(cfg, w.run)
        return out
    return f


def scene_figure_args(cfg: Mapping) -> Callable[[Any, Any, Any], str]:
    """Params function: the ``volpipe workflow figure`` arguments of a scene and run.

    Parameters
    ----------
    cfg : mapping
        Validated workflow config (its ``figure`` settings are passed on).

    Returns
    -------
    callable
        ``f(w, input, output)`` → ``--spec/--store/--frame`` per timestep, ``--stats``,
        ``--settings``, ``--title`` and ``--out`` per output, quoted for the shell.
    """
    import shlex

    def f(w, input, output):
        n = plan.scene_cameras(cfg, w.scene)
        parts = []
        for t, store, frame in zip(plan.scene_figure_ids(cfg, w.scene, w.run), input.stores,
                                   input.frames):
            spec = plan.job_spec(cfg, w.scene, w.run, t, None if n is None else 0)
            parts += ["--spec", json.dumps(spec, sort_keys=True), "--store",
                      os.path.dirname(store), "--frame", frame]
        if "stats" in input.keys():
            parts += ["--stats", input.stats]
        parts += ["--settings", json.dumps(cfg.get("figure") or {}, sort_keys=True),
                  "--title", f"{w.scene} · {w.run}"]
        for o in output:
            parts += ["--out", o]
        return " ".join(shlex.quote(p) for p in parts)
    return f


def legend_input(cfg: Mapping, section: str) -> Callable[[Any], list[str]]:
    """Input function: the legend image an animation / contact sheet appends.

    Parameters
    ----------
    cfg : mapping
        Validated workflow config; ``<section>.legend`` switches the legend on.
    section : {'animate', 'contact_sheet'}
        Config section whose ``legend`` switch is read.

    Returns
    -------
    callable
        ``f(w)`` → ``[legend.png]``, or ``[]`` when ``<section>.legend`` is off.
    """
    def f(w):
        return [plan.legend_path(cfg, w.scene, w.run)] if cfg[section].get("legend") else []
    return f


def legend_arg(w, input) -> str:
    """Params function: ``--legend PATH`` when the job has a legend input.

    Parameters
    ----------
    w : snakemake.io.Wildcards
        The job's wildcards (unused).
    input : snakemake.io.InputFiles
        The job's inputs, with ``legend`` (:func:`legend_input`).

    Returns
    -------
    str
        ``'--legend <quoted path>'`` or ``''``.
    """
    import shlex
    return f"--legend {shlex.quote(input.legend[0])}" if input.legend else ""


def report_inputs(cfg: Mapping) -> list[str]:
    """Everything the report page shows (so it is remade when any of it changes).

    Parameters
    ----------
    cfg : mapping
        Validated workflow config (each scene's and run's enabled products).

    Returns
    -------
    list of str
        First-camera frames, compared frames' sidecars, animations, contact sheets, figures,
        comparison files and colormap exports, without repeats.
    """
    out = []
    for s in cfg["scenes"]:
        cam = plan.compare_camera(cfg, s)
        for r in plan.scene_runs(cfg, s):
            out += plan.frame_paths(cfg, s, r, first_camera_only=True)
            out += [plan.frame_path(cfg, s, r, t, cam, "json") for t in plan.compare_ids(cfg, s, r)]
            if cfg["animate"]["enabled"]:
                out += [plan.animation_path(cfg, s, r, f) for f in cfg["animate"]["formats"]]
            if cfg["contact_sheet"]["enabled"]:
                out.append(plan.sheet_path(cfg, s, r))
            out += list(plan.figure_paths(cfg, s, r).values())
            out += plan.scene_figure_paths(cfg, s, r)
    out += plan.compare_targets(cfg)
    for safe in plan.colormap_names(cfg):
        out += [plan.colormap_path(cfg, safe, "png"), plan.colormap_path(cfg, safe, "json")]
    return list(dict.fromkeys(out))


def all_targets(cfg: Mapping) -> list[str]:
    """The comparison, figure and report targets of ``all`` (besides frames, animations, sheets).

    Parameters
    ----------
    cfg : mapping
        Validated workflow config (``report.enabled``, figures and comparisons).

    Returns
    -------
    list of str
        Paths; the report page only when ``report.enabled``.
    """
    out = plan.compare_targets(cfg)
    out += [p for s in cfg["scenes"] for r in plan.scene_runs(cfg, s)
            for p in plan.scene_figure_paths(cfg, s, r)]
    if (cfg.get("report") or {}).get("enabled", True):
        out.append(plan.report_path(cfg, "html"))
    return out
