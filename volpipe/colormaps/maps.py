"""volpipe's own colormaps: a few CAM16-UCS control points each, designed by
:func:`volpipe.colormaps.designer.design` into the tables shipped in
``volpipe/data/colormaps`` (``volpipe colormap design --write`` after editing a map in
``volpipe/data/colormaps/maps.json``; see :mod:`volpipe.colormaps.tables`).

Control points are (J', C, h°): CAM16-UCS lightness (0–100), chroma about the neutral axis
and hue angle (see :mod:`volpipe.colormaps.spaces`). For the sequential maps the points sit
at positions proportional to their lightness, so J' is exactly linear along the map and the
points' own J' values are met. Each map records its design ``kind``, which selects the
verifier's checks (:data:`volpipe.colormaps.verifier.THRESHOLDS`).
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path


@dataclass(frozen=True)
class MapSpec:
    """One volpipe map: control points, designer options, verifier kind and rationale.

    Attributes
    ----------
    points : tuple of (float, float, float)
        CAM16-UCS control points (J' 0–100, chroma about the neutral axis, hue in degrees).
    kind : {"sequential", "diverging", "isoluminant"}
        Selects the verifier's checks.
    field : str
        The quantity it is meant for.
    why : str
        One sentence: why it suits its field.
    options : dict
        Keyword arguments for :func:`volpipe.colormaps.designer.design`.
    """

    points: tuple[tuple[float, float, float], ...]
    kind: str
    field: str
    why: str
    options: dict = field(default_factory=dict)

    @property
    def design_kwargs(self) -> dict:
        """``options`` for :func:`~volpipe.colormaps.designer.design`, with the control points'
        positions proportional to their J' when the lightness is linear."""
        kw = dict(self.options)
        if kw.get("lightness", "linear") == "linear" and "positions" not in kw:
            j = [p[0] for p in self.points]
            kw["positions"] = [(v - j[0]) / (j[-1] - j[0]) for v in j]
        return kw


def _load(path: Path) -> dict[str, MapSpec]:
    """The maps of ``volpipe/data/colormaps/maps.json`` (the design parameters as data,
    beside the tables designed from them): ``{name: MapSpec}``."""
    raw = json.loads(path.read_text(encoding="utf-8"))
    return {name: MapSpec(points=tuple(tuple(float(x) for x in p) for p in d["points"]),
                          kind=d["kind"], field=d["field"], why=d["why"],
                          options=dict(d.get("options", {})))
            for name, d in raw.items()}


#: volpipe's maps by name, from ``volpipe/data/colormaps/maps.json``: edit a map there,
#: then ``volpipe colormap design --write`` regenerates its table.
MAPS: dict[str, MapSpec] = _load(Path(__file__).resolve().parents[1] / "data" / "colormaps"
                                 / "maps.json")
