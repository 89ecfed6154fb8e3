"""The config toolkit: schemas, validation, defaults and dotted key paths, for every config.

Scenes (:mod:`volpipe.scene`), workflow configs (:mod:`volpipe.workflow.config`), sweeps
(:mod:`volpipe.sweep`) and keyframes (:mod:`volpipe.workflow.keyframes`) are all trees of
JSON values checked against a JSON Schema (draft 2020-12) in ``volpipe/schemas/``. This
module is the one place that

- loads a schema (:func:`load_schema`) and resolves its local ``$ref`` (:func:`resolve`);
- validates a tree (:func:`validate`) and words every error in one style
  (:func:`error_message`): ``<file>: <dotted.key>: got <value>, expected <what is allowed>``;
- fills in defaults (:func:`fill_defaults`);
- reads and writes values by dotted key path (:func:`get_path`, :func:`set_path`), where
  integer parts index lists (``transfer.f.opacity.1.1``) and setting one form of the
  camera (``camera.position`` or ``camera.azimuth``) removes the other form's keys, so
  ``--set``, workflow overrides and keyframes mean the same thing.

See docs/architecture.md ("Config toolkit").
"""
from __future__ import annotations

import copy
import functools
import json
import math
from importlib import resources
from typing import Any, Mapping

from . import validated
from .errors import KeyPathError

__all__ = ["load_schema", "resolve", "format_path", "error_message", "json_default", "validate",
           "fill_defaults", "split_path", "get_path", "set_path", "apply_overrides",
           "read_mapping", "ORBIT_KEYS", "EXPLICIT_KEYS", "EXCLUSIVE_FORMS"]

#: Camera keys of the orbit form and of the explicit form of a scene's ``camera``.
ORBIT_KEYS = ("azimuth", "elevation", "distance")
EXPLICIT_KEYS = ("position", "focal_point")
#: Sections whose keys come in exclusive forms: setting a key of one form through a dotted
#: path removes the keys of the other (``{section: (form_a, form_b)}``).
EXCLUSIVE_FORMS = {"camera": (ORBIT_KEYS, EXPLICIT_KEYS)}


# --------------------------------------------------------------------------- schemas
@functools.lru_cache(maxsize=None)
def load_schema(name: str) -> dict:
    """The JSON schema ``volpipe/schemas/<name>.schema.json``, parsed once.

    Parameters
    ----------
    name : {'scene', 'config', 'sweep'}
        The schema's name.

    Returns
    -------
    dict
        The schema. Callers must not modify it (it is shared).

    Raises
    ------
    FileNotFoundError
        When volpipe ships no schema named ``name``.

    Examples
    --------
    >>> load_schema("scene")["$schema"]
    'https://json-schema.org/draft/2020-12/schema'
    """
    text = resources.files("volpipe").joinpath(f"schemas/{name}.schema.json").read_text()
    return json.loads(text)


def resolve(node: Any, root: Mapping) -> Any:
    """``node`` with its local ``$ref`` (``#/...``) replaced by the target in ``root``;
    sibling keys of the ``$ref`` override the target's.

    Parameters
    ----------
    node : JSON value
        A (sub-)schema.
    root : mapping
        The whole schema.

    Returns
    -------
    JSON value
        ``node`` itself when it has no ``$ref``.

    Raises
    ------
    ValueError
        For a ``$ref`` that is not local.

    Examples
    --------
    >>> root = {"$defs": {"n": {"type": "number"}}}
    >>> resolve({"$ref": "#/$defs/n", "minimum": 0}, root)
    {'type': 'number', 'minimum': 0}
    """
    while isinstance(node, Mapping) and "$ref" in node:
        ref = node["$ref"]
        if not ref.startswith("#/"):
            raise ValueError(f"schema: only local $ref supported, got {ref!r}")
        target: Any = root
        for part in ref[2:].split("/"):
            target = target[part]
        node = {**target, **{k: v for k, v in node.items() if k != "$ref"}}
    return node


