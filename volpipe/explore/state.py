"""The explorer's UI state and its exact mapping to and from a scene.

The browser holds a *state* (plain JSON) and sends it whole with each render
request; :func:`state_to_scene` turns it into a scene dict that
:class:`volpipe.Scene` validates, and that is also what *Save scene* writes, so
the explorer's full-quality frame and ``volpipe render`` of the saved YAML are
the same render. :func:`scene_to_state` goes the other way (*Load scene*,
``--scene``).

State layout::

    timestep: int                       index into the data directory's timesteps
    name: str
    camera: {projection, position, focal_point, view_up, view_angle, parallel_scale}
                                        always explicit (the trackball edits vectors)
    image: {width, height, supersample, background}
    render: {mode, step, interpolation, precision, early_termination, jitter, seed, isovalue}
    layers: [ {field, enabled, range: [lo, hi], scale, colormap, color,
               opacity_mode: "points" | "channels",
               points: [[value, opacity], ...],              (points mode)
               channels: [{enabled, mean, width, height}],   (channels mode: Gaussians)
               levoy: [{value, radius, opacity, color}],     (2-D, radius in voxels)
               triangles: [{value, width, gradient, opacity, color, falloff}],
               extra: {scene keys kept as loaded: primitives, opacity_unit, weight,
                       color_field, color_range, color_scale}} ]
    shading: {enabled, model, ambient, diffuse, specular, shininess, two_sided, light,
              min_gradient}
    scene_extra: {other top-level scene keys, kept as loaded (e.g. mixing)}

Channel-style opacity (the second seed's per-channel *enabled / mean / width*
editor) maps to ``gaussian`` primitives of the transfer entry: ``mean`` is a data
value, ``width`` the standard deviation in scale units (decades for log10),
``height`` the peak opacity. Colour stays a colormap or a constant colour: the
scene format has no per-channel colour curves.

Shading and 2-D transfer functions (``shading``, ``transfer.<f>.levoy`` /
``triangles``) are written only when the scene schema of this volpipe has those
keys (:func:`capabilities`); otherwise the UI says so and they are not rendered.
"""
from __future__ import annotations

import copy
import math
from typing import Any, Mapping

from ..scene import Scene, SceneError, load_schema
from .data import ExploreError
from .presets import colorbar, inline_colormap, layer_colormap, layer_points

__all__ = ["capabilities", "state_to_scene", "scene_to_state", "default_state", "MODES",
           "PREVIEW_KEYS"]

MODES = ("composite", "mip", "minip", "average", "isosurface")
EXTRA_KEYS = ("primitives", "opacity_unit", "weight", "color_field", "color_range", "color_scale")
PREVIEW_KEYS = ("image.width", "image.height", "render.step")
SHADING_KEYS = ("model", "ambient", "diffuse", "specular", "shininess", "two_sided", "light",
                "min_gradient")
#: Top-level scene keys the state holds itself; others (e.g. ``mixing``) ride in ``scene_extra``.
STATE_SCENE_KEYS = ("name", "fields", "camera", "image", "render", "transfer", "shading")


def capabilities() -> dict:
    """What the installed scene schema can express.

    Returns
    -------
    dict
        ``{"shading": bool, "tf2d": bool, "modes": [render modes]}``.
    """
    schema = load_schema()
    entry = schema["properties"]["transfer"].get("additionalProperties", {})
    props = entry.get("properties", {}) if isinstance(entry, dict) else {}
    return {"shading": "shading" in schema["properties"],
            "tf2d": "levoy" in props and "triangles" in props,
            "modes": list(schema["properties"]["render"]["properties"]["mode"]["enum"])}


def _num(x, key: str, *, lo=None, lo_open=False, hi=None) -> float:
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        raise ExploreError(f"{key}: got {x!r}, expected a number")
    x = float(x)
    if not math.isfinite(x):
        raise ExploreError(f"{key}: got {x!r}, expected a finite number")
    if lo is not None and (x < lo or (lo_open and x == lo)):
        raise ExploreError(f"{key}: got {x:g}, expected a number {'>' if lo_open else '>='} {lo:g}")
    if hi is not None and x > hi:
        raise ExploreError(f"{key}: got {x:g}, expected a number <= {hi:g}")
    return x


def _layer_name(k: int, layer: Mapping) -> str:
    f = layer.get("field")
    return f"layer {k + 1} ({f})" if f else f"layer {k + 1}"


