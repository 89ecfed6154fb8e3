"""The second renderer design: one compiled march per kind, precision, image windows.

Truths: every kind is chosen for the scenes it serves and gives the naive reference's
image; float32 renders lie within a stated bound of the float64 ones; a window of the
image equals the same pixels of the whole render, bit for bit.
"""
from __future__ import annotations

import numpy as np
import pytest

import volpipe
from volpipe import Scene

# float32 against float64 on the synthetic scenes below, measured at the stop that
# introduced true float32 arithmetic: ≤ 2.9e-6 for composite (one field, mixed, shaded),
# ≤ 2.3e-5 where a position's rounding is amplified (Levoy's surface, the isosurface's
# bisected crossing). The bounds kept here are about twice those.
F32_BOUND = {"CompositeOne": 6e-6, "CompositeOneShaded": 6e-6, "CompositeMix": 6e-6,
             "CompositeMulti": 6e-6,
             "Extreme": 2e-6, "Average": 2e-6, "Isosurface": 5e-5}
F32_BOUND_LEVOY = 3e-5

WATER = {"range": [0, 1.0157], "colormap": "volpipe:water",
         "opacity": [[0.0, 0.0], [0.05, 0.02], [1.0, 0.08]]}
AST = {"range": [0, 1], "colormap": "volpipe:asteroid", "opacity": [[0.02, 0], [0.3, 0.5]]}
TEV = {"range": [0.02, 0.7], "colormap": "inferno", "opacity": [[0.02, 0.0], [0.7, 0.3]]}
CASES = {
    "one": ({"fields": ["v02"], "transfer": {"v02": WATER}}, "CompositeOne"),
    "one_jitter_ss": ({"fields": ["v02"], "transfer": {"v02": WATER},
                       "render": {"jitter": True, "seed": 3},
                       "image": {"width": 40, "height": 30, "supersample": 2}}, "CompositeOne"),
    "shaded": ({"fields": ["v02"], "transfer": {"v02": WATER}, "shading": {"model": "phong"}},
               "CompositeOneShaded"),
    "mixed": ({"fields": ["v02", "v03", "tev"], "transfer": {"v02": WATER, "v03": AST, "tev": TEV}},
              "CompositeMulti"),
    "mixed_shaded": ({"fields": ["v02", "v03"], "transfer": {"v02": WATER, "v03": AST},
                      "shading": {"model": "blinn-phong", "shininess": 7.5}}, "CompositeMulti"),
    "levoy": ({"fields": ["v02"], "shading": {"model": "phong"},
               "transfer": {"v02": {**WATER, "levoy": [{"value": 0.5, "radius": 1.5,
                                                        "opacity": 0.6}]}}}, "CompositeMix"),
    "color_field": ({"fields": ["v02", "tev"],
                     "transfer": {"v02": {**WATER, "color_field": "tev",
                                          "color_range": [0.02, 0.7]}}}, "CompositeMix"),
    "mip": ({"fields": ["tev"], "transfer": {"tev": TEV}, "render": {"mode": "mip"}}, "Extreme"),
    "minip": ({"fields": ["tev"], "transfer": {"tev": {**TEV, "opacity": [[0.0, 0.6], [0.7, 0.1]],
                                                       "range": [0.0, 0.7]}},
               "render": {"mode": "minip"}}, "Extreme"),
    "average": ({"fields": ["tev"], "transfer": {"tev": TEV}, "render": {"mode": "average"}},
                "Average"),
    "iso": ({"fields": ["v02"], "transfer": {"v02": WATER}, "shading": {"model": "phong"},
             "render": {"mode": "isosurface", "isovalue": 0.5}}, "Isosurface"),
}


@pytest.fixture(scope="module")
def ts():
    from volpipe.synth import generate
    return generate("yA31", 24095, resolution=24, fields=["v02", "v03", "tev"])


def _scene(case, precision, **render):
    d, _ = CASES[case]
    d = {k: (dict(v) if isinstance(v, dict) else v) for k, v in d.items()}
    base = {"image": {"width": 32, "height": 24},
            "camera": {"azimuth": 30, "elevation": 20, "distance": 2.2}}
    d["render"] = {"precision": precision, **d.get("render", {}), **render}
    return Scene.from_dict({**base, **d})


