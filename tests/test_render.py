"""Truth tests of the ray caster: closed forms, NumPy references, invariants."""
from __future__ import annotations

import math

import numpy as np
import pytest

import naive
import volpipe
from volpipe import Grid, Scene, Timestep, Volume
from volpipe.render.camera import Camera
from volpipe.render.kernels import sampling as K

# A box with anisotropic spacing and an origin off zero: min spacing 0.8.
GRID = Grid((13, 10, 15), (0.5, -1.0, 2.0), (1.0, 1.3, 0.8))
LO = np.asarray(GRID.origin)
HI = LO + (np.asarray(GRID.dims) - 1) * np.asarray(GRID.spacing)


def scene(**kw) -> Scene:
    d = {"fields": ["f"], "image": {"width": 12, "height": 10},
         "render": {"precision": "float64", "early_termination": 1.0},
         "transfer": {"f": {"range": [0.0, 1.0], "colormap": "viridis"}},
         "camera": {"azimuth": 30, "elevation": 20, "distance": 2.5}}
    for key, val in kw.items():
        sec, _, sub = key.partition("__")
        if sub:
            d.setdefault(sec, {})[sub] = val
        else:
            d[sec] = val
    return Scene.from_dict(d)


def const_ts(value=0.5, grid=GRID):
    return Timestep({"f": Volume(np.full(grid.shape, value, np.float32), grid, name="f")})


def chord_lengths(cam: Camera, w, h):
    """Exact chord length of every pixel's ray in the box, computed independently
    (clip the ray's parameter interval by each pair of planes, vectorised)."""
    o, d = cam.rays(w, h)
    o, d = o[:, :, 0], d[:, :, 0]
    t0 = np.zeros(o.shape[:2])
    t1 = np.full(o.shape[:2], np.inf)
    for a in range(3):
        with np.errstate(divide="ignore", invalid="ignore"):
            ta = (LO[a] - o[..., a]) / d[..., a]
            tb = (HI[a] - o[..., a]) / d[..., a]
        par = d[..., a] == 0
        inside = (o[..., a] >= LO[a]) & (o[..., a] <= HI[a])
        near = np.where(par, np.where(inside, -np.inf, np.inf), np.minimum(ta, tb))
        far = np.where(par, np.where(inside, np.inf, -np.inf), np.maximum(ta, tb))
        t0, t1 = np.maximum(t0, near), np.minimum(t1, far)
    return np.maximum(t1 - t0, 0.0)


VIEWS = [(30.0, 20.0), (-70.0, 45.0), (135.0, -30.0), (200.0, 60.0)]
STEPS = [0.01, 0.13, 0.5, 1.0, 3.7, 10.0]


@pytest.mark.parametrize("precision,tol", [("float64", 1e-5), ("float32", 1e-4)])
@pytest.mark.parametrize("projection", ["orthographic", "perspective"])
def test_constant_box_closed_form(precision, tol, projection):
    a, unit, color = 0.3, 1.7, np.array([0.2, 0.5, 0.9])
    ts = const_ts(0.5)
    worst = 0.0
    for az, el in VIEWS:
        for step in STEPS:
            s = scene(image={"width": 16, "height": 14},
                      render={"precision": precision, "early_termination": 1.0, "step": step},
                      transfer={"f": {"range": [0, 1], "color": color.tolist(),
                                      "opacity": [[0, a], [1, a]], "opacity_unit": unit}},
                      camera={"projection": projection, "azimuth": az, "elevation": el,
                              "distance": 2.2})
            res = volpipe.render(s, ts)
            L = chord_lengths(res.camera, 16, 14)
            A = 1.0 - (1.0 - a) ** (L / unit)
            expect = np.concatenate([color * A[..., None], A[..., None]], axis=-1)
            assert (L > 0).sum() > 40  # the box fills a good part of the image
            worst = max(worst, float(np.abs(res.rgba - expect).max()))
    assert worst < tol, worst


def test_camera_inside_volume_closed_form():
    a, unit = 0.2, 1.0
    ts = const_ts(0.5)
    inside = (np.asarray(GRID.center) + [1.0, 0.5, -0.3]).tolist()
    for step in (0.05, 0.7, 4.0):
        s = scene(render={"precision": "float64", "early_termination": 1.0, "step": step},
                  transfer={"f": {"range": [0, 1], "color": [1, 1, 1], "opacity": [[0, a], [1, a]],
                                  "opacity_unit": unit}},
                  camera={"position": inside, "view_angle": 100.0})
        res = volpipe.render(s, ts)
        L = chord_lengths(res.camera, 12, 10)
        assert np.all(L > 0)
        np.testing.assert_allclose(res.rgba[..., 3], 1 - (1 - a) ** (L / unit), atol=1e-6)


