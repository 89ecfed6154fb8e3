"""Numerical extremes of the ray caster (issue 8): every test asserts finite output within
bounds and, where one exists, the closed-form value.

Truth used throughout (docs/architecture.md): a constant field with opacity ``a`` per ``unit``
crossed over a chord of length ``L`` has opacity ``1 − (1 − a)^(L / unit)`` whatever the
step, and premultiplied colour ``c · alpha``. Chords are computed here independently
(float64 slab test); rays are placed exactly on grid points, faces, edges and corners by
choosing orthographic cameras whose pixel centres land there.

Everything renders images of at most a few hundred pixels so the module stays fast.
"""
from __future__ import annotations

import math
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import volpipe
from volpipe import Grid, Timestep, Volume
from volpipe.scene import load_schema

PRECISIONS = ("float64", "float32")
# Relative tolerance of the closed form per precision (the output image is float32, so
# float64 renders are only checked to a few float32 ulps).
RTOL = {"float64": 2e-6, "float32": 2e-5}
COLOR = (1.0, 0.5, 0.25)


# --------------------------------------------------------------------------- helpers
def _ts(data, *, spacing=(1.0, 1.0, 1.0), origin=(0.0, 0.0, 0.0), name="f") -> Timestep:
    data = np.asarray(data, dtype=np.float32)
    nz, ny, nx = data.shape
    grid = Grid((nx, ny, nz), origin=origin, spacing=spacing)
    return Timestep({name: Volume(data, grid, name=name)})


def _const(dims=(8, 8, 8), value=0.5, **kw) -> Timestep:
    nx, ny, nz = dims
    return _ts(np.full((nz, ny, nx), value, dtype=np.float32), **kw)


def _down_z(grid: Grid, *, x=None, y=None, ps=0.5, lift=100.0) -> dict:
    """Orthographic camera looking along −z, above (x, y) (default: the box centre)."""
    c = grid.center
    x = c[0] if x is None else x
    y = c[1] if y is None else y
    top = grid.bounds[5]
    return {"projection": "orthographic", "position": [x, y, top + lift],
            "focal_point": [x, y, c[2]], "view_up": [0.0, 1.0, 0.0], "parallel_scale": ps}


def _scene(grid: Grid, *, camera=None, a=0.1, rng=(0.0, 1.0), opacity=None, unit=None,
           step=0.5, precision="float64", width=1, height=1, et=1.0, mode="composite",
           scale="linear", interpolation="trilinear", supersample=1, jitter=False,
           color=COLOR, extra=None, render_extra=None, tf_extra=None) -> "volpipe.Scene":
    tf = {"range": list(rng), "scale": scale, "color": list(color),
          "opacity": opacity if opacity is not None else [[rng[0], a], [rng[1], a]]}
    if unit is not None:
        tf["opacity_unit"] = unit
    tf.update(tf_extra or {})
    # macrocells of 8: one cell over these small grids, so no skipping and no uniform cell
    # composited in closed form: every sample is taken, as the counts below expect (closed
    # forms have their own tests, tests/test_uniform_cells.py)
    render = {"mode": mode, "step": step, "precision": precision, "early_termination": et,
              "interpolation": interpolation, "jitter": jitter, "macrocell": 8}
    render.update(render_extra or {})
    d = {"fields": ["f"], "camera": camera or _down_z(grid),
         "image": {"width": width, "height": height, "supersample": supersample},
         "render": render, "transfer": {"f": tf}}
    d.update(extra or {})
    return volpipe.Scene.from_dict(d)


def _closed(a: float, length: float, unit: float = 1.0) -> float:
    """Opacity of a constant medium: 1 − (1 − a)^(L / unit), computed without cancellation."""
    if a >= 1.0:
        return 1.0 if length > 0 else 0.0
    return -math.expm1(length / unit * math.log1p(-a))


def _chord(o, d, lo, hi) -> float:
    """Length of the part t >= 0 of the ray o + t d (|d| = 1) inside the box [lo, hi]."""
    t0, t1 = 0.0, math.inf
    for k in range(3):
        if d[k] == 0.0:
            if not lo[k] <= o[k] <= hi[k]:
                return 0.0
            continue
        a, b = (lo[k] - o[k]) / d[k], (hi[k] - o[k]) / d[k]
        t0, t1 = max(t0, min(a, b)), min(t1, max(a, b))
    return max(0.0, t1 - t0)


def _box(grid: Grid):
    b = grid.bounds
    return np.array(b[0::2]), np.array(b[1::2])


def _ortho_rays(cam, width: int, height: int):
    """Ray origins (h, w, 3) and the direction of an orthographic camera (VTK's model)."""
    aspect = width / height
    j = (np.arange(width) + 0.5) * 2.0 / width - 1.0
    i = 1.0 - (np.arange(height) + 0.5) * 2.0 / height
    uu, vv = np.meshgrid(j * aspect, i)
    o = (np.asarray(cam.position)[None, None, :]
         + cam.parallel_scale * (uu[..., None] * cam.right + vv[..., None] * cam.up))
    return o, np.asarray(cam.forward)


def _check_premultiplied(rgba, color=COLOR, rtol=2e-5):
    """Finite, alpha in [0, 1], and rgb == colour · alpha (constant colour)."""
    assert np.all(np.isfinite(rgba))
    assert np.all((rgba[..., 3] >= 0) & (rgba[..., 3] <= 1))
    want = np.asarray(color, dtype=np.float64) * rgba[..., 3:4].astype(np.float64)
    np.testing.assert_allclose(rgba[..., :3], want, rtol=rtol, atol=1e-30)


