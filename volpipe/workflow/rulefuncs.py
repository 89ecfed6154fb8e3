"""The input, params and output functions the rule files use (kept out of the ``.smk``
files so they hold rules only). Each factory takes the validated config and returns
what Snakemake calls with the job's wildcards."""
from __future__ import annotations

import json
import os
from typing import Mapping

from . import plan

__all__ = ["synth_runs", "synth_fields", "convert_options", "render_inputs", "render_spec",
           "render_outputs", "render_extra", "labels", "products_meta", "stats_entries"]


def synth_runs(cfg: Mapping) -> list[str]:
    return [r for r, rc in cfg["runs"].items() if rc["source"] == "synth"]


def synth_fields(cfg: Mapping, run: str) -> str:
    """Fields the generator writes: the configured ones (or its defaults) plus every
    field a scene uses, so adding a scene over the same fields does not regenerate."""
    from ..synth import DEFAULT_FIELDS
    given = cfg["runs"][run]["synth"]["fields"] or list(DEFAULT_FIELDS)
    return ",".join(dict.fromkeys([*given, *plan.fields_for_run(cfg, run)]))


def convert_options(cfg: Mapping) -> str:
    cv = cfg["convert"]
    parts = ["--crop", *map(repr, map(float, cv["crop"]))] if cv["crop"] else []
    parts += ["--downsample", str(cv["downsample"]), "--method", cv["downsample_method"]]
    return " ".join(parts)


def stats_entries(cfg: Mapping):
    def f(w):
        return [plan.store_file(cfg, w.run, t, "timestep", "json") for t in plan.run_ids(cfg, w.run)]
    return f


def render_inputs(cfg: Mapping):
    """The timestep's store entry, and the run's stats when a range is 'global'."""
    def f(w):
        ranges = cfg["scenes"][w.scene].get("ranges", {})
        out = {"store": plan.store_file(cfg, w.run, int(w.tid), "timestep", "json")}
        if any(r["mode"] == "global" for r in ranges.values()):
            out["stats"] = plan.stats_path(cfg, w.run)
        return out
    return f


def render_spec(cfg: Mapping):
    """The job spec as canonical JSON: the render job's params (its hash decides reruns)."""
    def f(w):
        cam = int(w.cam) if "cam" in w.keys() else None
        return json.dumps(plan.job_spec(cfg, w.scene, w.run, int(w.tid), cam), sort_keys=True)
    return f


def render_outputs(cfg: Mapping, stem: str) -> dict:
    out = {"png": f"{stem}.png", "json": f"{stem}.json"}
    if cfg["render"]["exr"]:
        out["exr"] = f"{stem}.exr"
    return out


def render_extra(w, input, output) -> str:
    parts = []
    if "exr" in output.keys():
        parts += ["--exr", output.exr]
    if "stats" in input.keys():
        parts += ["--stats", input.stats]
    return " ".join(parts)


def labels(cfg: Mapping, section: str):
    """JSON list of burnt-in labels / captions for the frames of a scene and run."""
    fmt = cfg[section]["label"]

    def f(w, input):
        if not fmt:
            return json.dumps(None)
        out = []
        for p in input:
            stem = os.path.basename(p).rsplit(".", 1)[0]
            tid, _, cam = stem.partition("_c")
            try:
                out.append(fmt.format(run=w.run, scene=w.scene, timestep=int(tid),
                                      camera=int(cam or 0)))
            except (KeyError, ValueError, IndexError) as exc:
                raise ValueError(f"config key '{section}.label': {fmt!r} cannot be formatted "
                                 f"({exc!r}); use {{run}}, {{scene}}, {{timestep}}, {{camera}}") from None
        return json.dumps(out)
    return f


def products_meta(cfg: Mapping):
    """Provenance of an animation / contact sheet: config name and the frames' spec hashes."""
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
