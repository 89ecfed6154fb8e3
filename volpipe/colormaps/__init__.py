"""Perceptual colormaps: lookup tables, a designer, a verifier and exports.

* :func:`lut` / :func:`lut_srgb` — (n, 3) tables, linear or sRGB-encoded, for
  ``"volpipe:<map>"`` names, any matplotlib colormap name, and colorcet (``cet_…``) and
  cmocean (``cmo.…``) names, and for every mapping a scene's ``colormap`` takes: control
  points, ParaView preset files and LUT files (:mod:`volpipe.colormaps.sources`).
* :func:`read_presets` / :func:`find_preset` — ParaView preset files, checked.
* :func:`design` — build a map from control points in CAM16-UCS, CIELab or Oklab.
* :func:`verify` — lightness, uniformity, CVD and greyscale checks.
* :func:`to_vtk_ctf`, :func:`to_paraview_json`, :func:`register_matplotlib` — exports;
  :func:`transfer_preset` — a transfer function (colour and opacity) as a ParaView preset.

Heavy modules (colour-science, VTK, scipy) load only when a function needs them.
"""
from __future__ import annotations

from ._srgb import linear_to_srgb, srgb_to_linear
from .designer import Design, design, gamut_map, max_chroma
from .export import (ctf_nodes, register_matplotlib, to_csv, to_paraview_json, to_vtk_ctf, to_vtk_json,
                     transfer_preset)
from .maps import MAPS, MapSpec
from .presets import Preset, PresetError, find_preset, read_presets
from .registry import PREFIX, names
from .sources import lut, lut_srgb
from .verifier import KINDS, THRESHOLDS, Report, verify

__all__ = ["lut", "lut_srgb", "names", "linear_to_srgb", "srgb_to_linear", "PREFIX",
           "design", "Design", "gamut_map", "max_chroma", "verify", "Report", "KINDS",
           "THRESHOLDS", "to_vtk_ctf", "to_vtk_json", "ctf_nodes", "to_paraview_json",
           "to_csv", "register_matplotlib", "MAPS", "MapSpec", "plot_report", "Preset",
           "PresetError", "read_presets", "find_preset", "transfer_preset"]


def plot_report(report, path):
    """Draw a verifier report to a PNG (see :func:`volpipe.colormaps.plot.plot_report`)."""
    from .plot import plot_report as _plot
    return _plot(report, path)
