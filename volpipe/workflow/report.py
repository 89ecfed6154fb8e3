"""The report stage: lay out one config's outputs as a report manifest and write the page.

:func:`build_manifest` lists what the workflow produced for a validated config (the same
paths the rules write, from :mod:`volpipe.workflow.plan`) in the shape
:mod:`volpipe.report.manifest` documents; :func:`report_job` writes it next to the page
and renders ``<reports_dir>/<name>/index.html`` with :func:`volpipe.report.write_report`.
"""
from __future__ import annotations

import glob
import json
import os
from pathlib import Path
from typing import Mapping

from . import plan

__all__ = ["build_manifest", "report_job", "sweep_entries"]

_SWEEP_FIGURES = (("pareto.png", "time per frame against error, Pareto front"),
                  ("error_vs_step.png", "error against step"),
                  ("error_vs_size.png", "error against image size"))


def _rel(path: str, base: Path) -> str:
    return Path(os.path.relpath(Path(path).resolve(), base.resolve())).as_posix()


def _frame_ms(json_path: str) -> float | None:
    """volpipe's kernel time of a frame in ms, from its render sidecar."""
    try:
        s = json.loads(Path(json_path).read_text())["stats"]
    except (OSError, KeyError, json.JSONDecodeError):
        return None
    v = s.get("render_s")
    return None if v is None else 1000.0 * float(v)


def _sweep_entry(root: Path, name: str, base: Path) -> dict:
    figs = [{"caption": cap, "image": _rel(str(root / f), base)}
            for f, cap in _SWEEP_FIGURES if (root / f).is_file()]
    entry = {"name": name, "figures": figs}
    if (root / "table.md").is_file():
        entry["table"] = _rel(str(root / "table.md"), base)
    return entry


def sweep_entries(reports_dir: str | os.PathLike, base: Path) -> list[dict]:
    """One manifest entry per finished sweep under ``<reports_dir>/sweeps/*/``.

    A finished sweep is one with a ``summary.json``; its entry lists its plots that exist
    and its Markdown table. A multi-scene sweep (its summary has ``scenes``) gives its
    cheapest-time table, then one entry per finished scene (``<sweep> / <scene>``: the
    trade plot and the scene's table).

    Parameters
    ----------
    reports_dir : path-like
        The config's ``reports_dir``.
    base : Path
        Directory the manifest's paths are relative to.

    Returns
    -------
    list of dict
        ``{'name', 'figures': [{'caption', 'image'}], 'table'?}`` per sweep, sorted by
        directory name.
    """
    import json
    out = []
    for d in sorted(glob.glob(os.path.join(str(reports_dir), "sweeps", "*", "summary.json"))):
        root = Path(d).parent
        out.append(_sweep_entry(root, root.name, base))
        try:
            scenes = json.loads(Path(d).read_text()).get("scenes") or {}
        except (ValueError, AttributeError):
            scenes = {}
        out += [_sweep_entry(root / s, f"{root.name} / {s}", base) for s in scenes
                if (root / s / "summary.json").is_file()]
    return out


