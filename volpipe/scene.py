"""Scenes: the validated description of one render (YAML file, dict or object).

A scene is checked against ``volpipe/schemas/scene.schema.json`` (JSON Schema
2020-12, every key with description and default); defaults are filled in, so
:meth:`Scene.to_dict` is the complete canonical form and :meth:`Scene.hash` a
stable digest of it. Errors are :class:`SceneError` naming the key path
(``render.step``), the value found and what is allowed.
"""
from __future__ import annotations

import copy
import functools
import hashlib
import json
from importlib import resources
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from .render.camera import Camera, CameraError, orbit_camera
from .render.transfer import TransferError, TransferFunction
from .volume import Grid

__all__ = ["Scene", "SceneError", "load_schema", "absolute_file_paths", "referenced_files",
           "scene_yaml_dict"]

ORBIT_KEYS = ("azimuth", "elevation", "distance")
EXPLICIT_KEYS = ("position", "focal_point")


def yaml_load(text: str, *, source: str = "<yaml>"):
    """Parse YAML with volpipe's one safe loader (:func:`volpipe.safe_yaml.load_yaml`)."""
    from .safe_yaml import load_yaml
    return load_yaml(text, source=source)


class SceneError(ValueError):
    """A scene value outside what the schema allows; the message names the key path."""


def scene_yaml_dict(text: str, source: str) -> dict:
    """The mapping of a scene's YAML text (SceneError naming ``source`` if it is not one)."""
    from .safe_yaml import YAMLInputError
    try:
        d = yaml_load(text, source=source)
    except YAMLInputError as exc:
        raise SceneError(str(exc)) from None
    if not isinstance(d, dict):
        raise SceneError(f"{source}: expected a mapping of scene keys at the top, got {type(d).__name__}")
    return d


@functools.lru_cache(maxsize=1)
def load_schema() -> dict:
    """The scene JSON schema (a dict)."""
    text = resources.files("volpipe").joinpath("schemas/scene.schema.json").read_text()
    return json.loads(text)


def _path(parts) -> str:
    out = ""
    for p in parts:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out or "(scene)"


def _message(err, source: str | None) -> str:
    """One line from a jsonschema error: key path, value found, what is allowed."""
    key = _path(err.absolute_path)
    where = f"{source}: " if source else ""
    v, sch = err.validator, err.schema
    inst = err.instance
    if v == "enum":
        exp = f"one of {sch['enum']}"
    elif v in ("minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum"):
        parts = []
        if "minimum" in sch:
            parts.append(f">= {sch['minimum']}")
        if "exclusiveMinimum" in sch:
            parts.append(f"> {sch['exclusiveMinimum']}")
        if "maximum" in sch:
            parts.append(f"<= {sch['maximum']}")
        if "exclusiveMaximum" in sch:
            parts.append(f"< {sch['exclusiveMaximum']}")
        exp = "a number " + " and ".join(parts)
    elif v == "type":
        t = sch["type"]
        exp = f"type {' or '.join(t) if isinstance(t, list) else t}"
    elif v == "additionalProperties":
        allowed = sorted(sch.get("properties", {}))
        extra = sorted(set(inst) - set(allowed)) if isinstance(inst, dict) else []
        return (f"{where}{key}: unknown key(s) {extra}; allowed keys are {allowed}")
    elif v == "required":
        missing = [r for r in sch["required"] if not isinstance(inst, dict) or r not in inst]
        return f"{where}{key}: missing required key(s) {missing}"
    elif v in ("minItems", "maxItems"):
        n = sch.get("minItems"), sch.get("maxItems")
        exp = (f"{n[0]} items" if n[0] == n[1] else f"at least {n[0]} item(s)" if n[1] is None
               else f"at most {n[1]} item(s)" if n[0] is None
               else f"between {n[0]} and {n[1]} items")
    elif v == "minProperties":
        exp = f"at least {sch['minProperties']} entry"
    elif v == "uniqueItems":
        exp = "no repeated items"
    elif v == "minLength":
        exp = "a non-empty string"
    else:
        exp = err.message
    return f"{where}{key}: got {inst!r}, expected {exp}"


def _first_nonfinite(obj, parts=()):
    """The key path and value of the first NaN or infinite number in ``obj``, else None."""
    if isinstance(obj, float) and not np.isfinite(obj):
        return _path(parts), obj
    items = obj.items() if isinstance(obj, dict) else enumerate(obj) if isinstance(obj, list) else ()
    for k, v in items:
        hit = _first_nonfinite(v, parts + (k,))
        if hit:
            return hit
    return None