def _points(raw, where: str, *, log: bool) -> list[list[float]]:
    """Control points sorted by value; a dragged point may cross its neighbours."""
    if not isinstance(raw, list):
        raise ExploreError(f"{where}.points: got {raw!r}, expected a list of [value, opacity]")
    pts = []
    for i, p in enumerate(raw):
        if not isinstance(p, (list, tuple)) or len(p) != 2:
            raise ExploreError(f"{where}.points[{i}]: got {p!r}, expected [value, opacity]")
        v = _num(p[0], f"{where}.points[{i}] value")
        a = min(1.0, max(0.0, _num(p[1], f"{where}.points[{i}] opacity")))
        if log and v <= 0:
            raise ExploreError(f"{where}.points[{i}]: value {v:g} <= 0 with log10 scale; "
                               "expected values > 0")
        pts.append([v, a])
    pts.sort(key=lambda p: p[0])
    out: list[list[float]] = []
    for p in pts:  # equal values: keep the last one dragged there
        if out and p[0] == out[-1][0]:
            out[-1] = p
        else:
            out.append(p)
    return out


def _layer_to_entry(k: int, layer: Mapping, caps: dict) -> tuple[str, dict]:
    where = _layer_name(k, layer)
    if not isinstance(layer, Mapping):
        raise ExploreError(f"layer {k + 1}: got {layer!r}, expected a mapping")
    field = layer.get("field")
    if not isinstance(field, str) or not field:
        raise ExploreError(f"{where}: no field chosen; pick one of the timestep's fields")
    rng = layer.get("range")
    if not isinstance(rng, (list, tuple)) or len(rng) != 2:
        raise ExploreError(f"{where}.range: got {rng!r}, expected [lo, hi]")
    lo, hi = _num(rng[0], f"{where}.range lo"), _num(rng[1], f"{where}.range hi")
    if not lo < hi:
        raise ExploreError(f"{where}.range: lo {lo:g} >= hi {hi:g}; expected lo < hi")
    scale = layer.get("scale", "linear")
    if scale not in ("linear", "log10"):
        raise ExploreError(f"{where}.scale: got {scale!r}, expected one of ['linear', 'log10']")
    log = scale == "log10"
    if log and lo <= 0:
        raise ExploreError(f"{where}.range: lo {lo:g} <= 0 with log10 scale; expected lo > 0 "
                           "(or linear scale)")
    entry: dict[str, Any] = {"range": [lo, hi], "scale": scale}
    color = layer.get("color")
    if color is not None:
        entry["color"] = [_num(c, f"{where}.color", lo=0.0, hi=1.0) for c in color]
    else:
        entry["colormap"] = layer_colormap(layer.get("colormap"), where)
    extra = dict(layer.get("extra") or {})
    unknown = sorted(set(extra) - set(EXTRA_KEYS))
    if unknown:
        raise ExploreError(f"{where}.extra: unknown key(s) {unknown}; allowed {list(EXTRA_KEYS)}")
    mode = layer.get("opacity_mode", "points")
    prims = list(extra.pop("primitives", None) or [])
    if mode == "points":
        pts = _points(layer.get("points", []), where, log=log)
        entry["opacity"] = pts or [[lo, 0.0], [hi, 0.0]]
    elif mode == "channels":
        chans = layer.get("channels", [])
        if not isinstance(chans, list):
            raise ExploreError(f"{where}.channels: got {chans!r}, expected a list")
        gauss = []
        for i, c in enumerate(chans):
            if not isinstance(c, Mapping):
                raise ExploreError(f"{where}.channels[{i}]: got {c!r}, expected a mapping")
            if not c.get("enabled", True):
                continue
            mean = _num(c.get("mean"), f"{where}.channels[{i}].mean")
            if log and mean <= 0:
                raise ExploreError(f"{where}.channels[{i}].mean: {mean:g} <= 0 with log10 scale")
            gauss.append({"type": "gaussian", "center": mean,
                          "width": _num(c.get("width"), f"{where}.channels[{i}].width", lo=0.0,
                                        lo_open=True),
                          "height": _num(c.get("height", 1.0), f"{where}.channels[{i}].height",
                                         lo=0.0, hi=1.0)})
        # No enabled channel means no opacity (not the scene's default ramp).
        entry["opacity"] = [] if gauss or prims else [[lo, 0.0], [hi, 0.0]]
        prims = gauss + prims
    else:
        raise ExploreError(f"{where}.opacity_mode: got {mode!r}, expected 'points' or 'channels'")
    if prims:
        entry["primitives"] = prims
    entry.update(extra)
    lev, tri = layer.get("levoy") or [], layer.get("triangles") or []
    if (lev or tri) and caps["tf2d"]:
        if lev:
            entry["levoy"] = copy.deepcopy(lev)
        if tri:
            entry["triangles"] = copy.deepcopy(tri)
    return field, entry


