"""Gradients: Numba kernel vs numpy.gradient, analytic fields, anisotropic spacing."""
from __future__ import annotations

import numpy as np
import pytest

from volpipe import Grid, Volume
from volpipe.render.gradient import gradient, gradient_magnitude, magnitude

from naive_shading import gradient as naive_gradient

SPACING = (0.5, 2.0, 1.25)  # (dx, dy, dz), deliberately anisotropic


def _coords(shape, spacing, origin=(0.0, 0.0, 0.0)):
    nz, ny, nx = shape
    z = origin[2] + spacing[2] * np.arange(nz)
    y = origin[1] + spacing[1] * np.arange(ny)
    x = origin[0] + spacing[0] * np.arange(nx)
    return np.meshgrid(z, y, x, indexing="ij")  # Z, Y, X


def test_matches_numpy_gradient_on_random_volume():
    rng = np.random.default_rng(1)
    f = rng.normal(size=(7, 9, 11)).astype(np.float32)
    g = gradient(f, spacing=SPACING)
    assert g.shape == (3, 7, 9, 11) and g.dtype == np.float32
    np.testing.assert_allclose(g, naive_gradient(f, SPACING), rtol=1e-6, atol=1e-6)
    g64 = gradient(f, spacing=SPACING, dtype=np.float64)
    np.testing.assert_allclose(g64, naive_gradient(f, SPACING), rtol=1e-12, atol=1e-12)


def test_linear_ramp_is_exact_everywhere_including_borders():
    Z, Y, X = _coords((6, 8, 10), SPACING, origin=(-3.0, 1.0, 2.0))
    a, b, c = 0.7, -1.3, 2.5
    f = (a * X + b * Y + c * Z + 4.0)
    g = gradient(f.astype(np.float64), spacing=SPACING, dtype=np.float64)
    np.testing.assert_allclose(g[0], a, rtol=0, atol=1e-12)
    np.testing.assert_allclose(g[1], b, rtol=0, atol=1e-12)
    np.testing.assert_allclose(g[2], c, rtol=0, atol=1e-12)
    np.testing.assert_allclose(gradient_magnitude(f, spacing=SPACING, dtype=np.float64),
                               np.sqrt(a * a + b * b + c * c), rtol=1e-12)


def _sphere_errors(spacing, extent=(20.0, 42.0, 40.0)):
    """Max angle error (1 − cos) and |∇r| error on the shell 6 < r < 12 of a distance field."""
    shape = tuple(int(round(e / s)) + 1 for e, s in zip(extent[::-1], spacing[::-1]))
    Z, Y, X = _coords(shape, spacing)
    cx, cy, cz = extent[0] / 2, extent[1] / 2, extent[2] / 2
    r = np.sqrt((X - cx) ** 2 + (Y - cy) ** 2 + (Z - cz) ** 2)
    vol = Volume(r, Grid((shape[2], shape[1], shape[0]), spacing=spacing))
    g = gradient(vol, dtype=np.float64)
    gm = np.linalg.norm(g, axis=0)
    inner = (r > 6.0) & (r < 12.0)
    radial = np.stack([(X - cx), (Y - cy), (Z - cz)]) / np.where(r > 0, r, 1)
    cosang = (g * radial).sum(0)[inner] / gm[inner]
    return float((1 - cosang).max()), float(np.abs(gm[inner] - 1).max())


def test_sphere_distance_field_normals_are_radial():
    ang, mag = _sphere_errors(SPACING)
    assert ang < 1e-3  # normals radial to < 2.6°
    assert mag < 0.02  # |∇r| = 1 up to the O(h²/r²) central-difference error
    # second-order convergence: halving every spacing cuts both errors by ~4
    ang2, mag2 = _sphere_errors(tuple(s / 2 for s in SPACING))
    assert mag / mag2 > 3.0 and ang / ang2 > 3.0  # measured 3.5 and 13


def test_constant_field_has_zero_gradient_not_nan():
    f = np.full((4, 5, 6), 3.0, dtype=np.float32)
    g = gradient(f, spacing=SPACING)
    assert np.all(g == 0) and not np.any(np.isnan(g))
    assert np.all(gradient_magnitude(f) == 0)


def test_single_point_axis_has_zero_derivative():
    rng = np.random.default_rng(2)
    f = rng.normal(size=(1, 5, 6)).astype(np.float32)
    g = gradient(f, spacing=SPACING)
    assert np.all(g[2] == 0)
    np.testing.assert_allclose(g, naive_gradient(f, SPACING), atol=1e-6)


def test_magnitude_of_gradient_matches_fused_kernel():
    rng = np.random.default_rng(3)
    f = rng.normal(size=(5, 6, 7)).astype(np.float32)
    np.testing.assert_allclose(magnitude(gradient(f, spacing=SPACING)),
                               gradient_magnitude(f, spacing=SPACING), rtol=1e-6)


def test_large_magnitude_values_keep_precision():
    # prs-like values: float32 1e9 with small differences; differences formed in float64
    f = (1e9 + np.arange(10, dtype=np.float64) * 64.0)[None, None, :].repeat(3, 0).repeat(3, 1)
    g = gradient(f.astype(np.float32), spacing=(2.0, 1.0, 1.0))
    np.testing.assert_allclose(g[0], 32.0, rtol=1e-6)


@pytest.mark.parametrize("bad, match", [
    (np.zeros((3, 3)), "3-D"),
    (np.array([[["a"]]]), "numeric"),
])
def test_bad_data(bad, match):
    with pytest.raises(ValueError, match=match):
        gradient(bad)


@pytest.mark.parametrize("spacing", [(1, 1), (1, 0, 1), (1, -1, 1), (1, np.nan, 1)])
def test_bad_spacing(spacing):
    with pytest.raises(ValueError, match="spacing"):
        gradient(np.zeros((2, 2, 2)), spacing=spacing)


def test_spacing_with_volume_is_an_error():
    with pytest.raises(ValueError, match="carries its own spacing"):
        gradient(Volume(np.zeros((2, 2, 2))), spacing=(1, 1, 1))


def test_bad_dtype():
    with pytest.raises(ValueError, match="dtype"):
        gradient(np.zeros((2, 2, 2)), dtype=np.int32)


def test_magnitude_bad_shape():
    with pytest.raises(ValueError, match=r"\(3, nz, ny, nx\)"):
        magnitude(np.zeros((2, 2, 2)))


def test_out_parameter_writes_in_place():
    rng = np.random.default_rng(9)
    f = rng.normal(size=(4, 5, 6)).astype(np.float32)
    stack = np.zeros((6, 4, 5, 6), np.float32)
    res = gradient(f, spacing=SPACING, out=stack[3:6])
    assert res is not None and np.shares_memory(res, stack)
    np.testing.assert_allclose(stack[3:6], gradient(f, spacing=SPACING))
    assert np.all(stack[:3] == 0)
    with pytest.raises(ValueError, match="out must be"):
        gradient(f, out=np.zeros((3, 4, 5, 5), np.float32))
