"""Multi-field mixing by summed extinction: closed forms and edge cases."""
from __future__ import annotations

import math

import numpy as np
import pytest
from numba import njit

from naive_mixing import ACC_SIZE, combine_two, mix_add, mix_extinction, mix_reset, mix_result, optical_depth


def test_two_constant_fields_closed_form():
    """Two media of extinction σ1, σ2 in one box crossed over length L: opacity
    1 − exp(−(σ1 + σ2)L), colour (σ1 c1 + σ2 c2)/(σ1 + σ2), for every step."""
    s1, s2, L = 0.3, 0.05, 7.0
    c1, c2 = np.array([0.1, 0.3, 0.9]), np.array([0.8, 0.5, 0.1])
    for ds in (0.01, 0.35, 1.0, 7.0):  # L/ds whole
        n = int(round(L / ds))
        a1, a2 = 1 - math.exp(-s1 * ds), 1 - math.exp(-s2 * ds)
        rgb, a = mix_extinction([[c1], [c2]], [[a1], [a2]])
        # front-to-back over n equal steps of the mixed sample
        T, C = 1.0, np.zeros(3)
        for _ in range(n):
            C += T * a[0] * rgb[0]
            T *= 1 - a[0]
        np.testing.assert_allclose(1 - T, 1 - math.exp(-(s1 + s2) * L), rtol=1e-10)
        np.testing.assert_allclose(C / (1 - T), (s1 * c1 + s2 * c2) / (s1 + s2), rtol=1e-10)


def test_zero_opacity_field_changes_nothing():
    rng = np.random.default_rng(3)
    c = rng.uniform(0, 1, (2, 100, 3))
    a = rng.uniform(0, 0.99, (2, 100))
    a[1] = 0.0
    rgb, alpha = mix_extinction(c, a)
    np.testing.assert_allclose(rgb, c[0], rtol=1e-12)
    np.testing.assert_allclose(alpha, a[0], rtol=1e-12)
    # a weight of 0 switches a field off the same way
    a[1] = 0.5
    rgb, alpha = mix_extinction(c, a, [1.0, 0.0])
    np.testing.assert_allclose(rgb, c[0], rtol=1e-12)
    np.testing.assert_allclose(alpha, a[0], rtol=1e-12)


def test_weight_scales_density():
    rgb, a = mix_extinction([[[1, 0, 0]]], [[0.4]], [2.0])
    assert a[0] == pytest.approx(1 - 0.6 ** 2)


def test_opaque_and_empty_edge_cases_no_nan():
    c = np.array([[[1, 0, 0]], [[0, 0, 1]], [[0, 1, 0]]], float)
    rgb, a = mix_extinction(c, [[1.0], [1.0], [0.3]], [1.0, 3.0, 1.0])
    np.testing.assert_allclose(rgb[0], [0.25, 0, 0.75])  # weighted among the opaque only
    assert a[0] == 1.0
    rgb, a = mix_extinction(c, [[0.0], [0.0], [0.0]])
    np.testing.assert_array_equal(rgb, 0.0)
    assert a[0] == 0.0
    rgb, a = mix_extinction(c, [[1.0], [0.0], [0.0]], [0.0, 1.0, 1.0])  # opaque but off
    assert a[0] == 0.0 and not np.any(np.isnan(rgb))
    rgb, a = mix_extinction(c[:2], [[1e-300], [1 - 1e-16]])
    assert np.all(np.isfinite(rgb)) and np.isfinite(a[0])


def test_optical_depth_matches_opacity_correction():
    a, ratio = 0.3, 0.37
    assert -math.expm1(-optical_depth(a, ratio)) == pytest.approx(1 - (1 - a) ** ratio, rel=1e-14)
    assert optical_depth(1.0, 0.5) == math.inf and optical_depth(-0.1, 1.0) == 0.0


@njit(cache=True)
def _stream(c, a, w):
    acc = np.zeros(ACC_SIZE)
    mix_reset(acc)
    for i in range(a.shape[0]):
        mix_add(acc, c[i, 0], c[i, 1], c[i, 2], -math.log1p(-a[i]) if a[i] < 1 else math.inf, w[i])
    return mix_result(acc)


