"""The VTK render (volpipe.peers.vtkrender): what VTK receives, and apples-to-apples checks against
closed forms and volpipe's own renderer (VTK EGL renders at <= 64x64, 16^3 volumes)."""
from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("pyvista")

import volpipe
from volpipe import Grid, Scene, Timestep, Volume
from volpipe.peers.vtkrender import build_vtk_scene, vtk_render, vtk_project
from volpipe.render.transfer import LUT_SIZE

# VTK writes 8 bits per channel into its framebuffer; readback is a multiple of 1/255.
Q = 1.0 / 255.0


def _timestep(grid: Grid, **fields) -> Timestep:
    return Timestep({k: Volume(np.broadcast_to(v, grid.shape).astype(np.float32), grid, name=k)
                     for k, v in fields.items()})


def _scene(camera: dict, *, size=(64, 64), render=None, transfer=None, fields=("f",)) -> Scene:
    return Scene.from_dict({
        "fields": list(fields), "camera": camera,
        "image": {"width": size[0], "height": size[1]},
        "render": {"step": 0.5, **(render or {})},
        "transfer": transfer or {"f": {"range": [0, 1], "color": [1.0, 0.5, 0.25],
                                       "opacity": [[0, 0.1], [1, 0.1]]}}})


def exact_chords(camera, grid: Grid, width: int, height: int) -> np.ndarray:
    """Chord length of every pixel-centre ray through the grid's box (slab method in
    float64; axis-parallel rays inside/outside a slab handled explicitly)."""
    o, d = camera.rays(width, height)
    o, d = o[:, :, 0], d[:, :, 0]
    b = np.asarray(grid.bounds).reshape(3, 2)
    t0 = np.zeros(o.shape[:2])
    t1 = np.full(o.shape[:2], np.inf)
    for ax in range(3):
        lo, hi = b[ax]
        par = d[..., ax] == 0
        with np.errstate(divide="ignore", invalid="ignore"):
            ta = (lo - o[..., ax]) / d[..., ax]
            tb = (hi - o[..., ax]) / d[..., ax]
        near = np.where(par, -np.inf, np.minimum(ta, tb))
        far = np.where(par, np.inf, np.maximum(ta, tb))
        outside = par & ((o[..., ax] < lo) | (o[..., ax] > hi))
        far = np.where(outside, -np.inf, far)
        t0 = np.maximum(t0, near)
        t1 = np.minimum(t1, far)
    return np.maximum(t1 - t0, 0.0)


def _dilate(mask: np.ndarray) -> np.ndarray:
    out = mask.copy()
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            out |= np.roll(np.roll(mask, dy, 0), dx, 1)
    return out


GRID = Grid((16, 12, 10), (-3.0, 1.0, 2.0), (1.0, 1.5, 2.0))  # anisotropic, off-origin
CAMERAS = {
    "ortho-oblique": {"projection": "orthographic", "azimuth": 35, "elevation": 25, "distance": 3},
    "persp-oblique": {"projection": "perspective", "azimuth": -50, "elevation": 15, "distance": 2.5,
                      "view_angle": 40},
    "ortho-axis": {"projection": "orthographic", "position": [4.5, 9.25, 60.0],
                   "focal_point": [4.5, 9.25, 11.0], "parallel_scale": 13.0},
    "persp-axis": {"projection": "perspective", "position": [4.5, 9.25, 60.0],
                   "focal_point": [4.5, 9.25, 11.0], "view_angle": 30},
}


# ------------------------------------------------------------ what VTK received

