"""Scenes: the validated description of one render (YAML file, dict or object).

A scene is checked against ``volpipe/schemas/scene.schema.json`` (JSON Schema
2020-12, every key with description and default); defaults are filled in, so
:meth:`Scene.to_dict` is the complete canonical form and :meth:`Scene.hash` a
stable digest of it. Errors are :class:`SceneError` naming the key path
(``render.step``), the value found and what is allowed.
"""
from __future__ import annotations

import copy
import hashlib
import json
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from . import configkit
from .configkit import EXPLICIT_KEYS, ORBIT_KEYS  # noqa: F401 (re-exported)
from .render.camera import Camera, CameraError, orbit_camera
from .render.transfer import TransferError, TransferFunction
from .errors import SceneError
from .volume import Grid

__all__ = ["Scene", "SceneError", "load_schema", "absolute_file_paths", "referenced_files",
           "scene_yaml_dict", "gradient_fields"]



def yaml_load(text: str, *, source: str = "<yaml>"):
    """Parse YAML with volpipe's one safe loader (:func:`volpipe.safe_yaml.load_yaml`).

    Parameters
    ----------
    text : str
        The document.
    source : str
        What to call it in errors (a file name, ``--set camera.azimuth``).

    Returns
    -------
    object
        Plain Python data; ``None`` for an empty document.

    Raises
    ------
    YAMLInputError
        For YAML the safe loader refuses (the message gives the source and line).
    """
    from .safe_yaml import load_yaml
    return load_yaml(text, source=source)


def scene_yaml_dict(text: str, source: str) -> dict:
    """The mapping of a scene's YAML text (SceneError naming ``source`` if it is not one).

    Parameters
    ----------
    text : str or bytes
        YAML (volpipe's safe loader).
    source : str
        Where the text came from, for messages.

    Returns
    -------
    dict
        The unvalidated scene keys.

    Raises
    ------
    SceneError
        For YAML the loader refuses or a top level that is not a mapping.

    Examples
    --------
    >>> scene_yaml_dict("fields: [f]\\ntransfer: {f: {range: [0, 1]}}", "s.yaml")["fields"]
    ['f']
    """
    from .safe_yaml import YAMLInputError
    try:
        d = yaml_load(text, source=source)
    except YAMLInputError as exc:
        raise SceneError(str(exc)) from None
    if not isinstance(d, dict):
        raise SceneError(f"{source}: expected a mapping of scene keys at the top, got {type(d).__name__}")
    return d


def load_schema() -> dict:
    """The scene JSON schema (``volpipe/schemas/scene.schema.json``, a shared dict).

    Returns
    -------
    dict
        The parsed schema; do not modify it.

    Examples
    --------
    >>> load_schema()["properties"]["render"]["properties"]["step"]["default"]
    0.5
    """
    return configkit.load_schema("scene")


#: Keys of a transfer entry whose mapping form may name a file (preset, LUT).
FILE_KEYS = ("colormap", "opacity")


