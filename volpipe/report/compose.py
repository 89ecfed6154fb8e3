"""Figure files: renders, their legends and labels composed with matplotlib.

:func:`write_figure` lays out one or more :class:`Panel` (a render with its camera,
grid, label and legends) in a row (or ``columns`` per row) at a physical width and
DPI, with the annotations of :mod:`volpipe.report.annotate` drawn over each render
and the legends of :mod:`volpipe.report.legend` (1-D) and
:mod:`volpipe.report.tf2d_plot` (2-D) below. A legend that is the same in every panel —
the same transfer function, as with fixed or global range modes — is drawn once for the
figure (its histograms pooled); the others (a range or opacity that changes over time)
under their own panel.
PDF and SVG keep text, lines and legends as vectors (the renders are embedded images at
their own resolution); PNG is rasterised at the DPI.

:func:`scene_panels` builds the panels of one scene from rendered timesteps.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..render.transfer import TransferFunction
from .annotate import Annotations, draw_annotations, frame_label
from .labels import field_label
from .legend import LegendData, draw_legend, field_histogram, legend_data
from .tf2d_plot import ValueGradient, value_gradient

__all__ = ["Panel", "write_figure", "scene_panels", "scene_legends", "write_legends",
           "split_legends", "shared_legends", "FORMATS", "MM"]

FORMATS = ("pdf", "svg", "png")
#: Inches per millimetre.
MM = 1.0 / 25.4


@dataclass
class Panel:
    """One render in a figure.

    Attributes
    ----------
    image : ndarray (H, W, 3 | 4)
        sRGB-encoded colour in [0, 1] (straight alpha when 4 channels), e.g. from
        :func:`volpipe.io.images.composite`.
    camera, grid : the render's camera and grid (for the scale bar and the box).
    label : str, optional
        The frame label (drawn when the annotations have one).
    title : str, optional
        Text above the panel.
    legends : list of LegendData or ValueGradient
    """

    image: np.ndarray
    camera: object = None
    grid: object = None
    label: str | None = None
    title: str | None = None
    legends: list = field(default_factory=list)


def _same(a, b) -> bool:
    return type(a) is type(b) and a.same_as(b)


def split_legends(panels) -> tuple[list, list]:
    """The legends every panel has alike, and per panel the rest.

    Panels of one scene have their legends in the same order; a legend is shared when it is
    the same in every panel (same transfer function: fixed or global ranges, no keyframe on
    it). A shared legend's 1-D histogram is the sum of the panels' histograms.

    Parameters
    ----------
    panels : sequence of Panel
        At least one.

    Returns
    -------
    shared : list of LegendData or ValueGradient
    own : list of list
        Per panel, its legends that are not shared (all of them when the panels have
        different numbers of legends).
    """
    first = panels[0].legends
    if any(len(p.legends) != len(first) for p in panels):
        return [], [list(p.legends) for p in panels]
    same = [all(_same(lg, p.legends[k]) for p in panels) for k, lg in enumerate(first)]
    shared = []
    for k, lg in enumerate(first):
        if not same[k]:
            continue
        if isinstance(lg, LegendData) and lg.histogram is not None \
                and all(p.legends[k].histogram is not None for p in panels):
            lg = lg.with_histogram(sum(p.legends[k].histogram[0] for p in panels),
                                   lg.histogram[1])
        shared.append(lg)
    return shared, [[lg for k, lg in enumerate(p.legends) if not same[k]] for p in panels]


def shared_legends(panels) -> list | None:
    """The legends when all of them are shared (:func:`split_legends`), else None.

    Parameters
    ----------
    panels : sequence of Panel

    Returns
    -------
    list or None
    """
    shared, own = split_legends(panels)
    return None if any(own) else shared


def _legend_height_mm(lg) -> float:
    return 46.0 if isinstance(lg, ValueGradient) else 27.0


def write_figure(panels, path: str | os.PathLike, *, annotations: Annotations | None = None,
                 width_mm: float = 180.0, dpi: float = 300.0, columns: int | None = None,
                 title: str | None = None, fontsize: float = 7.0) -> Path:
    """Compose panels into a figure file (.pdf, .svg or .png by suffix); atomic.

    Parameters
    ----------
    panels : sequence of Panel
    path : path-like
    annotations : Annotations, optional
        Drawn over every render (default: none).
    width_mm : float
        Physical width of the figure; the height follows from the layout.
    dpi : float
        Resolution of a PNG (and of the PDF/SVG's raster parts, which are the renders
        at their own size).
    columns : int, optional
        Panels per row (default all in one row).
    title : str, optional
        Text above all panels.
    fontsize : float
        Points, for labels and legends.

    Returns
    -------
    pathlib.Path
        ``path``, the written figure.

    Raises
    ------
    ValueError
        A suffix other than .pdf/.svg/.png, no panels, ``width_mm`` below 20 or ``dpi``
        outside [30, 2400].
    """
    import matplotlib
    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    from ..io._common import atomic_path

    path = Path(path)
    fmt = path.suffix.lstrip(".").lower()
    if fmt not in FORMATS:
        raise ValueError(f"figure {str(path)!r}: suffix must be .pdf, .svg or .png")
    panels = list(panels)
    if not panels:
        raise ValueError(f"figure {str(path)!r}: no renders to compose")
    if not (math.isfinite(width_mm) and width_mm >= 20):
        raise ValueError(f"--width-mm {width_mm!r}: expected a width of at least 20 mm")
    if not (math.isfinite(dpi) and 30 <= dpi <= 2400):
        raise ValueError(f"--dpi {dpi!r}: expected a number in [30, 2400]")
    ann = annotations or Annotations()
    n = len(panels)
    cols = n if not columns else max(1, min(int(columns), n))
    rows = math.ceil(n / cols)
    shared, own = split_legends(panels)
    margin, gap, title_h = 2.0, 1.5, (6.0 if title else 0.0)
    ptitle_h = 4.0 if any(p.title for p in panels) else 0.0
    pw = (width_mm - 2 * margin - (cols - 1) * gap) / cols
    heights = [pw * p.image.shape[0] / p.image.shape[1] for p in panels]
    row_h = [max(heights[r * cols:(r + 1) * cols]) + ptitle_h for r in range(rows)]
    # legends: the shared ones in rows of up to three below everything, the others under
    # their panel; text sized to the panel width so labels stay inside their column
    own_h = max((sum(_legend_height_mm(lg) for lg in o) for o in own), default=0.0)
    small = min(fontsize, max(4.0, pw / 7.0))
    per_row = min(3, len(shared)) if shared else 0
    shared_rows = [shared[i:i + per_row] for i in range(0, len(shared), per_row)] if shared else []
    shared_h = sum(max(_legend_height_mm(lg) for lg in r) for r in shared_rows)
    total_h = (margin + title_h + sum(h + own_h for h in row_h) + gap * (rows - 1)
               + (gap + shared_h if shared_h else 0.0) + margin)
    fig = Figure(figsize=(width_mm * MM, total_h * MM), dpi=dpi)
    fig.patch.set_facecolor("white")

    def rect(x_mm, y_top_mm, w_mm, h_mm):  # axes rectangle from mm, origin top-left
        return (x_mm / width_mm, 1.0 - (y_top_mm + h_mm) / total_h, w_mm / width_mm, h_mm / total_h)

    if title:
        fig.text(0.5, 1.0 - (margin + 0.5 * title_h) / total_h, title, ha="center", va="center",
                 fontsize=fontsize + 2)
    lmar, bmar, rmar = 14.0, 8.0, 4.0  # room for a legend's y and x labels and last tick, mm
    y = margin + title_h
    for r in range(rows):
        for c in range(cols):
            k = r * cols + c
            if k >= n:
                break
            p = panels[k]
            x = margin + c * (pw + gap)
            h_img, w_img = p.image.shape[:2]
            ax = fig.add_axes(rect(x, y + ptitle_h, pw, heights[k]))
            ax.set_axis_off()
            ax.imshow(p.image, extent=(0, w_img, h_img, 0), interpolation="none")
            if p.title:
                ax.set_title(p.title, fontsize=fontsize, pad=2)
            if ann.any:
                draw_annotations(ax, ann, width=w_img, height=h_img, camera=p.camera,
                                 grid=p.grid, label=p.label, fontsize=small)
            ly = y + row_h[r]
            for lg in own[k]:
                lh = _legend_height_mm(lg)
                lax = fig.add_axes(rect(x + lmar, ly + 1.5, pw - lmar - rmar, lh - bmar - 1.5))
                _draw(lax, lg, small)
                ly += lh
        y += row_h[r] + own_h + gap
    if shared_rows:
        for row in shared_rows:
            # each legend a half (two or fewer) or a third of the width, the row centred
            slots = max(len(row), 2)
            lw = (width_mm - 2 * margin - (slots - 1) * 3.0) / slots
            x0 = 0.5 * (width_mm - len(row) * lw - (len(row) - 1) * 3.0)
            for j, lg in enumerate(row):
                x = x0 + j * (lw + 3.0)
                lh = max(_legend_height_mm(g) for g in row)
                lax = fig.add_axes(rect(x + lmar, y + 1.5, lw - lmar - rmar,
                                        _legend_height_mm(lg) - bmar - 1.5))
                _draw(lax, lg, fontsize)
            y += lh
    # text stays text: SVG <text> elements, PDF TrueType (editable, and pdftotext reads it)
    with matplotlib.rc_context({"svg.fonttype": "none", "pdf.fonttype": 42}), \
            atomic_path(path) as tmp:
        fig.savefig(tmp, format=fmt, dpi=dpi, facecolor="white",
                    metadata=({"Creator": "volpipe"} if fmt in ("pdf", "svg") else None))
    return path


def _draw(ax, lg, fontsize: float) -> None:
    if isinstance(lg, ValueGradient):
        lg.draw(ax, fontsize=fontsize)
    else:
        draw_legend(ax, lg, fontsize=fontsize)


def scene_panels(scene, items, *, annotations: Annotations | None = None, histogram: bool = True,
                 world_unit: str | None = None, scene_name: str = "") -> list[Panel]:
    """The panels of one scene's renders.

    Parameters
    ----------
    scene : Scene or sequence of Scene
        The scene of every render, or one per render (keyframed scenes differ).
    items : sequence of (Timestep, RenderResult-like)
        Each timestep with its render: an object with ``rgba`` (H, W, 4) linear
        premultiplied and ``camera``.
    annotations : Annotations, optional
        For the label format (default: the scene's ``annotations``).
    histogram : bool
        Draw each legend over its field's histogram at that timestep.
    world_unit : str, optional
        Default: ``annotations.world_unit``.
    scene_name : str, optional
        ``{scene}`` in the label (default: the scene's ``name``).

    Returns
    -------
    list of Panel
        One per item, the render composited over the scene background (sRGB uint8).

    Raises
    ------
    ValueError
        A list of scenes of another length than ``items``.
    """
    from ..io.images import composite

    items = list(items)
    scenes = list(scene) if isinstance(scene, (list, tuple)) else [scene] * len(items)
    if len(scenes) != len(items):
        raise ValueError(f"scene_panels: {len(scenes)} scenes for {len(items)} renders")
    out = []
    for sc, (ts, res) in zip(scenes, items):
        ann = annotations or Annotations.from_config(sc.annotations)
        wu = world_unit if world_unit is not None else ann.world_unit
        grid = ts.grid
        colour, alpha = composite(res.rgba, sc.image["background"])
        img = colour if alpha is None else np.concatenate([colour, alpha[..., None]], axis=2)
        legends = scene_legends(sc, ts, world_unit=wu, histogram=histogram)
        label = None
        if ann.label:
            label = frame_label(ann.label, run=ts.run, timestep=ts.timestep,
                                time=getattr(ts, "time", None), scene=scene_name or sc.name)
        out.append(Panel(image=img, camera=res.camera, grid=grid, label=label, legends=legends))
    return out


def scene_legends(scene, ts, *, world_unit: str | None = "cm", histogram: bool = True) -> list:
    """One legend per transfer entry of ``scene`` at timestep ``ts``: a :class:`LegendData`
    (over the field's histogram at ``ts`` when ``histogram``) or, for an entry with a 2-D
    transfer function, a :class:`ValueGradient`. An entry coloured by another field
    (``color_field`` / ``color_range``) gets a grey opacity legend and a colour-only legend
    of that field's ramp. Modes other than composite show the first entry only (the one they
    classify); an isosurface shows its colour ramp (alpha is 1).

    Parameters
    ----------
    scene : Scene
    ts : Timestep
        Holds the scene's fields (their histograms and units).
    world_unit : str or None, default "cm"
        The grid's length unit (for the opacity-per-length axis).
    histogram : bool, default True
        Draw each 1-D legend over its field's histogram.

    Returns
    -------
    list of LegendData or ValueGradient
    """
    from ..render.transfer2d import scene_tf2d
    grid = ts.grid
    t2 = scene_tf2d(scene, grid)
    mode = scene.render["mode"]
    tfs = scene.transfer_functions(grid)
    if mode != "composite":  # the other modes classify the first entry's field only
        tfs = dict([next(iter(tfs.items()))])
    out = []
    for name, tf in tfs.items():
        vol = ts[name]
        lab = field_label(name, file_unit=vol.units, entry=scene.transfer[name])
        if t2.get(name):
            out.append(value_gradient(vol, t2[name], lab, value_range=tf.range,
                                      unit_length=world_unit or "world unit"))
            continue
        entry = scene.transfer[name]
        other = entry.get("color_field") not in (None, name) or entry.get("color_range") is not None
        lg = legend_data(tf, lab, world_unit=world_unit, voxel=grid.min_spacing, colour=not other,
                         opacity=mode != "isosurface", mode=mode)
        if histogram:
            lg = lg.with_histogram(*field_histogram(tf, vol.data))
        out.append(lg)
        if other:  # the colour comes from another field (or range): its own ramp
            cf = entry.get("color_field") or name
            ctf = TransferFunction(range=tuple(entry.get("color_range") or entry["range"]),
                                   scale=entry.get("color_scale") or entry.get("scale", "linear"),
                                   colormap=entry.get("colormap"), color=entry.get("color"),
                                   key=f"transfer.{name}.color_range")
            clab = field_label(cf, file_unit=ts[cf].units, entry=scene.transfer.get(cf))
            out.append(legend_data(ctf, clab, world_unit=world_unit, opacity=False))
    return out


def write_legends(legends, path: str | os.PathLike, *, width_px: int = 512,
                  background=(255, 255, 255)) -> Path:
    """The legends stacked in one PNG (to append below frames); atomic.

    Parameters
    ----------
    legends : sequence of LegendData or ValueGradient
        At least one.
    path : str or os.PathLike
        The PNG.
    width_px : int, default 512
        Image width, pixels; the layout (and text) scales with it.
    background : tuple of 3 ints, default (255, 255, 255)
        sRGB 0–255.

    Returns
    -------
    pathlib.Path
        ``path``, the written legend image.

    Raises
    ------
    ValueError
        No legends.
    """
    import matplotlib
    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    from ..io._common import atomic_path
    legends = list(legends)
    if not legends:
        raise ValueError(f"legend image {str(path)!r}: the scene has no transfer entries")
    # one layout (3.2 in wide, 7 pt text) at any pixel width: text scales with the image
    w_in, fs = 3.2, 7.0
    dpi = max(30.0, width_px / w_in)
    heights = [(0.62 if isinstance(lg, ValueGradient) else 0.36) * w_in for lg in legends]
    fig = Figure(figsize=(w_in, sum(heights)), dpi=dpi)
    fig.patch.set_facecolor(tuple(c / 255 for c in background))
    top = 1.0
    for lg, h in zip(legends, heights):
        f = h / sum(heights)
        lax = fig.add_axes((0.2, top - f + 0.3 * f, 0.74, 0.62 * f))
        _draw(lax, lg, fs)
        top -= f
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=dpi, facecolor=fig.get_facecolor())
    return Path(path)
