"""VTK XML ImageData: round trips with VTK's own reader and writer in every
mode, selective reading, the validity mask, and every kind of bad input."""
from __future__ import annotations

import itertools
import re

import numpy as np
import pytest

from volpipe.io._common import FormatError
from volpipe.io.vti import read_vti, scan_vti, write_vti
from volpipe.volume import Grid, Timestep, Volume

vtk = pytest.importorskip("vtk")
from vtk.util import numpy_support as ns  # noqa: E402

GRID = Grid((7, 5, 4), (-1.0, 2.0, 3.5), (0.5, 0.25, 2.0))


def make_timestep(grid=GRID, names=("rho", "prs", "v02")) -> Timestep:
    rng = np.random.default_rng(42)
    fields = {n: Volume(rng.standard_normal(grid.shape).astype(np.float32) * (i + 1), grid, name=n)
              for i, n in enumerate(names)}
    return Timestep(fields)


def vtk_read(path):
    r = vtk.vtkXMLImageDataReader()
    r.SetFileName(str(path))
    r.Update()
    return r.GetOutput()


@pytest.mark.parametrize("compress", [True, False])
def test_written_file_reads_back_in_vtk_and_in_volpipe(tmp_path, compress):
    ts = make_timestep()
    path = write_vti(ts, tmp_path / "pv_insitu_7x5x4_04566.vti", compress=compress)
    img = vtk_read(path)
    assert img.GetDimensions() == GRID.dims
    assert np.allclose(img.GetOrigin(), GRID.origin)
    assert np.allclose(img.GetSpacing(), GRID.spacing)
    for name, vol in ts.fields.items():
        got = ns.vtk_to_numpy(img.GetPointData().GetArray(name)).reshape(GRID.shape)
        assert got.dtype == np.float32
        np.testing.assert_array_equal(got, vol.data)
    back = read_vti(path)
    assert back.names == ["rho", "prs", "v02"]
    assert back.timestep == 4566
    assert back.grid.allclose(GRID) and back.grid.dims == GRID.dims
    assert back["prs"].units == "ubar" and back["rho"].units == "g/cm^3"
    for name, vol in ts.fields.items():
        np.testing.assert_array_equal(back[name].data, vol.data)


def test_axis_order_is_z_y_x(tmp_path):
    # A field equal to its x index must vary along the last array axis.
    g = Grid((6, 3, 2))
    x = np.broadcast_to(np.arange(6, dtype=np.float32), g.shape).copy()
    write_vti(Timestep({"x": Volume(x, g, name="x")}), tmp_path / "a.vti")
    img = vtk_read(tmp_path / "a.vti")
    arr = img.GetPointData().GetArray("x")
    # VTK point id = i + nx*(j + ny*k); point (i=5, j=1, k=1) has x index 5.
    assert arr.GetValue(5 + 6 * (1 + 3 * 1)) == 5.0
    np.testing.assert_array_equal(read_vti(tmp_path / "a.vti")["x"].data[1, 2, :], np.arange(6))


@pytest.mark.parametrize("mode,encode,compressor,header",
                         list(itertools.product(("appended", "binary", "ascii"), (True, False),
                                                (None, "zlib", "lzma"), (32, 64))))