# --------------------------------------------------------------------------- step
@pytest.mark.parametrize("precision", PRECISIONS)
@pytest.mark.parametrize("step", [1e-4, 1e-3, 0.01, 0.37, 1.0, 7.3, 100.0])
def test_step_from_1e_4_to_100_voxels_is_exact_for_a_constant_field(step, precision):
    ts = _const()
    r = volpipe.render(_scene(ts.grid, step=step, precision=precision), ts)
    L = 7.0
    assert r.rgba.shape == (1, 1, 4)
    np.testing.assert_allclose(r.rgba[0, 0, 3], _closed(0.1, L), rtol=RTOL[precision])
    _check_premultiplied(r.rgba)
    # samples: the segments tile the chord, so about L / step of them (at least one)
    n = L / step
    assert max(1, math.floor(n)) <= r.stats["samples"] <= math.ceil(n) + 1


@pytest.mark.parametrize("precision", PRECISIONS)
def test_step_larger_than_the_volume_takes_one_sample_of_the_true_length(precision):
    ts = _const()
    r = volpipe.render(_scene(ts.grid, step=1000.0, a=0.3, precision=precision), ts)
    assert r.stats["samples"] == 1
    np.testing.assert_allclose(r.rgba[0, 0, 3], _closed(0.3, 7.0), rtol=RTOL[precision])


# --------------------------------------------------------------------------- opacity extremes
@pytest.mark.parametrize("precision", PRECISIONS)
@pytest.mark.parametrize("step", [1e-4, 0.5, 100.0])
def test_opacity_exactly_zero_gives_an_exactly_empty_image(step, precision):
    ts = _const()
    r = volpipe.render(_scene(ts.grid, a=0.0, step=step, precision=precision,
                              width=3, height=2), ts)
    assert np.all(r.rgba == 0.0)
    assert np.all(np.isinf(r.depth))


@pytest.mark.parametrize("precision", PRECISIONS)
@pytest.mark.parametrize("step", [1e-4, 0.5, 100.0])
def test_opacity_exactly_one_is_opaque_at_the_first_sample(step, precision):
    ts = _const()
    r = volpipe.render(_scene(ts.grid, a=1.0, step=step, precision=precision), ts)
    assert r.rgba[0, 0, 3] == 1.0
    np.testing.assert_allclose(r.rgba[0, 0, :3], COLOR, rtol=1e-7)
    # depth (orthographic: from the image plane) is the box's top face, 100 below the camera
    np.testing.assert_allclose(r.depth[0, 0], 100.0, rtol=1e-6)


@pytest.mark.parametrize("precision", PRECISIONS)
def test_opacity_one_minus_1e_7(precision):
    a = 1.0 - 1e-7
    ts = _const()
    # per voxel: (1e-7)^7 is far below float32's resolution of 1 - alpha
    r = volpipe.render(_scene(ts.grid, a=a, precision=precision), ts)
    assert r.rgba[0, 0, 3] == np.float32(_closed(a, 7.0)) == 1.0
    # per 1e6 voxels: alpha = 1 - (1e-7)^(7e-6) ≈ 1.128e-4 needs log1p(-a), not log(1 - a)
    for step in (0.01, 1.0):
        r = volpipe.render(_scene(ts.grid, a=a, unit=1e6, step=step, precision=precision), ts)
        np.testing.assert_allclose(r.rgba[0, 0, 3], _closed(a, 7.0, 1e6), rtol=RTOL[precision])
        _check_premultiplied(r.rgba)


@pytest.mark.parametrize("precision", PRECISIONS)
@pytest.mark.parametrize("step", [1e-4, 0.01, 1.0])
def test_tiny_opacity_unit_saturates_without_nan(step, precision):
    ts = _const()
    r = volpipe.render(_scene(ts.grid, a=0.5, unit=1e-9, step=step, precision=precision), ts)
    assert r.rgba[0, 0, 3] == 1.0
    np.testing.assert_allclose(r.rgba[0, 0, :3], COLOR, rtol=1e-6)


@pytest.mark.parametrize("precision", PRECISIONS)
@pytest.mark.parametrize("step", [1e-4, 0.01, 1.0, 100.0])
def test_huge_opacity_unit_ratio_keeps_the_tiny_opacity(step, precision):
    """a = 0.5 per 1e12 world units over L = 7: alpha = 7e-12 · ln 2 ≈ 4.852e-12.

    Each step's alpha (down to 5e-17) is below the resolution of 1 − alpha near 1, so a
    renderer that accumulates only the transmittance T ← T (1 − alpha) rounds it to
    garbage (0 or +60 %); the accumulated opacity must be kept directly.
    """
    ts = _const()
    r = volpipe.render(_scene(ts.grid, a=0.5, unit=1e12, step=step, precision=precision), ts)
    want = _closed(0.5, 7.0, 1e12)
    assert np.isfinite(r.rgba).all()
    np.testing.assert_allclose(r.rgba[0, 0, 3], want, rtol=1e-4)
    _check_premultiplied(r.rgba, rtol=1e-4)


