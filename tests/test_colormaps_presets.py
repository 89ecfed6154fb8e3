"""Bring-your-own transfer functions: VTK's interpolation, ParaView presets, LUT files.

The reference for every interpolation test is VTK itself (``vtkColorTransferFunction``,
``vtkPiecewiseFunction``) fed the same points; the preset files are written here in
ParaView's documented JSON layout (a list of objects with ``Name``, ``ColorSpace``,
``RGBPoints`` as flat x, r, g, b quadruples, ``NanColor``, ``Points`` as x, y, midpoint,
sharpness), with the node values of ParaView's built-in "Cool to Warm" (Diverging),
"Black-Body Radiation" (RGB) and a Lab ramp.
"""
from __future__ import annotations

import json
import os

import numpy as np
import pytest

from volpipe.colormaps import (PresetError, find_preset, linear_to_srgb, lut, lut_srgb, read_presets,
                               srgb_to_linear)
from volpipe.colormaps.interp import (color_function, hsv_to_rgb, lab_to_rgb, piecewise_function,
                                      rgb_to_hsv, rgb_to_lab)
from volpipe.colormaps.lutfile import read_lut_file
from volpipe.render.transfer import TransferError, TransferFunction
from volpipe.scene import Scene, SceneError

vtk_core = pytest.importorskip("vtkmodules.vtkRenderingCore")
vtk_dm = pytest.importorskip("vtkmodules.vtkCommonDataModel")
from vtkmodules.vtkCommonCore import vtkMath  # noqa: E402

TOL = 1.0 / 255.0
SPACES = ("rgb", "hsv", "lab", "diverging", "step")
VTK_SPACE = {"rgb": "RGB", "hsv": "HSV", "lab": "Lab", "diverging": "Diverging", "step": "Step"}

COOL_TO_WARM = {"ColorSpace": "Diverging", "Name": "Cool to Warm", "NanColor": [1, 1, 0],
                "RGBPoints": [0, 0.23137254902, 0.298039215686, 0.752941176471,
                              0.5, 0.865, 0.865, 0.865,
                              1, 0.705882352941, 0.0156862745098, 0.149019607843]}
BLACK_BODY = {"ColorSpace": "RGB", "Name": "Black-Body Radiation", "NanColor": [0, 0.498, 1],
              "RGBPoints": [0, 0, 0, 0, 0.4, 0.901960784314, 0, 0,
                            0.8, 0.901960784314, 0.901960784314, 0, 1, 1, 1, 1],
              "UseBelowRangeColor": 1, "BelowRangeColor": [0.2, 0.3, 0.9],
              "UseAboveRangeColor": 0, "AboveRangeColor": [0, 1, 0]}
LAB_RAMP = {"ColorSpace": "Lab", "Name": "Lab Blue Yellow", "Creator": "tests",
            "RGBPoints": [-2, 0.05, 0.1, 0.5, 1, 0.5, 0.6, 0.4, 3, 1, 0.95, 0.3],
            "Points": [-2, 0, 0.5, 0, 0, 0.1, 0.3, 0.6, 1.5, 0.8, 0.7, 0.2, 3, 0.4, 0.5, 0]}


def vtk_ctf(x, rgb, space, mid=None, sharp=None, log=False):
    c = vtk_core.vtkColorTransferFunction()
    c.AllowDuplicateScalarsOn()
    getattr(c, f"SetColorSpaceTo{VTK_SPACE[space]}")()
    if log:
        c.SetScaleToLog10()
    n = len(x)
    mid = np.full(n, 0.5) if mid is None else mid
    sharp = np.zeros(n) if sharp is None else sharp
    for i in range(n):
        c.AddRGBPoint(float(x[i]), *map(float, rgb[i]), float(mid[i]), float(sharp[i]))
    return c


def vtk_table(c, lo, hi, n):
    out = np.empty(3 * n)
    c.GetTable(lo, hi, n, out)
    return out.reshape(n, 3)


def vtk_pwf(x, y, mid, sharp):
    p = vtk_dm.vtkPiecewiseFunction()
    p.AllowDuplicateScalarsOn()
    for i in range(len(x)):
        p.AddPoint(float(x[i]), float(y[i]), float(mid[i]), float(sharp[i]))
    return p


@pytest.fixture
def preset_file(tmp_path):
    p = tmp_path / "presets.json"
    p.write_text(json.dumps([COOL_TO_WARM, BLACK_BODY, LAB_RAMP], indent=1))
    return p


# ----------------------------------------------------------------- conversions
def _vtk_math(fn, v):
    out = [0.0, 0.0, 0.0]
    getattr(vtkMath, fn)(tuple(float(t) for t in v), out)
    return np.array(out)


