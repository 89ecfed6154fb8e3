"""Phong / Blinn–Phong device functions against the written-out formula."""
from __future__ import annotations

import math

import numpy as np
import pytest
from numba import njit

from volpipe.render.gradient import gradient
from volpipe.render.shading import Shading, lighting_terms, shade_premultiplied, shade_straight

from naive_shading import phong


@njit(cache=True)
def _shade_many(params, c, g, d, out):
    for i in range(c.shape[0]):
        r, gg, b = shade_straight(params, c[i, 0], c[i, 1], c[i, 2], g[i, 0], g[i, 1], g[i, 2],
                                  d[i, 0], d[i, 1], d[i, 2])
        out[i, 0] = r
        out[i, 1] = gg
        out[i, 2] = b


def _run(sh, c, g, d):
    out = np.empty_like(c)
    _shade_many(sh.to_array(), np.ascontiguousarray(c), np.ascontiguousarray(g),
                np.ascontiguousarray(d), out)
    return out


def _unit(v):
    v = np.asarray(v, float)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


@pytest.mark.parametrize("model", ["phong", "blinn-phong", "none"])
@pytest.mark.parametrize("light", ["headlight", (0.3, -1.0, 0.5)])
@pytest.mark.parametrize("two_sided", [True, False])
def test_matches_reference_on_random_vectors(model, light, two_sided):
    rng = np.random.default_rng(5)
    n = 400
    c = rng.uniform(0, 1, (n, 3))
    g = rng.normal(size=(n, 3)) * rng.uniform(0.01, 100, (n, 1))
    d = _unit(rng.normal(size=(n, 3)))
    sh = Shading(model=model, light=light, two_sided=two_sided, shininess=7.5)
    got = _run(sh, c, g, d)
    ref = np.array([phong(c[i], g[i], d[i], p=7.5, model=model, two_sided=two_sided,
                          light=None if light == "headlight" else light) for i in range(n)])
    np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-12)


def test_headlight_closed_form_on_a_sphere():
    """A sphere distance field seen orthographically along −z: at a point whose
    normal makes angle θ with the view, I = ka + kd cosθ + ks max(0, cos 2θ)^p
    (Phong with the light at the eye: r·v = 2cos²θ − 1)."""
    sp = (0.5, 0.75, 0.6)
    n = 48
    zs, ys, xs = (np.arange(n) * s for s in sp[::-1])
    Z, Y, X = np.meshgrid(zs, ys, xs, indexing="ij")
    ctr = np.array([xs.mean(), ys.mean(), zs.mean()])
    r = np.sqrt((X - ctr[0]) ** 2 + (Y - ctr[1]) ** 2 + (Z - ctr[2]) ** 2)
    g = gradient(r, spacing=sp, dtype=np.float64)
    sel = np.argwhere((r > 6) & (r < 10) & (Z < ctr[2]))[::37]
    gv = np.array([g[:, k, j, i] for k, j, i in sel])
    normal = np.array([[X[k, j, i], Y[k, j, i], Z[k, j, i]] for k, j, i in sel]) - ctr
    normal = _unit(normal)
    d = np.tile([0.0, 0.0, 1.0], (len(sel), 1))  # looking along +z at the z < centre half
    cos_t = np.abs(normal[:, 2])
    expect = 0.1 + 0.7 * cos_t + 0.2 * np.maximum(0, 2 * cos_t ** 2 - 1) ** 10
    got = _run(Shading(), np.ones((len(sel), 3)), gv, d)[:, 0]
    assert len(sel) > 50
    np.testing.assert_allclose(got, expect, atol=0.01)  # central differences of |x|: O(h²/r)
    assert got.max() > 0.95 and got.min() < 0.5  # the test spans bright and dark points


