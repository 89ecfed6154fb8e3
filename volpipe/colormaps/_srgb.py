"""The sRGB transfer functions (IEC 61966-2-1), exact and vectorised.

Kept here in plain NumPy, rather than through colour-science, because every LUT
lookup passes through them and they must be cheap; ``tests/test_colormaps.py``
checks them against ``colour.models.eotf_sRGB`` / ``eotf_inverse_sRGB``.
"""
from __future__ import annotations

import numpy as np


def srgb_to_linear(v: np.ndarray) -> np.ndarray:
    """Decode sRGB-encoded values in [0, 1] to linear light (the sRGB EOTF).

    Parameters
    ----------
    v : array_like, any shape
        Encoded values, nominally in [0, 1].

    Returns
    -------
    numpy.ndarray, float64, same shape
        Linear values: ``v / 12.92`` for ``v <= 0.04045``, else ``((v + 0.055) / 1.055) ** 2.4``.
    """
    v = np.asarray(v, dtype=np.float64)
    return np.where(v <= 0.04045, v / 12.92, ((np.maximum(v, 0.04045) + 0.055) / 1.055) ** 2.4)


def linear_to_srgb(v: np.ndarray) -> np.ndarray:
    """Encode linear values in [0, 1] as sRGB (the inverse EOTF).

    Parameters
    ----------
    v : array_like, any shape
        Linear values, nominally in [0, 1] (what :func:`srgb_to_linear` returns).

    Returns
    -------
    numpy.ndarray, float64, same shape
        ``12.92 v`` for ``v <= 0.0031308``, else ``1.055 v**(1/2.4) - 0.055``.
    """
    v = np.asarray(v, dtype=np.float64)
    return np.where(v <= 0.0031308, 12.92 * v,
                    1.055 * np.maximum(v, 0.0031308) ** (1.0 / 2.4) - 0.055)
