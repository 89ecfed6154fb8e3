"""Design a colormap from a few control points in a perceptual colour space.

The path between control points is built in polar coordinates about the space's neutral
axis — lightness J, chroma C, hue h — with

* lightness following a stated profile (``"linear"`` from the first to the last point,
  ``"piecewise"`` linear through every point, e.g. a diverging Λ, or ``"constant"``),
* hue interpolated along the shorter arc, or a chosen direction per segment,
* chroma interpolated linearly or by a monotone cubic (PCHIP, no overshoot),

and every entry is brought inside the sRGB gamut by **reducing its chroma at constant
lightness and hue** (bisection on C towards the in-gamut grey of the same lightness), never
by clipping channels. Everything is deterministic: same points, same bytes.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal, Sequence

import numpy as np

from ._srgb import linear_to_srgb, srgb_to_linear
from .spaces import LIGHTNESS_SCALE, Space, check_space, jab_to_jch, jch_to_jab, linear_to_space, space_to_linear

Lightness = Literal["linear", "piecewise", "constant"]
HueDirection = Literal["short", "cw", "ccw"]

#: Relative linear-RGB excursion beyond [0, 1] accepted as float round-off (then clamped).
GAMUT_TOL = 1e-7
_BISECT_STEPS = 40  # chroma resolution C_target / 2**40: far below any visible difference


@dataclass(frozen=True)
class Design:
    """The result of :func:`design`.

    Attributes
    ----------
    linear : ndarray (n, 3)
        Linear sRGB in [0, 1].
    srgb : ndarray (n, 3)
        The same colours sRGB-encoded.
    jab : ndarray (n, 3)
        Their coordinates in ``space`` (after gamut mapping).
    jch_target : ndarray (n, 3)
        The requested (J, C, h) path before gamut mapping.
    gamut_reduced : ndarray (n,) bool
        Entries whose chroma had to be reduced to fit sRGB.
    space : str
        The perceptual space designed in ({"CAM16UCS", "CIELab", "Oklab"}).
    params : dict
        The design's inputs, JSON-ready: ``space``, ``lightness``, ``hue``, ``chroma``,
        ``positions`` (of the control points, 0–1) and ``points`` (their (J, C, h)).
    """

    linear: np.ndarray
    srgb: np.ndarray
    jab: np.ndarray
    jch_target: np.ndarray
    gamut_reduced: np.ndarray
    space: str
    params: dict = field(default_factory=dict)


def _in_gamut(lin: np.ndarray) -> np.ndarray:
    ok = np.all(np.isfinite(lin), axis=-1)
    with np.errstate(invalid="ignore"):
        ok &= np.all((lin >= -GAMUT_TOL) & (lin <= 1.0 + GAMUT_TOL), axis=-1)
    return ok


def gamut_map(jch: np.ndarray, space: Space = "CAM16UCS") -> tuple[np.ndarray, np.ndarray]:
    """Bring (J, C, h) colours inside sRGB by reducing C at constant J and h.

    Parameters
    ----------
    jch : ndarray (..., 3)
        Lightness in the space's units (0 ≤ J ≤ white), chroma ≥ 0, hue in degrees, polar
        about the neutral axis (:func:`volpipe.colormaps.spaces.jab_to_jch`).
    space : {"CAM16UCS", "CIELab", "Oklab"}

    Returns
    -------
    jch_mapped : ndarray (..., 3)
        The in-gamut colours (chroma ≤ requested; the largest in-gamut chroma on the ray to
        within C / 2**40 where it had to shrink).
    reduced : ndarray (...,) bool
        Which entries were reduced.
    """
    jch = np.array(jch, dtype=np.float64)
    lin = space_to_linear(jch_to_jab(jch, space), space)
    reduced = ~_in_gamut(lin)
    if np.any(reduced):
        sub = jch[reduced]
        lo = np.zeros(len(sub))            # C = 0 is the grey of that lightness: in gamut
        hi = sub[:, 1].copy()
        for _ in range(_BISECT_STEPS):
            mid = 0.5 * (lo + hi)
            trial = np.stack([sub[:, 0], mid, sub[:, 2]], axis=1)
            ok = _in_gamut(space_to_linear(jch_to_jab(trial, space), space))
            lo = np.where(ok, mid, lo)
            hi = np.where(ok, hi, mid)
        sub[:, 1] = lo
        jch[reduced] = sub
    return jch, reduced


def max_chroma(lightness: np.ndarray, hue: np.ndarray, space: Space = "CAM16UCS",
               *, upper: float | None = None) -> np.ndarray:
    """Largest in-gamut chroma at the given lightness and hue, by bisection.

    Parameters
    ----------
    lightness, hue : array_like
        Lightness in the space's units and hue in degrees (broadcast against each other).
    space : {"CAM16UCS", "CIELab", "Oklab"}
    upper : float, optional
        The chroma the bisection starts from (default twice the white's lightness, beyond
        any sRGB colour).

    Returns
    -------
    numpy.ndarray, float64
        Chroma about the neutral axis, the broadcast shape of the inputs.
    """
    lightness, hue = np.broadcast_arrays(np.asarray(lightness, float), np.asarray(hue, float))
    big = upper if upper is not None else 2.0 * LIGHTNESS_SCALE[check_space(space)]
    jch = np.stack([lightness, np.full(lightness.shape, big), hue], axis=-1)
    return gamut_map(jch, space)[0][..., 1]


def _parse_points(points: Sequence, space: str) -> np.ndarray:
    """Control points → (m, 3) JCh. Each point is (J, C, h) or an sRGB hex string."""
    if isinstance(points, (str, bytes)) or len(points) < 2:
        raise ValueError(f"control points: expected a sequence of at least 2 points, got {points!r}")
    rows = []
    scale = LIGHTNESS_SCALE[space]
    for i, p in enumerate(points):
        if isinstance(p, str):
            s = p.strip().lstrip("#")
            if len(s) != 6 or any(ch not in "0123456789abcdefABCDEF" for ch in s):
                raise ValueError(f"control point {i}: {p!r} is not an sRGB hex colour '#rrggbb'")
            srgb = np.array([int(s[k:k + 2], 16) / 255.0 for k in (0, 2, 4)])
            rows.append(jab_to_jch(linear_to_space(srgb_to_linear(srgb), space), space))
            continue
        try:
            row = np.asarray(p, dtype=np.float64)
        except (TypeError, ValueError):
            row = np.array([])
        if row.shape != (3,) or not np.all(np.isfinite(row)):
            raise ValueError(f"control point {i}: expected (J, C, h) as three finite numbers "
                             f"or '#rrggbb', got {p!r}")
        if not 0.0 <= row[0] <= scale:
            raise ValueError(f"control point {i}: lightness {row[0]:g} outside [0, {scale:g}] "
                             f"for space {space}")
        if row[1] < 0:
            raise ValueError(f"control point {i}: chroma {row[1]:g} must be >= 0")
        rows.append(np.array([row[0], row[1], row[2] % 360.0]))
    jch = np.array(rows)
    grey = jch[:, 1] < 1e-9 * scale
    if np.all(grey):
        jch[:, 2] = 0.0
    return jch


def _unwrap_hue(h: np.ndarray, dirs: Sequence[str]) -> np.ndarray:
    out = [h[0]]
    for k, d in enumerate(dirs):
        raw = h[k + 1] - h[k]
        if d == "short":
            step = (raw + 180.0) % 360.0 - 180.0
        elif d == "ccw":     # increasing hue angle
            step = raw % 360.0
        elif d == "cw":      # decreasing hue angle
            step = -((-raw) % 360.0)
        else:
            raise ValueError(f"hue direction {d!r}: expected 'short', 'cw' or 'ccw'")
        out.append(out[-1] + step)
    return np.array(out)


def _interp(t: np.ndarray, x: np.ndarray, y: np.ndarray, how: str) -> np.ndarray:
    if how == "pchip" and len(x) > 2:
        from scipy.interpolate import PchipInterpolator
        return PchipInterpolator(x, y)(t)
    return np.interp(t, x, y)


def _hue_path(t, pos, jch, hue, how, scale) -> np.ndarray:
    """Hue along the map, unwrapped per the requested directions.

    A grey control point (C = 0) has no hue: the path is split there, and each piece takes
    its hue from its own coloured points, so a diverging map's arms do not sweep through
    the hues between their two end colours.
    """
    m = len(jch)
    dirs = [hue] * (m - 1) if isinstance(hue, str) else list(hue)
    if len(dirs) != m - 1:
        raise ValueError(f"hue: expected one direction or {m - 1} (one per segment), got {hue!r}")
    grey = jch[:, 1] < 1e-9 * scale
    H = np.zeros_like(t)
    if np.all(grey):
        return H
    cuts = [0] + [i for i in range(1, m - 1) if grey[i]] + [m - 1]
    for a, b in zip(cuts[:-1], cuts[1:]):
        idx = np.arange(a, b + 1)
        h = jch[idx, 2].copy()
        g = grey[idx]
        if np.all(g):
            h[:] = 0.0
        else:   # grey ends of this piece borrow the nearest coloured hue inside it
            col = np.flatnonzero(~g)
            for k in np.flatnonzero(g):
                h[k] = h[col[np.argmin(np.abs(col - k))]]
        u = _unwrap_hue(h, dirs[a:b])
        sel = (t >= pos[a]) & (t <= pos[b])
        H[sel] = _interp(t[sel], pos[idx], u, how)
    return H


def design(points: Sequence, *, n: int = 256, space: Space = "CAM16UCS",
           positions: Sequence[float] | None = None, lightness: Lightness = "linear",
           hue: HueDirection | Sequence[HueDirection] = "short",
           chroma: Literal["linear", "pchip"] = "pchip") -> Design:
    """Build an n-entry colormap from control points.

    Parameters
    ----------
    points : sequence of (J, C, h) or '#rrggbb'
        At least two control points: lightness (0–100 for CAM16UCS and CIELab, 0–1 for
        Oklab), chroma ≥ 0 about the neutral axis, hue in degrees; or sRGB hex colours,
        converted to (J, C, h) in ``space``.
    n : int, default 256
        Number of entries.
    space : {"CAM16UCS", "CIELab", "Oklab"}, default "CAM16UCS"
    positions : sequence of float, optional
        Where each point sits in [0, 1], strictly increasing from 0 to 1; evenly spaced by default.
    lightness : {"linear", "piecewise", "constant"}, default "linear"
        ``"linear"``: J runs linearly from the first to the last point's J (intermediate
        points' J are ignored). ``"piecewise"``: linear between consecutive points (a
        diverging Λ or V). ``"constant"``: the mean of the points' J everywhere (isoluminant).
    hue : {"short", "cw", "ccw"} or one per segment, default "short"
        The arc between consecutive hues: the shorter one, clockwise (decreasing angle) or
        counter-clockwise (increasing angle).
    chroma : {"linear", "pchip"}, default "pchip"
        Interpolation of chroma and hue between points: piecewise linear, or a monotone
        cubic (smooth, never overshoots the control values).

    Returns
    -------
    Design
        Linear and encoded sRGB tables (n, 3), their coordinates, the target path and which
        entries were gamut-reduced.
    """
    check_space(space)
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 2:
        raise ValueError(f"n: expected an integer >= 2, got {n!r}")
    if lightness not in ("linear", "piecewise", "constant"):
        raise ValueError(f"lightness {lightness!r}: expected 'linear', 'piecewise' or 'constant'")
    if chroma not in ("linear", "pchip"):
        raise ValueError(f"chroma {chroma!r}: expected 'linear' or 'pchip'")
    jch = _parse_points(points, space)
    m = len(jch)
    if positions is None:
        pos = np.linspace(0.0, 1.0, m)
    else:
        pos = np.asarray(positions, dtype=np.float64)
        if pos.shape != (m,) or not np.all(np.isfinite(pos)):
            raise ValueError(f"positions: expected {m} finite numbers (one per point), got {positions!r}")
        if pos[0] != 0.0 or pos[-1] != 1.0 or np.any(np.diff(pos) <= 0):
            raise ValueError(f"positions: must increase strictly from 0 to 1, got {list(pos)}")
    t = np.linspace(0.0, 1.0, int(n))

    if lightness == "linear":
        J = jch[0, 0] + (jch[-1, 0] - jch[0, 0]) * t
    elif lightness == "piecewise":
        J = np.interp(t, pos, jch[:, 0])
    else:
        J = np.full_like(t, jch[:, 0].mean())
    C = _interp(t, pos, jch[:, 1], chroma)
    H = _hue_path(t, pos, jch, hue, chroma, LIGHTNESS_SCALE[space])
    target = np.stack([J, np.maximum(C, 0.0), H % 360.0], axis=1)

    mapped, reduced = gamut_map(target, space)
    jab = jch_to_jab(mapped, space)
    lin = space_to_linear(jab, space)
    excess = np.max(np.maximum(lin - 1.0, -lin))
    if not excess <= 2 * GAMUT_TOL:  # cannot happen after gamut_map; guards the invariant
        raise AssertionError(f"designer produced an out-of-gamut entry (excess {excess:.3g})")
    lin = np.clip(lin, 0.0, 1.0)  # removes round-off <= GAMUT_TOL only
    params = dict(space=space, lightness=lightness, hue=hue, chroma=chroma,
                  positions=[float(p) for p in pos], points=[[float(v) for v in r] for r in jch])
    return Design(linear=lin, srgb=linear_to_srgb(lin), jab=linear_to_space(lin, space),
                  jch_target=target, gamut_reduced=reduced, space=space, params=params)
