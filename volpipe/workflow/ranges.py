"""Transfer-function ranges over time: the ``fixed``, ``global`` and ``timestep`` modes.

- ``fixed``: the configured ``[lo, hi]`` for every timestep;
- ``global``: percentiles of the field pooled over all selected timesteps of the
  run (``stats.json`` from the stats stage) — the same colours mean the same values
  in every frame of an animation;
- ``timestep``: percentiles of that timestep alone (exact, from its data) — every
  frame uses its full colour range, at the price of comparability.

For a field whose transfer function has ``scale: log10`` the percentiles are
taken over the positive values only (``log10`` of the others is undefined), from
``percentiles_positive`` in ``stats.json`` or the timestep's positive values.

When the range changes, the opacity definition follows it (``rescale: true``, the
default): control-point values and primitive positions are mapped by the affine
map, in the transfer function's scale, that takes the scene's own range onto the
new one, and primitive widths (given in scale units) scale with it. So a Gaussian
"at 70 % of the range" stays at 70 % of the range.
"""
from __future__ import annotations

import copy
import math
from typing import Mapping

import numpy as np

from ..errors import RangeError

__all__ = ["RangeError", "resolve_range", "rescale_transfer", "apply_ranges",
           "percentile_from_histogram"]


def _fwd(v: float, scale: str) -> float:
    if scale == "log10":
        if not v > 0:
            raise RangeError(f"value {v!r} has no log10; a log10-scaled range needs values > 0")
        return math.log10(v)
    return float(v)


def _inv(u: float, scale: str) -> float:
    return 10.0 ** u if scale == "log10" else float(u)


def _widen(lo: float, hi: float, scale: str) -> tuple[float, float]:
    """A strictly increasing range around a degenerate one (a constant field)."""
    if hi > lo:
        return lo, hi
    if scale == "log10":
        return lo, lo * (1.0 + 1e-6)
    return lo, lo + (abs(lo) * 1e-6 or 1e-6)


def percentile_from_histogram(counts, edges, q: float) -> float:
    """The ``q``-th percentile of a histogram, linear within the bin that holds it.

    Parameters
    ----------
    counts : array_like, shape (n,)
        Bin counts (non-negative).
    edges : array_like, shape (n + 1,)
        Increasing bin edges, in the values' units (or their log10 for a log10 binning).
    q : float
        Percentile, 0 to 100.

    Returns
    -------
    float
        The percentile, in the units of ``edges``; off by at most one bin width.

    Raises
    ------
    RangeError
        For a histogram with no counts.
    """
    counts = np.asarray(counts, dtype=np.float64)
    edges = np.asarray(edges, dtype=np.float64)
    total = counts.sum()
    if total <= 0:
        raise RangeError("percentile of an empty histogram")
    target = q / 100.0 * total
    cum = np.cumsum(counts)
    j = int(np.searchsorted(cum, target, side="left"))
    j = min(j, len(counts) - 1)
    before = cum[j - 1] if j > 0 else 0.0
    frac = 0.0 if counts[j] == 0 else (target - before) / counts[j]
    return float(edges[j] + min(max(frac, 0.0), 1.0) * (edges[j + 1] - edges[j]))


def _stats_percentile(fstats: Mapping, q: float, *, positive: bool, field: str) -> float:
    key = "percentiles_positive" if positive else "percentiles"
    table = fstats.get(key) or {}
    for k, v in table.items():
        if abs(float(k) - q) < 1e-9:
            if v is None:
                break
            return float(v)
    hist = fstats.get("histogram_positive" if positive else "histogram")
    if hist and hist.get("counts") and sum(hist["counts"]) > 0:
        v = percentile_from_histogram(hist["counts"], hist["edges"], q)
        return 10.0 ** v if hist.get("binning") == "log10" else v
    what = "positive values" if positive else "finite values"
    raise RangeError(f"field {field!r}: stats have no {what} for percentile {q:g}")