# --------------------------------------------------------------------------- messages
def format_path(parts) -> str:
    """``['transfer', 'f', 'opacity', 1]`` → ``'transfer.f.opacity[1]'``, the form every
    volpipe message uses (``'(top level)'`` when empty; :func:`set_path` takes
    ``transfer.f.opacity.1``).

    Parameters
    ----------
    parts : iterable of str or int
        Keys and list indices.

    Returns
    -------
    str

    Examples
    --------
    >>> format_path(["transfer", "f", "opacity", 1]), format_path([])
    ('transfer.f.opacity[1]', '(top level)')
    """
    out = ""
    for p in parts:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out or "(top level)"


# JSON-schema type names, bool before int (a bool is an int in Python)
_JSON_TYPES = ((bool, "boolean"), (int, "integer"), (float, "number"), (str, "string"),
               (list, "array"), (dict, "object"))


def _describe_type(value) -> str:
    """The JSON type name of a Python value (``'null'``, ``'boolean'``, ``'array'``, ...)."""
    if value is None:
        return "null"
    return next((name for t, name in _JSON_TYPES if isinstance(value, t)), type(value).__name__)


def _bounds(sch: Mapping) -> str:
    parts = []
    for k, op in (("minimum", ">="), ("exclusiveMinimum", ">"), ("maximum", "<="),
                  ("exclusiveMaximum", "<")):
        if k in sch:
            parts.append(f"{op} {sch[k]}")
    return "a number " + " and ".join(parts)


def _count(sch: Mapping) -> str:
    lo, hi = sch.get("minItems"), sch.get("maxItems")
    return (f"{lo} items" if lo == hi else f"at least {lo} item(s)" if hi is None
            else f"at most {hi} item(s)" if lo is None else f"between {lo} and {hi} items")


def _deepest(errors):
    """The most specific error: deepest in the instance; a type mismatch only when nothing
    else went wrong there (the value's own checks say more)."""
    return max(errors, key=lambda e: (len(list(e.absolute_path)), e.validator != "type"))


