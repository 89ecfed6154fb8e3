"""Exports of a colormap: VTK colour transfer function, ParaView preset, CSV, matplotlib;
and of a whole 1-D transfer function as a ParaView preset (:func:`transfer_preset`).

Colour spaces, stated once:

* volpipe's renderer and :func:`volpipe.colormaps.lut` work in **linear** sRGB.
* ``vtkColorTransferFunction`` in its default ``RGB`` colour space interpolates **linearly
  in whatever values its nodes hold**; VTK applies no transfer curve to them. A VTK scene
  that composites these values and whose output is then sRGB-encoded (as volpipe's PNG
  writer does) reproduces volpipe's colours only if the nodes are **linear** — hence
  ``to_vtk_ctf(..., space="linear")`` (the default). The VTK render must pass this
  CTF itself (``volume.prop.SetColor(ctf)`` / ``vtkVolumeProperty.SetColor``) with
  ``n`` equal to the renderer's LUT size, and not ``cmap="volpipe:…"``: pyvista builds its
  lookup table from the matplotlib colormap's sRGB-encoded values, which VTK would then
  blend as if they were linear.
* ParaView presets hold display (sRGB-encoded) values and ParaView blends them as such, so
  :func:`to_paraview_json` writes sRGB nodes by default.
"""
from __future__ import annotations

import json
from typing import Literal

import numpy as np

from .registry import lut, lut_srgb, names

NodeSpace = Literal["linear", "srgb"]


def _table(name: str, n: int, space: str) -> np.ndarray:
    if space == "linear":
        return lut(name, n)
    if space == "srgb":
        return lut_srgb(name, n)
    raise ValueError(f"space {space!r}: expected 'linear' or 'srgb'")


def _range(scalar_range) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in scalar_range)
    except (TypeError, ValueError):
        raise ValueError(f"scalar_range: expected (low, high), got {scalar_range!r}") from None
    if not (np.isfinite(lo) and np.isfinite(hi) and hi > lo):
        raise ValueError(f"scalar_range: expected finite low < high, got {scalar_range!r}")
    return lo, hi


def ctf_nodes(name: str, n: int = 256, *, space: NodeSpace = "linear",
              scalar_range=(0.0, 1.0)) -> np.ndarray:
    """Nodes (x, r, g, b) of the colour transfer function.

    Node i sits at x = low + i / (n − 1) · (high − low) and holds entry i of
    ``lut(name, n)`` (``space="linear"``) or ``lut_srgb(name, n)`` (``"srgb"``).

    Parameters
    ----------
    name : str
        Colormap name (see :func:`volpipe.colormaps.names`).
    n : int, default 256
        Nodes.
    space : {"linear", "srgb"}, default "linear"
        Linear sRGB or sRGB-encoded node colours.
    scalar_range : (float, float), default (0, 1)
        Data values of the first and last node (finite, low < high).

    Returns
    -------
    numpy.ndarray, shape (n, 4), float64
        x, then r, g, b in [0, 1].

    Raises
    ------
    ValueError
        An unknown ``space`` or a bad ``scalar_range``.
    """
    lo, hi = _range(scalar_range)
    rgb = _table(name, n, space)
    x = lo + np.linspace(0.0, 1.0, len(rgb)) * (hi - lo)
    return np.column_stack([x, rgb])


def to_vtk_ctf(name: str, n: int = 256, *, space: NodeSpace = "linear", scalar_range=(0.0, 1.0)):
    """A ``vtkColorTransferFunction`` whose n nodes are the colormap's LUT entries.

    Parameters
    ----------
    name : str
        Colormap name (see :func:`volpipe.colormaps.names`).
    n : int, default 256
        Nodes; use the same n as the renderer's LUT for identical colours between nodes too.
    space : {"linear", "srgb"}, default "linear"
        Values stored in the nodes. VTK interpolates linearly in RGB between them
        (``SetColorSpaceToRGB``), so "linear" means blending in linear light, as volpipe does.
    scalar_range : (float, float), default (0, 1)
        Data values of the first and last node.

    Returns
    -------
    vtkColorTransferFunction
        Clamping on (values outside the range take the end colours).
    """
    from vtkmodules.vtkRenderingCore import vtkColorTransferFunction

    nodes = ctf_nodes(name, n, space=space, scalar_range=scalar_range)
    ctf = vtkColorTransferFunction()
    ctf.SetColorSpaceToRGB()
    ctf.SetClamping(True)
    for x, r, g, b in nodes:
        ctf.AddRGBPoint(float(x), float(r), float(g), float(b))
    return ctf


def to_vtk_json(name: str, n: int = 256, *, space: NodeSpace = "linear",
                scalar_range=(0.0, 1.0)) -> str:
    """The colour transfer function's nodes as JSON.

    Parameters
    ----------
    name, n, space, scalar_range
        As :func:`ctf_nodes`.

    Returns
    -------
    str
        ``{"name", "space", "color_space": "RGB", "interpolation", "n",
        "nodes": [[x, r, g, b], ...]}``, indented.
    """
    nodes = ctf_nodes(name, n, space=space, scalar_range=scalar_range)
    return json.dumps({"name": name, "space": space, "color_space": "RGB",
                       "interpolation": "linear in node values", "n": len(nodes),
                       "nodes": [[float(v) for v in row] for row in nodes]}, indent=1)


