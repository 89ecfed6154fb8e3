"""volpipe.io.read / write: dispatch by path, field selection, unknown formats."""
from __future__ import annotations

import numpy as np
import pytest

import volpipe
from volpipe.io import FormatError, detect_format, field_names, read, write
from volpipe.volume import Grid, Timestep, Volume

GRID = Grid((5, 4, 3), (1.0, 2.0, 3.0), (0.5, 1.0, 2.0))
DATA = np.arange(60, dtype=np.float32).reshape(GRID.shape)

# name -> (format, keeps the grid's origin/spacing)
FORMATS = {"a.vti": ("vti", True), "a.fld": ("fld", True), "a.mhd": ("mhd", True),
           "a.mha": ("mha", True), "a.nhdr": ("nhdr", True), "a.nrrd": ("nrrd", True),
           "a.dat": ("dat", False), "a_5x4x3_uint8.raw": ("raw", False), "entry": ("store", True)}


def one() -> Timestep:
    return Timestep({"scalar": Volume(DATA, GRID)})


@pytest.mark.parametrize("name", list(FORMATS))
def test_write_read_every_format(tmp_path, name):
    fmt, keeps_grid = FORMATS[name]
    path = write(one(), tmp_path / name)
    assert detect_format(path) == fmt
    back = read(path)
    assert back.names == ["scalar"]
    assert back.grid.dims == GRID.dims
    if keeps_grid:
        assert back.grid.allclose(GRID)
    np.testing.assert_array_equal(back["scalar"].data, DATA)
    assert read(str(path), fields="scalar").names == ["scalar"]
    with pytest.raises(KeyError, match=r"field\(s\) \['rho'\] not found; the file has \['scalar'\]"):
        read(path, fields=["rho"])


def test_lazy_top_level_read(tmp_path):
    path = write(one(), tmp_path / "a.vti")
    np.testing.assert_array_equal(volpipe.read(path)["scalar"].data, DATA)


def test_field_names_from_headers_only(tmp_path):
    ts = Timestep({"v02": Volume(DATA, GRID, name="v02"), "tev": Volume(DATA, GRID, name="tev")})
    assert field_names(write(ts, tmp_path / "a.vti")) == ["v02", "tev"]
    assert field_names(write(ts, tmp_path / "entry")) == ["v02", "tev"]
    assert field_names(write(one(), tmp_path / "a.fld")) is None


def test_unknown_format_lists_supported(tmp_path):
    p = tmp_path / "a.xyz"
    p.write_bytes(b"1234")
    with pytest.raises(FormatError, match=r"a\.xyz: unknown format '\.xyz'; supported: \.vti.*\.fld.*"
                                          r"\.mhd.*\.nrrd.*name_WxHxD_dtype\.raw.*\.dat.*store"):
        read(p)
    with pytest.raises(FormatError, match=r"unknown format"):
        detect_format(p)
    with pytest.raises(FormatError, match=r"b\.png: no writer for '\.png'"):
        write(one(), tmp_path / "b.png")


def test_raw_without_header_or_convention(tmp_path):
    p = tmp_path / "scan.raw"
    p.write_bytes(bytes(60))
    with pytest.raises(FormatError, match=r"scan\.raw: a \.raw file needs a header \(\.mhd, \.nhdr\) "
                                          r"or a name like name_WxHxD_dtype\.raw"):
        read(p)
    write(one(), tmp_path / "scan.mhd")
    with pytest.raises(FormatError, match=r"scan\.raw: headerless raw data; read its header scan\.mhd"):
        read(tmp_path / "scan.raw")
    with pytest.raises(FormatError, match=r"must be named name_5x4x3_dtype\.raw"):
        write(one(), tmp_path / "x_4x4x4_uint8.raw")


def test_missing_path(tmp_path):
    with pytest.raises(FileNotFoundError, match=r"nothing\.vti: no such file"):
        read(tmp_path / "nothing.vti")


hypothesis = pytest.importorskip("hypothesis")
from hypothesis import given, settings, strategies as st  # noqa: E402
from hypothesis.extra.numpy import arrays  # noqa: E402


@settings(max_examples=30, deadline=None)
@given(data=st.tuples(st.integers(1, 9), st.integers(1, 9), st.integers(1, 9)).flatmap(
           lambda s: arrays(np.float32, s, elements=st.floats(width=32, allow_nan=True,
                                                              allow_infinity=True))),
       spacing=st.tuples(*[st.floats(1e-3, 1e4)] * 3),
       fmt=st.sampled_from(["a.vti", "a.fld", "a.mha", "a.nrrd", "entry"]))
def test_float_round_trip_is_bit_exact(tmp_path_factory, data, spacing, fmt):
    g = Grid((data.shape[2], data.shape[1], data.shape[0]), (0.0, -1.0, 2.0), spacing)
    path = write(Timestep({"scalar": Volume(data, g)}), tmp_path_factory.mktemp("rt") / fmt)
    back = read(path)["scalar"]
    np.testing.assert_array_equal(back.data.view(np.uint32), data.view(np.uint32))
    assert back.grid.dims == g.dims
    # .fld stores extents, not spacing: an axis of one point has none, and
    # spacing = (max - min) / (dim - 1) is exact only to rounding.
    axes = [i for i in range(3) if g.dims[i] > 1] if fmt == "a.fld" else [0, 1, 2]
    np.testing.assert_allclose(np.take(back.grid.spacing, axes), np.take(spacing, axes),
                               rtol=1e-9 if fmt == "a.fld" else 1e-15)
    assert (back.stats.nan, back.stats.inf) == (int(np.isnan(data).sum()), int(np.isinf(data).sum()))