# --------------------------------------------------------------------------- value extremes
@pytest.mark.parametrize("precision", PRECISIONS)
def test_values_near_float32_max_interpolate_without_overflow(precision):
    fmax = float(np.finfo(np.float32).max)
    d = np.full((4, 4, 4), 0.99 * fmax, dtype=np.float32)
    d[::2] *= -1  # alternating ±3.37e38 along z: differences overflow float32
    ts = _ts(d)
    r = volpipe.render(_scene(ts.grid, a=0.5, rng=(-fmax, fmax), precision=precision), ts)
    np.testing.assert_allclose(r.rgba[0, 0, 3], _closed(0.5, 3.0), rtol=RTOL[precision])
    _check_premultiplied(r.rgba)
    # MIP: the maximum along the ray is the largest voxel value, mapped to the top of the LUT
    r = volpipe.render(_scene(ts.grid, mode="mip", rng=(-fmax, fmax),
                              opacity=[[-fmax, 0.0], [fmax, 1.0]], precision=precision), ts)
    top = 0.5 + 0.5 * 0.99 * fmax / fmax
    np.testing.assert_allclose(r.rgba[0, 0, 3], top, rtol=1e-3)
    assert np.isfinite(r.depth[0, 0])


@pytest.mark.parametrize("precision", PRECISIONS)
@pytest.mark.parametrize("value", [1e-40, 5e-40, 9e-40])
def test_denormal_values_and_range(value, precision):
    """A transfer-function range of [0, 1e-39] (below float32's smallest normal 1.18e-38)."""
    ts = _const((4, 4, 4), value)
    v = float(np.float32(value))  # the denormal actually stored
    r = volpipe.render(_scene(ts.grid, rng=(0.0, 1e-39), opacity=[[0.0, 0.0], [1e-39, 1.0]],
                              precision=precision), ts)
    a = v / 1e-39
    np.testing.assert_allclose(r.rgba[0, 0, 3], _closed(a, 3.0), rtol=1e-4)
    _check_premultiplied(r.rgba)


@pytest.mark.parametrize("precision", PRECISIONS)
def test_values_near_float32_smallest_normal_on_a_log_scale(precision):
    tiny = float(np.finfo(np.float32).tiny)  # 1.18e-38
    ts = _const((4, 4, 4), tiny)
    r = volpipe.render(_scene(ts.grid, rng=(1e-38, 1e-30), scale="log10",
                              opacity=[[1e-38, 0.0], [1e-30, 0.8]], precision=precision), ts)
    a = 0.8 * (math.log10(float(np.float32(tiny))) + 38) / 8
    np.testing.assert_allclose(r.rgba[0, 0, 3], _closed(a, 3.0), rtol=1e-4)


# --------------------------------------------------------------------------- log10 over 12 decades
def _columns(values_x, nz=5, ny=2):
    """A field that varies along x only (``values_x``), constant along y and z."""
    d = np.broadcast_to(np.asarray(values_x, np.float32)[None, None, :],
                        (nz, ny, len(values_x))).copy()
    return _ts(d)


def _column_camera(grid: Grid, y=0.0) -> dict:
    """One pixel per x grid point; each ray runs along −z through (x_j, y) exactly."""
    nx = grid.dims[0]
    return _down_z(grid, x=(nx - 1) / 2.0, y=y, ps=0.5)


