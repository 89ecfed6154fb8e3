"""Perceptual colour spaces used by the designer and the verifier (via colour-science).

All conversions start from **linear sRGB** in [0, 1] (the renderer's colour space) and go
through CIE XYZ (D65, Y of the sRGB white = 1). colour-science is used in its default
``"reference"`` domain-range scale, in which (measured with colour 0.4.7):

========== ==================== =========================== ===========================
space      input                output ranges               sRGB white / black
========== ==================== =========================== ===========================
CAM16UCS   XYZ in [0, 1]        J' in [0, 100], a', b'      J' = 100.0000 / 0.0
CIELab     XYZ in [0, 1]        L* in [0, 100], a*, b*      L* = 100 / 0
Oklab      XYZ in [0, 1]        L in [0, 1], a, b (≈ ±0.4)  L = 1.0000 / 0
========== ==================== =========================== ===========================

Never wrap these calls in ``colour.domain_range_scale('1')``: ``XYZ_to_CAM16UCS`` then
keeps its default adapting white ``XYZ_w`` on the 0–100 scale while XYZ stays on 0–1 and
J' comes out compressed (viridis 0.05–0.21 instead of 0.19–0.92 of full scale).

CAM16-UCS uses colour-science's default viewing conditions, those of IEC 61966-2-1
(sRGB: 64 lx ambient, L_A = 64/π·0.2 cd/m², Y_b = 20, average surround). Under these
conditions adaptation is incomplete (D < 1), so the sRGB greys are *not* at a' = b' = 0:
they drift from (−1.0, −0.6) at J' = 40 to (−1.9, −1.1) at J' = 100. The designer
therefore measures chroma and hue about the **neutral axis** (:func:`neutral_ab`), so that
"reducing chroma at constant lightness and hue" ends on the in-gamut grey of the same J'.
"""
from __future__ import annotations

import functools
from typing import Literal

import numpy as np

from ._srgb import linear_to_srgb, srgb_to_linear

Space = Literal["CAM16UCS", "CIELab", "Oklab"]
SPACES: tuple[str, ...] = ("CAM16UCS", "CIELab", "Oklab")

#: Lightness of white in each space's own units (the scale control points are given in).
LIGHTNESS_SCALE = {"CAM16UCS": 100.0, "CIELab": 100.0, "Oklab": 1.0}

# IEC 61966-2-1 primaries and D65 white, as colour-science defines them; Y(white) = 1.
_M_RGB_TO_XYZ = np.array([[0.4124, 0.3576, 0.1805],
                          [0.2126, 0.7152, 0.0722],
                          [0.0193, 0.1192, 0.9505]])
_M_XYZ_TO_RGB = np.linalg.inv(_M_RGB_TO_XYZ)
#: Relative luminance weights of linear sRGB (the greyscale a monochrome print sees).
LUMINANCE = _M_RGB_TO_XYZ[1].copy()
_WHITE_XY = np.array([0.3127, 0.3290])


def check_space(space: str) -> str:
    """Check a colour-space name.

    Parameters
    ----------
    space : str
        The name to check.

    Returns
    -------
    str
        ``space`` itself, if it is one of :data:`SPACES`.

    Raises
    ------
    ValueError
        ``space`` is not one of :data:`SPACES` (the message names them).
    """
    if space not in SPACES:
        raise ValueError(f"unknown colour space {space!r}; expected one of {', '.join(SPACES)}")
    return space


def linear_to_xyz(rgb: np.ndarray) -> np.ndarray:
    """Linear sRGB → CIE XYZ (D65, Y of white = 1), the IEC 61966-2-1 matrix.

    Parameters
    ----------
    rgb : array_like, shape (..., 3)
        Linear sRGB, nominally in [0, 1] (not clipped).

    Returns
    -------
    numpy.ndarray, shape (..., 3), float64
        CIE XYZ; white (1, 1, 1) has Y = 1.
    """
    return np.asarray(rgb, dtype=np.float64) @ _M_RGB_TO_XYZ.T