def _fill_defaults(d: dict, schema: dict) -> dict:
    """Defaults of missing keys, recursively (objects with a ``default`` are created)."""
    out = dict(d)
    props = schema.get("properties", {})
    for k, sub in props.items():
        if k not in out and "default" in sub:
            out[k] = copy.deepcopy(sub["default"])
        if isinstance(out.get(k), dict) and sub.get("type") == "object":
            out[k] = _fill_defaults(out[k], sub)
    add = schema.get("additionalProperties")
    if isinstance(add, dict) and add.get("type") == "object":
        for k, v in list(out.items()):
            if k not in props and isinstance(v, dict):
                out[k] = _fill_defaults(v, add)
    return out


#: Keys of a transfer entry whose mapping form may name a file (preset, LUT).
FILE_KEYS = ("colormap", "opacity")


def absolute_file_paths(d: Mapping, base_dir=None) -> dict:
    """A copy of a scene dict whose preset / LUT file references are absolute paths.

    A relative ``transfer.<field>.colormap.file`` or ``.opacity.file`` resolves against
    ``base_dir`` (the scene file's directory), or the working directory when None.
    """
    from .colormaps.sources import resolve_path
    out = copy.deepcopy(dict(d))
    transfer = out.get("transfer")
    if isinstance(transfer, dict):
        for tf in transfer.values():
            for k in FILE_KEYS:
                spec = tf.get(k) if isinstance(tf, dict) else None
                if isinstance(spec, dict) and isinstance(spec.get("file"), str) and spec["file"]:
                    spec["file"] = resolve_path(spec["file"], base_dir)
    return out


def referenced_files(d: Mapping) -> list[str]:
    """The preset / LUT files a (resolved) scene dict refers to, in order, without repeats."""
    out: list[str] = []
    for tf in (d.get("transfer") or {}).values():
        for k in FILE_KEYS:
            spec = tf.get(k) if isinstance(tf, dict) else None
            if isinstance(spec, dict) and isinstance(spec.get("file"), str) and spec["file"] not in out:
                out.append(spec["file"])
    return out


def _set_path(d: dict, key: str, value) -> None:
    parts = key.split(".")
    if not all(parts):
        raise SceneError(f"override key {key!r}: expected dotted names like render.step")
    cur = d
    for p in parts[:-1]:
        nxt = cur.get(p)
        if nxt is None:
            nxt = cur[p] = {}
        if not isinstance(nxt, dict):
            raise SceneError(f"override key {key!r}: {p!r} holds {nxt!r}, not a mapping")
        cur = nxt
    cur[parts[-1]] = value