def test_vtk_receives_volpipe_luts_unit_and_sample_distance():
    transfer = {"f": {"range": [-1.0, 3.0], "colormap": "magma", "opacity_unit": 2.5,
                      "opacity": [[-1.0, 0.0], [1.0, 0.6], [3.0, 0.2]],
                      "primitives": [{"type": "gaussian", "center": 2.0, "width": 0.3,
                                      "height": 0.3}]}}
    scene = _scene(CAMERAS["persp-oblique"], size=(40, 30), transfer=transfer,
                   render={"step": 0.3, "interpolation": "nearest", "jitter": True})
    ts = _timestep(GRID, f=np.float32(0.0))
    tf = scene.transfer_functions(GRID)["f"]
    lut = tf.bake(LUT_SIZE)
    ref = build_vtk_scene(scene, ts, mapper="gpu")
    try:
        prop, mapper = ref.properties["f"], ref.mappers["f"]
        pwf, ctf = prop.GetScalarOpacity(), prop.GetRGBTransferFunction()
        xs = tf.value_at(np.linspace(0, 1, LUT_SIZE))
        got_a = np.array([pwf.GetValue(x) for x in xs])
        got_c = np.array([ctf.GetColor(x) for x in xs])
        # Read back as opacities in [0, 1] (not 0..255 as pyvista's opacity= array would be).
        assert got_a == pytest.approx(lut[:, 3], abs=1e-12)
        # control point (1, 0.6) plus the Gaussian's tail there; 0.4 + 0.3 at its centre
        # (between LUT nodes: linear interpolation, within 1e-3 of the exact function)
        assert pwf.GetValue(1.0) == pytest.approx(0.6 + 0.3 * np.exp(-0.5 / 0.09), abs=1e-3)
        assert pwf.GetValue(2.0) == pytest.approx(0.7, abs=1e-3)
        assert got_c == pytest.approx(lut[:, :3], abs=1e-12)
        # Between nodes VTK interpolates linearly: within the LUT's own resolution of the
        # exact function.
        v = np.linspace(-1.5, 3.5, 997)
        assert np.array([pwf.GetValue(x) for x in v]) == pytest.approx(tf.opacity_of(v), abs=2e-3)
        assert prop.GetScalarOpacityUnitDistance() == pytest.approx(2.5)
        assert prop.GetInterpolationTypeAsString() == "Nearest Neighbor"
        assert not mapper.GetAutoAdjustSampleDistances()
        assert mapper.GetSampleDistance() == pytest.approx(0.3 * GRID.min_spacing, rel=1e-7)
        assert mapper.GetUseJittering()
        cam, vcam = ref.camera, ref.renderer.GetActiveCamera()
        assert vcam.GetPosition() == pytest.approx(cam.position)
        assert vcam.GetFocalPoint() == pytest.approx(cam.focal_point)
        assert vcam.GetViewAngle() == pytest.approx(40.0)
        assert not vcam.GetParallelProjection()
        assert ref.render_window.GetSize() == (40, 30)
    finally:
        ref.close()


def test_weight_and_log_scale_reach_vtk():
    transfer = {"f": {"range": [1e-2, 1e2], "scale": "log10", "weight": 2.0, "color": [1, 1, 1],
                      "opacity": [[1e-2, 0.0], [1e2, 0.5]]}}
    values = np.geomspace(1e-3, 1e3, GRID.n_points).reshape(GRID.shape).astype(np.float32)
    values.flat[:5] = [0.0, -1.0, np.nan, 1e-2, 1e2]
    ts = Timestep({"f": Volume(values, GRID, name="f")})
    scene = _scene(CAMERAS["ortho-oblique"], transfer=transfer)
    tf = scene.transfer_functions(GRID)["f"]
    ref = build_vtk_scene(scene, ts)
    try:
        pwf = ref.properties["f"].GetScalarOpacity()
        from vtkmodules.util.numpy_support import vtk_to_numpy
        scalars = vtk_to_numpy(ref.mappers["f"].GetInput().GetPointData().GetScalars())
        # log10 of the values; <= 0 at the bottom (-2); NaN one range below with opacity 0.
        assert scalars[5:] == pytest.approx(np.log10(values.reshape(-1)[5:]), rel=1e-6)
        assert list(scalars[:5]) == pytest.approx([-2.0, -2.0, -6.0, -2.0, 2.0], abs=1e-6)
        assert pwf.GetValue(-6.0) == 0.0
        # weight 2: the per-unit opacity a becomes 1 - (1 - a)^2
        assert pwf.GetValue(2.0) == pytest.approx(1 - (1 - 0.5) ** 2)
        assert pwf.GetValue(0.0) == pytest.approx(1 - (1 - float(tf.opacity_of(1.0))) ** 2,
                                                  abs=1e-6)
        assert any("log10" in n for n in ref.notes) and any("non-finite" in n for n in ref.notes)
    finally:
        ref.close()


# ------------------------------------------------------------ same pixels

@pytest.mark.parametrize("name", list(CAMERAS))
def test_bounding_box_corners_project_to_the_same_pixels(name):
    scene = _scene(CAMERAS[name], size=(64, 48))
    ref = build_vtk_scene(scene, _timestep(GRID, f=np.float32(0.5)))
    try:
        b = GRID.bounds
        corners = np.array([[x, y, z] for x in b[0:2] for y in b[2:4] for z in b[4:6]])
        ours = ref.camera.project(corners, 64, 48)
        theirs = vtk_project(ref, corners)
        assert np.all(np.isfinite(ours))
        assert np.abs(ours - theirs).max() <= 1e-6  # far inside the 1-pixel requirement
    finally:
        ref.close()


