"""2-D transfer functions: Levoy eq. 3 by hand, triangle membership, LUT accuracy."""
from __future__ import annotations

import numpy as np
import pytest

from volpipe.render.transfer2d import LevoySurface, TransferFunction2D, Triangle, evaluate

from naive_shading import combine, levoy, triangle
from naive_tf2d_lut import bake_lut, lut_error


def _levoy_tf(*surfs):
    return TransferFunction2D(tuple(LevoySurface(*s) for s in surfs))


# (f, |∇f|, expected α) for f_v = 0.5, r = 2 (world), α_v = 0.8, computed by hand
LEVOY_POINTS = [
    (0.5, 0.0, 0.8),          # on the surface, zero gradient: α_v
    (0.5000001, 0.0, 0.0),    # off the surface, zero gradient: 0
    (0.5, 3.0, 0.8),          # on the surface, any gradient: α_v
    (0.6, 0.1, 0.4),          # |Δ| = 0.1, r|∇f| = 0.2 → 0.8·(1 − 0.5)
    (0.4, 0.1, 0.4),          # symmetric
    (0.75, 0.125, 0.0),      # |Δ| = r|∇f| = 0.25 exactly: edge, 0.8·(1 − 1) = 0
    (0.75, 0.1, 0.0),         # outside the wedge
    (0.2, 0.5, 0.8 * 0.7),    # |Δ| = 0.3, r|∇f| = 1 → 0.8·0.7
]


@pytest.mark.parametrize("f, g, expect", LEVOY_POINTS)
def test_levoy_eq3_hand_computed(f, g, expect):
    out = evaluate(_levoy_tf((0.5, 2.0, 0.8, (0.2, 0.4, 0.6))), [f], [g])[0]
    assert out[3] == pytest.approx(expect, abs=1e-12)
    if expect > 0:
        np.testing.assert_allclose(out[:3], (0.2, 0.4, 0.6))
    else:
        np.testing.assert_array_equal(out[:3], 0.0)


def test_several_surfaces_combine_as_one_minus_product():
    tf = _levoy_tf((0.5, 2.0, 0.8, (1, 0, 0)), (0.55, 1.0, 0.5, (0, 0, 1)))
    # at f = 0.52, |∇f| = 0.1: α1 = 0.8·(1 − 0.02/0.2) = 0.72, α2 = 0.5·(1 − 0.03/0.1) = 0.35
    out = evaluate(tf, [0.52], [0.1])[0]
    a1, a2 = 0.72, 0.35
    assert out[3] == pytest.approx(1 - (1 - a1) * (1 - a2), abs=1e-12)
    t1, t2 = -np.log(1 - a1), -np.log(1 - a2)
    np.testing.assert_allclose(out[:3], [t1 / (t1 + t2), 0, t2 / (t1 + t2)], rtol=1e-12)


def test_opaque_surfaces_share_colour_equally():
    tf = _levoy_tf((0.5, 1.0, 1.0, (1, 0, 0)), (0.5, 1.0, 1.0, (0, 0, 1)), (0.5, 1.0, 0.5, (0, 1, 0)))
    out = evaluate(tf, [0.5], [0.0])[0]
    np.testing.assert_allclose(out, [0.5, 0.0, 0.5, 1.0])