def build_manifest(cfg: Mapping, *, base: str | os.PathLike, config_path: str | None = None,
                   include_sweeps: bool | None = None) -> dict:
    """The report manifest of a validated config, paths relative to ``base``.

    Per scene and run: the composed figure (PNG shown, PDF/SVG linked), the frames as
    thumbnails (first camera of an orbit), the MP4 (else GIF) animation, the contact sheet,
    the transfer-function figures, the colormaps with their verifier numbers, and per
    compared timestep volpipe's frame beside each VTK mapper's render with the ΔE00
    heatmap, the metrics JSON and both render times (volpipe's kernel time from the frame
    sidecar, VTK's median from the reference sidecar).

    Parameters
    ----------
    cfg : mapping
        Validated workflow config (:func:`volpipe.workflow.config.load_config`).
    base : path-like
        Directory the paths are made relative to (the manifest's own).
    config_path : str, optional
        The config file; its text is shown above the validated config.
    include_sweeps : bool, optional
        List finished sweeps (:func:`sweep_entries`); default ``report.sweeps``.

    Returns
    -------
    dict
        ``title``, ``scenes``, ``config``, ``provenance`` and, with sweeps, ``sweeps``
        (the shape :mod:`volpipe.report.manifest` documents).
    """
    base = Path(base)
    rel = lambda p: _rel(p, base)  # noqa: E731
    cmaps = {v: k for k, v in plan.colormap_names(cfg).items()}
    scenes = []
    for s in cfg["scenes"]:
        cam = plan.compare_camera(cfg, s)
        mappers = plan.compare_settings(cfg, s)["mappers"]
        tfields = (plan.scene_base(cfg, s).get("transfer") or {})
        for r in plan.scene_runs(cfg, s):
            first = 0 if cam is not None else None
            e = {"name": s, "run": r,
                 "thumbnails": [{"timestep": t, "image": rel(plan.frame_path(cfg, s, r, t, first))}
                                for t in plan.scene_ids(cfg, s, r)]}
            fmts = cfg["animate"]["formats"] if cfg["animate"]["enabled"] else []
            for fmt in ("mp4", "gif"):
                if fmt in fmts:
                    e["animation"] = rel(plan.animation_path(cfg, s, r, fmt))
                    break
            if cfg["contact_sheet"]["enabled"]:
                e["contact_sheet"] = rel(plan.sheet_path(cfg, s, r))
            fig = plan.scene_figure_paths(cfg, s, r)
            shown = [p for p in fig if p.endswith(".png")] or [p for p in fig if p.endswith(".svg")]
            if shown:
                e["figure"] = rel(shown[0])
                e["figure_files"] = [rel(p) for p in fig if p != shown[0]]
            figs = plan.figure_paths(cfg, s, r)
            ft = plan.figure_timestep(cfg, s, r)
            e["transfer_functions"] = [
                {"field": (f"{key.split(':', 1)[1]}: 1-D over the run's histogram, t = {ft}"
                           if key.startswith("tf:") else
                           f"{key.split(':', 1)[1]}: 2-D over (value, |∇f|) at t = {ft}"),
                 "figure": rel(p)} for key, p in figs.items()]
            e["colormaps"] = []
            for tf in tfields.values():
                name = (tf or {}).get("colormap")
                if isinstance(name, str) and name in cmaps:
                    safe = cmaps[name]
                    js = plan.colormap_path(cfg, safe, "json")
                    numbers = json.loads(Path(js).read_text())["numbers"] if Path(js).is_file() else {}
                    e["colormaps"].append({"name": name,
                                           "figure": rel(plan.colormap_path(cfg, safe, "png")),
                                           "verifier": numbers})
            e["comparisons"] = []
            for t in plan.compare_ids(cfg, s, r):
                c = {"timestep": t,
                     "volpipe": {"image": rel(plan.frame_path(cfg, s, r, t, cam)),
                                 "render_ms": _frame_ms(plan.frame_path(cfg, s, r, t, cam, "json"))},
                     "references": []}
                for m in mappers:
                    c["references"].append({
                        "mapper": m, "image": rel(plan.compare_path(cfg, s, r, t, m, "png")),
                        "heatmap": rel(plan.compare_path(cfg, s, r, t, m, "heatmap")),
                        "metrics": rel(plan.compare_path(cfg, s, r, t, m, "metrics")),
                        "render_ms": rel(plan.compare_path(cfg, s, r, t, m, "json"))})
                e["comparisons"].append(c)
            scenes.append(e)
    rep = cfg.get("report") or {}
    m = {"title": rep.get("title") or f"volpipe report: {cfg['name']}", "scenes": scenes}
    cfg_text = json.dumps(cfg, indent=1, sort_keys=False, default=str)
    m["config"] = {"name": cfg["name"], "text": cfg_text}
    if config_path:
        m["config"]["path"] = str(config_path)
        if Path(config_path).is_file():
            m["config"]["text"] = (Path(config_path).read_text()
                                   + "\n# --- as validated, defaults filled in ---\n" + cfg_text)
    m["provenance"] = {"config name": cfg["name"],
                       "config hash (validated, with defaults)": plan.stable_hash(cfg)}
    if include_sweeps if include_sweeps is not None else rep.get("sweeps", True):
        m["sweeps"] = sweep_entries(cfg["reports_dir"], base)
    return m


def report_job(cfg: Mapping, out_html: str | os.PathLike, *, manifest_out: str | os.PathLike,
               config_path: str | None = None, embed: bool | None = None) -> Path:
    """Write the manifest (JSON) and the report page of a validated config.

    Parameters
    ----------
    cfg : mapping
        Validated workflow config.
    out_html : path-like
        The page to write.
    manifest_out : path-like
        The manifest JSON (written atomically); the page's paths are relative to its
        directory.
    config_path : str, optional
        The config file, shown in the page.
    embed : bool, optional
        Inline the images as data URIs; default ``report.embed``.

    Returns
    -------
    Path
        The page written (:func:`volpipe.report.write_report`).
    """
    from ..report import write_report
    from .stages import write_json_atomic

    out_html = Path(out_html)
    base = Path(manifest_out).parent
    m = build_manifest(cfg, base=base, config_path=config_path)
    write_json_atomic(manifest_out, m)
    emb = (cfg.get("report") or {}).get("embed", False) if embed is None else embed
    return write_report(m, out_html, base=base, embed=bool(emb))