def state_to_scene(state: Mapping, *, available_fields=None, caps: dict | None = None) -> dict:
    """The scene dict of a UI state (validated by :class:`volpipe.Scene`).

    Parameters
    ----------
    state : mapping
        The browser's state (module docstring).
    available_fields : sequence of str, optional
        Fields of the current timestep; a layer naming another is an error.
    caps : dict, optional
        :func:`capabilities` (default: of the installed schema).

    Returns
    -------
    dict
        A scene dict that ``Scene.from_dict`` accepts, explicit camera.

    Raises
    ------
    ExploreError
        With a message for the UI (``layer 1 (v02).range: lo 1 >= hi 0; ...``).
    """
    caps = caps or capabilities()
    if not isinstance(state, Mapping):
        raise ExploreError(f"state: got {type(state).__name__}, expected a mapping")
    layers = state.get("layers")
    if not isinstance(layers, list) or not layers:
        raise ExploreError("layers: none; add a layer with a field to render")
    transfer: dict[str, dict] = {}
    for k, layer in enumerate(layers):
        if isinstance(layer, Mapping) and not layer.get("enabled", True):
            continue
        field, entry = _layer_to_entry(k, layer, caps)
        if available_fields is not None and field not in available_fields:
            raise ExploreError(f"{_layer_name(k, layer)}: field {field!r} is not in this timestep; "
                               f"it has {list(available_fields)}")
        if field in transfer:
            raise ExploreError(f"{_layer_name(k, layer)}: field {field!r} already has a layer; "
                               "one layer per field")
        transfer[field] = entry
    if not transfer:
        raise ExploreError("layers: all layers are switched off; enable one")
    fields = list(transfer)
    for e in transfer.values():  # colour from another field must be read too
        cf = e.get("color_field")
        if cf and cf not in fields:
            fields.append(cf)
    cam = dict(state.get("camera") or {})
    camera = {k: cam[k] for k in ("projection", "position", "focal_point", "view_up",
                                  "view_angle", "parallel_scale") if cam.get(k) is not None}
    if "position" not in camera:
        camera.update({k: cam[k] for k in ("azimuth", "elevation", "distance") if k in cam})
    scene: dict[str, Any] = {"fields": fields, "camera": camera,
                             "image": dict(state.get("image") or {}),
                             "render": dict(state.get("render") or {}), "transfer": transfer}
    if state.get("name"):
        scene["name"] = str(state["name"])
    extra = dict(state.get("scene_extra") or {})
    clash = sorted(set(extra) & set(STATE_SCENE_KEYS))
    if clash:
        raise ExploreError(f"scene_extra: keys {clash} belong to the state itself")
    scene.update(extra)
    r = scene["render"]
    if r.get("mode", "composite") != "isosurface":
        r.pop("isovalue", None)  # a stale isovalue field of the UI is not part of the scene
    elif r.get("isovalue") is None:
        raise ExploreError("render.isovalue: none given; isosurface mode needs an isovalue")
    sh = state.get("shading") or {}
    if sh.get("enabled") and caps["shading"]:
        scene["shading"] = {k: sh[k] for k in SHADING_KEYS if k in sh}
    try:
        return Scene.from_dict(scene).to_dict()
    except SceneError as exc:
        raise ExploreError(str(exc)) from None


