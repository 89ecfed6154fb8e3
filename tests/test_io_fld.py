"""AVS field files: the real pig8.fld, round trips, and bad input."""
from __future__ import annotations

import warnings

import numpy as np
import pytest

from volpipe.io._common import FormatError
from volpipe.io.fld import read_fld, write_fld
from volpipe.volume import Grid, Timestep, Volume

GRID = Grid((6, 4, 3), (-1.0, 0.0, 10.0), (0.5, 2.0, 0.25))


def ramp(grid=GRID, scale=1.0) -> np.ndarray:
    z, y, x = np.indices(grid.shape, dtype=np.float32)
    return (x + 10 * y + 100 * z) * scale


def header(**over) -> bytes:
    keys = {"ndim": "3", "dim1": "4", "dim2": "3", "dim3": "2", "nspace": "3", "veclen": "1",
            "data": "byte", "field": "uniform", "min_ext": "0 0 0", "max_ext": "3 2 1"}
    keys.update(over)
    lines = ["# AVS field file"] + [f"{k}={v}   # comment" for k, v in keys.items() if v is not None]
    return ("\n".join(lines) + "\n").encode() + b"\f\f"


def test_pig8(pig8):
    with pytest.warns(UserWarning, match=r"pig8\.fld.*133\.0.*359\.0.*using the header"):
        t = read_fld(pig8)
    v = t["scalar"]
    assert t.grid.dims == (256, 256, 180)
    assert v.shape == (180, 256, 256)
    np.testing.assert_allclose(t.grid.spacing, (511 / 255, 511 / 255, 359 / 179))
    np.testing.assert_allclose(t.grid.spacing, (2.004, 2.004, 2.006), atol=5e-4)
    assert t.grid.origin == (0.0, 0.0, 0.0)
    assert t.grid.bounds == (0.0, 511.0, 0.0, 511.0, 0.0, 359.0)
    assert (v.stats.min, v.stats.max, v.stats.nan, v.stats.inf) == (0.0, 255.0, 0, 0)
    # x is fastest in the file: the byte at offset x + 256*(y + 256*z) after the header.
    raw = pig8.read_bytes()
    start = raw.index(b"\f\f") + 2
    for x, y, z in ((0, 0, 0), (200, 10, 3), (17, 130, 90), (255, 255, 179)):
        assert v.data[z, y, x] == raw[start + x + 256 * (y + 256 * z)]


@pytest.mark.parametrize("dtype", ["byte", "short", "integer", "float", "double"])
def test_round_trip(tmp_path, dtype):
    data = ramp()
    ts = Timestep({"scalar": Volume(data, GRID, name="scalar")})
    path = write_fld(ts, tmp_path / "a.fld", dtype=dtype)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # own trailer agrees with the header: no warning
        back = read_fld(path)
    assert back.grid.dims == GRID.dims and back.grid.allclose(GRID)
    np.testing.assert_array_equal(back["scalar"].data, data)


def test_round_trip_vector_and_no_trailer(tmp_path):
    ts = Timestep({"a": Volume(ramp(), GRID, name="a", units="K"),
                   "b": Volume(-ramp(), GRID, name="b", units="m")})
    back = read_fld(write_fld(ts, tmp_path / "v.fld", trailer=False))
    assert back.names == ["a", "b"]
    assert (back["a"].units, back["b"].units) == ("K", "m")
    np.testing.assert_array_equal(back["b"].data, -ramp())
    assert read_fld(tmp_path / "v.fld", fields=["b"]).names == ["b"]


def test_handwritten_file_with_comments_and_big_endian(tmp_path):
    vals = np.arange(24, dtype=">f4")
    p = tmp_path / "h.fld"
    p.write_bytes(header(data="xdr_float", min_ext="1 2 3", max_ext="4 8 5") + vals.tobytes())
    t = read_fld(p)
    assert t.grid.origin == (1.0, 2.0, 3.0) and t.grid.spacing == (1.0, 3.0, 2.0)
    np.testing.assert_array_equal(t["scalar"].data.ravel(), np.arange(24))
    assert t["scalar"].data[1, 2, 3] == 3 + 4 * (2 + 3 * 1)


def test_trailing_extents_disagree_warns_and_header_wins(tmp_path):
    p = tmp_path / "t.fld"
    tail = np.array([0, 3, 0, 2, 0, 7], "<f4").tobytes()
    p.write_bytes(header() + bytes(24) + tail)
    with pytest.warns(UserWarning, match=r"t\.fld: trailing extents .*7\.0.*max_ext=\[3\.0, 2\.0, 1\.0\]"):
        t = read_fld(p)
    assert t.grid.bounds == (0.0, 3.0, 0.0, 2.0, 0.0, 1.0)


def test_extents_from_trailer_when_header_has_none(tmp_path):
    p = tmp_path / "t.fld"
    p.write_bytes(header(min_ext=None, max_ext=None) + bytes(24)
                  + np.array([0, 6, 0, 4, 0, 2], "<f4").tobytes())
    assert read_fld(p).grid.spacing == (2.0, 2.0, 2.0)


# ----------------------------------------------------------------------------- bad input

def test_no_form_feeds(tmp_path):
    p = tmp_path / "x.fld"
    p.write_bytes(header()[:-2] + bytes(24))
    with pytest.raises(FormatError, match=r"x\.fld: no '\\f\\f'"):
        read_fld(p)


def test_size_disagrees_with_header(tmp_path):
    p = tmp_path / "x.fld"
    p.write_bytes(header(data="short") + bytes(30))
    with pytest.raises(FormatError, match=r"x\.fld: 30 bytes after the header, expected 48 = \[4, 3, 2\]"
                                          r" x veclen 1 x 2 bytes \(short\)"):
        read_fld(p)


def test_truncated(tmp_path):
    path = write_fld(Timestep({"s": Volume(ramp(), GRID)}), tmp_path / "x.fld")
    path.write_bytes(path.read_bytes()[:-40])
    with pytest.raises(FormatError, match=r"x\.fld: \d+ bytes after the header, expected 288"):
        read_fld(path)


@pytest.mark.parametrize("over,match", [
    ({"data": "complex"}, r"data='complex', expected one of"),
    ({"field": "rectilinear"}, r"field='rectilinear', only 'uniform'"),
    ({"ndim": "4"}, r"ndim=4, expected 1, 2 or 3"),
    ({"dim2": "three"}, r"dim2='three', expected an integer"),
    ({"dim3": None}, r"no dim3="),
    ({"max_ext": "3 2"}, r"max_ext='3 2', expected 3 numbers"),
    ({"max_ext": "3 0 1"}, r"give spacing .* expected max_ext > min_ext"),
])
def test_bad_header_values(tmp_path, over, match):
    p = tmp_path / "x.fld"
    p.write_bytes(header(**over) + bytes(24))
    with pytest.raises(FormatError, match=r"x\.fld: .*" + match):
        read_fld(p)


def test_missing_field(tmp_path):
    path = write_fld(Timestep({"s": Volume(ramp(), GRID)}), tmp_path / "x.fld")
    with pytest.raises(KeyError, match=r"x\.fld: field\(s\) \['rho'\] not found; the file has \['scalar'\]"):
        read_fld(path, fields=["rho"])


def test_integer_write_rejects_values_that_do_not_fit(tmp_path):
    ts = Timestep({"s": Volume(ramp(scale=10.0), GRID)})
    with pytest.raises(ValueError, match=r"do not fit data=byte \(0\.\.255\)"):
        write_fld(ts, tmp_path / "x.fld", dtype="byte")
    assert not list(tmp_path.iterdir())
