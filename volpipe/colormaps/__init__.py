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

import importlib

# Loaded on first use (PEP 562): ``import volpipe`` imports ``volpipe.colormaps.mpl`` to
# register the maps with matplotlib, and that must not load NumPy or the designer.
_LAZY = {
    "linear_to_srgb": "._srgb", "srgb_to_linear": "._srgb",
    "Design": ".designer", "design": ".designer", "gamut_map": ".designer",
    "max_chroma": ".designer",
    "ctf_nodes": ".export", "register_matplotlib": ".export", "to_csv": ".export",
    "to_paraview_json": ".export", "to_vtk_ctf": ".export", "to_vtk_json": ".export",
    "transfer_preset": ".export",
    "MAPS": ".maps", "MapSpec": ".maps",
    "Preset": ".presets", "PresetError": ".presets", "find_preset": ".presets",
    "read_presets": ".presets",
    "PREFIX": ".registry", "names": ".registry",
    "lut": ".sources", "lut_srgb": ".sources",
    "KINDS": ".verifier", "THRESHOLDS": ".verifier", "Report": ".verifier", "verify": ".verifier",
}


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name], __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_LAZY))


__all__ = ["lut", "lut_srgb", "names", "linear_to_srgb", "srgb_to_linear", "PREFIX",
           "design", "Design", "gamut_map", "max_chroma", "verify", "Report", "KINDS",
           "THRESHOLDS", "to_vtk_ctf", "to_vtk_json", "ctf_nodes", "to_paraview_json",
           "to_csv", "register_matplotlib", "MAPS", "MapSpec", "plot_report", "Preset",
           "PresetError", "read_presets", "find_preset", "transfer_preset"]


def plot_report(report, path):
    """Draw a verifier report to a PNG (:func:`volpipe.colormaps.plot.plot_report`).

    Parameters
    ----------
    report, path
        As :func:`volpipe.colormaps.plot.plot_report`.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    from .plot import plot_report as _plot
    return _plot(report, path)
