"""Naive reference: a baked (value x |grad f|) table of a 2-D transfer function.

The renderer evaluates 2-D transfer functions exactly per sample (``tf2d_eval``); this is
the table it does *not* use, kept as the measurement behind that choice (docs/shading.md,
"Exact evaluation vs. a baked table"): :func:`lut_error` measures a table against the exact
evaluation. It was part of volpipe.render.transfer2d, which nothing in the package used.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from volpipe.render.transfer2d import TransferFunction2D, evaluate, tf2d_eval


def _num(x, name, *, lo=None, lo_open=False):
    x = float(x)
    if not np.isfinite(x) or (lo is not None and (x < lo or (lo_open and x == lo))):
        raise ValueError(f"{name}: got {x!r}, expected a finite number" +
                         ("" if lo is None else f" {'>' if lo_open else '>='} {lo}"))
    return x


@njit(cache=True)
def _bake(levoy, tris, v0, v1, g1, nv, ng, out):
    # node-aligned: entry (i, j) holds the exact TF at value v0 + i·dv and
    # gradient j·dg, premultiplied (a·rgb, a) so that bilinear reads do not bleed
    # the colour of transparent entries.
    dv = (v1 - v0) / (nv - 1)
    dg = g1 / (ng - 1)
    for i in range(nv):
        for j in range(ng):
            r, g, b, a = tf2d_eval(levoy, tris, v0 + i * dv, j * dg)
            out[i, j, 0] = r * a
            out[i, j, 1] = g * a
            out[i, j, 2] = b * a
            out[i, j, 3] = a


@njit(cache=True, inline="always")
def lut_lookup(lut, f, gm, v0, v1, g1):
    """Bilinear read of a baked table (clamped at its edges).

    Returns (r, g, b, a): straight colour (0 where a = 0) and opacity per unit.
    """
    nv = lut.shape[0]
    ng = lut.shape[1]
    x = (np.float64(f) - v0) / (v1 - v0) * (nv - 1)
    y = np.float64(gm) / g1 * (ng - 1)
    if not (x > 0.0):
        x = 0.0
    if x > nv - 1:
        x = nv - 1.0
    if not (y > 0.0):
        y = 0.0
    if y > ng - 1:
        y = ng - 1.0
    i = min(int(x), nv - 2)
    j = min(int(y), ng - 2)
    tx = x - i
    ty = y - j
    w00 = (1.0 - tx) * (1.0 - ty)
    w10 = tx * (1.0 - ty)
    w01 = (1.0 - tx) * ty
    w11 = tx * ty
    pr = w00 * lut[i, j, 0] + w10 * lut[i + 1, j, 0] + w01 * lut[i, j + 1, 0] + w11 * lut[i + 1, j + 1, 0]
    pg = w00 * lut[i, j, 1] + w10 * lut[i + 1, j, 1] + w01 * lut[i, j + 1, 1] + w11 * lut[i + 1, j + 1, 1]
    pb = w00 * lut[i, j, 2] + w10 * lut[i + 1, j, 2] + w01 * lut[i, j + 1, 2] + w11 * lut[i + 1, j + 1, 2]
    a = w00 * lut[i, j, 3] + w10 * lut[i + 1, j, 3] + w01 * lut[i, j + 1, 3] + w11 * lut[i + 1, j + 1, 3]
    if a > 0.0:
        return pr / a, pg / a, pb / a, a
    return 0.0, 0.0, 0.0, 0.0


def bake_lut(tf: TransferFunction2D, *, value_range, gradient_max, bins=(256, 256)) -> np.ndarray:
    """Bake the exact TF to a node-aligned table.

    Parameters
    ----------
    value_range : (v0, v1) — values of the first and last row (v0 < v1)
    gradient_max : float — |∇f| of the last column (> 0); the first is 0
    bins : (nv, ng) — table size, each ≥ 2

    Returns
    -------
    float32 array (nv, ng, 4): **premultiplied** (a·r, a·g, a·b, a); read it with
    :func:`lut_lookup` (bilinear, clamped), which returns straight colour.
    """
    v0, v1 = (_num(x, "value_range") for x in value_range)
    if not v1 > v0:
        raise ValueError(f"bake_lut: value_range must have v0 < v1, got {value_range!r}")
    g1 = _num(gradient_max, "gradient_max", lo=0.0, lo_open=True)
    nv, ng = (int(b) for b in bins)
    if nv < 2 or ng < 2:
        raise ValueError(f"bake_lut: bins must be two integers >= 2, got {bins!r}")
    out = np.empty((nv, ng, 4), dtype=np.float32)
    _bake(tf.levoy_array(), tf.triangle_array(), v0, v1, g1, nv, ng, out)
    return out


@njit(cache=True)
def _lookup_arrays(lut, f, gm, v0, v1, g1, out):
    for j in range(f.shape[0]):
        r, g, b, a = lut_lookup(lut, f[j], gm[j], v0, v1, g1)
        out[j, 0] = r
        out[j, 1] = g
        out[j, 2] = b
        out[j, 3] = a


def lut_error(tf: TransferFunction2D, *, value_range, gradient_max, bins=(256, 256),
              gradient_min=0.0, n_samples=200_000, seed=0) -> dict:
    """Measure a baked table against the exact evaluation.

    The table spans ``value_range × [0, gradient_max]``; the error is measured at
    ``n_samples`` uniform random points of ``value_range × [gradient_min,
    gradient_max]`` (raise ``gradient_min`` to see the error away from the apexes
    of the wedges). Returns the mean and maximum absolute opacity error, the 99th
    percentile, and the fraction of points whose opacity differs by more than 0.01.
    """
    v0, v1 = value_range
    lut = bake_lut(tf, value_range=value_range, gradient_max=gradient_max, bins=bins)
    rng = np.random.default_rng(seed)
    f = rng.uniform(v0, v1, n_samples)
    g = rng.uniform(gradient_min, gradient_max, n_samples)
    exact = evaluate(tf, f, g)[:, 3]
    got = np.empty((n_samples, 4))
    _lookup_arrays(lut, f, g, float(v0), float(v1), float(gradient_max), got)
    err = np.abs(got[:, 3] - exact)
    return {"bins": tuple(bins), "mean_abs": float(err.mean()), "max_abs": float(err.max()),
            "p99_abs": float(np.quantile(err, 0.99)), "frac_over_0.01": float((err > 0.01).mean())}
