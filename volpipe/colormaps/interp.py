"""VTK's transfer-function interpolation, vectorised: colour (``vtkColorTransferFunction``)
and opacity (``vtkPiecewiseFunction``) between control points.

Both classes share one segment rule. A node holds ``x``, a value, and the *midpoint* m
and *sharpness* k of the segment that starts at it. Between nodes ``x1 < x2`` the
position ``s = (q − x1) / (x2 − x1)`` is remapped so the halfway value falls at m
(``s/(2m)`` below m, ``½ + ½ (s − m)/(1 − m)`` above; m is kept in [1e-5, 1 − 1e-5]); then

* k < 0.01: linear interpolation at s;
* otherwise s is pushed away from ½ (``½ (2s)^(1+10k)`` below ½, mirrored above) and a
  cubic Hermite with both end slopes ``(1 − k)(v2 − v1)`` is evaluated, clipped to the
  segment's values (opacity) or to [0, 1] (colour);
* colour only: k > 0.99 is a step at the midpoint (opacity keeps the Hermite form, as
  ``vtkPiecewiseFunction::GetTable`` does).

Colour is interpolated in one ``space``: ``rgb`` (the node values), ``hsv`` (hue taking
the short way round), ``lab`` (CIELab, with VTK's sRGB↔XYZ matrices and white point
0.9505, 1, 1.089), ``diverging`` (Moreland's Msh, a white/grey point inserted between two
saturated endpoints of distinct hue, with his hue spin towards unsaturated ends; the
Hermite form is not used, as in VTK) or ``step`` (each segment takes its right node's
colour). Node colours are display (sRGB-encoded) values, as VTK and ParaView treat them.
Beyond the first / last node both functions clamp to the end values. Positions are
whatever units the caller uses (data values, or log10 of them for a log scale).
``tests/test_colormaps_presets.py`` compares every branch with VTK's own classes.
"""
from __future__ import annotations

import numpy as np

__all__ = ["SPACES", "color_function", "piecewise_function", "rgb_to_lab", "lab_to_rgb",
           "rgb_to_hsv", "hsv_to_rgb"]

#: Colour spaces volpipe interpolates in (VTK's names, lower-cased).
SPACES = ("rgb", "hsv", "lab", "diverging", "step")
_EPS_MID = 1e-5
_WHITE = np.array([0.9505, 1.0, 1.089])
_RGB2XYZ = np.array([[0.4124, 0.3576, 0.1805], [0.2126, 0.7152, 0.0722], [0.0193, 0.1192, 0.9505]])
_XYZ2RGB = np.array([[3.2406, -1.5372, -0.4986], [-0.9689, 1.8758, 0.0415], [0.0557, -0.2040, 1.0570]])


# -- colour conversions (VTK's vtkMath constants, so results match VTK to round-off) -----------
def rgb_to_lab(rgb) -> np.ndarray:
    """sRGB-encoded RGB → CIELab with VTK's constants (vtkMath::RGBToLab).

    Parameters
    ----------
    rgb : array_like, shape (..., 3)
        sRGB-encoded values in [0, 1].

    Returns
    -------
    numpy.ndarray, shape (..., 3), float64
        L* in [0, 100], a*, b*, against VTK's white (0.9505, 1, 1.089).
    """
    c = np.asarray(rgb, dtype=np.float64)
    lin = np.where(c > 0.04045, ((np.maximum(c, 0.04045) + 0.055) / 1.055) ** 2.4, c / 12.92)
    v = (lin @ _RGB2XYZ.T) / _WHITE
    f = np.where(v > 0.008856, np.cbrt(np.maximum(v, 0.0)), 7.787 * v + 16.0 / 116.0)
    return np.stack([116.0 * f[..., 1] - 16.0, 500.0 * (f[..., 0] - f[..., 1]),
                     200.0 * (f[..., 1] - f[..., 2])], axis=-1)


def lab_to_rgb(lab) -> np.ndarray:
    """CIELab → sRGB-encoded RGB as vtkMath::LabToRGB.

    Parameters
    ----------
    lab : array_like, shape (..., 3)
        L* in [0, 100], a*, b* (VTK's white point).

    Returns
    -------
    numpy.ndarray, shape (..., 3), float64
        sRGB-encoded values in [0, 1]: out-of-gamut colours are scaled down by their
        largest channel and negative channels set to 0.
    """
    lab = np.asarray(lab, dtype=np.float64)
    fy = (lab[..., 0] + 16.0) / 116.0
    f = np.stack([lab[..., 1] / 500.0 + fy, fy, fy - lab[..., 2] / 200.0], axis=-1)
    f3 = f ** 3
    xyz = np.where(f3 > 0.008856, f3, (f - 16.0 / 116.0) / 7.787) * _WHITE
    lin = xyz @ _XYZ2RGB.T
    enc = np.where(lin > 0.0031308, 1.055 * np.maximum(lin, 0.0031308) ** (1 / 2.4) - 0.055,
                   12.92 * lin)
    top = enc.max(axis=-1, keepdims=True)
    enc = np.where(top > 1.0, enc / np.where(top > 1.0, top, 1.0), enc)
    return np.maximum(enc, 0.0)


