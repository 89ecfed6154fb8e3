"""Scene values over time: dotted key paths, overrides and keyframe interpolation.

A keyframe gives scene values (by dotted key path, list items by index, e.g.
``transfer.v03.opacity.points`` or ``camera.azimuth``) at one timestep id. Between
two keys a value is interpolated in timestep id; before the first key and after
the last it is held. What "interpolated" means depends on the value:

- numbers: ``(1 - w) a + w b`` with ``w`` the (eased) fraction between the keys;
- lists of numbers of one shape (colours, positions, ``[lo, hi]`` ranges, control
  points with the same count): element by element, so a Gaussian's centre or a
  control point *moves* smoothly;
- piecewise-linear control points ``[[x, y], ...]`` with *different* counts: both
  functions are evaluated on the union of their x values and the y values
  interpolated, i.e. the transfer function itself is blended;
- mappings with the same keys: key by key;
- anything else (strings, booleans, null, mismatched shapes): the earlier key's
  value until the later key is reached ("step").

:func:`scene_at` turns a base scene plus keyframes into the concrete scene of one
timestep; the workflow hashes that concrete dict, so only frames whose values
changed are re-rendered.
"""
from __future__ import annotations

import bisect
import copy
import math
from typing import Any, Mapping, Sequence

from .. import configkit
from ..errors import KeyframeError

__all__ = ["KeyframeError", "split_path", "get_path", "set_path", "apply_overrides",
           "interpolate_value", "interpolate_keys", "scene_at", "ease"]


def split_path(path: str) -> list[str | int]:
    """Split a dotted key path into keys and list indices.

    Parameters
    ----------
    path : str
        Dotted key path; all-digit parts are list indices.

    Returns
    -------
    list of str or int
        ``'transfer.v02.opacity.points.1.0'`` → ``['transfer', 'v02', 'opacity', 'points',
        1, 0]`` (:func:`volpipe.configkit.split_path`).

    Raises
    ------
    KeyframeError
        For an empty path or an empty part.
    """
    return configkit.split_path(path, error=KeyframeError)


def get_path(tree: Any, path: str) -> Any:
    """The value at a dotted ``path`` (:func:`volpipe.configkit.get_path`).

    Parameters
    ----------
    tree : mapping or list
        The scene or config tree.
    path : str
        Dotted key path (list items by index).

    Returns
    -------
    object
        The value there (not a copy).

    Raises
    ------
    KeyframeError
        Naming the path, for a missing key or an index out of range.
    """
    return configkit.get_path(tree, path, error=KeyframeError)


def set_path(tree: dict, path: str, value: Any) -> None:
    """Set the value at a dotted ``path`` in place (:func:`volpipe.configkit.set_path`).

    List indices, missing mappings created, the camera's orbit/explicit form switched.

    Parameters
    ----------
    tree : dict
        The tree to modify.
    path : str
        Dotted key path (list items by index).
    value : JSON value
        The new value (stored as given, not copied).

    Raises
    ------
    KeyframeError
        Naming the path, for an index out of range or a part below a non-container.
    """
    configkit.set_path(tree, path, value, error=KeyframeError)


def apply_overrides(tree: Mapping, overrides: Mapping[str, Any]) -> dict:
    """A deep copy of ``tree`` with each dotted path in ``overrides`` set, in order.

    Parameters
    ----------
    tree : mapping
        The scene or config tree (not modified).
    overrides : mapping of str to JSON value
        Dotted key path → value (:func:`set_path`).

    Returns
    -------
    dict
        The new tree.

    Raises
    ------
    KeyframeError
        As :func:`set_path`.
    """
    return configkit.apply_overrides(tree, overrides, error=KeyframeError)


def ease(w: float, interpolation: str) -> float:
    """Map the linear fraction ``w`` through the interpolation's easing.

    Parameters
    ----------
    w : float
        Fraction of the way between two keys, in [0, 1].
    interpolation : {'linear', 'smoothstep', 'step'}
        ``w``, ``3w² - 2w³``, or 0 (hold the earlier key).

    Returns
    -------
    float
        The eased fraction, in [0, 1].

    Raises
    ------
    KeyframeError
        For another interpolation name.
    """
    if interpolation == "linear":
        return w
    if interpolation == "smoothstep":
        return w * w * (3.0 - 2.0 * w)
    if interpolation == "step":
        return 0.0
    raise KeyframeError(f"interpolation {interpolation!r} is not known; expected 'linear', "
                        "'smoothstep' or 'step'")


def _is_number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _is_points(x) -> bool:
    """``[[x, y], ...]`` with numeric, strictly increasing x: a piecewise-linear function."""
    return (isinstance(x, list) and len(x) >= 1
            and all(isinstance(p, list) and len(p) == 2 and all(map(_is_number, p)) for p in x)
            and all(x[i][0] < x[i + 1][0] for i in range(len(x) - 1)))


