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


# What a cache hit no longer loads in a command-line process (volpipe/startup.py): Numba's
# registry refresh, with the implementation modules it imports, and SciPy's BLAS.
# Nor the array implementations (no kernel allocates: kernels/driver.py's scratch comes from
# the caller), so no environment of a cached function names them.
NOT_ON_A_CACHE_HIT = ("numba.np.arraymath", "numba.np.linalg", "numba.np.npyimpl",
                      "numba.np.random.generator_methods", "numba.np.polynomial",
                      "numba.typed.typeddict", "numba.cpython.listobj", "numba.misc.gdb_hook",
                      "numba.np.arrayobj", "numba.cpython.unicode")


def _cli_render_code(vti, out, *extra) -> str:
    return ("from volpipe.cli import main\n"
            f"assert main(['render', 'configs/scenes/water_asteroid.yaml', {str(vti)!r}, "
            f"'--out', {str(out)!r}, '--set', 'image.width=8', '--set', 'image.height=8'"
            + "".join(f", {e!r}" for e in extra) + "]) == 0\n")


@pytest.fixture(scope="module")
def tiny_vti(tmp_path_factory):
    from volpipe.synth import write_run
    (vti,) = write_run(tmp_path_factory.mktemp("in"), run="yA31", resolution=12,
                       timesteps=[20000], fields=["v02", "v03"], progress=False)
    return vti


def test_render_path_imports_no_figure_or_colour_science(tiny_vti, tmp_path):
    out = tmp_path / "x.png"
    mods = _modules_after(_cli_render_code(tiny_vti, out))
    assert out.is_file()
    assert "numba" in mods and "volpipe.render.api" in mods  # it did render
    assert sorted(set(NOT_ON_RENDER_PATH) & mods) == []
    # no SciPy at all: the macrocell grids are volpipe's own, and the command line skips
    # Numba's SciPy version check and its BLAS probe (volpipe/startup.py), also when this
    # render compiled (a cold cache)
    assert sorted(m for m in mods if m == "scipy" or m.startswith("scipy.")) == []


def test_cache_hit_skips_numbas_registries_with_the_same_pixels(tiny_vti, tmp_path):
    # The same render through the API twice in fresh interpreters: as a library (Numba's
    # usual cache load, which also fills the cache when it is cold) and as the command line
    # runs it (volpipe.startup.lean_process). The second is a cache hit: it loads none of
    # Numba's registries, and its pixels are the library's, bit for bit.
    def render(lean: bool, name: str):
        code = ("import numpy as np, volpipe.startup as su\n"
                + ("su.lean_process()\n" if lean else "")
                + "from volpipe import Scene, read\nfrom volpipe.render.api import render\n"
                "s = Scene.from_yaml('configs/scenes/water_asteroid.yaml').with_overrides("
                "{'image.width': '8', 'image.height': '8'})\n"
                f"r = render(s, read({str(tiny_vti)!r}, fields=s.fields))\n"
                f"np.save({str(tmp_path / name)!r}, r.rgba)\n"
                f"assert su.is_lean() is {lean}\n")
        return _modules_after(code, env={"NUMBA_DEBUG_CACHE": "1"}), np.load(tmp_path / name)
    lib_mods, lib = render(False, "lib.npy")
    cli_mods, cli = render(True, "cli.npy")
    assert lib.dtype == np.float32 and lib[..., 3].max() > 0
    np.testing.assert_array_equal(cli, lib)
    assert set(NOT_ON_A_CACHE_HIT) <= lib_mods  # Numba's usual first load has them
    assert sorted(set(NOT_ON_A_CACHE_HIT) & cli_mods) == []
    assert not [m for m in cli_mods if m.startswith("scipy")]
    assert "scipy" in lib_mods  # a library process imports Numba as Numba does


def test_a_second_cli_render_of_a_config_imports_no_jsonschema(tiny_vti, tmp_path):
    # The scene passed its schema in the first process (volpipe/validated.py): the second
    # process trusts the memo and never imports jsonschema; a changed scene is validated.
    env = {"VOLPIPE_CACHE_DIR": str(tmp_path / "cache")}
    first = _modules_after(_cli_render_code(tiny_vti, tmp_path / "a.png"), env=env)
    second = _modules_after(_cli_render_code(tiny_vti, tmp_path / "b.png"), env=env)
    changed = _modules_after(_cli_render_code(tiny_vti, tmp_path / "c.png", "--set",
                                              "render.step=0.25"), env=env)
    assert "jsonschema" in first and "jsonschema" not in second and "jsonschema" in changed
    assert (tmp_path / "a.png").read_bytes() == (tmp_path / "b.png").read_bytes()


