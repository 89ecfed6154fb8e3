"""ParaView presets in the explorer: load one into a layer, save a layer as one.

Routes (registered by :func:`volpipe.explore.app.create_app`)
-------------------------------------------------------------
``POST /api/preset/list``  ``{path}`` (a .json inside the data directory) or ``{json}`` →
                           ``{presets: [{name, space, points, opacity_points, nan_color}]}``
``POST /api/preset/load``  ``{path | json, name, layer}`` → ``{layer, note}``: the layer with
                           the preset's colours (inline control points, spread over the layer's
                           range as ParaView applies a preset) and, where the preset has
                           ``Points``, its opacity as the layer's control points
``POST /api/preset/save``  ``{state, layer: index, name[, path]}`` → ``{json[, path]}``: the
                           layer's transfer function as a preset
                           (:func:`volpipe.colormaps.transfer_preset`); with ``path`` (a .json
                           inside the data directory) also written there, replacing the preset
                           of the same name or added to the file's list

A layer's colormap in the browser state is a name or an inline mapping (points, no
``file``): files are read here, on the server, inside the data directory only, so a state
from the browser never makes the server read another file; a loaded scene's preset and LUT
files must lie inside the data directory too (:func:`confined_scene`).
"""
from __future__ import annotations

import json
from dataclasses import replace
from typing import Mapping

import numpy as np

from .data import ExploreError

__all__ = ["preset_routes", "layer_colormap", "inline_colormap", "layer_points", "colorbar",
           "confined_scene", "OPACITY_SAMPLES"]

#: Samples of an opacity curve whose midpoints / sharpness are not VTK's defaults.
OPACITY_SAMPLES = 256


def layer_colormap(cmap, where: str):
    """A layer's colormap as the scene gets it: a name, or an inline mapping (no ``file``).

    Parameters
    ----------
    cmap : str or Mapping or None
        The layer's colormap from the browser (None or ``""``: viridis).
    where : str
        The layer's key path, for errors.

    Returns
    -------
    str or dict

    Raises
    ------
    ExploreError
        A mapping with a ``file`` (the browser may not name files).
    """
    if isinstance(cmap, Mapping):
        if "file" in cmap:
            raise ExploreError(f"{where}.colormap: file references are not taken from the browser; "
                               "load the preset with 'load preset' (inside the data directory)")
        return dict(cmap)
    return str(cmap or "viridis")


def _tf(entry: Mapping, key: str):
    from ..render.transfer import TransferError, TransferFunction
    try:
        return TransferFunction.from_dict(dict(entry), key=key, default_unit=1.0)
    except TransferError as exc:
        raise ExploreError(str(exc)) from None


def _scale_range(range_, scale):
    tf = _tf({"range": list(range_), "scale": scale, "colormap": "gray"}, "layer")
    return tf, float(tf.s(tf.range[0])), float(tf.s(tf.range[1]))


def _inline(nodes, range_, scale) -> dict:
    """ColorNodes → an inline points mapping giving the same colours on that range."""
    from ..colormaps.sources import place
    tf, _, _ = _scale_range(range_, scale)
    if nodes.placement == "data":
        x, rel = nodes.x, False
    else:  # fractions of the range in the scale's units, as the transfer function places them
        x, rel = place(nodes.x, nodes.placement, 0.0, 1.0, tf.s), True
    pts = np.column_stack([x, nodes.rgb])
    if nodes.midpoint is not None and not (np.all(nodes.midpoint == 0.5) and np.all(nodes.sharpness == 0)):
        pts = np.column_stack([pts, nodes.midpoint, nodes.sharpness])
    out = {"points": pts.tolist(), "space": nodes.space, "relative": rel}
    for k in ("nan_color", "below_color", "above_color"):
        if getattr(nodes, k) is not None:
            out[k] = list(getattr(nodes, k))
    return out


def inline_colormap(spec, *, range, scale: str = "linear"):
    """A scene colormap with a file reference replaced by the same nodes inline.

    Parameters
    ----------
    spec : str or Mapping
        A scene's ``colormap``; names and point mappings come back as they are.
    range : (float, float)
        The transfer function's range, data units: the colours on it are unchanged.
    scale : {"linear", "log10"}, default "linear"

    Returns
    -------
    str or dict
        ``spec``, or ``{points, space, relative, ...}``.

    Raises
    ------
    SpecError, FileNotFoundError
        The file cannot be read as a colormap.
    """
    if not isinstance(spec, Mapping) or "file" not in spec:
        return spec
    from ..colormaps.sources import resolve_colormap
    return _inline(resolve_colormap(spec), range, scale)


