"""Reading finished 8-bit frames and burning text into them (shared by animate and
contact_sheet).

Frames are the sRGB PNGs the renderer writes (already composited over the scene
background). Text is drawn with Pillow's bundled scalable font, white with a dark
outline so it reads on any background.
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

__all__ = ["read_frame", "draw_label", "png_text", "append_below", "load_font"]


def read_frame(path: str | os.PathLike, *, background=(0, 0, 0)) -> np.ndarray:
    """An image file as 8-bit RGB.

    An alpha channel is composited over ``background`` (sRGB 8-bit), which is what a viewer
    shows for a PNG with transparency.

    Parameters
    ----------
    path : path-like
        Any image Pillow reads (the renderer's sRGB PNGs).
    background : sequence of 3 int
        sRGB 8-bit colour, 0 to 255, under transparent pixels.

    Returns
    -------
    numpy.ndarray, shape (height, width, 3), uint8
        sRGB.

    Raises
    ------
    FileNotFoundError
        When the file does not exist.
    ValueError
        Naming the file, when it is not a readable image.
    """
    from PIL import Image, UnidentifiedImageError
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"frame {str(path)!r} not found")
    try:
        with Image.open(path) as im:
            im.load()
            if im.mode in ("RGBA", "LA", "PA") or (im.mode == "P" and "transparency" in im.info):
                rgba = np.asarray(im.convert("RGBA"), dtype=np.float32)
                a = rgba[..., 3:4] / 255.0
                bg = np.asarray(background, dtype=np.float32).reshape(1, 1, 3)
                return np.clip(rgba[..., :3] * a + bg * (1 - a) + 0.5, 0, 255).astype(np.uint8)
            return np.asarray(im.convert("RGB"), dtype=np.uint8).copy()
    except UnidentifiedImageError:
        raise ValueError(f"frame {str(path)!r} is not a readable image") from None


def load_font(size: int):
    """PIL's default TrueType font at ``size`` pixels (its bitmap font where it has none).

    Parameters
    ----------
    size : int
        Font height in pixels (ignored by the bitmap fallback of Pillow < 10.1).

    Returns
    -------
    PIL.ImageFont.FreeTypeFont or PIL.ImageFont.ImageFont
    """
    from PIL import ImageFont
    try:
        return ImageFont.load_default(size=size)
    except TypeError:  # Pillow < 10.1: fixed-size bitmap font
        return ImageFont.load_default()


def draw_label(rgb: np.ndarray, text: str, *, position: str = "top-left",
               size: int | None = None) -> np.ndarray:
    """A copy of ``rgb`` with ``text`` burnt in (white, dark outline).

    Parameters
    ----------
    rgb : numpy.ndarray, shape (h, w, 3), uint8
        The frame.
    text : str
        The label.
    position : {'top-left', 'bottom-left'}
        Corner the label sits in.
    size : int, optional
        Font height in pixels (default about 1/18 of the image height, at least 10).

    Returns
    -------
    numpy.ndarray, shape (h, w, 3), uint8

    Raises
    ------
    ValueError
        For another position.
    """
    from PIL import Image, ImageDraw
    h, w = rgb.shape[:2]
    size = size or max(10, h // 18)
    im = Image.fromarray(np.ascontiguousarray(rgb))
    draw = ImageDraw.Draw(im)
    font = load_font(size)
    pad = max(2, size // 3)
    stroke = max(1, size // 12)
    left, top, right, bottom = draw.textbbox((0, 0), text, font=font, stroke_width=stroke)
    if position == "top-left":
        xy = (pad - left, pad - top)
    elif position == "bottom-left":
        xy = (pad - left, h - pad - bottom)
    else:
        raise ValueError(f"label position {position!r}; expected 'top-left' or 'bottom-left'")
    draw.text(xy, text, font=font, fill=(255, 255, 255), stroke_width=stroke, stroke_fill=(0, 0, 0))
    return np.asarray(im, dtype=np.uint8).copy()


def png_text(metadata: dict | None):
    """Pillow ``PngInfo`` with one tEXt chunk per metadata item.

    Parameters
    ----------
    metadata : dict or None
        Keys and values (written as str).

    Returns
    -------
    PIL.PngImagePlugin.PngInfo
    """
    from PIL.PngImagePlugin import PngInfo
    info = PngInfo()
    for k, v in (metadata or {}).items():
        info.add_text(str(k), str(v))
    return info


def append_below(rgb: np.ndarray, strip: np.ndarray) -> np.ndarray:
    """``rgb`` with ``strip`` (e.g. a legend) stacked under it.

    Parameters
    ----------
    rgb : numpy.ndarray, shape (h, w, 3), uint8
        The frame.
    strip : numpy.ndarray, shape (hs, ws, 3) or (hs, ws, 4), uint8
        The image to append; resized to width ``w`` (keeping its aspect, Lanczos), alpha
        dropped.

    Returns
    -------
    numpy.ndarray, shape (h + hs * w / ws, w, 3), uint8
    """
    from PIL import Image
    h, w = rgb.shape[:2]
    hs, ws = strip.shape[:2]
    if ws != w:
        im = Image.fromarray(np.ascontiguousarray(strip[..., :3]))
        strip = np.asarray(im.resize((w, max(1, round(hs * w / ws))), Image.LANCZOS))
    return np.concatenate([rgb, strip[..., :3]], axis=0)