def test_colour_conversions_match_vtk_math():
    rng = np.random.default_rng(0)
    for rgb in rng.uniform(0, 1, (200, 3)):
        lab = rgb_to_lab(rgb)
        assert np.allclose(lab, _vtk_math("RGBToLab", rgb), atol=1e-9)
        assert np.allclose(lab_to_rgb(lab), _vtk_math("LabToRGB", lab), atol=1e-9)
        assert np.allclose(rgb_to_hsv(rgb), _vtk_math("RGBToHSV", rgb), atol=1e-12)
        assert np.allclose(hsv_to_rgb(rgb), _vtk_math("HSVToRGB", rgb), atol=1e-12)
    # out of gamut Lab: VTK scales by the largest channel and cuts negatives
    for wild in ([50.0, 120.0, -120.0], [95.0, -80.0, 90.0], [5.0, 60.0, 40.0]):
        assert np.allclose(lab_to_rgb(wild), _vtk_math("LabToRGB", wild), atol=1e-12)


# ----------------------------------------------------------------- colour vs VTK
@pytest.mark.parametrize("space", SPACES)
def test_color_function_matches_vtk_in_every_space(space):
    """Random many-point functions, random midpoints and sharpness (incl. the linear < 0.01,
    the step > 0.99 and the Hermite branches), sampled at 256 values past both ends."""
    rng = np.random.default_rng(SPACES.index(space))
    for trial in range(12):
        n = int(rng.integers(2, 40))
        x = np.sort(rng.uniform(-3, 5, n))
        rgb = rng.uniform(0, 1, (n, 3))
        mid = rng.uniform(0, 1, n) if trial % 2 else np.full(n, 0.5)
        sharp = rng.choice([0.0, 0.005, 0.3, 0.7, 0.995, 1.0], n) if trial % 2 else np.zeros(n)
        q = np.linspace(x[0] - 0.5, x[-1] + 0.5, 256)
        ours = color_function(x, rgb, q, space=space, midpoint=mid, sharpness=sharp)
        ref = vtk_table(vtk_ctf(x, rgb, space, mid, sharp), q[0], q[-1], 256)
        assert np.abs(ours - ref).max() < 1e-9, (space, trial)
        assert np.abs(ours - ref).max() < TOL


def test_color_function_special_cases_match_vtk():
    q = np.linspace(0, 1, 256)
    cases = [
        # HSV hue wrap: 0.9 -> 0.1 goes through red, not green
        ("hsv", [0, 1], [[1, 0, 0.6], [1, 0.6, 0]]),
        # diverging, two saturated colours of distinct hue: a white point is inserted
        ("diverging", [0, 1], [[0.23, 0.30, 0.75], [0.71, 0.02, 0.15]]),
        # diverging, saturated to grey: Moreland's hue spin
        ("diverging", [0, 1], [[0.1, 0.6, 0.2], [0.5, 0.5, 0.5]]),
        ("diverging", [0, 1], [[0.8, 0.8, 0.8], [0.6, 0.1, 0.5]]),
        # a repeated x is a jump
        ("rgb", [0, 0.5, 0.5, 1], [[0, 0, 0], [1, 0, 0], [0, 0, 1], [1, 1, 1]]),
        ("lab", [0, 0.4, 0.4, 1], [[0, 0, 0], [1, 0, 0], [0, 0, 1], [1, 1, 1]]),
    ]
    for space, x, rgb in cases:
        x, rgb = np.asarray(x, float), np.asarray(rgb, float)
        ours = color_function(x, rgb, q, space=space)
        ref = vtk_table(vtk_ctf(x, rgb, space), 0, 1, 256)
        assert np.abs(ours - ref).max() < 1e-9, space
    # the white point really is there: the middle of a Cool to Warm is near-white
    a = np.asarray(COOL_TO_WARM["RGBPoints"]).reshape(-1, 4)[[0, 2]]
    mid = color_function(a[:, 0], a[:, 1:], 0.5, space="diverging")
    assert mid.min() > 0.8