def resolve_range(rng: Mapping, field: str, *, scale: str = "linear",
                  stats: Mapping | None = None, data: np.ndarray | None = None) -> tuple[float, float]:
    """The ``[lo, hi]`` of one field's range mode.

    Parameters
    ----------
    rng : mapping
        ``{'mode': 'fixed', 'range': [lo, hi]}`` or ``{'mode': 'global' | 'timestep',
        'percentiles': [plo, phi]}``.
    field : str
        Field name (for messages).
    scale : {'linear', 'log10'}
        The transfer function's scale (log10: percentiles of positive values).
    stats : mapping, optional
        ``stats.json['fields'][field]`` (mode ``global``).
    data : numpy.ndarray, optional
        The timestep's values, any shape (mode ``timestep``).

    Returns
    -------
    lo, hi : float
        The range in the field's units, strictly increasing (a constant field's is widened
        by a relative 1e-6).

    Raises
    ------
    RangeError
        Naming the field: the stats or data the mode needs are missing or hold no finite
        (positive, for log10) values, the mode is unknown, or a log10 range has ``lo <= 0``.
    """
    mode = rng["mode"]
    positive = scale == "log10"
    if mode == "fixed":
        lo, hi = (float(x) for x in rng["range"])
    elif mode == "global":
        if stats is None:
            raise RangeError(f"field {field!r}: range mode 'global' needs the run's stats")
        plo, phi = rng.get("percentiles", [0, 100])
        lo = _stats_percentile(stats, plo, positive=positive, field=field)
        hi = _stats_percentile(stats, phi, positive=positive, field=field)
    elif mode == "timestep":
        if data is None:
            raise RangeError(f"field {field!r}: range mode 'timestep' needs the timestep's data")
        flat = np.asarray(data).reshape(-1)
        vals = flat[flat > 0] if positive else flat[np.isfinite(flat)]
        vals = vals[np.isfinite(vals)] if positive else vals
        if vals.size == 0:
            what = "positive" if positive else "finite"
            raise RangeError(f"field {field!r}: no {what} values in this timestep for range mode "
                             "'timestep'")
        plo, phi = rng.get("percentiles", [0, 100])
        lo, hi = (float(v) for v in np.percentile(vals, [plo, phi]))
    else:
        raise RangeError(f"field {field!r}: range mode {mode!r}; expected 'fixed', 'global' or 'timestep'")
    if positive and not lo > 0:
        raise RangeError(f"field {field!r}: range [{lo}, {hi}] for a log10 scale; expected lo > 0")
    return _widen(lo, hi, scale)


def rescale_transfer(tf: Mapping, new_range, *, rescale: bool = True) -> dict:
    """A copy of a transfer-function dict with ``range`` set to ``new_range``.

    With ``rescale``, opacity control points and primitive positions/widths move with the
    range (affine in the scale's coordinate); otherwise only ``range`` changes.

    Parameters
    ----------
    tf : mapping
        One scene ``transfer`` entry (not modified).
    new_range : sequence of 2 float
        ``[lo, hi]`` in the field's units.
    rescale : bool
        Move the opacity definition with the range.

    Returns
    -------
    dict
        The new transfer entry. Points at or below zero of a log10 scale stay where they
        are (they sit at the LUT's bottom either way).
    """
    out = copy.deepcopy(dict(tf))
    lo1, hi1 = (float(x) for x in new_range)
    old = tf.get("range")
    out["range"] = [lo1, hi1]
    if not rescale or old is None:
        return out
    scale = tf.get("scale", "linear")
    a0, b0 = _fwd(old[0], scale), _fwd(old[1], scale)
    a1, b1 = _fwd(lo1, scale), _fwd(hi1, scale)
    if not b0 > a0:
        return out
    k = (b1 - a1) / (b0 - a0)

    def move(v):
        if scale == "log10" and not v > 0:
            return v  # points at or below zero sit at the LUT's bottom either way
        return _inv(a1 + (_fwd(v, scale) - a0) * k, scale)

    if isinstance(out.get("opacity"), list):  # a mapping's points are relative or rescaled
        out["opacity"] = [[move(p[0]), p[1]] for p in out["opacity"]]
    prims = []
    for p in out.get("primitives") or []:
        p = dict(p)
        for key in ("center", "at", "start", "end"):
            if key in p and p[key] is not None:
                p[key] = move(p[key])
        if p.get("width") is not None:
            p["width"] = p["width"] * k
        prims.append(p)
    if prims:
        out["primitives"] = prims
    return out


def apply_ranges(scene: Mapping, ranges: Mapping[str, Mapping], *, stats: Mapping | None = None,
                 timestep=None) -> tuple[dict, dict]:
    """Resolve every configured range mode of a scene for one timestep.

    Parameters
    ----------
    scene : mapping
        Concrete scene dict (its ``transfer`` entries are updated).
    ranges : mapping
        ``{field: range-mode mapping}`` from the config.
    stats : mapping, optional
        The run's ``stats.json`` (needed for ``global``).
    timestep : Timestep, optional
        The loaded timestep (needed for ``timestep``).

    Returns
    -------
    (dict, dict)
        The scene with resolved ranges, and ``{field: [lo, hi]}`` of what was used.
    """
    out = copy.deepcopy(dict(scene))
    used = {}
    transfer = out.setdefault("transfer", {})
    for field, rng in ranges.items():
        tf = transfer.get(field)
        if tf is None:
            raise RangeError(f"ranges.{field}: the scene has no transfer entry for field {field!r}; "
                             f"its transfer entries are {sorted(transfer)}")
        scale = tf.get("scale", "linear")
        fstats = None
        if rng["mode"] == "global":
            try:
                fstats = stats["fields"][field]
            except (TypeError, KeyError):
                raise RangeError(f"ranges.{field}: mode 'global' but the run's stats have no field "
                                 f"{field!r}") from None
        data = timestep[field].data if (rng["mode"] == "timestep" and timestep is not None) else None
        lohi = resolve_range(rng, field, scale=scale, stats=fstats, data=data)
        transfer[field] = rescale_transfer(tf, lohi, rescale=rng.get("rescale", True))
        used[field] = list(lohi)
    return out, used