@pytest.mark.parametrize("precision", PRECISIONS)
def test_prs_like_data_over_12_decades_with_log10_scale(precision):
    """Values 1e-3..1e9; zeros and negatives map to the bottom of the range (stated rule)."""
    logs = np.linspace(-3.0, 9.0, 13)
    vals = np.concatenate([10.0 ** logs, [0.0, -5.0, -1e9]])
    ts = _columns(vals)
    # rays along the edge face y = 0 (the box's bottom face); x = 0 and x = nx-1 are edges
    r = volpipe.render(_scene(ts.grid, camera=_column_camera(ts.grid, y=0.0), rng=(1e-3, 1e9),
                              scale="log10", opacity=[[1e-3, 0.2], [1e9, 0.8]],
                              width=len(vals), height=1, precision=precision), ts)
    stored = np.float32(vals).astype(np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(stored > 0, np.log10(np.where(stored > 0, stored, 1.0)), -3.0)
    a = np.interp(s, [-3.0, 9.0], [0.2, 0.8])
    want = np.array([_closed(x, 4.0) for x in a])
    np.testing.assert_allclose(r.rgba[0, :, 3], want, rtol=1e-5)
    _check_premultiplied(r.rgba)


# --------------------------------------------------------------------------- NaN and Inf
def _nonfinite_columns():
    vals = np.full(16, 0.5)
    vals[5], vals[9], vals[12] = np.nan, np.inf, -np.inf
    return _columns(vals), (5, 9, 12)


@pytest.mark.parametrize("precision", PRECISIONS)
def test_nan_and_inf_voxels_are_empty(precision):
    ts, bad = _nonfinite_columns()
    r = volpipe.render(_scene(ts.grid, camera=_column_camera(ts.grid, y=0.5), width=16,
                              height=1, precision=precision), ts)
    alpha = r.rgba[0, :, 3]
    assert np.all(np.isfinite(r.rgba))
    full = _closed(0.1, 4.0)
    for j in range(16):
        if any(abs(j - b) <= 1 for b in bad):  # the interpolation stencil may touch a bad voxel
            assert 0.0 <= alpha[j] <= full * (1 + 1e-6), j
        else:
            np.testing.assert_allclose(alpha[j], full, rtol=RTOL[precision], err_msg=str(j))
    for b in bad:
        assert alpha[b] == 0.0
    _check_premultiplied(r.rgba)


@pytest.mark.parametrize("mode", ["mip", "minip", "average", "isosurface"])
def test_nonfinite_voxels_are_skipped_by_the_other_ray_functions(mode):
    vals = np.linspace(0.0, 1.0, 5)
    d = np.broadcast_to(vals[:, None, None], (5, 3, 3)).astype(np.float32).copy()  # f = z / 4
    d[2, 1, 1] = np.nan  # the centre ray passes through it
    d[3, 1, 1] = np.inf
    ts = _ts(d)
    extra = {"render_extra": {"isovalue": 0.1}} if mode == "isosurface" else {}
    r = volpipe.render(_scene(ts.grid, mode=mode, opacity=[[0.0, 0.1], [1.0, 1.0]],
                              camera=_down_z(ts.grid, ps=1.0), width=3, height=3, **extra), ts)
    assert np.all(np.isfinite(r.rgba))
    assert np.all((r.rgba[..., 3] >= 0) & (r.rgba[..., 3] <= 1))


def test_nonfinite_voxel_count_is_reported():
    ts, bad = _nonfinite_columns()
    ts_count = ts["f"].stats.nonfinite  # 3 columns × (2 × 5) voxels
    assert ts_count == 30
    r = volpipe.render(_scene(ts.grid, camera=_column_camera(ts.grid)), ts)
    assert r.stats.get("nonfinite") == {"f": 30}, r.stats


def test_strict_scene_rejects_nonfinite_voxels():
    ts, _ = _nonfinite_columns()
    s = _scene(ts.grid, extra={"strict": True})
    with pytest.raises(ValueError, match=r"f.*30"):
        volpipe.render(s, ts)


def test_strict_error_names_field_source_and_count_and_finite_data_passes():
    from volpipe import Timestep, Volume
    ts, _ = _nonfinite_columns()
    src = "/data/run/pv_insitu_00042.vti"
    ts = Timestep({"f": Volume(ts["f"].data, ts.grid, name="f", source=src)}, source=src)
    s = _scene(ts.grid, extra={"strict": True})
    with pytest.raises(ValueError, match=r"strict: field 'f' of /data/run/pv_insitu_00042\.vti "
                                         r"has 30 non-finite voxel\(s\) \(10 NaN, 20 Inf\)"):
        volpipe.render(s, ts)
    ok = _ts(np.full((3, 3, 3), 0.5))
    r = volpipe.render(_scene(ok.grid, extra={"strict": True}), ok)
    assert r.stats["nonfinite"] == {"f": 0} and r.rgba[0, 0, 3] > 0
    with pytest.raises(ValueError, match=r"strict: got 'yes', expected|strict"):
        _scene(ok.grid, extra={"strict": "yes"})


def test_memory_estimate_names_the_image_keys_and_gradients(monkeypatch):
    """The estimate (RGBA + depth in the working precision, 3 float32 components per
    shaded field, and the interleaved copy of value and gradient) is checked against the available memory before anything is allocated."""
    from volpipe.render import api
    ts = _const()
    s = _scene(ts.grid, width=100, height=50, precision="float64",
               extra={"shading": {"model": "phong"}})
    monkeypatch.setattr(api, "available_memory", lambda: 100 * 50 * 5 * 8 - 1)
    with pytest.raises(ValueError, match=r"image.width/image.height: 100x50 .*image.supersample 1.*"
                                         r"200000 bytes.*gradient volume"):
        volpipe.render(s, ts)
    grad_b = 3 * int(np.prod(ts.grid.shape)) * 4
    vox_b = 4 * int(np.prod(ts.grid.shape)) * 4  # the field and its gradient interleaved
    monkeypatch.setattr(api, "available_memory", lambda: 100 * 50 * 5 * 8 + grad_b + vox_b)
    assert volpipe.render(s, ts).rgba.shape == (50, 100, 4)  # exactly enough is enough
    assert api.available_memory.__name__ == "<lambda>"
    monkeypatch.undo()
    assert 0 < api.available_memory() < 1 << 50


# --------------------------------------------------------------------------- shading, Levoy
def _shading_scene(grid, **kw):
    return _scene(grid, extra={"shading": {"model": "phong"}}, **kw)


@pytest.mark.parametrize("precision", PRECISIONS)
def test_constant_field_with_shading_is_unshaded_emission(precision):
    """Zero gradient → unshaded emission (issue 4): the closed form holds unchanged."""
    ts = _const()
    r = volpipe.render(_shading_scene(ts.grid, precision=precision), ts)
    np.testing.assert_allclose(r.rgba[0, 0, 3], _closed(0.1, 7.0), rtol=RTOL[precision])
    _check_premultiplied(r.rgba)


def test_constant_field_with_levoy_weighting():
    """Levoy's contour opacity at |∇f| = 0: α_v where f = f_v, 0 elsewhere (no 0/0)."""
    ts = _const(value=0.5)
    for f_v, want_a in ((0.5, 0.3), (0.7, 0.0)):
        s = _shading_scene(ts.grid, a=0.0, tf_extra={
            "levoy": [{"value": f_v, "radius": 1.0, "opacity": 0.3, "color": list(COLOR)}]})
        r = volpipe.render(s, ts)
        assert np.all(np.isfinite(r.rgba))
        np.testing.assert_allclose(r.rgba[0, 0, 3], _closed(want_a, 7.0), rtol=1e-5, atol=1e-7)


# --------------------------------------------------------------------------- degenerate volumes
@pytest.mark.parametrize("precision", PRECISIONS)
@pytest.mark.parametrize("shape", [(1, 1, 1), (1, 6, 6), (6, 1, 6), (6, 6, 1)])
def test_volumes_with_a_single_point_along_an_axis_are_slabs_one_spacing_thick(shape, precision):
    """The renderer's stated rule (``volpipe.render.api.thicken``): a lone point along an axis
    is a slab one spacing thick centred on it, so the closed form holds with that thickness."""
    spacing = (2.0, 3.0, 5.0)
    ts = _ts(np.full(shape, 0.5), spacing=spacing)
    nz, ny, nx = shape
    unit = min(spacing)
    lengths = {"z": spacing[2] if nz == 1 else (nz - 1) * spacing[2],
               "x": spacing[0] if nx == 1 else (nx - 1) * spacing[0]}
    c = ts.grid.center
    along_x = {"projection": "orthographic", "position": [c[0] + 100.0, c[1], c[2]],
               "focal_point": list(c), "view_up": [0.0, 1.0, 0.0], "parallel_scale": 0.5}
    for axis, cam in (("z", _down_z(ts.grid)), ("x", along_x)):
        r = volpipe.render(_scene(ts.grid, camera=cam, precision=precision), ts)
        assert np.all(np.isfinite(r.rgba))
        np.testing.assert_allclose(r.rgba[0, 0, 3], _closed(0.1, lengths[axis], unit),
                                   rtol=RTOL[precision], err_msg=f"{shape} along {axis}")
    mip = volpipe.render(_scene(ts.grid, mode="mip", rng=(0.0, 1.0), opacity=[[0, 1], [1, 1]],
                                precision=precision), ts)
    np.testing.assert_allclose(mip.rgba[0, 0, 3], 1.0)  # the ray meets the value 0.5: opaque


@pytest.mark.parametrize("precision", PRECISIONS)
def test_2x2x2_volume_linear_field_is_reproduced_exactly(precision):
    """Trilinear interpolation reproduces f = x + 2y + 3z; MIP along −z is at z = 1."""
    z, y, x = np.meshgrid([0, 1], [0, 1], [0, 1], indexing="ij")
    ts = _ts(x + 2 * y + 3 * z)
    # 4 × 4 pixels at x, y in {0.125, 0.375, 0.625, 0.875}: parallel scale 0.5 over the unit box
    r = volpipe.render(_scene(ts.grid, mode="mip", rng=(0.0, 6.0),
                              opacity=[[0.0, 0.0], [6.0, 1.0]], width=4, height=4,
                              camera=_down_z(ts.grid, ps=0.5), precision=precision), ts)
    px = (np.arange(4) + 0.5) / 4
    xx, yy = np.meshgrid(px, px[::-1])  # row 0 is the top (largest y)
    np.testing.assert_allclose(r.rgba[..., 3], (xx + 2 * yy + 3) / 6.0, rtol=1e-5)
    np.testing.assert_allclose(r.depth, 100.0, rtol=1e-6)
    # composite of a constant 2x2x2 box: chord 1
    ts = _const((2, 2, 2))
    r = volpipe.render(_scene(ts.grid, a=0.4, step=0.3, precision=precision), ts)
    np.testing.assert_allclose(r.rgba[0, 0, 3], _closed(0.4, 1.0), rtol=RTOL[precision])


# --------------------------------------------------------------------------- anisotropy
@pytest.mark.parametrize("precision", PRECISIONS)
@pytest.mark.parametrize("spacing", [(1.0, 1.0, 1000.0), (1000.0, 1000.0, 1.0), (1e-3, 1.0, 1.0)])
def test_spacing_ratio_1000_to_1(spacing, precision):
    """Steps and the opacity unit are in the smallest spacing; chords in world units."""
    ts = _const((4, 4, 4), spacing=spacing)
    unit = min(spacing)
    a = 1e-4
    L = 3.0 * spacing[2]
    r = volpipe.render(_scene(ts.grid, a=a, precision=precision), ts)
    np.testing.assert_allclose(r.rgba[0, 0, 3], _closed(a, L, unit), rtol=RTOL[precision] * 5)
    n = L / (0.5 * unit)
    assert math.floor(n) <= r.stats["samples"] <= math.ceil(n) + 1


@pytest.mark.parametrize("precision", PRECISIONS)
def test_oblique_rays_through_an_anisotropic_box(precision):
    ts = _const((5, 4, 3), spacing=(1000.0, 1.0, 10.0))
    s = _scene(ts.grid, a=2e-3, precision=precision, width=7, height=5, step=2.0,
               camera={"projection": "orthographic", "azimuth": 37.0, "elevation": 21.0,
                       "parallel_scale": 1500.0})
    r = volpipe.render(s, ts)
    o, d = _ortho_rays(s.camera_for(ts.grid), 7, 5)
    lo, hi = _box(ts.grid)
    want = np.array([[_closed(2e-3, _chord(o[i, j], d, lo, hi)) for j in range(7)]
                     for i in range(5)])
    np.testing.assert_allclose(r.rgba[..., 3], want, rtol=RTOL[precision] * 10, atol=1e-6)


# --------------------------------------------------------------------------- rays, edges, corners
@pytest.mark.parametrize("precision", PRECISIONS)
def test_rays_along_faces_and_edges_of_the_box(precision):
    ts = _const((6, 4, 5))
    for y in (0.0, 1.5, 3.0):  # bottom face, inside, top face
        r = volpipe.render(_scene(ts.grid, camera=_column_camera(ts.grid, y=y), width=6, height=1,
                                  precision=precision), ts)
        np.testing.assert_allclose(r.rgba[0, :, 3], _closed(0.1, 4.0), rtol=RTOL[precision],
                                   err_msg=f"y = {y}")
    # just outside a face: no chord at all
    r = volpipe.render(_scene(ts.grid, camera=_column_camera(ts.grid, y=-1e-9), width=6,
                              height=1, precision=precision), ts)
    assert np.all(r.rgba == 0)


@pytest.mark.parametrize("precision", PRECISIONS)
@pytest.mark.parametrize("corner", [(0, 0, 0), (1, 1, 1), (1, 0, 1), (0, 1, 0)])
def test_ray_along_the_diagonal_through_two_corners(corner, precision):
    ts = _const((5, 5, 5))
    c = np.asarray(ts.grid.center)
    pos = np.where(np.asarray(corner) == 1, 14.0, -10.0)  # on the diagonal, outside the box
    r = volpipe.render(_scene(ts.grid, a=0.05, precision=precision, camera={
        "projection": "perspective", "position": pos.tolist(), "focal_point": c.tolist(),
        "view_up": [0.0, 0.0, 1.0] if corner in ((0, 0, 0), (1, 1, 1)) else [0.0, 1.0, 0.0]}), ts)
    L = math.sqrt(3) * 4.0
    np.testing.assert_allclose(r.rgba[0, 0, 3], _closed(0.05, L), rtol=RTOL[precision] * 5)


# --------------------------------------------------------------------------- camera position
@pytest.mark.parametrize("precision", PRECISIONS)
@pytest.mark.parametrize("where", ["centre", "face", "corner"])
def test_camera_inside_the_volume(where, precision):
    ts = _const((9, 9, 9))
    pos = {"centre": (4.0, 4.0, 4.0), "face": (0.0, 4.0, 4.0), "corner": (0.0, 0.0, 0.0)}[where]
    fp = (8.0, pos[1], pos[2])  # looking along +x
    r = volpipe.render(_scene(ts.grid, precision=precision, camera={
        "projection": "perspective", "position": list(pos), "focal_point": list(fp),
        "view_up": [0.0, 1.0, 0.0] if where != "corner" else [0.0, 0.0, 1.0]}), ts)
    np.testing.assert_allclose(r.rgba[0, 0, 3], _closed(0.1, 8.0 - pos[0]),
                               rtol=RTOL[precision])


@pytest.mark.parametrize("precision", PRECISIONS)
@pytest.mark.parametrize("projection", ["perspective", "orthographic"])
def test_camera_1e6_radii_away(projection, precision):
    ts = _const((8, 8, 8))
    radius = 0.5 * float(np.linalg.norm(ts.grid.extent))
    cam = {"projection": projection, "azimuth": 0.0, "elevation": 0.0, "distance": 1e6,
           # a view that still holds the box: half-height 0.3 radii at the centre
           "view_angle": math.degrees(2 * math.atan(0.3 / 1e6)), "parallel_scale": 0.3 * radius}
    r = volpipe.render(_scene(ts.grid, camera=cam, precision=precision, step=0.5), ts)
    np.testing.assert_allclose(r.rgba[0, 0, 3], _closed(0.1, 7.0), rtol=1e-4)
    assert np.isfinite(r.depth[0, 0])
    # depth: the sample whose segment takes the opacity past 0.5 (1 − 0.9^k ≥ 0.5 at k = 6.58,
    # the segment from 6.5 to 7 voxels into the box)
    np.testing.assert_allclose(r.depth[0, 0], 1e6 * radius - 3.5 + 6.5, rtol=2e-7)


# --------------------------------------------------------------------------- image sizes
@pytest.mark.parametrize("supersample", [1, 3, 8])
def test_1x1_image_with_supersampling(supersample):
    ts = _const()
    r = volpipe.render(_scene(ts.grid, supersample=supersample, camera=_down_z(ts.grid, ps=1.0)),
                       ts)
    assert r.rgba.shape == (1, 1, 4) and r.depth.shape == (1, 1)
    np.testing.assert_allclose(r.rgba[0, 0, 3], _closed(0.1, 7.0), rtol=2e-6)
    assert r.stats["rays"] == supersample ** 2


_HUGE = textwrap.dedent("""
    import resource, sys
    import numpy as np
    import volpipe
    from volpipe import Grid, Timestep, Volume
    resource.setrlimit(resource.RLIMIT_AS, (6 << 30, 6 << 30))  # this process: 6 GiB
    g = Grid((4, 4, 4))
    ts = Timestep({"f": Volume(np.ones(g.shape, np.float32), g, name="f")})
    s = volpipe.Scene.from_dict({"fields": ["f"], "image": {"width": 16384, "height": 16384},
                                 "render": {"precision": "float64"},
                                 "transfer": {"f": {"range": [0, 1]}}})
    try:
        volpipe.render(s, ts)
    except ValueError as exc:
        print("VALUEERROR", exc)
        sys.exit(3)
    except MemoryError as exc:
        print("MEMORYERROR", exc)
        sys.exit(4)
    print("RENDERED")
""")


def test_image_larger_than_the_memory_is_a_clear_error_before_allocating():
    env = dict(os.environ, NUMBA_NUM_THREADS="1")
    p = subprocess.run([sys.executable, "-c", _HUGE], capture_output=True, text=True,
                       timeout=120, env=env)
    assert p.returncode == 3, p.stdout + p.stderr
    assert "image" in p.stdout and ("GiB" in p.stdout or "GB" in p.stdout or "bytes" in p.stdout)


# --------------------------------------------------------------------------- 1e6 steps
@pytest.mark.parametrize("precision", PRECISIONS)
@pytest.mark.parametrize("a", [0.01, 0.1, 0.9, 0.999999])
def test_transmittance_product_over_1e6_steps(a, precision):
    ts = _const()
    step = 7.0 / 1e6
    r = volpipe.render(_scene(ts.grid, a=a, step=step, precision=precision), ts)
    assert 1e6 <= r.stats["samples"] <= 1e6 + 2
    np.testing.assert_allclose(r.rgba[0, 0, 3], _closed(a, 7.0), rtol=RTOL[precision] * 5)
    _check_premultiplied(r.rgba, rtol=1e-4)


@pytest.mark.parametrize("precision", PRECISIONS)
def test_transmittance_underflow_is_opaque_not_garbage(precision):
    """0.1^7000: T underflows (even float64's denormals) → alpha exactly 1, colour c."""
    ts = _const()
    r = volpipe.render(_scene(ts.grid, a=0.9, unit=1e-3, step=1e-3, precision=precision), ts)
    assert r.rgba[0, 0, 3] == 1.0
    np.testing.assert_allclose(r.rgba[0, 0, :3], COLOR, rtol=1e-5)


# --------------------------------------------------------------------------- properties
_PROP = settings(max_examples=25, deadline=None, derandomize=True,
                 suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])


