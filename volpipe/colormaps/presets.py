"""ParaView colour-map presets (the JSON of *Import Presets* / *Save as preset*): read, check, write.

A preset file holds one preset (a JSON object) or a list of them. The keys volpipe reads:

* ``Name`` (required), ``ColorSpace`` (``RGB``, ``HSV``, ``Lab``, ``Diverging`` or ``Step``;
  default ``RGB``; ``Lab/CIEDE2000`` is refused, its path search is not reproduced);
* ``RGBPoints``: flat x, r, g, b quadruples, colours display (sRGB-encoded) values in [0, 1],
  x non-decreasing (a repeated x is a jump);
* ``Points``: the scalar-opacity function, flat x, y, midpoint, sharpness quadruples;
* ``NanColor`` (and ``NanOpacity``), ``BelowRangeColor`` / ``AboveRangeColor`` (used only
  with ``UseBelowRangeColor`` / ``UseAboveRangeColor`` true, as ParaView does).

Other keys (``Creator``, ``License``, ``Annotations``, …) are kept in :attr:`Preset.raw`.
Every error is a :class:`PresetError` naming the file, the preset and the key.
"""
from __future__ import annotations

import difflib
import functools
import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["Preset", "PresetError", "read_presets", "parse_presets", "find_preset", "preset_dict",
           "COLOR_SPACES"]

#: ParaView ``ColorSpace`` value → volpipe's interpolation space (volpipe.colormaps.interp).
COLOR_SPACES = {"RGB": "rgb", "HSV": "hsv", "Lab": "lab", "Diverging": "diverging", "Step": "step"}


class PresetError(ValueError):
    """A preset file or entry that is not a usable ParaView preset (names file, preset, key)."""


@dataclass(frozen=True)
class Preset:
    """One checked ParaView preset.

    Attributes
    ----------
    name : str
    space : str
        volpipe's interpolation space (``COLOR_SPACES`` value).
    rgb_points : (n, 4) float64 ndarray or None
        x, r, g, b rows (sRGB-encoded colours); None for an opacity-only preset.
    opacity_points : (m, 4) float64 ndarray or None
        x, y, midpoint, sharpness rows of ``Points``.
    nan_color, below_color, above_color : (3,) tuple or None
        sRGB-encoded; below/above only where the preset switches them on.
    nan_opacity : float or None
    file : str
        Where it was read from ("" when built in memory).
    raw : dict
        The preset's JSON object as read.
    """

    name: str
    space: str = "rgb"
    rgb_points: np.ndarray | None = None
    opacity_points: np.ndarray | None = None
    nan_color: tuple | None = None
    nan_opacity: float | None = None
    below_color: tuple | None = None
    above_color: tuple | None = None
    file: str = ""
    raw: dict = field(default_factory=dict, repr=False, compare=False)


def _where(file: str, label: str) -> str:
    return f"{file}: preset {label}"


def _quads(value, where: str, key: str, *, colours: bool) -> np.ndarray:
    if not isinstance(value, list) or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
        raise PresetError(f"{where}: {key}: expected a flat list of numbers, got {str(value)[:80]}")
    if len(value) == 0 or len(value) % 4:
        what = "x, r, g, b" if colours else "x, y, midpoint, sharpness"
        raise PresetError(f"{where}: {key}: {len(value)} numbers is not a multiple of 4; expected "
                          f"{what} quadruples")
    a = np.asarray(value, dtype=np.float64).reshape(-1, 4)
    if not np.all(np.isfinite(a)):
        raise PresetError(f"{where}: {key}: expected finite numbers, got NaN or infinity")
    d = np.diff(a[:, 0])
    if np.any(d < 0):
        i = int(np.argmax(d < 0)) + 1
        raise PresetError(f"{where}: {key}: x values must increase (repeats allowed, a jump); "
                          f"point {i} has x = {a[i, 0]:g} after x = {a[i - 1, 0]:g}")
    bad = ~((a[:, 1:] >= 0) & (a[:, 1:] <= 1)).all(axis=1)
    if np.any(bad):
        i = int(np.argmax(bad))
        what = "r, g, b" if colours else "opacity, midpoint and sharpness"
        raise PresetError(f"{where}: {key}: point {i} = {a[i].tolist()}: expected {what} in [0, 1]")
    return a