def test_headlight_versus_directional_light():
    g = np.array([[0.0, 0.0, -1.0]])  # outward normal +z after the flip toward the eye
    d = np.array([[0.0, 0.0, -1.0]])  # eye on +z looking down −z
    c = np.array([[0.2, 0.4, 0.8]])
    head = _run(Shading(), c, g, d)
    np.testing.assert_allclose(head, c * 0.8 + 0.2)  # face on: ka + kd, full highlight
    # a light travelling along −x hits the face at 90°: ambient only
    side = _run(Shading(light=(-1.0, 0.0, 0.0)), c, g, d)
    np.testing.assert_allclose(side, c * 0.1)
    # a light at 60° from the normal, in the x-z plane
    th = math.radians(60)
    ld = (-math.sin(th), 0.0, -math.cos(th))
    got = _run(Shading(light=ld), c, g, d)
    # r = reflection of l about n lies 60° from v on the other side: r·v = cos 60°
    np.testing.assert_allclose(got, c * (0.1 + 0.7 * 0.5) + 0.2 * 0.5 ** 10, atol=1e-12)
    # light from behind the surface: ambient only, no highlight
    back = _run(Shading(light=(0.0, 0.0, 1.0)), c, g, d)
    np.testing.assert_allclose(back, c * 0.1)
    got_b = _run(Shading(light=ld, model="blinn-phong"), c, g, d)
    np.testing.assert_allclose(got_b, c * 0.45 + 0.2 * math.cos(th / 2) ** 10, atol=1e-12)


def test_two_sided_flip_and_one_sided_backface():
    c = np.array([[1.0, 1.0, 1.0]])
    d = np.array([[0.0, 0.0, -1.0]])
    for gz in (1.0, -1.0):
        got = _run(Shading(), c, np.array([[0.0, 0.0, gz]]), d)
        np.testing.assert_allclose(got, 1.0)
    # one-sided: n = −∇f/|∇f|; ∇f along −d faces away ... +z gradient → n = −z (away): ambient
    got = _run(Shading(two_sided=False), c, np.array([[0.0, 0.0, 1.0]]), d)
    np.testing.assert_allclose(got, 0.1)
    got = _run(Shading(two_sided=False), c, np.array([[0.0, 0.0, -1.0]]), d)
    np.testing.assert_allclose(got, 1.0)


def test_zero_gradient_returns_unshaded_emission_never_nan():
    c = np.array([[0.3, 0.5, 0.7]] * 3)
    g = np.array([[0.0, 0.0, 0.0], [1e-9, 0.0, 0.0], [np.nan, 0.0, 0.0]])
    d = np.array([[0.0, 0.0, -1.0]] * 3)
    got = _run(Shading(min_gradient=1e-6), c, g, d)
    np.testing.assert_array_equal(got, c)
    got0 = _run(Shading(), c[:1], g[:1], d[:1])
    np.testing.assert_array_equal(got0, c[:1])


@njit(cache=True)
def _pm(params, pr, pg, pb, a, gx, gy, gz, dx, dy, dz):
    return shade_premultiplied(params, pr, pg, pb, a, gx, gy, gz, dx, dy, dz)


def test_premultiplied_specular_is_weighted_by_alpha():
    p = Shading().to_array()
    c, a = np.array([0.2, 0.4, 0.6]), 0.25
    straight = np.array(_pm(p, *c, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, -1.0))
    pre = np.array(_pm(p, *(c * a), a, 0.0, 0.0, 1.0, 0.0, 0.0, -1.0))
    np.testing.assert_allclose(pre, a * straight, rtol=1e-14)
    m, s = lighting_terms(p, 0.0, 0.0, 1.0, 0.0, 0.0, -1.0)
    assert (m, s) == pytest.approx((0.8, 0.2))


def test_from_config_and_defaults():
    sh = Shading.from_config({"model": "blinn-phong", "light": {"direction": [0, -1, 0]},
                              "ambient": 0.2})
    assert sh.model == "blinn-phong" and sh.light == (0.0, -1.0, 0.0) and sh.ambient == 0.2
    assert (sh.diffuse, sh.specular, sh.shininess) == (0.7, 0.2, 10.0)
    assert Shading.from_config(None).model == "none" and not Shading.from_config(None).enabled
    assert Shading.from_config("phong") == Shading()
    arr = sh.to_array()
    np.testing.assert_allclose(arr[6:9], [0, -1, 0])