def test_reads_every_vtk_writer_mode(tmp_path, mode, encode, compressor, header):
    rng = np.random.default_rng(1)
    a = rng.random(GRID.shape, dtype=np.float32)
    b = rng.standard_normal(GRID.shape)
    m = (a * 10).astype(np.int16)
    img = vtk.vtkImageData()
    img.SetDimensions(*GRID.dims)
    img.SetOrigin(*GRID.origin)
    img.SetSpacing(*GRID.spacing)
    for n, arr in (("rho", a), ("prs", b), ("mat", m)):
        v = ns.numpy_to_vtk(arr.ravel(), deep=True)
        v.SetName(n)
        img.GetPointData().AddArray(v)
    # What ParaView's in-situ writer adds: a validity mask (char), ghost types, field data.
    mask = vtk.vtkCharArray()
    mask.SetName("vtkValidPointMask")
    mask.SetNumberOfValues(GRID.n_points)
    for i in range(GRID.n_points):
        mask.SetValue(i, chr(i % 2))
    img.GetPointData().AddArray(mask)
    ghost = ns.numpy_to_vtk(np.zeros(GRID.n_points, np.uint8), deep=True)
    ghost.SetName("vtkGhostType")
    img.GetPointData().AddArray(ghost)
    tv = ns.numpy_to_vtk(np.array([0.25]), deep=True)
    tv.SetName("TimeValue")
    img.GetFieldData().AddArray(tv)
    w = vtk.vtkXMLImageDataWriter()
    w.SetInputData(img)
    w.SetFileName(str(tmp_path / "v.vti"))
    {"appended": w.SetDataModeToAppended, "binary": w.SetDataModeToBinary,
     "ascii": w.SetDataModeToAscii}[mode]()
    w.SetEncodeAppendedData(encode)
    {None: w.SetCompressorTypeToNone, "zlib": w.SetCompressorTypeToZLib,
     "lzma": w.SetCompressorTypeToLZMA}[compressor]()
    (w.SetHeaderTypeToUInt32 if header == 32 else w.SetHeaderTypeToUInt64)()
    assert w.Write() == 1
    t = read_vti(tmp_path / "v.vti", fields=["prs", "mat", "rho"])
    assert t.names == ["prs", "mat", "rho"]
    assert t.grid.allclose(GRID)
    rtol = 1e-6 if mode == "ascii" else 0  # VTK's ascii keeps ~7 significant digits
    np.testing.assert_allclose(t["rho"].data, a, rtol=rtol)
    np.testing.assert_allclose(t["prs"].data, b.astype(np.float32), rtol=rtol)
    np.testing.assert_array_equal(t["mat"].data, m)
    assert read_vti(tmp_path / "v.vti").names == ["rho", "prs", "mat"]
    masked = read_vti(tmp_path / "v.vti", fields=["rho"], mask="nan")["rho"].data.ravel()
    assert np.isnan(masked[0::2]).all() and not np.isnan(masked[1::2]).any()


def test_reads_only_requested_arrays(tmp_path, monkeypatch):
    ts = make_timestep(names=("rho", "prs", "tev", "v02", "v03"))
    path = write_vti(ts, tmp_path / "a.vti")
    import volpipe.io.vti as mod
    decoded = []
    orig = mod._decode_array
    monkeypatch.setattr(mod, "_decode_array",
                        lambda hdr, arr, fh: decoded.append(arr.name) or orig(hdr, arr, fh))
    t = read_vti(path, fields="v03,tev")
    assert t.names == ["v03", "tev"]
    assert decoded == ["v03", "tev"]
    np.testing.assert_array_equal(t["v03"].data, ts["v03"].data)


def test_mask_and_ghost_arrays_are_not_fields(tmp_path):
    ts = make_timestep(names=("v02",))
    valid = np.ones(GRID.shape, np.uint8)
    valid[0, 0, :3] = 0
    path = write_vti(ts, tmp_path / "a.vti", extra={"vtkValidPointMask": valid,
                                                    "vtkGhostType": np.zeros(GRID.shape, np.uint8)})
    assert read_vti(path).names == ["v02"]
    masked = read_vti(path, mask="nan")["v02"]
    assert np.isnan(masked.data[0, 0, :3]).all()
    assert masked.stats.nan == 3
    np.testing.assert_array_equal(masked.data[valid == 1], ts["v02"].data[valid == 1])
    with pytest.raises(KeyError, match=r"vtkValidPointMask.*\['v02'\]"):
        read_vti(write_vti(ts, tmp_path / "b.vti"), mask="nan")


def test_nan_and_inf_survive_and_are_counted(tmp_path):
    ts = make_timestep(names=("tev",))
    ts["tev"].data[0, 0, 0] = np.nan
    ts["tev"].data[1, 1, 1] = np.inf
    ts["tev"].data[2, 2, 2] = -np.inf
    back = read_vti(write_vti(ts, tmp_path / "a.vti"))["tev"]
    assert (back.stats.nan, back.stats.inf) == (1, 2)