@_PROP
@given(step=st.floats(1e-2, 50.0), a=st.floats(0.0, 1.0), az=st.floats(-180.0, 180.0),
       el=st.floats(-80.0, 80.0), jitter=st.booleans(), seed=st.integers(0, 2**32 - 1))
def test_property_constant_field_is_step_invariant(step, a, az, el, jitter, seed):
    """Any step, direction and jitter: every pixel is the closed form of its exact chord."""
    ts = _const((6, 5, 4), spacing=(1.0, 1.5, 2.0))
    s = _scene(ts.grid, a=a, step=step, width=5, height=4, jitter=jitter,
               render_extra={"seed": seed},
               camera={"projection": "orthographic", "azimuth": az, "elevation": el,
                       "parallel_scale": 4.0})
    r = volpipe.render(s, ts)
    o, d = _ortho_rays(s.camera_for(ts.grid), 5, 4)
    lo, hi = _box(ts.grid)
    want = np.array([[_closed(a, _chord(o[i, j], d, lo, hi)) for j in range(5)]
                     for i in range(4)])
    np.testing.assert_allclose(r.rgba[..., 3], want, rtol=1e-5, atol=1e-6)
    _check_premultiplied(r.rgba, rtol=1e-4)


@_PROP
@given(seed=st.integers(0, 2**31 - 1), scale=st.floats(0.01, 2.0),
       m=st.sampled_from([1, 2, 4, 5]), z_split=st.integers(1, 5))
