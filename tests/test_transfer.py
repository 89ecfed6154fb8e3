"""Transfer functions: primitives at hand-computed points, log10 rule, baked LUT columns."""
from __future__ import annotations

import math

import numpy as np
import pytest

from volpipe.render.transfer import LUT_SIZE, SIGMA_MAX, TransferError, TransferFunction


def tf(**kw):
    d = {"range": (0.0, 10.0), "color": (0.2, 0.4, 0.6)}
    d.update(kw)
    return TransferFunction(**d)


def test_control_points_and_primitives():
    t = tf(opacity=((2.0, 0.0), (6.0, 0.4)))
    assert t.opacity_of([0.0, 2.0, 4.0, 6.0, 9.0]) == pytest.approx([0, 0, 0.2, 0.4, 0.4])
    g = tf(primitives=({"type": "gaussian", "center": 5.0, "width": 2.0, "height": 0.5},))
    assert g.opacity_of(7.0) == pytest.approx(0.5 * math.exp(-0.5))
    t2 = tf(primitives=({"type": "tent", "center": 5.0, "width": 2.0, "height": 0.8},))
    assert t2.opacity_of([3.0, 4.0, 5.0, 6.5, 8.0]) == pytest.approx([0, 0.4, 0.8, 0.2, 0])
    st = tf(primitives=({"type": "step", "at": 4.0, "height": 0.3},
                        {"type": "step", "at": 1.0, "height": 0.2, "direction": "down"}))
    assert st.opacity_of([0.5, 2.0, 4.0, 9.0]) == pytest.approx([0.2, 0, 0.3, 0.3])
    r = tf(primitives=({"type": "ramp", "start": 8.0, "end": 4.0, "height": 1.0},),
           opacity=((0.0, 0.5), (10.0, 0.5)))
    assert r.opacity_of([2.0, 6.0, 9.0]) == pytest.approx([1.0, 1.0, 0.5])  # sum, clipped


def test_log10_scale_and_nonpositive_rule():
    t = tf(range=(1.0, 1000.0), scale="log10", opacity=((1.0, 0.0), (1000.0, 0.9)))
    assert t.coordinate([1.0, 10.0, 100.0, 1000.0]) == pytest.approx([0, 1 / 3, 2 / 3, 1])
    assert t.coordinate([0.0, -5.0, 0.5]) == pytest.approx([0, 0, 0])  # <= 0: bottom of range
    assert t.opacity_of(100.0) == pytest.approx(0.6)
    w = tf(range=(1.0, 1000.0), scale="log10",
           primitives=({"type": "gaussian", "center": 10.0, "width": 1.0},))  # width in decades
    assert w.opacity_of(100.0) == pytest.approx(math.exp(-0.5))


def test_bake_columns():
    t = TransferFunction(range=(0.0, 1.0), colormap="gray", opacity=((0, 0.0), (1, 1.0)),
                         opacity_unit=2.0)
    lut = t.bake()
    assert lut.shape == (LUT_SIZE, 5) and LUT_SIZE >= 1024
    x = np.linspace(0, 1, LUT_SIZE)
    np.testing.assert_allclose(lut[:, 3], x, atol=1e-12)
    np.testing.assert_allclose(lut[1:-1, 4], -np.log1p(-x[1:-1]) / 2.0)
    assert lut[-1, 4] == SIGMA_MAX and lut[0, 4] == 0
    # gray is linear in sRGB, so linear RGB is the decoded ramp
    srgb = x
    lin = np.where(srgb <= 0.04045, srgb / 12.92, ((srgb + 0.055) / 1.055) ** 2.4)
    np.testing.assert_allclose(lut[:, 0], lin, atol=2e-3)


@pytest.mark.parametrize("kw,key", [
    ({"range": (1.0, 1.0)}, "range"),
    ({"range": (0.0, np.inf)}, "range"),
    ({"range": (0.0, 10.0), "scale": "log10"}, "range"),
    ({"scale": "ln"}, "scale"),
    ({"color": (1.5, 0, 0)}, "color"),
    ({"color": None, "colormap": "no_such_map"}, "colormap"),
    ({"opacity": ((1.0, 0.1), (1.0, 0.2))}, "opacity[1]"),
    ({"opacity": ((1.0, 1.1),)}, "opacity[0]"),
    ({"primitives": ({"type": "blob"},)}, "primitives[0].type"),
    ({"primitives": ({"type": "gaussian", "center": 1.0},)}, "primitives[0].width"),
    ({"primitives": ({"type": "tent", "center": 1.0, "width": -1.0},)}, "primitives[0].width"),
    ({"primitives": ({"type": "step", "at": 1.0, "direction": "left"},)}, "primitives[0].direction"),
    ({"primitives": ({"type": "ramp", "start": 1.0, "end": 1.0},)}, "primitives[0].end"),
    ({"primitives": ({"type": "step", "at": 1.0, "height": 2.0},)}, "primitives[0].height"),
    ({"primitives": ({"type": "step", "at": 1.0, "centre": 2.0},)}, "primitives[0]"),
    ({"opacity_unit": 0.0}, "opacity_unit"),
])
def test_bad_transfer_values_name_the_key(kw, key):
    with pytest.raises(TransferError) as e:
        tf(key="transfer.v02", **kw)
    assert f"transfer.v02.{key}" in str(e.value)