def test_run_name_from_directory(tmp_path):
    d = tmp_path / "yA31"
    path = write_vti(make_timestep(), d / "pv_insitu_7x5x4_00123.vti")
    t = read_vti(path, fields=["rho"])
    assert (t.run, t.timestep) == ("yA31", 123)
    other = write_vti(make_timestep(), tmp_path / "stuff" / "x.vti")
    assert (read_vti(other).run, read_vti(other).timestep) == (None, None)


def test_write_is_atomic(tmp_path, monkeypatch):
    path = tmp_path / "a.vti"
    write_vti(make_timestep(), path)
    before = path.read_bytes()
    import volpipe.io.vti as mod

    def boom(*a, **k):
        raise RuntimeError("disk full")
    monkeypatch.setattr(mod, "_encode", boom)
    with pytest.raises(RuntimeError):
        write_vti(make_timestep(names=("tev",)), path)
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["a.vti"]


# ----------------------------------------------------------------------------- bad input

def test_missing_array_names_file_missing_and_present(tmp_path):
    path = write_vti(make_timestep(), tmp_path / "a.vti")
    with pytest.raises(KeyError, match=r"a\.vti.*\['tev', 'v03'\].*\['rho', 'prs', 'v02'\]"):
        read_vti(path, fields=["rho", "tev", "v03"])


def test_truncated_file(tmp_path):
    path = write_vti(make_timestep(), tmp_path / "a.vti", compress=False)
    data = path.read_bytes()
    path.write_bytes(data[:len(data) - 200])
    with pytest.raises(FormatError, match=r"a\.vti.*'v02'.*ends after \d+ of 560 bytes.*truncated"):
        read_vti(path)
    path.write_bytes(data[:150])  # cut inside the XML header
    with pytest.raises(FormatError, match=r"a\.vti: not a VTK XML file"):
        read_vti(path)


def test_not_xml(tmp_path):
    path = tmp_path / "a.vti"
    path.write_bytes(b"\x00\x01 definitely not xml" * 10)
    with pytest.raises(FormatError, match=r"a\.vti: not a VTK XML file.*starts with"):
        read_vti(path)


def test_wrong_vtkfile_type(tmp_path):
    path = write_vti(make_timestep(), tmp_path / "a.vti")
    path.write_bytes(path.read_bytes().replace(b'type="ImageData"', b'type="PolyData"', 1))
    with pytest.raises(FormatError, match=r"a\.vti: VTKFile type is 'PolyData', expected 'ImageData'"):
        read_vti(path)


@pytest.mark.parametrize("compress", [True, False])
def test_dims_disagree_with_data_size(tmp_path, compress):
    path = write_vti(make_timestep(), tmp_path / "a.vti", compress=compress)
    # Claim 8 points in x instead of 7: 8*5*4*4 = 640 bytes expected, 560 present.
    path.write_bytes(path.read_bytes().replace(b'Extent="0 6 ', b'Extent="0 7 '))
    with pytest.raises(FormatError, match=r"a\.vti: array 'rho' holds 560 bytes, expected 640"):
        read_vti(path)


def test_corrupt_zlib(tmp_path):
    path = write_vti(make_timestep(), tmp_path / "a.vti")
    hdr = scan_vti(path)
    raw = bytearray(path.read_bytes())
    # First array: 4 header words (one block), then the zlib stream; break its header.
    start = hdr.appended_start + hdr.arrays["rho"].offset + 4 * 8
    raw[start:start + 4] = b"\xff\xff\xff\xff"
    path.write_bytes(bytes(raw))
    with pytest.raises(FormatError, match=r"a\.vti: array 'rho': corrupt vtkZLibDataCompressor data"):
        read_vti(path, fields=["rho"])
    assert read_vti(path, fields=["prs"]).names == ["prs"]  # other arrays still readable


def test_bad_extent_attribute(tmp_path):
    path = write_vti(make_timestep(), tmp_path / "a.vti")
    path.write_bytes(re.sub(rb'Spacing="[^"]*"', b'Spacing="1 2"', path.read_bytes()))
    with pytest.raises(FormatError, match=r"a\.vti: <ImageData> Spacing='1 2', expected 3 finite numbers"):
        read_vti(path)