class Scene:
    """A validated scene. Build with :meth:`from_yaml` or :meth:`from_dict`.

    Attributes
    ----------
    fields : list of str
        The fields read from the input.
    camera, image, render, transfer : dict
        The filled-in sections (read-only views of the canonical dict).
    """

    def __init__(self, d: Mapping[str, Any], *, source: str | None = None, base_dir=None) -> None:
        self.source = source
        self._d = self._validate(absolute_file_paths(d, base_dir), source)

    # -- construction -----------------------------------------------------------------------
    @classmethod
    def from_dict(cls, d: Mapping[str, Any], *, source: str | None = None,
                  base_dir=None) -> "Scene":
        """A scene from a dict; relative preset / LUT paths resolve against ``base_dir``
        (default: the working directory) and are stored absolute."""
        return cls(d, source=source, base_dir=base_dir)

    @classmethod
    def from_yaml(cls, path) -> "Scene":
        from .safe_yaml import YAMLInputError, read_yaml
        p = Path(path)
        try:
            d = read_yaml(p, what="scene file")
        except YAMLInputError as exc:
            raise SceneError(str(exc)) from None
        if not isinstance(d, dict):
            raise SceneError(f"{p}: expected a mapping of scene keys at the top, got {type(d).__name__}")
        return cls(d, source=str(p), base_dir=p.resolve().parent)

    def with_overrides(self, overrides: Mapping[str, Any]) -> "Scene":
        """A new scene with dotted keys replaced (``{"render.step": 0.25}``).

        String values are parsed as YAML (``"0.25"`` → 0.25, ``"[1, 0, 0]"`` → a list),
        the ``--set key=value`` semantics.
        """
        from .safe_yaml import YAMLInputError
        d = copy.deepcopy(self._d)
        for key, value in overrides.items():
            if isinstance(value, str):
                try:
                    value = yaml_load(value, source=f"override {key}={value!r}")
                except YAMLInputError as exc:
                    raise SceneError(str(exc)) from None
            cam = d.get("camera", {})
            if key in ("camera.position", "camera.focal_point"):  # switch to the explicit form
                for k in ORBIT_KEYS:
                    cam.pop(k, None)
            elif key in tuple(f"camera.{k}" for k in ORBIT_KEYS):  # switch to an orbit
                cam.pop("position", None)
                cam.pop("focal_point", None)
            _set_path(d, key, value)
        return Scene(d, source=self.source)

    @staticmethod
    def _validate(d: Mapping, source: str | None) -> dict:
        import jsonschema
        schema = load_schema()
        d = json.loads(json.dumps(d, default=_json_default))  # plain JSON types (tuples → lists)
        where = f"{source}: " if source else ""
        bad = _first_nonfinite(d)  # NaN passes "type: number"; name it before it spreads
        if bad:
            raise SceneError(f"{where}{bad[0]}: got {bad[1]!r}, expected a finite number")
        validator = jsonschema.Draft202012Validator(schema)
        err = jsonschema.exceptions.best_match(validator.iter_errors(d))
        if err is not None:
            raise SceneError(_message(err, source))
        raw_cam = d.get("camera", {})
        orbit_given = [k for k in ORBIT_KEYS if k in raw_cam]
        if raw_cam.get("position") is not None and orbit_given:
            raise SceneError(f"{where}camera: got position {raw_cam['position']} and orbit key(s) "
                             f"{orbit_given}; expected either the explicit form "
                             "(position, focal_point, view_up) or an orbit (azimuth, elevation, distance)")
        d = _fill_defaults(d, schema)
        if d["camera"].get("position") is not None:  # explicit: orbit keys do not apply
            for k in ORBIT_KEYS:
                d["camera"].pop(k, None)
        fields = d["fields"]
        for name, tf in d["transfer"].items():
            if name not in fields:
                raise SceneError(f"{where}transfer.{name}: got a transfer function for {name!r}, "
                                 f"expected one of the scene's fields {fields}")
            cf = tf.get("color_field")
            if cf is not None and cf not in fields:
                raise SceneError(f"{where}transfer.{name}.color_field: got {cf!r}, expected one of "
                                 f"the scene's fields {fields}")
            try:  # range, points and primitives (values, monotonicity, log domain)
                TransferFunction.from_dict(tf, key=f"transfer.{name}", default_unit=1.0)
                if cf is not None or tf.get("color_range") is not None:
                    TransferFunction(range=tuple(tf.get("color_range") or tf["range"]),
                                     scale=tf.get("color_scale") or tf.get("scale", "linear"),
                                     colormap=tf.get("colormap"), color=tf.get("color"),
                                     key=f"transfer.{name}.color_range")
            except TransferError as exc:
                raise SceneError(f"{where}{exc}") from None
        cam = d["camera"]
        has_explicit = cam.get("position") is not None
        if not has_explicit and cam.get("focal_point") is not None:
            raise SceneError(f"{where}camera.focal_point: got {cam['focal_point']} without "
                             "camera.position; expected camera.position too (an orbit always "
                             "looks at the volume centre)")
        r = d["render"]
        if r["mode"] == "isosurface" and r["isovalue"] is None:
            raise SceneError(f"{where}render.isovalue: got None, expected a number (required for "
                             "mode isosurface)")
        for key, plain in (("integration", "post"), ("step_mode", "fixed")):
            if r[key] != plain and r["mode"] != "composite":
                raise SceneError(f"{where}render.{key}: got {r[key]!r} with render.mode "
                                 f"{r['mode']!r}, expected {plain!r} (or render.mode composite: "
                                 f"{r['mode']} reads sample values, not integrals over segments)")
        if r["integration"] != "post" or r["step_mode"] != "fixed":
            for name, tf in d["transfer"].items():
                if r["mode"] == "composite" and (tf.get("levoy") or tf.get("triangles")):
                    raise SceneError(
                        f"{where}transfer.{name}: 2-D primitives (levoy / triangles) with "
                        f"render.integration {r['integration']!r}, render.step_mode "
                        f"{r['step_mode']!r}: expected integration post and step_mode fixed "
                        "(pre-integration and adaptive steps integrate 1-D transfer functions)")
                if r["integration"] == "preintegrated" and any(
                        tf.get(k) is not None for k in ("color_field", "color_range", "color_scale")):
                    raise SceneError(
                        f"{where}transfer.{name}: color_field / color_range / color_scale with "
                        "render.integration preintegrated: expected the colour of the entry's own "
                        "value (the table integrates one value's opacity and colour along a "
                        "segment), or render.integration post")
        try:  # shading and 2-D transfer functions: their own checks name the key path
            from .render.shading import Shading
            from .render.transfer2d import TransferFunction2D
            sh = d["shading"]
            Shading.from_config(sh if sh.get("model") != "none" else None)
            for name, tf in d["transfer"].items():
                TransferFunction2D.from_config(tf, path=f"transfer.{name}", voxel=1.0)
        except ValueError as exc:
            raise SceneError(f"{where}{exc}") from None
        # camera geometry that does not need the grid: view_up vs explicit direction, elevation
        try:
            if has_explicit:
                fp = cam["focal_point"]
                if fp is not None:
                    Camera(position=cam["position"], focal_point=fp, view_up=cam["view_up"],
                           view_angle=cam["view_angle"], projection=cam["projection"])
            else:
                orbit_camera((0.0, 0.0, 0.0), 1.0, azimuth=cam["azimuth"], elevation=cam["elevation"],
                             distance=cam["distance"], view_up=cam["view_up"],
                             view_angle=cam["view_angle"], projection=cam["projection"])
        except CameraError as exc:
            msg = str(exc)
            if not has_explicit and "parallel" in msg:
                msg = (f"camera.elevation: {cam['elevation']!r} makes camera.view_up "
                       f"{cam['view_up']} parallel to the view direction; expected |elevation| < 90 "
                       "(or another view_up)")
            raise SceneError(f"{where}{msg}") from None
        return d

    # -- accessors --------------------------------------------------------------------------
    @property
    def fields(self) -> list[str]:
        return list(self._d["fields"])

    @property
    def camera(self) -> dict:
        return self._d["camera"]

    @property
    def image(self) -> dict:
        return self._d["image"]

    @property
    def render(self) -> dict:
        return self._d["render"]

    @property
    def transfer(self) -> dict:
        return self._d["transfer"]

    @property
    def shading(self) -> dict:
        return self._d["shading"]

    @property
    def annotations(self) -> dict:
        """The ``annotations`` section (all off by default: a bare render)."""
        return self._d["annotations"]

    @property
    def strict(self) -> bool:
        """Non-finite voxels in a used field are an error (True) or empty (False)."""
        return bool(self._d.get("strict", False))

    @property
    def name(self) -> str:
        return self._d.get("name", "")

    def to_dict(self) -> dict:
        """The canonical filled-in dict (JSON-ready)."""
        return copy.deepcopy(self._d)

    def hash(self) -> str:
        """Stable 16-hex-digit digest of the canonical dict (key order independent) and of
        the contents of the preset / LUT files it refers to (an edited preset changes it)."""
        d = self.to_dict()
        files = referenced_files(d)
        if files:
            d = {"scene": d, "files": {f: hashlib.sha256(Path(f).read_bytes()).hexdigest()
                                       for f in files}}
        text = json.dumps(d, sort_keys=True, separators=(",", ":"), allow_nan=False)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def __eq__(self, other) -> bool:
        return isinstance(other, Scene) and self.to_dict() == other.to_dict()

    def __repr__(self) -> str:
        r = self.render
        return (f"Scene(fields={self.fields}, mode={r['mode']!r}, step={r['step']}, "
                f"image={self.image['width']}x{self.image['height']}, hash={self.hash()})")

    # -- things that need the grid ----------------------------------------------------------
    def camera_for(self, grid: Grid) -> Camera:
        """The explicit :class:`Camera` for a grid (orbits are relative to its bounding sphere)."""
        cam = self.camera
        center = np.asarray(grid.center)
        radius = 0.5 * float(np.linalg.norm(grid.extent))
        if not radius > 0:
            radius = grid.min_spacing
        where = f"{self.source}: " if self.source else ""
        try:
            if cam.get("position") is not None:
                fp = cam["focal_point"] if cam["focal_point"] is not None else tuple(center)
                return Camera(position=tuple(cam["position"]), focal_point=tuple(fp),
                              view_up=tuple(cam["view_up"]), view_angle=cam["view_angle"],
                              parallel_scale=cam["parallel_scale"] or radius,
                              projection=cam["projection"])
            return orbit_camera(center, radius, azimuth=cam["azimuth"], elevation=cam["elevation"],
                                distance=cam["distance"], view_up=tuple(cam["view_up"]),
                                view_angle=cam["view_angle"], parallel_scale=cam["parallel_scale"],
                                projection=cam["projection"])
        except CameraError as exc:
            raise SceneError(f"{where}{exc}") from None

    def transfer_functions(self, grid: Grid) -> dict[str, TransferFunction]:
        """Opacity-and-colour transfer function per entry of ``transfer`` (in order)."""
        out = {}
        for name, tf in self.transfer.items():
            d = dict(tf)
            if not d.get("opacity") and not d.get("primitives") \
                    and not d.get("levoy") and not d.get("triangles"):
                d["opacity"] = [[d["range"][0], 0.0], [d["range"][1], 1.0]]
            try:
                out[name] = TransferFunction.from_dict(d, key=f"transfer.{name}",
                                                       default_unit=grid.min_spacing)
            except TransferError as exc:
                raise SceneError(str(exc)) from None
        return out


def _json_default(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"{o!r} is not a scene value")
