"""Pre-integrated transfer functions (Engel, Kraus & Ertl 2001), built per channel.

A segment of world length ``d`` between two samples whose LUT positions are ``pf``
(front) and ``pb`` (back) is integrated exactly under the assumption that the LUT
coordinate varies linearly along it (docs/renderer.md#pre-integrated-transfer-functions).
The LUT's extinction ``sigma(p)`` (per world length, weight included) and colour
``c(p)`` are piecewise linear between its entries, as the post-classified march reads
them, so:

* the segment's optical depth ``tau = d / (pb − pf) · ∫_pf^pb sigma(p) dp`` is exact,
  evaluated in the kernel from a cumulative integral per entry (:attr:`PreintTable.cum`,
  O(n)) and a count of opaque intervals (``a = 1``, :attr:`PreintTable.opq`); beyond
  the LUT's ends ``sigma`` is the end entry's, as the clamped look-up gives;
* its colour — emission per extinction, premultiplied, ``C = ∫_0^d c sigma
  exp(−∫_0^s sigma) ds``, with self-attenuation inside the segment — is stored as
  the mean colour ``C / alpha`` on an ``N × N`` grid over (front, back)
  (:attr:`PreintTable.color`) for the segment length of the scene's step, built
  incrementally (in the spirit of Lum, Wilson & Ma 2004) in O(N² log N): along a
  diagonal ``back − front = m`` bins every bin is crossed over the same length ``d / m``,
  so each bin's optical depth and emission are computed once per diagonal, and the
  composite over bins ``a … a+m−1`` is assembled from power-of-two blocks. Each bin's own
  emission composites its LUT intervals in order (self-attenuation inside the bin too).

The mean colour (rather than ``C``) is what the kernel interpolates: for a colour
constant over the segment's values it is that colour exactly, whatever the opacity,
so the closed forms hold at any step. Within one LUT interval the colour is taken as
its extinction-weighted mean (against a quadrature reference: 2e-5 on a 0.8-opacity
peak 30 LUT entries wide, 256 nodes).
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from .transfer import SIGMA_MAX

__all__ = ["TABLE_SIZE", "TABLE_MAX", "PreintTable", "build_table", "interval_integrals",
           "segment_tau_ref"]

#: Nodes per axis of the colour table (front × back).
TABLE_SIZE = 256
#: Largest table accepted (N² · 3 colours: 1024 gives 12.6 MB in float32 per channel).
TABLE_MAX = 1024


@dataclass(frozen=True)
class PreintTable:
    """One channel's pre-integration tables.

    Attributes
    ----------
    cum : float64 (n,)
        ``∫_0^i sigma(p) dp`` over the LUT intervals that are not opaque (LUT position
        units × extinction per world length).
    opq : int64 (n,)
        Number of opaque intervals (an end with ``a = 1``) among ``[0, 1] … [i−1, i]``.
    color : float64 (N, N, 3)
        Mean colour ``C / alpha`` of a segment of length :attr:`length` from table node
        ``a`` (front) to node ``b`` (back); node ``q`` is LUT position ``q (n−1)/(N−1)``.
    length : float
        World length the colour table was built for.
    build_s : float
        Wall time of the build, seconds.
    """

    cum: np.ndarray
    opq: np.ndarray
    color: np.ndarray
    length: float
    build_s: float

    @property
    def nbytes(self) -> int:
        """Bytes of :attr:`cum`, :attr:`opq` and :attr:`color` together."""
        return int(self.cum.nbytes + self.opq.nbytes + self.color.nbytes)


def interval_integrals(sigma: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Cumulative extinction integral and opaque-interval count of a LUT column.

    Parameters
    ----------
    sigma : float64 (n,)
        Extinction per world length at the LUT entries (``SIGMA_MAX`` where ``a = 1``).

    Returns
    -------
    cum : float64 (n,)
        ``cum[i] = ∫_0^i sigma dp``, exact for the linear interpolation, opaque intervals
        left out (their segments are opaque whatever the rest).
    opq : int64 (n,)
        Opaque intervals below entry i.
    """
    s = np.asarray(sigma, dtype=np.float64)
    opaque = (s[:-1] >= SIGMA_MAX) | (s[1:] >= SIGMA_MAX)
    piece = np.where(opaque, 0.0, 0.5 * (s[:-1] + s[1:]))
    cum = np.concatenate([[0.0], np.cumsum(piece)])
    opq = np.concatenate([[0], np.cumsum(opaque.astype(np.int64))])
    return cum, opq


