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

import os
from pathlib import Path
from typing import Mapping

from .. import configkit
from ..errors import ConfigError

__all__ = ["ConfigError", "SCHEMA_PATH", "schema", "validate_config", "fill_defaults",
           "load_config", "read_yaml", "config_name", "format_path"]

SCHEMA_PATH = Path(__file__).resolve().parents[1] / "schemas" / "config.schema.json"


def schema() -> dict:
    """The config JSON schema (``volpipe/schemas/config.schema.json``, parsed once).

    Returns
    -------
    dict
        The draft 2020-12 schema; shared, so callers must not modify it.
    """
    return configkit.load_schema("config")


#: ``['scenes', 'water', 'ranges']`` → ``'scenes.water.ranges'`` (the one message style).
format_path = configkit.format_path


def validate_config(config: Mapping, *, source: str | None = None) -> None:
    """Check ``config`` against the schema; raise :class:`ConfigError` on the first error.

    Parameters
    ----------
    config : mapping
        The workflow config as parsed (defaults not yet filled).
    source : str, optional
        The config file; it starts the message.

    Raises
    ------
    ConfigError
        Naming the key path, the value and what is allowed
        (:func:`volpipe.configkit.validate`).
    """
    configkit.validate(config, schema(), source=source, error=ConfigError)


def fill_defaults(config: Mapping) -> dict:
    """A deep copy of ``config`` with every missing key set to its schema default.

    Parameters
    ----------
    config : mapping
        A valid config (not modified).

    Returns
    -------
    dict
        The completed config.
    """
    return configkit.fill_defaults(dict(config), schema())


def read_yaml(path: str | Path, *, what: str = "file") -> dict:
    """Parse a YAML mapping with volpipe's safe loader (:func:`volpipe.configkit.read_mapping`).

    Parameters
    ----------
    path : str or path-like
        The YAML file.
    what : str
        What the file is (``'config file'``, ``'scene file'``), for messages.

    Returns
    -------
    dict
        The top-level mapping; ``{}`` for an empty file.

    Raises
    ------
    ConfigError
        Naming the file, for a missing file, YAML the loader refuses or a top level that is
        not a mapping.
    """
    return configkit.read_mapping(path, what=what, error=ConfigError, missing_is_error=True,
                                  empty_is_mapping=True)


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
            raise ConfigError(f"scenes.{sname}.orbit: got an explicit scene camera (position "
                              f"{base['camera']['position']}), expected the orbit form (camera "
                              "azimuth/elevation/distance) that an orbit turns")
        keys = (sc.get("keyframes") or {}).get("keys") or []
        for t in [None] + [k["timestep"] for k in keys]:
            d = base if t is None else scene_at(base, t, keyframes=sc["keyframes"])
            Scene.from_dict(d, source=where if t is None else f"{where} at keyframe {t}",
                            base_dir=os.path.dirname(os.path.abspath(path)))
    except KeyframeError as exc:
        raise ConfigError(f"scenes.{sname}: {exc}") from None
    except ConfigError:
        raise
    except ValueError as exc:
        raise ConfigError(str(exc)) from None


def config_name(config: Mapping, configfiles=()) -> str:
    """The config's name: its ``name`` key, else the stem of the first config file.

    Parameters
    ----------
    config : mapping
        The workflow config.
    configfiles : sequence of path, optional
        The files it came from.

    Returns
    -------
    str
        The name; ``'default'`` without either.
    """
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
                raise ConfigError(f"{prefix}{base}.runs: got run {run!r}, expected one of the "
                                  f"defined runs {sorted(cfg['runs'])}")
        for field, rng in sc.get("ranges", {}).items():
            if rng["mode"] == "fixed":
                r = rng.get("range")
                if r is None:
                    raise ConfigError(f"{prefix}{base}.ranges.{field}.range: missing, expected "
                                      "[lo, hi] (mode 'fixed' needs range: [lo, hi])")
                if not r[0] < r[1]:
                    raise ConfigError(f"{prefix}{base}.ranges.{field}.range: got {r}, expected "
                                      "[lo, hi] with lo < hi")
            else:
                p = rng.get("percentiles", [0, 100])
                if not p[0] < p[1]:
                    raise ConfigError(f"{prefix}{base}.ranges.{field}.percentiles: got {p}, "
                                      "expected [lo, hi] with lo < hi")
        kf = sc.get("keyframes")
        if kf and kf.get("keys"):
            ids = [k["timestep"] for k in kf["keys"]]
            if len(set(ids)) != len(ids):
                raise ConfigError(f"{prefix}{base}.keyframes.keys: got timestep ids {ids} that "
                                  "repeat, expected each id at most once")
        if check_scenes:
            scene = read_yaml(sc["file"], what=f"scene file of '{base}.file'")
            fields = scene.get("fields")
            if not isinstance(fields, list) or not fields or not all(isinstance(f, str) for f in fields):
                raise ConfigError(f"scene file {sc['file']!r} (config '{base}'): fields: got "
                                  f"{fields!r}, expected a non-empty list of field names")
            _check_scene(cfg, sname, scene, sc["file"])
            for field in sc.get("ranges", {}):
                if field not in fields:
                    raise ConfigError(f"{prefix}{base}.ranges.{field}: got field {field!r}, which "
                                      f"is not used by the scene; expected one of its fields {fields}")
    for rname, run in cfg["runs"].items():
        if run["source"] == "files" and not run.get("dir"):
            raise ConfigError(f"{prefix}runs.{rname}.dir: missing, expected the directory of "
                              "the timestep files (source 'files' needs it)")
    return cfg