def error_message(err, root: Mapping | None = None, *, source: str | None = None,
                  at: str = "") -> str:
    """One line from a :class:`jsonschema.ValidationError`: where, what, what is allowed.

    Parameters
    ----------
    err : jsonschema.ValidationError
        The error.
    root : mapping, optional
        The whole schema (to resolve ``$ref`` in the forms of a ``oneOf``).
    source : str, optional
        The file the tree came from; it starts the message.
    at : str, optional
        The dotted key of the validated tree inside a larger one (``'transfer.f'``).

    Returns
    -------
    str
        ``'<source>: <dotted.key>: got <value>, expected <what is allowed>'`` (unknown and
        missing keys: ``'<key>: unknown key(s) [...]; allowed keys are [...]'`` and
        ``'<key>: missing required key(s) [...]'``).

    Examples
    --------
    >>> import jsonschema
    >>> sch = {"type": "object", "properties": {"step": {"type": "number", "minimum": 0}}}
    >>> err = next(jsonschema.Draft202012Validator(sch).iter_errors({"step": -1}))
    >>> error_message(err, source="s.yaml")
    's.yaml: step: got -1, expected a number >= 0'
    """
    key = format_path((at.split(".") if at else []) + list(err.absolute_path))
    where = f"{source}: " if source else ""
    v, inst = err.validator, err.instance
    sch = err.schema if isinstance(err.schema, Mapping) else {}
    if v == "additionalProperties":
        allowed = sorted(sch.get("properties", {}))
        extra = sorted(set(inst) - set(allowed)) if isinstance(inst, dict) else []
        allow = f"allowed keys are {allowed}" if allowed else "no keys are allowed here"
        return f"{where}{key}: unknown key(s) {extra}; {allow}"
    if v == "required":
        missing = [r for r in err.validator_value if not isinstance(inst, dict) or r not in inst]
        return f"{where}{key}: missing required key(s) {missing}"
    if v == "oneOf" and err.context:
        # The error of an alternative whose type matches the value says most: drop every
        # alternative with a type error (its other errors are beside the point).
        wrong = {e.relative_schema_path[0] for e in err.context
                 if e.validator == "type" and len(e.relative_schema_path) == 2}
        specific = [e for e in err.context if e.validator != "type"
                    and (not e.relative_schema_path or e.relative_schema_path[0] not in wrong)]
        if specific:
            return error_message(_deepest(specific), root, source=source, at=at)
        forms = [resolve(alt, root or {}).get("description") or resolve(alt, root or {}).get("type")
                 for alt in err.validator_value]
        exp = f"one of the forms {forms}"
    elif v == "enum":
        exp = f"one of {list(err.validator_value)}"
    elif v == "const":
        exp = repr(err.validator_value)
    elif v in ("minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum"):
        exp = _bounds(sch)
    elif v == "type":
        want = err.validator_value
        want = " or ".join(want) if isinstance(want, list) else want
        return f"{where}{key}: got {inst!r} ({_describe_type(inst)}), expected type {want}"
    elif v in ("minItems", "maxItems"):
        exp = _count(sch)
    elif v == "minProperties":
        exp = f"at least {err.validator_value} entry"
    elif v == "uniqueItems":
        exp = "no repeated items"
    elif v == "minLength":
        exp = "a non-empty string"
    elif v == "pattern":
        exp = f"a string matching {err.validator_value!r}"
    elif v == "propertyNames":
        exp = "a key of letters, digits, '-' or '_'"
    elif v in ("not", "if", "then", "else", "allOf", "anyOf", "dependentRequired",
               "dependentSchemas") and sch.get("description"):
        exp = sch["description"]  # a rule spelled in the schema: its description says it
    else:
        exp = err.message
    return f"{where}{key}: got {inst!r}, expected {exp}"


def json_default(o):
    """JSON for NumPy values (``json.dumps(..., default=json_default)``): scalars become
    numbers and arrays lists (anything with ``tolist``); ``TypeError`` otherwise.

    Parameters
    ----------
    o : object
        A value :mod:`json` cannot encode itself.

    Returns
    -------
    JSON value

    Raises
    ------
    TypeError
        For a value without ``tolist``.

    Examples
    --------
    >>> import json, numpy as np
    >>> json.dumps({"a": np.arange(2), "x": np.float32(0.5)}, default=json_default)
    '{"a": [0, 1], "x": 0.5}'
    """
    if hasattr(o, "tolist") and callable(o.tolist):
        return o.tolist()
    raise TypeError(f"{o!r} ({type(o).__name__}) is not JSON")