def scene_to_state(scene: Scene | Mapping, grid, *, timestep: int = 0) -> dict:
    """The UI state of a scene on a grid (orbit cameras become explicit).

    Parameters
    ----------
    scene : Scene or Mapping
        The scene (a mapping is checked as one).
    grid : Grid
        Places an orbit camera.
    timestep : int, default 0
        Timestep index the state shows.

    Returns
    -------
    dict
        ``{timestep, name, camera, image, render, layers, shading, scene_extra}``: one layer
        per transfer entry (colormap files inlined, opacity mappings as points, Gaussian
        primitives as channels).

    Raises
    ------
    ExploreError
        An invalid scene (the scene error's message), or a colormap / opacity file that
        cannot be read.
    """
    if not isinstance(scene, Scene):
        try:
            scene = Scene.from_dict(scene)
        except SceneError as exc:
            raise ExploreError(str(exc)) from None
    d = scene.to_dict()
    cam = scene.camera_for(grid).to_dict()
    layers = []
    for field, tf in d["transfer"].items():
        prims = list(tf.get("primitives") or [])
        gauss = [p for p in prims if p.get("type") == "gaussian"]
        others = [p for p in prims if p.get("type") != "gaussian"]
        cmap = inline_colormap(tf.get("colormap", "viridis"), range=tf["range"],
                               scale=tf.get("scale", "linear"))
        op = layer_points(tf)  # an opacity mapping (preset Points) as editor points
        layer = {"field": field, "enabled": True, "range": list(tf["range"]),
                 "scale": tf.get("scale", "linear"), "colormap": cmap,
                 "color": tf.get("color"), "opacity_mode": "points",
                 "points": op if op is not None else [list(p) for p in tf.get("opacity", [])],
                 "channels": [],
                 "levoy": list(tf.get("levoy", [])), "triangles": list(tf.get("triangles", [])),
                 "extra": {}}
        if isinstance(cmap, Mapping):  # the UI draws a name's bar from /api/info
            layer["colorbar"] = colorbar({**tf, "colormap": cmap})
        if gauss and not others and not tf.get("opacity"):
            layer["opacity_mode"] = "channels"
            layer["channels"] = [{"enabled": True, "mean": p["center"], "width": p["width"],
                                  "height": p.get("height", 1.0)} for p in gauss]
        elif prims:
            layer["extra"]["primitives"] = prims
        if not tf.get("opacity") and not prims:  # the scene's default ramp, made explicit
            layer["points"] = [[tf["range"][0], 0.0], [tf["range"][1], 1.0]]
        for k in EXTRA_KEYS[1:]:
            default = {"weight": 1.0}.get(k)
            if tf.get(k) is not None and tf.get(k) != default:
                layer["extra"][k] = tf[k]
        layers.append(layer)
    # Fields listed only as colour sources have no layer; they come back through color_field.
    sh = d.get("shading")
    shading = {"enabled": False, "model": "phong", "ambient": 0.1, "diffuse": 0.7,
               "specular": 0.2, "shininess": 10.0, "two_sided": True}
    if isinstance(sh, Mapping) and sh.get("model", "phong") != "none":
        shading.update({k: sh[k] for k in SHADING_KEYS if k in sh}, enabled=True)
    r = dict(d["render"])
    extra = {k: v for k, v in d.items() if k not in STATE_SCENE_KEYS}
    return {"timestep": int(timestep), "name": d.get("name", ""), "camera": cam,
            "image": dict(d["image"]), "render": r, "layers": layers, "shading": shading,
            "scene_extra": extra}


def default_state(fields: list[str], histograms: Mapping[str, dict], grid, *,
                  colormaps=None) -> dict:
    """A starting state: the first field, a ramp over its finite range, an oblique orbit.

    Prefers ``v02`` (the contest's water fraction, with ``volpipe:water``) when present.

    Parameters
    ----------
    fields : list of str
        The timestep's fields.
    histograms : Mapping of str to dict
        Field name → :func:`~volpipe.explore.data.histogram_1d` result (for the range).
    grid : Grid
        Places the orbit camera.
    colormaps : Mapping, optional
        The colormaps the UI offers (``volpipe:water`` is used only if listed).

    Returns
    -------
    dict
        As :func:`scene_to_state`.

    Raises
    ------
    ExploreError
        No fields, or a first field without finite values.
    """
    if not fields:
        raise ExploreError("the timestep has no fields")
    field = "v02" if "v02" in fields else fields[0]
    h = histograms[field]
    lo, hi = h["min"], h["max"]
    if lo is None:
        raise ExploreError(f"field {field!r} has no finite values; load a scene for another field")
    if not hi > lo:
        pad = abs(lo) * 0.5 or 0.5
        lo, hi = lo - pad, hi + pad
    cmap = "volpipe:water" if field == "v02" and colormaps and "volpipe:water" in colormaps \
        else "viridis"
    scene = {"fields": [field], "camera": {"azimuth": 30.0, "elevation": 25.0, "distance": 2.8},
             "image": {"width": 384, "height": 384},
             "render": {"mode": "composite", "step": 0.5, "jitter": True},
             "transfer": {field: {"range": [lo, hi], "colormap": cmap,
                                  "opacity": [[lo, 0.0], [lo + 0.1 * (hi - lo), 0.0],
                                              [lo + 0.6 * (hi - lo), 0.03], [hi, 0.08]]}}}
    return scene_to_state(Scene.from_dict(scene), grid)
