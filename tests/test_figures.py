"""Figures a scientist can put in a paper: legends, annotations, composed figure files."""
from __future__ import annotations

import shutil
import subprocess

import numpy as np
import pytest

from volpipe import Grid, Scene
from volpipe.render.camera import Camera, orbit_camera
from volpipe.render.transfer import TransferFunction
from volpipe.report.annotate import Annotations, annotate_image, box_edges, frame_label, scale_bar
from volpipe.report.compose import Panel, shared_legends, write_figure
from volpipe.report.labels import field_label, length_text, nice_length
from volpipe.report.legend import draw_legend, field_histogram, legend_data, legend_ticks


def _axes():
    from matplotlib.figure import Figure
    fig = Figure(figsize=(4, 2))
    return fig, fig.add_subplot()


def contest_grid(n=32) -> Grid:
    b = (-2.3e6, 2.3e6, -5e5, 2.3e6, -1.2e6, 1.2e6)
    return Grid((n, n, n), (b[0], b[2], b[4]),
                tuple((b[2 * i + 1] - b[2 * i]) / (n - 1) for i in range(3)))


# ----------------------------------------------------------------------------- legends

@pytest.mark.parametrize("lo, hi", [(0.0, 1.0157), (-3.5, 12.25), (0.02, 0.7)])
def test_linear_legend_ticks_start_and_end_at_the_range(lo, hi):
    tf = TransferFunction(range=(lo, hi), colormap="viridis")
    d = legend_data(tf, field_label("f"))
    assert d.ticks[0] == lo and d.ticks[-1] == hi
    assert np.all(np.diff(d.ticks) > 0)
    fig, ax = _axes()
    draw_legend(ax, d)
    assert ax.get_xscale() == "linear" and ax.get_xlim() == (lo, hi)
    np.testing.assert_array_equal(ax.get_xticks(), d.ticks)
    # interior ticks are round numbers (multiples of their step) of the data units
    inner = d.ticks[1:-1]
    step = np.diff(inner).min() if inner.size > 1 else None
    if step:
        np.testing.assert_allclose(inner / step, np.round(inner / step), atol=1e-9)


@pytest.mark.parametrize("lo, hi", [(3.4e4, 1.3e9), (2.1e4, 1.1e9), (0.02, 0.7)])
def test_log_legend_has_a_log_axis_ticks_at_decades_and_the_range_ends(lo, hi):
    tf = TransferFunction(range=(lo, hi), scale="log10", colormap="viridis")
    d = legend_data(tf, field_label("prs", file_unit="ubar"))
    assert d.ticks[0] == lo and d.ticks[-1] == hi
    fig, ax = _axes()
    draw_legend(ax, d)
    assert ax.get_xscale() == "log"
    np.testing.assert_allclose(ax.get_xlim(), (lo, hi), rtol=1e-12)
    np.testing.assert_array_equal(ax.get_xticks(), d.ticks)
    inner = np.log10(d.ticks[1:-1]) * (1 if hi / lo > 10 else 0)
    np.testing.assert_allclose(inner, np.round(inner), atol=1e-12)  # whole decades
    # samples are log-spaced: equal steps in log10
    np.testing.assert_allclose(np.diff(np.log10(d.values)), np.log10(hi / lo) / (d.values.size - 1),
                               rtol=1e-9)
    assert "(log scale)" in ax.get_xlabel() and "[µbar]" in ax.get_xlabel()


def test_legend_ticks_drop_interior_ticks_that_crowd_an_end():
    t = legend_ticks(0.0, 1.0157, "linear")
    assert 1.0 not in t  # 1.0 is 1.5 % from the end: its label would collide with 1.016
    assert t.tolist() == [0.0, 0.25, 0.5, 0.75, 1.0157]