def _pieces(sigma: np.ndarray, rgb: np.ndarray, nodes: np.ndarray):
    """The LUT cut at its entries and at the table's ``nodes`` (LUT positions): per piece
    (one linear interval each) its finite extinction integral, whether it is opaque, its
    extinction-weighted mean colour (exact integrals of the piecewise-linear sigma and
    colour) and its table bin."""
    n = sigma.shape[0]
    brk = np.union1d(np.arange(n, dtype=np.float64), nodes)
    a, b = brk[:-1], brk[1:]
    i = np.minimum(np.floor(a).astype(np.int64), n - 2)
    f0, f1 = a - i, b - i
    s0, ds = sigma[i], sigma[i + 1] - sigma[i]
    c0, dc = rgb[i], rgb[i + 1] - rgb[i]
    # ∫ (s0 + ds t) dt and ∫ (c0 + dc t)(s0 + ds t) dt over [f0, f1]
    p1 = f1 - f0
    p2 = (f1 ** 2 - f0 ** 2) / 2
    p3 = (f1 ** 3 - f0 ** 3) / 3
    ssum = s0 * p1 + ds * p2
    msum = (c0 * s0[:, None] * p1[:, None] + (c0 * ds[:, None] + dc * s0[:, None]) * p2[:, None]
            + dc * ds[:, None] * p3[:, None])
    opaque = (sigma[i] >= SIGMA_MAX) | (sigma[i + 1] >= SIGMA_MAX)
    cmid = c0 + dc * (0.5 * (f0 + f1))[:, None]
    with np.errstate(invalid="ignore", divide="ignore"):
        cbar = np.where(ssum[:, None] > 0, msum / ssum[:, None], cmid)
    binof = np.searchsorted(nodes, a, side="right") - 1
    return np.where(opaque, 0.0, ssum), opaque, cbar, binof


def _bin_emission(s, op, c, binof, nb, k):
    """Per table bin, its pieces crossed in order with a LUT position taking world length
    ``k[m]`` on diagonal m: the bin's emission (premultiplied, self-attenuation included,
    (M, nb, 3)) and its finite ∫ sigma dp (nb,)."""
    sbin = np.bincount(binof, weights=s, minlength=nb)  # finite ∫ sigma dp per bin
    start = np.searchsorted(binof, np.arange(nb))
    # exclusive prefix of sigma within each bin, and opaque pieces before, per piece
    cs = np.cumsum(s) - s
    before = cs - cs[start][binof]
    co = np.cumsum(op.astype(np.int64)) - op
    obefore = (co - co[start][binof]) > 0
    out = np.empty((k.shape[0], nb, 3))
    for lo in range(0, k.shape[0], 64):  # bounded temporaries
        kk = k[lo:lo + 64, None]
        tau = np.where(op[None, :], np.inf, s[None, :] * kk)
        tb = np.where(obefore[None, :], 0.0, np.exp(-before[None, :] * kk))
        e = (-np.expm1(-tau) * tb)[..., None] * c[None, :, :]
        out[lo:lo + 64] = np.add.reduceat(e, start, axis=1)
    return out, sbin


def _diagonals(s, op, c, binof, nb, d_per_pos):
    """Mean colours of every segment over increasing table nodes: ``out[a, a+m]`` for
    bins a … a+m−1 crossed in order, the pieces' LUT positions taking world length
    ``d_per_pos / m`` each.

    Per diagonal, the window of m bins is composited from power-of-two blocks (built by
    doubling), front to back: only sums and products of positive terms, so the colour
    keeps its relative precision where the opacity is tiny (a running window that adds a
    bin in front and removes one behind would leave the rounding of the large terms it
    removed)."""
    N = nb + 1
    m_all = np.arange(1, N)
    k = d_per_pos / m_all.astype(np.float64)  # world length per LUT position on diagonal m
    E, sb = _bin_emission(s, op, c, binof, nb, k)
    opb = np.bincount(binof, weights=op.astype(np.float64), minlength=nb) > 0
    out = np.zeros((N, N, 3))
    for mi, m in enumerate(m_all):
        tau = np.where(opb, np.inf, sb * k[mi])
        levels = [(tau, E[mi])]  # level p: blocks of 2^p bins starting at each bin
        while (1 << len(levels)) <= m:
            t1, e1 = levels[-1]
            h = 1 << (len(levels) - 1)
            t2 = np.full_like(t1, 0.0)
            e2 = np.zeros_like(e1)
            t2[:nb - h], e2[:nb - h] = t1[h:], e1[h:]
            levels.append((t1 + t2, e1 + np.exp(-t1)[:, None] * e2))
        na = N - m  # windows starting at nodes 0 … N−1−m
        acc_t = np.zeros(na)
        acc_e = np.zeros((na, 3))
        pos = np.arange(na)
        for p in range(len(levels) - 1, -1, -1):
            if m & (1 << p):
                t, e = levels[p]
                acc_e = acc_e + np.exp(-acc_t)[:, None] * e[pos]
                acc_t = acc_t + t[pos]
                pos = pos + (1 << p)
        alpha = -np.expm1(-acc_t)
        a = np.arange(na)
        ok = alpha > 0
        with np.errstate(invalid="ignore", divide="ignore"):
            out[a[ok], a[ok] + m] = acc_e[ok] / alpha[ok][:, None]
        if not ok.all():  # no opacity at all: the colour never shows
            for q in a[~ok]:
                out[q, q + m] = c[binof == q].mean(axis=0)
    return out


