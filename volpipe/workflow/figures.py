"""The figure and legend jobs: a composed figure per scene and run (a row of timesteps
with their labels and legends, :mod:`volpipe.report.compose`), and the legend image
that animations and contact sheets append below their frames.

Both rebuild each timestep's concrete scene from its job spec (the same one the frame
was rendered with: keyframes, range modes and orbit applied), so the legends state the
transfer functions the frames really used.
"""
from __future__ import annotations

import os
from pathlib import Path
from types import SimpleNamespace
from typing import Mapping, Sequence

import numpy as np

__all__ = ["scene_figure", "legend_image", "frame_rgba"]


def frame_rgba(path: str | os.PathLike) -> np.ndarray:
    """A rendered frame as linear premultiplied RGBA.

    Parameters
    ----------
    path : path-like
        The frame: an EXR (read as stored) or a PNG (decoded from sRGB, straight alpha
        premultiplied; opaque without alpha).

    Returns
    -------
    numpy.ndarray, shape (H, W, 4), float64
        Linear premultiplied RGBA.

    Raises
    ------
    ValueError
        For an EXR without an alpha channel (naming the file).
    """
    from ..colormaps import srgb_to_linear
    from ..io.images import read_image
    px, meta = read_image(path)
    if meta["float"]:
        if px.shape[2] < 4:
            raise ValueError(f"frame {str(path)!r}: expected RGBA channels, got {meta['channels']}")
        return np.asarray(px[..., :4], dtype=np.float64)
    rgb = srgb_to_linear(np.asarray(px[..., :3], dtype=np.float64))
    a = px[..., 3:4].astype(np.float64) if px.shape[2] >= 4 else np.ones(rgb.shape[:2] + (1,))
    return np.concatenate([rgb * a, a], axis=2)


def _items(specs, stores, frames, stats):
    from .stages import job_scene
    if not (len(specs) == len(stores) == len(frames)):
        raise ValueError(f"figure: {len(specs)} specs, {len(stores)} store entries and "
                         f"{len(frames)} frames; expected one of each per timestep")
    scenes, items = [], []
    for spec, store, frame in zip(specs, stores, frames):
        scene, ts, _ = job_scene(spec, store, stats=stats)
        rgba = frame_rgba(frame)
        want = (scene.image["height"], scene.image["width"])
        if rgba.shape[:2] != want:
            raise ValueError(f"frame {str(frame)!r} is {rgba.shape[1]}x{rgba.shape[0]}; its job "
                             f"spec renders {want[1]}x{want[0]} (rerun the render stage)")
        scenes.append(scene)
        items.append((ts, SimpleNamespace(rgba=rgba, camera=scene.camera_for(ts.grid))))
    return scenes, items


def scene_figure(specs: Sequence[Mapping], stores: Sequence[str], frames: Sequence[str],
                 outputs: Sequence[str], *, settings: Mapping, stats: str | None = None,
                 title: str | None = None) -> list[Path]:
    """Write one scene's figure (every path in ``outputs``: .pdf, .svg, .png).

    Parameters
    ----------
    specs : sequence of mapping
        Per timestep: the job spec (:func:`volpipe.workflow.plan.job_spec`).
    stores : sequence of str
        Per timestep: the store entry directory.
    frames : sequence of str
        Per timestep: the rendered frame (EXR or PNG).
    outputs : sequence of path
        Figure files; the suffix picks the format.
    settings : mapping
        The config's ``figure`` section (``width_mm``, ``dpi``, ``histogram``, ``annotations``).
    stats : path, optional
        The run's ``stats.json`` (for 'global' range modes).
    title : str, optional
        Figure title.

    Returns
    -------
    list of Path
        The files written, in the order of ``outputs``.

    Raises
    ------
    ValueError
        When the three sequences differ in length, or a frame's size is not its spec's.
    """
    from ..report.annotate import Annotations
    from ..report.compose import scene_panels, write_figure
    ann = Annotations.from_config(settings.get("annotations") or {}, key="figure.annotations")
    scenes, items = _items(specs, stores, frames, stats)
    panels = scene_panels(scenes, items, annotations=ann,
                          histogram=bool(settings.get("histogram", True)),
                          scene_name=specs[0].get("scene_name", ""))
    return [write_figure(panels, out, annotations=ann, width_mm=float(settings.get("width_mm", 180)),
                         dpi=float(settings.get("dpi", 200)), title=title) for out in outputs]


def legend_image(spec: Mapping, store: str, out_png: str | os.PathLike, *,
                 stats: str | None = None, width_px: int | None = None,
                 world_unit: str | None = "cm") -> Path:
    """The legends of a job spec's scene at its timestep as one PNG.

    For ``volpipe animate --legend`` and ``volpipe contact-sheet --legend``.

    Parameters
    ----------
    spec : mapping
        The job spec (:func:`volpipe.workflow.plan.job_spec`).
    store : str
        The timestep's store entry directory.
    out_png : path-like
        The PNG to write (atomically).
    stats : str, optional
        The run's ``stats.json`` (for 'global' range modes).
    width_px : int, optional
        Image width in pixels; default twice the frame width, so it stays sharp resized to a
        frame or a contact sheet.
    world_unit : str or None
        Name of one world unit in the legends (``None``: "world unit").

    Returns
    -------
    Path
        The PNG written.
    """
    from ..report.compose import scene_legends, write_legends
    from .stages import job_scene
    scene, ts, _ = job_scene(spec, store, stats=stats)
    return write_legends(scene_legends(scene, ts, world_unit=world_unit), out_png,
                         width_px=int(width_px or 2 * scene.image["width"]))