def test_legend_opacity_curve_equals_the_scene_transfer_function():
    # A scene's TF with control points in log10 and a Gaussian in decades; the legend's
    # drawn curve must equal it, computed here independently from the definition in
    # volpipe/render/transfer.py (piecewise linear in log10, plus h·exp(−½((s−c)/w)²)).
    g = contest_grid()
    pts = [[1e5, 0.0], [1e7, 0.2], [1e9, 0.6]]
    scene = Scene.from_dict({"fields": ["prs"], "transfer": {"prs": {
        "range": [3.4e4, 1.3e9], "scale": "log10", "colormap": "volpipe:pressure", "opacity": pts,
        "primitives": [{"type": "gaussian", "center": 1e6, "width": 0.25, "height": 0.3}],
        "opacity_unit": 5.0e4}}})
    tf = scene.transfer_functions(g)["prs"]
    d = legend_data(tf, field_label("prs"), world_unit="cm", voxel=g.min_spacing)
    fig, ax = _axes()
    draw_legend(ax, d)
    curve = [ln for ln in ax.get_lines() if ln.get_color() == "k"]
    assert len(curve) == 1
    x, y = (np.asarray(v, dtype=np.float64) for v in curve[0].get_data())
    s = np.log10(x)
    want = np.interp(s, np.log10([p[0] for p in pts]), [p[1] for p in pts])
    want = np.clip(want + 0.3 * np.exp(-0.5 * ((s - 6.0) / 0.25) ** 2), 0, 1)
    np.testing.assert_allclose(y, want, atol=1e-12)
    assert x[0] == 3.4e4 and x[-1] == 1.3e9
    # the axis states the scene's opacity unit (5e4 cm = 500 m), not a voxel
    assert d.opacity_label == "opacity per\n500 m" and ax.get_ylabel() == d.opacity_label
    # the colour under the curve is the LUT's own colour, sRGB-encoded
    from volpipe.colormaps import linear_to_srgb
    np.testing.assert_allclose(d.colour, linear_to_srgb(tf.color_at(tf.coordinate(d.values))),
                               atol=1e-12)


def test_default_opacity_unit_is_named_as_one_voxel():
    g = contest_grid()
    scene = Scene.from_dict({"fields": ["v02"], "transfer": {"v02": {"range": [0, 1]}}})
    d = legend_data(scene.transfer_functions(g)["v02"], field_label("v02"), voxel=g.min_spacing)
    assert d.opacity_label == f"opacity per\n{length_text(g.min_spacing, 'cm')} (1 voxel)"
    assert length_text(g.min_spacing, "cm") == "774 m"  # 2.4e6 cm / 31


def test_field_names_and_units_from_scene_file_and_contest_table():
    assert field_label("v02").text == "v02, water [volume fraction]"
    assert field_label("v03").unit == "volume fraction"
    assert field_label("tev").text == "tev, temperature [eV]"
    assert field_label("prs", file_unit="ubar").unit == "µbar"        # the file's, printed
    assert field_label("rho", file_unit="kg/m^3").unit == "kg/m³"     # the file wins
    assert field_label("f").text == "f"
    over = field_label("prs", file_unit="ubar", entry={"label": "p", "unit": "Pa"})
    assert over.text == "prs, p [Pa]"
    Scene.from_dict({"fields": ["prs"], "transfer": {"prs": {"range": [1, 2], "unit": "Pa",
                                                            "label": "p"}}})


def test_histogram_bins_follow_the_scale():
    tf = TransferFunction(range=(1.0, 1e4), scale="log10", colormap="viridis")
    v = np.array([0.5, 1.0, 5.0, 50.0, 500.0, 5000.0, 2e4, np.nan])
    c, e = field_histogram(tf, v, bins=4)
    np.testing.assert_allclose(e, [1, 10, 100, 1000, 1e4])
    assert c.tolist() == [2, 1, 1, 1]  # 0.5, 2e4 (outside) and NaN are left out


# ----------------------------------------------------------------------------- annotations

def test_scale_bar_closed_form_for_an_orthographic_camera():
    # orthographic: height pixels span 2·parallel_scale world units
    cam = Camera(position=(0, 0, 10), focal_point=(0, 0, 0), projection="orthographic",
                 parallel_scale=1.5e6)
    length, px, text = scale_bar(cam, 400, 300, world_unit="cm")
    assert px == pytest.approx(length * 300 / 3.0e6)
    assert (length, text) == (5.0e5, "5 km")  # 0.2·400 px = 8e5 cm = 8 km → 5 km
    assert px <= 0.2 * 400 + 1e-9
    assert scale_bar(cam, 400, 300, world_unit=None)[2] == "500000 world units"
    assert nice_length(7.3) == 5 and nice_length(0.19) == 0.1 and nice_length(2.0) == 2


