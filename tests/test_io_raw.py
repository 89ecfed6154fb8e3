"""Raw volumes: MetaImage, NRRD, name-convention raw and .dat; round trips,
cross-checks with VTK's own MetaImage/NRRD readers, hand-written headers, bad input."""
from __future__ import annotations

import gzip

import numpy as np
import pytest

from volpipe.io._common import FormatError
from volpipe.io.raw import (read_dat, read_mhd, read_nrrd, read_raw, write_dat, write_mhd,
                            write_nrrd, write_raw)
from volpipe.volume import Grid, Timestep, Volume

GRID = Grid((6, 4, 3), (-1.0, 0.5, 10.0), (0.5, 2.0, 0.25))


def ramp(grid=GRID) -> np.ndarray:
    z, y, x = np.indices(grid.shape, dtype=np.float32)
    return x + 10 * y + 100 * z


def one(data=None, grid=GRID) -> Timestep:
    return Timestep({"scalar": Volume(ramp(grid) if data is None else data, grid)})


def two() -> Timestep:
    return Timestep({"a": Volume(ramp(), GRID, name="a"), "b": Volume(-ramp(), GRID, name="b")})


def vtk_image(reader_cls, path):
    vtk = pytest.importorskip("vtk")
    from vtk.util import numpy_support as ns
    r = getattr(vtk, reader_cls)()
    r.SetFileName(str(path))
    r.Update()
    img = r.GetOutput()
    arr = ns.vtk_to_numpy(img.GetPointData().GetScalars())
    return img, arr


# ----------------------------------------------------------------------------- MetaImage

@pytest.mark.parametrize("name,compress", [("a.mhd", False), ("a.mhd", True), ("a.mha", False),
                                           ("a.mha", True)])
@pytest.mark.parametrize("dtype", ["uint8", "int16", "float32", "float64"])
def test_mhd_round_trip(tmp_path, name, compress, dtype):
    path = write_mhd(one(), tmp_path / name, dtype=dtype, compress=compress)
    back = read_mhd(path)
    assert back.names == ["scalar"]
    assert back.grid.dims == GRID.dims and back.grid.allclose(GRID)
    np.testing.assert_array_equal(back["scalar"].data, ramp())


def test_mhd_multichannel_round_trip(tmp_path):
    back = read_mhd(write_mhd(two(), tmp_path / "v.mha"))
    assert back.names == ["c0", "c1"]
    np.testing.assert_array_equal(back["c1"].data, -ramp())
    assert read_mhd(tmp_path / "v.mha", fields="c1").names == ["c1"]


@pytest.mark.parametrize("name", ["a.mhd", "a.mha"])
def test_mhd_agrees_with_vtk_reader(tmp_path, name):
    path = write_mhd(one(), tmp_path / name, dtype="int16")
    img, arr = vtk_image("vtkMetaImageReader", path)
    assert img.GetDimensions() == GRID.dims
    np.testing.assert_allclose(img.GetSpacing(), GRID.spacing)
    np.testing.assert_allclose(img.GetOrigin(), GRID.origin)
    np.testing.assert_array_equal(arr.reshape(GRID.shape), ramp())


def test_mhd_handwritten_big_endian_headersize(tmp_path):
    vals = np.arange(24, dtype=">u2")
    (tmp_path / "d.bin").write_bytes(b"JUNKJUNK" + vals.tobytes())
    (tmp_path / "h.mhd").write_text(
        "ObjectType = Image\nNDims = 3\nDimSize = 4 3 2\nElementSize = 1 2 3\nPosition = 5 6 7\n"
        "ElementType = MET_USHORT\nBinaryDataByteOrderMSB = True\nHeaderSize = -1\n"
        "ElementDataFile = d.bin\n")
    t = read_mhd(tmp_path / "h.mhd")
    assert t.grid == Grid((4, 3, 2), (5, 6, 7), (1, 2, 3))
    np.testing.assert_array_equal(t["scalar"].data.ravel(), np.arange(24))


def test_mhd_size_disagrees(tmp_path):
    path = write_mhd(one(), tmp_path / "a.mhd", dtype="int16")
    (tmp_path / "a.raw").write_bytes(bytes(100))
    with pytest.raises(FormatError, match=r"a\.mhd: data \(a\.raw\) has 100 bytes, expected 144 = "
                                          r"dims \(6, 4, 3\) x 1 channel\(s\) x 2 bytes \(int16\)"):
        read_mhd(path)