def test_property_compositing_is_front_over_back(seed, scale, m, z_split):
    """Compositing the whole ray equals 'front over back' of its two parts:
    C = C_f + (1 − A_f) C_b, A = A_f + (1 − A_f) A_b (the order of the over operator)."""
    rng = np.random.default_rng(seed)
    d = rng.random((7, 3, 3)).astype(np.float32)
    z0 = z_split
    full, front, back = _ts(d), _ts(d[z0:], origin=(0, 0, z0)), _ts(d[:z0 + 1])
    cam = _down_z(full.grid, ps=1.0)
    kw = dict(camera=cam, step=1.0 / m, width=3, height=3, rng=(0.0, 1.0),
              opacity=[[0.0, 0.0], [0.5, scale / 2], [1.0, min(1.0, scale)]],
              tf_extra={"colormap": "viridis", "color": None})
    # the opacity unit must be the same world length in all three grids (spacing 1)
    rf = volpipe.render(_scene(full.grid, **kw), full).rgba.astype(np.float64)
    ra = volpipe.render(_scene(front.grid, **kw), front).rgba.astype(np.float64)
    rb = volpipe.render(_scene(back.grid, **kw), back).rgba.astype(np.float64)
    over = ra + (1.0 - ra[..., 3:4]) * rb
    # The renderer evaluates a full step's opacity by interpolating a per-step LUT column and
    # the ray's last (partial) segment through the interpolated extinction; both are exact at
    # LUT entries but differ between them by at most one LUT cell's opacity change. The split
    # makes the front's last segment "last" where it is "full" in the whole ray, so that is
    # the bound (an error in the order of compositing would be of the order of the colours).
    from volpipe.render.transfer import LUT_SIZE
    tf = _scene(full.grid, **kw).transfer_functions(full.grid)["f"]
    cell = float(np.max(np.abs(np.diff(tf.bake(LUT_SIZE)[:, 3]))))
    np.testing.assert_allclose(rf, over, rtol=2e-5, atol=2e-6 + cell)