@pytest.mark.parametrize("name", list(CAMERAS))
@pytest.mark.parametrize("mapper", ["gpu", "fixed_point"])
def test_silhouette_is_the_same_in_both_renderers(name, mapper):
    scene = _scene(CAMERAS[name], size=(64, 48), render={"step": 0.25})
    ts = _timestep(GRID, f=np.float32(0.5))
    cam = scene.camera_for(GRID)
    chord = exact_chords(cam, GRID, 64, 48)
    hit, miss = chord > 0.5, chord == 0
    vtk_alpha = vtk_render(scene, ts, mapper=mapper, repeats=1).rgba[..., 3]
    ours = volpipe.render(scene, ts).rgba[..., 3]
    assert hit.sum() > 200 and miss.sum() > 200
    assert np.all(vtk_alpha[hit] > 0)
    if mapper == "gpu":
        assert np.all(vtk_alpha[miss] == 0)
    else:
        # The fixed-point mapper draws its ray-cast image as a filtered texture: coverage
        # bleeds into the pixels next to the silhouette, never farther.
        assert np.all(vtk_alpha[miss & ~_dilate(chord > 0)] == 0)
        assert np.all(vtk_alpha[miss] < 0.5)
    # volpipe: exactly the pixels whose ray meets the box
    assert np.all(ours[hit] > 0), "volpipe misses pixels whose ray crosses the box"
    assert np.all(ours[miss] == 0), (f"volpipe draws {(ours[miss] != 0).sum()} pixels whose ray "
                                     "misses the box")


# ------------------------------------------------------------ same transmittance

@pytest.mark.parametrize("mapper", ["gpu", "fixed_point", "smart"])
@pytest.mark.parametrize("step", [0.3, 0.5, 1.0])
def test_constant_field_gives_the_closed_form_transmittance(mapper, step):
    # Along the z axis every ray in the box crosses L = 18 (z extent); unit 1.5.
    a, unit = 0.1, 1.5
    transfer = {"f": {"range": [0, 1], "color": [1, 1, 1], "opacity": [[0, a], [1, a]],
                      "opacity_unit": unit}}
    scene = _scene(CAMERAS["ortho-axis"], size=(48, 48), render={"step": step},
                   transfer=transfer)
    ts = _timestep(GRID, f=np.float32(0.5))
    chord = exact_chords(scene.camera_for(GRID), GRID, 48, 48)
    inside = chord > 0
    assert np.allclose(chord[inside], 18.0)
    exact = 1 - (1 - a) ** (18.0 / unit)
    ours = volpipe.render(scene.with_overrides({"render.precision": "float64"}), ts).rgba[..., 3]
    assert ours[inside] == pytest.approx(exact, abs=1e-5)
    if mapper == "fixed_point":
        inside &= ~_dilate(~inside)  # leave out the filtered-texture rim
    got = vtk_render(scene, ts, mapper=mapper, repeats=1).rgba[..., 3][inside]
    # VTK: 8-bit readback, and its ray may take one sample more or fewer than the chord
    # holds (it does not integrate the last partial step at its length).
    ds = step * GRID.min_spacing
    lo = 1 - (1 - a) ** ((18.0 - ds) / unit) - Q
    hi = 1 - (1 - a) ** ((18.0 + ds) / unit) + Q
    assert np.all((got >= lo) & (got <= hi)), (got.min(), got.max(), lo, hi, exact)