def test_piecewise_function_matches_vtk_with_midpoints_and_sharpness():
    rng = np.random.default_rng(5)
    for trial in range(40):
        n = int(rng.integers(2, 30))
        x = np.sort(rng.uniform(-3, 5, n))
        if trial % 5 == 0:
            x[n // 2] = x[n // 2 - 1] if n > 2 else x[0]  # a repeated x
            x = np.sort(x)
        y = rng.uniform(0, 1, n)
        mid = rng.uniform(0, 1, n)
        sharp = rng.choice([0.0, 0.005, 0.2, 0.5, 0.9, 0.995, 1.0], n)
        q = np.linspace(x[0] - 1, x[-1] + 1, 256)
        ref = np.empty(256)
        vtk_pwf(x, y, mid, sharp).GetTable(q[0], q[-1], 256, ref)
        ours = piecewise_function(x, y, q, midpoint=mid, sharpness=sharp)
        assert np.abs(ours - ref).max() < 1e-12, trial
    # a known value: midpoint 0.25 puts the halfway opacity at a quarter of the segment
    assert piecewise_function([0, 1], [0, 1], 0.25, midpoint=[0.25, 0.5]) == pytest.approx(0.5)


def test_interpolation_refuses_bad_nodes():
    with pytest.raises(ValueError, match="must not decrease"):
        color_function([0, 2, 1], np.zeros((3, 3)), 0.5)
    with pytest.raises(ValueError, match="colour space 'xyz'"):
        color_function([0, 1], np.zeros((2, 3)), 0.5, space="xyz")


# ----------------------------------------------------------------- preset files
def test_preset_file_in_paraview_layout_reads_and_interpolates_as_vtk(preset_file):
    presets = read_presets(preset_file)
    assert [p.name for p in presets] == ["Cool to Warm", "Black-Body Radiation", "Lab Blue Yellow"]
    cw, bb, lab = presets
    assert (cw.space, bb.space, lab.space) == ("diverging", "rgb", "lab")
    assert cw.nan_color == (1.0, 1.0, 0.0) and cw.rgb_points.shape == (3, 4)
    assert bb.below_color == (0.2, 0.3, 0.9) and bb.above_color is None  # Use… flags honoured
    assert lab.opacity_points.shape == (4, 4) and lab.raw["Creator"] == "tests"
    for p in presets:
        a = p.rgb_points
        # lut over the preset's own x span, and the scene's file form, both against VTK
        ours = lut_srgb({"file": str(preset_file), "name": p.name}, 256)
        ref = vtk_table(vtk_ctf(a[:, 0], a[:, 1:], p.space), a[0, 0], a[-1, 0], 256)
        assert np.abs(ours - ref).max() < TOL
        assert np.abs(ours - ref).max() < 1e-9
        assert np.allclose(lut({"file": str(preset_file), "name": p.name}, 256), srgb_to_linear(ours))
    # a file holding one preset as an object
    single = preset_file.with_name("one.json")
    single.write_text(json.dumps(COOL_TO_WARM))
    assert find_preset(single).name == "Cool to Warm"


def test_transfer_function_from_a_preset_matches_vtk_through_the_renderer_lut(preset_file):
    """The renderer's LUT (TransferFunction.bake, linear RGB) re-encoded to sRGB equals VTK's
    table of the preset rescaled onto the range: linear and log10 scales, every space."""
    for p in read_presets(preset_file):
        a = p.rgb_points
        for scale, (lo, hi) in (("linear", (-40.0, 260.0)), ("log10", (1e-2, 1e5))):
            tf = TransferFunction(range=(lo, hi), scale=scale,
                                  colormap={"file": str(preset_file), "name": p.name})
            n = 1024  # the renderer's LUT entries: VTK's table at the same values
            ours = linear_to_srgb(tf.bake(n)[:, :3])
            if scale == "linear":
                x = lo + (a[:, 0] - a[0, 0]) / (a[-1, 0] - a[0, 0]) * (hi - lo)
            else:  # rescaled in decades, as the log10 coordinate is
                f = (a[:, 0] - a[0, 0]) / (a[-1, 0] - a[0, 0])
                x = 10.0 ** (np.log10(lo) + f * (np.log10(hi) - np.log10(lo)))
            ref = vtk_table(vtk_ctf(x, a[:, 1:], p.space, log=scale == "log10"), lo, hi, n)
            assert np.abs(ours - ref).max() < TOL, (p.name, scale)
            # sampled at 256 data values in between, through color_of
            v = tf.value_at(np.linspace(0, 1, 256))
            c = vtk_ctf(x, a[:, 1:], p.space, log=scale == "log10")
            ref256 = np.array([c.GetColor(float(t)) for t in v])
            assert np.abs(linear_to_srgb(tf.color_of(v)) - ref256).max() < TOL, (p.name, scale)


def test_many_point_presets_in_every_colour_space_match_vtk(tmp_path):
    """A preset file of 96-point presets, one per ParaView ColorSpace, through the scene's
    file form and the renderer's LUT, against VTK at 256 values: within 1/255 in sRGB."""
    rng = np.random.default_rng(11)
    presets = []
    for space in SPACES:
        x = np.sort(rng.uniform(-50, 350, 96))
        rgb = rng.uniform(0, 1, (96, 3))
        presets.append({"Name": f"many {space}", "ColorSpace": VTK_SPACE[space],
                        "RGBPoints": np.column_stack([x, rgb]).ravel().tolist()})
    p = tmp_path / "many.json"
    p.write_text(json.dumps(presets))
    for pre in presets:
        a = np.asarray(pre["RGBPoints"]).reshape(-1, 4)
        space = [k for k, v in VTK_SPACE.items() if v == pre["ColorSpace"]][0]
        tf = TransferFunction(range=(a[0, 0], a[-1, 0]),
                              colormap={"file": str(p), "name": pre["Name"], "rescale": False})
        c = vtk_ctf(a[:, 0], a[:, 1:], space)
        # the renderer's LUT entries are VTK's table at the same 1024 values
        lut_err = np.abs(linear_to_srgb(tf.bake(1024)[:, :3]) - vtk_table(c, a[0, 0], a[-1, 0], 1024))
        assert lut_err.max() < TOL and lut_err.max() < 1e-9, space
        exact = lut_srgb({"file": str(p), "name": pre["Name"]}, 256)
        assert np.abs(exact - vtk_table(c, a[0, 0], a[-1, 0], 256)).max() < 1e-9, space


def test_opacity_from_a_preset_is_vtk_piecewise_function(preset_file):
    pr = find_preset(preset_file, "Lab Blue Yellow")
    op = pr.opacity_points
    lo, hi = 10.0, 60.0
    tf = TransferFunction(range=(lo, hi), colormap="gray",
                          opacity={"file": str(preset_file), "name": pr.name})
    x = lo + (op[:, 0] - op[0, 0]) / (op[-1, 0] - op[0, 0]) * (hi - lo)
    v = np.linspace(lo - 5, hi + 5, 256)
    ref = np.array([vtk_pwf(x, op[:, 1], op[:, 2], op[:, 3]).GetValue(float(t)) for t in v])
    assert np.abs(tf.opacity_of(v) - ref).max() < 1e-12
    assert np.any((op[:, 2] != 0.5) | (op[:, 3] != 0))  # really not VTK's defaults
    # rescale: false keeps the preset's x as data values
    tf2 = TransferFunction(range=(-2.0, 3.0), colormap="gray",
                           opacity={"file": str(preset_file), "name": pr.name, "rescale": False})
    v2 = np.linspace(-3, 4, 256)
    ref2 = np.array([vtk_pwf(op[:, 0], op[:, 1], op[:, 2], op[:, 3]).GetValue(float(t)) for t in v2])
    assert np.abs(tf2.opacity_of(v2) - ref2).max() < 1e-12
    # the inline form with midpoint and sharpness, relative to the range
    tf3 = TransferFunction(range=(0.0, 4.0), colormap="gray",
                           opacity={"points": [[0, 0], [0.5, 1, 0.2, 0.6], [1, 0.3]], "relative": True})
    ref3 = vtk_pwf([0, 2, 4], [0, 1, 0.3], [0.5, 0.2, 0.5], [0, 0.6, 0])
    vv = np.linspace(0, 4, 256)
    assert np.abs(tf3.opacity_of(vv) - [ref3.GetValue(float(t)) for t in vv]).max() < 1e-12


def _write(tmp_path, obj, name="bad.json"):
    p = tmp_path / name
    p.write_text(obj if isinstance(obj, str) else json.dumps(obj))
    return p


@pytest.mark.parametrize("obj, match", [
    ([{"RGBPoints": [0, 0, 0, 0, 1, 1, 1, 1]}], r"preset \[0\]: Name: missing"),
    ([{"Name": "", "RGBPoints": [0, 0, 0, 0]}], r"preset \[0\]: Name: missing or empty"),
    ([{"Name": "P", "RGBPoints": [0, 0, 0, 0, 1, 1, 1]}],
     r"preset 'P': RGBPoints: 7 numbers is not a multiple of 4"),
    ([{"Name": "P", "RGBPoints": [0, 0, 0, 0, 1, 1, 1, 1, 0.5, 1, 0, 0]}],
     r"preset 'P': RGBPoints: x values must increase.*point 2 has x = 0.5 after x = 1"),
    ([{"Name": "P", "ColorSpace": "CMYK", "RGBPoints": [0, 0, 0, 0, 1, 1, 1, 1]}],
     r"preset 'P': ColorSpace: got 'CMYK', expected one of \['RGB', 'HSV', 'Lab', 'Diverging', 'Step'\]"),
    ([{"Name": "P", "ColorSpace": "Lab/CIEDE2000", "RGBPoints": [0, 0, 0, 0, 1, 1, 1, 1]}],
     r"ColorSpace: got 'Lab/CIEDE2000'.*not reproduced"),
    ([{"Name": "P", "RGBPoints": [0, 0, 0, 0, 1, 1.5, 1, 1]}],
     r"preset 'P': RGBPoints: point 1 = .*expected r, g, b in \[0, 1\]"),
    ([{"Name": "P", "Points": [0, 0, 0.5, 0, 1, 1, 0.5]}],
     r"preset 'P': Points: 7 numbers is not a multiple of 4; expected x, y, midpoint, sharpness"),
    ([{"Name": "P", "IndexedColors": [1, 0, 0]}], r"RGBPoints: missing.*IndexedColors"),
    ("", r"empty file"),
    ("   \n", r"empty file"),
    ("[]", r"an empty list"),
    ("{not json", r"not valid JSON"),
    ("42", r"expected a ParaView preset \(a JSON object\) or a list"),
])
def test_bad_presets_name_file_preset_and_key(tmp_path, obj, match):
    p = _write(tmp_path, obj)
    with pytest.raises(PresetError, match=match) as exc:
        read_presets(p)
    assert str(p) in str(exc.value)


def test_preset_lookup_errors_and_scene_errors_name_the_key(preset_file, tmp_path):
    with pytest.raises(PresetError, match=r"holds 3 presets; give name"):
        find_preset(preset_file)
    with pytest.raises(PresetError, match=r"no preset named 'Cool To Warm'.*closest: \['Cool to Warm'\]"):
        find_preset(preset_file, "Cool To Warm")
    base = {"fields": ["v"], "transfer": {"v": {"range": [0, 1]}}}

    def scene(cm=None, op=None):
        d = json.loads(json.dumps(base))
        if cm is not None:
            d["transfer"]["v"]["colormap"] = cm
        if op is not None:
            d["transfer"]["v"]["opacity"] = op
        return Scene.from_dict(d, source="s.yaml", base_dir=tmp_path)

    bad = _write(tmp_path, [{"Name": "P", "RGBPoints": [0, 0, 0, 0, 1, 1, 1]}])
    with pytest.raises(SceneError, match=r"s.yaml: transfer.v.colormap: .*bad.json: preset 'P': "
                                         r"RGBPoints: 7 numbers"):
        scene({"file": "bad.json"})
    with pytest.raises(SceneError, match=r"transfer.v.colormap.file: preset file .*nope.json.* not found"):
        scene({"file": "nope.json"})
    with pytest.raises(SceneError, match=r"transfer.v.colormap: unknown key\(s\) \['colour'\]"):
        scene({"file": "presets.json", "colour": 1})
    with pytest.raises(SceneError, match=r"transfer.v.colormap: unknown key\(s\) \['space'\] for the preset form"):
        scene({"file": str(preset_file), "name": "Cool to Warm", "space": "lab"})
    with pytest.raises(SceneError, match=r"transfer.v.colormap.space: got 'luv'"):
        scene({"points": [[0, 0, 0, 0], [1, 1, 1, 1]], "space": "luv"})
    with pytest.raises(SceneError, match=r"transfer.v.colormap.points\[1\]: x = 0 after x = 1"):
        scene({"points": [[1, 0, 0, 0], [0, 1, 1, 1]]})
    with pytest.raises(SceneError, match=r"transfer.v.colormap.file: 'x.png' has suffix|"
                                         r"transfer.v.colormap.file: .*x.png' has suffix"):
        scene({"file": "x.png"})
    with pytest.raises(SceneError, match=r"transfer.v.opacity: .*preset 'Cool to Warm': Points: missing"):
        scene(op={"file": str(preset_file), "name": "Cool to Warm"})
    with pytest.raises(SceneError, match=r"transfer.v.colormap: got both points and file"):
        scene({"points": [[0, 0, 0, 0]], "file": "a.json"})
    with pytest.raises(SceneError, match=r"transfer.v.colormap.relative: got 'yes'"):
        scene({"points": [[0, 0, 0, 0]], "relative": "yes"})
    d = json.loads(json.dumps(base))
    d["transfer"]["v"].update(scale="log10", range=[1, 10],
                              colormap={"points": [[0, 0, 0, 0], [10, 1, 1, 1]]})
    with pytest.raises(SceneError, match=r"transfer.v.colormap: got 0.0, expected node x values > 0"):
        Scene.from_dict(d)


def test_scene_file_paths_resolve_against_the_scene_directory(preset_file, tmp_path, monkeypatch):
    sub = tmp_path / "scenes"
    sub.mkdir()
    os.replace(preset_file, sub / "p.json")
    (sub / "s.yaml").write_text("fields: [v]\ntransfer:\n  v:\n    range: [0, 1]\n"
                                "    colormap: {file: p.json, name: Cool to Warm}\n"
                                "    opacity: {file: p.json, name: Lab Blue Yellow}\n")
    monkeypatch.chdir(tmp_path)  # not the scene's directory
    s = Scene.from_yaml("scenes/s.yaml")
    assert s.transfer["v"]["colormap"]["file"] == str(sub / "p.json")
    h = s.hash()
    assert Scene.from_dict(s.to_dict()).hash() == h  # the canonical dict is self-contained
    # the hash covers the preset's contents
    data = json.loads((sub / "p.json").read_text())
    data[0]["RGBPoints"][1] = 0.3
    (sub / "p.json").write_text(json.dumps(data))
    assert Scene.from_yaml("scenes/s.yaml").hash() != h


def test_nan_and_range_colours_are_kept_and_used(preset_file):
    tf = TransferFunction(range=(0.0, 10.0), colormap={"file": str(preset_file),
                                                        "name": "Black-Body Radiation"})
    assert np.allclose(tf.nan_color, srgb_to_linear([0, 0.498, 1]))
    assert np.allclose(tf.below_color, srgb_to_linear([0.2, 0.3, 0.9])) and tf.above_color is None
    c = tf.color_of([np.nan, -1.0, 0.0, 10.0, 11.0])
    assert np.allclose(c[0], tf.nan_color) and np.allclose(c[1], tf.below_color)
    assert np.allclose(c[2], 0.0) and np.allclose(c[3], 1.0) and np.allclose(c[4], 1.0)  # clamped
    # the points form takes them too; and slices show the NaN colour inside the volume
    from volpipe.render.slices import slice_image
    from volpipe.volume import Grid, Volume
    tf2 = TransferFunction(range=(0.0, 1.0), colormap={
        "points": [[0, 0, 0, 0], [1, 1, 1, 1]], "nan_color": [1, 0, 1], "above_color": [0, 1, 0]})
    data = np.linspace(0, 2, 4 ** 3).reshape(4, 4, 4).astype(np.float32)
    data[:, :, :2] = np.nan
    img = slice_image(Volume(data, Grid((4, 4, 4)), name="v"), tf2, axis="z", width=16, height=16,
                      interpolation="nearest")
    rgb = img[..., :3]
    assert np.any(np.all(np.isclose(rgb, [1, 0, 1]), axis=-1))   # NaN: magenta
    assert np.any(np.all(np.isclose(rgb, [0, 1, 0]), axis=-1))   # above 1: green
    assert np.all(img[..., 3][~np.all(np.isclose(rgb, 0), axis=-1)] == 1)


# ----------------------------------------------------------------- LUT files
def test_lut_files_detect_and_state_their_value_range(tmp_path):
    rows = np.array([[0, 0, 0], [255, 128, 0], [255, 255, 255]])
    p255 = tmp_path / "l255.csv"
    p255.write_text("r,g,b\n" + "\n".join(",".join(str(v) for v in r) for r in rows) + "\n")
    lf = read_lut_file(p255)
    assert lf.values == "0-255" and "read as 0-255 (largest value 255 > 1)" in lf.note
    assert np.allclose(lf.srgb, rows / 255)
    p1 = tmp_path / "l1.txt"
    p1.write_text("# unit table\n0 0 0\n0.5 0.25 1\n1 1 1\n")
    lf1 = read_lut_file(p1)
    assert lf1.values == "0-1" and "largest value 1 <= 1" in lf1.note
    # rows spaced evenly over the range, linear between them in the encoded values (VTK RGB)
    tf = TransferFunction(range=(2.0, 4.0), colormap={"file": str(p255)})
    v = np.linspace(2, 4, 256)
    c = vtk_ctf(np.linspace(2, 4, 3), rows / 255, "rgb")
    ref = np.array([c.GetColor(float(t)) for t in v])
    assert np.abs(linear_to_srgb(tf.color_of(v)) - ref).max() < TOL
    assert np.allclose(lut_srgb({"file": str(p1)}, 3), [[0, 0, 0], [0.5, 0.25, 1], [1, 1, 1]])
    # stated choice can be overridden; values beyond it are refused
    assert read_lut_file(p1, values="0-255").srgb.max() == pytest.approx(1 / 255)
    with pytest.raises(ValueError, match="largest value 255 exceeds 0-1"):
        read_lut_file(p255, values="0-1")


@pytest.mark.parametrize("text, match", [
    ("0 0 0\n", r"1 colour row\(s\); expected at least 2"),
    ("0 0\n1 1\n", r"line 1: 2 values; expected 3"),
    ("r g b\n0 0 0\nx y z\n", r"line 3: not numbers"),
    ("0 0 0\n-1 0 0\n", r"row 2 .* negative value"),
])
def test_bad_lut_files_name_file_and_line(tmp_path, text, match):
    p = tmp_path / "bad.csv"
    p.write_text(text)
    with pytest.raises(ValueError, match=match) as exc:
        read_lut_file(p)
    assert str(p) in str(exc.value)


# ----------------------------------------------------------------- points form
def test_points_form_absolute_and_relative_agree_with_vtk():
    pts = [[2, 0.1, 0.2, 0.9], [5, 0.9, 0.9, 0.9], [8, 0.8, 0.1, 0.1, 0.3, 0.4]]
    a = np.array([p[:4] for p in pts], dtype=float)
    for space in SPACES:
        tf = TransferFunction(range=(0.0, 10.0), colormap={"points": pts, "space": space})
        v = np.linspace(-1, 11, 256)
        ref = np.array([vtk_ctf(a[:, 0], a[:, 1:], space, [0.5, 0.5, 0.3],
                                [0, 0, 0.4]).GetColor(float(t)) for t in v])
        assert np.abs(linear_to_srgb(tf.color_of(v)) - ref).max() < TOL, space
        rel = TransferFunction(range=(0.0, 10.0), colormap={
            "points": [[p[0] / 10, *p[1:]] for p in pts], "space": space, "relative": True})
        assert np.allclose(rel.bake(64), tf.bake(64))
    with pytest.raises(TransferError, match=r"colormap.points\[0\]: got \[0, 2, 0, 0\]"):
        TransferFunction(range=(0, 1), colormap={"points": [[0, 2, 0, 0]]})


# ----------------------------------------------------------------- round trip
@pytest.mark.parametrize("scale, rng", [("linear", (-2.0, 5.0)), ("log10", (1e-3, 1e4))])
def test_export_then_import_gives_the_same_lut(tmp_path, scale, rng):
    from volpipe.colormaps import transfer_preset
    lo, hi = rng
    mid = 10 ** ((np.log10(lo) + np.log10(hi)) / 2) if scale == "log10" else (lo + hi) / 2
    tf = TransferFunction(range=rng, scale=scale, colormap="volpipe:heat",
                          opacity=((lo, 0.0), (mid, 0.2), (hi, 0.9)),
                          primitives=({"type": "gaussian", "center": mid, "width": 0.6, "height": 0.3},))
    p = tmp_path / "rt.json"
    p.write_text(json.dumps([transfer_preset(tf, "round trip")]))
    back = TransferFunction(range=rng, scale=scale, colormap={"file": str(p), "name": "round trip"},
                            opacity={"file": str(p), "name": "round trip"})
    a, b = tf.bake(1024), back.bake(1024)
    assert np.abs(linear_to_srgb(a[:, :3]) - linear_to_srgb(b[:, :3])).max() < TOL
    assert np.abs(a[:, 3] - b[:, 3]).max() < TOL
    # at the exported nodes: opacity exact; colour to the interpolation of the 1024-entry
    # LUTs (linear light) between sRGB nodes, measured 8e-5
    x = np.linspace(0, 1, 256)
    assert np.abs(back.color_at(x) - tf.color_at(x)).max() < 0.05 * TOL
    assert np.allclose(back.opacity_of(tf.value_at(x)), tf.opacity_of(tf.value_at(x)), atol=1e-12)
    pr = find_preset(p)
    assert "ScalarOpacityUnitDistance" in pr.raw["Comment"] and pr.space == "rgb"


def test_round_trip_keeps_a_presets_special_colours(preset_file, tmp_path):
    from volpipe.colormaps import transfer_preset
    tf = TransferFunction(range=(0.0, 1.0), colormap={"file": str(preset_file),
                                                       "name": "Black-Body Radiation"})
    p = tmp_path / "rt.json"
    p.write_text(json.dumps([transfer_preset(tf, "bb")]))
    back = TransferFunction(range=(0.0, 1.0), colormap={"file": str(p)})
    for k in ("nan_color", "below_color"):
        assert np.allclose(getattr(back, k), getattr(tf, k), atol=1e-12)
    assert back.above_color is None


# ----------------------------------------------------------------- CLI
def test_cli_import_lists_verifies_and_writes_a_fragment(preset_file, tmp_path, capsys):
    import yaml

    from volpipe.cli import main
    assert main(["colormap", "import", str(preset_file)]) == 0
    out = capsys.readouterr().out
    assert "'Cool to Warm': ColorSpace diverging; 3 RGBPoints over [0, 1]; NanColor [1.0, 1.0, 0.0]" in out
    assert "'Lab Blue Yellow': ColorSpace lab; 3 RGBPoints over [-2, 3]; 4 opacity Points" in out
    rc = main(["colormap", "import", str(preset_file), "--name", "Cool to Warm", "--verify"])
    out = capsys.readouterr().out
    assert "Cool to Warm (diverging, n=256)" in out and rc in (0, 1)
    assert rc == (0 if ": PASS" in out else 1)
    frag = tmp_path / "frags" / "lab.yaml"
    assert main(["colormap", "import", str(preset_file), "--name", "Lab Blue Yellow",
                 "--scene-fragment", str(frag)]) == 0
    entry = yaml.safe_load(frag.read_text())
    assert entry == {"colormap": {"file": "../presets.json", "name": "Lab Blue Yellow"},
                     "opacity": {"file": "../presets.json", "name": "Lab Blue Yellow"}}
    # the fragment, pasted into a scene in that directory, renders that preset
    (frag.parent / "s.yaml").write_text(yaml.safe_dump(
        {"fields": ["v"], "transfer": {"v": {"range": [0, 1], **entry}}}))
    assert Scene.from_yaml(frag.parent / "s.yaml").transfer["v"]["opacity"]["file"] == str(preset_file)
    assert main(["colormap", "import", str(preset_file), "--scene-fragment", str(frag)]) == 2
    assert "holds 3 presets" in capsys.readouterr().err
    bad = _write(tmp_path, "")
    assert main(["colormap", "import", str(bad)]) == 2
    assert "empty file" in capsys.readouterr().err
    lutf = tmp_path / "l.csv"
    lutf.write_text("0,0,0\n255,255,255\n")
    assert main(["colormap", "import", str(lutf), "--verify"]) in (0, 1)
    assert "read as 0-255" in capsys.readouterr().out


def test_colormap_forms_do_not_import_matplotlib_or_colour(tmp_path):
    """The points / preset / LUT forms stay off matplotlib and colour-science (render path)."""
    import subprocess
    import sys
    p = tmp_path / "p.json"
    p.write_text(json.dumps([LAB_RAMP]))
    code = ("import sys, numpy as np\n"
            "from volpipe.render.transfer import TransferFunction\n"
            f"tf = TransferFunction(range=(0, 1), colormap={{'file': {str(p)!r}}}, "
            f"opacity={{'file': {str(p)!r}}})\n"
            "tf.bake(64)\n"
            "bad = [m for m in ('matplotlib', 'colour', 'vtkmodules') if m in sys.modules]\n"
            "assert not bad, bad\n")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    subprocess.run([sys.executable, "-c", code], check=True, env=env)


# ----------------------------------------------------------------- render path, workflow
def test_render_with_a_preset_equals_the_same_points_inline(preset_file):
    """Through the real renderer: a preset file, the same nodes inline, and (for a grey RGB
    ramp) matplotlib's 'gray' give the same image."""
    from volpipe.render.api import render
    from volpipe.volume import Grid, Timestep, Volume
    g = Grid((12, 12, 12), spacing=(0.1, 0.1, 0.1))
    z, y, x = np.meshgrid(*(np.arange(12) / 11.0,) * 3, indexing="ij")
    ts = Timestep({"v": Volume((x * 0.6 + y * 0.4).astype(np.float32), g, name="v")})
    ramp = preset_file.with_name("ramp.json")
    ramp.write_text(json.dumps({"Name": "ramp", "ColorSpace": "RGB",
                                "RGBPoints": [-1, 0, 0, 0, 1, 1, 1, 1]}))

    def img(colormap, opacity=None):
        d = {"fields": ["v"], "image": {"width": 24, "height": 20},
             "camera": {"azimuth": 30, "elevation": 20},
             "transfer": {"v": {"range": [0.0, 1.0], "colormap": colormap,
                                "opacity": opacity or [[0.0, 0.0], [1.0, 0.3]]}}}
        return render(Scene.from_dict(d), ts).rgba

    pre = img({"file": str(preset_file), "name": "Lab Blue Yellow"},
              {"file": str(preset_file), "name": "Lab Blue Yellow"})
    inline = img({"points": [[0.0, 0.05, 0.1, 0.5], [0.6, 0.5, 0.6, 0.4], [1.0, 1, 0.95, 0.3]],
                  "space": "lab"},
                 {"points": [[0, 0], [0.4, 0.1, 0.3, 0.6], [0.7, 0.8, 0.7, 0.2], [1, 0.4]],
                  "relative": True})
    assert np.abs(pre - inline).max() < 1e-6 and pre[..., 3].max() > 0.1
    grey = img({"file": str(ramp)})
    assert np.abs(grey - img("gray")).max() < 1e-3


def test_workflow_scene_files_resolve_preset_paths_against_their_directory(preset_file, tmp_path,
                                                                           monkeypatch):
    from volpipe.workflow import plan
    sdir = tmp_path / "scenes"
    sdir.mkdir()
    (sdir / "s.yaml").write_text("fields: [v]\ntransfer:\n  v:\n    range: [0, 1]\n"
                                 "    colormap: {file: ../presets.json, name: Cool to Warm}\n")
    monkeypatch.chdir(sdir.parent.parent)
    cfg = {"name": "c", "scenes": {"s": {"file": str(sdir / "s.yaml")}}}
    base = plan.scene_base(cfg, "s")
    assert base["transfer"]["v"]["colormap"]["file"] == str(preset_file)
    # the job's params cover the preset's contents: editing it re-renders the scene
    h = plan.job_spec(cfg, "s", "r", 1)["hash"]
    assert plan.job_spec(cfg, "s", "r", 1)["hash"] == h
    data = json.loads(preset_file.read_text())
    data[0]["RGBPoints"][1] = 0.5
    preset_file.write_text(json.dumps(data))
    assert plan.job_spec(cfg, "s", "r", 1)["hash"] != h