def xyz_to_linear(xyz: np.ndarray) -> np.ndarray:
    """CIE XYZ (D65, Y of white = 1) → linear sRGB, unclipped.

    Parameters
    ----------
    xyz : array_like, shape (..., 3)
        CIE XYZ with Y of the sRGB white = 1.

    Returns
    -------
    numpy.ndarray, shape (..., 3), float64
        Linear sRGB; values outside [0, 1] are out of the sRGB gamut.
    """
    return np.asarray(xyz, dtype=np.float64) @ _M_XYZ_TO_RGB.T


#: colour-science's conversion XYZ → space, its inverse, and their extra arguments.
_CONVERSIONS = {"CAM16UCS": ("XYZ_to_CAM16UCS", "CAM16UCS_to_XYZ", ()),
                "CIELab": ("XYZ_to_Lab", "Lab_to_XYZ", (_WHITE_XY,)),
                "Oklab": ("XYZ_to_Oklab", "Oklab_to_XYZ", ())}


def _colour(space: str, values: np.ndarray, *, inverse: bool) -> np.ndarray:
    """colour-science's XYZ → ``space`` (``inverse``: ``space`` → XYZ) of ``values``, with
    its floating-point and usage warnings silenced (out-of-gamut inputs are expected)."""
    import colour

    forward, backward, extra = _CONVERSIONS[space]
    with np.errstate(all="ignore"), colour.utilities.suppress_warnings(colour_usage_warnings=True):
        return getattr(colour, backward if inverse else forward)(values, *extra)


def linear_to_space(rgb: np.ndarray, space: Space = "CAM16UCS") -> np.ndarray:
    """Convert linear sRGB to a perceptual space.

    Parameters
    ----------
    rgb : array_like, shape (..., 3)
        Linear sRGB, nominally in [0, 1]. Slightly negative inputs are clamped to 0
        (CAM16's compression is undefined for negative cone responses).
    space : {"CAM16UCS", "CIELab", "Oklab"}

    Returns
    -------
    numpy.ndarray, shape (..., 3), float64
        (J', a', b'), (L*, a*, b*) or (L, a, b) in colour-science's reference scale
        (see the module docstring).
    """
    check_space(space)
    xyz = linear_to_xyz(np.maximum(np.asarray(rgb, dtype=np.float64), 0.0))
    out = _colour(space, xyz, inverse=False)
    if space == "CAM16UCS":
        # Black gives J' ~ 1e-22 and round-off noise; make it exactly neutral zero.
        out = np.where(xyz[..., 1:2] <= 0.0, 0.0, out)
    return np.asarray(out, dtype=np.float64)


def space_to_linear(jab: np.ndarray, space: Space = "CAM16UCS") -> np.ndarray:
    """Inverse of :func:`linear_to_space`: perceptual coordinates → linear sRGB, unclipped.

    Parameters
    ----------
    jab : array_like, shape (..., 3)
        Coordinates in ``space`` (reference scale).
    space : {"CAM16UCS", "CIELab", "Oklab"}
        The space (see the module docstring's table).

    Returns
    -------
    numpy.ndarray, shape (..., 3), float64
        Linear sRGB; values outside [0, 1] mean the colour is outside the sRGB gamut.
        Colours CAM16 cannot represent come back as NaN (treated as out of gamut).
    """
    check_space(space)
    jab = np.asarray(jab, dtype=np.float64)
    xyz = _colour(space, jab, inverse=True)
    if space == "CAM16UCS":
        xyz = np.where(jab[..., 0:1] <= 0.0, 0.0, xyz)
    return xyz_to_linear(xyz)


def srgb_to_space(srgb: np.ndarray, space: Space = "CAM16UCS") -> np.ndarray:
    """Encoded sRGB → perceptual coordinates (:func:`linear_to_space` of the decoded values).

    Parameters
    ----------
    srgb : array_like, shape (..., 3)
        sRGB-encoded (IEC 61966-2-1 transfer curve) values in [0, 1].
    space : {"CAM16UCS", "CIELab", "Oklab"}

    Returns
    -------
    numpy.ndarray, shape (..., 3), float64
        Coordinates in ``space`` (reference scale).
    """
    return linear_to_space(srgb_to_linear(srgb), space)