@_PROP
@given(et=st.floats(0.05, 0.999), a=st.floats(0.01, 0.99), step=st.floats(0.05, 3.0))
def test_property_early_termination_bounds(et, a, step):
    """Stopping at accumulated opacity et: alpha ∈ [min(et, exact), exact]."""
    ts = _const()
    r = volpipe.render(_scene(ts.grid, a=a, step=step, et=et), ts)
    exact = _closed(a, 7.0)
    alpha = float(r.rgba[0, 0, 3])
    assert min(et, exact) * (1 - 1e-6) <= alpha <= exact * (1 + 1e-6)
    _check_premultiplied(r.rgba)


def test_the_exact_feature_keys_exist():
    """The shading and skipping tests below use these keys by name: a rename fails here
    instead of skipping them silently."""
    schema = load_schema()["properties"]
    assert "model" in schema["shading"]["properties"]
    assert schema["render"]["properties"]["empty_space_skipping"]["default"] is True


@_PROP
@given(seed=st.integers(0, 2**31 - 1), lo=st.floats(0.0, 0.8), step=st.floats(0.1, 2.0),
       az=st.floats(-180.0, 180.0))
def test_property_empty_space_skipping_does_not_change_the_image(seed, lo, step, az):
    key = "empty_space_skipping"  # render.empty_space_skipping
    rng = np.random.default_rng(seed)
    d = np.zeros((24, 24, 24), np.float32)
    d[8:16, 4:20, 6:14] = rng.random((8, 16, 8))  # a blob in empty space
    ts = _ts(d)
    kw = dict(step=step, width=6, height=6, rng=(0.0, 1.0),
              opacity=[[0.0, 0.0], [max(lo, 1e-3), 0.0], [1.0, 0.6]],
              camera={"projection": "perspective", "azimuth": az, "elevation": 20.0})
    on = _scene(ts.grid, render_extra={key: True}, **kw)
    off = _scene(ts.grid, render_extra={key: False}, **kw)
    a, b = volpipe.render(on, ts), volpipe.render(off, ts)
    np.testing.assert_allclose(a.rgba, b.rgba, rtol=0, atol=1e-6)
    assert a.stats["samples"] <= b.stats["samples"]


