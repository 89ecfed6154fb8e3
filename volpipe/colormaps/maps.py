"""volpipe's own colormaps: a few CAM16-UCS control points each, designed by
:func:`volpipe.colormaps.designer.design` into the tables shipped in
``volpipe/data/colormaps`` (``volpipe colormap design --write`` after editing a map here;
see :mod:`volpipe.colormaps.tables`).

Control points are (J', C, h°): CAM16-UCS lightness (0–100), chroma about the neutral axis
and hue angle (see :mod:`volpipe.colormaps.spaces`). For the sequential maps the points sit
at positions proportional to their lightness, so J' is exactly linear along the map and the
points' own J' values are met. Each map records its design ``kind``, which selects the
verifier's checks (:data:`volpipe.colormaps.verifier.THRESHOLDS`).
"""
from __future__ import annotations

from dataclasses import dataclass, field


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

    points: tuple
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


MAPS: dict[str, MapSpec] = {
    "water": MapSpec(
        points=((96.0, 7.0, 210.0), (62.0, 24.0, 237.0), (20.0, 17.0, 262.0)),
        kind="sequential", field="v02 (volume fraction of water, 0–1)",
        why=("Blues from pale ice-blue (thin spray, low fraction) to deep navy (solid ocean, "
             "fraction 1): the colour of water, with lightness falling linearly so the amount "
             "of water reads as 'ink density' and stays ordered in greyscale and under CVD.")),
    "asteroid": MapSpec(
        points=((93.0, 6.0, 80.0), (62.0, 26.0, 65.0), (20.0, 14.0, 45.0)),
        kind="sequential", field="v03 (volume fraction of asteroid, 0–1)",
        why=("Warm grey through ochre to dark brown, hues 45–80° that sit opposite the "
             "water map's 210–262°, so rock and water stay distinct where they mix; "
             "lightness falls like the water map so both fractions read the same way.")),
    "heat": MapSpec(
        points=((8.0, 20.0, 18.0), (38.0, 37.0, 28.0), (62.0, 34.0, 48.0),
                (80.0, 30.0, 80.0), (97.0, 14.0, 100.0)),
        kind="sequential", field="tev (temperature, eV)",
        why=("Black-body-like dark red → red → orange → yellow → near-white with lightness "
             "rising linearly from J' 8 to 97: hotter is brighter, as incandescence is, which "
             "makes the hot core of the impact and airburst the most salient thing in frame.")),
    "pressure": MapSpec(
        points=((14.0, 14.0, 170.0), (55.0, 28.0, 145.0), (95.0, 20.0, 108.0)),
        kind="sequential", field="prs (pressure, µbar, on a log scale)",
        why=("Dark teal through green to pale yellow-green: a green family none of the other "
             "field maps uses, and a long linear lightness ramp (J' 14–95) so the many "
             "decades of log pressure, from thin air to the shock, get even perceptual steps.")),
    "diverging": MapSpec(
        points=((35.0, 31.0, 262.0), (96.0, 0.0, 0.0), (35.0, 31.0, 25.0)),
        kind="diverging", field="signed differences (e.g. renderer minus reference)",
        options={"lightness": "piecewise", "chroma": "linear"},
        why=("Blue and red arms of equal lightness and chroma meeting at a light neutral "
             "grey: zero difference disappears into the background, the sign is the hue "
             "and the magnitude the darkness, symmetric in ΔE' so neither sign looks larger.")),
    "isoluminant": MapSpec(
        points=((65.0, 22.0, 260.0), (65.0, 22.0, 80.0)),
        kind="isoluminant", field="a scalar overlaid on a shaded render",
        options={"lightness": "constant", "hue": "ccw", "chroma": "linear"},
        why=("Constant J' 65 and chroma, hue turning blue → magenta → red → orange: it adds "
             "no lightness of its own, so the shading of the surface it is painted on still "
             "carries the shape while hue carries the value (not for CVD viewers: a hue-only "
             "code loses much of its contrast under CVD, see the verifier's numbers).")),
}