def _first_nonfinite(obj, parts=()):
    """``(dotted key, value)`` of the first NaN or infinite number in a tree, else None
    (a NaN passes ``type: number``; name it before it spreads)."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return format_path(parts), obj
    items = obj.items() if isinstance(obj, dict) else enumerate(obj) if isinstance(obj, list) else ()
    for k, v in items:
        hit = _first_nonfinite(v, parts + (k,))
        if hit:
            return hit
    return None


def validate(tree: Any, schema: Mapping, *, source: str | None = None, at: str = "",
             error: type[Exception] = ValueError, finite: bool = False) -> None:
    """Check ``tree`` against ``schema``; raise ``error`` with :func:`error_message`'s line.

    Parameters
    ----------
    tree : JSON value
        The parsed config (mappings, lists, numbers, strings).
    schema : mapping
        A JSON schema, draft 2020-12 (see :func:`load_schema`).
    source : str, optional
        The file the tree came from (starts the message).
    at : str, optional
        The dotted key of ``tree`` inside a larger config (starts every key named).
    error : exception type
        What to raise (:class:`~volpipe.errors.SceneError`, ``ConfigError``, ...).
    finite : bool
        Also refuse NaN and infinite numbers anywhere in the tree.

    Raises
    ------
    error
        On the most specific error (the deepest in the tree), with ``(and N more
        error(s))`` when there are others.

    Notes
    -----
    A plain JSON tree that passed the same schema before, in any process of this user, is
    not validated again (:mod:`volpipe.validated`: no ``jsonschema`` import); the NaN
    check of ``finite`` runs every time.

    Examples
    --------
    >>> validate({"step": 1}, {"properties": {"step": {"type": "number"}}})
    >>> validate({"step": "x"}, {"properties": {"step": {"type": "number"}}})
    Traceback (most recent call last):
    ...
    ValueError: step: got 'x' (string), expected type number
    """
    where = f"{source}: " if source else ""
    if finite:
        bad = _first_nonfinite(tree, tuple(at.split(".")) if at else ())
        if bad:
            raise error(f"{where}{bad[0]}: got {bad[1]!r}, expected a finite number")
    memo = validated.key(tree, schema)
    if validated.known(memo):  # this very tree passed this very schema before
        return
    import jsonschema
    errors = list(jsonschema.Draft202012Validator(schema).iter_errors(tree))
    if errors:
        more = f" (and {len(errors) - 1} more error(s))" if len(errors) > 1 else ""
        raise error(error_message(_deepest(errors), schema, source=source, at=at) + more)
    validated.remember(memo)


def fill_defaults(tree: Any, schema: Mapping, root: Mapping | None = None) -> Any:
    """A deep copy of ``tree`` with every missing key that has a schema ``default`` set.

    Mappings are completed key by key through ``properties`` and ``additionalProperties``,
    list items through ``items``; local ``$ref`` are followed. A default that is itself
    a mapping is completed too.

    Parameters
    ----------
    tree : JSON value
        The validated config.
    schema : mapping
        The schema (or the sub-schema of ``tree``).
    root : mapping, optional
        The whole schema, for ``$ref`` (default: ``schema``).

    Returns
    -------
    JSON value
        The completed copy; ``tree`` is not modified.

    Examples
    --------
    >>> sch = {"properties": {"render": {"type": "object", "default": {},
    ...        "properties": {"step": {"default": 0.5}}}}}
    >>> fill_defaults({}, sch)
    {'render': {'step': 0.5}}
    """
    root = schema if root is None else root
    return _fill(copy.deepcopy(tree), schema, root)


def _fill(node, sch, root):
    sch = resolve(sch, root)
    if not _one_form(node, sch):
        return node
    if isinstance(node, dict):
        props = sch.get("properties", {})
        for k, sub in props.items():
            sub_r = resolve(sub, root)
            if k not in node and "default" in sub_r:
                node[k] = copy.deepcopy(sub_r["default"])
        extra = sch.get("additionalProperties")
        for k, v in node.items():
            sub = props.get(k, extra if isinstance(extra, Mapping) else None)
            if sub is not None:
                node[k] = _fill(v, sub, root)
    elif isinstance(node, list) and isinstance(sch.get("items"), Mapping):
        node[:] = [_fill(v, sch["items"], root) for v in node]
    return node


def _one_form(node, sch) -> bool:
    """Whether ``sch`` describes ``node`` with one type only: a value that may take several
    forms (``type: [string, object]``) is kept as given, its form's keys unfilled."""
    want = {dict: "object", list: "array"}.get(type(node))
    return want is not None and sch.get("type", want) == want