def absolute_file_paths(d: Mapping, base_dir=None) -> dict:
    """A copy of a scene dict whose preset / LUT file references are absolute paths.

    A relative ``transfer.<field>.colormap.file`` or ``.opacity.file`` resolves against
    ``base_dir`` (the scene file's directory), or the working directory when None.

    Parameters
    ----------
    d : mapping
        Scene keys (not modified).
    base_dir : path-like, optional
        Directory of relative paths.

    Returns
    -------
    dict

    Examples
    --------
    >>> d = {"transfer": {"f": {"colormap": {"file": "p.json"}}}}
    >>> absolute_file_paths(d, "/data")["transfer"]["f"]["colormap"]["file"]
    '/data/p.json'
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
    """The preset / LUT files a (resolved) scene dict refers to, in order, without repeats.

    Parameters
    ----------
    d : mapping
        Scene keys, paths already absolute (:func:`absolute_file_paths`).

    Returns
    -------
    list of str

    Examples
    --------
    >>> referenced_files({"transfer": {"f": {"colormap": {"file": "/a.json"},
    ...                                      "opacity": {"file": "/a.json"}}}})
    ['/a.json']
    """
    out: list[str] = []
    for tf in (d.get("transfer") or {}).values():
        for k in FILE_KEYS:
            spec = tf.get(k) if isinstance(tf, dict) else None
            if isinstance(spec, dict) and isinstance(spec.get("file"), str) and spec["file"] not in out:
                out.append(spec["file"])
    return out


def _section(name: str, doc: str) -> property:
    """A read-only property returning the filled-in section ``name`` of a scene."""
    return property(lambda self: self._d[name], doc=doc)


class Scene:
    """A validated scene: everything one render needs. Build with :meth:`from_yaml` or
    :meth:`from_dict`.

    Parameters
    ----------
    d : mapping
        The scene's keys (``volpipe/schemas/scene.schema.json``); missing keys get their
        defaults. Lengths in voxels of the smallest grid spacing, angles in degrees,
        colours linear RGB in [0, 1].
    source : str, optional
        The file the scene came from (starts every error message).
    base_dir : path-like, optional
        Directory against which relative preset / LUT paths resolve (default: the
        working directory); they are stored absolute.

    Attributes
    ----------
    fields : list of str
        The fields read from the input.
    camera, image, render, transfer, shading, annotations : dict
        The filled-in sections (views of the canonical dict; do not modify).

    Raises
    ------
    SceneError
        For any value the schema or the cross-checks refuse; the message names the
        file, the key path, the value found and what is allowed.

    Examples
    --------
    >>> s = Scene.from_dict({"fields": ["v02"], "transfer": {"v02": {"range": [0, 1]}}})
    >>> s.render["step"], s.image["width"]
    (0.5, 512)
    >>> s.with_overrides({"render.step": "0.25"}).render["step"]
    0.25
    """

    def __init__(self, d: Mapping[str, Any], *, source: str | None = None, base_dir=None) -> None:
        self.source = source
        self._d = self._validate(absolute_file_paths(d, base_dir), source)

    # -- construction -----------------------------------------------------------------------
    @classmethod
    def from_dict(cls, d: Mapping[str, Any], *, source: str | None = None,
                  base_dir=None) -> "Scene":
        """A scene from a dict; relative preset / LUT paths resolve against ``base_dir``
        (default: the working directory) and are stored absolute.

        Parameters
        ----------
        d : mapping
            The scene's keys; missing keys get their schema defaults.
        source : str, optional
            Where the dict came from, for error messages.
        base_dir : path-like, optional
            Directory of relative preset / LUT paths.

        Returns
        -------
        Scene
            Validated against the scene schema, defaults filled.

        Raises
        ------
        SceneError
            Naming the key path, the value and what is allowed.

        Examples
        --------
        >>> Scene.from_dict({"fields": ["f"], "transfer": {"f": {"range": [0, 1]}}}).fields
        ['f']
        """
        return cls(d, source=source, base_dir=base_dir)

    @classmethod
    def from_yaml(cls, path) -> "Scene":
        """A scene from a YAML file (volpipe's safe loader); relative preset / LUT paths
        resolve against the file's directory.

        Parameters
        ----------
        path : path-like
            The scene file.

        Returns
        -------
        Scene
            Validated, defaults filled; its ``source`` is the file's path.

        Raises
        ------
        SceneError
            For YAML the safe loader refuses, a top level that is not a mapping, or a bad
            value (naming the file and key).
        FileNotFoundError
            When the file is missing.

        Examples
        --------
        >>> Scene.from_yaml("configs/scenes/temperature_mip.yaml").render["mode"]  # doctest: +SKIP
        'mip'
        """
        p = Path(path)
        d = configkit.read_mapping(p, what="scene file", error=SceneError)
        return cls(d, source=str(p), base_dir=p.resolve().parent)

    def with_overrides(self, overrides: Mapping[str, Any]) -> "Scene":
        """A new scene with dotted keys replaced (``{"render.step": 0.25}``).

        String values are parsed as YAML (``"0.25"`` → 0.25, ``"[1, 0, 0]"`` → a list),
        the ``--set key=value`` semantics. Keys are set by :func:`volpipe.configkit.set_path`
        (the workflow's and the keyframes' setter too): integer parts index lists
        (``transfer.f.opacity.1.1``), and ``camera.position`` / ``camera.azimuth`` switch
        the camera between its explicit and orbit forms.

        Parameters
        ----------
        overrides : mapping of str to value
            Dotted key path → new value (a string is parsed as YAML).

        Returns
        -------
        Scene
            A new, validated scene; this one is unchanged.

        Raises
        ------
        SceneError
            For an invalid key path or a value the scene refuses.

        Examples
        --------
        >>> s = Scene.from_dict({"fields": ["f"], "transfer": {"f": {"range": [0, 1]}}})
        >>> e = s.with_overrides({"camera.position": "[0, 0, 10]"})
        >>> e.camera["position"], "azimuth" in e.camera
        ([0, 0, 10], False)
        """
        from .safe_yaml import YAMLInputError
        d = copy.deepcopy(self._d)
        for key, value in overrides.items():
            if isinstance(value, str):
                try:
                    value = yaml_load(value, source=f"override {key}={value!r}")
                except YAMLInputError as exc:
                    raise SceneError(str(exc)) from None
            # one setter for --set, workflow overrides and keyframes: list indices, and
            # camera.position / camera.azimuth switch the camera's form
            configkit.set_path(d, key, value, error=SceneError)
        return Scene(d, source=self.source)

    @staticmethod
    def _validate(d: Mapping, source: str | None) -> dict:
        schema = load_schema()
        d = json.loads(json.dumps(d, default=configkit.json_default))  # plain JSON types (tuples → lists)
        where = f"{source}: " if source else ""
        configkit.validate(d, schema, source=source, error=SceneError, finite=True)
        raw_cam = d.get("camera", {})
        orbit_given = [k for k in ORBIT_KEYS if k in raw_cam]
        if raw_cam.get("position") is not None and orbit_given:
            raise SceneError(f"{where}camera: got position {raw_cam['position']} and orbit key(s) "
                             f"{orbit_given}; expected either the explicit form "
                             "(position, focal_point, view_up) or an orbit (azimuth, elevation, distance)")
        d = configkit.fill_defaults(d, schema)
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
        """The fields the scene renders, in order (a copy of ``fields``)."""
        return list(self._d["fields"])

    camera = _section("camera", "The ``camera`` section (orbit or explicit form).")
    image = _section("image", "The ``image`` section (size in pixels, background, supersampling).")
    render = _section("render", "The ``render`` section (mode, step in voxels, precision, ...).")
    transfer = _section("transfer", "The ``transfer`` section: one entry per field.")
    shading = _section("shading", "The ``shading`` section (``model: none`` when unshaded).")
    annotations = _section("annotations",
                           "The ``annotations`` section (all off by default: a bare render).")

    @property
    def strict(self) -> bool:
        """Non-finite voxels in a used field are an error (True) or empty (False)."""
        return bool(self._d.get("strict", False))

    @property
    def name(self) -> str:
        """The scene's ``name`` (``''`` when unset)."""
        return self._d.get("name", "")

    def to_dict(self) -> dict:
        """The canonical filled-in dict (JSON-ready; a copy).

        Returns
        -------
        dict
            Every key of the schema, defaults filled in.

        Examples
        --------
        >>> d = Scene.from_dict({"fields": ["f"], "transfer": {"f": {"range": [0, 1]}}}).to_dict()
        >>> Scene.from_dict(d).to_dict() == d
        True
        """
        return copy.deepcopy(self._d)

    def hash(self) -> str:
        """Stable 16-hex-digit digest of the canonical dict (key order independent) and of
        the contents of the preset / LUT files it refers to (an edited preset changes it).

        Returns
        -------
        str
            16 hexadecimal digits (a SHA-256 prefix).

        Examples
        --------
        >>> a = Scene.from_dict({"fields": ["f"], "transfer": {"f": {"range": [0, 1]}}})
        >>> len(a.hash()), a.hash() == a.with_overrides({"render.step": 0.5}).hash()
        (16, True)
        """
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
        """The explicit :class:`Camera` for a grid (orbits are relative to its bounding sphere).

        Parameters
        ----------
        grid : Grid
            The grid rendered: an orbit's centre is its centre, its distance in units of
            the bounding sphere's radius (half the diagonal, world units).

        Returns
        -------
        Camera

        Raises
        ------
        SceneError
            When the camera is degenerate for this grid (naming the scene file).

        Examples
        --------
        >>> from volpipe import Grid
        >>> s = Scene.from_dict({"fields": ["f"], "transfer": {"f": {"range": [0, 1]}},
        ...                      "camera": {"azimuth": 0, "elevation": 0, "distance": 2}})
        >>> s.camera_for(Grid((3, 3, 3), (0, 0, 0), (1, 1, 1))).focal_point
        (1.0, 1.0, 1.0)
        """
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
        """Opacity-and-colour transfer function per entry of ``transfer`` (in order).

        Parameters
        ----------
        grid : Grid
            Its smallest spacing is the default opacity unit (world units).

        Returns
        -------
        dict of str to TransferFunction
            Field name → its 1-D transfer function (default opacity unit: the grid's
            smallest spacing).

        Raises
        ------
        SceneError
            For a transfer value the transfer function refuses.

        Examples
        --------
        >>> from volpipe import Grid
        >>> s = Scene.from_dict({"fields": ["f"], "transfer": {"f": {"range": [0, 1]}}})
        >>> s.transfer_functions(Grid((3, 3, 3), (0, 0, 0), (0.5, 1, 1)))["f"].opacity_unit
        0.5
        """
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


def gradient_fields(scene: "Scene | Mapping") -> list[str]:
    """The transfer entries whose field gradient a render of ``scene`` reads.

    The one rule for the renderer (which computes only these) and the workflow (which
    caches only these): in ``composite`` mode, every entry when the scene is shaded, else
    the entries with 2-D (``levoy`` / ``triangles``) opacity; in ``isosurface`` mode, the
    first entry's field when shaded (its normal); in ``mip``, ``minip`` and ``average``
    mode, none (they neither shade nor use 2-D transfer functions).

    Parameters
    ----------
    scene : Scene or mapping
        A scene, or a scene dict (its defaults are filled in; it is not validated).

    Returns
    -------
    list of str
        Transfer entry names (= field names), in the scene's order.

    Examples
    --------
    >>> d = {"fields": ["a", "b"], "transfer": {"a": {"range": [0, 1]},
    ...      "b": {"range": [0, 1], "levoy": [{"value": 0.5, "radius": 1}]}}}
    >>> gradient_fields(d)
    ['b']
    >>> gradient_fields({**d, "shading": {"model": "phong"}})
    ['a', 'b']
    >>> gradient_fields({**d, "shading": {"model": "phong"}, "render": {"mode": "mip"}})
    []
    """
    d = scene.to_dict() if isinstance(scene, Scene) else configkit.fill_defaults(
        dict(scene), load_schema())
    entries = list(d.get("transfer") or {})
    shaded = (d.get("shading") or {}).get("model", "phong") != "none"
    mode = d["render"]["mode"]
    if mode == "composite":
        return [n for n in entries
                if shaded or (d["transfer"][n] or {}).get("levoy") or (d["transfer"][n] or {}).get("triangles")]
    if mode == "isosurface" and shaded and entries:
        return entries[:1]
    return []