def test_commands_that_render_nothing_import_no_numba(tiny_vti):
    mods = _modules_after(f"from volpipe.cli import main\nassert main(['info', {str(tiny_vti)!r}]) == 0")
    assert "volpipe.commands.info" in mods
    assert "numba" not in mods and "llvmlite" not in mods


def test_a_full_refresh_skips_the_blas_probe_and_leaves_scipy_importable():
    # What a compile in a command-line process runs (Numba refreshes its registries for
    # every compile): numba.np.arraymath loads without SciPy's BLAS.
    mods = _modules_after(
        "import sys, volpipe.startup as su\n"
        "su.lean_process()\n"
        "import volpipe.render.macrocells  # the renderer's cache set-up applies the skips\n"
        "assert su.is_lean()\n"
        "from numba.core.registry import cpu_target\n"
        "cpu_target.target_context.refresh()\n"
        "import numba.np.arraymath as am\n"
        "assert am._HAVE_BLAS is False\n"
        "assert not [m for m in sys.modules if m.startswith('scipy.linalg')]\n"
        "import scipy.linalg.cython_blas  # a later real import works")
    assert "scipy.linalg.cython_blas" in mods


def _program(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=ROOT, timeout=600)


def test_end_process_runs_exit_handlers_flushes_and_keeps_the_status():
    proc = _program("import atexit, sys\n"
                    "atexit.register(lambda: print('handler ran'))\n"
                    "from volpipe.startup import end_process\n"
                    "print('out', end=''); print('err', end='', file=sys.stderr)\n"
                    "end_process(3)\n"
                    "print('not reached')")
    assert (proc.returncode, proc.stdout, proc.stderr) == (3, "outhandler ran\n", "err")


def test_end_process_leaves_the_usual_exit_while_a_thread_runs():
    # Python waits for non-daemon threads at exit; end_process then returns and does too.
    proc = _program("import threading, time\n"
                    "from volpipe.startup import end_process\n"
                    "t = threading.Thread(target=lambda: (time.sleep(0.5), print('thread done')))\n"
                    "t.start()\n"
                    "end_process(4)\n"
                    "print('returned')\n"
                    "raise SystemExit(5)")
    assert (proc.returncode, proc.stdout) == (5, "returned\nthread done\n")


def test_end_process_leaves_the_usual_exit_under_a_profiler(tmp_path):
    script = tmp_path / "s.py"
    script.write_text("from volpipe.startup import end_process\nend_process(0)\nprint('returned')\n")
    proc = subprocess.run([sys.executable, "-m", "cProfile", "-o", str(tmp_path / "p.out"),
                           str(script)], capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert proc.returncode == 0 and proc.stdout == "returned\n", proc.stderr
    assert (tmp_path / "p.out").stat().st_size > 0  # cProfile wrote its file at the end


def test_program_exit_status_and_output(tiny_vti, capsys):
    # `python -m volpipe.cli` (volpipe.cli.program): the same output and status as main().
    from volpipe.cli import main
    assert main(["info", str(tiny_vti)]) == 0
    expected = capsys.readouterr().out
    ok = subprocess.run([sys.executable, "-m", "volpipe.cli", "info", str(tiny_vti)],
                        capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert (ok.returncode, ok.stdout) == (0, expected)
    bad = subprocess.run([sys.executable, "-m", "volpipe.cli", "info", "/nonexistent/x.vti"],
                         capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert bad.returncode == 2 and "volpipe info: error:" in bad.stderr
    assert "Traceback" not in bad.stderr


def test_process_seconds_counts_from_the_process_start():
    # a lower bound only: the process started before this code's first line
    proc = _program("import time\nt0 = time.perf_counter()\ntime.sleep(0.2)\n"
                    "from volpipe.startup import process_seconds\n"
                    "s = process_seconds()\nassert s >= time.perf_counter() - t0 >= 0.2, s\n")
    assert proc.returncode == 0, proc.stderr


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