@pytest.mark.parametrize("cfg, match", [
    ({"model": "gouraud"}, r"shading.model: .*'gouraud'"),
    ({"ambient": -0.1}, r"shading.ambient: .*-0.1"),
    ({"diffuse": "a lot"}, r"shading.diffuse"),
    ({"shininess": 0}, r"shading.shininess: expected a finite number > 0"),
    ({"specular": float("nan")}, r"shading.specular"),
    ({"light": "sun"}, r"shading.light: .*'sun'"),
    ({"light": {"direction": [0, 0, 0]}}, r"shading.light.direction"),
    ({"light": {"direction": [0, 1]}}, r"shading.light.direction"),
    ({"light": {"position": [0, 1, 0]}}, r"shading.light"),
    ({"two_sided": "yes"}, r"shading.two_sided"),
    ({"colour": 1}, r"unknown key\(s\) \['colour'\]"),
    (5, r"shading: expected a mapping"),
])
def test_bad_config(cfg, match):
    with pytest.raises(ValueError, match=match):
        Shading.from_config(cfg)


def test_bad_constructor_values():
    with pytest.raises(ValueError, match="shading.model"):
        Shading(model="flat")
    with pytest.raises(ValueError, match="shading.light.direction"):
        Shading(light=(0, 0, 0))


# --------------------------------------------------------------------------- in the renderer

def _sphere_timestep(n=33, spacing=(1.0, 0.9, 1.1), radius=11.0):
    from volpipe import Grid, Timestep, Volume
    grid = Grid((n, n, n), spacing=spacing)
    z, y, x = np.meshgrid(*(np.arange(n) * s for s in spacing[::-1]), indexing="ij")
    ctr = np.array(grid.center)
    r = np.sqrt((x - ctr[0]) ** 2 + (y - ctr[1]) ** 2 + (z - ctr[2]) ** 2)
    return Timestep({"f": Volume((radius - r).astype(np.float32), grid, name="f")}), ctr, radius


def _iso_scene(shading, size=40):
    from volpipe import Scene
    return Scene.from_dict({
        "fields": ["f"], "image": {"width": size, "height": size},
        "camera": {"projection": "orthographic", "position": [16.0, 14.4, 100.0],
                   "focal_point": [16.0, 14.4, 17.6], "view_up": [0, 1, 0], "parallel_scale": 16.0},
        "render": {"mode": "isosurface", "isovalue": 0.0, "precision": "float64", "step": 0.25},
        "transfer": {"f": {"range": [-1, 1], "color": [1.0, 1.0, 1.0]}},
        "shading": shading})


@pytest.mark.parametrize("light", ["headlight", {"direction": [1.0, -0.5, -1.0]}])
def test_shaded_sphere_follows_the_formula_at_known_pixels(light):
    """Isosurface r = R of a distance field, orthographic view along −z: each pixel hit
    at angle θ from the view shows ka + kd·max(0, n·l) + ks·spec (white colour)."""
    import volpipe
    ts, ctr, R = _sphere_timestep()
    scene = _iso_scene({"light": light})
    res = volpipe.render(scene, ts)
    cam = scene.camera_for(ts.grid)
    o, d = cam.rays(40, 40)
    o, d = o[:, :, 0], d[:, :, 0]
    rho = np.hypot(o[..., 0] - ctr[0], o[..., 1] - ctr[1])
    hit = rho < 0.85 * R  # away from the silhouette, where central differences bend normals most
    assert hit.sum() > 300
    zc = ctr[2] + np.sqrt(np.maximum(R ** 2 - rho ** 2, 0))
    pts = np.stack([o[..., 0], o[..., 1], zc], -1)
    n = (pts - ctr) / R
    ld = None if light == "headlight" else light["direction"]
    expect = np.array([phong(np.ones(3), -n[i, j], d[i, j], light=ld)[0]
                       for i, j in zip(*np.nonzero(hit))])
    got = res.rgba[..., 0][hit]
    np.testing.assert_allclose(got, expect, atol=0.015)
    assert np.all(res.rgba[..., 3][hit] == 1.0)
    assert got.max() - got.min() > 0.3  # the pixels span bright and dark parts


