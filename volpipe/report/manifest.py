"""The report manifest: what one config's report page shows, as plain JSON-ready data.

The workflow (or a notebook) lists the files it produced; the report only lays them out.
Paths are relative to ``base`` (the manifest file's directory) or absolute. Shape::

    title: str                                   # optional, default "volpipe report"
    config: {name: str, path: str, text: str}    # optional; text: the config as written
    provenance: {key: value, ...}                # optional; merged over the gathered one
    timings_plot: path                           # optional (the sweep's speed-accuracy plot)
    sweeps:                                      # optional: finished sweeps (reports/sweeps/*/)
      - name: str
        figures: [{caption: str, image: path}, ...]
        table: path                              # optional, the sweep's table.md (shown as text)
    scenes:                                      # list, may be empty
      - name: str
        run: str                                 # optional
        thumbnails: [{timestep: int, image: path}, ...]
        animation: path                          # optional, .mp4 / .webm / .gif
        poster: path                             # optional, the video's poster frame
                                                 #   (default: the first thumbnail)
        contact_sheet: path                      # optional
        figure: path                             # optional, the composed figure (PNG/SVG)
        figure_files: [path, ...]                # optional, the same as PDF/SVG (linked)
        transfer_functions: [{field: str, figure: path}, ...]
        colormaps: [{name: str, figure: path, verifier: {metric: value}}, ...]
        comparisons:
          - timestep: int
            volpipe: {image: path, render_ms: float}          # render_ms optional
            references:
              - mapper: str                                   # gpu, fixed_point, smart
                image: path
                heatmap: path                                 # optional
                metrics: {rmse: .., ...} or path to a JSON    # volpipe compare --save
                render_ms: float or path to reference JSON    # optional
                notes: [str, ...]    # optional; else the reference JSON's notes
"""
from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any, Mapping

__all__ = ["ManifestError", "load_manifest", "check_manifest", "read_manifest_data"]

_VIDEO = (".mp4", ".webm", ".gif")
_FIGURE = (".pdf", ".svg", ".png")
_IMAGE = (".png", ".jpg", ".jpeg", ".svg", ".gif", ".webp")


class ManifestError(ValueError):
    """A manifest value that is missing or wrong (the message names the key path)."""


def read_manifest_data(path: str | os.PathLike):
    """The raw (unchecked) content of a manifest file.

    Parameters
    ----------
    path : str or os.PathLike
        A ``.json`` file, else read as (volpipe's safe) YAML.

    Returns
    -------
    object
        The parsed document (a dict for a valid manifest).

    Raises
    ------
    FileNotFoundError
        No such file.
    ManifestError
        The file does not parse (the message carries the parser's position).
    """
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"report manifest {str(p)!r} not found")
    text = p.read_text()
    try:
        if p.suffix.lower() == ".json":
            return json.loads(text)
        from ..safe_yaml import load_yaml
        return load_yaml(text, source=str(p))
    except Exception as exc:  # json/yaml parse errors carry line numbers
        raise ManifestError(f"{p}: cannot parse the manifest: {exc}") from None


def load_manifest(path: str | os.PathLike, *, base: str | os.PathLike | None = None) -> dict:
    """Read and check a manifest file (:func:`read_manifest_data`, :func:`check_manifest`).

    Parameters
    ----------
    path : str or os.PathLike
        The manifest (JSON or YAML).
    base : str or os.PathLike, optional
        Where relative paths start (default: the file's directory).

    Returns
    -------
    dict
        As :func:`check_manifest`.

    Raises
    ------
    FileNotFoundError
        No such manifest.
    ManifestError
        As :func:`check_manifest`, prefixed with the file.
    """
    p = Path(path)
    return check_manifest(read_manifest_data(p), base=p.parent if base is None else base,
                          source=str(p))


def _need(d: Mapping, key: str, where: str, types, *, optional: bool = False):
    if key not in d or d[key] is None:
        if optional:
            return None
        raise ManifestError(f"{where}.{key}: missing (expected {_tname(types)})")
    v = d[key]
    if not isinstance(v, types) or isinstance(v, bool) and bool not in _tuple(types):
        raise ManifestError(f"{where}.{key}: got {v!r}, expected {_tname(types)}")
    return v