@pytest.mark.parametrize("o,d,expect", [
    ((3.5, -2.0, 7.0), (0, 1, 0), (1.0, 12.7)),                        # axis-parallel
    ((0.5, 5.0, 10.0), (0, 0, 1), (0.0, 13.2 - 10.0)),                 # on a face, along it
    ((0.5, -1.0, 0.0), (0, 0, 1), (2.0, 13.2)),                        # along an edge
    ((12.5 + 1e-9, 0.0, 0.0), (0, 0, 1), None),                        # just outside a face
    ((-0.5, -2.0, 1.0), (1 / math.sqrt(3),) * 3, (math.sqrt(3), 12.2 * math.sqrt(3))),  # via a corner
    ((-0.5, -2.0, 3.0), (1 / math.sqrt(3), 1 / math.sqrt(3), -1 / math.sqrt(3)),
     (math.sqrt(3), math.sqrt(3))),                                   # grazes a corner
    ((5.0, 5.0, 5.0), (1, 0, 0), (0.0, 7.5)),                          # camera inside
    ((20.0, 5.0, 5.0), (1, 0, 0), None),                               # box behind the ray
])
def test_ray_box_chord(o, d, expect):
    lo, hi = LO.astype(np.float64), HI.astype(np.float64)
    t0, t1 = K.chord(*map(float, o), *map(float, d), lo, hi)
    ref = naive.chord(np.array(o, float), np.array(d, float), lo, hi)
    if expect is None:
        assert not t1 > t0 and ref is None
    elif expect[0] == expect[1]:  # a single point: no chord, no NaN
        assert t1 - t0 < 1e-12 and np.isfinite(t0)
    else:
        assert t0 == pytest.approx(expect[0], abs=1e-12) and t1 == pytest.approx(expect[1], abs=1e-12)
        assert ref == pytest.approx(expect, abs=1e-12)


def random_ts(seed=1):
    rng = np.random.default_rng(seed)
    return Timestep({n: Volume(rng.random(GRID.shape), GRID, name=n) for n in ("a", "b")})


@pytest.mark.parametrize("interp", ["trilinear", "nearest"])
@pytest.mark.parametrize("mode", ["composite", "mip", "minip", "average", "isosurface"])
def test_kernel_matches_naive(mode, interp):
    ts = random_ts()
    s = scene(fields=["a", "b"],
              transfer={"a": {"range": [0.1, 0.9], "colormap": "magma",
                              "opacity": [[0.1, 0.0], [0.5, 0.8], [0.9, 0.2]]}},
              render={"precision": "float64", "mode": mode, "interpolation": interp,
                      "step": 0.37, "isovalue": 0.5, "early_termination": 0.95})
    res = volpipe.render(s, ts)
    ref, dep = naive.render_naive(s, ts)
    np.testing.assert_allclose(res.rgba, ref, atol=1e-6)
    assert np.array_equal(np.isfinite(res.depth), np.isfinite(dep))
    fin = np.isfinite(dep)
    assert fin.sum() > 20
    np.testing.assert_allclose(res.depth[fin], dep[fin], rtol=1e-6, atol=1e-6)
    assert res.stats["samples"] > 0 and res.stats["rays"] == 120


def test_kernel_matches_naive_mixing_jitter_supersample_log():
    """Two channels (extinction mixing), colour from another field, log10 scale, jitter, 2x2."""
    ts = random_ts(2)
    s = scene(fields=["a", "b"], image={"width": 7, "height": 6, "supersample": 2},
              transfer={"a": {"range": [0.05, 1.0], "scale": "log10", "colormap": "viridis",
                              "primitives": [{"type": "gaussian", "center": 0.3, "width": 0.2,
                                              "height": 0.7}], "color_field": "b"},
                        "b": {"range": [0.0, 1.0], "color": [0.9, 0.4, 0.1], "weight": 0.5,
                              "opacity": [[0.0, 0.0], [1.0, 0.6]]}},
              render={"precision": "float64", "step": 0.61, "jitter": True, "seed": 7,
                      "early_termination": 1.0})
    res = volpipe.render(s, ts)
    ref, dep = naive.render_naive(s, ts)
    np.testing.assert_allclose(res.rgba, ref, atol=1e-6)