def test_exact_evaluation_matches_reference_on_random_points():
    rng = np.random.default_rng(7)
    lv = [(0.3, 1.5, 0.6, (1, 0.5, 0)), (0.7, 0.5, 0.9, (0, 0.2, 1))]
    tr = [dict(value=0.5, width=0.2, gradient=0.8, opacity=0.7, color=(0, 1, 0), falloff=0.4,
               gradient_range=(0.1, 0.6))]
    tf = TransferFunction2D(tuple(LevoySurface(*s) for s in lv), tuple(Triangle(**t) for t in tr))
    f = rng.uniform(0, 1, 3000)
    g = rng.uniform(0, 1, 3000)
    got = evaluate(tf, f, g)
    for i in range(len(f)):
        parts = [(*s[3], levoy(f[i], g[i], s[0], s[1], s[2])) for s in lv]
        t = tr[0]
        parts.append((*t["color"], triangle(f[i], g[i], t["value"], t["width"], t["gradient"],
                                            t["opacity"], *t["gradient_range"], t["falloff"])))
        np.testing.assert_allclose(got[i], combine(parts), rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("f, g, inside", [
    (0.5, 0.0, True),      # apex
    (0.51, 0.0, False),    # beside the apex at |∇f| = 0
    (0.5, 0.5, True),      # on the axis
    (0.59, 0.5, True),     # half-width at g = 0.5 is 0.1
    (0.61, 0.5, False),
    (0.29, 1.0, False),    # half-width 0.2 at g_top = 1
    (0.31, 1.0, True),
    (0.5, 1.01, False),    # above g_top (default gmax)
])
def test_triangle_membership(f, g, inside):
    tf = TransferFunction2D(triangles=(Triangle(0.5, 0.2, 1.0, 0.6, (1, 1, 0)),))
    a = evaluate(tf, [f], [g])[0, 3]
    assert a == (pytest.approx(0.6) if inside else 0.0)


def test_triangle_gradient_range_and_falloff():
    tf = TransferFunction2D(triangles=(Triangle(0.5, 0.2, 1.0, 0.8, (1, 1, 1),
                                                gradient_range=(0.3, 2.0), falloff=0.5),))
    a = evaluate(tf, [0.5, 0.5, 0.5, 0.5 + 0.15 * 1.5, 0.5 + 0.2 * 0.5 * 0.5], [0.2, 0.3, 2.0, 1.5, 0.5])[:, 3]
    # below gmin: 0; at gmin / gmax: full; u = 0.75 at g = 1.5 → 0.8·0.25/0.5; u = 0.5: edge of plateau
    np.testing.assert_allclose(a, [0.0, 0.8, 0.8, 0.4, 0.8], atol=1e-12)


def test_zero_opacity_primitives_are_transparent():
    tf = TransferFunction2D((LevoySurface(0.5, 1.0, 0.0),), (Triangle(0.5, 1.0, 1.0, 0.0),))
    np.testing.assert_array_equal(evaluate(tf, [0.5, 0.5], [0.0, 0.3]), 0.0)


def test_lut_is_exact_at_nodes_and_premultiplied():
    tf = TransferFunction2D(triangles=(Triangle(0.5, 0.25, 1.0, 0.5, (0.2, 0.4, 0.8), falloff=1.0),))
    lut = bake_lut(tf, value_range=(0.0, 1.0), gradient_max=1.0, bins=(11, 5))
    assert lut.shape == (11, 5, 4) and lut.dtype == np.float32
    v = np.linspace(0, 1, 11)[:, None] * np.ones((1, 5))
    g = np.ones((11, 1)) * np.linspace(0, 1, 5)[None, :]
    ex = evaluate(tf, v, g)
    np.testing.assert_allclose(lut[..., 3], ex[..., 3], atol=1e-7)
    np.testing.assert_allclose(lut[..., :3], ex[..., :3] * ex[..., 3:], atol=1e-7)


def test_lut_error_is_small_for_triangles_and_large_for_levoy_near_zero_gradient():
    tri = TransferFunction2D(triangles=(Triangle(0.5, 0.25, 1.0, 0.5, falloff=1.0),))
    # away from the apex a smooth (tent) widget is resolved: measured max 0.0025
    e_tri = lut_error(tri, value_range=(0, 1), gradient_max=1.0, bins=(1024, 256), gradient_min=0.25,
                      n_samples=50_000)
    assert e_tri["max_abs"] < 0.01
    # near the apex it is not (the tent narrows to a point): measured max 0.28 at 256²
    e_apex = lut_error(tri, value_range=(0, 1), gradient_max=1.0, bins=(256, 256), n_samples=50_000)
    assert e_apex["max_abs"] > 5 * e_tri["max_abs"]
    lev = _levoy_tf((0.5, 0.02, 1.0))
    e_lev = lut_error(lev, value_range=(0, 1), gradient_max=1.0, bins=(256, 256), n_samples=50_000)
    assert e_lev["max_abs"] > 0.3  # the wedge is 2·r·|∇f| = 0.04·|∇f| wide: unresolved
    e_fine = lut_error(lev, value_range=(0, 1), gradient_max=1.0, bins=(1024, 256), n_samples=50_000)
    assert e_fine["mean_abs"] < e_lev["mean_abs"]


# The checks live in the scene schema's levoy / triangles items (volpipe/schemas/); the
# messages are volpipe.configkit's one style: key, value found, what is allowed.
@pytest.mark.parametrize("cfg, match", [
    ({"levoy": [{"value": 0.5}]}, r"transfer.v02.levoy\[0\]: missing required key\(s\) \['radius'\]"),
    ({"levoy": [{"value": 0.5, "radius": 0}]}, r"transfer.v02.levoy\[0\].radius: got 0, expected a number > 0"),
    ({"levoy": [{"value": 0.5, "radius": 1, "opacity": 1.5}]}, r"levoy\[0\].opacity: got 1.5, expected a number >= 0 and <= 1"),
    ({"levoy": [{"value": 0.5, "radius": 1, "color": [1, 0]}]}, r"levoy\[0\].color: got \[1, 0\], expected 3 items"),
    ({"levoy": [{"value": 0.5, "radius": 1, "color": "red"}]}, r"levoy\[0\].color"),
    ({"levoy": [{"value": "x", "radius": 1}]}, r"levoy\[0\].value: got 'x' \(string\), expected type number"),
    ({"levoy": [{"value": 0.5, "radius": 1, "thickness": 2}]}, r"unknown key\(s\) \['thickness'\]"),
    ({"levoy": {"value": 0.5}}, r"transfer.v02.levoy: got \{'value': 0.5\} \(object\), expected type array"),
    ({"levoy": [3]}, r"levoy\[0\]: got 3 \(integer\), expected type object"),
    ({"triangles": [{"value": 0.5, "width": 0.1}]}, r"triangles\[0\]: missing required key\(s\) \['gradient'\]"),
    ({"triangles": [{"value": 0.5, "width": -1, "gradient": 1}]}, r"triangles\[0\].width"),
    ({"triangles": [{"value": 0.5, "width": 1, "gradient": 0}]}, r"triangles\[0\].gradient"),
    ({"triangles": [{"value": 0.5, "width": 1, "gradient": 1, "gradient_range": [2, 1]}]},
     r"triangles\[0\].gradient_range: got \[2, 1\], expected gmin < gmax"),
    ({"triangles": [{"value": 0.5, "width": 1, "gradient": 1, "gradient_range": [1]}]},
     r"triangles\[0\].gradient_range: got \[1\], expected 2 items"),
    ({"triangles": [{"value": 0.5, "width": 1, "gradient": 1, "falloff": 2}]}, r"triangles\[0\].falloff"),
    ({"triangles": "big"}, r"transfer.v02.triangles: got 'big' \(string\), expected type array"),
])
def test_bad_config(cfg, match):
    with pytest.raises(ValueError, match=match):
        TransferFunction2D.from_config(cfg, path="transfer.v02", voxel=1.0)


def test_from_config_radius_in_voxels():
    tf = TransferFunction2D.from_config(
        {"levoy": [{"value": 0.5, "radius": 2}], "triangles": [{"value": 1, "width": 1, "gradient": 3}],
         "range": [0, 1]}, path="transfer.v02", voxel=80.0)
    assert tf.levoy[0].radius == 160.0 and tf.levoy[0].opacity == 1.0
    assert tf.triangles[0].gradient_range == (0.0, 3.0)
    assert bool(tf) and not TransferFunction2D()


def test_bad_bake_arguments():
    tf = _levoy_tf((0.5, 1.0, 1.0))
    with pytest.raises(ValueError, match="v0 < v1"):
        bake_lut(tf, value_range=(1, 0), gradient_max=1)
    with pytest.raises(ValueError, match="gradient_max"):
        bake_lut(tf, value_range=(0, 1), gradient_max=0)
    with pytest.raises(ValueError, match="bins"):
        bake_lut(tf, value_range=(0, 1), gradient_max=1, bins=(1, 4))


# --------------------------------------------------------------------------- tf2d-histogram CLI

@pytest.fixture(scope="module")
def sphere_vti(tmp_path_factory):
    from volpipe import Grid, Timestep, Volume
    from volpipe.io import write
    n = 24
    sp = (2.0, 1.0, 1.5)
    zz, yy, xx = np.meshgrid(*(np.arange(n) * s for s in sp[::-1]), indexing="ij")
    r = np.sqrt((xx - 23) ** 2 + (yy - 11.5) ** 2 + (zz - 17) ** 2)
    f = np.clip(1.2 - r / 10, 0, 1).astype(np.float32)
    path = tmp_path_factory.mktemp("tf2d") / "sphere.vti"
    write(Timestep({"v02": Volume(f, Grid((n, n, n), spacing=sp), name="v02")}), path)
    return path, f, sp


def test_histogram_counts_every_finite_point(sphere_vti):
    from volpipe import Grid, Volume
    from volpipe.commands.tf2d import value_gradient_histogram
    _, f, sp = sphere_vti
    vol = Volume(f, Grid(f.shape[::-1], spacing=sp), name="v02")
    counts, ve, ge = value_gradient_histogram(vol, bins=(32, 16), gradient_max=1.0)
    assert counts.shape == (32, 16) and ve[0] == f.min() and ve[-1] == f.max()
    assert counts.sum() == f.size  # |∇f| ≤ 0.1·√(…) < 1 everywhere here
    # the radial ramp's gradient is 1/10 per world unit where 0 < f < 1
    inner = (f > 0.05) & (f < 0.95)
    from volpipe.render.gradient import gradient_magnitude
    gm = gradient_magnitude(vol)[inner]
    assert np.median(gm) == pytest.approx(0.1, rel=0.05)


def test_tf2d_histogram_cli_writes_png(sphere_vti, tmp_path):
    from volpipe.cli import main
    path, _, _ = sphere_vti
    scene = tmp_path / "s.yaml"
    scene.write_text("fields: [v02]\ntransfer:\n  v02:\n    range: [0, 1]\n    levoy:\n"
                     "      - {value: 0.5, radius: 1.0, color: [0.1, 0.3, 1.0]}\n    triangles:\n"
                     "      - {value: 0.8, width: 0.1, gradient: 0.1, gradient_range: [0.02, 0.2]}\n")
    out = tmp_path / "sub" / "h.png"
    assert main(["tf2d-histogram", str(path), "--field", "v02", "--scene", str(scene),
                 "--out", str(out), "--bins", "64", "32"]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert [p.name for p in out.parent.iterdir()] == ["h.png"]  # no temporary left behind


@pytest.mark.parametrize("scene_text, args, match", [
    ("fields: [v02, v03]\ntransfer:\n  v03: {range: [0, 1]}\n", [], r"transfer.v02: not in the scene"),
    ("fields: [v02]\ntransfer:\n  v02: {range: [0, 1]}\nshading: {model: flat}\n", [], r"shading.model"),
    ("fields: [v02]\ntransfer:\n  v02: {range: [0, 1], levoy: [{value: 0.5}]}\n", [],
     r"transfer.v02.levoy\[0\]: missing required key\(s\) \['radius'\]"),
    ("[1, 2]\n", [], "expected a mapping"),
    (None, ["--bins", "1", "8"], r"--bins \[1, 8\]"),
    (None, ["--value-range", "1", "0"], r"--value-range"),
    (None, ["--gradient-max", "0"], r"--gradient-max"),
    (None, ["--field", "nope"], r"nope"),
])
def test_tf2d_histogram_cli_errors(sphere_vti, tmp_path, capsys, scene_text, args, match):
    from volpipe.cli import main
    path, _, _ = sphere_vti
    argv = ["tf2d-histogram", str(path), "--field", "v02", "--out", str(tmp_path / "h.png")]
    if scene_text is not None:
        scene = tmp_path / "s.yaml"
        scene.write_text(scene_text)
        argv += ["--scene", str(scene)]
    assert main(argv + args) == 2
    import re
    assert re.search(match, capsys.readouterr().err)
    assert not (tmp_path / "h.png").exists()


def test_default_colour_and_pack():
    tf = TransferFunction2D.from_config(
        {"levoy": [{"value": 0.25, "radius": 1}, {"value": 0.5, "radius": 1, "color": [0, 1, 0]}],
         "triangles": [{"value": 0.75, "width": 0.1, "gradient": 1, "color": None}]},
        path="transfer.f", voxel=1.0, default_color=lambda v: (v, 0.0, 1.0 - v))
    assert tf.levoy[0].color == (0.25, 0.0, 0.75) and tf.levoy[1].color == (0.0, 1.0, 0.0)
    assert tf.triangles[0].color == (0.75, 0.0, 0.25)
    from volpipe.render.transfer2d import pack
    lv, ls, tr, ts = pack([tf, TransferFunction2D(), tf])
    assert lv.shape == (4, 6) and tr.shape == (2, 10)
    np.testing.assert_array_equal(ls, [[0, 2], [2, 2], [2, 4]])
    np.testing.assert_array_equal(ts, [[0, 1], [1, 1], [1, 2]])
    np.testing.assert_array_equal(lv[2:], tf.levoy_array())


# --------------------------------------------------------------------------- in the renderer

def _const_ts(value, grid=None):
    from volpipe import Grid, Timestep, Volume
    grid = grid or Grid((13, 10, 15), (0.5, -1.0, 2.0), (1.0, 1.3, 0.8))
    return Timestep({"f": Volume(np.full(grid.shape, value, np.float32), grid, name="f")})


def _scene(transfer, **kw):
    from volpipe import Scene
    d = {"fields": list(transfer), "image": {"width": 12, "height": 10},
         "render": {"precision": "float64", "early_termination": 1.0},
         "transfer": transfer, "camera": {"azimuth": 30, "elevation": 20, "distance": 2.5}}
    d.update(kw)
    return Scene.from_dict(d)


@pytest.mark.parametrize("step", [0.13, 1.0, 3.7])
def test_levoy_on_a_constant_field_is_the_closed_form(step):
    """|∇f| = 0 everywhere: a Levoy surface at exactly the field's value is a medium of
    constant opacity α_v, so each pixel is c·(1 − (1 − α_v)^(L/unit)); at any other value
    it is invisible (and the 1-D default ramp is not added to a levoy-only entry)."""
    import volpipe
    ts = _const_ts(0.5)
    tr = {"f": {"range": [0, 1], "levoy": [{"value": 0.5, "radius": 1.0, "opacity": 0.3,
                                            "color": [0.2, 0.5, 0.9]}]}}
    scene = _scene(tr, render={"precision": "float64", "early_termination": 1.0, "step": step})
    res = volpipe.render(scene, ts)
    cam = scene.camera_for(ts.grid)
    L = _chords(cam, ts.grid, 12, 10)
    a = 1 - (1 - 0.3) ** (L / ts.grid.min_spacing)
    np.testing.assert_allclose(res.rgba[..., 3], a, atol=1e-9)
    np.testing.assert_allclose(res.rgba[..., :3], a[..., None] * [0.2, 0.5, 0.9], atol=1e-9)
    tr["f"]["levoy"][0]["value"] = 0.5001
    assert volpipe.render(_scene(tr), ts).rgba.max() == 0.0


def _chords(cam, grid, w, h):
    o, d = cam.rays(w, h)
    o, d = o[:, :, 0], d[:, :, 0]
    lo = np.asarray(grid.origin)
    hi = lo + (np.asarray(grid.dims) - 1) * np.asarray(grid.spacing)
    t0 = np.zeros(o.shape[:2])
    t1 = np.full(o.shape[:2], np.inf)
    for ax in range(3):
        with np.errstate(divide="ignore", invalid="ignore"):
            ta = (lo[ax] - o[..., ax]) / d[..., ax]
            tb = (hi[ax] - o[..., ax]) / d[..., ax]
        t0, t1 = np.maximum(t0, np.minimum(ta, tb)), np.minimum(t1, np.maximum(ta, tb))
    return np.maximum(t1 - t0, 0.0)


def test_2d_transfer_composite_matches_naive():
    import volpipe
    from naive_shading import render_naive_shaded
    from test_shading import _composite_scene, _smooth_timestep
    ts = _smooth_timestep()
    tr = {"f": {"range": [0.0, 1.0], "colormap": "viridis", "opacity": [[0.6, 0.0], [0.9, 0.2]],
                "levoy": [{"value": 0.5, "radius": 1.5, "opacity": 0.8},
                          {"value": 0.3, "radius": 0.7, "opacity": 0.5, "color": [1, 0, 0]}],
                "triangles": [{"value": 0.7, "width": 0.1, "gradient": 0.6, "opacity": 0.4,
                               "color": [0, 1, 0], "falloff": 0.5, "gradient_range": [0.1, 0.9]}]},
          "g": {"range": [0.0, 1.0], "colormap": "magma", "color_field": "f", "weight": 2.0,
                "levoy": [{"value": 0.8, "radius": 1.0, "opacity": 0.3}]}}
    for shading in ({"model": "none"}, {}):
        scene = _composite_scene(shading, tr)
        got = volpipe.render(scene, ts)
        ref = render_naive_shaded(scene, ts)
        assert ref[..., 3].max() > 0.2
        np.testing.assert_allclose(got.rgba, ref, atol=1e-6)


def test_levoy_surface_rendered_in_float32_agrees_with_float64():
    import volpipe
    from test_shading import _composite_scene, _smooth_timestep
    ts = _smooth_timestep()
    tr = {"f": {"range": [0.0, 1.0], "levoy": [{"value": 0.5, "radius": 1.5, "opacity": 0.8}]}}
    a = volpipe.render(_composite_scene({}, tr, precision="float64"), ts).rgba
    b = volpipe.render(_composite_scene({}, tr, precision="float32"), ts).rgba
    np.testing.assert_allclose(a, b, atol=2e-4)


@pytest.mark.parametrize("entry, match", [
    ({"levoy": [{"value": 0.5}]}, r"transfer.f.levoy\[0\]: missing (required )?key\(s\) \['radius'\]"),
    ({"levoy": [{"value": 0.5, "radius": 0}]}, r"transfer.f.levoy\[0\].radius"),
    ({"levoy": [{"value": 0.5, "radius": 1, "opacity": 2}]}, r"transfer.f.levoy\[0\].opacity"),
    ({"levoy": [{"value": 0.5, "radius": 1, "colour": [1, 0, 0]}]}, r"unknown key\(s\) \['colour'\]"),
    ({"triangles": [{"value": 0.5, "width": 0.1, "gradient": 1, "gradient_range": [1, 0.5]}]},
     r"transfer.f.triangles\[0\].gradient_range: got \[1, 0.5\], expected gmin < gmax"),
    ({"triangles": [{"value": 0.5, "width": 0.1}]}, r"transfer.f.triangles\[0\]: missing (required )?key\(s\) \['gradient'\]"),
])
def test_bad_scene_2d_entries(entry, match):
    from volpipe.scene import SceneError
    tr = {"f": {"range": [0, 1], **entry}}
    with pytest.raises(SceneError, match=match):
        _scene(tr)