@pytest.mark.parametrize("case", sorted(CASES))
def test_kind_and_float32_within_the_stated_bound_of_float64(case, ts):
    r64 = volpipe.render(_scene(case, "float64"), ts)
    r32 = volpipe.render(_scene(case, "float32"), ts)
    kind = CASES[case][1]
    assert r64.stats["kernel"] == r32.stats["kernel"] == kind
    assert r32.rgba.dtype == np.float32 and r64.rgba.dtype == np.float64
    assert r64.rgba[..., 3].max() > 0.01  # the scene shows something
    bound = F32_BOUND_LEVOY if case == "levoy" else F32_BOUND[kind]
    err = np.abs(r32.rgba.astype(np.float64) - r64.rgba).max()
    assert err <= bound, f"{case}: float32 differs from float64 by {err:.2e} > {bound:.0e}"
    # the same samples are taken and skipped, and the same pixels hit. A MIP ray's seed
    # follows the previous ray's extreme, whose place on a plateau rounding decides, and a
    # seed moves samples of a uniform box between taken and closed form: their sum holds
    s32, s64 = r32.stats, r64.stats
    assert s32["samples"] + s32["samples_closed_form"] == pytest.approx(
        s64["samples"] + s64["samples_closed_form"], rel=1e-3)
    assert s32["samples"] == pytest.approx(s64["samples"], rel=1e-2 if kind == "Extreme" else 1e-3)
    assert np.array_equal(np.isfinite(r32.depth), np.isfinite(r64.depth))


@pytest.mark.parametrize("case", ["mixed", "mixed_shaded"])
def test_the_multi_field_march_equals_the_general_one(case, ts):
    """CompositeMulti is the general march without its per-channel tests: the same image."""
    from volpipe.render.api import _root, prepare, run_kernel
    from volpipe.render.kernels.inputs import CompositeMix
    prep = prepare(_scene(case, "float64", jitter=True, seed=2), ts)
    assert type(prep.kind).__name__ == "CompositeMulti"
    multi = run_kernel(prep)
    prep.kind = CompositeMix()
    general = run_kernel(prep)
    assert multi.samples == general.samples and multi.closed_form == general.closed_form
    np.testing.assert_allclose(multi.rgba, general.rgba, rtol=0, atol=1e-13)
    np.testing.assert_array_equal(np.isfinite(multi.depth), np.isfinite(general.depth))


CULL_CAMERAS = {
    "orbit": {"azimuth": 30, "elevation": 20, "distance": 2.2},
    "below": {"azimuth": 200, "elevation": -50, "distance": 1.4},
    "ortho": {"azimuth": 75, "elevation": 10, "distance": 2.0, "projection": "orthographic"},
    "inside": {"azimuth": 10, "elevation": 5, "distance": 0.2},  # corners behind: no bound
}


@pytest.mark.parametrize("camera", sorted(CULL_CAMERAS))
@pytest.mark.parametrize("fields, render", [
    (["v03"], {}), (["v03"], {"jitter": True, "seed": 4}),
    (["v03", "tev"], {"precision": "float64"})])
def test_pixels_whose_rays_meet_no_visible_cell_equal_the_marched_ones(camera, fields, render,
                                                                      ts, monkeypatch):
    """Pixels outside the projected box of the visible cells are not marched: the image,
    depth and sample count (taken + skipped + closed form) equal a render marching every
    pixel, with supersampling, jitter, perspective and orthographic cameras."""
    from volpipe.render import api
    opac = {"range": [0, 1], "colormap": "volpipe:asteroid", "opacity": [[0.3, 0], [0.6, 0.5]]}
    tev = {**TEV, "opacity": [[0.0, 0.0], [0.5, 0.0], [0.7, 0.3]]}
    scene = Scene.from_dict({
        "fields": fields, "camera": CULL_CAMERAS[camera],
        "image": {"width": 40, "height": 32, "supersample": 2},
        "render": {"macrocell": 4, **render},
        "transfer": {"v03": opac, **({"tev": tev} if "tev" in fields else {})}})
    prep = api.prepare(scene, ts)
    vis = prep.view.visible
    culled = ((vis[0] > 0) or (vis[1] < 39) or (vis[2] > 0) or (vis[3] < 31))
    assert culled == (camera != "inside"), vis
    got = api.render(scene, ts)
    monkeypatch.setattr(api, "visible_rect", lambda *a, **k: api._ALL_VISIBLE.copy())
    ref = api.render(scene, ts)
    np.testing.assert_array_equal(got.rgba, ref.rgba)
    np.testing.assert_array_equal(got.depth, ref.depth)
    total = [r.stats["samples"] + r.stats["samples_skipped"] + r.stats["samples_closed_form"]
             for r in (got, ref)]
    assert total[0] == total[1]
    if culled:
        assert ref.rgba[..., 3].max() > 0  # something is visible
        assert got.stats["samples"] < ref.stats["samples"]