def test_missing_file(tmp_path):
    with pytest.raises(FileNotFoundError, match=r"nope\.vti"):
        read_vti(tmp_path / "nope.vti")


def test_header_found_across_read_chunks(tmp_path, monkeypatch):
    import volpipe.io.vti as mod
    ts = make_timestep()
    appended = write_vti(ts, tmp_path / "a.vti")
    img = vtk_read(appended)
    w = vtk.vtkXMLImageDataWriter()
    w.SetInputData(img)
    w.SetDataModeToBinary()
    w.SetFileName(str(tmp_path / "inline.vti"))
    w.Write()
    monkeypatch.setattr(mod, "_HEAD_CHUNK", 7)  # tags split across reads
    for path in (appended, tmp_path / "inline.vti"):
        back = read_vti(path)
        for name in ts:
            np.testing.assert_array_equal(back[name].data, ts[name].data)


@pytest.mark.parametrize("dims", [(32, 32, 8), (32, 32, 16), (33, 32, 8), (1, 1, 1)])
def test_block_boundaries(tmp_path, dims):
    # 32*32*8 float32 = exactly one 32 KiB block (last-block size 0 in the header).
    g = Grid(dims)
    data = np.random.default_rng(3).random(g.shape, dtype=np.float32)
    path = write_vti(Timestep({"a": Volume(data, g, name="a")}), tmp_path / "a.vti")
    np.testing.assert_array_equal(read_vti(path)["a"].data, data)
    arr = ns.vtk_to_numpy(vtk_read(path).GetPointData().GetArray("a"))
    np.testing.assert_array_equal(arr.reshape(g.shape), data)


def test_huge_block_count_in_corrupt_header_is_an_error(tmp_path):
    path = write_vti(make_timestep(), tmp_path / "a.vti")
    hdr = scan_vti(path)
    raw = bytearray(path.read_bytes())
    at = hdr.appended_start + hdr.arrays["rho"].offset
    raw[at:at + 8] = np.uint64(1 << 60).tobytes()
    path.write_bytes(bytes(raw))
    with pytest.raises(FormatError, match=r"a\.vti: array 'rho' holds \d+ bytes, expected 560"):
        read_vti(path, fields=["rho"])


def test_rotated_grid_and_unsupported_compressor(tmp_path):
    path = write_vti(make_timestep(), tmp_path / "a.vti")
    good = path.read_bytes()
    path.write_bytes(good.replace(b'Direction="1 0 0 0 1 0 0 0 1"', b'Direction="0 1 0 1 0 0 0 0 1"'))
    with pytest.raises(FormatError, match=r"a\.vti: Direction=\[0\.0, 1\.0, 0\.0, 1\.0.* not the identity"):
        read_vti(path)
    path.write_bytes(good.replace(b"vtkZLibDataCompressor", b"vtkLZ4DataCompressor"))
    with pytest.raises(FormatError, match=r"a\.vti: compressor 'vtkLZ4DataCompressor' is not supported"):
        read_vti(path)


def test_simulation_time_round_trips_as_vtk_field_data(tmp_path):
    # ParaView's convention: a Float64 "TimeValue" array in <ImageData><FieldData>.
    ts = make_timestep()
    ts.time = 12.625
    path = write_vti(ts, tmp_path / "t_00010.vti")
    arr = vtk_read(path).GetFieldData().GetArray("TimeValue")
    assert arr is not None and arr.GetValue(0) == 12.625
    assert read_vti(path).time == 12.625
    # a file VTK's writer made with field data, ascii: read back too
    img = vtk_read(path)
    w = vtk.vtkXMLImageDataWriter()
    w.SetFileName(str(tmp_path / "vtk_00011.vti"))
    w.SetInputData(img)
    w.SetDataModeToAscii()
    w.Write()
    assert read_vti(tmp_path / "vtk_00011.vti").time == 12.625
    assert read_vti(write_vti(make_timestep(), tmp_path / "n_00001.vti")).time is None
