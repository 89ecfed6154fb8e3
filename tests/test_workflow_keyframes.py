"""Keyframe interpolation and dotted key paths (volpipe.workflow.keyframes)."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from volpipe.workflow.keyframes import (KeyframeError, apply_overrides, ease, get_path,
                                        interpolate_keys, interpolate_value, scene_at, set_path)

KEYS = [
    {"timestep": 100, "set": {"camera.azimuth": 10.0, "image.background": [0.0, 0.0, 0.0],
                              "render.mode": "composite"}},
    {"timestep": 300, "set": {"camera.azimuth": 50.0, "image.background": [1.0, 0.5, 0.0],
                              "render.mode": "mip"}},
]


def test_values_at_keys_are_exact():
    assert interpolate_keys(KEYS, 100)["camera.azimuth"] == 10.0
    assert interpolate_keys(KEYS, 300)["camera.azimuth"] == 50.0
    assert interpolate_keys(KEYS, 300)["render.mode"] == "mip"


def test_held_outside_the_keys():
    assert interpolate_keys(KEYS, 0)["camera.azimuth"] == 10.0
    assert interpolate_keys(KEYS, 10**6)["camera.azimuth"] == 50.0
    assert interpolate_keys(KEYS, 0)["render.mode"] == "composite"


def test_linear_midpoint_and_quarter():
    v = interpolate_keys(KEYS, 200)
    assert v["camera.azimuth"] == pytest.approx(30.0)
    assert v["image.background"] == pytest.approx([0.5, 0.25, 0.0])
    assert interpolate_keys(KEYS, 150)["camera.azimuth"] == pytest.approx(20.0)


def test_smoothstep_easing_closed_form():
    # w = 1/4 -> 3w^2 - 2w^3 = 0.15625
    v = interpolate_keys(KEYS, 150, interpolation="smoothstep")
    assert v["camera.azimuth"] == pytest.approx(10.0 + 40.0 * 0.15625)
    assert ease(0.5, "smoothstep") == pytest.approx(0.5)


def test_step_holds_the_earlier_key():
    v = interpolate_keys(KEYS, 299, interpolation="step")
    assert v["camera.azimuth"] == 10.0
    assert interpolate_keys(KEYS, 300, interpolation="step")["camera.azimuth"] == 50.0


def test_strings_step_even_with_linear():
    assert interpolate_keys(KEYS, 299)["render.mode"] == "composite"


def test_key_order_does_not_matter():
    assert interpolate_keys(KEYS[::-1], 200) == interpolate_keys(KEYS, 200)


def test_path_only_in_some_keys_interpolates_between_those():
    keys = [{"timestep": 0, "set": {"a": 0.0}}, {"timestep": 10, "set": {"b": 1.0}},
            {"timestep": 20, "set": {"a": 2.0}}]
    v = interpolate_keys(keys, 5)
    assert v["a"] == pytest.approx(0.5)
    assert v["b"] == 1.0


def test_points_with_same_count_move():
    a = [[0.0, 0.0], [0.5, 1.0], [1.0, 0.0]]
    b = [[0.0, 0.0], [0.7, 1.0], [1.0, 0.0]]
    assert np.allclose(interpolate_value(a, b, 0.5), [[0.0, 0.0], [0.6, 1.0], [1.0, 0.0]])


def _interp(points, x):
    p = np.asarray(points, dtype=float)
    return np.interp(x, p[:, 0], p[:, 1])


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(0, 1), min_size=1, max_size=5), st.lists(st.floats(0, 1), min_size=1, max_size=5),
       st.lists(st.floats(0, 1), min_size=1, max_size=5), st.lists(st.floats(0, 1), min_size=1, max_size=5),
       st.floats(0, 1))
def test_points_with_different_counts_blend_the_functions(xa, ya, xb, yb, w):
    """Union resampling is exact: the result is (1-w) f_a + w f_b everywhere."""
    xa, xb = sorted(set(xa)), sorted(set(xb))  # control points have increasing values
    n, m = min(len(xa), len(ya)), min(len(xb), len(yb))
    a = [[x, y] for x, y in zip(xa[:n], ya[:n])]
    b = [[x, y] for x, y in zip(xb[:m], yb[:m])]
    if len(a) == len(b):
        b = b + [[b[-1][0] + 1.0, b[-1][1]]]
    out = interpolate_value(a, b, w)
    xs = np.linspace(-0.5, 2.5, 301)
    want = (1 - w) * _interp(a, xs) + w * _interp(b, xs)
    got = _interp(out, xs)
    assert np.allclose(got, want, atol=1e-9)


def test_mismatched_values_step():
    assert interpolate_value("a", "b", 0.3) == "a"
    assert interpolate_value([1, 2], [1, 2, 3], 0.99) == [1, 2]
    assert interpolate_value([1, 2], [1, 2, 3], 1.0) == [1, 2, 3]
    assert interpolate_value(True, False, 0.5) is True


def test_mappings_interpolate_key_by_key():
    a = {"type": "gaussian", "center": 0.2, "width": 0.1}
    b = {"type": "gaussian", "center": 0.6, "width": 0.3}
    out = interpolate_value(a, b, 0.5)
    assert out["center"] == pytest.approx(0.4) and out["width"] == pytest.approx(0.2)
    assert out["type"] == "gaussian"


def test_widget_centre_through_list_index_path():
    scene = {"transfer": {"prs": {"primitives": [{"type": "gaussian", "center": 1.0, "width": 0.2}]}}}
    kf = {"keys": [{"timestep": 0, "set": {"transfer.prs.primitives.0.center": 1.0}},
                   {"timestep": 10, "set": {"transfer.prs.primitives.0.center": 3.0}}]}
    out = scene_at(scene, 5, keyframes=kf)
    assert out["transfer"]["prs"]["primitives"][0]["center"] == pytest.approx(2.0)
    assert scene["transfer"]["prs"]["primitives"][0]["center"] == 1.0  # input not modified


def test_scene_at_overrides_then_keys():
    scene = {"render": {"step": 0.5}, "camera": {"azimuth": 0.0}}
    out = scene_at(scene, 200, overrides={"render.step": 1.0, "camera.azimuth": 99.0},
                   keyframes={"keys": KEYS})
    assert out["render"]["step"] == 1.0
    assert out["camera"]["azimuth"] == pytest.approx(30.0)  # keys win over overrides


def test_get_set_paths_and_errors():
    tree = {"a": {"b": [10, 20]}}
    assert get_path(tree, "a.b.1") == 20
    set_path(tree, "a.b.0", 5)
    set_path(tree, "x.y", 1)  # creates mappings
    assert tree == {"a": {"b": [5, 20]}, "x": {"y": 1}}
    with pytest.raises(KeyframeError, match=r"'a\.c'.*has no key 'c'|no key 'c'"):
        get_path(tree, "a.c")
    with pytest.raises(KeyframeError, match="index 5 out of range"):
        set_path(tree, "a.b.5", 1)
    with pytest.raises(KeyframeError, match="not valid"):
        apply_overrides(tree, {"a..b": 1})
    with pytest.raises(KeyframeError, match="cannot"):
        set_path(tree, "x.y.z", 1)


def test_bad_interpolation_name():
    with pytest.raises(KeyframeError, match="'cubic'.*linear"):
        interpolate_keys(KEYS, 1, interpolation="cubic")
