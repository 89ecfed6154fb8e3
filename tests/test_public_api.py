"""The public API: what ``volpipe`` exports, that it loads lazily, the callable
``volpipe.render`` package, and numpydoc sections on every public API object."""
from __future__ import annotations

import inspect
import json
import os
import re
import subprocess
import sys
import types
from pathlib import Path

import numpy as np
import pytest

import volpipe

ROOT = Path(__file__).resolve().parents[1]
API = ("read", "write", "Scene", "render", "Camera", "TransferFunction", "RenderResult")


def test_all_and_dir_list_the_api():
    assert set(API) <= set(volpipe.__all__)
    assert set(volpipe.__all__) <= set(dir(volpipe))
    for name in volpipe.__all__:
        assert getattr(volpipe, name) is not None, name
    from volpipe.io import read, write
    from volpipe.render.api import RenderResult
    from volpipe.render.camera import Camera
    from volpipe.render.transfer import TransferFunction
    from volpipe.scene import Scene
    assert (volpipe.read, volpipe.write, volpipe.Scene, volpipe.Camera, volpipe.TransferFunction,
            volpipe.RenderResult) == (read, write, Scene, Camera, TransferFunction, RenderResult)
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        volpipe.nope  # noqa: B018


def test_import_and_dir_load_no_numpy():
    code = ("import sys, volpipe\nnames = dir(volpipe)\nprint('numpy' in sys.modules, "
            "'render' in names)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT,
                         env={**os.environ}, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.split() == ["False", "True"]


def test_render_is_the_callable_package():
    """One object: the package (volpipe.render.api, .camera, ...) that renders when called,
    with the signature of volpipe.render.api.render."""
    import volpipe.render.camera  # noqa: F401 (the import system binds volpipe.render)
    from volpipe.render import api
    assert isinstance(volpipe.render, types.ModuleType) and callable(volpipe.render)
    assert volpipe.render is sys.modules["volpipe.render"]
    assert inspect.signature(volpipe.render) == inspect.signature(api.render)
    assert volpipe.render.render is api.render and volpipe.render.RenderResult is api.RenderResult
    g = volpipe.Grid((8, 8, 8), (0.0, 0.0, 0.0), (1.0, 1.0, 1.0))
    data = np.linspace(0, 1, 512, dtype=np.float32).reshape(g.shape)
    ts = volpipe.Timestep({"f": volpipe.Volume(data, g, name="f")})
    s = volpipe.Scene.from_dict({"fields": ["f"], "image": {"width": 6, "height": 5},
                                 "render": {"mode": "mip"}, "transfer": {"f": {"range": [0, 1]}}})
    a, b = volpipe.render(s, ts), api.render(s, ts)
    assert isinstance(a, volpipe.RenderResult) and a.rgba.shape == (5, 6, 4)
    np.testing.assert_array_equal(a.rgba, b.rgba)


# --------------------------------------------------------------------------- numpydoc
_SECTION = re.compile(r"^(\w[\w ]*)\n-+\n", re.M)


def sections(doc: str) -> dict[str, str]:
    """Numpydoc sections of a docstring: ``{title: body}`` (a title underlined by dashes
    of the same length)."""
    out = {}
    heads = [m for m in _SECTION.finditer(doc) if len(m.group(0).split("\n")[1]) == len(m.group(1))]
    for m, nxt in zip(heads, heads[1:] + [None]):
        out[m.group(1)] = doc[m.end():nxt.start() if nxt else len(doc)]
    return out


def _documented_names(body: str) -> set[str]:
    """Names at the start of the entries of a Parameters / Attributes section."""
    names = set()
    for line in body.splitlines():
        if line and not line.startswith(" "):
            for n in line.split(" : ")[0].split(","):
                names.add(n.strip().lstrip("*"))
    return names


def problems(obj, *, raises: bool) -> list[str]:
    """What a public object's docstring lacks: Parameters naming every parameter,
    Returns (functions that return something), Raises (when asked), Examples."""
    doc = inspect.getdoc(obj) or ""
    sec = sections(doc)
    out = []
    is_class = inspect.isclass(obj)
    sig = inspect.signature(obj)
    params = [p for p in sig.parameters if p not in ("self", "cls") and not p.startswith("_")]
    if params:
        body = sec.get("Parameters", "") + (sec.get("Attributes", "") if is_class else "")
        if not body:
            out.append("no Parameters section")
        else:
            missing = [p for p in params if p not in _documented_names(body)]
            if missing:
                out.append(f"parameters not documented: {missing}")
    if not is_class and sig.return_annotation not in (None, "None", inspect.Signature.empty) \
            and "Returns" not in sec:
        out.append("no Returns section")
    if raises and "Raises" not in sec:
        out.append("no Raises section")
    if "Examples" not in sec or ">>>" not in sec["Examples"]:
        out.append("no Examples section with an example")
    return out


def test_the_checker_can_fail():
    def bare(x, y) -> int:
        """Nothing documented."""

    def half(x, y) -> int:
        """Half.

        Parameters
        ----------
        x : int
            One.
        """
    assert problems(bare, raises=True) == ["no Parameters section", "no Returns section",
                                           "no Raises section",
                                           "no Examples section with an example"]
    assert problems(half, raises=False)[0] == "parameters not documented: ['y']"


def _api_objects():
    from volpipe import configkit
    from volpipe.io._common import atomic_write_text, write_json
    from volpipe.render.api import render
    from volpipe.scene import gradient_fields
    s = volpipe.Scene
    top = [(volpipe.read, True), (volpipe.write, True), (render, True), (s, True),
           (volpipe.Camera, True), (volpipe.TransferFunction, True), (volpipe.RenderResult, False)]
    methods = [(s.from_dict, True), (s.from_yaml, True), (s.with_overrides, True),
               (s.to_dict, False), (s.hash, False), (s.camera_for, True),
               (s.transfer_functions, True)]
    kit = [(getattr(configkit, n), n in ("validate", "set_path", "get_path", "load_schema"))
           for n in ("load_schema", "error_message", "validate", "fill_defaults", "get_path",
                     "set_path", "read_mapping", "resolve", "format_path", "json_default",
                     "split_path", "apply_overrides")]
    return top + methods + kit + [(gradient_fields, False), (write_json, True)]


@pytest.mark.parametrize("obj, raises", _api_objects(), ids=lambda o: getattr(o, "__qualname__", ""))
def test_public_api_has_numpydoc_sections(obj, raises):
    assert problems(obj, raises=raises) == []


@pytest.mark.parametrize("modname", ["volpipe.configkit", "volpipe.scene", "volpipe.io",
                                     "volpipe.volume", "volpipe.io._common", "volpipe.io.raw",
                                     "volpipe.io.images", "volpipe.io.store",
                                     "volpipe.render.gradient", "volpipe.render.transfer2d", "volpipe.render.camera",
                                     "volpipe.render.transfer"])
def test_the_examples_run(modname):
    import doctest
    import importlib
    result = doctest.testmod(importlib.import_module(modname), optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0 and result.failed == 0