def test_box_hides_exactly_the_three_edges_at_the_far_corner():
    g = contest_grid()
    for az, el in [(30, 20), (-120, 35), (200, -15)]:
        cam = orbit_camera(g.center, 0.5 * float(np.linalg.norm(g.extent)), azimuth=az, elevation=el)
        edges = box_edges(g, cam, 200, 160)
        hidden = [e for e in edges if e[3]]
        assert len(edges) == 12 and len(hidden) == 3
        ends = [tuple(np.round(p, 6)) for e in hidden for p in e[:2]]
        common = {p for p in ends if ends.count(p) == 3}
        assert len(common) == 1  # the three hidden edges meet at one corner
        # and that corner is the one farthest from the eye
        b = np.asarray(g.bounds).reshape(3, 2)
        corners = np.array([[b[0, i], b[1, j], b[2, k]] for i in (0, 1) for j in (0, 1) for k in (0, 1)])
        far = corners[np.argmax(np.linalg.norm(corners - np.asarray(cam.position), axis=1))]
        np.testing.assert_allclose(next(iter(common)), cam.project(far, 200, 160), atol=1e-6)


def test_annotated_copy_leaves_the_render_alone():
    g = contest_grid()
    cam = orbit_camera(g.center, 0.5 * float(np.linalg.norm(g.extent)), azimuth=30, elevation=20)
    img = np.random.default_rng(0).integers(0, 256, (120, 160, 3), dtype=np.uint8)
    before = img.copy()
    ann = Annotations(label="{run}  timestep {timestep}", scale_bar=True)
    out = annotate_image(img, ann, camera=cam, grid=g,
                         label=frame_label(ann.label, run="yA31", timestep=4566))
    assert np.array_equal(img, before)  # a copy
    changed = np.any(out != img, axis=2)
    assert changed[:25, :80].any() and changed[90:, 100:].any()  # label top left, bar bottom right
    assert not changed[40:80, 20:140].any()  # the middle of the frame is untouched
    rgba = np.concatenate([img, np.full((120, 160, 1), 100, np.uint8)], axis=2)
    out4 = annotate_image(rgba, ann, camera=cam, grid=g, label="x")
    assert np.all(out4[..., 3][np.any(out4[..., :3] != img, axis=2)] == 255)


def test_frame_label_adds_the_time_only_where_the_data_has_it():
    assert frame_label("{run}  timestep {timestep}", run="yA31", timestep=4566) == "yA31  timestep 4566"
    assert frame_label("{run}  timestep {timestep}", run="yA31", timestep=4566, time=12.5) \
        == "yA31  timestep 4566  ·  t = 12.5 s"
    with pytest.raises(ValueError, match="annotations.label"):
        frame_label("{nope}", run="a", timestep=1)


# ----------------------------------------------------------------------------- figure files

def _panels(n, *, same=True):
    g = contest_grid()
    cam = orbit_camera(g.center, 0.5 * float(np.linalg.norm(g.extent)), azimuth=30, elevation=20)
    out = []
    for k in range(n):
        hi = 1.3e9 if same else 1.3e9 * (k + 1)
        tf_p = TransferFunction(range=(3.4e4, hi), scale="log10", colormap="volpipe:pressure",
                                opacity=((1e5, 0.0), (1e9, 0.5)))
        tf_w = TransferFunction(range=(0.0, 1.0), colormap="volpipe:water")
        legends = [legend_data(tf_p, field_label("prs", file_unit="ubar")),
                   legend_data(tf_w, field_label("v02"))]
        legends[1] = legends[1].with_histogram(*field_histogram(tf_w, np.linspace(0, 1, 1000)))
        img = np.random.default_rng(k).random((60, 80, 3))
        out.append(Panel(image=img, camera=cam, grid=g, label=f"yA31 timestep {1000 * k}",
                         legends=legends))
    return out


def _pdftotext(path) -> str:
    if shutil.which("pdftotext") is None:
        pytest.skip("pdftotext missing (Debian package poppler-utils; .ci/run installs it)")
    return subprocess.run(["pdftotext", str(path), "-"], capture_output=True, text=True,
                          check=True, timeout=60).stdout


def test_pdf_figure_keeps_field_names_units_and_labels_as_text(tmp_path):
    ann = Annotations(label="{run}", scale_bar=True, box=True)
    p = write_figure(_panels(3), tmp_path / "fig.pdf", annotations=ann, width_mm=180, dpi=300)
    text = _pdftotext(p)
    for want in ("prs, pressure [µbar]", "v02, water [volume fraction]", "yA31 timestep 2000",
                 "km", "opacity per", "1.3e9", "3.4e4"):
        assert want in text, want
    # one shared legend for the row: each field's name appears once
    assert text.count("prs, pressure [µbar]") == 1 and text.count("v02, water") == 1
    # the page is 180 mm wide (PDF points: 1/72 in)
    info = subprocess.run(["pdfinfo", str(p)], capture_output=True, text=True).stdout
    w_pt = float(info.split("Page size:")[1].split("x")[0])
    assert w_pt == pytest.approx(180 / 25.4 * 72, abs=0.5)


