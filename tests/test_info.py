"""``volpipe info``: JSON and text reports for every format, NaN/Inf counts, plots."""
from __future__ import annotations

import json

import numpy as np
import pytest

from volpipe.cli import main
from volpipe.io import write
from volpipe.volume import Grid, Timestep, Volume

GRID = Grid((6, 5, 4), (-2.3e6, -5e5, -1.2e6), (154.0, 94.0, 80.0))


def contest_like() -> Timestep:
    z, y, x = np.indices(GRID.shape, dtype=np.float32)
    v02 = (y < 2).astype(np.float32)
    tev = 0.025 + x / 10
    tev[0, 0, 0] = np.nan
    tev[1, 1, 1] = np.nan
    tev[2, 2, 2] = np.inf
    return Timestep({"v02": Volume(v02, GRID, name="v02"), "tev": Volume(tev, GRID, name="tev",
                                                                          units="eV")})


def run_json(capsys, *argv) -> dict:
    assert main(["info", *map(str, argv), "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_json_for_vti_counts_nan_and_inf(tmp_path, capsys):
    path = write(contest_like(), tmp_path / "yA31" / "pv_insitu_6x5x4_04566.vti")
    info = run_json(capsys, path)
    assert info["format"] == "vti" and (info["run"], info["timestep"]) == ("yA31", 4566)
    assert info["dims"] == [6, 5, 4]
    assert info["spacing"] == [154.0, 94.0, 80.0]
    assert info["origin"] == [-2.3e6, -5e5, -1.2e6]
    assert info["bounds"] == [-2.3e6, -2.3e6 + 5 * 154, -5e5, -5e5 + 4 * 94, -1.2e6, -1.2e6 + 3 * 80]
    assert list(info["fields"]) == ["v02", "tev"]
    tev = info["fields"]["tev"]
    assert (tev["nan"], tev["inf"], tev["finite"]) == (2, 1, 120 - 3)
    assert tev["min"] == pytest.approx(0.025) and tev["max"] == pytest.approx(0.525)
    assert tev["units"] == "eV"
    assert sum(tev["histogram"]["counts"]) == 117 and len(tev["histogram"]["edges"]) == 257
    v02 = info["fields"]["v02"]
    assert (v02["min"], v02["max"], v02["mean"], v02["nan"], v02["inf"]) == (0.0, 1.0, 0.4, 0, 0)
    assert v02["positive"] == 2 * 6 * 4  # the rows y = 0, 1


def test_fields_option_and_missing_field(tmp_path, capsys):
    path = write(contest_like(), tmp_path / "a.vti")
    assert list(run_json(capsys, path, "--fields", "tev")["fields"]) == ["tev"]
    assert main(["info", str(path), "--fields", "tev,rho"]) == 2
    err = capsys.readouterr().err
    assert "a.vti" in err and "['rho'] not found" in err and "['v02', 'tev']" in err


@pytest.mark.parametrize("name", ["a.vti", "a.fld", "a.mhd", "a.mha", "a.nhdr", "a.nrrd", "a.dat",
                                  "a_6x5x4_uint16.raw", "entry"])
def test_every_format(tmp_path, capsys, name):
    z, y, x = np.indices(GRID.shape, dtype=np.float32)
    ts = Timestep({"scalar": Volume(x + 6 * y + 30 * z, GRID)})
    info = run_json(capsys, write(ts, tmp_path / name))
    assert info["dims"] == [6, 5, 4]
    s = info["fields"]["scalar"]
    assert (s["min"], s["max"], s["mean"], s["nan"], s["inf"]) == (0.0, 119.0, 59.5, 0, 0)
    assert s["percentiles"]["50"] == pytest.approx(59.5)
    assert sum(s["histogram"]["counts"]) == 120


def test_store_entry_uses_sidecars(tmp_path, capsys):
    entry = write(contest_like(), tmp_path / "entry")
    info = run_json(capsys, entry)
    side = json.loads((entry / "tev.json").read_text())
    assert info["format"] == "store"
    assert info["fields"]["tev"]["histogram"]["counts"] == side["histogram"]["counts"]
    assert info["fields"]["tev"]["nan"] == 2


def test_text_report_and_plot(tmp_path, capsys):
    path = write(contest_like(), tmp_path / "a.vti")
    png = tmp_path / "hist.png"
    assert main(["info", str(path), "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    assert "dims     (x, y, z)  6 x 5 x 4" in out
    assert "field tev [eV]: min 0.025" in out and "NaN 2  Inf 1" in out
    assert "histogram (16 bins" in out and "#" in out
    assert "values > 0: 48 (40.00% of the points)" in out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    from matplotlib.image import imread
    img = imread(png)
    assert img.shape[0] > 200 and img.shape[1] > 300
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_pig8_json(pig8, capsys):
    assert main(["info", str(pig8), "--json"]) == 0
    captured = capsys.readouterr()
    info = json.loads(captured.out)
    assert "volpipe info: warning:" in captured.err and "133" in captured.err
    assert info["dims"] == [256, 256, 180]
    np.testing.assert_allclose(info["spacing"], [2.004, 2.004, 2.006], atol=5e-4)
    assert info["bounds"] == [0.0, 511.0, 0.0, 511.0, 0.0, 359.0]
    s = info["fields"]["scalar"]
    assert (s["min"], s["max"], s["nan"], s["inf"]) == (0.0, 255.0, 0, 0)
    assert len(info["warnings"]) == 1 and "133" in info["warnings"][0]


def test_unknown_format_exit_2(tmp_path, capsys):
    p = tmp_path / "a.xyz"
    p.write_text("x")
    assert main(["info", str(p)]) == 2
    assert "unknown format '.xyz'; supported:" in capsys.readouterr().err