def rgb_to_hsv(rgb) -> np.ndarray:
    """RGB → HSV as vtkMath::RGBToHSV.

    Parameters
    ----------
    rgb : array_like, shape (..., 3)
        Values in [0, 1] (whatever encoding; HSV is taken of the numbers as given).

    Returns
    -------
    numpy.ndarray, shape (..., 3), float64
        Hue in [0, 1) (grey has hue 0), saturation and value in [0, 1].
    """
    c = np.asarray(rgb, dtype=np.float64)
    r, g, b = c[..., 0], c[..., 1], c[..., 2]
    cmax, cmin = c.max(axis=-1), c.min(axis=-1)
    v = cmax
    s = np.where(v > 0, (cmax - cmin) / np.where(v > 0, cmax, 1.0), 0.0)
    d = np.where(s > 0, cmax - cmin, 1.0)
    h = np.where(r == cmax, (g - b) / d / 6.0,
                 np.where(g == cmax, 1 / 3 + (b - r) / d / 6.0, 2 / 3 + (r - g) / d / 6.0))
    h = np.where(h < 0, h + 1.0, h)
    return np.stack([np.where(s > 0, h, 0.0), s, v], axis=-1)


def hsv_to_rgb(hsv) -> np.ndarray:
    """HSV → RGB, the sextant rule of vtkMath::HSVToRGB.

    Parameters
    ----------
    hsv : array_like, shape (..., 3)
        Hue in [0, 1], saturation and value in [0, 1].

    Returns
    -------
    numpy.ndarray, shape (..., 3), float64
        RGB in [0, 1].
    """
    hsv = np.asarray(hsv, dtype=np.float64)
    h, s, v = hsv[..., 0], hsv[..., 1], hsv[..., 2]
    six = 1.0 / 6.0
    one, zero = np.ones_like(h), np.zeros_like(h)
    conds = [(h > six) & (h <= 2 * six), (h > 2 * six) & (h <= 0.5), (h > 0.5) & (h <= 4 * six),
             (h > 4 * six) & (h <= 5 * six), (h > 5 * six) & (h <= 1.0)]
    r = np.select(conds, [(2 * six - h) / six, zero, zero, (h - 4 * six) / six, one], one)
    g = np.select(conds, [one, one, (4 * six - h) / six, zero, zero], h / six)
    b = np.select(conds, [zero, (h - 2 * six) / six, one, one, (1.0 - h) / six], zero)
    rgb = np.stack([r, g, b], axis=-1)
    return (s[..., None] * rgb + (1.0 - s[..., None])) * v[..., None]


# -- the segment rule --------------------------------------------------------------------------
def _check_nodes(x, values, mid, sharp, width):
    x = np.asarray(x, dtype=np.float64).ravel()
    vals = np.asarray(values, dtype=np.float64).reshape(len(x), width)
    n = len(x)
    if n == 0:
        raise ValueError("transfer function: expected at least one node, got none")
    if np.any(np.diff(x) < 0):
        raise ValueError(f"transfer function: node positions must not decrease, got {x.tolist()}")
    mid = np.full(n, 0.5) if mid is None else np.broadcast_to(np.asarray(mid, float), (n,))
    sharp = np.zeros(n) if sharp is None else np.broadcast_to(np.asarray(sharp, float), (n,))
    return x, vals, mid, sharp


def _segments(x, q, side):
    """Per query: index j of the segment's right node (clipped into 1..n-1), the fraction s
    of the way from node j−1 to node j, and masks of queries before / after the nodes.
    ``side``: "left" finds the first node at or right of q (vtkColorTransferFunction's walk),
    "right" the first strictly right of it (vtkPiecewiseFunction's upper bound)."""
    n = len(x)
    hi = np.searchsorted(x, q, side=side)
    below, above = hi == 0, hi == n
    j = np.clip(hi, 1, max(n - 1, 1))
    x1, x2 = x[j - 1], x[j]
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(x2 != x1, (q - x1) / np.where(x2 != x1, x2 - x1, 1.0), 0.0)
    return j, s, below, above


