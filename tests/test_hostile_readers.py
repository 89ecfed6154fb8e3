"""Hostile volume files and arguments (docs/hostile.md): headers claiming more than the file
holds, absurd or non-finite header values, symlink loops, non-UTF-8 names, vector arrays.
Each gets one line naming the file, the header key, the value and what was expected; no
reader allocates more than the file can hold."""
from __future__ import annotations

import base64
import os
import struct
import zlib
from pathlib import Path

import numpy as np
import pytest
from hostile import assert_refused, leftovers, run_cli

from volpipe.io import read, write
from volpipe.io._common import FormatError
from volpipe.volume import Grid, Timestep, Volume

HUGE = 100_000  # 100000³ float32 points: 4e15 bytes


def vti_text(dims, arrays, *, compressor=None, spacing="1 1 1", encoding="raw"):
    """A .vti with appended data: ``arrays`` is [(name, type, ncomp, payload bytes)]."""
    ext = " ".join(f"0 {d - 1}" for d in dims)
    head = ['<?xml version="1.0"?>',
            '<VTKFile type="ImageData" version="1.0" byte_order="LittleEndian" '
            'header_type="UInt64"' + (f' compressor="{compressor}"' if compressor else "") + ">",
            f'<ImageData WholeExtent="{ext}" Origin="0 0 0" Spacing="{spacing}">',
            f'<Piece Extent="{ext}"><PointData>']
    off, blobs = 0, []
    for name, typ, ncomp, payload in arrays:
        head.append(f'<DataArray type="{typ}" Name="{name}" NumberOfComponents="{ncomp}" '
                    f'format="appended" offset="{off}"/>')
        blobs.append(payload)
        off += len(payload)
    head += ["</PointData></Piece></ImageData>", f'<AppendedData encoding="{encoding}">', "_"]
    return "\n".join(head).encode() + b"".join(blobs) + b"\n</AppendedData></VTKFile>\n"


@pytest.fixture
def small(tmp_path):
    g = Grid((5, 4, 3), spacing=(1.0, 0.5, 2.0))
    v = np.arange(60, dtype=np.float32).reshape(g.shape)
    return Timestep({"v": Volume(v, g, name="v")})


SCENE = "fields: [v]\ntransfer: {v: {range: [0, 60]}}\nimage: {width: 16, height: 12}\n"