def test_streaming_accumulator_equals_array_form_and_combine_two():
    rng = np.random.default_rng(11)
    for _ in range(50):
        n = rng.integers(1, 5)
        c = rng.uniform(0, 1, (n, 3))
        a = rng.uniform(0, 1, n)
        w = rng.uniform(0, 2, n)
        got = np.array(_stream(c, a, w))
        rgb, alpha = mix_extinction(c[:, None, :], a[:, None], w)
        np.testing.assert_allclose(got, [*rgb[0], alpha[0]], rtol=1e-12, atol=1e-15)
        if n == 2:
            two = combine_two(*c[0], a[0], *c[1], a[1])
            rgb, alpha = mix_extinction(c[:, None, :], a[:, None])
            np.testing.assert_allclose(two, [*rgb[0], alpha[0]], rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("kw, match", [
    (dict(colors=np.zeros((2, 3)), alphas=np.zeros((2, 1))), "colors must have shape"),
    (dict(colors=np.zeros((2, 1, 3)), alphas=np.zeros((2, 1)), weights=[1]), "weights must be 2"),
    (dict(colors=np.zeros((2, 1, 3)), alphas=np.zeros((2, 1)), weights=[1, -1]), "weights"),
    (dict(colors=np.zeros((1, 1, 3)), alphas=np.full((1, 1), np.nan)), "NaN"),
])
def test_bad_input(kw, match):
    with pytest.raises(ValueError, match=match):
        mix_extinction(**kw)


# --------------------------------------------------------------------------- in the renderer

def _two_field_ts(v1=0.25, v2=0.75):
    from volpipe import Grid, Timestep, Volume
    grid = Grid((11, 9, 13), (0.0, 0.0, 0.0), (1.0, 1.25, 0.8))
    return Timestep({"a": Volume(np.full(grid.shape, v1, np.float32), grid, name="a"),
                     "b": Volume(np.full(grid.shape, v2, np.float32), grid, name="b")})


def _mix_scene(a1, a2, w2=1.0, step=0.5):
    from volpipe import Scene
    return Scene.from_dict({
        "fields": ["a", "b"], "image": {"width": 8, "height": 6},
        "camera": {"projection": "orthographic", "position": [5.0, 5.0, 100.0],
                   "focal_point": [5.0, 5.0, 4.8], "view_up": [0, 1, 0], "parallel_scale": 3.0},
        "render": {"precision": "float64", "early_termination": 1.0, "step": step},
        "transfer": {"a": {"range": [0, 1], "color": [0.1, 0.3, 0.9], "opacity": [[0, a1], [1, a1]]},
                     "b": {"range": [0, 1], "color": [0.8, 0.5, 0.1], "opacity": [[0, a2], [1, a2]],
                           "weight": w2}}})


@pytest.mark.parametrize("step", [0.1, 0.5, 2.3])
def test_two_constant_fields_render_the_closed_form_of_summed_extinction(step):
    import volpipe
    ts = _two_field_ts()
    a1, a2, w2 = 0.2, 0.05, 1.5
    res = volpipe.render(_mix_scene(a1, a2, w2, step), ts)
    # orthographic view along −z, every pixel inside the x-y face: chord = z extent
    L = ts.grid.extent[2]
    unit = ts.grid.min_spacing
    s1, s2 = -np.log(1 - a1) / unit, -w2 * np.log(1 - a2) / unit
    alpha = 1 - np.exp(-(s1 + s2) * L)
    colour = (s1 * np.array([0.1, 0.3, 0.9]) + s2 * np.array([0.8, 0.5, 0.1])) / (s1 + s2)
    inside = np.ones(res.rgba.shape[:2], bool)
    np.testing.assert_allclose(res.rgba[..., 3][inside], alpha, rtol=1e-9)
    got = res.rgba[..., :3][inside]
    np.testing.assert_allclose(got, np.broadcast_to(alpha * colour, got.shape), rtol=1e-9)


def test_zero_opacity_field_changes_nothing_in_the_render():
    import volpipe
    from volpipe import Scene
    ts = _two_field_ts()
    both = volpipe.render(_mix_scene(0.2, 0.0), ts).rgba
    d = _mix_scene(0.2, 0.0).to_dict()
    d["transfer"].pop("b")
    d["fields"] = ["a"]
    alone = volpipe.render(Scene.from_dict(d), ts.select(["a"])).rgba
    np.testing.assert_allclose(both, alone, rtol=1e-12, atol=0)