def _points(nodes, range_, scale) -> list[list[float]]:
    """OpacityNodes → the layer editor's [[value, opacity], ...] on that range: the nodes
    themselves where every midpoint / sharpness is VTK's default, else OPACITY_SAMPLES samples."""
    from ..colormaps.sources import place
    tf, lo, hi = _scale_range(range_, scale)
    s = place(nodes.x, nodes.placement, lo, hi, tf.s)
    y = nodes.y
    if not (np.all(nodes.midpoint == 0.5) and np.all(nodes.sharpness == 0.0)):
        q = np.linspace(lo, hi, OPACITY_SAMPLES)
        s, y = q, replace(nodes, x=s, placement="data")(q)
    v = 10.0 ** s if scale == "log10" else s
    return [[float(a), float(b)] for a, b in zip(v, y)]


def layer_points(entry: Mapping) -> list[list[float]] | None:
    """A transfer entry's opacity mapping as the layer editor's points.

    Parameters
    ----------
    entry : Mapping
        A scene's ``transfer.<field>`` entry.

    Returns
    -------
    list of [float, float] or None
        ``[[value, opacity], ...]`` (data units): the nodes where every midpoint /
        sharpness is VTK's default, else :data:`OPACITY_SAMPLES` samples; None when the
        opacity is not a mapping.

    Raises
    ------
    ExploreError
        An opacity mapping that cannot be resolved.
    """
    op = entry.get("opacity")
    if not isinstance(op, Mapping):
        return None
    from ..colormaps.sources import SpecError, resolve_opacity
    try:
        nodes = resolve_opacity(op)
    except (SpecError, FileNotFoundError) as exc:
        raise ExploreError(str(exc)) from None
    return _points(nodes, entry["range"], entry.get("scale", "linear"))


def colorbar(entry: Mapping, n: int = 64) -> list[list[int]]:
    """An entry's colours over its range, for the UI's colour bar.

    Parameters
    ----------
    entry : Mapping
        A transfer entry (``range``, ``scale``, ``colormap`` / ``color``).
    n : int, default 64
        Samples, evenly spaced in the scale's units.

    Returns
    -------
    list of [int, int, int]
        sRGB 0–255.

    Raises
    ------
    ExploreError
        An entry that is not a valid transfer function.
    """
    from ..colormaps import linear_to_srgb
    tf = _tf(entry, "colormap")
    rgb = tf.color_at(np.linspace(0.0, 1.0, n))
    return np.round(np.clip(linear_to_srgb(np.clip(rgb, 0, 1)), 0, 1) * 255).astype(int).tolist()


def confined_scene(d, data, *, source: str, base_dir=None):
    """``Scene.from_dict`` for a scene from the browser or the data directory, refusing
    preset / LUT files outside the data directory (before any is read).

    Parameters
    ----------
    d : Mapping or str
        A scene dict, or YAML text.
    data : DataDir
        The data directory files must lie in.
    source : str
        Names the scene in errors.
    base_dir : str or os.PathLike, optional
        Where relative file names resolve (default: the data directory).

    Returns
    -------
    Scene

    Raises
    ------
    ExploreError
        Not a mapping, or a file outside the data directory (or missing).
    SceneError
        Not a valid scene.
    """
    from ..scene import Scene, absolute_file_paths, referenced_files, scene_yaml_dict
    if isinstance(d, str):
        d = scene_yaml_dict(d, source)
    if not isinstance(d, Mapping):
        raise ExploreError(f"{source}: expected a mapping of scene keys")
    d = absolute_file_paths(d, data.root if base_dir is None else base_dir)
    for f in referenced_files(d):
        data.safe_path(f, must_exist=True, suffixes=(".json", ".csv", ".txt"))
    return Scene.from_dict(d, source=source)