@pytest.mark.parametrize("mapper", ["gpu", "fixed_point"])
def test_oblique_transmittance_agrees_per_pixel(mapper):
    a = 0.08
    transfer = {"f": {"range": [0, 1], "color": [1, 1, 1], "opacity": [[0, a], [1, a]]}}
    scene = _scene(CAMERAS["persp-oblique"], size=(64, 48), render={"step": 0.25},
                   transfer=transfer)
    ts = _timestep(GRID, f=np.float32(0.5))
    chord = exact_chords(scene.camera_for(GRID), GRID, 64, 48)
    unit = GRID.min_spacing
    ours = volpipe.render(scene.with_overrides({"render.precision": "float64"}), ts).rgba[..., 3]
    core = chord > 1.0
    if mapper == "fixed_point":
        core &= ~_dilate(~core)  # the filtered-texture rim (see the silhouette test)
    assert ours[core] == pytest.approx(1 - (1 - a) ** (chord[core] / unit), abs=1e-5)
    got = vtk_render(scene, ts, mapper=mapper, repeats=1).rgba[..., 3]
    ds = 0.25 * unit
    cmin = cmax = chord
    if mapper == "fixed_point":  # filtered texture: a pixel mixes its neighbours' rays
        nb = [np.roll(np.roll(chord, i, 0), j, 1) for i in (-1, 0, 1) for j in (-1, 0, 1)]
        cmin, cmax = np.min(nb, axis=0), np.max(nb, axis=0)
    lo = 1 - (1 - a) ** (np.maximum(cmin - ds, 0) / unit) - Q
    hi = 1 - (1 - a) ** ((cmax + ds) / unit) + Q
    assert np.all((got[core] >= lo[core]) & (got[core] <= hi[core]))
    # mean difference: GPU within 8-bit rounding; fixed point's half-pixel-shifted,
    # filtered image adds a bias (measured 2.3/255 here)
    assert np.abs(got[core] - ours[core]).mean() < (2 * Q if mapper == "gpu" else 3 * Q)


# ------------------------------------------------------------ same colours

@pytest.mark.parametrize("mapper", ["gpu", "fixed_point"])
def test_the_same_colour_ramp_appears_identical(mapper):
    # f = x over [0, 32]: opaque at the first sample, so each column shows the colormap
    # at its world x; viewed straight down z, one world unit per two pixels.
    grid = Grid((33, 9, 5), (0, 0, 0), (1, 1, 1))
    x = np.arange(33, dtype=np.float32) / 32
    ts = _timestep(grid, f=x[None, None, :])
    transfer = {"f": {"range": [0, 1], "colormap": "viridis", "opacity": [[0, 1], [1, 1]]}}
    camera = {"projection": "orthographic", "position": [16, 4, 50], "focal_point": [16, 4, 2],
              "parallel_scale": 4.0}
    scene = _scene(camera, size=(64, 16), transfer=transfer)
    tf = scene.transfer_functions(grid)["f"]
    # fixed point: leave out the rim its filtered texture blends with the background
    rows, cols = (slice(1, 15), slice(1, 63)) if mapper == "fixed_point" else (slice(0, 16),
                                                                               slice(0, 64))
    xcol = ((np.arange(64) + 0.5) / 2 / 32)[cols]  # world x of each column / 32
    truth = tf.color_at(xcol)  # the LUT at each column's x
    vtk_rgb = vtk_render(scene, ts, mapper=mapper, repeats=1).rgba[rows, cols, :3]
    ours = volpipe.render(scene, ts).rgba[rows, cols, :3]
    assert ours == pytest.approx(np.broadcast_to(truth, ours.shape), abs=1e-5)
    from volpipe.metrics import compare
    m = compare(ours, vtk_rgb)
    if mapper == "gpu":
        assert np.abs(vtk_rgb - truth).max() <= Q  # 8-bit rounding only
        assert m["delta_e2000_max"] < 0.6
    else:
        # filtered texture: each pixel lies between the colours half a pixel either side
        left, right = tf.color_at(xcol - 1 / 128), tf.color_at(xcol + 1 / 128)
        lo, hi = np.minimum(left, right) - Q, np.maximum(left, right) + Q
        assert np.all((vtk_rgb >= lo) & (vtk_rgb <= hi))
        assert m["delta_e2000_mean"] < 2.0


# ------------------------------------------------------------ several fields