def test_front_to_back_equals_back_to_front():
    ts = random_ts(3)
    s = scene(fields=["a"], transfer={"a": {"range": [0, 1], "colormap": "plasma",
                                            "opacity": [[0, 0.1], [1, 0.9]]}},
              render={"precision": "float64", "step": 0.8, "early_termination": 1.0})
    res = volpipe.render(s, ts)
    back, _ = naive.render_naive(s, ts, order="back")
    assert back[..., 3].max() > 0.5
    np.testing.assert_allclose(res.rgba, back, atol=1e-6)


def test_mip_analytic_maximum():
    """f = g(x, y) − |z − zc| with g linear and zc a grid plane is reproduced exactly by
    trilinear interpolation; the maximum along a ray parallel to z is g(x, y) at z = zc.
    Alpha of a 0→1 opacity ramp over [lo, hi] reads the value back exactly."""
    g = Grid((9, 8, 11), (0.0, 0.0, 0.0), (1.0, 1.0, 1.0))
    z, y, x = np.meshgrid(np.arange(11.0), np.arange(8.0), np.arange(9.0), indexing="ij")
    f = 0.05 * x + 0.03 * y - 0.02 * np.abs(z - 4.0) + 0.3
    ts = Timestep({"f": Volume(f, g, name="f")})
    s = scene(image={"width": 9, "height": 9},
              camera={"projection": "orthographic", "position": [4.0, 3.5, 30.0],
                      "focal_point": [4.0, 3.5, 5.0], "parallel_scale": 3.5},
              transfer={"f": {"range": [0.0, 1.0], "color": [1, 1, 1],
                              "opacity": [[0.0, 0.0], [1.0, 1.0]]}},
              render={"mode": "mip", "step": 0.25, "precision": "float64"})
    res = volpipe.render(s, ts)
    o, _ = res.camera.rays(9, 9)
    px, py = o[:, :, 0, 0], o[:, :, 0, 1]
    inside = (px >= 0) & (px <= 8) & (py >= 0) & (py <= 7)
    expect = 0.05 * px + 0.03 * py + 0.3
    np.testing.assert_allclose(res.rgba[..., 3][inside], expect[inside], atol=1e-6)
    np.testing.assert_allclose(res.depth[inside], 30.0 - 4.0, atol=1e-6)
    assert np.all(res.rgba[..., 3][~inside] == 0)
    # oblique rays of a linear field: the max lies at the chord's end, within one step
    s2 = s.with_overrides({"camera.position": [20.0, 13.0, 25.0], "render.step": 0.05,
                           "camera.projection": "perspective"})
    f2 = 0.04 * x + 0.03 * y + 0.02 * z
    res2 = volpipe.render(s2, Timestep({"f": Volume(f2, g, name="f")}))
    oo, dd = res2.camera.rays(9, 9)
    gl = np.array([0.04, 0.03, 0.02])
    for i in range(9):
        for j in range(9):
            c = naive.chord(oo[i, j, 0], dd[i, j, 0], np.zeros(3), np.array([8.0, 7.0, 10.0]))
            if c is None:
                continue
            ends = [gl @ (oo[i, j, 0] + t * dd[i, j, 0]) for t in c]
            bound = abs(gl @ dd[i, j, 0]) * 0.05 + 1e-6
            assert abs(res2.rgba[i, j, 3] - max(ends)) <= bound


def smooth_ts(n=20):
    g = Grid((n, n, n), (0, 0, 0), (1.0, 1.0, 1.0))
    z, y, x = (np.mgrid[0:n, 0:n, 0:n] - (n - 1) / 2) / n
    return Timestep({"f": Volume(np.exp(-(x * x + y * y + z * z) * 10), g, name="f")}), g