def _midpoint(s, m):
    m = np.clip(m, _EPS_MID, 1.0 - _EPS_MID)
    return np.where(s < m, 0.5 * s / m, 0.5 + 0.5 * (s - m) / (1.0 - m))


def _sharpen(s, k):
    e = 1.0 + 10.0 * k
    lo = 0.5 * np.power(np.maximum(2.0 * s, 0.0), e)
    hi = 1.0 - 0.5 * np.power(np.maximum(2.0 * (1.0 - s), 0.0), e)
    return np.where(s < 0.5, lo, np.where(s > 0.5, hi, s))


def _hermite(s, v1, v2, k):
    """Cubic Hermite from v1 to v2 with end slopes (1 − k)(v2 − v1); s, k (m,), v (m, c)."""
    ss, sss = s * s, s * s * s
    h1, h2 = 2 * sss - 3 * ss + 1, -2 * sss + 3 * ss
    h34 = (sss - 2 * ss + s) + (sss - ss)
    t = (1.0 - k)[:, None] * (v2 - v1)
    return h1[:, None] * v1 + h2[:, None] * v2 + h34[:, None] * t


def piecewise_function(x, y, q, *, midpoint=None, sharpness=None) -> np.ndarray:
    """Values of a ``vtkPiecewiseFunction`` (clamping on) at positions q.

    Parameters
    ----------
    x, y : (n,) array_like
        Node positions (non-decreasing) and values.
    q : array_like, any shape
        Query positions, in the units of x.
    midpoint, sharpness : (n,) array_like, optional
        Per node (its segment to the right), defaults 0.5 and 0.

    Returns
    -------
    numpy.ndarray, float64, shape of q
    """
    x, yv, mid, sharp = _check_nodes(x, y, midpoint, sharpness, 1)
    yv = yv[:, 0]
    qq = np.asarray(q, dtype=np.float64)
    flat = qq.ravel()
    if len(x) == 1:
        return np.full(qq.shape, yv[0])
    # vtkPiecewiseFunction finds the first node strictly right of q (upper bound)
    j, s, below, above = _segments(x, flat, "right")
    y1, y2, k = yv[j - 1], yv[j], sharp[j - 1]
    s = _midpoint(s, mid[j - 1])
    linear = (1.0 - s) * y1 + s * y2
    sh = _sharpen(s, k)
    cub = _hermite(sh, y1[:, None], y2[:, None], k)[:, 0]
    cub = np.clip(cub, np.minimum(y1, y2), np.maximum(y1, y2))
    out = np.where(k < 0.01, linear, cub)
    out = np.where(below, yv[0], np.where(above, yv[-1], out))
    return out.reshape(qq.shape)


def _diverging(s, rgb1, rgb2):
    """Moreland's Msh interpolation (vtkColorTransferFunction's Diverging), per row."""
    def to_msh(rgb):
        lab = rgb_to_lab(rgb)
        m = np.linalg.norm(lab, axis=-1)
        sat = np.where(m > 0.001, np.arccos(np.clip(lab[:, 0] / np.where(m > 0.001, m, 1.0), -1, 1)), 0.0)
        hue = np.where(sat > 0.001, np.arctan2(lab[:, 2], lab[:, 1]), 0.0)
        return np.stack([m, sat, hue], axis=-1)

    def angle_diff(a1, a2):  # signed smallest difference a1 − a2, in [−π, π]
        d = np.fmod(a1 - a2, 2 * np.pi)
        d = np.where(d > np.pi, 2 * np.pi - d, d)  # VTK's folding (not a true wrap)
        return np.where(d < -np.pi, d + 2 * np.pi, d)

    def adjust_hue(msh, unsat_m):
        m, sat, hue = msh[:, 0], msh[:, 1], msh[:, 2]
        with np.errstate(invalid="ignore", divide="ignore"):
            spin = sat * np.sqrt(np.maximum(unsat_m ** 2 - m ** 2, 0.0)) / (m * np.sin(sat))
        spun = np.where(hue > -0.3 * np.pi, hue + spin, hue - spin)
        return np.where(m >= unsat_m - 0.1, hue, spun)

    m1, m2 = to_msh(rgb1), to_msh(rgb2)
    s = np.asarray(s, dtype=np.float64).copy()
    split = (m1[:, 1] > 0.05) & (m2[:, 1] > 0.05) & (np.abs(angle_diff(m1[:, 2], m2[:, 2])) > 0.33 * np.pi)
    mmid = np.maximum(np.maximum(m1[:, 0], m2[:, 0]), 88.0)
    white = np.stack([mmid, np.zeros_like(mmid), np.zeros_like(mmid)], axis=-1)
    first = split & (s < 0.5)
    second = split & ~(s < 0.5)
    m2 = np.where(first[:, None], white, m2)
    m1 = np.where(second[:, None], white, m1)
    s = np.where(first, 2.0 * s, np.where(second, 2.0 * s - 1.0, s))
    fix1 = (m1[:, 1] < 0.05) & (m2[:, 1] > 0.05)
    fix2 = (m2[:, 1] < 0.05) & (m1[:, 1] > 0.05)
    m1[:, 2] = np.where(fix1, adjust_hue(m2, m1[:, 0]), m1[:, 2])
    m2[:, 2] = np.where(fix2, adjust_hue(m1, m2[:, 0]), m2[:, 2])
    mm = (1 - s) * m1[:, 0] + s * m2[:, 0]
    ss = (1 - s) * m1[:, 1] + s * m2[:, 1]
    hh = m1[:, 2] + s * angle_diff(m2[:, 2], m1[:, 2])
    lab = np.stack([mm * np.cos(ss), mm * np.sin(ss) * np.cos(hh), mm * np.sin(ss) * np.sin(hh)], axis=-1)
    return lab_to_rgb(lab)