def _tuple(types) -> tuple:
    return types if isinstance(types, tuple) else (types,)


def _tname(types) -> str:
    names = {str: "a string", int: "an integer", float: "a number", dict: "a mapping",
             list: "a list"}
    return " or ".join(names.get(t, t.__name__) for t in _tuple(types))


def _mappings(d: Mapping, key: str, where: str, expected: str):
    """Yield ``(path, item)`` of the optional list ``d[key]``, each item checked to be a
    mapping as it comes (``expected`` names its keys in the error)."""
    for j, item in enumerate(_need(d, key, where, list, optional=True) or []):
        wj = f"{where}.{key}[{j}]"
        if not isinstance(item, dict):
            raise ManifestError(f"{wj}: got {item!r}, expected {expected}")
        yield wj, item


def _file(d: Mapping, key: str, where: str, base: Path, kinds=_IMAGE, *,
          optional: bool = False) -> Path | None:
    v = _need(d, key, where, (str, os.PathLike), optional=optional)
    if v is None:
        return None
    p = Path(v)
    p = p if p.is_absolute() else base / p
    if p.suffix.lower() not in kinds:
        raise ManifestError(f"{where}.{key}: {str(v)!r} has suffix {p.suffix!r}, expected one of "
                            f"{list(kinds)}")
    if not p.is_file():
        raise ManifestError(f"{where}.{key}: file {str(p)!r} not found")
    return p


def _metrics(v, where: str, base: Path) -> dict:
    if isinstance(v, (str, os.PathLike)):
        p = Path(v) if Path(v).is_absolute() else base / v
        if not p.is_file():
            raise ManifestError(f"{where}: metrics file {str(p)!r} not found")
        try:
            v = json.loads(p.read_text())
        except json.JSONDecodeError as exc:
            raise ManifestError(f"{where}: {str(p)!r} is not JSON: {exc}") from None
    if not isinstance(v, dict):
        raise ManifestError(f"{where}: got {v!r}, expected a mapping of metric names to numbers "
                            "or the path of a `volpipe compare --save` JSON file")
    out = {}
    for k, x in v.items():
        if isinstance(x, str) and x in ("inf", "-inf", "nan"):
            x = float(x)
        out[str(k)] = x
    return out


def _render_ms(v, where: str, base: Path) -> float | None:
    if v is None:
        return None
    if isinstance(v, (str, os.PathLike)):  # a `volpipe reference` JSON sidecar
        meta = _metrics(v, where, base)
        v = meta.get("render_ms_median")
    if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v) or v < 0:
        raise ManifestError(f"{where}: got {v!r}, expected a time in ms >= 0")
    return float(v)


def _notes(v, where: str, base: Path) -> list[str]:
    """What the reference could not match (``notes`` of a `volpipe reference` JSON sidecar)."""
    if not isinstance(v, (str, os.PathLike)):
        return []
    notes = _metrics(v, where, base).get("notes") or []
    return [str(n) for n in notes] if isinstance(notes, list) else [str(notes)]


