"""Workflow configuration: load, validate against the JSON schema, fill defaults.

The schema (``volpipe/schemas/config.schema.json``, draft 2020-12) gives every key a
description and a default. :func:`validate_config` checks a config against it and
raises :class:`ConfigError` whose message names the key path, the value found and
what is allowed; :func:`fill_defaults` completes a config with the schema's
defaults (what ``snakemake.utils.validate(..., set_default=True)`` also does, but
usable outside Snakemake). :func:`load_config` does both and then checks what a
schema cannot: that scene files exist and parse, that scenes name existing runs,
that ranges and keyframes refer to fields the scene uses.
"""
from __future__ import annotations

import copy
import json
import os
from functools import lru_cache
from pathlib import Path
from typing import Any, Mapping

__all__ = ["ConfigError", "SCHEMA_PATH", "schema", "validate_config", "fill_defaults",
           "load_config", "read_yaml", "config_name", "format_path"]

SCHEMA_PATH = Path(__file__).resolve().parents[1] / "schemas" / "config.schema.json"


class ConfigError(ValueError):
    """A configuration value that is missing, of the wrong type or not allowed."""


@lru_cache(maxsize=1)
def schema() -> dict:
    """The config JSON schema (parsed once)."""
    with open(SCHEMA_PATH, encoding="utf-8") as fh:
        return json.load(fh)


def format_path(path) -> str:
    """``['scenes', 'water', 'ranges']`` → ``'scenes.water.ranges'`` (``'<top>'`` if empty)."""
    parts = [str(p) for p in path]
    return ".".join(parts) if parts else "<top level>"


def _resolve(node: Mapping, root: Mapping) -> Mapping:
    while isinstance(node, Mapping) and "$ref" in node:
        ref = node["$ref"]
        if not ref.startswith("#/"):
            raise ValueError(f"schema: only local $ref supported, got {ref!r}")
        target: Any = root
        for part in ref[2:].split("/"):
            target = target[part]
        node = {**target, **{k: v for k, v in node.items() if k != "$ref"}}
    return node


# JSON-schema type names, bool before int (a bool is an int in Python)
_JSON_TYPES = ((bool, "boolean"), (int, "integer"), (float, "number"), (str, "string"),
               (list, "array"), (dict, "object"))


def _describe_type(value) -> str:
    if value is None:
        return "null"
    return next((name for t, name in _JSON_TYPES if isinstance(value, t)), type(value).__name__)


def _message(err, root_schema) -> str:
    """One line: key path, value found, what is allowed."""
    path = list(err.absolute_path)
    value = err.instance
    v = err.validator
    sch = err.schema if isinstance(err.schema, Mapping) else {}
    where = f"config key '{format_path(path)}'"
    if v == "additionalProperties":
        allowed = sorted(sch.get("properties", {}))
        extra = sorted(set(value) - set(allowed)) if isinstance(value, dict) else []
        names = ", ".join(repr(e) for e in extra)
        allow = f"allowed keys: {', '.join(allowed)}" if allowed else "no keys are allowed here"
        return f"{where}: unknown key {names}; {allow}"
    if v == "required":
        missing = [k for k in err.validator_value if not (isinstance(value, dict) and k in value)]
        return f"{where}: missing required key {', '.join(repr(m) for m in missing)}"
    if v == "enum":
        return f"{where}: value {value!r} is not allowed; expected one of {list(err.validator_value)}"
    if v == "type":
        want = err.validator_value
        want = " or ".join(want) if isinstance(want, list) else want
        return f"{where}: value {value!r} has type {_describe_type(value)}; expected {want}"
    if v in ("minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum"):
        op = {"minimum": ">=", "maximum": "<=", "exclusiveMinimum": ">", "exclusiveMaximum": "<"}[v]
        return f"{where}: value {value!r} is out of range; expected a number {op} {err.validator_value}"
    if v in ("minItems", "maxItems"):
        return (f"{where}: value {value!r} has {len(value)} items; expected "
                f"{'at least' if v == 'minItems' else 'at most'} {err.validator_value}")
    if v in ("minProperties",):
        return f"{where}: value {value!r} has too few entries; expected at least {err.validator_value}"
    if v == "pattern":
        return f"{where}: value {value!r} does not match the pattern {err.validator_value!r}"
    if v == "propertyNames":
        return f"{where}: key {value!r} is not allowed as a name; expected letters, digits, '-' or '_'"
    if v == "uniqueItems":
        return f"{where}: value {value!r} has repeated items; expected unique items"
    if v == "minLength":
        return f"{where}: value {value!r} is too short; expected a non-empty string"
    if v == "oneOf":
        forms = []
        for alt in err.validator_value:
            alt = _resolve(alt, root_schema)
            forms.append(alt.get("description") or alt.get("type"))
        # Prefer the error of the alternative whose type matches the value.
        for sub in sorted(err.context or [], key=lambda e: -len(list(e.absolute_path))):
            if sub.validator != "type":
                return _message(sub, root_schema)
        return f"{where}: value {value!r} matches none of the allowed forms: {forms}"
    return f"{where}: value {value!r} is not valid: {err.message}"


