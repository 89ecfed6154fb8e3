"""Exports (VTK CTF, ParaView preset, CSV, matplotlib) and the ``volpipe colormap`` CLI."""
from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

from volpipe.cli import main
from volpipe.colormaps import (ctf_nodes, lut, lut_srgb, plot_report, register_matplotlib, to_csv,
                               to_paraview_json, to_vtk_ctf, to_vtk_json, verify)


@pytest.mark.parametrize("space", ["linear", "srgb"])
def test_vtk_ctf_reproduces_lut_at_nodes(space):
    n = 64
    ctf = to_vtk_ctf("volpipe:water", n, space=space, scalar_range=(-2.0, 6.0))
    ref = lut("volpipe:water", n) if space == "linear" else lut_srgb("volpipe:water", n)
    assert ctf.GetSize() == n and ctf.GetColorSpace() == 0     # VTK_CTF_RGB
    x = -2.0 + 8.0 * np.arange(n) / (n - 1)
    got = np.array([ctf.GetColor(float(v)) for v in x])
    np.testing.assert_allclose(got, ref, atol=1e-12)
    # between nodes VTK interpolates linearly in the node values
    mid = np.array(ctf.GetColor(float(0.5 * (x[3] + x[4]))))
    np.testing.assert_allclose(mid, 0.5 * (ref[3] + ref[4]), atol=1e-9)
    np.testing.assert_allclose(ctf.GetColor(100.0), ref[-1])   # clamped


def test_vtk_json_and_paraview_preset():
    d = json.loads(to_vtk_json("volpipe:heat", 16))
    assert d["space"] == "linear" and np.allclose(np.array(d["nodes"])[:, 1:], lut("volpipe:heat", 16))
    p = json.loads(to_paraview_json("volpipe:heat", 16, scalar_range=(0.02, 0.7)))
    pts = np.array(p[0]["RGBPoints"]).reshape(-1, 4)
    assert p[0]["Name"] == "volpipe:heat" and p[0]["ColorSpace"] == "RGB"
    np.testing.assert_allclose(pts[:, 1:], lut_srgb("volpipe:heat", 16))
    np.testing.assert_allclose(pts[[0, -1], 0], [0.02, 0.7])
    with pytest.raises(ValueError, match="scalar_range"):
        ctf_nodes("viridis", 8, scalar_range=(1, 1))
    with pytest.raises(ValueError, match="space 'rgb'"):
        ctf_nodes("viridis", 8, space="rgb")


def test_csv_export():
    rows = to_csv("cividis", 8).strip().splitlines()
    assert rows[0].startswith("x,r_linear") and len(rows) == 9
    vals = np.array([[float(v) for v in r.split(",")] for r in rows[1:]])
    np.testing.assert_allclose(vals[:, 1:4], lut("cividis", 8), atol=1e-8)


def test_register_matplotlib():
    import matplotlib
    done = register_matplotlib()
    register_matplotlib()                       # idempotent, no error
    assert "volpipe:water" in done and "volpipe:water_r" in done
    cm = matplotlib.colormaps["volpipe:water"]
    np.testing.assert_allclose(cm(np.arange(256))[:, :3], lut_srgb("volpipe:water", 256))
    np.testing.assert_allclose(matplotlib.colormaps["volpipe:heat_r"](0)[:3], lut_srgb("volpipe:heat", 8)[-1])


def test_plot_png(tmp_path):
    out = plot_report(verify("volpipe:diverging"), tmp_path / "d.png")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(ValueError, match="expected a .png"):
        plot_report(verify("viridis"), tmp_path / "d.jpg")