def color_function(x, rgb, q, *, space: str = "rgb", midpoint=None, sharpness=None) -> np.ndarray:
    """Colours of a ``vtkColorTransferFunction`` (clamping on) at positions q.

    Parameters
    ----------
    x : (n,) array_like
        Node positions, non-decreasing (a repeated position is a jump).
    rgb : (n, 3) array_like
        Node colours, sRGB-encoded in [0, 1].
    q : array_like, any shape
        Query positions, in the units of x.
    space : {"rgb", "hsv", "lab", "diverging", "step"}
        Interpolation space (see the module docstring).
    midpoint, sharpness : (n,) array_like, optional
        Per node, defaults 0.5 and 0.

    Returns
    -------
    numpy.ndarray, float64, shape q.shape + (3,)
        sRGB-encoded colours.
    """
    if space not in SPACES:
        raise ValueError(f"colour space {space!r}: expected one of {list(SPACES)}")
    x, cols, mid, sharp = _check_nodes(x, rgb, midpoint, sharpness, 3)
    qq = np.asarray(q, dtype=np.float64)
    flat = qq.ravel()
    if len(x) == 1:
        return np.broadcast_to(cols[0], qq.shape + (3,)).copy()
    # vtkColorTransferFunction walks to the first node at or right of q (lower bound)
    j, s, below, above = _segments(x, flat, "left")
    c1, c2, k = cols[j - 1], cols[j], sharp[j - 1]
    s = _midpoint(s, mid[j - 1])
    sh = np.where(k < 0.01, s, _sharpen(s, k))
    herm = (k >= 0.01)[:, None]
    if space == "rgb":
        out = np.where(herm, np.clip(_hermite(sh, c1, c2, k), 0, 1), (1 - s)[:, None] * c1 + s[:, None] * c2)
    elif space == "step":
        out = c2.copy()
    elif space == "lab":
        l1, l2 = rgb_to_lab(c1), rgb_to_lab(c2)
        lin = (1 - s)[:, None] * l1 + s[:, None] * l2
        out = lab_to_rgb(np.where(herm, _hermite(sh, l1, l2, k), lin))
    elif space == "hsv":
        h1, h2 = rgb_to_hsv(c1), rgb_to_hsv(c2)
        wrap = np.abs(h1[:, 0] - h2[:, 0]) > 0.5  # go the short way round the hue circle
        first = h1[:, 0] > h2[:, 0]
        h1[:, 0] -= np.where(wrap & first, 1.0, 0.0)
        h2[:, 0] -= np.where(wrap & ~first, 1.0, 0.0)
        lin = (1 - s)[:, None] * h1 + s[:, None] * h2
        hsv = np.where(herm, _hermite(sh, h1, h2, k), lin)
        hsv[:, 0] = np.where(hsv[:, 0] < 0, hsv[:, 0] + 1.0, hsv[:, 0])
        out = hsv_to_rgb(hsv)
    else:
        out = _diverging(sh, c1, c2)
    out = np.where(herm, np.clip(out, 0.0, 1.0), out)
    # sharpness > 0.99: a step at the midpoint, in every space
    out = np.where((k > 0.99)[:, None], np.where((s < 0.5)[:, None], c1, c2), out)
    out = np.where(below[:, None], cols[0], out)  # at or before the first node
    out = np.where(above[:, None], cols[-1], out)
    return out.reshape(qq.shape + (3,))
