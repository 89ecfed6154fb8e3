"""What a process pays before it renders: imports of the CLI and of the render path, and
the Numba cache that ``volpipe warmup`` fills."""
from __future__ import annotations

import ast
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from volpipe.cli import main
from volpipe.commands import COMMANDS

ROOT = Path(__file__).resolve().parents[1]
# Libraries the render path must not import: figures and colour science only.
NOT_ON_RENDER_PATH = ("matplotlib", "matplotlib.pyplot", "colour", "colour.plotting", "vtk",
                      "pyvista", "skimage", "imageio_ffmpeg", "starlette", "snakemake")


def _modules_after(code: str, env=None) -> set[str]:
    """The module names loaded by a fresh interpreter after running ``code``."""
    probe = code + "\nimport json, sys\nprint('\\n' + json.dumps(sorted(sys.modules)))\n"
    proc = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                          cwd=ROOT, env={**os.environ, **(env or {})}, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return set(json.loads(proc.stdout.strip().splitlines()[-1]))


def test_help_imports_no_command_module_and_no_numpy():
    mods = _modules_after("from volpipe.cli import main\n"
                          "try:\n    main(['--help'])\nexcept SystemExit:\n    pass")
    assert "numpy" not in mods
    assert not [m for m in mods if m.startswith("volpipe.commands.")]


def test_one_command_imports_only_its_module():
    mods = _modules_after("from volpipe.cli import main\n"
                          "try:\n    main(['render', '--help'])\nexcept SystemExit:\n    pass")
    assert [m for m in mods if m.startswith("volpipe.commands.")] == ["volpipe.commands.render"]


def test_command_table_matches_the_modules():
    # Each module registers the name and the help that `volpipe --help` shows for it.
    for name, (module, help_) in COMMANDS.items():
        src = (ROOT / "volpipe" / "commands" / f"{module}.py").read_text()
        calls = [n for n in ast.walk(ast.parse(src)) if isinstance(n, ast.Call)
                 and getattr(n.func, "attr", "") == "add_parser"
                 and getattr(n.func.value, "id", "") == "subparsers"]
        assert len(calls) == 1, module
        assert calls[0].args[0].value == name
        (h,) = [k.value for k in calls[0].keywords if k.arg == "help"]
        assert (ast.literal_eval(h) if isinstance(h, ast.Constant) else help_) == help_, name
    listed = {f.stem for f in (ROOT / "volpipe" / "commands").glob("[a-z]*.py")}
    assert listed == {m for m, _ in COMMANDS.values()}


def test_every_command_parses_its_help(capsys):
    for name in COMMANDS:
        with pytest.raises(SystemExit) as exc:
            main([name, "--help"])
        assert exc.value.code == 0
        assert f"usage: volpipe {name}" in capsys.readouterr().out


def test_render_path_imports_no_figure_or_colour_science(tmp_path):
    from volpipe.synth import write_run
    (vti,) = write_run(tmp_path, run="yA31", resolution=12, timesteps=[20000], fields=["v02", "v03"],
                       progress=False)
    out = tmp_path / "x.png"
    mods = _modules_after(
        "from volpipe.cli import main\n"
        f"assert main(['render', 'configs/scenes/water_asteroid.yaml', {str(vti)!r}, '--out', "
        f"{str(out)!r}, '--set', 'image.width=8', '--set', 'image.height=8']) == 0")
    assert out.is_file()
    assert "numba" in mods and "volpipe.render.api" in mods  # it did render
    assert sorted(set(NOT_ON_RENDER_PATH) & mods) == []
    # none of SciPy's heavy parts (Numba imports the bare package): the macrocell grids are
    # volpipe's own, and the command line skips Numba's BLAS probe (volpipe/render/startup.py)
    heavy = ("scipy.linalg", "scipy.ndimage", "scipy.sparse", "scipy.special")
    assert sorted(m for m in mods if m.startswith(heavy)) == []


def test_skipping_the_blas_probe_leaves_scipy_importable():
    mods = _modules_after(
        "from volpipe.render.startup import skip_blas_probe\n"
        "assert skip_blas_probe() is True\n"
        "import numba.np.arraymath as am\n"
        "assert am._HAVE_BLAS is False\n"
        "assert skip_blas_probe() is False  # already loaded: nothing to do\n"
        "import scipy.linalg.cython_blas  # a later real import works")
    assert "scipy.linalg.cython_blas" in mods


def test_warmup_list_and_bad_input(capsys):
    assert main(["warmup", "--list", "--mode", "mip", "--precision", "float64"]) == 0
    assert capsys.readouterr().out.split() == ["mip/float64"]
    assert main(["warmup", "--list"]) == 0
    listed = capsys.readouterr().out.split()
    assert len(listed) == 14 and {"isosurface/float32", "composite-fields/float64"} <= set(listed)
    assert main(["warmup", "--list", "--config", "configs/tiny.yaml"]) == 0
    assert capsys.readouterr().out.split() == ["configs/tiny.yaml:water", "configs/tiny.yaml:pressure"]
    assert main(["warmup", "--mode", "volumetric"]) == 2
    assert "unknown mode(s) ['volumetric']" in capsys.readouterr().err
    assert main(["warmup", "--jobs", "0"]) == 2
    assert "--jobs 0" in capsys.readouterr().err


def test_warmup_leaves_nothing_to_compile(tmp_path):
    # After `volpipe warmup --mode mip`, a fresh process rendering a MIP scene through the
    # public API (volume memory-mapped from a store, as the workflow reads it) saves
    # nothing new to the Numba cache: every kernel it needs was already there.
    env = {"NUMBA_DEBUG_CACHE": "1"}
    warm = subprocess.run([sys.executable, "-m", "volpipe.cli", "warmup", "--mode", "mip",
                           "--precision", "float32"], capture_output=True, text=True, cwd=ROOT,
                          env={**os.environ, **env}, timeout=900)
    assert warm.returncode == 0, warm.stderr[-3000:]
    from volpipe.io import write_store
    from volpipe.volume import Grid, Timestep, Volume
    g = Grid((20, 14, 9), (1.0, -2.0, 0.5), (0.5, 0.7, 1.0))
    rng = np.random.default_rng(3)
    write_store(Timestep({"t": Volume(rng.random(g.shape, dtype=np.float32), g, name="t")}),
                tmp_path / "entry")
    scene = {"fields": ["t"], "image": {"width": 24, "height": 20},
             "render": {"mode": "mip", "precision": "float32"},
             "transfer": {"t": {"range": [0.0, 1.0], "colormap": "volpipe:heat"}}}
    code = ("from volpipe import Scene, read\nfrom volpipe.render.api import render\n"
            f"res = render(Scene.from_dict({scene!r}), read({str(tmp_path / 'entry')!r}))\n"
            "assert res.rgba.shape == (20, 24, 4)\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT,
                          env={**os.environ, **env}, timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    log = proc.stdout + proc.stderr
    assert "[cache] data loaded" in log  # NUMBA_DEBUG_CACHE is on and the cache was used
    assert "[cache] data saved" not in log, log[-3000:]
