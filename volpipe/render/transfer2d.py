"""2-D transfer functions over (value f, gradient magnitude |∇f|).

Two kinds of primitives, each with its own linear RGB colour; all primitives of a
field (and the field's 1-D transfer function) combine as separate media
(docs/shading.md, "Multi-field mixing"): ``a = 1 − Π(1 − a_n)`` — Levoy's rule for several
isovalues — and the colour is the extinction-weighted mean
``Σ τ_n c_n / Σ τ_n`` with ``τ_n = −ln(1 − a_n)``. Opacities are per opacity unit
length (docs/architecture.md); the renderer applies the step correction afterwards.

**Levoy isovalue contour** (Levoy 1988, "Display of surfaces from volume data",
eq. 3) with surface value ``f_v``, thickness ``r`` (world length) and opacity ``α_v``::

    α = α_v                                 if |∇f| = 0 and f = f_v
    α = α_v · (1 − |f_v − f| / (r·|∇f|))    if |∇f| > 0 and |f_v − f| ≤ r·|∇f|
    α = 0                                   otherwise

``|f_v − f| / |∇f|`` is the first-order distance to the isosurface, so the surface
has the same apparent thickness ``r`` wherever it is, steep or shallow. In the
(f, |∇f|) plane the support is a wedge with apex at (f_v, 0).

**Kniss triangle widget** (Kniss, Kindlmann, Hansen 2001): apex at value ``v0`` on
the ``|∇f| = 0`` axis, half-width growing linearly to ``w`` at ``|∇f| = g_top``:
``hw(g) = w·g/g_top``; active for ``gmin ≤ |∇f| ≤ gmax`` (default ``[0, g_top]``).
With ``u = |f − v0| / hw(g)``::

    α = α_w                               if u ≤ 1 − falloff
    α = α_w · (1 − u) / falloff           if 1 − falloff < u ≤ 1
    α = 0                                 if u > 1 or |∇f| outside [gmin, gmax]

``falloff = 0`` (default) is a hard-edged triangle, ``falloff = 1`` a tent across
the whole width. At ``hw = 0`` (the apex) only ``f = v0`` is inside.

Evaluation: :func:`tf2d_eval` is the exact per-sample evaluation (a Numba device
function over the parameter arrays, in :mod:`volpipe.render.kernels.tf2d`; importable
from here, loaded on first use, so that this module imports no Numba). A baked (value × gradient) table, the usual
shortcut, is measured in tests/naive_tf2d_lut.py; the exact evaluation is what
the renderer should use: a Levoy wedge is only ``2·r·|∇f|`` wide in value, so near
``|∇f| = 0`` no finite table resolves it (docs/shading.md has the measured errors).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

from .. import configkit

__all__ = ["LevoySurface", "Triangle", "TransferFunction2D", "tf2d_eval", "pack", "scene_tf2d", "evaluate",
           "LEVOY_COLS", "TRIANGLE_COLS"]

# Parameter array layouts (float64 rows), for the kernels.
L_VALUE, L_RADIUS, L_OPACITY, L_R, L_G, L_B = range(6)
LEVOY_COLS = 6
T_VALUE, T_WIDTH, T_GTOP, T_GMIN, T_GMAX, T_OPACITY, T_FALLOFF, T_R, T_G, T_B = range(10)
TRIANGLE_COLS = 10


def __getattr__(name):
    # The device functions, from their kernel module on first use (imports Numba).
    if name in ("tf2d_eval", "tf2d_eval_rows"):
        from .kernels import tf2d
        return getattr(tf2d, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


# --------------------------------------------------------------------------- Python API

def _num(x, path, *, lo=None, lo_open=False, hi=None):
    if isinstance(x, bool) or not isinstance(x, (int, float, np.integer, np.floating)) \
            or not math.isfinite(float(x)):
        raise ValueError(f"{path}: expected a finite number, got {x!r}")
    x = float(x)
    if lo is not None and (x < lo or (lo_open and x == lo)):
        raise ValueError(f"{path}: expected a number {'>' if lo_open else '>='} {lo}, got {x!r}")
    if hi is not None and x > hi:
        raise ValueError(f"{path}: expected a number <= {hi}, got {x!r}")
    return x


def _color(c, path):
    if isinstance(c, (str, bytes, Mapping)) or not isinstance(c, Sequence) and not isinstance(c, np.ndarray):
        raise ValueError(f"{path}: expected a linear RGB triple [r, g, b] of numbers >= 0, got {c!r}")
    vals = list(c)
    if len(vals) != 3:
        raise ValueError(f"{path}: expected a linear RGB triple [r, g, b] of numbers >= 0, got {c!r}")
    return tuple(_num(v, f"{path}[{k}]", lo=0.0) for k, v in enumerate(vals))


@dataclass(frozen=True)
class LevoySurface:
    """One isovalue contour surface (Levoy 1988, eq. 3).

    Parameters
    ----------
    value : float
        Surface value ``f_v`` (field units).
    radius : float
        Thickness ``r`` in **world** units (> 0).
    opacity : float
        ``α_v`` in [0, 1], per opacity unit length.
    color : tuple of float (r, g, b)
        Straight linear RGB (≥ 0).

    Raises
    ------
    ValueError
        For a value that is not finite or outside its range, naming ``levoy.<key>``.
    """

    value: float
    radius: float
    opacity: float = 1.0
    color: tuple = (1.0, 1.0, 1.0)

    def __post_init__(self):
        object.__setattr__(self, "value", _num(self.value, "levoy.value"))
        object.__setattr__(self, "radius", _num(self.radius, "levoy.radius", lo=0.0, lo_open=True))
        object.__setattr__(self, "opacity", _num(self.opacity, "levoy.opacity", lo=0.0, hi=1.0))
        object.__setattr__(self, "color", _color(self.color, "levoy.color"))


@dataclass(frozen=True)
class Triangle:
    """A Kniss triangle widget in the (value, |∇f|) plane.

    Parameters
    ----------
    value : float
        Apex value ``v0`` on the ``|∇f| = 0`` axis (field units).
    width : float
        Half-width ``w`` (field units) at ``|∇f| = gradient`` (> 0).
    gradient : float
        ``g_top`` (field units per world unit, > 0).
    opacity : float
        ``α_w`` in [0, 1] per opacity unit length.
    color : tuple of float (r, g, b)
        Straight linear RGB (≥ 0).
    gradient_range : tuple of float (gmin, gmax), optional
        Active ``|∇f|`` band (field units per world unit, ``0 <= gmin < gmax``;
        default ``(0, g_top)``).
    falloff : float
        Fraction of the half-width over which opacity ramps to 0 at the edges, in
        [0, 1] (0: hard edges, 1: tent).

    Raises
    ------
    ValueError
        For a value that is not finite or outside its range, naming ``triangles.<key>``.
    """

    value: float
    width: float
    gradient: float
    opacity: float = 1.0
    color: tuple = (1.0, 1.0, 1.0)
    gradient_range: tuple | None = None
    falloff: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "value", _num(self.value, "triangles.value"))
        object.__setattr__(self, "width", _num(self.width, "triangles.width", lo=0.0, lo_open=True))
        object.__setattr__(self, "gradient", _num(self.gradient, "triangles.gradient", lo=0.0, lo_open=True))
        object.__setattr__(self, "opacity", _num(self.opacity, "triangles.opacity", lo=0.0, hi=1.0))
        object.__setattr__(self, "color", _color(self.color, "triangles.color"))
        object.__setattr__(self, "falloff", _num(self.falloff, "triangles.falloff", lo=0.0, hi=1.0))
        gr = self.gradient_range
        if gr is None:
            gr = (0.0, self.gradient)
        else:
            if isinstance(gr, (str, bytes, Mapping)) or len(list(gr)) != 2:
                raise ValueError(f"triangles.gradient_range: expected [gmin, gmax], got {gr!r}")
            lo = _num(list(gr)[0], "triangles.gradient_range[0]", lo=0.0)
            hi = _num(list(gr)[1], "triangles.gradient_range[1]", lo=0.0)
            if not hi > lo:
                raise ValueError(f"triangles.gradient_range: expected gmin < gmax, got {list(gr)!r}")
            gr = (lo, hi)
        object.__setattr__(self, "gradient_range", gr)


@dataclass(frozen=True)
class TransferFunction2D:
    """The 2-D part of one field's transfer function: Levoy surfaces and triangles.

    Parameters
    ----------
    levoy : sequence of LevoySurface
        Isovalue contour surfaces (radius in world units).
    triangles : sequence of Triangle
        Triangle widgets on the (value, |grad f|) plane.

    Raises
    ------
    ValueError
        For items of another type.

    Examples
    --------
    >>> tf = TransferFunction2D(levoy=[LevoySurface(value=0.5, radius=1.0)])
    >>> bool(tf), evaluate(tf, [0.5, 1.0, 1.9], 1.0)[:, 3].tolist()
    (True, [1.0, 0.5, 0.0])
    """

    levoy: tuple = ()
    triangles: tuple = ()

    def __post_init__(self):
        object.__setattr__(self, "levoy", tuple(self.levoy))
        object.__setattr__(self, "triangles", tuple(self.triangles))
        for s in self.levoy:
            if not isinstance(s, LevoySurface):
                raise ValueError(f"levoy: expected LevoySurface items, got {s!r}")
        for t in self.triangles:
            if not isinstance(t, Triangle):
                raise ValueError(f"triangles: expected Triangle items, got {t!r}")

    def __bool__(self) -> bool:
        return bool(self.levoy or self.triangles)

    def levoy_array(self) -> np.ndarray:
        """The Levoy surfaces as kernel parameter rows.

        Returns
        -------
        float64 array (n, LEVOY_COLS)
            Columns value (field units), radius (world units), opacity, r, g, b.
        """
        a = np.zeros((len(self.levoy), LEVOY_COLS))
        for i, s in enumerate(self.levoy):
            a[i] = (s.value, s.radius, s.opacity, *s.color)
        return a

    def triangle_array(self) -> np.ndarray:
        """The triangle widgets as kernel parameter rows.

        Returns
        -------
        float64 array (m, TRIANGLE_COLS)
            Columns value, width (field units), g_top, gmin, gmax (field units per world
            unit), opacity, falloff, r, g, b.
        """
        a = np.zeros((len(self.triangles), TRIANGLE_COLS))
        for i, t in enumerate(self.triangles):
            a[i] = (t.value, t.width, t.gradient, t.gradient_range[0], t.gradient_range[1],
                    t.opacity, t.falloff, *t.color)
        return a

    @classmethod
    def from_config(cls, cfg: Mapping, *, path: str, voxel: float,
                    default_color=None) -> "TransferFunction2D":
        """Parse the ``levoy`` and ``triangles`` keys of a field's transfer entry.

        Parameters
        ----------
        cfg : mapping
            The entry. ``levoy: [{value, radius, opacity, color}]`` — ``radius`` in
            voxels of the smallest spacing (docs/architecture.md's unit for lengths in
            configs), ``opacity`` default 1; ``triangles: [{value, width, gradient,
            opacity, color, gradient_range, falloff}]``. Other keys are ignored here
            (they belong to the 1-D part).
        path : str
            Key path of the entry for errors (``"transfer.v02"``).
        voxel : float
            World length of one voxel (> 0): ``radius`` is multiplied by it.
        default_color : callable (value) -> (r, g, b), optional
            Colour of an item whose ``color`` is missing or null (the renderer passes
            the entry's colormap at the surface / apex value); white without one.

        Returns
        -------
        TransferFunction2D

        Raises
        ------
        ValueError
            For a value the scene schema refuses or a ``gradient_range`` with
            ``gmin >= gmax``, naming the key path.
        """
        voxel = _num(voxel, "voxel", lo=0.0, lo_open=True)
        # types, bounds, required and unknown keys: the scene schema's levoy / triangles items
        configkit.validate({k: cfg[k] for k in ("levoy", "triangles") if k in cfg},
                           _entry_schema_2d(), at=path, finite=True)

        def colour(item, value):
            c = item.get("color")
            if c is None:
                return (1.0, 1.0, 1.0) if default_color is None else tuple(
                    float(x) for x in default_color(value))
            return tuple(float(x) for x in c)

        levoy = tuple(LevoySurface(value=float(item["value"]), radius=float(item["radius"]) * voxel,
                                   opacity=float(item.get("opacity", 1.0)),
                                   color=colour(item, item["value"]))
                      for item in cfg.get("levoy", []))
        tris = []
        for k, item in enumerate(cfg.get("triangles", [])):
            gr = item.get("gradient_range")
            if gr is not None and not gr[1] > gr[0]:  # a relation between values: not in the schema
                raise ValueError(f"{path}.triangles[{k}].gradient_range: got {list(gr)!r}, "
                                 "expected gmin < gmax")
            tris.append(Triangle(
                value=float(item["value"]), width=float(item["width"]),
                gradient=float(item["gradient"]), opacity=float(item.get("opacity", 1.0)),
                color=colour(item, item["value"]),
                gradient_range=None if gr is None else (float(gr[0]), float(gr[1])),
                falloff=float(item.get("falloff", 0.0))))
        return cls(levoy, tuple(tris))


def _entry_schema_2d() -> dict:
    """The JSON schema of a transfer entry's ``levoy`` and ``triangles`` keys (taken from
    ``volpipe/schemas/scene.schema.json``, where they are documented)."""
    entry = configkit.load_schema("scene")["properties"]["transfer"]["additionalProperties"]
    return {"type": "object", "properties": {k: entry["properties"][k] for k in ("levoy", "triangles")}}


def scene_tf2d(scene, grid, *, default_colors=None) -> dict:
    """The 2-D part of every ``transfer`` entry of a scene, in entry order.

    Parameters
    ----------
    scene : volpipe.Scene
    grid : Grid
        Its smallest spacing is the voxel of ``radius`` (world units).
    default_colors : mapping of entry name to callable(value) -> (r, g, b), optional
        Colour of primitives given without one. Default: the entry's own colour at
        the primitive's value — its constant ``color``, or its colour map at the
        value's position in ``range`` (so a surface on the water field is the
        water's colour, not white).

    Returns
    -------
    dict of {str: TransferFunction2D}
        One per entry, empty ones included.

    Raises
    ------
    ValueError
        For a bad ``levoy`` or ``triangles`` value, naming the scene file and key path.
    """
    out = {}
    where = f"{scene.source}: " if getattr(scene, "source", None) else ""
    tfs = None
    for name, spec in scene.transfer.items():
        if default_colors is not None:
            dc = default_colors.get(name)
        else:
            if tfs is None and (spec.get("levoy") or spec.get("triangles")):
                tfs = scene.transfer_functions(grid)
            tf = tfs[name] if tfs is not None else None
            dc = None if tf is None else (
                lambda v, tf=tf: tuple(float(x) for x in tf.color_at(tf.coordinate(v))))
        try:
            out[name] = TransferFunction2D.from_config(spec, path=f"transfer.{name}",
                                                       voxel=grid.min_spacing, default_color=dc)
        except ValueError as exc:
            raise ValueError(f"{where}{exc}") from None
    return out


def pack(tfs) -> tuple:
    """Concatenate the parameter arrays of several entries for the kernel.

    Parameters
    ----------
    tfs : sequence of TransferFunction2D
        One per channel K; empty ones allowed.

    Returns
    -------
    levoy : float64 array (N, LEVOY_COLS)
        Every channel's :meth:`TransferFunction2D.levoy_array` rows, in channel order.
    levoy_span : int64 array (K, 2)
        Each channel's rows ``[start, stop)`` of ``levoy``.
    tris : float64 array (M, TRIANGLE_COLS)
        Every channel's :meth:`TransferFunction2D.triangle_array` rows.
    tri_span : int64 array (K, 2)
        Each channel's rows ``[start, stop)`` of ``tris``.
    """
    ls, ts = [], []
    lspan = np.zeros((len(tfs), 2), dtype=np.int64)
    tspan = np.zeros((len(tfs), 2), dtype=np.int64)
    nl = nt = 0
    for k, tf in enumerate(tfs):
        la, ta = tf.levoy_array(), tf.triangle_array()
        lspan[k] = (nl, nl + len(la))
        tspan[k] = (nt, nt + len(ta))
        nl += len(la)
        nt += len(ta)
        ls.append(la)
        ts.append(ta)
    levoy = np.concatenate(ls) if ls else np.zeros((0, LEVOY_COLS))
    tris = np.concatenate(ts) if ts else np.zeros((0, TRIANGLE_COLS))
    return (np.ascontiguousarray(levoy, dtype=np.float64), lspan,
            np.ascontiguousarray(tris, dtype=np.float64), tspan)


def evaluate(tf: TransferFunction2D, values, gradients) -> np.ndarray:
    """Exact TF at arrays of (value, |∇f|): float64 (..., 4) straight RGB + opacity.

    Parameters
    ----------
    tf : TransferFunction2D
        The 2-D transfer function.
    values : array_like, any shape
        Field values.
    gradients : array_like, broadcastable to ``values``
        |grad f|, field units per world unit.

    Returns
    -------
    ndarray, shape values.shape + (4,), float64
        Straight linear RGB and opacity per opacity unit (the primitives combined as
        separate media).

    Examples
    --------
    See :class:`TransferFunction2D`.
    """
    f = np.asarray(values, dtype=np.float64)
    g = np.broadcast_to(np.asarray(gradients, dtype=np.float64), f.shape)
    from .kernels.tf2d import eval_arrays

    out = np.empty((f.size, 4))
    eval_arrays(tf.levoy_array(), tf.triangle_array(), np.ascontiguousarray(f.ravel()),
                 np.ascontiguousarray(g.ravel()), out)
    return out.reshape(f.shape + (4,))