def test_step_halving_converges_linearly():
    ts, _ = smooth_ts()
    base = scene(image={"width": 10, "height": 10},
                 transfer={"f": {"range": [0, 1], "colormap": "viridis",
                                 "opacity": [[0, 0], [1, 0.4]]}},
                 render={"precision": "float64", "early_termination": 1.0, "step": 1 / 64})
    ref = volpipe.render(base, ts).rgba
    errs = [float(np.abs(volpipe.render(base.with_overrides({"render.step": st}), ts).rgba - ref).mean())
            for st in (1.0, 0.5, 0.25, 0.125)]
    ratios = [errs[k] / errs[k + 1] for k in range(3)]
    assert all(1.6 < r < 2.5 for r in ratios), (errs, ratios)


def test_float32_agrees_with_float64():
    """Stated bound: 2e-5 per channel (step 0.5, 20^3 smooth field, all modes)."""
    ts, _ = smooth_ts()
    for mode in ("composite", "mip", "average", "isosurface"):
        s = scene(render={"precision": "float64", "mode": mode, "isovalue": 0.5},
                  transfer={"f": {"range": [0, 1], "colormap": "viridis",
                                  "opacity": [[0, 0], [1, 0.4]]}})
        r64 = volpipe.render(s, ts)
        r32 = volpipe.render(s.with_overrides({"render.precision": "float32"}), ts)
        assert np.abs(r64.rgba - r32.rgba).max() < 2e-5, mode


def test_jitter_deterministic_and_removes_rings():
    from scipy.ndimage import gaussian_filter
    n = 32
    g = Grid((n, n, n), (0, 0, 0), (1.0, 1.0, 1.0))
    z, y, x = np.mgrid[0:n, 0:n, 0:n] - (n - 1) / 2
    r = np.sqrt(x * x + y * y + z * z)
    ts = Timestep({"f": Volume(r, g, name="f")})
    # thin shells at radius 6 and 11 seen through a coarse step: wood-grain rings
    s = scene(image={"width": 96, "height": 96},
              camera={"azimuth": 35, "elevation": 25, "distance": 1.6},
              transfer={"f": {"range": [0, 16], "color": [1, 1, 1], "primitives": [
                  {"type": "tent", "center": 6.0, "width": 0.8, "height": 0.5},
                  {"type": "tent", "center": 11.0, "width": 0.8, "height": 0.5}]}},
              render={"precision": "float64", "step": 1.5, "early_termination": 1.0})
    ref = volpipe.render(s.with_overrides({"render.step": 0.02}), ts).rgba[..., 3]
    plain = volpipe.render(s, ts).rgba[..., 3]
    js = s.with_overrides({"render.jitter": True, "render.seed": 3})
    j1, j2 = volpipe.render(js, ts).rgba, volpipe.render(js, ts).rgba
    assert j1.tobytes() == j2.tobytes()
    j3 = volpipe.render(js.with_overrides({"render.seed": 4}), ts).rgba
    assert not np.array_equal(j1, j3)

    def structured(err):  # error energy surviving a blur: rings, not per-pixel noise
        return float(np.mean(gaussian_filter(err, 1.5) ** 2))
    e_plain, e_jit = structured(plain - ref), structured(j1[..., 3] - ref)
    assert e_plain > 1e-5  # the coarse step does make rings
    # measured: ratio 0.21 (the rest is the step's bias at the sharp shells, not rings)
    assert e_jit < 0.35 * e_plain, (e_plain, e_jit)


def test_kernel_rays_hit_projected_pixels():
    """The kernel's own rays (isosurface depth of the plane x = 5.3) land on points that
    Camera.project maps back to the pixel centres, in both projections."""
    g = Grid((12, 12, 12), (0, 0, 0), (1, 1, 1))
    x = np.broadcast_to(np.arange(12.0), g.shape)
    ts = Timestep({"f": Volume(x, g, name="f")})
    for proj in ("perspective", "orthographic"):
        s = scene(image={"width": 11, "height": 9},
                  camera={"projection": proj, "azimuth": -60, "elevation": 15, "distance": 2.0},
                  render={"mode": "isosurface", "isovalue": 5.3, "precision": "float64"})
        res = volpipe.render(s, ts)
        o, d = res.camera.rays(11, 9)
        hit = np.isfinite(res.depth)
        assert hit.sum() > 20
        p = o[:, :, 0] + res.depth[..., None] * d[:, :, 0]
        np.testing.assert_allclose(p[hit][:, 0], 5.3, atol=1e-5)
        rc = res.camera.project(p[hit], 11, 9)
        ii, jj = np.nonzero(hit)
        np.testing.assert_allclose(rc, np.stack([ii + 0.5, jj + 0.5], 1), atol=1e-4)