def validate_config(config: Mapping, *, source: str | None = None) -> None:
    """Check ``config`` against the schema; raise :class:`ConfigError` on the first error.

    The message names the key path, the value and what is allowed, prefixed with
    ``source`` (the config file) when given.
    """
    import jsonschema
    root = schema()
    validator = jsonschema.Draft202012Validator(root)
    errors = sorted(validator.iter_errors(config),
                    key=lambda e: (list(map(str, e.absolute_path)), e.validator))
    if errors:
        # Deepest error first: it is the most specific one.
        err = max(errors, key=lambda e: len(list(e.absolute_path)))
        prefix = f"{source}: " if source else ""
        more = f" (and {len(errors) - 1} more error(s))" if len(errors) > 1 else ""
        raise ConfigError(prefix + _message(err, root) + more)


def fill_defaults(config: Mapping) -> dict:
    """A deep copy of ``config`` with every missing key set to its schema default."""
    root = schema()
    out = copy.deepcopy(dict(config))

    def walk(node, sch):
        sch = _resolve(sch, root)
        if not isinstance(node, dict):
            return
        props = sch.get("properties", {})
        for key, sub in props.items():
            sub_r = _resolve(sub, root)
            if key not in node and "default" in sub_r:
                node[key] = copy.deepcopy(sub_r["default"])
        for key, value in node.items():
            if key in props:
                walk(value, props[key])
            elif isinstance(sch.get("additionalProperties"), Mapping):
                walk(value, sch["additionalProperties"])
        if isinstance(sch.get("items"), Mapping):
            pass  # arrays of objects with defaults do not occur outside keyframes
        for key, value in node.items():
            if key == "keys" and isinstance(value, list):
                for item in value:
                    walk(item, _resolve(props["keys"], root).get("items", {}))

    walk(out, root)
    return out


def read_yaml(path: str | Path, *, what: str = "file") -> dict:
    """Parse a YAML mapping, with errors that name the file."""
    from ..safe_yaml import YAMLInputError
    from ..safe_yaml import read_yaml as read_safe
    path = Path(path)
    try:  # volpipe's safe loader: YAML 1.2 floats, no duplicate keys, bombs or tags
        data = read_safe(path, what=what)
    except FileNotFoundError as exc:
        raise ConfigError(str(exc)) from None
    except YAMLInputError as exc:
        raise ConfigError(f"{what} {exc}") from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{what} {str(path)!r}: expected a mapping at the top level, "
                          f"got {_describe_type(data)}")
    return data


def _check_scene(cfg: Mapping, sname: str, scene: dict, path: str) -> None:
    """Validate the scene after the config's overrides and at every keyframe, with the
    renderer's own schema, so a bad scene stops the run before any job starts."""
    from ..scene import Scene
    from .keyframes import KeyframeError, apply_overrides, scene_at
    sc = cfg["scenes"][sname]
    where = f"scene file {path!r} (config 'scenes.{sname}')"
    try:
        base = apply_overrides(scene, cfg.get("render", {}).get("set", {}))
        base = apply_overrides(base, sc.get("set", {}))
        if (sc.get("orbit") or {}).get("cameras", 0) > 0 and \
                (base.get("camera") or {}).get("position") is not None:
            raise ConfigError(f"config key 'scenes.{sname}.orbit': the scene's camera is explicit "
                              f"(position {base['camera']['position']}); an orbit needs the orbit "
                              "form (camera azimuth/elevation/distance)")
        keys = (sc.get("keyframes") or {}).get("keys") or []
        for t in [None] + [k["timestep"] for k in keys]:
            d = base if t is None else scene_at(base, t, keyframes=sc["keyframes"])
            Scene.from_dict(d, source=where if t is None else f"{where} at keyframe {t}",
                            base_dir=os.path.dirname(os.path.abspath(path)))
    except KeyframeError as exc:
        raise ConfigError(f"config 'scenes.{sname}': {exc}") from None
    except ConfigError:
        raise
    except ValueError as exc:
        raise ConfigError(str(exc)) from None