def test_two_fields_same_transmittance_different_colour_rule():
    grid = Grid((16, 16, 11), (0, 0, 0), (1, 1, 1))
    ts = _timestep(grid, f=np.float32(0.5), g=np.float32(0.5))
    transfer = {"f": {"range": [0, 1], "color": [1, 0, 0], "opacity": [[0, 0.1], [1, 0.1]]},
                "g": {"range": [0, 1], "color": [0, 0, 1], "opacity": [[0, 0.2], [1, 0.2]]}}
    camera = {"projection": "orthographic", "position": [7.5, 7.5, 40], "focal_point": [7.5, 7.5, 5],
              "parallel_scale": 10.0}
    scene = _scene(camera, size=(32, 32), transfer=transfer, fields=("f", "g"),
                   render={"step": 1.0, "precision": "float64", "early_termination": 1.0})
    res = vtk_render(scene, ts, repeats=1)
    assert res.metadata["volumes"] == 2 and any("separate" in n for n in res.metadata["notes"])
    px_vtk = res.rgba[16, 16]
    px_ours = volpipe.render(scene, ts).rgba[16, 16]
    af, ag = 1 - 0.9 ** 10, 1 - 0.8 ** 10
    total = 1 - (0.9 * 0.8) ** 10
    assert px_ours[3] == pytest.approx(total, abs=1e-6)
    assert px_vtk[3] == pytest.approx(total, abs=2 * Q)
    # volpipe: one medium, colour weighted by extinction.
    sf, sg = -np.log(0.9), -np.log(0.8)
    assert px_ours[:3] == pytest.approx(total * np.array([sf, 0, sg]) / (sf + sg), abs=1e-6)
    # VTK: one whole volume over the other (either order).
    f_over_g = np.array([af, 0, (1 - af) * ag])
    g_over_f = np.array([(1 - ag) * af, 0, ag])
    err = min(np.abs(px_vtk[:3] - f_over_g).max(), np.abs(px_vtk[:3] - g_over_f).max())
    assert err <= 2 * Q


# ------------------------------------------------------------ timing, errors, CLI

def test_timings_are_reported():
    res = vtk_render(_scene(CAMERAS["ortho-oblique"], size=(32, 32)),
                           _timestep(GRID, f=np.float32(0.5)), repeats=3)
    meta = res.metadata
    assert len(meta["render_ms"]) == 3 and all(t > 0 for t in meta["render_ms"])
    assert meta["render_ms_median"] == pytest.approx(float(np.median(meta["render_ms"])))
    assert meta["mapper_class"] == "vtkOpenGLGPUVolumeRayCastMapper"
    assert meta["sample_distance"] == pytest.approx(0.5)
    json.dumps(meta, allow_nan=False)


def test_what_vtk_cannot_do_is_refused():
    ts = _timestep(GRID, f=np.float32(0.5), g=np.float32(0.2))
    scene = _scene(CAMERAS["ortho-oblique"], render={"mode": "average"})
    with pytest.raises(ValueError, match="'average' is not available in VTK's fixed_point"):
        build_vtk_scene(scene, ts, mapper="fixed_point")
    with pytest.raises(ValueError, match="mapper: got 'cuda'"):
        build_vtk_scene(scene, ts, mapper="cuda")
    other = _scene(CAMERAS["ortho-oblique"], fields=("f", "g"),
                   transfer={"f": {"range": [0, 1], "color_field": "g"}})
    with pytest.raises(ValueError, match="transfer.f.color_field"):
        build_vtk_scene(other, ts)
    with pytest.raises(ValueError, match="repeats"):
        vtk_render(scene, ts, repeats=0)
    flat = Grid((16, 16, 1))
    with pytest.raises(ValueError, match="at least 2 points"):
        build_vtk_scene(scene, Timestep({"f": Volume(np.zeros(flat.shape), flat, name="f")}))


def test_cli_writes_png_exr_and_json(tmp_path, capsys):
    import yaml

    from volpipe.cli import main
    from volpipe.io import write_vti
    from volpipe.metrics import load_image

    grid = Grid((16, 16, 16), (0, 0, 0), (1, 1, 1))
    z, y, x = np.mgrid[0:16, 0:16, 0:16]
    f = np.exp(-((x - 7.5) ** 2 + (y - 7.5) ** 2 + (z - 7.5) ** 2) / 20).astype(np.float32)
    vti = write_vti(Timestep({"f": Volume(f, grid, name="f")}), tmp_path / "blob.vti")
    scene = {"fields": ["f"], "image": {"width": 32, "height": 32, "background": [0.2, 0.2, 0.2]},
             "camera": {"azimuth": 20, "elevation": 10},
             "transfer": {"f": {"range": [0, 1], "colormap": "viridis"}}}
    sp = tmp_path / "scene.yaml"
    sp.write_text(yaml.safe_dump(scene))
    out = tmp_path / "out" / "ref.png"
    assert main(["reference", str(sp), str(vti), "--out", str(out), "--exr", "--repeats", "2",
                 "--mapper", "fixed_point"]) == 0
    meta = json.loads(out.with_suffix(".json").read_text())
    assert meta["mapper"] == "fixed_point" and len(meta["render_ms"]) == 2
    png, space = load_image(out)
    exr, lin = load_image(out.with_suffix(".exr"))
    assert space == "srgb" and lin == "linear" and png.shape[:2] == exr.shape[:2] == (32, 32)
    # The PNG is the EXR over the scene background: the metrics see the same picture.
    from volpipe.metrics import compare
    m = compare(out, out.with_suffix(".exr"), background=(0.2, 0.2, 0.2))
    assert m["delta_e2000_max"] < 1.0  # the PNG's 8-bit sRGB rounding
    assert exr[..., 3].max() > 0.1  # something was drawn
    assert main(["reference", str(sp), str(vti), "--out", str(tmp_path / "x.jpg")]) == 2
    assert "expected a .png" in capsys.readouterr().err