def preset_routes(explorer, handler) -> list:
    """The preset routes of ``explorer``'s app: list, load into a layer, save a layer.

    Parameters
    ----------
    explorer : Explorer
        Its data directory confines preset paths.
    handler : callable
        Wraps ``fn(request, body) -> dict`` into a JSON endpoint (user errors → 400).

    Returns
    -------
    list of starlette.routing.Route
        ``POST /api/preset/list``, ``/api/preset/load``, ``/api/preset/save``.
    """
    from starlette.routing import Route

    from ..colormaps import transfer_preset
    from ..colormaps.presets import find_preset, parse_presets, read_presets
    from ..colormaps.sources import preset_colors, preset_opacity
    from ..io._common import atomic_path
    from ..render.transfer import TransferFunction
    from .state import state_to_scene

    data = explorer.data

    def presets_of(body):
        if body.get("path"):
            p = data.safe_path(body["path"], must_exist=True, suffixes=(".json",))
            return data.relative(p), read_presets(p)
        if isinstance(body.get("json"), str):
            return "uploaded preset file", parse_presets(body["json"], source="uploaded preset file")
        raise ExploreError("preset: give a .json path inside the data directory or the file's text")

    def listing(request, body):
        _, presets = presets_of(body)
        return {"presets": [{"name": p.name, "space": p.space,
                             "points": 0 if p.rgb_points is None else len(p.rgb_points),
                             "opacity_points": 0 if p.opacity_points is None else len(p.opacity_points),
                             "nan_color": p.nan_color} for p in presets]}

    def load(request, body):
        where, presets = presets_of(body)
        layer = body.get("layer")
        if not isinstance(layer, Mapping):
            raise ExploreError("layer: missing; expected the layer the preset goes into")
        pr = find_preset(where, body.get("name") or None, presets=presets)
        rng, scale = list(layer.get("range") or [0.0, 1.0]), layer.get("scale", "linear")
        out, notes = dict(layer), []
        if pr.rgb_points is not None:
            cmap = _inline(preset_colors(pr), rng, scale)
            out.update(colormap=cmap, color=None, preset_name=pr.name,
                       colorbar=colorbar({"range": rng, "scale": scale, "colormap": cmap}))
            notes.append(f"colours: {len(pr.rgb_points)} points, {pr.space}")
        if pr.opacity_points is not None:
            op = pr.opacity_points
            out.update(points=_points(preset_opacity(pr), rng, scale), opacity_mode="points")
            exact = np.all(op[:, 2] == 0.5) and np.all(op[:, 3] == 0.0)
            notes.append(f"opacity: {len(op)} points" + (
                "" if exact else f" with midpoints/sharpness, sampled at {OPACITY_SAMPLES} values"))
        return {"layer": out, "note": f"{where}: preset {pr.name!r} loaded ({'; '.join(notes)}), "
                                      "rescaled onto the layer's range"}

    def save(request, body):
        state = body.get("state")
        if not isinstance(state, dict):
            raise ExploreError("state: missing")
        k = body.get("layer", 0)
        layers = state.get("layers") or []
        if isinstance(k, bool) or not isinstance(k, int) or not 0 <= k < len(layers):
            raise ExploreError(f"layer: got {k!r}, expected an index below {len(layers)}")
        i = data.index(state.get("timestep", 0))
        d = state_to_scene(state, available_fields=data.fields(i), caps=explorer.caps)
        field = layers[k].get("field")
        if field not in d["transfer"]:
            raise ExploreError(f"layer {k + 1} ({field}) is off or has no field; nothing to save")
        tf = TransferFunction.from_dict(d["transfer"][field], key=f"transfer.{field}",
                                        default_unit=explorer.voxel)
        name = body.get("name") or field
        if not isinstance(name, str):
            raise ExploreError(f"name: got {name!r}, expected a preset name")
        preset = transfer_preset(tf, name)
        out = {"json": json.dumps([preset], indent=1), "name": name}
        if body.get("path"):
            p = data.safe_path(body["path"], suffixes=(".json",))
            kept = [q.raw for q in read_presets(p) if q.name != name] if p.is_file() else []
            text = json.dumps(kept + [preset], indent=1)
            with atomic_path(p) as tmp:
                tmp.write_text(text + "\n")
            out.update(path=data.relative(p), json=text)
        return out

    return [Route("/api/preset/list", handler(listing), methods=["POST"]),
            Route("/api/preset/load", handler(load), methods=["POST"]),
            Route("/api/preset/save", handler(save), methods=["POST"])]
