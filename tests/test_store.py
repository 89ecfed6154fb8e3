"""The volume store: round trip, memory map, sidecar statistics, atomic writes."""
from __future__ import annotations

import json

import numpy as np
import pytest

import volpipe.io.store as store
from volpipe.io._common import FormatError
from volpipe.io.store import (HIST_BINS, PERCENTILES, field_stats, is_store_entry, read_store,
                              store_entry_path, write_store)
from volpipe.volume import FieldStats, Grid, Timestep, Volume

GRID = Grid((8, 6, 5), (-2.3e6, -5e5, -1.2e6), (154.0, 94.0, 80.0))


def make(names=("v02", "tev"), grid=GRID, seed=0) -> Timestep:
    rng = np.random.default_rng(seed)
    fields = {n: Volume(rng.gamma(2.0, 1.0 + i, grid.shape).astype(np.float32), grid, name=n,
                        units="eV" if n == "tev" else "", source="/data/x_00042.vti")
              for i, n in enumerate(names)}
    return Timestep(fields, timestep=42, run="yA31", source="/data/x_00042.vti")


def test_round_trip_and_memory_map(tmp_path):
    ts = make()
    entry = write_store(ts, tmp_path / "e")
    assert sorted(p.name for p in entry.iterdir()) == ["tev.json", "tev.npy", "timestep.json",
                                                       "v02.json", "v02.npy"]
    back = read_store(entry)
    assert (back.run, back.timestep, back.names) == ("yA31", 42, ["v02", "tev"])
    assert back.grid == GRID
    for n in ts:
        d = back[n].data
        assert isinstance(d, np.memmap) and d.mode == "r"
        assert d.dtype == np.float32 and d.flags.c_contiguous and d.shape == (5, 6, 8)
        np.testing.assert_array_equal(d, ts[n].data)
    assert back["tev"].units == "eV" and back["tev"].source == "/data/x_00042.vti"
    # The .npy is a plain NumPy file: anyone can map it.
    m = np.load(entry / "v02.npy", mmap_mode="r")
    np.testing.assert_array_equal(m, ts["v02"].data)
    loaded = read_store(entry, mmap=False)["v02"].data
    assert not isinstance(loaded, np.memmap)
    np.testing.assert_array_equal(loaded, ts["v02"].data)


def test_sidecar_statistics_are_exact(tmp_path):
    ts = make(names=("prs",))
    d = ts["prs"].data
    d[0, 0, :3] = np.nan
    d[1, 1, 1] = np.inf
    d[2, 2, 2] = -np.inf
    entry = write_store(ts, tmp_path / "e")
    side = field_stats(entry, "prs")
    fin = d[np.isfinite(d)]
    assert (side["nan"], side["inf"], side["finite"]) == (3, 2, d.size - 5)
    assert side["min"] == float(fin.min()) and side["max"] == float(fin.max())
    assert side["mean"] == pytest.approx(float(fin.astype(np.float64).mean()), rel=1e-12)
    assert list(side["percentiles"]) == [f"{p:g}" for p in PERCENTILES]
    np.testing.assert_allclose(list(side["percentiles"].values()), np.percentile(fin, PERCENTILES))
    h = side["histogram"]
    assert len(h["counts"]) == HIST_BINS and len(h["edges"]) == HIST_BINS + 1
    assert sum(h["counts"]) == fin.size
    assert h["edges"][0] == side["min"] and h["edges"][-1] == pytest.approx(side["max"])
    np.testing.assert_array_equal(h["counts"], np.histogram(fin, HIST_BINS, (fin.min(), fin.max()))[0])
    assert side["grid"] == GRID.to_dict()
    assert (side["timestep"], side["run"], side["units"]) == (42, "yA31", "")
    # The stats of the read volume come from the sidecar and match a fresh pass.
    vol = read_store(entry)["prs"]
    assert vol.stats == FieldStats.of(np.asarray(vol.data))


def test_all_nan_field_gives_strict_json(tmp_path):
    ts = Timestep({"x": Volume(np.full(GRID.shape, np.nan, np.float32), GRID, name="x")})
    entry = write_store(ts, tmp_path / "e")
    text = (entry / "x.json").read_text()
    assert "NaN" not in text
    side = json.loads(text)
    assert side["min"] is None and side["nan"] == GRID.n_points
    assert sum(side["histogram"]["counts"]) == 0
    assert np.isnan(read_store(entry)["x"].stats.min)


def test_constant_field_histogram(tmp_path):
    ts = Timestep({"c": Volume(np.full(GRID.shape, 3.0, np.float32), GRID, name="c")})
    h = field_stats(write_store(ts, tmp_path / "e"), "c")["histogram"]
    assert sum(h["counts"]) == GRID.n_points and max(h["counts"]) == GRID.n_points