def config_name(config: Mapping, configfiles=()) -> str:
    """The config's name: its ``name`` key, else the stem of the first config file."""
    if config.get("name"):
        return str(config["name"])
    for f in configfiles or ():
        return Path(f).stem
    return "default"


def load_config(config: Mapping | str | Path, *, configfiles=(), check_scenes: bool = True) -> dict:
    """Validate, fill defaults and cross-check a workflow config.

    Parameters
    ----------
    config : mapping or path
        The config (as Snakemake holds it) or a YAML file.
    configfiles : sequence of path, optional
        The files it came from, for the default ``name`` and error messages.
    check_scenes : bool
        Also read every scene file and check ranges/keyframes against its fields.

    Returns
    -------
    dict
        The complete config; ``name`` is always set.
    """
    if isinstance(config, (str, Path)):
        configfiles = [config]
        config = read_yaml(config, what="config file")
    else:  # parsed by Snakemake: reread with the safe loader (duplicate keys, tags)
        for f in configfiles or ():
            if Path(f).is_file():
                read_yaml(f, what="config file")
    source = str(configfiles[0]) if configfiles else None
    validate_config(config, source=source)
    cfg = fill_defaults(config)
    cfg["name"] = config_name(cfg, configfiles)
    prefix = f"{source}: " if source else ""

    for sname, sc in cfg["scenes"].items():
        base = f"scenes.{sname}"
        for run in sc.get("runs") or []:
            if run not in cfg["runs"]:
                raise ConfigError(f"{prefix}config key '{base}.runs': run {run!r} is not defined; "
                                  f"defined runs: {sorted(cfg['runs'])}")
        for field, rng in sc.get("ranges", {}).items():
            if rng["mode"] == "fixed":
                r = rng.get("range")
                if r is None:
                    raise ConfigError(f"{prefix}config key '{base}.ranges.{field}.range': missing; "
                                      "mode 'fixed' needs range: [lo, hi]")
                if not r[0] < r[1]:
                    raise ConfigError(f"{prefix}config key '{base}.ranges.{field}.range': value {r} "
                                      "is not increasing; expected [lo, hi] with lo < hi")
            else:
                p = rng.get("percentiles", [0, 100])
                if not p[0] < p[1]:
                    raise ConfigError(f"{prefix}config key '{base}.ranges.{field}.percentiles': value "
                                      f"{p} is not increasing; expected [lo, hi] with lo < hi")
        kf = sc.get("keyframes")
        if kf and kf.get("keys"):
            ids = [k["timestep"] for k in kf["keys"]]
            if len(set(ids)) != len(ids):
                raise ConfigError(f"{prefix}config key '{base}.keyframes.keys': timestep ids {ids} "
                                  "repeat; expected each id at most once")
        if check_scenes:
            scene = read_yaml(sc["file"], what=f"scene file of '{base}.file'")
            fields = scene.get("fields")
            if not isinstance(fields, list) or not fields or not all(isinstance(f, str) for f in fields):
                raise ConfigError(f"scene file {sc['file']!r} (config '{base}'): key 'fields': value "
                                  f"{fields!r}; expected a non-empty list of field names")
            _check_scene(cfg, sname, scene, sc["file"])
            for field in sc.get("ranges", {}):
                if field not in fields:
                    raise ConfigError(f"{prefix}config key '{base}.ranges.{field}': field {field!r} "
                                      f"is not used by the scene; its fields are {fields}")
    for rname, run in cfg["runs"].items():
        if run["source"] == "files" and not run.get("dir"):
            raise ConfigError(f"{prefix}config key 'runs.{rname}.dir': missing; source 'files' "
                              "needs the directory of the timestep files")
    return cfg