def check_manifest(data: Any, *, base: str | os.PathLike = ".", source: str | None = None) -> dict:
    """Validate a manifest and resolve its paths against ``base``.

    Parameters
    ----------
    data : object
        The parsed manifest (see the module docstring for its keys).
    base : str or os.PathLike, default "."
        Where relative paths start.
    source : str, optional
        Names the manifest in errors (default ``"manifest"``).

    Returns
    -------
    dict
        The same structure with every path an absolute :class:`~pathlib.Path`,
        metrics loaded into dicts and render times as floats.

    Raises
    ------
    ManifestError
        Naming the key path (``scenes[0].comparisons[1].references[0].image``),
        the value found and what was expected; missing files included.
    """
    base = Path(base)
    top = source or "manifest"
    if not isinstance(data, dict):
        raise ManifestError(f"{top}: expected a mapping at the top, got {type(data).__name__}")
    out: dict = {"title": _need(data, "title", top, str, optional=True) or "volpipe report"}
    cfg = _need(data, "config", top, dict, optional=True) or {}
    out["config"] = {k: str(cfg[k]) for k in ("name", "path", "text") if cfg.get(k) is not None}
    out["provenance"] = dict(_need(data, "provenance", top, dict, optional=True) or {})
    out["timings_plot"] = _file(data, "timings_plot", top, base, optional=True)
    out["sweeps"] = []
    for i, sw in enumerate(_need(data, "sweeps", top, list, optional=True) or []):
        w = f"sweeps[{i}]"
        if not isinstance(sw, dict):
            raise ManifestError(f"{w}: got {sw!r}, expected {{name, figures, table}}")
        figs = []
        for j, fg in enumerate(_need(sw, "figures", w, list, optional=True) or []):
            wj = f"{w}.figures[{j}]"
            if not isinstance(fg, dict):
                raise ManifestError(f"{wj}: got {fg!r}, expected {{caption, image}}")
            figs.append({"caption": _need(fg, "caption", wj, str, optional=True) or "",
                         "image": _file(fg, "image", wj, base)})
        out["sweeps"].append({"name": _need(sw, "name", w, str), "figures": figs,
                              "table": _file(sw, "table", w, base, (".md", ".txt"),
                                             optional=True)})
    scenes = _need(data, "scenes", top, list, optional=True) or []
    out["scenes"] = []
    for i, sc in enumerate(scenes):
        w = f"scenes[{i}]"
        if not isinstance(sc, dict):
            raise ManifestError(f"{w}: got {sc!r}, expected a mapping")
        s = {"name": _need(sc, "name", w, str), "run": _need(sc, "run", w, str, optional=True),
             "animation": _file(sc, "animation", w, base, _VIDEO, optional=True),
             "contact_sheet": _file(sc, "contact_sheet", w, base, optional=True),
             "poster": _file(sc, "poster", w, base, optional=True),
             "figure": _file(sc, "figure", w, base, optional=True)}
        files = _need(sc, "figure_files", w, list, optional=True) or []
        s["figure_files"] = [_file({"figure_files": f}, "figure_files", f"{w}", base, _FIGURE)
                             for f in files]
        s["thumbnails"] = [
            {"timestep": _need(th, "timestep", wj, int), "image": _file(th, "image", wj, base)}
            for wj, th in _mappings(sc, "thumbnails", w, "{timestep, image}")]
        s["transfer_functions"] = [
            {"field": _need(tf, "field", wj, str), "figure": _file(tf, "figure", wj, base)}
            for wj, tf in _mappings(sc, "transfer_functions", w, "{field, figure}")]
        s["colormaps"] = [
            {"name": _need(cm, "name", wj, str),
             "figure": _file(cm, "figure", wj, base, optional=True),
             "verifier": dict(_need(cm, "verifier", wj, dict, optional=True) or {})}
            for wj, cm in _mappings(sc, "colormaps", w, "{name, figure, verifier}")]
        s["comparisons"] = []
        for wj, cmp in _mappings(sc, "comparisons", w, "{timestep, volpipe, references}"):
            vp = _need(cmp, "volpipe", wj, dict)
            c = {"timestep": _need(cmp, "timestep", wj, int),
                 "volpipe": {"image": _file(vp, "image", f"{wj}.volpipe", base),
                             "render_ms": _render_ms(vp.get("render_ms"),
                                                     f"{wj}.volpipe.render_ms", base)},
                 "references": []}
            for wk, ref in _mappings(cmp, "references", wj, "{mapper, image, metrics}"):
                c["references"].append({
                    "mapper": _need(ref, "mapper", wk, str),
                    "image": _file(ref, "image", wk, base),
                    "heatmap": _file(ref, "heatmap", wk, base, optional=True),
                    "metrics": _metrics(ref["metrics"], f"{wk}.metrics", base)
                    if ref.get("metrics") is not None else {},
                    "render_ms": _render_ms(ref.get("render_ms"), f"{wk}.render_ms", base),
                    "notes": [str(n) for n in ref.get("notes") or []]
                    or _notes(ref.get("render_ms"), f"{wk}.render_ms", base)})
            s["comparisons"].append(c)
        out["scenes"].append(s)
    return out