@pytest.mark.parametrize("case", ["shaded", "mixed_shaded"])
def test_a_second_render_reuses_the_interleaved_copy_of_fields_and_gradients(case, ts,
                                                                              monkeypatch):
    """The gradient components reach the interleaving as fresh views of the cached gradients
    on every call: the copy (and the uniform cells built from it) is still reused, and a
    new timestep's fields are not mistaken for it."""
    from volpipe.render import macrocells
    from volpipe.render.api import _root, prepare, run_kernel
    from volpipe.synth import generate
    scene = _scene(case, "float32")
    first = prepare(scene, ts)
    built = []
    real = macrocells.uniform_labels
    monkeypatch.setattr(macrocells, "uniform_labels",
                        lambda *a, **k: built.append(1) or real(*a, **k))
    second = prepare(scene, ts)
    assert first.vol.nc > 2  # fields and gradients interleaved, a copy
    assert _root(first.vol.data) is _root(second.vol.data)
    assert built == []  # the uniform cells of the same copy are not built again
    np.testing.assert_array_equal(run_kernel(first).rgba, run_kernel(second).rgba)
    other = generate("yA31", 30000, resolution=24, fields=["v02", "v03", "tev"])
    third = prepare(scene, other)
    assert built == [1]
    assert not np.shares_memory(third.vol.data, first.vol.data)
    ref = third.vol.data.reshape(24, 24, 24, -1)[..., 0]
    np.testing.assert_array_equal(ref, other["v02"].data)


def test_mip_skip_grids_are_built_once_per_field_and_mode(ts):
    """A second MIP render of the same timestep reuses its box maxima; MinIP and a new
    timestep get their own."""
    from volpipe.render.api import prepare, run_kernel
    from volpipe.synth import generate
    scene = _scene("mip", "float32")
    first, second = prepare(scene, ts), prepare(scene, ts)
    assert first.cells.cellval.shape[0] == 8 and first.cells.cellval is second.cells.cellval
    np.testing.assert_array_equal(run_kernel(first).rgba, run_kernel(second).rgba)
    minip = prepare(_scene("mip", "float32", mode="minip"), ts)
    assert minip.cells.cellval is not first.cells.cellval
    assert not np.array_equal(minip.cells.cellval, first.cells.cellval)  # −min, not max
    other = generate("yA31", 30000, resolution=24, fields=["v02", "v03", "tev"])
    assert prepare(scene, other).cells.cellval is not first.cells.cellval


@pytest.mark.parametrize("case", ["one_jitter_ss", "shaded", "mixed", "mip", "iso"])
@pytest.mark.parametrize("precision", ["float32", "float64"])
def test_a_window_equals_the_same_pixels_of_the_whole_render(case, precision, ts):
    s = _scene(case, precision)
    full = volpipe.render(s, ts)
    h, w = full.rgba.shape[:2]
    tiles = [(0, 0, 7, 11), (5, 9, 13, 17), (h - 6, w - 5, 6, 5), (0, 0, h, w)]
    for r0, c0, th, tw in tiles:
        part = volpipe.render(s, ts, window=(r0, c0, th, tw))
        assert part.rgba.shape == (th, tw, 4)
        assert np.array_equal(part.rgba, full.rgba[r0:r0 + th, c0:c0 + tw])
        assert np.array_equal(part.depth, full.depth[r0:r0 + th, c0:c0 + tw])


@pytest.mark.parametrize("window", [(-1, 0, 2, 2), (0, 0, 0, 3), (20, 30, 5, 3), (0, 0, 2.5, 2), "ab"])
def test_a_window_outside_the_image_is_an_error_naming_it(window, ts):
    with pytest.raises(ValueError, match=r"window must be \(row0, col0, height, width\)"):
        volpipe.render(_scene("one", "float32"), ts, window=window)