def test_select_fields_and_missing(tmp_path):
    entry = write_store(make(names=("v02", "v03", "tev")), tmp_path / "e", fields=["v03"])
    assert json.loads((entry / "timestep.json").read_text())["fields"] == ["v03"]
    with pytest.raises(KeyError, match=r"e: field\(s\) \['tev'\] not found; the file has \['v03'\]"):
        read_store(entry, fields=["tev"])
    with pytest.raises(KeyError, match=r"no sidecar for field 'rho'; the entry has \['v03'\]"):
        field_stats(entry, "rho")


def test_adding_fields_keeps_others_on_the_same_grid(tmp_path):
    ts = make(names=("v02", "tev"))
    entry = write_store(ts, tmp_path / "e", fields=["v02"])
    write_store(ts, entry, fields=["tev"])
    assert read_store(entry).names == ["v02", "tev"]
    other = make(names=("prs",), grid=Grid((4, 4, 4)))
    write_store(other, entry)  # a different grid replaces the entry's listing
    assert read_store(entry).names == ["prs"]


def test_interrupted_write_leaves_nothing_that_looks_complete(tmp_path, monkeypatch):
    ts = make(names=("v02", "v03", "tev"))
    real_save = np.save
    calls = []

    def failing_save(fh, arr, **kw):
        calls.append(1)
        if len(calls) == 2:          # the second field: half the bytes, then the disk fills
            fh.write(b"\x93NUMPY partial")
            raise OSError("No space left on device")
        real_save(fh, arr, **kw)
    monkeypatch.setattr(store.np, "save", failing_save)
    entry = tmp_path / "e"
    with pytest.raises(OSError, match="No space left"):
        write_store(ts, entry)
    assert not is_store_entry(entry)
    # Only whole files under final names; no temporary left behind.
    assert sorted(p.name for p in entry.iterdir()) == ["v02.json", "v02.npy"]
    with pytest.raises(FormatError, match=r"e: incomplete store entry: no timestep\.json "
                                          r"\(an interrupted write\? found \['v02\.npy'\]\)"):
        read_store(entry)
    # Rewriting a complete entry that then fails also leaves it marked incomplete.
    monkeypatch.setattr(store.np, "save", real_save)
    write_store(ts, entry)
    assert is_store_entry(entry)
    calls.clear()
    monkeypatch.setattr(store.np, "save", failing_save)
    with pytest.raises(OSError):
        write_store(make(names=("v02", "v03", "tev"), seed=1), entry)
    assert not is_store_entry(entry)
    with pytest.raises(FormatError, match="incomplete store entry"):
        read_store(entry)


def test_bad_entries(tmp_path):
    entry = write_store(make(), tmp_path / "root" / "yA31" / "00042")
    with pytest.raises(FormatError, match=r"yA31: a directory of store entries \(\['00042'\]\)"):
        read_store(tmp_path / "root" / "yA31")
    (entry / "tev.npy").unlink()
    with pytest.raises(FormatError, match=r"00042: field 'tev' is listed in timestep\.json but tev\.npy is missing"):
        read_store(entry)
    assert read_store(entry, fields=["v02"]).names == ["v02"]
    np.save(entry / "tev.npy", np.zeros((2, 2, 2), np.float64))
    with pytest.raises(FormatError, match=r"tev\.npy: dtype float64, shape \(2, 2, 2\), expected float32 "
                                          r"C-order \(5, 6, 8\)"):
        read_store(entry)
    (entry / "timestep.json").write_text("{not json")
    with pytest.raises(FormatError, match=r"timestep\.json: not a valid store index"):
        read_store(entry)
    with pytest.raises(FileNotFoundError, match=r"nowhere: no such store entry"):
        read_store(tmp_path / "nowhere")
    with pytest.raises(ValueError, match=r"field name 'a/b' cannot be a store file name"):
        write_store(Timestep({"a/b": Volume(np.zeros((2, 2, 2)), name="a/b")}), tmp_path / "x")


def test_entry_path_convention(tmp_path):
    assert store_entry_path(tmp_path, "yA31", 4566) == tmp_path / "yA31" / "04566"
    assert store_entry_path(tmp_path, None, None) == tmp_path / "_" / "static"


def test_positive_count(tmp_path):
    d = np.zeros(GRID.shape, np.float32)
    d[0, :2, :3] = 0.5      # 6 positive
    d[1, 0, 0] = -1.0
    d[2, 0, 0] = np.inf     # not finite: not counted
    d[3, 0, 0] = np.nan
    side = field_stats(write_store(Timestep({"v03": Volume(d, GRID, name="v03")}), tmp_path / "e"), "v03")
    assert side["positive"] == 6


def test_atomic_writes_get_the_umask_mode_not_mkstemps_0600(tmp_path):
    import os
    import stat

    from volpipe.io._common import atomic_write_bytes

    out = tmp_path / "x.bin"
    atomic_write_bytes(out, b"abc")
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(out.stat().st_mode) == 0o666 & ~umask