def space_to_srgb(jab: np.ndarray, space: Space = "CAM16UCS") -> np.ndarray:
    """Perceptual coordinates → encoded sRGB, unclipped.

    Parameters
    ----------
    jab, space : array_like (..., 3), {"CAM16UCS", "CIELab", "Oklab"}
        As :func:`space_to_linear`; the result is then sRGB-encoded.

    Returns
    -------
    numpy.ndarray, shape (..., 3), float64
        sRGB-encoded values; out-of-gamut components stay outside [0, 1], with the sRGB
        curve applied to their magnitude and their sign kept.
    """
    lin = space_to_linear(jab, space)
    return np.sign(lin) * linear_to_srgb(np.abs(lin))


@functools.lru_cache(maxsize=None)
def _neutral_table(space: str) -> tuple[np.ndarray, np.ndarray]:
    grey = np.linspace(0.0, 1.0, 4097) ** 3  # dense near black, where J' rises steeply
    jab = linear_to_space(np.repeat(grey[:, None], 3, axis=1), space)
    jab.setflags(write=False)
    return jab[:, 0].copy(), jab[:, 1:].copy()


def neutral_ab(lightness: np.ndarray, space: Space = "CAM16UCS") -> np.ndarray:
    """(a, b) of the sRGB grey with the given lightness.

    The grey axis of the space under its viewing conditions: (0, 0) for CIELab with a D65
    white and (to ~1e-4) Oklab, but a small lightness-dependent offset in CAM16-UCS,
    interpolated in a table of 4097 greys.

    Parameters
    ----------
    lightness : array_like, shape (...)
        J' (CAM16-UCS, 0–100), L* (CIELab, 0–100) or L (Oklab, 0–1).
    space : {"CAM16UCS", "CIELab", "Oklab"}

    Returns
    -------
    numpy.ndarray, shape (..., 2), float64
        (a, b) of the neutral axis at each lightness.
    """
    j, ab = _neutral_table(check_space(space))
    lightness = np.asarray(lightness, dtype=np.float64)
    return np.stack([np.interp(lightness, j, ab[:, 0]), np.interp(lightness, j, ab[:, 1])], axis=-1)


def jab_to_jch(jab: np.ndarray, space: Space = "CAM16UCS") -> np.ndarray:
    """(J, a, b) → (J, C, h) with chroma and hue measured about the neutral axis.

    Parameters
    ----------
    jab, space : array_like (..., 3), {"CAM16UCS", "CIELab", "Oklab"}
        As :func:`space_to_linear`; ``space`` also fixes the neutral axis.

    Returns
    -------
    numpy.ndarray, shape (..., 3), float64
        Lightness, chroma (distance from :func:`neutral_ab` in the a–b plane) and hue in
        degrees, [0, 360).
    """
    jab = np.asarray(jab, dtype=np.float64)
    d = jab[..., 1:] - neutral_ab(jab[..., 0], space)
    c = np.hypot(d[..., 0], d[..., 1])
    h = np.degrees(np.arctan2(d[..., 1], d[..., 0])) % 360.0
    return np.stack([jab[..., 0], c, h], axis=-1)


def jch_to_jab(jch: np.ndarray, space: Space = "CAM16UCS") -> np.ndarray:
    """Inverse of :func:`jab_to_jch`: (J, C, h) about the neutral axis → (J, a, b).

    Parameters
    ----------
    jch : array_like, shape (..., 3)
        Lightness, chroma and hue in degrees, in ``space``'s units.
    space : {"CAM16UCS", "CIELab", "Oklab"}

    Returns
    -------
    numpy.ndarray, shape (..., 3), float64
        Coordinates in ``space`` (reference scale).
    """
    jch = np.asarray(jch, dtype=np.float64)
    n = neutral_ab(jch[..., 0], space)
    hr = np.radians(jch[..., 2])
    return np.stack([jch[..., 0], n[..., 0] + jch[..., 1] * np.cos(hr),
                     n[..., 1] + jch[..., 1] * np.sin(hr)], axis=-1)


def delta_e(jab1: np.ndarray, jab2: np.ndarray) -> np.ndarray:
    """Euclidean colour difference in a uniform space (CAM16-UCS ΔE', ΔE*ab, ΔE_ok).

    Parameters
    ----------
    jab1, jab2 : array_like, shape (..., 3)
        Coordinates in the same space (broadcast against each other).

    Returns
    -------
    numpy.ndarray, shape (...)
        The distance along the last axis.
    """
    return np.linalg.norm(np.asarray(jab1) - np.asarray(jab2), axis=-1)