def test_cli_verify(tmp_path, capsys):
    assert main(["colormap", "verify", "viridis"]) == 0
    assert "PASS" in capsys.readouterr().out
    assert main(["colormap", "verify", "jet"]) == 1
    capsys.readouterr()
    png = tmp_path / "heat.png"
    assert main(["colormap", "verify", "volpipe:heat", "--plot", str(png), "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["passed"] and rep["kind"] == "sequential" and png.stat().st_size > 1000
    assert main(["colormap", "verify", "volpipe:nope"]) == 2
    assert "unknown colormap 'volpipe:nope'" in capsys.readouterr().err


def test_cli_colorcet_cmocean(capsys):
    pytest.importorskip("colorcet")
    pytest.importorskip("cmocean")
    assert main(["colormap", "verify", "cmo.ice"]) == 0
    assert "PASS" in capsys.readouterr().out
    # CET_D1A is checked as diverging without @diverging (kind from colorcet's alias)
    assert main(["colormap", "compare", "cet_CET_L8", "cet_CET_D1A", "--markdown"]) in (0, 1)
    out = capsys.readouterr().out
    assert "| cet_CET_L8 | sequential |" in out and "| cet_CET_D1A | diverging |" in out
    assert main(["colormap", "verify", "cet_CET_L99"]) == 2
    assert "unknown colorcet colormap 'cet_CET_L99'" in capsys.readouterr().err


def test_cli_design(tmp_path, capsys):
    out = tmp_path / "m.npy"
    assert main(["colormap", "design", "--point", "20,19,262", "--point", "#f0f8ff",
                 "-o", str(out), "--verify", "sequential"]) == 0
    t = np.load(out)
    assert t.shape == (256, 3) and t.min() >= 0 and t.max() <= 1
    cfg = tmp_path / "d.yaml"
    cfg.write_text("name: mine\nspace: Oklab\nlightness: piecewise\nn: 33\n"
                   "points: [[0.3, 0.1, 260], [0.95, 0.0, 0], '#802010']\n")
    js = tmp_path / "m.json"
    assert main(["colormap", "design", "--config", str(cfg), "-o", str(js)]) == 0
    d = json.loads(js.read_text())
    assert d["name"] == "mine" and d["n"] == 33 and d["design"]["space"] == "Oklab"
    csv = tmp_path / "m.csv"
    assert main(["colormap", "design", "--config", str(cfg), "--n", "5", "-o", str(csv)]) == 0
    assert len(csv.read_text().strip().splitlines()) == 6
    capsys.readouterr()
    cfg.write_text("pionts: []\n")
    assert main(["colormap", "design", "--config", str(cfg), "-o", str(js)]) == 2
    assert "unknown key(s) ['pionts']" in capsys.readouterr().err
    assert main(["colormap", "design", "--point", "1,2", "-o", str(js)]) == 2
    assert "'J,C,h'" in capsys.readouterr().err
    assert main(["colormap", "design", "--point", "20,0,0", "--point", "80,0,0", "-o",
                 str(tmp_path / "m.png")]) == 2
    assert main(["colormap", "design", "-o", str(js)]) == 2
    assert main(["colormap", "design", "--config", str(tmp_path / "missing.yaml"), "-o", str(js)]) == 2


@pytest.mark.parametrize("fmt", ["vtk-json", "paraview", "csv"])
def test_cli_export(tmp_path, fmt):
    out = tmp_path / f"x.{fmt}"
    assert main(["colormap", "export", "volpipe:pressure", "--format", fmt, "--n", "10",
                 "--range", "4.5", "9.1", "-o", str(out)]) == 0
    text = out.read_text()
    if fmt == "csv":
        assert len(text.strip().splitlines()) == 11
    else:
        json.loads(text)


def test_cli_list(capsys):
    assert main(["colormap", "list"]) == 0
    assert "volpipe:isoluminant" in capsys.readouterr().out


def test_cli_compare(capsys):
    assert main(["colormap", "compare", "viridis", "volpipe:diverging", "--markdown"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("| map | kind") and len(out) == 4
    assert "| viridis | sequential | 19.1–91.8 |" in out[2]
    assert main(["colormap", "compare", "viridis", "hsv"]) == 1
    assert "FAIL" in capsys.readouterr().out
    assert main(["colormap", "compare", "coolwarm@diverging"]) == 0
    row = [ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("coolwarm")][0]
    assert row.split()[1] == "diverging" and row.rstrip().endswith("pass")
    assert main(["colormap", "compare", "viridis@cyclic"]) == 2


def _fresh(code: str) -> str:
    import subprocess
    import sys
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                         timeout=300)
    assert out.returncode == 0, out.stderr
    return out.stdout


def test_import_volpipe_registers_maps_without_importing_matplotlib():
    # a fresh interpreter: importing volpipe must not load matplotlib, yet once the user
    # imports it the maps are there, with the same colours as lut_srgb
    out = _fresh("import sys, volpipe\n"
                 "print('matplotlib' in sys.modules)\n"
                 "import matplotlib, numpy as np\n"
                 "from volpipe.colormaps import lut_srgb\n"
                 "cm = matplotlib.colormaps['volpipe:water']\n"
                 "print(np.abs(cm(np.arange(256))[:, :3] - lut_srgb('volpipe:water', 256)).max())\n"
                 "print(matplotlib.colormaps['volpipe:heat_r'](0.0)[:3] == "
                 "tuple(lut_srgb('volpipe:heat', 8)[-1]))\n")
    before, err, rev = out.split()
    assert before == "False" and float(err) < 1e-12 and rev == "True"


def test_import_after_matplotlib_registers_at_once():
    out = _fresh("import matplotlib, volpipe\nprint('volpipe:asteroid' in matplotlib.colormaps)")
    assert out.strip() == "True"
