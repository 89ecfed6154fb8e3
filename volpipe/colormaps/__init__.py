"""Perceptual colormaps: lookup tables, a designer, a verifier and exports.

* :func:`lut` / :func:`lut_srgb` — (n, 3) tables, linear or sRGB-encoded, for
  ``"volpipe:<map>"`` names, any matplotlib colormap name, and colorcet (``cet_…``) and
  cmocean (``cmo.…``) names.
* :func:`design` — build a map from control points in CAM16-UCS, CIELab or Oklab.
* :func:`verify` — lightness, uniformity, CVD and greyscale checks.
* :func:`to_vtk_ctf`, :func:`to_paraview_json`, :func:`register_matplotlib` — exports.

Heavy modules (colour-science, VTK, scipy) load only when a function needs them.
"""
from __future__ import annotations

from ._srgb import linear_to_srgb, srgb_to_linear
from .designer import Design, design, gamut_map, max_chroma
from .export import ctf_nodes, register_matplotlib, to_csv, to_paraview_json, to_vtk_ctf, to_vtk_json
from .maps import MAPS, MapSpec
from .registry import PREFIX, lut, lut_srgb, names
from .verifier import KINDS, THRESHOLDS, Report, verify

__all__ = ["lut", "lut_srgb", "names", "linear_to_srgb", "srgb_to_linear", "PREFIX",
           "design", "Design", "gamut_map", "max_chroma", "verify", "Report", "KINDS",
           "THRESHOLDS", "to_vtk_ctf", "to_vtk_json", "ctf_nodes", "to_paraview_json",
           "to_csv", "register_matplotlib", "MAPS", "MapSpec", "plot_report"]


def plot_report(report, path):
    """Draw a verifier report to a PNG (see :func:`volpipe.colormaps.plot.plot_report`)."""
    from .plot import plot_report as _plot
    return _plot(report, path)