def to_paraview_json(name: str, n: int = 256, *, space: NodeSpace = "srgb",
                     scalar_range=(0.0, 1.0)) -> str:
    """A ParaView colormap preset (importable with *Import Presets*), as a JSON string.

    ParaView treats ``RGBPoints`` as display values and interpolates them in RGB, so the
    default writes sRGB-encoded nodes; pass ``space="linear"`` only for pipelines that
    encode their output themselves.

    Parameters
    ----------
    name, n, scalar_range
        As :func:`ctf_nodes`.
    space : {"srgb", "linear"}, default "srgb"
        Values of the ``RGBPoints``.

    Returns
    -------
    str
        A JSON list holding one preset (``Name``, ``ColorSpace: RGB``, ``RGBPoints`` as
        flat x, r, g, b, ``NanColor`` magenta).
    """
    nodes = ctf_nodes(name, n, space=space, scalar_range=scalar_range)
    preset = {"Name": name, "Creator": "volpipe", "ColorSpace": "RGB",
              "NanColor": [1.0, 0.0, 1.0],
              "Comment": f"volpipe colormap {name}, {len(nodes)} {space} nodes",
              "RGBPoints": [float(v) for v in nodes.ravel()]}
    return json.dumps([preset], indent=1)


def transfer_preset(tf, name: str, *, n: int = 256) -> dict:
    """A volpipe transfer function as one ParaView preset (a JSON-ready dict).

    Parameters
    ----------
    tf : volpipe.render.transfer.TransferFunction
    name : str
        The preset's ``Name``.
    n : int, default 256
        Nodes of ``RGBPoints`` and ``Points``, at ``tf.value_at(k / (n − 1))``: evenly spaced in
        the scale's units (log-spaced data values for ``scale: log10``).

    Returns
    -------
    dict
        ``RGBPoints`` with sRGB-encoded colours (RGB space), ``Points`` the opacity per
        ``tf.opacity_unit`` (midpoint 0.5, sharpness 0), and the colormap's NaN and
        below/above-range colours where it has them. Importing it into a transfer function
        over the same range and scale (``{file, name}``) gives the same tables within
        round-off at the nodes and within 1/255 between them.
    """
    from ._srgb import linear_to_srgb
    from .presets import preset_dict

    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 2:
        raise ValueError(f"n: got {n!r}, expected an integer >= 2")
    x = np.linspace(0.0, 1.0, int(n))
    values = tf.value_at(x)
    srgb = np.clip(linear_to_srgb(np.clip(tf.color_at(x), 0.0, 1.0)), 0.0, 1.0)
    special = {k: (None if getattr(tf, k) is None
                   else np.clip(linear_to_srgb(getattr(tf, k)), 0.0, 1.0))
               for k in ("nan_color", "below_color", "above_color")}
    return preset_dict(name, rgb_points=np.column_stack([values, srgb]),
                       opacity_points=np.column_stack([values, tf.opacity_of(values)]),
                       comment=(f"volpipe transfer function over [{tf.range[0]:g}, {tf.range[1]:g}] "
                                f"({tf.scale}); opacity per unit length {tf.opacity_unit:g} "
                                "(ParaView's ScalarOpacityUnitDistance)"),
                       **special)


def to_csv(name: str, n: int = 256) -> str:
    """A colormap as CSV text, in both linear and encoded sRGB.

    Parameters
    ----------
    name : str
        Colormap name.
    n : int, default 256
        Rows.

    Returns
    -------
    str
        A header ``x,r_linear,g_linear,b_linear,r_srgb,g_srgb,b_srgb`` and ``n`` rows, x
        evenly spaced in [0, 1], 9 decimals.
    """
    lin, srgb = lut(name, n), lut_srgb(name, n)
    x = np.linspace(0.0, 1.0, n)
    rows = ["x,r_linear,g_linear,b_linear,r_srgb,g_srgb,b_srgb"]
    rows += [",".join(f"{v:.9f}" for v in (x[i], *lin[i], *srgb[i])) for i in range(n)]
    return "\n".join(rows) + "\n"


def register_matplotlib(n: int = 256) -> list[str]:
    """Register volpipe's maps (and their ``_r`` reverses) with matplotlib.

    ``import volpipe`` already does this (see :mod:`volpipe.colormaps.mpl`); call it
    again for another table size. Afterwards ``matplotlib.colormaps["volpipe:water"]``
    and ``cmap="volpipe:water"`` work.

    Parameters
    ----------
    n : int, default 256
        Entries of each registered ``ListedColormap``.

    Returns
    -------
    list of str
        The registered names (``volpipe:<map>`` and ``volpipe:<map>_r``).
    """
    from .mpl import register
    return register(n)
