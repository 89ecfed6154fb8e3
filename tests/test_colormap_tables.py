"""The shipped tables of volpipe's designed colormaps (volpipe/data/colormaps)."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from volpipe.cli import main
from volpipe.colormaps import MAPS, lut_srgb
from volpipe.colormaps.tables import (SAMPLES, TABLE_DIR, TOLERANCE, design_record, load_table,
                                      read_table, write_tables)


def test_every_map_ships_a_table_of_its_current_design():
    assert sorted(p.stem for p in TABLE_DIR.glob("*.csv")) == sorted(MAPS)
    for name, spec in MAPS.items():
        table, record = read_table(TABLE_DIR / f"{name}.csv")
        assert table.shape == (SAMPLES, 3)
        assert record == design_record(spec), f"{name}: run 'volpipe colormap design --write'"


def test_regenerating_gives_the_shipped_tables(tmp_path):
    # A fresh design of every map (seconds) against the package's tables.
    paths = write_tables(directory=tmp_path)
    assert sorted(p.name for p in paths) == sorted(f"{n}.csv" for n in MAPS)
    for p in paths:
        fresh, rec_fresh = read_table(p)
        shipped, rec_shipped = read_table(TABLE_DIR / p.name)
        assert rec_fresh == rec_shipped
        np.testing.assert_allclose(fresh, shipped, rtol=0, atol=TOLERANCE, err_msg=p.name)


def test_lut_is_the_shipped_table():
    for name in MAPS:
        shipped, _ = read_table(TABLE_DIR / f"{name}.csv")
        assert lut_srgb(f"volpipe:{name}", SAMPLES).tobytes() == np.clip(shipped, 0, 1).tobytes()
        # Other sizes interpolate it: the ends are the table's ends.
        t = lut_srgb(f"volpipe:{name}", 1000)
        np.testing.assert_array_equal(t[[0, -1]], shipped[[0, -1]])


def test_stale_or_missing_table_is_designed_with_a_warning(tmp_path):
    spec = MAPS["heat"]
    (path,) = write_tables(["heat"], directory=tmp_path)
    good = load_table("heat", spec, tmp_path)
    assert not good.flags.writeable
    # The map's design changed after its table was written: the table is not used.
    edited = dataclasses.replace(spec, points=((10.0, 20.0, 18.0),) + spec.points[1:])
    with pytest.warns(UserWarning, match=r"records another design.*design --write heat"):
        fresh = load_table("heat", edited, tmp_path)
    assert np.abs(fresh - good).max() > 1e-3  # a darker start: really re-designed
    with pytest.warns(UserWarning, match="no shipped table"):
        np.testing.assert_array_equal(load_table("heat", spec, tmp_path / "none"), good)


@pytest.mark.parametrize("text, match", [
    ("r,g,b\n0,0,0\n1,1,1\n", "not a volpipe colormap table"),
    ("# design: {\nr,g,b\n0,0,0\n", "design record is not valid JSON"),
    ('# design: {}\nr,g,b\n0,0\n1,1,1\n', r":3: expected three comma-separated numbers"),
    ('# design: {}\nr,g,b\n0,zero,0\n', r":3: expected three comma-separated numbers"),
    ('# design: {}\nr,g,b\n0,0,0\n1,1,1.5\n', "not a volpipe colormap table"),
])
def test_read_table_bad_files(tmp_path, text, match):
    p = tmp_path / "bad.csv"
    p.write_text(text)
    with pytest.raises(ValueError, match=match):
        read_table(p)


def test_cli_write_rejects_a_custom_design(capsys):
    assert main(["colormap", "design", "--write", "--point", "20,10,0", "-o", "x.npy"]) == 2
    assert "designs volpipe's own maps" in capsys.readouterr().err
    assert main(["colormap", "design", "--write", "nosuchmap"]) == 2
    assert "unknown volpipe colormap(s) ['nosuchmap']" in capsys.readouterr().err
    assert main(["colormap", "design", "--point", "20,10,0", "--point", "90,5,0"]) == 2
    assert "give -o" in capsys.readouterr().err