def test_legends_that_change_over_time_go_under_their_panel_the_others_are_shared(tmp_path):
    from volpipe.report.compose import split_legends
    panels = _panels(2, same=False)  # prs's range differs between the panels, v02's does not
    assert shared_legends(panels) is None
    shared, own = split_legends(panels)
    assert [lg.label.field for lg in shared] == ["v02"]
    assert [[lg.label.field for lg in o] for o in own] == [["prs"], ["prs"]]
    text = _pdftotext(write_figure(panels, tmp_path / "fig.pdf"))
    assert text.count("prs, pressure [µbar]") == 2 and text.count("v02, water") == 1
    assert "2.6e9" in text  # the second panel's own range end
    # shared legends pool the histograms of the panels
    pooled = shared_legends(_panels(3))
    np.testing.assert_array_equal(pooled[1].histogram[0], 3 * _panels(1)[0].legends[1].histogram[0])


def test_png_and_svg_figures_have_the_asked_size(tmp_path):
    from PIL import Image
    p = write_figure(_panels(2), tmp_path / "fig.png", width_mm=90, dpi=200)
    with Image.open(p) as im:
        assert abs(im.size[0] - round(90 / 25.4 * 200)) <= 1
    svg = write_figure(_panels(1), tmp_path / "fig.svg").read_text()
    assert "v02, water [volume fraction]" in svg and "prs, pressure [µbar]" in svg
    with pytest.raises(ValueError, match="suffix"):
        write_figure(_panels(1), tmp_path / "fig.jpg")
    with pytest.raises(ValueError, match="width"):
        write_figure(_panels(1), tmp_path / "fig.pdf", width_mm=5)


# ----------------------------------------------------------------------------- commands

@pytest.fixture(scope="module")
def contest_file(tmp_path_factory):
    from volpipe.io.vti import write_vti
    from volpipe.synth import generate
    d = tmp_path_factory.mktemp("figcli") / "yA31"
    paths = []
    for tid in (16118, 44009):
        ts = generate("yA31", tid, resolution=24, fields=["prs", "v02"])
        paths.append(write_vti(ts, d / f"pv_insitu_24x24x24_{tid:05d}.vti"))
    scene = d.parent / "scene.yaml"
    scene.write_text(
        "fields: [prs, v02]\nimage: {width: 48, height: 40}\nrender: {step: 1.0}\n"
        "camera: {azimuth: 30, elevation: 20}\n"
        "transfer:\n"
        "  prs: {range: [3.4e4, 1.3e9], scale: log10, colormap: 'volpipe:pressure',\n"
        "        opacity: [[1.0e5, 0.0], [1.3e9, 0.05]]}\n"
        "  v02: {range: [0, 1], colormap: 'volpipe:water', label: ocean, unit: fraction,\n"
        "        opacity: [[0.1, 0.0], [1.0, 0.05]]}\n")
    return scene, paths


def test_figure_command_writes_a_vector_pdf_with_names_units_and_labels(contest_file, tmp_path,
                                                                       capsys):
    from volpipe.cli import main
    scene, paths = contest_file
    out = tmp_path / "fig.pdf"
    assert main(["figure", str(scene), *map(str, paths), "--out", str(out), "--width-mm", "120",
                 "--box"]) == 0
    text = _pdftotext(out)
    for want in ("prs, pressure [µbar]", "v02, ocean [fraction]", "yA31 timestep 16118",
                 "yA31 timestep 44009", "x: −23 … 23 km", "opacity per"):
        assert want in text, want
    assert text.count("prs, pressure [µbar]") == 1  # fixed ranges: one shared legend
    assert main(["figure", str(scene), str(paths[0]), "--out", str(tmp_path / "f.gif")]) == 2
    assert "expected a .pdf, .svg or .png" in capsys.readouterr().err