def test_early_termination_and_empty():
    ts = const_ts(0.5)
    s = scene(transfer={"f": {"range": [0, 1], "color": [1, 1, 1], "opacity": [[0, 0.9], [1, 0.9]]}},
              render={"early_termination": 0.9, "precision": "float64", "step": 0.1})
    full = volpipe.render(s.with_overrides({"render.early_termination": 1.0}), ts)
    et = volpipe.render(s, ts)
    def steps(r):  # samples taken or added in closed form (the constant field's cells)
        return r.stats["samples"] + r.stats["samples_closed_form"]
    assert steps(et) < 0.2 * steps(full)
    stop = full.rgba[..., 3] >= 0.9
    assert stop.sum() > 50
    a = et.rgba[..., 3]
    assert np.all(a[stop] >= 0.9 - 1e-6) and np.all(a[stop] < 0.99)  # one step (a=0.9/unit*0.08) past 0.9
    np.testing.assert_allclose(et.rgba[~stop], full.rgba[~stop], atol=1e-6)
    # a field outside the opacity ramp's support renders empty, not NaN
    zero = volpipe.render(s.with_overrides({"transfer.f.opacity": [[0, 0], [1, 0]]}), ts)
    assert np.all(zero.rgba == 0) and np.all(np.isinf(zero.depth))


def test_nonfinite_samples_are_empty():
    f = np.full(GRID.shape, 0.5, np.float32)
    f[:, :, 6:] = np.nan
    ts = Timestep({"f": Volume(f, GRID, name="f")})
    s = scene(render={"mode": "composite", "precision": "float64"})
    res = volpipe.render(s, ts)
    assert np.all(np.isfinite(res.rgba))
    for mode in ("mip", "minip", "average"):
        assert np.all(np.isfinite(volpipe.render(s.with_overrides({"render.mode": mode}), ts).rgba))


def test_render_input_errors():
    ts = const_ts()
    with pytest.raises(ValueError, match="fields"):
        volpipe.render(scene(fields=["g"], transfer={"g": {"range": [0, 1]}}), ts)
    flat = Grid((5, 5, 1))  # a single-point axis is a slab one spacing thick (api.thicken)
    assert volpipe.render(scene(), const_ts(grid=flat)).grid.dims == (5, 5, 2)
    with pytest.raises(TypeError, match="Scene"):
        volpipe.render({"fields": ["f"]}, ts)


@pytest.mark.parametrize("jitter", [False, True])
def test_empty_space_skipping_does_not_change_the_image(jitter):
    from volpipe.synth import generate
    ts = generate("yA31", 24095, resolution=40, fields=["v02", "v03"])
    s = Scene.from_dict({
        "fields": ["v02", "v03"], "image": {"width": 24, "height": 20},
        "camera": {"azimuth": 30, "elevation": 25, "distance": 2.0},
        "render": {"precision": "float64", "step": 0.5, "jitter": jitter, "macrocell": 4},
        "transfer": {"v02": {"range": [0, 1], "color": [0.1, 0.3, 0.85],
                             "opacity": [[0, 0], [0.1, 0], [0.5, 0.05], [1, 0.1]]},
                     "v03": {"range": [0, 1], "colormap": "copper",
                             "opacity": [[0, 0], [0.05, 0], [0.3, 0.4], [1, 0.8]]}}})
    on = volpipe.render(s, ts)
    off = volpipe.render(s.with_overrides({"render.empty_space_skipping": False}), ts)
    assert on.stats["samples_skipped"] > 0.3 * off.stats["samples"]
    assert (on.stats["samples"] + on.stats["samples_skipped"] + on.stats["samples_closed_form"]
            >= off.stats["samples"])
    assert off.stats["samples_skipped"] == 0 and off.stats["samples_closed_form"] == 0
    assert np.abs(on.rgba - off.rgba).max() <= 1e-6
    assert np.array_equal(np.isfinite(on.depth), np.isfinite(off.depth))


def _tev_extreme_scene(mode):
    return Scene.from_dict({
        "fields": ["tev"], "image": {"width": 24, "height": 20},
        "camera": {"azimuth": 30, "elevation": 25, "distance": 2.0},
        "render": {"precision": "float32", "step": 0.5, "mode": mode, "macrocell": 4},
        "transfer": {"tev": {"range": [0.02, 0.3], "colormap": "inferno",
                             "opacity": [[0.02, 0.2], [0.3, 1.0]]}}})