def test_headlight_and_directional_light_differ_as_predicted():
    import volpipe
    ts, _, _ = _sphere_timestep()
    head = volpipe.render(_iso_scene({}), ts).rgba
    side = volpipe.render(_iso_scene({"light": {"direction": [-1.0, 0.0, 0.0]}}), ts).rgba
    # light travelling along −x lights the +x half of the sphere (columns right of centre)
    # (columns 29 and 10 lie 9.5 pixels either side of the centre line)
    assert side[20, 29, 0] > side[20, 10, 0] + 0.3
    assert abs(head[20, 29, 0] - head[20, 10, 0]) < 0.01  # the headlight is symmetric
    flat = volpipe.render(_iso_scene({"model": "none"}), ts).rgba
    hit = flat[..., 3] == 1
    np.testing.assert_array_equal(flat[..., 0][hit], 1.0)  # unshaded: the flat colour


def _smooth_timestep(shape=(9, 8, 10), spacing=(1.0, 1.3, 0.8), seed=0):
    from volpipe import Grid, Timestep, Volume
    rng = np.random.default_rng(seed)
    grid = Grid(shape[::-1], (0.5, -1.0, 2.0), spacing)
    z, y, x = np.meshgrid(*(np.linspace(0, 1, n) for n in shape), indexing="ij")
    f = (0.5 + 0.4 * np.sin(3 * x + 1) * np.cos(2 * y) * np.cos(4 * z - 1)
         + 0.05 * rng.normal(size=shape)).astype(np.float32)
    g = (0.5 + 0.5 * np.cos(2 * x + 3 * y - z)).astype(np.float32)
    return Timestep({"f": Volume(f, grid, name="f"), "g": Volume(g, grid, name="g")})


def _composite_scene(shading, transfer, **render):
    from volpipe import Scene
    r = {"precision": "float64", "early_termination": 1.0, "step": 0.37}
    r.update(render)
    return Scene.from_dict({"fields": ["f", "g"], "image": {"width": 9, "height": 7},
                            "camera": {"azimuth": 30, "elevation": 20, "distance": 2.5},
                            "render": r, "transfer": transfer, "shading": shading})


TRANSFER_2 = {"f": {"range": [0.0, 1.0], "colormap": "viridis",
                    "opacity": [[0.2, 0.0], [0.8, 0.6]]},
              "g": {"range": [0.0, 1.0], "color": [0.9, 0.4, 0.1], "weight": 0.5,
                    "opacity": [[0.0, 0.0], [1.0, 0.3]]}}


@pytest.mark.parametrize("shading, render", [
    ({}, {}),
    ({"model": "blinn-phong", "light": {"direction": [0.3, -1.0, 0.2]}, "shininess": 5}, {}),
    ({"two_sided": False, "ambient": 0.3}, {"interpolation": "nearest", "jitter": True}),
])
def test_shaded_composite_matches_naive(shading, render):
    import volpipe
    from naive_shading import render_naive_shaded
    ts = _smooth_timestep()
    scene = _composite_scene(shading, TRANSFER_2, **render)
    got = volpipe.render(scene, ts)
    ref = render_naive_shaded(scene, ts)
    assert ref[..., 3].max() > 0.3  # something to see
    np.testing.assert_allclose(got.rgba, ref, atol=1e-6)
    assert got.stats["shading"] == scene.shading["model"] and got.stats["gradient_fields"] == ["f", "g"]


def test_shading_none_equals_no_shading_key():
    import volpipe
    from volpipe import Scene
    ts = _smooth_timestep()
    a = volpipe.render(_composite_scene({"model": "none"}, TRANSFER_2), ts)
    d = _composite_scene({}, TRANSFER_2).to_dict()
    d.pop("shading")
    b = volpipe.render(Scene.from_dict(d), ts)
    np.testing.assert_array_equal(a.rgba, b.rgba)
    assert b.stats["gradient_fields"] == []  # no gradient computed when nothing needs it