# --------------------------------------------------------------------------- files
def read_mapping(path, *, what: str, error: type[Exception] = ValueError,
                 missing_is_error: bool = False, empty_is_mapping: bool = False) -> dict:
    """Parse a YAML file that must hold a mapping, with volpipe's safe loader
    (:func:`volpipe.safe_yaml.read_yaml`: YAML 1.2 floats, no duplicate keys, bombs or tags).

    Parameters
    ----------
    path : path-like
        The file.
    what : str
        What the file is (``'scene file'``), for messages.
    error : exception type
        What to raise for YAML the loader refuses or a top level that is not a mapping.
    missing_is_error : bool
        Raise ``error`` (not :class:`FileNotFoundError`) for a missing file.
    empty_is_mapping : bool
        An empty file is ``{}`` (else an error).

    Returns
    -------
    dict
        The file's top-level mapping (``{}`` for an empty file with ``empty_is_mapping``).

    Raises
    ------
    error
        Naming the file, what was found and what was expected.
    FileNotFoundError
        For a missing file, unless ``missing_is_error``.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "s.yaml"
    >>> _ = p.write_text("render: {step: 0.25}")
    >>> read_mapping(p, what="scene file")
    {'render': {'step': 0.25}}
    """
    from .safe_yaml import YAMLInputError, read_yaml
    try:
        data = read_yaml(path, what=what)
    except FileNotFoundError as exc:
        if missing_is_error:
            raise error(str(exc)) from None
        raise
    except YAMLInputError as exc:
        raise error(str(exc)) from None
    if data is None and empty_is_mapping:
        data = {}
    if not isinstance(data, dict):
        raise error(f"{what} {str(path)!r}: expected a mapping of keys at the top, got "
                    f"{_describe_type(data)}")
    return data


# --------------------------------------------------------------------------- key paths
def split_path(path: str, *, error: type[Exception] = KeyPathError) -> list[str | int]:
    """``'transfer.v02.opacity.points.1.0'`` → ``['transfer', 'v02', 'opacity', 'points', 1, 0]``.

    Parameters
    ----------
    path : str
        Dotted key path; parts made of digits (optionally ``-``) are list indices.
    error : exception type
        What to raise.

    Returns
    -------
    list of str or int

    Raises
    ------
    error
        For an empty path or an empty part (``'render..step'``).

    Examples
    --------
    >>> split_path("transfer.f.opacity.-1.1")
    ['transfer', 'f', 'opacity', -1, 1]
    """
    if not isinstance(path, str) or not path or any(p == "" for p in path.split(".")):
        raise error(f"key path {path!r} is not valid; expected dot-separated names like "
                    "'render.step' or 'transfer.v02.opacity.points.1.1'")
    return [int(p) if p.lstrip("-").isdigit() else p for p in path.split(".")]


def _index(node: list, part: int, path: str, parts, error) -> int:
    """``part`` when it indexes ``node`` (the list at ``parts``), else ``error``."""
    if not -len(node) <= part < len(node):
        raise error(f"key path {path!r}: index {part} out of range for "
                    f"{format_path(parts)!r} (a list of {len(node)} items)")
    return part


def _key(node: dict, part):
    """The mapping key a path part names: an integer part also matches the string key."""
    return part if not isinstance(part, int) or part in node else str(part)


def get_path(tree: Any, path: str, *, error: type[Exception] = KeyPathError) -> Any:
    """The value at a dotted ``path`` (integer parts index lists).

    Parameters
    ----------
    tree : JSON value
        The config tree.
    path : str
        Dotted key path (``'render.step'``, ``'transfer.f.opacity.1.1'``).
    error : exception type
        What to raise.

    Returns
    -------
    JSON value
        The value there (not a copy).

    Raises
    ------
    error
        Naming the path, the part that is missing and what is there.

    Examples
    --------
    >>> get_path({"a": {"b": [10, 20]}}, "a.b.1")
    20
    """
    parts = split_path(path, error=error)
    node = tree
    for i, part in enumerate(parts):
        here = format_path(parts[:i])
        if isinstance(node, Mapping):
            if _key(node, part) not in node:
                raise error(f"key path {path!r}: {here!r} has no key {part!r}; "
                            f"it has {sorted(map(str, node))}")
            node = node[_key(node, part)]
        elif isinstance(node, list) and isinstance(part, int):
            node = node[_index(node, part, path, parts[:i], error)]
        else:
            raise error(f"key path {path!r}: {here!r} is a {type(node).__name__}, "
                        f"cannot take {part!r}")
    return node