def _eval_points(points, xs):
    """Piecewise-linear interpolation of ``points`` at ``xs``, held outside (like numpy.interp)."""
    px = [p[0] for p in points]
    py = [p[1] for p in points]
    out = []
    for x in xs:
        if x <= px[0]:
            out.append(py[0])
        elif x >= px[-1]:
            out.append(py[-1])
        else:
            j = bisect.bisect_right(px, x)
            x0, x1, y0, y1 = px[j - 1], px[j], py[j - 1], py[j]
            out.append(y0 if x1 == x0 else y0 + (y1 - y0) * (x - x0) / (x1 - x0))
    return out


def _same_shape(a, b) -> bool:
    """Same structure, numbers at the same places, equal non-numeric leaves."""
    if _is_number(a) and _is_number(b):
        return True
    if not isinstance(a, (list, Mapping)) and not _is_number(a):
        return type(a) is type(b) and a == b
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        return all(_same_shape(x, y) for x, y in zip(a, b))
    if isinstance(a, Mapping) and isinstance(b, Mapping) and set(a) == set(b):
        return all(_same_shape(a[k], b[k]) for k in a)
    return False


def _lerp(a, b, w: float):
    if _is_number(a) and _is_number(b):
        if w == 0.0:
            return a
        if w == 1.0:
            return b
        return (1.0 - w) * a + w * b
    if isinstance(a, list):
        return [_lerp(x, y, w) for x, y in zip(a, b)]
    if isinstance(a, Mapping):
        return {k: _lerp(a[k], b[k], w) for k in a}
    return a if w < 1.0 else b


def interpolate_value(a: Any, b: Any, w: float) -> Any:
    """The value a fraction ``w`` of the way from ``a`` to ``b`` (rules in the module doc).

    Parameters
    ----------
    a, b : JSON value
        The values at the earlier and the later key.
    w : float
        Already eased fraction, in [0, 1].

    Returns
    -------
    JSON value
        Numbers, same-shaped lists and mappings blended element by element; control points
        ``[[x, y], ...]`` of different counts blended on the union of their x; anything else
        ``a`` until ``w`` reaches 1, then ``b``.

    Raises
    ------
    KeyframeError
        For ``w`` outside [0, 1] or NaN.
    """
    if not 0.0 <= w <= 1.0 or math.isnan(w):
        raise KeyframeError(f"interpolation fraction {w!r} outside [0, 1]")
    if _same_shape(a, b):
        return _lerp(a, b, w)
    if _is_points(a) and _is_points(b):
        xs = sorted({p[0] for p in a} | {p[0] for p in b})
        ya, yb = _eval_points(a, xs), _eval_points(b, xs)
        return [[x, _lerp(u, v, w)] for x, u, v in zip(xs, ya, yb)]
    # Not interpolable: hold the earlier value until the later key.
    return copy.deepcopy(a if w < 1.0 else b)


def interpolate_keys(keys: Sequence[Mapping], timestep: float, *,
                     interpolation: str = "linear") -> dict[str, Any]:
    """Values of every keyframed path at ``timestep``.

    Parameters
    ----------
    keys : sequence of mapping
        Keyframes ``{'timestep': id, 'set': {path: value, ...}}``, in any order.
        A path need not appear in every key; it is interpolated between the keys
        that give it.
    timestep : number
        The timestep id to evaluate at.
    interpolation : {'linear', 'smoothstep', 'step'}

    Returns
    -------
    dict
        ``{path: value}`` for every path that any key sets.
    """
    ease(0.5, interpolation)  # validates the name
    tracks: dict[str, list[tuple[float, Any]]] = {}
    for key in sorted(keys, key=lambda k: k["timestep"]):
        for path, value in key["set"].items():
            split_path(path)
            tracks.setdefault(path, []).append((float(key["timestep"]), value))
    out: dict[str, Any] = {}
    t = float(timestep)
    for path, track in tracks.items():
        times = [tk for tk, _ in track]
        if t <= times[0]:
            out[path] = copy.deepcopy(track[0][1])
        elif t >= times[-1]:
            out[path] = copy.deepcopy(track[-1][1])
        else:
            j = bisect.bisect_right(times, t)
            (t0, v0), (t1, v1) = track[j - 1], track[j]
            w = ease((t - t0) / (t1 - t0), interpolation)
            out[path] = interpolate_value(v0, v1, w)
    return out


def scene_at(scene: Mapping, timestep: float, *, keyframes: Mapping | None = None,
             overrides: Mapping[str, Any] | None = None) -> dict:
    """The concrete scene dict of one timestep.

    Parameters
    ----------
    scene : mapping
        The base scene (not modified).
    timestep : float
        Timestep id to evaluate the keyframes at.
    keyframes : mapping, optional
        As in the config: ``{'interpolation': ..., 'keys': [{'timestep': id, 'set': {...}},
        ...]}``.
    overrides : mapping of str to JSON value, optional
        Dotted paths set first, before the keyframed values.

    Returns
    -------
    dict
        A new scene dict.

    Raises
    ------
    KeyframeError
        For a bad key path or interpolation name.
    """
    out = apply_overrides(scene, overrides or {})
    if keyframes and keyframes.get("keys"):
        values = interpolate_keys(keyframes["keys"], timestep,
                                  interpolation=keyframes.get("interpolation", "linear"))
        out = apply_overrides(out, values)
    return out