def _colour(value, where: str, key: str) -> tuple | None:
    if value is None:
        return None
    ok = isinstance(value, list) and len(value) in (3, 4) and all(
        isinstance(v, (int, float)) and not isinstance(v, bool) and 0 <= v <= 1 for v in value)
    if not ok:
        raise PresetError(f"{where}: {key}: got {value!r}, expected [r, g, b] in [0, 1]")
    return tuple(float(v) for v in value[:3])


def _parse(obj, file: str, index: int | None) -> Preset:
    label = f"[{index}]" if index is not None else "(the file's only preset)"
    if not isinstance(obj, dict):
        raise PresetError(f"{_where(file, label)}: expected a JSON object with Name and RGBPoints, "
                          f"got {type(obj).__name__}")
    name = obj.get("Name")
    if not isinstance(name, str) or not name.strip():
        raise PresetError(f"{_where(file, label)}: Name: missing or empty; expected the preset's name "
                          "(a non-empty string)")
    where = _where(file, repr(name))
    cs = obj.get("ColorSpace", "RGB")
    space = {k.lower(): v for k, v in COLOR_SPACES.items()}.get(str(cs).lower())
    if space is None:
        extra = (" (Lab/CIEDE2000's shortest-path search is not reproduced; re-save the preset "
                 "with Lab)") if str(cs).lower() == "lab/ciede2000" else ""
        raise PresetError(f"{where}: ColorSpace: got {cs!r}, expected one of "
                          f"{list(COLOR_SPACES)}{extra}")
    rgb = obj.get("RGBPoints")
    pts = obj.get("Points")
    if rgb is None and pts is None:
        hint = " (categorical presets with IndexedColors are not supported)" \
            if "IndexedColors" in obj else ""
        raise PresetError(f"{where}: RGBPoints: missing; expected x, r, g, b quadruples (or "
                          f"Points for an opacity preset){hint}")
    nan_op = obj.get("NanOpacity")
    if nan_op is not None and not (isinstance(nan_op, (int, float)) and 0 <= nan_op <= 1):
        raise PresetError(f"{where}: NanOpacity: got {nan_op!r}, expected a number in [0, 1]")
    below = _colour(obj.get("BelowRangeColor"), where, "BelowRangeColor")
    above = _colour(obj.get("AboveRangeColor"), where, "AboveRangeColor")
    return Preset(
        name=name, space=space,
        rgb_points=None if rgb is None else _quads(rgb, where, "RGBPoints", colours=True),
        opacity_points=None if pts is None else _quads(pts, where, "Points", colours=False),
        nan_color=_colour(obj.get("NanColor"), where, "NanColor"),
        nan_opacity=None if nan_op is None else float(nan_op),
        below_color=below if obj.get("UseBelowRangeColor") else None,
        above_color=above if obj.get("UseAboveRangeColor") else None,
        file=file, raw=obj)


@functools.lru_cache(maxsize=64)
def _read_cached(path: str, mtime_ns: int, size: int) -> tuple[Preset, ...]:
    return tuple(parse_presets(Path(path).read_text(encoding="utf-8-sig"), source=path))


def parse_presets(text: str, *, source: str = "(text)") -> list[Preset]:
    """The presets in the JSON text of a ParaView preset file, checked.

    Parameters
    ----------
    text : str
        The file's text: one preset (a JSON object) or a list of them.
    source : str, default "(text)"
        Names the text in errors (the file's path).

    Returns
    -------
    list of Preset
        In file order (at least one).

    Raises
    ------
    PresetError
        Empty or invalid JSON, or a preset with bad keys (names ``source``, the preset and
        the key).
    """
    path = source
    if not text.strip():
        raise PresetError(f"{path}: empty file; expected a ParaView preset (a JSON object) or a "
                          "list of presets")
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise PresetError(f"{path}: not valid JSON ({exc}); expected a ParaView preset file") from None
    if isinstance(data, dict):
        return [_parse(data, path, None)]
    if not isinstance(data, list):
        raise PresetError(f"{path}: expected a ParaView preset (a JSON object) or a list of presets, "
                          f"got {type(data).__name__}")
    if not data:
        raise PresetError(f"{path}: an empty list; expected at least one preset")
    return [_parse(obj, path, i) for i, obj in enumerate(data)]