@pytest.mark.parametrize("mode", ["mip", "minip"])
def test_extreme_cell_skipping_does_not_change_mip_minip(mode):
    """Cells whose max (min) cannot beat the ray's extreme so far are jumped over: exact.
    The synthetic tev has plateaus (uniform cells, composited in closed form, tested
    below); a ripple of at most 1e-6 keeps every cell varying here, so skipping alone is
    tested, bit for bit."""
    from volpipe.synth import generate
    ts = generate("yA31", 24095, resolution=40, fields=["tev"])
    v = ts["tev"]
    ripple = np.random.default_rng(0).random(v.data.shape, dtype=np.float32) * np.float32(1e-6)
    ts = Timestep({"tev": Volume(v.data + ripple, v.grid, name="tev")})
    s = _tev_extreme_scene(mode)
    on = volpipe.render(s, ts)
    off = volpipe.render(s.with_overrides({"render.empty_space_skipping": False}), ts)
    assert on.stats["samples_skipped"] > 0.05 * off.stats["samples"]  # measured: 9% / 30%
    assert on.stats["samples_closed_form"] == 0
    assert on.stats["samples"] + on.stats["samples_skipped"] == off.stats["samples"]
    assert np.array_equal(on.rgba, off.rgba) and np.array_equal(on.depth, off.depth)


@pytest.mark.parametrize("mode", ["mip", "minip"])
def test_mip_minip_take_one_sample_per_uniform_box(mode):
    """On the synthetic tev's plateaus a uniform box's samples are its first one: the
    others differ from it by the rounding of a constant stencil alone, so the extreme is
    the one without skipping within that rounding. Its depth may move along a plateau
    (which of its equal samples rounds highest is chance): most pixels keep theirs, and
    tests/test_extremes.py pins a plateau's depth where the samples are exact."""
    from volpipe.synth import generate
    ts = generate("yA31", 24095, resolution=40, fields=["tev"])
    s = _tev_extreme_scene(mode)
    on = volpipe.render(s, ts)
    off = volpipe.render(s.with_overrides({"render.empty_space_skipping": False}), ts)
    st = on.stats
    assert st["samples_closed_form"] > 0.03 * off.stats["samples"]  # measured: 5.1% / 6.3%
    assert st["samples"] + st["samples_skipped"] + st["samples_closed_form"] == off.stats["samples"]
    assert np.abs(on.rgba - off.rgba).max() <= 1e-6
    assert np.array_equal(np.isfinite(on.depth), np.isfinite(off.depth))
    hit = np.isfinite(off.depth)
    assert hit.mean() > 0.5 and (on.depth[hit] == off.depth[hit]).mean() > 0.5


def test_skip_grids_are_reused_for_one_scene_and_rebuilt_for_another():
    """The composite skip grids are cached per interleaved array, transfer entries and LUT
    extinctions: a second render of a scene reuses them, and a changed opacity (same
    timestep) gets its own, the same as built afresh."""
    from volpipe.render import api
    from volpipe.synth import generate
    ts = generate("yA31", 24095, resolution=24, fields=["v02"])
    base = {"fields": ["v02"], "image": {"width": 16, "height": 12},
            "camera": {"azimuth": 30, "elevation": 25, "distance": 2.0},
            "render": {"step": 0.5, "macrocell": 4}}
    a = Scene.from_dict({**base, "transfer": {"v02": {
        "range": [0, 1], "colormap": "viridis", "opacity": [[0.0, 0.0], [0.5, 0.0], [1.0, 0.3]]}}})
    b = a.with_overrides({"transfer.v02.opacity": [[0.0, 0.0], [0.1, 0.2], [1.0, 0.3]]})
    pa = api.prepare(a, ts)
    assert api.prepare(a, ts).cells.empty is pa.cells.empty
    pb = api.prepare(b, ts)
    assert pb.cells.empty is not pa.cells.empty
    assert not np.array_equal(pb.cells.empty, pa.cells.empty)
    api._EMPTY_CACHE.clear()
    np.testing.assert_array_equal(api.prepare(b, ts).cells.empty, pb.cells.empty)
    np.testing.assert_array_equal(volpipe.render(b, ts).rgba, api.run_kernel(pb).rgba)
