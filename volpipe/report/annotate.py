"""Annotations on a rendered frame: a run / timestep / time label, a scale bar and the
grid's box outline with axis labels.

Everything is drawn with matplotlib into an axes whose data coordinates are the
frame's pixels (x = column, y = row, origin top-left), so the same code draws into a
copy of a PNG frame (:func:`annotate_image`, raster, one pixel per pixel) and into a
panel of a composed figure (:func:`draw_annotations`, vector in PDF/SVG). The plain
render is never changed.

* The **scale bar** measures lengths at the camera's focal point (an orbit's is the
  grid centre): a segment there along the image's horizontal is projected with the
  scene camera (:meth:`volpipe.render.camera.Camera.project`). With a perspective
  camera nearer parts of the volume look larger than the bar says. Its length is a
  1-2-5 step in km, m, cm or mm when the world unit is a length (the contest data's
  is cm), about a fifth of the frame wide.
* The **box outline** is the grid's bounding box projected with the same camera;
  edges whose two faces both face away from the camera are dashed, and each axis is
  labelled at its outermost visible edge with its name and extent.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..render.camera import Camera
from ..volume import Grid
from .labels import LENGTH_UNITS, nice_length

__all__ = ["Annotations", "frame_label", "scale_bar", "box_edges", "draw_annotations",
           "annotate_image", "DEFAULT_LABEL"]

#: Label of a frame: run and timestep id; `` · t = …`` is added where the data has a time.
DEFAULT_LABEL = "{run}  timestep {timestep}"


@dataclass(frozen=True)
class Annotations:
    """What to draw on a frame (the scene's ``annotations`` section).

    Attributes
    ----------
    label : str or None
        A format string with ``{run}``, ``{scene}``, ``{timestep}`` and ``{time}``; None: no label.
    scale_bar : bool
        A scale bar at the focal point.
    box : bool
        The grid's box outline with axis labels.
    world_unit : str or None
        The grid's length unit (``"cm"`` for the contest data); None: unnamed.
    """

    label: str | None = None
    scale_bar: bool = False
    box: bool = False
    world_unit: str | None = "cm"

    @property
    def any(self) -> bool:
        """Whether anything is drawn (a label, a scale bar or the box)."""
        return bool(self.label) or self.scale_bar or self.box

    @classmethod
    def from_config(cls, d, *, key: str = "annotations") -> "Annotations":
        """From a mapping ``{label: bool | str, scale_bar, box, world_unit}``.

        Parameters
        ----------
        d : Mapping or None
            The scene's ``annotations``; ``label: true`` means :data:`DEFAULT_LABEL`,
            missing keys are off (``world_unit`` defaults to ``"cm"``).
        key : str, default "annotations"
            The key path errors name.

        Returns
        -------
        Annotations

        Raises
        ------
        ValueError
            A ``label`` that is neither a boolean nor a string.
        """
        d = dict(d or {})
        lab = d.get("label", False)
        if lab is True:
            lab = DEFAULT_LABEL
        elif lab is False or lab is None:
            lab = None
        elif not isinstance(lab, str):
            raise ValueError(f"{key}.label: got {lab!r}, expected true, false or a format string")
        return cls(label=lab, scale_bar=bool(d.get("scale_bar", False)), box=bool(d.get("box", False)),
                   world_unit=d.get("world_unit", "cm"))


def frame_label(fmt: str, *, run=None, timestep=None, time=None, scene: str = "",
                key: str = "annotations.label") -> str:
    """Format a frame label.

    ``{time}`` is the simulation time (``""`` when unknown) and, with the default label,
    `` · t = … s`` is appended only where the data has a time (VTK's ``TimeValue`` carries
    no unit; simulation codes such as xRAGE and volpipe's generator write seconds).

    Parameters
    ----------
    fmt : str
        A format string with ``{run}``, ``{scene}``, ``{timestep}`` and ``{time}``.
    run : str, optional
        The run's name.
    timestep : int, optional
        The timestep id.
    time : float, optional
        Simulation time, seconds (4 significant digits).
    scene : str, default ""
        The scene's name.
    key : str, default "annotations.label"
        The key path errors name.

    Returns
    -------
    str
        The label, stripped.

    Raises
    ------
    ValueError
        ``fmt`` names another field or is not a valid format string.
    """
    tt = "" if time is None else f"{float(time):.4g}"
    try:
        text = fmt.format(run=run or "", timestep="" if timestep is None else timestep,
                          time=tt, scene=scene)
    except (KeyError, ValueError, IndexError) as exc:
        raise ValueError(f"{key}: {fmt!r} cannot be formatted ({exc!r}); use {{run}}, {{scene}}, "
                         "{timestep} and {time}") from None
    if fmt == DEFAULT_LABEL and time is not None:
        text += f"  ·  t = {tt} s"
    return text.strip()


def _display_length(world: float, world_unit: str | None) -> tuple[float, str]:
    """A 1-2-5 length not above ``world`` (world units) and its text, in a unit a reader
    expects: ``(length in world units, "10 km")``."""
    if world_unit in LENGTH_UNITS:
        metres = world * LENGTH_UNITS[world_unit]
        for name, f in (("km", 1e3), ("m", 1.0), ("cm", 1e-2), ("mm", 1e-3)):
            if metres >= f or name == "mm":
                n = nice_length(metres / f)
                return n * f / LENGTH_UNITS[world_unit], f"{n:g} {name}"
    n = nice_length(world)
    return n, f"{n:g} {world_unit or 'world units'}"


def scale_bar(camera: Camera, width: int, height: int, *, world_unit: str | None = "cm",
              fraction: float = 0.2) -> tuple[float, float, str]:
    """``(length in world units, length in pixels, text)`` of a scale bar at the focal point.

    The bar is the longest 1-2-5 length whose image at the focal point is at most
    ``fraction`` of the frame width.

    Parameters
    ----------
    camera : Camera
        The scene camera.
    width, height : int
        Frame size, pixels.
    world_unit : str or None, default "cm"
        The grid's length unit; a known length unit gives km, m, cm or mm text.
    fraction : float, default 0.2
        Largest bar length as a fraction of the frame width.

    Returns
    -------
    length : float
        World units.
    pixels : float
        Its length in the image, pixels.
    text : str
        E.g. ``"10 km"``.

    Raises
    ------
    ValueError
        The focal point does not project into the image.
    """
    fp = np.asarray(camera.focal_point, dtype=np.float64)
    r = np.asarray(camera.right)
    pts = camera.project(np.stack([fp - 0.5 * r, fp + 0.5 * r]), width, height)
    px_per_world = float(np.hypot(*(pts[1] - pts[0])))
    if not (np.isfinite(px_per_world) and px_per_world > 0):
        raise ValueError("scale bar: the focal point does not project into the image")
    length, text = _display_length(fraction * width / px_per_world, world_unit)
    return length, length * px_per_world, text


def box_edges(grid: Grid, camera: Camera, width: int, height: int):
    """The 12 edges of the grid's box in pixel coordinates.

    Parameters
    ----------
    grid : Grid
        Its bounds (world units) are the box.
    camera : Camera
        The scene camera.
    width, height : int
        Frame size, pixels.

    Returns
    -------
    list of (p0, p1, axis, hidden)
        ``p0``, ``p1``: (row, col) ends; ``axis``: 0, 1, 2 for x, y, z; ``hidden``: both
        faces of the edge face away from the camera.
    """
    b = np.asarray(grid.bounds, dtype=np.float64).reshape(3, 2)
    eye = np.asarray(camera.position, dtype=np.float64)
    centre = b.mean(axis=1)

    def front(axis: int, side: int) -> bool:
        n = np.zeros(3)
        n[axis] = 1.0 if side else -1.0
        if camera.projection == "perspective":
            p = centre.copy()
            p[axis] = b[axis, side]
            return float(np.dot(n, eye - p)) > 0
        return float(np.dot(n, -np.asarray(camera.forward))) > 0

    out = []
    for a in range(3):
        o1, o2 = [i for i in range(3) if i != a]
        for s1 in (0, 1):
            for s2 in (0, 1):
                p0 = np.empty(3)
                p0[o1], p0[o2], p0[a] = b[o1, s1], b[o2, s2], b[a, 0]
                p1 = p0.copy()
                p1[a] = b[a, 1]
                rc = camera.project(np.stack([p0, p1]), width, height)
                hidden = not front(o1, s1) and not front(o2, s2)
                out.append((rc[0], rc[1], a, hidden))
    return out


def _outline(fontsize: float):
    import matplotlib.patheffects as pe
    return [pe.withStroke(linewidth=max(1.0, fontsize / 5.0), foreground="black")]


def _backing() -> dict:
    """Text on a translucent dark box: reads on any render, and stays text in PDF/SVG
    (a stroke path effect would turn it into outlines that pdftotext cannot read)."""
    return {"boxstyle": "round,pad=0.25", "facecolor": "black", "alpha": 0.45, "linewidth": 0}


def draw_annotations(ax, ann: Annotations, *, width: int, height: int, camera: Camera | None = None,
                     grid: Grid | None = None, label: str | None = None,
                     fontsize: float = 8.0, color=(1.0, 1.0, 1.0)) -> None:
    """Draw ``ann`` into an axes whose data coordinates are the frame's pixels.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        With ``xlim (0, width)`` and ``ylim (height, 0)`` (set here).
    ann : Annotations
    width, height : int
        The frame's size in pixels.
    camera, grid
        Needed for the scale bar and the box.
    label : str, optional
        The formatted label (:func:`frame_label`); drawn when ``ann.label`` is set.
    fontsize : float
        Points.
    color : sRGB colour of lines and text (text on a translucent dark box, the scale bar
        outlined in black).
    """
    ax.set_xlim(0, width)
    ax.set_ylim(height, 0)
    fx = _outline(fontsize)
    pad = 0.025 * min(width, height)
    if ann.label and label:
        ax.text(pad, pad, label, color=color, fontsize=fontsize, ha="left", va="top",
                bbox=_backing())
    if ann.box:
        if camera is None or grid is None:
            raise ValueError("annotations.box needs the camera and the grid")
        edges = box_edges(grid, camera, width, height)
        centre = camera.project(np.asarray(grid.center, dtype=np.float64), width, height)
        lw = max(0.5, fontsize / 10.0)
        for p0, p1, _a, hidden in edges:
            if np.all(np.isfinite([*p0, *p1])):
                ax.plot([p0[1], p1[1]], [p0[0], p1[0]], color=color, linewidth=lw,
                        linestyle=(0, (3, 3)) if hidden else "-", alpha=0.55 if hidden else 0.9,
                        solid_capstyle="butt")
        b = np.asarray(grid.bounds).reshape(3, 2)
        for a, name in enumerate("xyz"):
            cands = [(p0, p1) for p0, p1, ax_, hid in edges if ax_ == a and not hid
                     and np.all(np.isfinite([*p0, *p1]))]
            if not cands:
                continue
            mids = [0.5 * (p0 + p1) for p0, p1 in cands]
            k = int(np.argmax([np.hypot(*(m - centre)) for m in mids]))
            m = mids[k]
            off = m - centre
            off = off / (np.hypot(*off) or 1.0) * 1.6 * fontsize
            lo, hi = _display_length_range(b[a], ann.world_unit)
            x = float(np.clip(m[1] + off[1], pad, width - pad))
            # kept off the top-left label's and the bottom scale bar's rows
            y = float(np.clip(m[0] + off[0], pad + 2.5 * fontsize, height - pad - 3.2 * fontsize))
            ha = "right" if x > 0.7 * width else "left" if x < 0.3 * width else "center"
            ax.text(x, y, f"{name}: {lo} … {hi}", color=color, fontsize=0.85 * fontsize,
                    ha=ha, va="center", bbox=_backing())
    if ann.scale_bar:
        if camera is None:
            raise ValueError("annotations.scale_bar needs the camera")
        _, px, text = scale_bar(camera, width, height, world_unit=ann.world_unit)
        x1 = width - pad
        x0 = x1 - px
        y = height - pad - 0.2 * fontsize
        ax.plot([x0, x1], [y, y], color=color, linewidth=max(1.5, fontsize / 4.0),
                solid_capstyle="butt", path_effects=fx)
        ax.text(0.5 * (x0 + x1), y - 0.5 * fontsize, text, color=color, fontsize=fontsize,
                ha="center", va="bottom", bbox=_backing())


def _display_length_range(bounds, world_unit: str | None) -> tuple[str, str]:
    """The two ends of an axis in the scale bar's unit (``'−23', '23 km'``)."""
    span = float(abs(bounds[1] - bounds[0])) or 1.0
    _, text = _display_length(span, world_unit)
    unit = text.split(" ", 1)[1]
    f = LENGTH_UNITS.get(unit, 1.0) / LENGTH_UNITS.get(world_unit, 1.0) \
        if world_unit in LENGTH_UNITS else 1.0
    lo, hi = (float(v) / f for v in bounds)
    return f"{lo:.3g}".replace("-", "−"), f"{hi:.3g} {unit}".replace("-", "−")


def annotate_image(image: np.ndarray, ann: Annotations, *, camera: Camera | None = None,
                   grid: Grid | None = None, label: str | None = None) -> np.ndarray:
    """A copy of an sRGB frame with ``ann`` drawn in.

    Text is about 1/30 of the frame height (at least 9 pixels). Pixels the annotations
    do not touch are unchanged; on a straight-alpha RGBA frame the drawn pixels become
    opaque.

    Parameters
    ----------
    image : numpy.ndarray, shape (h, w, 3) or (h, w, 4), uint8
        sRGB-encoded frame (RGBA: straight alpha).
    ann : Annotations
        What to draw.
    camera : Camera, optional
        Needed for the scale bar and the box.
    grid : Grid, optional
        Needed for the box.
    label : str, optional
        The formatted label (see :func:`frame_label`).

    Returns
    -------
    numpy.ndarray, shape and dtype of ``image``

    Raises
    ------
    ValueError
        ``image`` is not a uint8 (h, w, 3 | 4) array.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    img = np.asarray(image)
    if img.dtype != np.uint8 or img.ndim != 3 or img.shape[2] not in (3, 4):
        raise ValueError(f"annotate_image: expected uint8 (H, W, 3 | 4), got {img.dtype} {img.shape}")
    h, w = img.shape[:2]
    rgb = img[..., :3]
    dpi = 100.0
    fig = Figure(figsize=(w / dpi, h / dpi), dpi=dpi)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_axes((0.0, 0.0, 1.0, 1.0))
    ax.set_axis_off()
    ax.imshow(rgb, extent=(0, w, h, 0), interpolation="none", resample=False)
    size_px = max(9.0, h / 30.0)
    draw_annotations(ax, ann, width=w, height=h, camera=camera, grid=grid, label=label,
                     fontsize=size_px * 72.0 / dpi)
    canvas.draw()
    drawn = np.asarray(canvas.buffer_rgba())[..., :3].copy()
    if drawn.shape[:2] != (h, w):  # figure sizes round to whole pixels
        raise RuntimeError(f"annotate_image: canvas {drawn.shape[:2]} != frame {(h, w)}")
    if img.shape[2] == 3:
        return drawn
    out = img.copy()
    hit = np.any(drawn != rgb, axis=2)
    out[hit, :3] = drawn[hit]
    out[hit, 3] = 255
    return out
