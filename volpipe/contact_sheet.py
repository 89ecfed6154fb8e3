"""Contact sheets: a labelled grid of a scene's frames over time, for papers.

Tiles keep the frames' aspect ratio; they are resized (Lanczos, in sRGB 8-bit like
any image viewer) only when ``tile_width`` asks for it. Labels go in a strip under
each tile, so they never cover the data. The PNG carries the given metadata as
text chunks and is written atomically.
"""
from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Sequence

import numpy as np

from ._frames import load_font, append_below, png_text, read_frame

__all__ = ["contact_sheet", "grid_shape"]


def grid_shape(n: int, columns: int = 0) -> tuple[int, int]:
    """The rows and columns of a contact sheet of ``n`` tiles.

    Parameters
    ----------
    n : int
        Number of tiles, at least 1.
    columns : int
        Columns wanted (at most ``n`` are used); 0 picks ``ceil(sqrt(n))``, about a square.

    Returns
    -------
    rows, columns : int

    Raises
    ------
    ValueError
        For ``n < 1`` or ``columns < 0``.
    """
    if n < 1:
        raise ValueError(f"contact sheet: {n} tiles; expected at least 1")
    if columns < 0:
        raise ValueError(f"contact sheet: columns {columns}; expected >= 0")
    cols = columns or math.ceil(math.sqrt(n))
    cols = min(cols, n)
    return math.ceil(n / cols), cols


def contact_sheet(frames: Sequence[str | os.PathLike], path: str | os.PathLike, *,
                  labels: Sequence[str] | None = None, columns: int = 0, tile_width: int = 0,
                  title: str | None = None, background=(255, 255, 255),
                  metadata: dict | None = None, legend: str | os.PathLike | None = None) -> Path:
    """Write a grid image of ``frames``.

    Parameters
    ----------
    frames : sequence of path
        Image files, all of one size, in reading order (left to right, top to bottom).
    path : path
        Output PNG.
    labels : sequence of str, optional
        One caption per frame, drawn under its tile.
    columns : int
        Tiles per row (0: about square).
    tile_width : int
        Tile width in pixels (0: the frames' own width).
    title : str, optional
        A heading above the grid.
    background : (r, g, b)
        Sheet colour, sRGB 8-bit.
    metadata : dict, optional
        PNG text chunks (config hash, versions, ...).
    legend : path, optional
        An image (the scene's legends) appended below the grid, resized to its width.

    Returns
    -------
    pathlib.Path
        ``path``; the image is ``columns * (tile + gap) + gap`` pixels wide.
    """
    from PIL import Image, ImageDraw
    from tqdm import tqdm
    from .io._common import atomic_path

    frames = [Path(f) for f in frames]
    rows, cols = grid_shape(len(frames), columns)
    if labels is not None and len(labels) != len(frames):
        raise ValueError(f"contact sheet {str(path)!r}: {len(labels)} labels for {len(frames)} "
                         "frames; expected one per frame")
    bg = tuple(int(c) for c in background)
    tiles = []
    size = None
    for f in tqdm(frames, desc="tiles", unit="tile", mininterval=1.0):
        rgb = read_frame(f, background=bg)
        if size is None:
            size = rgb.shape[:2]
        elif rgb.shape[:2] != size:
            raise ValueError(f"frame {str(f)!r} is {rgb.shape[1]}x{rgb.shape[0]}; expected "
                             f"{size[1]}x{size[0]} like {str(frames[0])!r}")
        im = Image.fromarray(rgb)
        if tile_width and tile_width != rgb.shape[1]:
            th = max(1, round(rgb.shape[0] * tile_width / rgb.shape[1]))
            im = im.resize((tile_width, th), Image.LANCZOS)
        tiles.append(im)
    tw, th = tiles[0].size
    font_px = max(10, min(32, tw // 14))
    font = load_font(font_px)
    gap = max(4, tw // 40)
    label_h = (font_px + gap) if labels is not None else 0
    title_h = (int(font_px * 1.4) + 2 * gap) if title else 0
    W = cols * (tw + gap) + gap
    H = title_h + rows * (th + label_h + gap) + gap
    sheet = Image.new("RGB", (W, H), bg)
    draw = ImageDraw.Draw(sheet)
    ink = (0, 0, 0) if sum(bg) > 3 * 127 else (255, 255, 255)
    if title:
        draw.text((gap, gap), title, fill=ink, font=load_font(int(font_px * 1.4)))
    for i, im in enumerate(tiles):
        r, c = divmod(i, cols)
        x = gap + c * (tw + gap)
        y = title_h + gap + r * (th + label_h + gap)
        sheet.paste(im, (x, y))
        if labels is not None and labels[i]:
            text = labels[i]
            w = draw.textlength(text, font=font)
            draw.text((x + max(0, (tw - w) / 2), y + th + gap // 2), text, fill=ink, font=font)
    if legend is not None:
        sheet = Image.fromarray(append_below(np.asarray(sheet), read_frame(legend, background=bg)))
    with atomic_path(path) as tmp:
        sheet.save(tmp, format="PNG", pnginfo=png_text(metadata))
        os.chmod(tmp, 0o644)  # mkstemp makes 0600 files
    return Path(path)
