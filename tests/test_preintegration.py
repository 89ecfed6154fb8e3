"""Pre-integrated transfer functions and adaptive steps (render.integration,
render.step_mode): closed forms, a quadrature reference of the tables, invariants."""
from __future__ import annotations

import numpy as np
import pytest

import volpipe
from volpipe import Grid, Scene, Timestep, Volume
from volpipe.render.kernels.preint import segment_tau
from volpipe.render.transfer import SIGMA_MAX
from volpipe.render.preintegration import (build_table, interval_integrals,
                                           segment_tau_ref)
from volpipe.scene import SceneError

N_LUT = 1024


def _tf_columns(seed=3):
    x = np.linspace(0, 1, N_LUT)
    rng = np.random.default_rng(seed)
    a = 0.8 * np.exp(-0.5 * ((x - 0.45) / 0.03) ** 2) + 0.1 * rng.random(N_LUT) * (x > 0.8)
    sig = -np.log1p(-a) * 2.0
    rgb = np.stack([x, 1 - x, 0.5 + 0.3 * np.sin(9 * x)], -1)
    return sig, rgb


def _mean_colour_quadrature(sig, rgb, pa, pb, d, m=100_000):
    """Mean colour C / alpha of a segment by a fine midpoint rule (the naive reference)."""
    t = (np.arange(m) + 0.5) / m
    p = pa + t * (pb - pa)
    s = np.interp(p, np.arange(N_LUT), sig)
    c = np.stack([np.interp(p, np.arange(N_LUT), rgb[:, k]) for k in range(3)], -1)
    ds = d / m
    tau = np.cumsum(s * ds) - s * ds / 2
    C = (c * (s * np.exp(-tau) * ds)[:, None]).sum(0)
    return C / -np.expm1(-(s * ds).sum())


def test_table_matches_quadrature():
    sig, rgb = _tf_columns()
    size, d = 64, 0.7
    tb = build_table(sig, rgb, length=d, size=size)
    assert tb.color.shape == (size, size, 3) and tb.nbytes > size * size * 24
    w = (N_LUT - 1) / (size - 1)
    rng = np.random.default_rng(0)
    pairs = [(0, size - 1), (size - 1, 0), (20, 40), (40, 20), (28, 29), (29, 28)]
    pairs += [tuple(rng.integers(0, size, 2)) for _ in range(8)]
    for qa, qb in pairs:
        if qa == qb:
            continue
        ref = _mean_colour_quadrature(sig, rgb, qa * w, qb * w, d)
        # each LUT interval's colour is its extinction-weighted mean: a few 1e-4 here
        assert np.abs(tb.color[qa, qb] - ref).max() < 5e-4, (qa, qb, tb.color[qa, qb], ref)
    # a constant segment's colour is the LUT's
    q = 13
    assert np.allclose(tb.color[q, q], [np.interp(q * w, np.arange(N_LUT), rgb[:, k])
                                        for k in range(3)])


def test_segment_optical_depth_exact():
    sig, _ = _tf_columns()
    cum, opq = interval_integrals(sig)
    for pf, pb in [(10.0, 900.0), (900.0, 10.0), (460.2, 460.7), (459.999999, 460.000001),
                   (-300.0, 200.0), (1000.0, 1500.0), (-5.0, -1.0), (3.3, 3.3)]:
        ref = segment_tau_ref(sig, pf, pb, 0.9)
        got = segment_tau(cum, opq, sig, pf, pb, 0.9)
        assert abs(got - ref) <= 1e-8 * max(ref, 1.0), (pf, pb, got, ref)
    opaque = sig.copy()
    opaque[500] = SIGMA_MAX
    cum, opq = interval_integrals(opaque)
    assert segment_tau(cum, opq, opaque, 400.0, 499.5, 1.0) >= SIGMA_MAX  # touches (499, 500)
    low = segment_tau(cum, opq, opaque, 400.0, 499.0, 1.0)
    assert low == pytest.approx(segment_tau_ref(sig, 400.0, 499.0, 1.0), rel=1e-9)


# --- renders ------------------------------------------------------------------------