@pytest.mark.parametrize("mode", ["composite", "mip"])
@pytest.mark.parametrize("precision", ["float32", "float64"])
def test_below_and_above_range_colours_of_a_colour_map(mode, precision):
    """A colour map's below/above-range colours (a ParaView preset's Use*RangeColor) colour
    values outside the range; values at or inside it keep the LUT's colours (strict
    comparisons, as VTK). Each pixel's ray crosses one constant column of values."""
    from volpipe import Grid, Timestep, Volume
    from volpipe.colormaps._srgb import srgb_to_linear
    vals = np.array([-0.5, 0.0, 0.25, 1.0, 1.5], dtype=np.float32)
    d = np.broadcast_to(vals[None, None, :], (5, 2, len(vals))).copy()
    grid = Grid((len(vals), 2, 5), origin=(0.0, 0.0, 0.0), spacing=(1.0, 1.0, 1.0))
    ts = Timestep({"f": Volume(d, grid, name="f")})
    below, above = [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]
    cmap = {"points": [[0.0, 0.0, 1.0, 0.0], [1.0, 1.0, 1.0, 1.0]], "space": "rgb",
            "below_color": below, "above_color": above}
    c = grid.center
    cam = {"projection": "orthographic", "position": [2.0, 0.0, 200.0],
           "focal_point": [2.0, 0.0, c[2]], "view_up": [0.0, 1.0, 0.0], "parallel_scale": 0.5}
    s = Scene.from_dict({"fields": ["f"], "camera": cam, "image": {"width": 5, "height": 1},
                         "render": {"mode": mode, "precision": precision, "jitter": False,
                                    "early_termination": 1.0},
                         "transfer": {"f": {"range": [0.0, 1.0], "colormap": cmap,
                                            "opacity": [[-1, 0.3], [2, 0.3]]}}})
    r = volpipe.render(s, ts)
    assert r.stats["kernel"] == ("CompositeMix" if mode == "composite" else "Extreme")
    rgb = r.rgba[0, :, :3] / r.rgba[0, :, 3:4]  # straight colour of each column
    lin = srgb_to_linear(np.array([below, [0, 1, 0], [0.25, 1, 0.25], [1, 1, 1], above]))
    # the LUT's colours inside (interpolated in linear light from its sRGB points): compare
    # the outside columns exactly, the inside ones to the LUT's resolution
    np.testing.assert_allclose(rgb[[0, 4]], lin[[0, 4]], atol=1e-5)
    assert np.abs(rgb[1] - srgb_to_linear(np.array([0.0, 1.0, 0.0]))).max() < 1e-5
    assert np.abs(rgb[3] - 1.0).max() < 1e-5
    assert rgb[2, 0] > 0.01 and rgb[2, 2] > 0.01 and rgb[2, 1] > 0.99


@pytest.mark.parametrize("background", [[0.1, 0.2, 0.3], [0.1, 0.2, 0.3, 0.4]])
@pytest.mark.parametrize("case", ["one_jitter_ss", "mixed"])
def test_banded_render_to_files_equals_the_whole_render(case, background, ts, tmp_path):
    """volpipe.render.tiled streams bands of rows into the PNG and EXR: their pixels equal
    the whole render's written with write_png / write_exr, bit for bit."""
    from volpipe.io.images import read_image, write_exr, write_png
    from volpipe.render.tiled import render_to_files
    s = _scene(case, "float32").with_overrides({"image.background": background})
    full = volpipe.render(s, ts)
    write_png(full, tmp_path / "full.png")
    write_exr(full, tmp_path / "full.exr")
    st = render_to_files(s, ts, png=tmp_path / "band.png", exr=tmp_path / "band.exr", band_rows=7)
    assert st["bands"] == -(-full.rgba.shape[0] // 7) and st["samples"] == full.stats["samples"]
    for name in ("png", "exr"):
        a, _ = read_image(tmp_path / f"full.{name}")
        b, _ = read_image(tmp_path / f"band.{name}")
        assert a.shape == b.shape and np.array_equal(a, b, equal_nan=True), name


def test_banded_render_bounds_the_image_buffers_by_the_band(ts, monkeypatch):
    """The memory check counts one band's buffers: an image whose whole buffers exceed the
    available memory renders in bands that fit."""
    from volpipe.render import api
    from volpipe.render.tiled import render_to_files
    s = _scene("one", "float64").with_overrides({"image.width": 64, "image.height": 640})
    monkeypatch.setattr(api, "available_memory", lambda: 64 * 640 * 5 * 8 // 4)
    with pytest.raises(ValueError, match="image.width/image.height: 64x640"):
        volpipe.render(s, ts)
    import tempfile
    with tempfile.TemporaryDirectory() as d:
        st = render_to_files(s, ts, png=f"{d}/x.png", band_rows=32)
    assert st["bands"] == 20


def test_a_cancelled_render_stops_between_bands_and_an_uncancelled_one_is_the_same(ts):
    """``render(cancel=...)`` checks between bands of rows: true stops it with
    RenderCancelled after the bands already rendered; false gives the same image."""
    from volpipe.render import api
    s = _scene("mixed", "float32").with_overrides({"image.height": 3 * api.CANCEL_BAND_ROWS + 5})
    full = volpipe.render(s, ts)
    same = volpipe.render(s, ts, cancel=lambda: False)
    assert np.array_equal(full.rgba, same.rgba) and np.array_equal(full.depth, same.depth)
    assert same.stats["samples"] == full.stats["samples"]
    calls = []

    def cancel():
        calls.append(1)
        return len(calls) > 2  # let two bands render, then cancel
    with pytest.raises(api.RenderCancelled):
        volpipe.render(s, ts, cancel=cancel)
    assert len(calls) == 3