# --------------------------------------------------------------------------- MIP seed and ties
@pytest.mark.parametrize("mode, sign", [("mip", 1.0), ("minip", -1.0)])
@pytest.mark.parametrize("precision", ["float32", "float64"])
def test_mip_plateau_in_closed_form(mode, sign, precision):
    """A plateau of value 2 (z = 4 … 12) over a ramp below 1, seen down −z through voxel
    centres (x, y fractions 0: every sample exact). The uniform boxes' samples are their
    first: far fewer are taken, and the extreme and its depth, the plateau's first sample
    from the top, are exactly those without skipping."""
    n = 17
    z = np.arange(n, dtype=np.float32)[:, None, None]
    d = np.broadcast_to(0.05 * z / n, (n, n, n)).copy()  # varies: no uniform cell
    d[4:13] = 2.0
    ts = _ts(sign * d)
    rng = (-2.0, 0.0) if sign < 0 else (0.0, 2.0)
    kw = dict(mode=mode, rng=rng, opacity=[[rng[0], 1.0], [rng[1], 1.0]], precision=precision,
              render_extra={"macrocell": 2}, camera=_down_z(ts.grid, x=8.0, y=8.0))
    on = volpipe.render(_scene(ts.grid, **kw), ts)
    off = volpipe.render(_scene(ts.grid, **kw).with_overrides(
        {"render.empty_space_skipping": False}), ts)
    assert np.array_equal(on.rgba, off.rgba) and np.array_equal(on.depth, off.depth)
    assert on.depth[0, 0] == pytest.approx(100.0 + 16 - 12)  # camera 100 above z = 16
    assert on.rgba[0, 0, 3] == pytest.approx(1.0)
    st = on.stats
    assert st["samples"] + st["samples_skipped"] + st["samples_closed_form"] == off.stats["samples"]
    # cells of 2 inside z = 4 … 12 (cells 2 … 5) are uniform: 8 voxels, 16 steps, one taken
    assert st["samples_closed_form"] >= 12 and st["samples"] < off.stats["samples"] - 12


@pytest.mark.parametrize("mode, sign", [("mip", 1.0), ("minip", -1.0)])
def test_mip_seed_keeps_the_first_of_equal_extremes(mode, sign):
    """The seed samples the most promising macrocell first: here the back one, whose
    voxel maximum 5 lies off the ray, so its samples reach only the plateau value 1
    that the front slab holds too. The depth must still be the front slab's (the first
    sample along the ray with the extreme), as without skipping."""
    d = np.zeros((17, 17, 17), np.float32)
    d[12:15] = 1.0  # met first by a ray down -z
    d[2:5] = 1.0
    d[3, 8, 9] = 5.0  # in the ray's macrocell (block 4), weight 0 on the ray x = 8
    ts = _ts(sign * d)
    rng = (-5.0, 0.0) if sign < 0 else (0.0, 5.0)
    kw = dict(mode=mode, rng=rng, opacity=[[rng[0], 1.0], [rng[1], 1.0]], precision="float32",
              render_extra={"macrocell": 4})
    on = volpipe.render(_scene(ts.grid, **kw), ts)
    off = volpipe.render(_scene(ts.grid, **kw, extra={}).with_overrides(
        {"render.empty_space_skipping": False}), ts)
    assert np.array_equal(on.rgba, off.rgba) and np.array_equal(on.depth, off.depth)
    assert on.depth[0, 0] == pytest.approx(100.0 + 16 - 14)  # camera 100 above z = 16
    assert on.stats["samples"] + on.stats["samples_skipped"] == off.stats["samples"]