def set_path(tree: dict, path: str, value: Any, *, error: type[Exception] = KeyPathError) -> None:
    """Set the value at a dotted ``path`` in place.

    Missing (or null) mappings on the way are created; integer parts index lists (which
    must already hold that item). Setting a key of one form of a section in
    :data:`EXCLUSIVE_FORMS` removes the keys of its other form: ``camera.position`` or
    ``camera.focal_point`` turns an orbit camera into an explicit one, ``camera.azimuth``,
    ``.elevation`` or ``.distance`` an explicit camera into an orbit. The value is copied.

    Parameters
    ----------
    tree : dict
        The config tree, modified in place.
    path : str
        Dotted key path (``'render.step'``, ``'transfer.f.opacity.1.1'``).
    value : JSON value
        The new value.
    error : exception type
        What to raise.

    Raises
    ------
    error
        For an invalid path, an index out of range, or a part that meets a value that
        holds no keys (a number, a string).

    Examples
    --------
    >>> t = {"camera": {"azimuth": 30}, "transfer": {"f": {"opacity": [[0, 0], [1, 1]]}}}
    >>> set_path(t, "transfer.f.opacity.1.1", 0.5)
    >>> set_path(t, "camera.position", [0, 0, 10])
    >>> t
    {'camera': {'position': [0, 0, 10]}, 'transfer': {'f': {'opacity': [[0, 0], [1, 0.5]]}}}
    """
    parts = split_path(path, error=error)
    node: Any = tree
    for i, part in enumerate(parts[:-1]):
        if isinstance(node, dict):
            key = _key(node, part)
            if node.get(key) is None:
                node[key] = {}
            node = node[key]
        elif isinstance(node, list) and isinstance(part, int):
            node = node[_index(node, part, path, parts[:i], error)]
        else:
            raise error(f"key path {path!r}: {format_path(parts[:i])!r} holds "
                        f"{node!r}, which cannot hold keys")
        if i == 0 and len(parts) == 2 and part in EXCLUSIVE_FORMS and isinstance(node, dict):
            for form, other in (EXCLUSIVE_FORMS[part], EXCLUSIVE_FORMS[part][::-1]):
                if parts[1] in form:
                    for k in other:
                        node.pop(k, None)
    last = parts[-1]
    if isinstance(node, dict):
        node[_key(node, last)] = copy.deepcopy(value)
    elif isinstance(node, list) and isinstance(last, int):
        node[_index(node, last, path, parts[:-1], error)] = copy.deepcopy(value)
    else:
        raise error(f"key path {path!r}: {format_path(parts[:-1])!r} holds {node!r}, "
                    "which cannot hold keys")


def apply_overrides(tree: Mapping, overrides: Mapping[str, Any], *,
                    error: type[Exception] = KeyPathError) -> dict:
    """A deep copy of ``tree`` with each dotted path of ``overrides`` set, in order
    (:func:`set_path`).

    Parameters
    ----------
    tree : mapping
        The config tree (not modified).
    overrides : mapping of str to JSON value
        Dotted key path → value.
    error : exception type
        What to raise.

    Returns
    -------
    dict
        The new tree (a deep copy of ``tree``; override values are stored as given).

    Raises
    ------
    error
        As :func:`set_path`.

    Examples
    --------
    >>> apply_overrides({"camera": {"azimuth": 30}}, {"camera.position": [0, 0, 5]})
    {'camera': {'position': [0, 0, 5]}}
    """
    out = copy.deepcopy(dict(tree))
    for path, value in overrides.items():
        set_path(out, path, value, error=error)
    return out