# ----------------------------------------------------------------------- crafted headers
def crafted(tmp_path) -> dict[str, Path]:
    n = HUGE ** 3 * 4
    files = {
        # raw: one UInt64 count equal to the claimed size, then a few bytes
        "raw": vti_text((HUGE,) * 3, [("v", "Float32", 1, struct.pack("<Q", n) + bytes(64))]),
        # zlib: block count to match, the block-size table alone would be 1 TB
        "zlib_blocks": vti_text((HUGE,) * 3, [("v", "Float32", 1, struct.pack(
            "<QQQ", n // 32768, 32768, 0) + bytes(64))], compressor="vtkZLibDataCompressor"),
        # zlib: one block claiming 4e15 bytes from 11 compressed ones
        "zlib_ratio": vti_text((HUGE,) * 3, [("v", "Float32", 1, struct.pack(
            "<QQQQ", 1, n, 0, 11) + zlib.compress(b"\0" * 100))],
            compressor="vtkZLibDataCompressor"),
    }
    out = {}
    for k, text in files.items():
        out[k] = tmp_path / f"{k}.vti"
        out[k].write_bytes(text)
    return out


@pytest.mark.parametrize("case", ["raw", "zlib_blocks", "zlib_ratio"])
def test_crafted_vti_header_is_refused_in_info_render_and_convert(case, tmp_path, capsys):
    path = crafted(tmp_path)[case]
    scene = tmp_path / "s.yaml"
    scene.write_text(SCENE)
    want = {"raw": ("'v'", "ends after", "4000000000000000 bytes", "expected"),
            "zlib_blocks": ("'v'", "ends after", "expected"),
            "zlib_ratio": ("'v'", "4000000000000000 bytes from 11 compressed", "1032:1",
                           "expected")}[case]
    for argv in (["info", path], ["render", scene, path, "--out", tmp_path / "o.png"],
                 ["convert", path, tmp_path / "entry", "--fields", "v"]):
        rc, err = run_cli(capsys, *argv)
        assert_refused(rc, err, str(path), *want)
    assert not (tmp_path / "o.png").exists() and not (tmp_path / "entry").exists()
    assert not leftovers(tmp_path)


def test_bad_base64_names_the_array_and_the_position(tmp_path, small):
    payload = base64.b64encode(struct.pack("<Q", 240)) + b"!!!!" * 80
    p = tmp_path / "b.vti"
    p.write_bytes(vti_text((5, 4, 3), [("v", "Float32", 1, payload)], encoding="base64"))
    with pytest.raises(FormatError, match=r"b\.vti: array 'v': bad base64 data at character "
                       r"\d+ .*expected 320 base64 characters"):
        read(p)


@pytest.mark.parametrize("spacing, words", [("nan 1 1", "Spacing='nan 1 1'"),
                                            ("1 -1 1", "Spacing='1 -1 1'")])
def test_vti_spacing_is_named_as_spacing(tmp_path, spacing, words):
    p = tmp_path / "s.vti"
    p.write_bytes(vti_text((2, 2, 2), [("v", "Float32", 1, struct.pack("<Q", 32) + bytes(32))],
                           spacing=spacing))
    with pytest.raises(FormatError) as e:
        read(p)
    msg = str(e.value)
    assert str(p) in msg and words in msg and "expected" in msg and "origin" not in msg.lower()


def _mhd(tmp_path, small, **keys):
    p = write(small, tmp_path / "m.mhd")
    lines = p.read_text().splitlines()
    for k, v in keys.items():
        lines = [ln for ln in lines if not ln.startswith(k + " =")]
        lines.insert(-1, f"{k} = {v}")
    p.write_text("\n".join(lines) + "\n")
    return p


def _nrrd(tmp_path, small, **keys):
    p = write(small, tmp_path / "n.nhdr")
    lines = p.read_text().splitlines()
    for k, v in keys.items():
        lines = [ln for ln in lines if not ln.startswith(k + ":")]
        lines.append(f"{k}: {v}")
    p.write_text("\n".join(lines) + "\n")
    return p


@pytest.mark.parametrize("fmt, keys, words", [
    ("mhd", {"HeaderSize": "-1"}, ("HeaderSize -1", "holds 236 data bytes", "at least 240")),
    ("mhd", {"HeaderSize": "500"}, ("HeaderSize 500", "past the end", "expected at most")),
    ("mhd", {"ElementSpacing": "nan 1 1"}, ("ElementSpacing [nan, 1.0, 1.0]", "finite numbers > 0")),
    ("mhd", {"ElementSpacing": "1 -2 1"}, ("ElementSpacing [1.0, -2.0, 1.0]", "> 0")),
    ("mhd", {"DimSize": "5 -4 3"}, ("DimSize [5, -4, 3]", "positive integers")),
    ("nrrd", {"byte skip": "-1"}, ("byte skip -1", "holds 236 data bytes", "at least 240")),
    ("nrrd", {"sizes": "5 -4 3"}, ("sizes '5 -4 3'", "positive integers")),
    ("nrrd", {"space directions": "(nan,0,0) (0,1,0) (0,0,1)"}, ("space directions",
                                                                 "positive diagonal")),
    ("nrrd", {"axis mins": "0 zero 0"}, ("axis mins '0 zero 0'", "three finite numbers")),
])
def test_raw_header_errors_name_key_value_and_expectation(tmp_path, small, fmt, keys, words,
                                                          capsys):
    if fmt == "mhd":
        p = _mhd(tmp_path, small, **keys)
        data = tmp_path / "m.raw"
    else:
        if "axis mins" in keys:  # axis mins apply when there is no space origin
            p = _nrrd(tmp_path, small, **keys)
            p.write_text("\n".join(ln for ln in p.read_text().splitlines()
                                   if not ln.startswith("space origin")) + "\n")
        else:
            p = _nrrd(tmp_path, small, **keys)
        data = tmp_path / "n.raw"
    if "-1" in keys.values():
        data.write_bytes(data.read_bytes()[:236])  # shorter than its data
    rc, err = run_cli(capsys, "info", p)
    assert_refused(rc, err, str(p), *words)


def test_symlink_loop_and_dangling_link_say_so(tmp_path, capsys):
    (tmp_path / "a.vti").symlink_to(tmp_path / "b.vti")
    (tmp_path / "b.vti").symlink_to(tmp_path / "a.vti")
    (tmp_path / "d.vti").symlink_to(tmp_path / "gone.vti")
    rc, err = run_cli(capsys, "info", tmp_path / "a.vti")
    assert_refused(rc, err, "a.vti", "symlink loop", "expected a path to a file")
    rc, err = run_cli(capsys, "info", tmp_path / "d.vti")
    assert_refused(rc, err, "d.vti", "gone.vti", "does not exist")
    scene = tmp_path / "s.yaml"
    scene.symlink_to(scene)
    rc, err = run_cli(capsys, "render", scene, tmp_path / "a.vti", "--out", tmp_path / "o.png")
    assert_refused(rc, err, "s.yaml", "symlink loop")


# ----------------------------------------------------------------------- vector arrays
def test_vector_array_is_listed_and_read_as_components_or_magnitude(tmp_path, capsys):
    from volpipe.io import field_names
    rng = np.random.default_rng(3)
    vec = rng.normal(size=(3 * 4 * 5, 3)).astype("<f4")
    sc = np.arange(60, dtype="<f4")
    p = tmp_path / "vec.vti"
    p.write_bytes(vti_text((5, 4, 3), [
        ("vel", "Float32", 3, struct.pack("<Q", vec.nbytes) + vec.tobytes()),
        ("s", "Float32", 1, struct.pack("<Q", sc.nbytes) + sc.tobytes())]))
    assert field_names(p) == ["vel[0]", "vel[1]", "vel[2]", "vel[mag]", "s"]
    ts = read(p, fields=["vel[1]", "vel[mag]", "s"])
    np.testing.assert_array_equal(ts["vel[1]"].data.ravel(), vec[:, 1])
    np.testing.assert_allclose(ts["vel[mag]"].data.ravel(),
                               np.sqrt((vec.astype(np.float64) ** 2).sum(1)), rtol=1e-7)
    assert ts["vel[1]"].data.shape == (3, 4, 5)
    with pytest.raises(KeyError, match=r"\['vel\[3\]'\] not found; the file has \['vel\[0\]'"):
        read(p, fields=["vel[3]"])
    from volpipe.cli import main
    capsys.readouterr()
    assert main(["info", str(p), "--json"]) == 0
    import json
    info = json.loads(capsys.readouterr().out)
    assert list(info["fields"]) == ["vel[0]", "vel[1]", "vel[2]", "vel[mag]", "s"]
    assert info["fields"]["vel[0]"]["min"] == pytest.approx(float(vec[:, 0].min()))


# ----------------------------------------------------------------------- scene values
@pytest.mark.parametrize("text, words", [
    ("camera: {azimuth: .nan}\n", ("camera.azimuth: got nan", "finite number")),
    ("render: {step: .inf}\n", ("render.step: got inf", "finite number")),
])
def test_nonfinite_scene_values_name_their_key(tmp_path, small, text, words, capsys):
    vol = write(small, tmp_path / "v.vti")
    scene = tmp_path / "s.yaml"
    scene.write_text(SCENE + text)
    rc, err = run_cli(capsys, "render", scene, vol, "--out", tmp_path / "o.png")
    assert_refused(rc, err, str(scene), *words)
    assert "camera.position" not in err


def test_empty_fields_list_says_at_least_one(tmp_path, small, capsys):
    vol = write(small, tmp_path / "v.vti")
    scene = tmp_path / "s.yaml"
    scene.write_text("fields: []\ntransfer: {v: {range: [0, 1]}}\n")
    rc, err = run_cli(capsys, "render", scene, vol, "--out", tmp_path / "o.png")
    assert_refused(rc, err, "fields: got []", "expected at least 1 item")
    assert "None" not in err


# ----------------------------------------------------------------------- convert arguments
@pytest.mark.parametrize("n", ["0", "-2", "1.5"])
def test_convert_downsample_must_be_positive(tmp_path, small, n, capsys):
    vol = write(small, tmp_path / "v.vti")
    rc, err = run_cli(capsys, "convert", vol, tmp_path / "e", "--fields", "v", "--downsample", n)
    assert rc == 2 and f"--downsample: got {n!r}, expected an integer >= 1" in err
    assert not (tmp_path / "e").exists()


def test_convert_takes_the_readme_form(tmp_path, small, capsys):
    vol = write(small, tmp_path / "v.vti")
    rc, err = run_cli(capsys, "convert", vol, tmp_path / "e", "--fields", "v")
    assert rc == 0, err
    np.testing.assert_array_equal(read(tmp_path / "e", fields=["v"])["v"].data, small["v"].data)
    rc, err = run_cli(capsys, "convert", vol, tmp_path / "e2", "--out", tmp_path / "e3",
                      "--fields", "v")
    assert_refused(rc, err, "e2", "e3", "expected one output")
    rc, err = run_cli(capsys, "convert", vol, "--fields", "v")
    assert_refused(rc, err, "expected OUT")


# ----------------------------------------------------------------------- non-UTF-8 names
def test_latin1_file_names_work_for_input_and_output(tmp_path, small, capsys):
    d = os.fsencode(tmp_path)
    vol = os.fsdecode(d + b"/caf\xe9.vti")   # not UTF-8: a surrogate-escaped str
    out = os.fsdecode(d + b"/r\xe9sultat.png")
    exr = os.fsdecode(d + b"/r\xe9sultat.exr")
    write(small, vol)
    scene = tmp_path / "s.yaml"
    scene.write_text(SCENE)
    rc, err = run_cli(capsys, "render", scene, vol, "--out", out, "--exr", exr)
    assert rc == 0, err
    from volpipe.io.images import read_image
    px, meta = read_image(out)
    assert px.shape == (12, 16, 3)
    assert read_image(exr)[0].shape == (12, 16, 5)
    assert os.path.exists(os.fsdecode(d + b"/r\xe9sultat.json"))
    assert not leftovers(tmp_path)