@pytest.mark.parametrize("mode", ["mip", "minip", "average"])
def test_value_modes_with_shading_compute_no_gradients(mode):
    """MIP / MinIP / average neither shade nor use 2-D TFs: shading on (and a Levoy entry)
    computes no gradient and gives the very same image as shading off."""
    import volpipe
    from volpipe import Scene
    ts = _smooth_timestep()
    tr = {"f": dict(TRANSFER_2["f"], levoy=[{"value": 0.5, "radius": 1.0, "opacity": 0.5,
                                            "color": [1.0, 0.0, 0.0]}])}
    d = _composite_scene({}, tr, mode=mode).to_dict()
    d["fields"] = ["f"]
    on = volpipe.render(Scene.from_dict(d), ts)
    d["shading"] = {"model": "none"}
    off = volpipe.render(Scene.from_dict(d), ts)
    assert on.stats["gradient_fields"] == [] and on.stats["shading"] == "phong"
    assert on.rgba[..., 3].max() > 0.1  # something to see
    np.testing.assert_array_equal(on.rgba, off.rgba)
    np.testing.assert_array_equal(on.depth, off.depth)


def test_preallocated_gradients_equal_volpipe_gradient():
    """The renderer's gradients (written in place into one (G, 3, nz, ny, nx) array) are
    volpipe.render.gradient's, field by field; the isosurface needs only its own field's."""
    from volpipe.render import api
    ts = _smooth_timestep()
    g = api._gradients(ts, ["f", "g"])
    assert g.shape == (2, 3) + ts["f"].data.shape and g.dtype == np.float32
    np.testing.assert_array_equal(g[0], gradient(ts["f"]))
    np.testing.assert_array_equal(g[1], gradient(ts["g"]))
    assert api._gradients(ts, ["f", "g"]) is g  # cached per timestep
    scene = _composite_scene({}, TRANSFER_2, mode="isosurface", isovalue=0.5)  # phong
    assert api.gradient_fields(scene) == ["f"]
    assert api.gradient_fields(_composite_scene({"model": "none"}, TRANSFER_2, mode="isosurface",
                                                isovalue=0.5)) == []


def test_given_gradients_are_used_and_checked():
    """render(..., gradients={field: g}) (the workflow's cache) gives the same image as
    computing them; a wrong shape is an error naming the field; unused ones are ignored."""
    import volpipe
    ts = _smooth_timestep()
    scene = _composite_scene({}, TRANSFER_2)
    want = volpipe.render(scene, ts)
    given = {"f": gradient(ts["f"]), "g": gradient(ts["g"]), "unused": np.zeros(3)}
    got = volpipe.render(scene, ts, gradients=given)
    np.testing.assert_array_equal(got.rgba, want.rgba)
    half = {"f": np.zeros((3,) + ts["f"].data.shape, np.float32)}  # a visibly wrong gradient
    assert not np.array_equal(volpipe.render(scene, ts, gradients=half).rgba, want.rgba)
    with pytest.raises(ValueError, match=r"gradients\['g'\]: got shape \(3, 2\), expected \(3, 9, 8, 10\)"):
        volpipe.render(scene, ts, gradients={"g": np.zeros((3, 2))})


@pytest.mark.parametrize("shading, match", [
    ({"model": "gouraud"}, r"shading.model"),
    ({"ambient": -1}, r"shading.ambient"),
    ({"shininess": 0}, r"shading.shininess"),
    ({"light": "sun"}, r"shading.light"),
    ({"light": {"direction": [0, 0, 0]}}, r"shading.light.direction"),
    ({"light": {"direction": [1, 0]}}, r"shading.light"),
    ({"specular_colour": 1}, r"shading: unknown key"),
])
def test_bad_scene_shading(shading, match):
    from volpipe.scene import SceneError
    with pytest.raises(SceneError, match=match):
        _composite_scene(shading, TRANSFER_2)