def read_presets(path) -> list[Preset]:
    """Every preset of a ParaView preset file, checked (cached on the file's mtime and size).

    Parameters
    ----------
    path : str or os.PathLike
        A ParaView preset JSON file.

    Returns
    -------
    list of Preset
        In file order.

    Raises
    ------
    FileNotFoundError
        No such file.
    PresetError
        Not a file, or not a valid preset file (see :func:`parse_presets`).
    """
    p = os.fspath(path)
    try:
        st = os.stat(p)
    except FileNotFoundError:
        raise FileNotFoundError(f"preset file {p!r} not found") from None
    if not os.path.isfile(p):
        raise PresetError(f"{p}: not a file; expected a ParaView preset JSON file")
    return list(_read_cached(p, st.st_mtime_ns, st.st_size))


def find_preset(path, name: str | None = None, *, presets=None) -> Preset:
    """The preset called ``name`` in a ParaView preset file.

    Parameters
    ----------
    path : str or os.PathLike
        The preset file (read unless ``presets`` is given; then it only names the file in
        errors).
    name : str, optional
        The preset's ``Name``; ``None`` takes the file's only preset.
    presets : list of Preset, optional
        Already-parsed presets of that file.

    Returns
    -------
    Preset

    Raises
    ------
    PresetError
        No preset of that name (the message lists the file's names and the closest ones),
        or no name given for a file holding several.
    """
    presets = read_presets(path) if presets is None else presets
    names = [p.name for p in presets]
    if name is None:
        if len(presets) == 1:
            return presets[0]
        raise PresetError(f"{os.fspath(path)}: holds {len(presets)} presets; give name: one of {names}")
    for p in presets:
        if p.name == name:
            return p
    close = difflib.get_close_matches(name, names, n=3, cutoff=0.5)
    hint = f"; closest: {close}" if close else ""
    raise PresetError(f"{os.fspath(path)}: no preset named {name!r}; it has {names}{hint}")


def preset_dict(name: str, *, rgb_points=None, space: str = "rgb", opacity_points=None,
                nan_color=None, nan_opacity=None, below_color=None, above_color=None,
                comment: str | None = None) -> dict:
    """A ParaView preset as a JSON-ready dict (write a list of these to a ``.json`` file).

    Parameters
    ----------
    name : str
        The preset's ``Name``.
    rgb_points : array_like, shape (n, 4), optional
        x, r, g, b with sRGB-encoded colours in [0, 1] (``RGBPoints``).
    space : str, default "rgb"
        Colour interpolation space, one of volpipe's names (:data:`COLOR_SPACES` values).
    opacity_points : array_like, shape (m, 2) or (m, 4), optional
        x, y, or x, y, midpoint, sharpness (``Points``; midpoint 0.5 and sharpness 0 added
        to pairs).
    nan_color, below_color, above_color : sequence of 3 floats, optional
        sRGB-encoded colours for NaN and for values below / above the range (the latter two
        also set ``UseBelowRangeColor`` / ``UseAboveRangeColor``).
    nan_opacity : float, optional
        ``NanOpacity``.
    comment : str, optional
        ``Comment``.

    Returns
    -------
    dict
        ``{"Name", "Creator": "volpipe", "ColorSpace", ...}`` with floats only.

    Raises
    ------
    ValueError
        An unknown ``space``.
    """
    inverse = {v: k for k, v in COLOR_SPACES.items()}
    if space not in inverse:
        raise ValueError(f"space {space!r}: expected one of {list(inverse)}")
    out: dict = {"Name": str(name), "Creator": "volpipe", "ColorSpace": inverse[space]}
    if comment:
        out["Comment"] = comment
    if rgb_points is not None:
        out["RGBPoints"] = [float(v) for v in np.asarray(rgb_points, dtype=np.float64).reshape(-1, 4).ravel()]
    if opacity_points is not None:
        op = np.asarray(opacity_points, dtype=np.float64)
        op = op.reshape(len(op), -1)
        if op.shape[1] == 2:
            op = np.column_stack([op, np.full(len(op), 0.5), np.zeros(len(op))])
        out["Points"] = [float(v) for v in op.ravel()]
    if nan_color is not None:
        out["NanColor"] = [float(v) for v in nan_color]
    if nan_opacity is not None:
        out["NanOpacity"] = float(nan_opacity)
    for key, c in (("BelowRangeColor", below_color), ("AboveRangeColor", above_color)):
        if c is not None:
            out[key] = [float(v) for v in c]
            out["Use" + key] = 1
    return out