def test_shading_parameters_reach_vtk():
    from volpipe.render.shading import Shading

    class ShadedScene(Scene):
        shading = Shading(ambient=0.2, diffuse=0.6, specular=0.3, shininess=20.0)

    base = _scene(CAMERAS["persp-oblique"], size=(32, 32))
    scene = ShadedScene(base.to_dict())
    z = np.linspace(0, 1, GRID.shape[0], dtype=np.float32)[:, None, None]
    ts = _timestep(GRID, f=z)
    ref = build_vtk_scene(scene, ts)
    try:
        prop = ref.properties["f"]
        assert prop.GetShade() == 1
        assert (prop.GetAmbient(), prop.GetDiffuse(), prop.GetSpecular(),
                prop.GetSpecularPower()) == pytest.approx((0.2, 0.6, 0.3, 20.0))
        lights = ref.renderer.GetLights()
        assert lights.GetNumberOfItems() == 1
        assert lights.GetItemAsObject(0).LightTypeIsHeadlight()
        ref.render()
        assert ref.read_rgba()[..., 3].max() > 0
    finally:
        ref.close()
    plain = build_vtk_scene(base, ts)
    try:
        assert plain.properties["f"].GetShade() == 0
    finally:
        plain.close()


@pytest.mark.parametrize("mapper", ["fixed_point", "gpu"])
def test_the_window_renders_as_a_pyvista_plotter_does(mapper):
    """The VTK render builds its window from vtkmodules alone; the same volumes, light and
    camera in ``pyvista.Plotter(off_screen=True, lighting="none")`` (what it used before)
    give the same pixels, shaded and unshaded."""
    import pyvista as pv
    from volpipe.render.shading import Shading

    class ShadedScene(Scene):
        shading = Shading(ambient=0.2, diffuse=0.6, specular=0.3, shininess=20.0)

    z = np.linspace(0, 1, GRID.shape[0], dtype=np.float32)[:, None, None]
    ts = _timestep(GRID, f=z * np.float32(0.8) + np.float32(0.1))
    base = _scene(CAMERAS["persp-oblique"], size=(40, 32),
                  transfer={"f": {"range": [0, 1], "colormap": "viridis",
                                  "opacity": [[0, 0.0], [1, 0.6]]}})
    for scene in (base, ShadedScene(base.to_dict())):
        vs = build_vtk_scene(scene, ts, mapper=mapper)
        pl = pv.Plotter(off_screen=True, window_size=(40, 32), lighting="none")
        try:
            vs.render()
            ours = vs.read_rgba()
            pl.render_window.SetMultiSamples(0)
            pl.render_window.SetAlphaBitPlanes(1)
            pl.set_background((0.0, 0.0, 0.0))
            pl.renderer.SetBackgroundAlpha(0.0)
            lights = vs.renderer.GetLights()
            for i in range(lights.GetNumberOfItems()):
                pl.renderer.AddLight(lights.GetItemAsObject(i))
            for vol in vs.volumes:
                vs.renderer.RemoveVolume(vol)
                pl.renderer.AddVolume(vol)
            pl.renderer.GetActiveCamera().DeepCopy(vs.renderer.GetActiveCamera())
            pl.renderer.ResetCameraClippingRange()
            pl.render_window.Render()
            theirs = VtkSceneLike(pl, vs).read_rgba()
        finally:
            pl.close()
            vs.close()
        assert ours[..., 3].max() > 0.1
        np.testing.assert_array_equal(ours, theirs)


def VtkSceneLike(pl, vs):
    """A VtkScene reading the plotter's window (same read-back code)."""
    from volpipe.peers.vtkrender import VtkScene
    return VtkScene(pl.render_window, pl.renderer, [], {}, {}, vs.camera, vs.width, vs.height,
                    vs.supersample, [])