def test_mhd_bad_header(tmp_path):
    p = tmp_path / "b.mhd"
    p.write_text("NDims = 3\nDimSize = 4 3\nElementType = MET_FLOAT\nElementDataFile = b.raw\n")
    with pytest.raises(FormatError, match=r"b\.mhd: DimSize='4 3', expected 3 integers"):
        read_mhd(p)
    p.write_text("NDims = 3\nDimSize = 4 3 2\nElementType = MET_COMPLEX\nElementDataFile = b.raw\n")
    with pytest.raises(FormatError, match=r"b\.mhd: ElementType='MET_COMPLEX', expected one of"):
        read_mhd(p)
    p.write_text("NDims = 3\nDimSize = 4 3 2\nElementType = MET_FLOAT\nElementDataFile = nope.raw\n")
    with pytest.raises(FileNotFoundError, match=r"b\.mhd: ElementDataFile 'nope\.raw' not found"):
        read_mhd(p)
    p.write_text("NDims = 3\nDimSize = 4 3 2\nTransformMatrix = 0 1 0 1 0 0 0 0 1\n"
                 "ElementType = MET_FLOAT\nElementDataFile = b.raw\n")
    with pytest.raises(FormatError, match=r"b\.mhd: TransformMatrix=.* not the identity"):
        read_mhd(p)
    p.write_bytes(b"\x89PNG garbage")
    with pytest.raises(FormatError, match=r"b\.mhd: .*(not 'Key = Value'|no ElementDataFile)"):
        read_mhd(p)


def test_mhd_corrupt_zlib(tmp_path):
    path = write_mhd(one(), tmp_path / "a.mhd", compress=True)
    (tmp_path / "a.zraw").write_bytes(b"\x00" * 50)
    with pytest.raises(FormatError, match=r"a\.mhd: corrupt zlib data in a\.zraw"):
        read_mhd(path)


# ----------------------------------------------------------------------------- NRRD

@pytest.mark.parametrize("name", ["a.nrrd", "a.nhdr"])
@pytest.mark.parametrize("encoding", ["raw", "gzip"])
@pytest.mark.parametrize("dtype", ["uint8", "uint16", "float32", "float64"])
def test_nrrd_round_trip(tmp_path, name, encoding, dtype):
    path = write_nrrd(one(), tmp_path / name, dtype=dtype, encoding=encoding)
    back = read_nrrd(path)
    assert back.grid.dims == GRID.dims and back.grid.allclose(GRID)
    np.testing.assert_array_equal(back["scalar"].data, ramp())


def test_nrrd_vector_round_trip(tmp_path):
    back = read_nrrd(write_nrrd(two(), tmp_path / "v.nrrd"))
    assert back.names == ["c0", "c1"] and back.grid.allclose(GRID)
    np.testing.assert_array_equal(back["c0"].data, ramp())
    np.testing.assert_array_equal(back["c1"].data, -ramp())


@pytest.mark.parametrize("name", ["a.nrrd", "a.nhdr"])
def test_nrrd_agrees_with_vtk_reader(tmp_path, name):
    # vtkNrrdReader takes a short first axis (<= 9 or so) for components, so use nx = 12.
    g = Grid((12, 4, 3), GRID.origin, GRID.spacing)
    path = write_nrrd(one(grid=g), tmp_path / name, dtype="float32")
    img, arr = vtk_image("vtkNrrdReader", path)
    assert img.GetDimensions() == g.dims
    np.testing.assert_allclose(img.GetSpacing(), g.spacing)
    np.testing.assert_allclose(img.GetOrigin(), g.origin)
    np.testing.assert_array_equal(arr.reshape(g.shape), ramp(g))


def test_nrrd_handwritten(tmp_path):
    vals = np.arange(24, dtype=">i2")
    p = tmp_path / "h.nrrd"
    p.write_bytes(b"NRRD0001\n# a comment\ntype: short\ndimension: 3\nsizes: 4 3 2\n"
                  b"spacings: 0.5 1 2\naxis mins: 1 2 3\nendian: big\nencoding: gz\n"
                  b"key:=value\n\n" + gzip.compress(vals.tobytes()))
    t = read_nrrd(p)
    assert t.grid == Grid((4, 3, 2), (1, 2, 3), (0.5, 1, 2))
    np.testing.assert_array_equal(t["scalar"].data.ravel(), np.arange(24))


def test_nrrd_size_disagrees(tmp_path):
    path = write_nrrd(one(), tmp_path / "a.nhdr", dtype="uint16")
    (tmp_path / "a.raw").write_bytes(bytes(10))
    with pytest.raises(FormatError, match=r"a\.nhdr: data \(a\.raw, raw\) has 10 bytes, expected 144"):
        read_nrrd(path)
    path = write_nrrd(one(), tmp_path / "b.nrrd", dtype="uint16")
    path.write_bytes(path.read_bytes()[:-4])
    with pytest.raises(FormatError, match=r"b\.nrrd: data \(b\.nrrd, raw\) has 140 bytes, expected 144"):
        read_nrrd(path)


