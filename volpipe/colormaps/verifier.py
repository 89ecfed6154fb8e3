"""Verify a colormap's perceptual properties: lightness, uniformity, CVD, greyscale.

Everything is measured in CAM16-UCS (colour-science defaults, IEC 61966-2-1 viewing
conditions, J' on 0–100) on the map sampled at ``n`` entries (256 by default):

* **lightness** J' of each entry: monotone? its range, and its largest deviation from the
  straight line between the ends (the "profile");
* **uniformity**: ΔE' = ‖Δ(J', a', b')‖ between neighbouring entries — mean, coefficient of
  variation (std / mean), max / min — and the total perceptual length Σ ΔE';
* the same after simulating **colour-vision deficiency** with colour-science's Machado et al.
  (2009) matrices for protanomaly, deuteranomaly and tritanomaly at severity 1, applied to
  linear sRGB (clamped to [0, 1]);
* **greyscale**: relative luminance Y = 0.2126 R + 0.7152 G + 0.0722 B of the linear
  entries must be monotone (a black-and-white print keeps the order).

Which checks decide pass/fail depends on the map's design ``kind`` (:data:`THRESHOLDS`):
sequential maps must be monotone everywhere; diverging maps monotone on each half with
the turning point in the middle; isoluminant maps must keep J' constant instead.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from .spaces import LUMINANCE, linear_to_space

Kind = Literal["sequential", "diverging", "isoluminant"]
KINDS = ("sequential", "diverging", "isoluminant")
CVD_TYPES = ("Protanomaly", "Deuteranomaly", "Tritanomaly")

#: Pass thresholds per kind. ΔE' values are CAM16-UCS units at the verifier's n entries
#: (uniformity ratios do not depend on n; the arm separation does not either).
THRESHOLDS: dict[str, dict[str, float]] = {
    "sequential": {
        "lightness_range_min": 40.0,     # J' span of the map
        "deltaE_cv_max": 0.25,           # std/mean of neighbour ΔE'
        "deltaE_ratio_max": 3.0,         # max/min neighbour ΔE'
        "cvd_step_min_rel": 0.1,         # min CVD ΔE' / normal mean ΔE' (no flat spot)
        "cvd_length_ratio_min": 0.6,     # CVD length / normal length (contrast kept)
    },
    "diverging": {
        "lightness_range_min": 30.0,     # J' from the darker end to the light centre
        "centre_offset_max": 0.02,       # |turning point − 0.5| as a fraction of the map
        "end_lightness_diff_max": 3.0,   # |J'(0) − J'(1)|: both arms equally dark
        "deltaE_cv_max": 0.25,           # per half
        "deltaE_ratio_max": 3.0,         # per half
        "cvd_step_min_rel": 0.1,         # per half, each CVD
        "cvd_length_ratio_min": 0.6,     # whole map, each CVD
        "cvd_arm_separation_rel_min": 0.3,  # ΔE'(i, n−1−i) under CVD / normal, i ≤ 0.4 n
    },
    "isoluminant": {
        "lightness_spread_max": 1.0,     # max J' − min J'
        "deltaE_cv_max": 0.25,
        "deltaE_ratio_max": 3.0,
        "length_min": 40.0,              # total ΔE': enough hue contrast to read values
    },
}
#: Strictness of "monotone": every neighbour step must move J' (or Y) the same way by more
#: than this (in J' units, or relative luminance for Y). Zero steps count as failures.
MONOTONE_EPS = 0.0


@dataclass
class Check:
    """One decisive check of a verifier :class:`Report`.

    Attributes
    ----------
    name : str
        The metric checked (``lightness_monotone``, ``deltaE_cv``, ...).
    value : float
        Its measured value.
    limit : str
        The threshold as text (``"<= 0.25"``).
    passed : bool
        Whether ``value`` meets ``limit``.
    """

    name: str
    value: float
    limit: str
    passed: bool

    def as_dict(self) -> dict:
        """The check as JSON-ready data.

        Returns
        -------
        dict
            ``{"name", "value", "limit", "passed"}`` (a non-finite value as None).
        """
        return {"name": self.name, "value": _num(self.value), "limit": self.limit,
                "passed": bool(self.passed)}


@dataclass
class Report:
    """Result of :func:`verify`. ``metrics`` holds every number; ``checks`` the decisive ones.

    Attributes
    ----------
    name : str
        The colormap's name.
    kind : {"sequential", "diverging", "isoluminant"}
        The design kind checked (selects :data:`THRESHOLDS`).
    n : int
        Entries sampled.
    metrics : dict
        ``{"normal" or a CVD type: {metric: value}}``, J' in CAM16-UCS units, ΔE' CAM16-UCS.
    checks : list of Check
        The decisive checks.
    curves : dict
        ``{"normal" or a CVD type: {"linear": (n, 3) linear sRGB, curve: (n,) or (n − 1,)
        arrays}}`` for the figure.
    """

    name: str
    kind: str
    n: int
    metrics: dict
    checks: list[Check] = field(default_factory=list)
    curves: dict = field(default_factory=dict, repr=False)

    @property
    def passed(self) -> bool:
        """Whether every check passed."""
        return all(c.passed for c in self.checks)

    def failures(self) -> list[str]:
        """The names of the failed checks.

        Returns
        -------
        list of str
        """
        return [c.name for c in self.checks if not c.passed]

    def as_dict(self) -> dict:
        """The report as JSON-ready data (without the curves).

        Returns
        -------
        dict
            ``{"name", "kind", "n", "passed", "metrics", "checks", "thresholds"}``.
        """
        return {"name": self.name, "kind": self.kind, "n": self.n, "passed": self.passed,
                "metrics": _jsonable(self.metrics), "checks": [c.as_dict() for c in self.checks],
                "thresholds": THRESHOLDS[self.kind]}

    def to_json(self) -> str:
        """:meth:`as_dict` as indented JSON.

        Returns
        -------
        str
        """
        return json.dumps(self.as_dict(), indent=2, allow_nan=False)

    def summary(self) -> str:
        """A few lines for a terminal: verdict, J' range and monotony, ΔE' uniformity, CVD.

        Returns
        -------
        str
        """
        m = self.metrics["normal"]
        lines = [f"{self.name} ({self.kind}, n={self.n}): {'PASS' if self.passed else 'FAIL'}",
                 f"  J' {m['lightness_min']:.1f}..{m['lightness_max']:.1f}, monotone "
                 + (f"{m['lower_lightness_monotone']}/{m['upper_lightness_monotone']} (halves), "
                    f"turning point {m['turning_point']:.3f}" if self.kind == "diverging" else
                    f"{m['lightness_monotone']}, max deviation from linear "
                    f"{m['lightness_linear_dev']:.2f}"),
                 f"  dE' mean {m['deltaE_mean']:.3f}  cv {m['deltaE_cv']:.3f}  max/min "
                 f"{m['deltaE_ratio']:.2f}  length {m['length']:.1f}",
                 f"  greyscale (luminance) monotone {m['luminance_monotone']}"]
        for cvd in CVD_TYPES:
            c = self.metrics[cvd]
            lines.append(f"  {cvd:13s} J' monotone {c['lightness_monotone']!s:5s} dE' cv "
                         f"{c['deltaE_cv']:.3f} max/min {c['deltaE_ratio']:.2f} "
                         f"length {c['length']:.1f}")
        for c in self.checks:
            lines.append(f"  [{'ok' if c.passed else 'FAIL'}] {c.name} = {_fmt(c.value)} "
                         f"(need {c.limit})")
        return "\n".join(lines)


def _num(v):
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    v = float(v)
    return v if np.isfinite(v) else None


def _fmt(v) -> str:
    return str(bool(v)) if isinstance(v, (bool, np.bool_)) else f"{float(v):.3f}"


def _jsonable(obj):
    if isinstance(obj, dict):
        return {k: _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, (bool, np.bool_, float, int, np.floating, np.integer)):
        return _num(obj)
    return obj


def _monotone(x: np.ndarray) -> tuple[bool, int]:
    """(strictly monotone in one direction?, direction +1/−1/0)."""
    d = np.diff(x)
    if np.all(d > MONOTONE_EPS):
        return True, 1
    if np.all(d < -MONOTONE_EPS):
        return True, -1
    return False, 0


def _stats(jab: np.ndarray) -> dict:
    de = np.linalg.norm(np.diff(jab, axis=0), axis=1)
    mean = float(de.mean())
    return {"deltaE_mean": mean,
            "deltaE_cv": float(de.std() / mean) if mean > 0 else np.inf,
            "deltaE_min": float(de.min()), "deltaE_max": float(de.max()),
            "deltaE_ratio": float(de.max() / de.min()) if de.min() > 0 else np.inf,
            "length": float(de.sum())}


def _measure(linear: np.ndarray, kind: str) -> tuple[dict, dict]:
    jab = linear_to_space(linear, "CAM16UCS")
    J = jab[:, 0]
    Y = linear @ LUMINANCE
    n = len(J)
    line = np.linspace(J[0], J[-1], n)
    mono, direction = _monotone(J)
    ymono, _ = _monotone(Y)
    m = {"lightness_min": float(J.min()), "lightness_max": float(J.max()),
         "lightness_start": float(J[0]), "lightness_end": float(J[-1]),
         "lightness_monotone": mono, "lightness_direction": direction,
         "lightness_linear_dev": float(np.abs(J - line).max()),
         "luminance_monotone": ymono, **_stats(jab)}
    if kind == "diverging":
        # Odd n: the centre entry belongs to both halves.
        lo, hi = slice(0, (n + 1) // 2), slice(n // 2, n)
        for tag, sl in (("lower", lo), ("upper", hi)):
            sub = {f"{tag}_{k}": v for k, v in _stats(jab[sl]).items()}
            sub[f"{tag}_lightness_monotone"] = _monotone(J[sl])[0]
            sub[f"{tag}_luminance_monotone"] = _monotone(Y[sl])[0]
            m.update(sub)
        turn = int(np.argmax(J)) if J[n // 2] >= (J[0] + J[-1]) / 2 else int(np.argmin(J))
        m["turning_point"] = turn / (n - 1)
        k = int(0.4 * n)
        curves_sep = np.linalg.norm(jab[:k + 1] - jab[::-1][:k + 1], axis=1)
        m["arm_separation_min"] = float(curves_sep.min())
    curves = {"J": J, "deltaE": np.linalg.norm(np.diff(jab, axis=0), axis=1), "Y": Y}
    if kind == "diverging":
        curves["arm_separation"] = curves_sep
    return m, curves


def _table(colormap, n: int) -> tuple[str, np.ndarray]:
    if isinstance(colormap, str):
        from .registry import lut
        return colormap, lut(colormap, n)
    arr = np.asarray(colormap, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 3 or len(arr) < 4:
        raise ValueError(f"colormap table: expected shape (n >= 4, 3) linear RGB, got {arr.shape}")
    if not np.all(np.isfinite(arr)) or arr.min() < 0 or arr.max() > 1:
        raise ValueError("colormap table: linear RGB values must be finite and in [0, 1]")
    return "<table>", arr


#: cmocean's diverging maps (its documentation's "diverging" group); the rest are sequential
#: or cyclic, which the verifier checks as sequential.
_CMOCEAN_DIVERGING = frozenset({"balance", "delta", "curl", "diff", "tarn"})


def default_kind(name: str) -> str:
    """The design kind a name declares; "sequential" when it declares none.

    A volpipe map carries its kind. A colorcet name's kind comes from its descriptive
    alias (``cet_CET_D1A`` is ``diverging_bwr_20_95_c54``, ``cet_CET_I1`` is
    ``isoluminant_cgo_70_c39``); a cmocean name is diverging for balance, delta, curl,
    diff and tarn. Everything else (matplotlib's maps included) is checked as sequential.

    Parameters
    ----------
    name : str
        A colormap name (anything else is "sequential").

    Returns
    -------
    {"sequential", "diverging", "isoluminant"}
    """
    from .maps import MAPS
    from .registry import PREFIX
    if not isinstance(name, str):
        return "sequential"
    if name.startswith(PREFIX):
        key = name[len(PREFIX):]
        key = key[:-2] if key not in MAPS and key.endswith("_r") else key
        if key in MAPS:
            return MAPS[key].kind
    elif name.startswith("cet_"):
        key = name[4:-2] if name.endswith("_r") else name[4:]
        try:
            import colorcet
            aliases = colorcet.get_aliases(key)
        except Exception:  # colorcet absent or name unknown: lut() reports that clearly
            return "sequential"
        words = [a.strip() for a in aliases.split(",")]
        if any(a.startswith("diverging") for a in words):
            return "diverging"
        if any(a.startswith("isoluminant") for a in words):
            return "isoluminant"
    elif name.startswith("cmo."):
        key = name[4:]
        while key.endswith(("_r", "_i")):
            key = key[:-2]
        if key in _CMOCEAN_DIVERGING:
            return "diverging"
    return "sequential"


def verify(colormap, *, kind: Kind | None = None, n: int = 256) -> Report:
    """Measure a colormap and check it against the pass thresholds of its kind.

    Parameters
    ----------
    colormap : str or array_like (n, 3)
        A name accepted by :func:`volpipe.colormaps.lut` (volpipe's maps, any matplotlib
        map), or a linear-RGB table.
    kind : {"sequential", "diverging", "isoluminant"}, optional
        The design to check against; default: the kind the name declares (a volpipe map's,
        a colorcet or cmocean diverging/isoluminant map's; see :func:`default_kind`), else
        sequential.
    n : int, default 256
        Entries to sample.

    Returns
    -------
    Report
        ``report.passed``, ``report.checks``, ``report.metrics`` (normal and per CVD type),
        ``report.to_json()``, ``report.summary()``.
    """
    import colour

    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 4:
        raise ValueError(f"verify: n must be an integer >= 4, got {n!r}")
    name, linear = _table(colormap, int(n))
    kind = kind or default_kind(name)
    if kind not in KINDS:
        raise ValueError(f"verify: kind {kind!r}; expected one of {', '.join(KINDS)}")
    metrics, curves = {}, {}
    metrics["normal"], curves["normal"] = _measure(linear, kind)
    for cvd in CVD_TYPES:
        mat = colour.matrix_cvd_Machado2009(cvd, 1.0)
        sim = np.clip(linear @ np.asarray(mat).T, 0.0, 1.0)
        metrics[cvd], curves[cvd] = _measure(sim, kind)
        curves[cvd]["linear"] = sim
    curves["normal"]["linear"] = linear
    if kind == "diverging":
        ref = curves["normal"]["arm_separation"]
        for cvd in CVD_TYPES:
            with np.errstate(divide="ignore", invalid="ignore"):
                rel = curves[cvd]["arm_separation"] / ref
            metrics[cvd]["arm_separation_rel"] = float(np.nanmin(np.where(ref > 0, rel, np.inf)))
    report = Report(name=name, kind=kind, n=len(linear), metrics=metrics, curves=curves)
    report.checks = _checks(metrics, kind)
    return report


def _checks(metrics: dict, kind: str) -> list[Check]:
    t = THRESHOLDS[kind]
    m = metrics["normal"]
    out: list[Check] = []
    add = lambda name, v, limit, ok: out.append(Check(name, v, limit, bool(ok)))  # noqa: E731
    if kind == "sequential":
        add("lightness_monotone", m["lightness_monotone"], "True", m["lightness_monotone"])
        rng = m["lightness_max"] - m["lightness_min"]
        add("lightness_range", rng, f">= {t['lightness_range_min']}", rng >= t["lightness_range_min"])
        add("deltaE_cv", m["deltaE_cv"], f"<= {t['deltaE_cv_max']}", m["deltaE_cv"] <= t["deltaE_cv_max"])
        add("deltaE_ratio", m["deltaE_ratio"], f"<= {t['deltaE_ratio_max']}",
            m["deltaE_ratio"] <= t["deltaE_ratio_max"])
        add("luminance_monotone", m["luminance_monotone"], "True", m["luminance_monotone"])
        for cvd in CVD_TYPES:
            c = metrics[cvd]
            add(f"{cvd}.lightness_monotone", c["lightness_monotone"], "True", c["lightness_monotone"])
            rel = c["deltaE_min"] / m["deltaE_mean"]
            add(f"{cvd}.step_min_rel", rel, f">= {t['cvd_step_min_rel']}", rel >= t["cvd_step_min_rel"])
            lr = c["length"] / m["length"]
            add(f"{cvd}.length_ratio", lr, f">= {t['cvd_length_ratio_min']}",
                lr >= t["cvd_length_ratio_min"])
    elif kind == "diverging":
        for half in ("lower", "upper"):
            add(f"{half}.lightness_monotone", m[f"{half}_lightness_monotone"], "True",
                m[f"{half}_lightness_monotone"])
            add(f"{half}.deltaE_cv", m[f"{half}_deltaE_cv"], f"<= {t['deltaE_cv_max']}",
                m[f"{half}_deltaE_cv"] <= t["deltaE_cv_max"])
            add(f"{half}.deltaE_ratio", m[f"{half}_deltaE_ratio"], f"<= {t['deltaE_ratio_max']}",
                m[f"{half}_deltaE_ratio"] <= t["deltaE_ratio_max"])
            add(f"{half}.luminance_monotone", m[f"{half}_luminance_monotone"], "True",
                m[f"{half}_luminance_monotone"])
        off = abs(m["turning_point"] - 0.5)
        add("centre_offset", off, f"<= {t['centre_offset_max']}", off <= t["centre_offset_max"])
        rng = m["lightness_max"] - m["lightness_min"]
        add("lightness_range", rng, f">= {t['lightness_range_min']}", rng >= t["lightness_range_min"])
        dj = abs(m["lightness_start"] - m["lightness_end"])
        add("end_lightness_diff", dj, f"<= {t['end_lightness_diff_max']}", dj <= t["end_lightness_diff_max"])
        for cvd in CVD_TYPES:
            c = metrics[cvd]
            for half in ("lower", "upper"):
                add(f"{cvd}.{half}.lightness_monotone", c[f"{half}_lightness_monotone"], "True",
                    c[f"{half}_lightness_monotone"])
                rel = c[f"{half}_deltaE_min"] / m[f"{half}_deltaE_mean"]
                add(f"{cvd}.{half}.step_min_rel", rel, f">= {t['cvd_step_min_rel']}",
                    rel >= t["cvd_step_min_rel"])
            lr = c["length"] / m["length"]
            add(f"{cvd}.length_ratio", lr, f">= {t['cvd_length_ratio_min']}",
                lr >= t["cvd_length_ratio_min"])
            sep = c["arm_separation_rel"]
            add(f"{cvd}.arm_separation_rel", sep, f">= {t['cvd_arm_separation_rel_min']}",
                sep >= t["cvd_arm_separation_rel_min"])
    else:  # isoluminant: constant J', uniform hue steps; CVD is reported, not required
        spread = m["lightness_max"] - m["lightness_min"]
        add("lightness_spread", spread, f"<= {t['lightness_spread_max']}", spread <= t["lightness_spread_max"])
        add("deltaE_cv", m["deltaE_cv"], f"<= {t['deltaE_cv_max']}", m["deltaE_cv"] <= t["deltaE_cv_max"])
        add("deltaE_ratio", m["deltaE_ratio"], f"<= {t['deltaE_ratio_max']}",
            m["deltaE_ratio"] <= t["deltaE_ratio_max"])
        add("length", m["length"], f">= {t['length_min']}", m["length"] >= t["length_min"])
    return out


def comparison_table(reports: list[Report], *, markdown: bool = False) -> str:
    """A table comparing verifier reports, one row per report.

    Columns: kind, J' range, monotone, ΔE' mean/cv/max-min, length, greyscale, and for each
    CVD the length ratio and the smallest step relative to the normal mean, then the verdict.

    Parameters
    ----------
    reports : list of Report
        What :func:`verify` returned.
    markdown : bool, default False
        A Markdown table instead of space-aligned columns.

    Returns
    -------
    str
    """
    head = ["map", "kind", "J' range", "J' monotone", "ΔE' mean", "ΔE' cv", "ΔE' max/min",
            "length", "grey monotone", "prot len / min", "deut len / min", "trit len / min",
            "verdict"]
    rows = []
    for r in reports:
        m = r.metrics["normal"]
        if r.kind == "diverging":
            mono = f"{m['lower_lightness_monotone']}/{m['upper_lightness_monotone']} (halves)"
            grey = f"{m['lower_luminance_monotone']}/{m['upper_luminance_monotone']}"
            cv = f"{m['lower_deltaE_cv']:.3f}/{m['upper_deltaE_cv']:.3f}"
            ratio = f"{m['lower_deltaE_ratio']:.2f}/{m['upper_deltaE_ratio']:.2f}"
        else:
            mono = "constant" if r.kind == "isoluminant" else str(m["lightness_monotone"])
            grey = "n/a" if r.kind == "isoluminant" else str(m["luminance_monotone"])
            cv, ratio = f"{m['deltaE_cv']:.3f}", f"{m['deltaE_ratio']:.2f}"
        cvd = []
        for t in CVD_TYPES:
            c = r.metrics[t]
            if r.kind == "diverging":   # the step across the centre is small by design
                rel = min(c[f"{h}_deltaE_min"] / m[f"{h}_deltaE_mean"] for h in ("lower", "upper"))
            else:
                rel = c["deltaE_min"] / m["deltaE_mean"]
            cvd.append(f"{c['length'] / m['length']:.2f} / {rel:.2f}")
        rows.append([r.name, r.kind, f"{m['lightness_min']:.1f}–{m['lightness_max']:.1f}", mono,
                     f"{m['deltaE_mean']:.3f}", cv, ratio, f"{m['length']:.1f}", grey, *cvd,
                     "pass" if r.passed else "FAIL: " + ", ".join(r.failures()[:3])
                     + (" …" if len(r.failures()) > 3 else "")])
    if markdown:
        lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        lines += ["| " + " | ".join(row) + " |" for row in rows]
        return "\n".join(lines)
    widths = [max(len(str(x)) for x in col) for col in zip(head, *rows)]
    return "\n".join("  ".join(str(x).ljust(w) for x, w in zip(row, widths)) for row in [head, *rows])