RAMP = Grid((32, 4, 4), (0.0, 0.0, 0.0), (1.0, 1.0, 1.0))
A0 = 0.3  # opacity of the box per voxel
DELTA = 31 / 1023  # one LUT entry in data units (range [0, 31])


def _ramp_scene(**render):
    r = {"precision": "float64", "early_termination": 1.0, "empty_space_skipping": False}
    r.update(render)
    return Scene.from_dict({
        "fields": ["f"], "image": {"width": 4, "height": 4}, "render": r,
        "camera": {"position": [-5.0, 1.5, 1.5], "focal_point": [0.0, 1.5, 1.5],
                   "projection": "orthographic", "parallel_scale": 1.0},
        "transfer": {"f": {"range": [0.0, 31.0], "color": [0.2, 0.5, 0.9],
                           "opacity": [[0, 0], [10, 0], [10 + DELTA, A0], [20, A0],
                                       [20 + DELTA, 0], [31, 0]]}}})


def _ramp_ts():
    x = np.broadcast_to(np.arange(32, dtype=np.float32), (4, 4, 32)).copy()
    return Timestep({"f": Volume(x, RAMP, name="f")})


def test_linear_ramp_through_box_closed_form_at_any_step():
    """f = x along the ray: the optical depth is sigma0 · 10 exactly (a box of 10 value units,
    its two one-entry ramps adding half an entry each side and removing as much)."""
    ts = _ramp_ts()
    alpha = 1 - (1 - A0) ** 10
    rgb = alpha * np.array([0.2, 0.5, 0.9])
    for st in (0.5, 2.0, 4.0):
        res = volpipe.render(_ramp_scene(step=st, integration="preintegrated"), ts)
        assert np.abs(res.rgba[..., 3] - alpha).max() < 1e-5, (st, res.rgba[0, 0])
        assert np.abs(res.rgba[..., :3] - rgb).max() < 1e-5
        assert res.stats["kernel"] == "CompositeSegments" and res.stats["preint_bytes"] > 0
        assert res.stats["preint_build_s"] >= 0 and res.stats["mean_step"] == pytest.approx(31 / np.ceil(31 / st))
    post = volpipe.render(_ramp_scene(step=4.0), ts)
    assert abs(post.rgba[0, 0, 3] - alpha) > 1e-2  # post-classification misses it at step 4


def _const_two(v1=0.37, v2=0.61, grid=Grid((9, 8, 10), (0.0, 1.0, -1.0), (1.0, 0.8, 1.2))):
    return Timestep({"f": Volume(np.full(grid.shape, v1, np.float32), grid, name="f"),
                     "g": Volume(np.full(grid.shape, v2, np.float32), grid, name="g")})


def _smooth_scene(fields=("f",), **render):
    r = {"precision": "float64", "early_termination": 1.0}
    r.update(render)
    tr = {"f": {"range": [0, 1], "colormap": "viridis", "opacity": [[0, 0], [0.3, 0.0], [1, 0.5]]},
          "g": {"range": [0, 1], "colormap": "magma", "opacity": [[0, 0.05], [1, 0.3]]}}
    return Scene.from_dict({"fields": list(fields), "image": {"width": 12, "height": 10},
                            "camera": {"azimuth": 30, "elevation": 20, "distance": 2.5},
                            "render": r, "transfer": {k: tr[k] for k in fields}})


@pytest.mark.parametrize("fields", [("f",), ("f", "g")])
def test_constant_field_equals_post_and_any_adaptive_bound(fields):
    ts = _const_two()
    post = volpipe.render(_smooth_scene(fields, step=0.7), ts).rgba
    pre = volpipe.render(_smooth_scene(fields, step=0.7, integration="preintegrated"), ts).rgba
    assert post[..., 3].max() > 0.3 and np.abs(pre - post).max() < 1e-6
    for bound in (1e-4, 0.05, 1.0):
        ad = volpipe.render(_smooth_scene(fields, step=0.7, step_mode="adaptive",
                                          adaptive={"max_change": bound}), ts)
        assert np.abs(ad.rgba - post).max() < 1e-6, bound
    both = volpipe.render(_smooth_scene(fields, step=0.7, step_mode="adaptive",
                                        integration="preintegrated"), ts)
    assert np.abs(both.rgba - post).max() < 1e-6


