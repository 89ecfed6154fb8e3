"""What a field and a length are called on a figure: field names, units, lengths.

A field's unit comes, in order, from the scene (``transfer.<field>.unit``), the file
(:attr:`volpipe.Volume.units`, e.g. ``ubar`` in a contest ``.vti``) and the table of the
SciVis 2018 contest fields below; its long name from the scene (``transfer.<field>.label``)
or the same table. Units are written as a reader expects them (``ubar`` → ``µbar``,
``g/cm^3`` → ``g/cm³``).
"""
from __future__ import annotations

import math

__all__ = ["CONTEST_FIELDS", "FieldLabel", "field_label", "pretty_unit", "length_text",
           "nice_length", "LENGTH_UNITS"]

#: SciVis 2018 contest arrays: field → (long name, unit). docs/figures.md lists them.
CONTEST_FIELDS = {
    "v02": ("water", "volume fraction"),
    "v03": ("asteroid", "volume fraction"),
    "tev": ("temperature", "eV"),
    "prs": ("pressure", "µbar"),
    "rho": ("density", "g/cm³"),
    "snd": ("sound speed", "cm/s"),
    "xdt": ("x velocity", "cm/s"),
    "ydt": ("y velocity", "cm/s"),
    "zdt": ("z velocity", "cm/s"),
    "grd": ("AMR level", ""),
    "mat": ("material id", ""),
}

_PRETTY = {"ubar": "µbar", "g/cm^3": "g/cm³", "cm^3": "cm³", "cm^2": "cm²", "m^3": "m³",
           "m^2": "m²", "kg/m^3": "kg/m³", "1/s": "s⁻¹"}

#: Length units a world unit can be named with, in metres.
LENGTH_UNITS = {"nm": 1e-9, "µm": 1e-6, "mm": 1e-3, "cm": 1e-2, "m": 1.0, "km": 1e3}


class FieldLabel(tuple):
    """``(field, name, unit)``; :attr:`text` is what an axis shows, e.g.
    ``prs, pressure [µbar]``."""

    def __new__(cls, field: str, name: str, unit: str):
        return super().__new__(cls, (field, name, unit))

    field = property(lambda self: self[0])
    name = property(lambda self: self[1])
    unit = property(lambda self: self[2])

    @property
    def text(self) -> str:
        """What an axis shows: ``field, name [unit]`` (name and unit where known)."""
        head = f"{self.field}, {self.name}" if self.name and self.name != self.field else self.field
        return f"{head} [{self.unit}]" if self.unit else head


def pretty_unit(unit: str) -> str:
    """A unit string as printed (``ubar`` → ``µbar``, ``g/cm^3`` → ``g/cm³``).

    Parameters
    ----------
    unit : str
        A unit as a file states it (None and ``""`` give ``""``).

    Returns
    -------
    str
        The printed form; unknown strings are kept (stripped).
    """
    u = str(unit or "").strip()
    return _PRETTY.get(u, u)


def field_label(field: str, *, file_unit: str = "", entry=None) -> FieldLabel:
    """The name and unit shown for ``field``.

    Parameters
    ----------
    field : str
        The array name (``"v02"``).
    file_unit : str
        The unit the file states (:attr:`volpipe.Volume.units`; ``""`` when none).
    entry : mapping, optional
        The scene's ``transfer.<field>`` entry; its ``label`` and ``unit`` win.

    Returns
    -------
    FieldLabel
        The contest fields' names and units are known; others get an empty name.
    """
    entry = entry or {}
    name, unit = CONTEST_FIELDS.get(field, ("", ""))
    if file_unit:
        unit = pretty_unit(file_unit)
    if entry.get("label") is not None:
        name = str(entry["label"])
    if entry.get("unit") is not None:
        unit = str(entry["unit"])
    return FieldLabel(field, name, unit)


def nice_length(target: float) -> float:
    """The largest 1, 2 or 5 × 10^k not above ``target``.

    Parameters
    ----------
    target : float
        Finite, > 0.

    Returns
    -------
    float

    Raises
    ------
    ValueError
        ``target`` is not a finite number > 0.
    """
    if not (target > 0 and math.isfinite(target)):
        raise ValueError(f"length {target!r}: expected a finite number > 0")
    k = math.floor(math.log10(target))
    for m in (5.0, 2.0, 1.0):
        if m * 10.0 ** k <= target * (1 + 1e-12):
            return m * 10.0 ** k
    return 10.0 ** k  # not reached


def length_text(length: float, world_unit: str | None) -> str:
    """A world length for a reader, 3 significant digits.

    Parameters
    ----------
    length : float
        World units.
    world_unit : str or None
        The grid's unit; a length unit (:data:`LENGTH_UNITS`) converts to km, m, cm or mm.

    Returns
    -------
    str
        ``length_text(9375, "cm")`` → ``'93.8 m'``; an unknown unit:
        ``'9.38e+03 world units'``.
    """
    if world_unit in LENGTH_UNITS:
        metres = length * LENGTH_UNITS[world_unit]
        for name, f in (("km", 1e3), ("m", 1.0), ("cm", 1e-2), ("mm", 1e-3)):
            if metres >= f or name == "mm":
                return f"{metres / f:.3g} {name}"
    return f"{length:.3g} {world_unit or 'world units'}"