def test_render_annotated_is_a_copy_and_the_plain_png_stays(contest_file, tmp_path):
    from volpipe.cli import main
    from volpipe.io.images import read_image
    scene, paths = contest_file
    plain, ann = tmp_path / "p.png", tmp_path / "a.png"
    assert main(["render", str(scene), str(paths[0]), "--out", str(plain)]) == 0
    bare = read_image(plain)[0]
    assert main(["render", str(scene), str(paths[0]), "--out", str(plain),
                 "--annotated", str(ann)]) == 0
    a, p = read_image(ann)[0], read_image(plain)[0]
    assert np.array_equal(p, bare)       # the plain render is unchanged by --annotated
    diff = np.any(a != p, axis=2)
    assert diff.any() and diff.mean() < 0.5   # label and scale bar, not a new image


def test_synthetic_time_reaches_the_store_and_the_label(tmp_path):
    from volpipe.io import read_store, write_store
    from volpipe.synth import generate
    ts = generate("yA31", 16118, resolution=8, fields=["v02"])
    assert ts.time is not None and ts.time > 0
    entry = write_store(ts, tmp_path / "e")
    back = read_store(entry)
    assert back.time == ts.time and back.select(["v02"]).time == ts.time
    assert frame_label("{run}  timestep {timestep}", run=back.run, timestep=back.timestep,
                       time=back.time).endswith(f"t = {ts.time:.4g} s")


def test_an_entry_coloured_by_another_field_gets_a_grey_opacity_and_a_colour_legend(tmp_path):
    from volpipe import Timestep, Volume
    from volpipe.report.compose import scene_legends, write_figure
    g = Grid((6, 5, 4), (0, 0, 0), (1.0, 1.0, 1.0))
    rng = np.random.default_rng(0)
    ts = Timestep({"v03": Volume(rng.random(g.shape), g, name="v03"),
                   "tev": Volume(rng.random(g.shape) * 0.7, g, name="tev", units="eV")})
    scene = Scene.from_dict({"fields": ["v03", "tev"], "transfer": {"v03": {
        "range": [0, 1], "opacity": [[0, 0], [1, 0.3]], "colormap": "volpipe:heat",
        "color_field": "tev", "color_range": [0.02, 0.7]}}})
    a, b = scene_legends(scene, ts, world_unit=None)
    assert a.label.field == "v03" and np.allclose(a.colour, a.colour[0])  # grey: not v03's colour
    assert b.label.text == "tev, temperature [eV]" and b.opacity is None
    assert b.ticks[0] == 0.02 and b.ticks[-1] == 0.7
    text = _pdftotext(write_figure([Panel(image=np.zeros((8, 8, 3)), legends=[a, b])],
                                   tmp_path / "c.pdf"))
    assert "tev, temperature [eV]" in text and "v03, asteroid [volume fraction]" in text


def test_single_value_modes_show_the_first_entry_with_raw_alpha():
    from volpipe import Timestep, Volume
    from volpipe.report.compose import scene_legends
    g = Grid((6, 5, 4), (0, 0, 0), (1.0, 1.0, 1.0))
    ts = Timestep({n: Volume(np.random.default_rng(1).random(g.shape), g, name=n)
                   for n in ("tev", "v02")})
    d = {"fields": ["tev", "v02"], "transfer": {"tev": {"range": [0, 1]}, "v02": {"range": [0, 1]}}}
    comp = scene_legends(Scene.from_dict(d), ts)
    assert [lg.label.field for lg in comp] == ["tev", "v02"]
    assert comp[0].opacity_label.startswith("opacity per")
    mip = scene_legends(Scene.from_dict({**d, "render": {"mode": "mip"}}), ts)
    assert len(mip) == 1 and mip[0].opacity_label == "alpha of the\nmaximum"
    iso = scene_legends(Scene.from_dict({**d, "render": {"mode": "isosurface", "isovalue": 0.5}}), ts)
    assert len(iso) == 1 and iso[0].opacity is None


def test_value_gradient_axis_is_per_km_for_contest_lengths():
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from volpipe.report.tf2d_plot import draw_value_gradient
    fig = Figure()
    ax = fig.add_subplot()
    ge = np.linspace(0.0, 2.5e-5, 11)  # volume fraction per cm
    draw_value_gradient(ax, np.ones((10, 10)), np.linspace(0, 1, 11), ge,
                        label=field_label("v02"), unit_length="cm", colorbar=False)
    FigureCanvasAgg(fig).draw()
    ticks = {round(float(t.get_position()[1]) * 1e5, 9): t.get_text() for t in ax.get_yticklabels()}
    assert ticks[1.0] == "1" and ticks[2.0] == "2"  # 1e-5 / cm = 1 / km
    assert ax.get_ylabel() == "|∇v02| [volume fraction / km]"