def test_nrrd_bad_header(tmp_path):
    p = tmp_path / "b.nrrd"
    p.write_bytes(b"P5 not nrrd\n")
    with pytest.raises(FormatError, match=r"b\.nrrd: first line b'P5 not nrrd\\n', expected the NRRD magic"):
        read_nrrd(p)
    p.write_bytes(b"NRRD0004\ntype: float\ndimension: 3\nsizes: 4 3 2\nencoding: hex\n\n")
    with pytest.raises(FormatError, match=r"b\.nrrd: encoding 'hex', expected raw, gzip or bzip2"):
        read_nrrd(p)
    p.write_bytes(b"NRRD0004\ntype: float\ndimension: 3\nsizes: 4 3 2\nencoding: raw\n"
                  b"space directions: (0,1,0) (1,0,0) (0,0,1)\n\n" + bytes(96))
    with pytest.raises(FormatError, match=r"b\.nrrd: space directions .* not a positive diagonal"):
        read_nrrd(p)
    p.write_bytes(b"NRRD0004\ntype: quad\ndimension: 3\nsizes: 4 3 2\nencoding: raw\n\n")
    with pytest.raises(FormatError, match=r"b\.nrrd: type 'quad', expected one of"):
        read_nrrd(p)


def test_nrrd_corrupt_gzip(tmp_path):
    p = tmp_path / "c.nrrd"
    p.write_bytes(b"NRRD0004\ntype: float\ndimension: 3\nsizes: 4 3 2\nencoding: gzip\n\n" + b"xx" * 20)
    with pytest.raises(FormatError, match=r"c\.nrrd: corrupt gzip data in c\.nrrd"):
        read_nrrd(p)


# ----------------------------------------------------------------------------- raw by name, .dat

@pytest.mark.parametrize("dtype", ["uint8", "int8", "uint16", "int16", "uint32", "int32",
                                   "float32", "float64"])
def test_raw_by_name_round_trip(tmp_path, dtype):
    data = ramp() - 110 if dtype == "int8" else ramp()  # ramp() spans 0..235
    path = write_raw(one(data), tmp_path, "skull", dtype=dtype)
    assert path.name == f"skull_6x4x3_{dtype}.raw"
    assert path.stat().st_size == 72 * np.dtype(dtype).itemsize
    back = read_raw(path)
    assert back.grid.dims == (6, 4, 3) and back.grid.spacing == (1.0, 1.0, 1.0)
    np.testing.assert_array_equal(back["scalar"].data, data)


def test_raw_by_name_layout_is_x_fastest(tmp_path):
    p = tmp_path / "v_3x2x2_uint16.raw"
    np.arange(12, dtype="<u2").tofile(p)
    d = read_raw(p)["scalar"].data
    assert d.shape == (2, 2, 3) and d[1, 0, 2] == 2 + 3 * (0 + 2 * 1)


def test_raw_by_name_size_disagrees(tmp_path):
    p = tmp_path / "skull_8x8x8_uint16.raw"
    p.write_bytes(bytes(1000))
    with pytest.raises(FormatError, match=r"skull_8x8x8_uint16\.raw: file has 1000 bytes, expected 1024"
                                          r" = dims \(8, 8, 8\) x 1 channel\(s\) x 2 bytes \(uint16\)"):
        read_raw(p)


def test_raw_bad_name(tmp_path):
    p = tmp_path / "skull_8x8_uint16.raw"
    p.write_bytes(bytes(128))
    with pytest.raises(FormatError, match=r"skull_8x8_uint16\.raw: name does not follow name_WxHxD_dtype"):
        read_raw(p)


def test_dat_round_trip_and_layout(tmp_path):
    path = write_dat(one(), tmp_path / "a.dat")
    assert path.stat().st_size == 6 + 2 * 72
    np.testing.assert_array_equal(np.fromfile(path, "<u2", count=3), [6, 4, 3])
    back = read_dat(path)
    assert back.grid.dims == (6, 4, 3)
    np.testing.assert_array_equal(back["scalar"].data, ramp())


def test_dat_size_disagrees(tmp_path):
    p = tmp_path / "a.dat"
    p.write_bytes(np.array([4, 4, 4], "<u2").tobytes() + bytes(100))
    with pytest.raises(FormatError, match=r"a\.dat: voxel data \(after the 6-byte header\) has 100 bytes, "
                                          r"expected 128 = dims \(4, 4, 4\)"):
        read_dat(p)
    p.write_bytes(b"\x01")
    with pytest.raises(FormatError, match=r"a\.dat: 1 bytes, expected at least the 6-byte"):
        read_dat(p)
    p.write_bytes(np.array([4, 0, 4], "<u2").tobytes())
    with pytest.raises(FormatError, match=r"a\.dat: header dims \[4, 0, 4\], expected each >= 1"):
        read_dat(p)


def test_writers_reject_values_that_do_not_fit(tmp_path):
    bad = ramp()
    bad[0, 0, 0] = np.nan
    with pytest.raises(ValueError, match=r"do not fit uint16"):
        write_dat(one(bad), tmp_path / "a.dat")
    with pytest.raises(ValueError, match=r"do not fit uint8"):
        write_raw(one(ramp() * 10), tmp_path, "x", dtype="uint8")
    assert not list(tmp_path.iterdir())