def _smooth_ts(n=20):
    g = Grid((n, n, n), (0, 0, 0), (1.0, 1.0, 1.0))
    z, y, x = (np.mgrid[0:n, 0:n, 0:n] - (n - 1) / 2) / n
    return Timestep({"f": Volume(np.exp(-(x * x + y * y + z * z) * 10).astype(np.float32), g,
                                 name="f")})


def _shaded(scene, shading):
    if not shading:
        return scene
    d = scene.to_dict()
    d["shading"] = {"model": "phong"}
    return Scene.from_dict(d)


@pytest.mark.parametrize("shading", [False, True])
def test_preintegrated_converges_to_post_and_skipping_is_exact(shading):
    ts = _smooth_ts()
    diffs = []
    for st in (0.8, 0.2, 0.05):
        a = volpipe.render(_shaded(_smooth_scene(step=st), shading), ts).rgba
        b = volpipe.render(_shaded(_smooth_scene(step=st, integration="preintegrated"), shading), ts)
        diffs.append(float(np.abs(a - b.rgba).max()))
        off = volpipe.render(_shaded(_smooth_scene(step=st, integration="preintegrated",
                                                   empty_space_skipping=False), shading), ts)
        assert b.stats["samples_skipped"] > 0
        assert np.abs(off.rgba - b.rgba).max() <= 1e-6
    assert diffs[0] > diffs[1] > diffs[2] and diffs[2] < 2e-3, diffs


def test_adaptive_converges_to_fixed_and_skipping_is_exact():
    ts = _smooth_ts()
    fixed = volpipe.render(_smooth_scene(step=0.25), ts).rgba
    errs, steps = [], []
    for bound in (0.5, 0.05, 1e-5):
        res = volpipe.render(_smooth_scene(step=0.25, step_mode="adaptive",
                                           adaptive={"max_change": bound, "max_step": 4}), ts)
        errs.append(float(np.abs(res.rgba - fixed).max()))
        steps.append(res.stats["mean_step"])
        off = volpipe.render(_smooth_scene(step=0.25, step_mode="adaptive", empty_space_skipping=False,
                                           adaptive={"max_change": bound, "max_step": 4}), ts)
        assert np.abs(off.rgba - res.rgba).max() <= 1e-6
    assert errs[0] > errs[1] > errs[2] and errs[2] < 1e-6, errs
    assert steps[0] > steps[1] > 0.25 * 0.99, steps


def test_scene_keys_and_combination_errors():
    s = _smooth_scene()
    assert s.render["integration"] == "post" and s.render["step_mode"] == "fixed"
    assert s.render["adaptive"] == {"max_change": 0.01, "max_step": 4}
    with pytest.raises(SceneError, match="render.integration.*'exact'"):
        _smooth_scene(integration="exact")
    with pytest.raises(SceneError, match="render.adaptive.max_change"):
        _smooth_scene(adaptive={"max_change": 0})
    with pytest.raises(SceneError, match=r"render.integration: got 'preintegrated' with render.mode 'mip'"):
        _smooth_scene(mode="mip", integration="preintegrated")
    with pytest.raises(SceneError, match=r"render.step_mode: got 'adaptive' with render.mode"):
        _smooth_scene(mode="average", step_mode="adaptive")
    d = _smooth_scene(integration="preintegrated").to_dict()
    d["transfer"]["f"]["levoy"] = [{"value": 0.5, "radius": 1.0, "opacity": 0.5}]
    with pytest.raises(SceneError, match=r"transfer.f: 2-D primitives"):
        Scene.from_dict(d)
    d = _smooth_scene(integration="preintegrated", fields=("f", "g")).to_dict()
    d["transfer"]["f"]["color_field"] = "g"
    with pytest.raises(SceneError, match=r"transfer.f: color_field"):
        Scene.from_dict(d)