def build_table(sigma: np.ndarray, rgb: np.ndarray, *, length: float,
                size: int = TABLE_SIZE) -> PreintTable:
    """Pre-integration tables of one channel.

    Parameters
    ----------
    sigma : float64 (n,)
        Extinction per world length at the LUT entries (weight included, ``SIGMA_MAX``
        where ``a = 1``; ``volpipe.render.api.channel_luts``).
    rgb : float64 (n, 3)
        Linear colour at the LUT entries.
    length : float
        Segment length (world units) of the colour table: the scene's step.
    size : int
        Nodes per axis of the colour table, 2 … :data:`TABLE_MAX`.

    Returns
    -------
    PreintTable

    Raises
    ------
    ValueError
        For a ``size`` outside 2 … TABLE_MAX, shapes other than (n,) and (n, 3) with
        n >= 2, or a ``length`` that is not > 0.
    """
    t = time.perf_counter()
    sigma = np.asarray(sigma, dtype=np.float64)
    rgb = np.asarray(rgb, dtype=np.float64)
    n = sigma.shape[0]
    if not (isinstance(size, (int, np.integer)) and 2 <= size <= TABLE_MAX):
        raise ValueError(f"preintegration table size: got {size!r}, expected an integer in "
                         f"[2, {TABLE_MAX}]")
    if rgb.shape != (n, 3) or n < 2:
        raise ValueError(f"preintegration: got sigma {sigma.shape} and rgb {rgb.shape}, "
                         "expected (n,) and (n, 3) with n >= 2")
    if not length > 0:
        raise ValueError(f"preintegration: segment length got {length!r}, expected > 0")
    cum, opq = interval_integrals(sigma)
    nodes = np.linspace(0.0, n - 1.0, size)
    s, op, cbar, binof = _pieces(sigma, rgb, nodes)
    W = (n - 1.0) / (size - 1.0)  # LUT positions per bin
    # a segment over m bins spans m·W positions in length d: a LUT position takes
    # d / (m W), and a piece's optical depth is its ∫ sigma dp times that
    nb = size - 1
    up = _diagonals(s, op, cbar, binof, nb, length / W)
    down = _diagonals(s[::-1], op[::-1], cbar[::-1], nb - 1 - binof[::-1], nb,
                      length / W)[::-1, ::-1]
    color = np.triu(np.ones((size, size), bool), 1)[..., None] * up \
        + np.tril(np.ones((size, size), bool), -1)[..., None] * down
    diag = np.stack([np.interp(nodes, np.arange(n), rgb[:, c]) for c in range(3)], axis=-1)
    color[np.arange(size), np.arange(size)] = diag
    return PreintTable(cum, opq, color, float(length), time.perf_counter() - t)


def segment_tau_ref(sigma: np.ndarray, pf: float, pb: float, length: float,
                    *, samples: int = 200001) -> float:
    """Reference optical depth of a segment by quadrature, for the tests.

    Midpoint rule over ``samples`` points of the clamped, linearly interpolated extinction.

    Parameters
    ----------
    sigma : float64 array (n,)
        Extinction per world length at the LUT entries.
    pf, pb : float
        LUT positions (entries, 0 … n − 1; clamped) of the segment's front and back.
    length : float
        The segment's length (world units).
    samples : int
        Quadrature points.

    Returns
    -------
    float
        The optical depth ``τ`` (dimensionless).
    """
    n = sigma.shape[0]
    t = (np.arange(samples) + 0.5) / samples
    p = np.clip(pf + t * (pb - pf), 0.0, n - 1.0)
    return float(np.interp(p, np.arange(n), sigma).mean() * length)
