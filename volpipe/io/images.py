"""Image files through OpenImageIO: linear EXR (RGBA premultiplied + Z) and sRGB PNG.

* :func:`write_exr` keeps the renderer's raw float32 linear premultiplied RGBA
  (no background) and the depth as channel ``Z`` (``inf`` where no depth).
* :func:`write_png` composites over the background (linear), encodes sRGB and
  rounds to 8 bits (3 channels, RGB). A background ``[r, g, b, a]`` with ``a < 1``
  gives a 16-bit RGBA PNG instead: straight (unassociated) alpha, sRGB-encoded colour,
  so compositing it over any colour in linear light equals rendering over that colour
  (16 bits keep that within a fraction of an 8-bit code where alpha is small).
* Both carry string metadata ``volpipe:version``, ``volpipe:scene_hash``,
  ``volpipe:samples`` (and whatever else is passed), and are written to a temporary
  name and renamed when complete.
* The bytes are reproducible: the same pixels and metadata give the same file. Timing
  attributes (names ending in ``_s`` or holding ``_ms``, e.g. ``volpipe:render_s``) are
  not written (they belong in the JSON sidecar) and EXR files get no ``DateTime``.
* Pixels are encoded and written in strips of rows, so writing adds little memory to
  the image itself (``volpipe.render.budget.ENCODE_BYTES_PER_PIXEL``).
* Paths that are not UTF-8 (a Latin-1 file name) work: OpenImageIO is handed a
  UTF-8 link to the file.
"""
from __future__ import annotations

import contextlib
import os
import re
import tempfile
from pathlib import Path

import numpy as np

from volpipe.colormaps._srgb import linear_to_srgb

from ..errors import ImageError

__all__ = ["write_png", "write_exr", "read_image", "to_srgb8", "png_pixels", "image_stream",
           "composite",
           "ImageError"]


def _linear_to_srgb(v: np.ndarray) -> np.ndarray:
    """Clip to [0, 1] and sRGB-encode (one implementation: :mod:`volpipe.colormaps._srgb`)."""
    return linear_to_srgb(np.clip(v, 0.0, 1.0))


def _parts(result):
    """(rgba, depth, metadata) of a RenderResult or a bare (H, W, 4) array."""
    if hasattr(result, "rgba"):
        return result.rgba, getattr(result, "depth", None), dict(getattr(result, "metadata", {}) or {})
    arr = np.asarray(result)
    if arr.ndim != 3 or arr.shape[2] != 4:
        raise ImageError(f"image must be (height, width, 4) RGBA, got shape {arr.shape}")
    return arr, None, {}


#: Pixels per strip when encoding (float64 temporaries of a strip stay ~ 50 MB).
STRIP_PIXELS = 1 << 20
#: Metadata names that hold timings (not reproducible): kept out of image files.
TIMING_KEY = re.compile(r"(_s|_ms\w*)$|_ms_")


def _strips(height: int, width: int):
    rows = max(1, STRIP_PIXELS // max(1, width))
    return ((y, min(height, y + rows)) for y in range(0, height, rows))


def _split_background(background) -> tuple[np.ndarray, float]:
    """``(rgb (3,), alpha)`` of a linear ``[r, g, b]`` or ``[r, g, b, a]`` in [0, 1]."""
    bg = np.asarray(background, dtype=np.float64)
    if bg.shape not in ((3,), (4,)) or not np.all((bg >= 0) & (bg <= 1)):
        raise ImageError(f"background must be linear [r, g, b] or [r, g, b, a] in [0, 1], "
                         f"got {background!r}")
    return bg[:3], (float(bg[3]) if bg.size == 4 else 1.0)


def composite(rgba: np.ndarray, background=(0.0, 0.0, 0.0)) -> tuple[np.ndarray, np.ndarray | None]:
    """Premultiplied linear RGBA over a linear background, as sRGB-encoded colour.

    Parameters
    ----------
    rgba : ndarray (H, W, 4)
        Linear premultiplied RGBA (the renderer's output).
    background : [r, g, b] or [r, g, b, a]
        Linear colour in [0, 1]; ``a`` (default 1) its opacity.

    Returns
    -------
    colour : ndarray (H, W, 3), float64
        sRGB-encoded colour in [0, 1]; straight (not premultiplied) when ``alpha`` is given.
    alpha : ndarray (H, W) or None
        Coverage ``A + (1 − A)·a`` of the image over the background; ``None`` when the
        background is opaque (``a == 1``).
    """
    bg, a_bg = _split_background(background)
    rgba = np.nan_to_num(np.asarray(rgba, dtype=np.float64), nan=0.0)
    col, cov = rgba[..., :3], np.clip(rgba[..., 3:4], 0.0, 1.0)
    if a_bg >= 1.0:
        return _linear_to_srgb(col + (1.0 - cov) * bg), None
    alpha = cov + (1.0 - cov) * a_bg
    prem = col + (1.0 - cov) * a_bg * bg
    with np.errstate(divide="ignore", invalid="ignore"):
        straight = np.where(alpha > 0, prem / np.where(alpha > 0, alpha, 1.0), 0.0)
    return _linear_to_srgb(straight), alpha[..., 0]


def _quantise(v: np.ndarray, top: int, dtype) -> np.ndarray:
    return np.clip(np.round(v * top), 0, top).astype(dtype)


def to_srgb8(rgba: np.ndarray, background=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Premultiplied linear RGBA over a linear background → sRGB uint8.

    Computed in strips of rows: float64 temporaries of one strip only.

    Parameters
    ----------
    rgba : numpy.ndarray, shape (H, W, 4)
        Linear premultiplied RGBA (the renderer's output), float.
    background : sequence of 3 or 4 float
        Linear ``[r, g, b]`` or ``[r, g, b, a]`` in [0, 1] (see :func:`composite`).

    Returns
    -------
    numpy.ndarray, shape (H, W, 3) or (H, W, 4), uint8
        sRGB; (H, W, 3) for an opaque background, (H, W, 4) with straight alpha for a
        background with ``a < 1``.

    Raises
    ------
    ImageError
        For a background that is not 3 or 4 values in [0, 1].
    """
    _, a_bg = _split_background(background)  # a bad background is an error before any work
    rgba = np.asarray(rgba)
    out = np.empty(rgba.shape[:2] + (3 if a_bg >= 1.0 else 4,), dtype=np.uint8)
    for y0, y1 in _strips(*rgba.shape[:2]):
        colour, alpha = composite(rgba[y0:y1], background)
        if alpha is not None:
            colour = np.concatenate([colour, alpha[..., None]], axis=2)
        out[y0:y1] = _quantise(colour, 255, np.uint8)
    return out


def _utf8(value) -> str:
    """``str(value)`` that OpenImageIO can take: undecodable file-name bytes (surrogate
    escapes) become ``\\xNN``."""
    return str(value).encode("utf-8", "surrogateescape").decode("utf-8", "backslashreplace")


@contextlib.contextmanager
def _oiio_name(path: Path):
    """A name OpenImageIO takes for ``path``: itself when it is UTF-8, else a UTF-8
    symbolic link to it in a temporary directory (its bindings take only UTF-8)."""
    name = os.fspath(path)
    try:
        name.encode("utf-8")
    except UnicodeEncodeError:
        with tempfile.TemporaryDirectory(prefix="volpipe-oiio-") as d:
            link = os.path.join(d, "image" + "".join(c for c in path.suffix if c.isascii()))
            os.symlink(os.path.abspath(name), link)
            yield link
        return
    yield name


@contextlib.contextmanager
def image_stream(path, width: int, height: int, channels, fmt: str, metadata: dict):
    """Open an image file for writing in strips of rows.

    The file is written to a temporary name and renamed when whole; metadata whose name
    holds a timing is left out and EXR files get no ``DateTime`` (reproducible bytes).

    Parameters
    ----------
    path : path-like
        Output file; OpenImageIO picks the format by its suffix.
    width, height : int
        Image size in pixels.
    channels : sequence of str
        Channel names (``("R", "G", "B", "A")``, ...); an ``A`` of an integer image is
        written as straight alpha.
    fmt : {'uint8', 'uint16', 'float'}
        Pixel type in the file.
    metadata : dict
        Attributes for the file header (values written as str).

    Yields
    ------
    callable
        ``put(y0, y1, pixels)``: write rows ``y0:y1`` (pixels (y1 - y0, width, C) of
        dtype uint8, uint16 or float32 by ``fmt``).

    Raises
    ------
    ImageError
        Naming the file, when OpenImageIO cannot open or write it.
    """
    import OpenImageIO as oiio

    from ._common import atomic_path
    path = Path(path)
    spec = oiio.ImageSpec(int(width), int(height), len(channels), fmt)
    spec.channelnames = tuple(channels)
    if "A" in channels and fmt != "float":
        # straight alpha as given: OIIO would otherwise un-premultiply it on writing a PNG
        spec.attribute("oiio:UnassociatedAlpha", 1)
    for k, v in metadata.items():
        if not TIMING_KEY.search(str(k)):  # timings go to the sidecar: same pixels, same bytes
            spec.attribute(_utf8(k), _utf8(v))
    if path.suffix.lower() == ".exr":
        spec.attribute("DateTime", "")  # an empty DateTime: OpenEXR writes none
    with atomic_path(path, keep_suffix=True) as tmp, _oiio_name(tmp) as name:
        out = oiio.ImageOutput.create(name)
        if out is None or not out.open(name, spec):
            err = (out.geterror() if out is not None else "") or oiio.geterror()
            raise ImageError(f"cannot write image {str(path)!r}: {err}")
        failed = []

        def put(y0, y1, pixels):
            if not failed and not out.write_scanlines(int(y0), int(y1), 0,
                                                      np.ascontiguousarray(pixels)):
                failed.append(out.geterror() or oiio.geterror())
        try:
            yield put
        finally:
            if not out.close() and not failed:
                failed.append(out.geterror() or oiio.geterror())
        if failed:
            raise ImageError(f"cannot write image {str(path)!r}: {failed[0]}")


def _write(path, pixels, channels, fmt: str, metadata: dict, *, extra=None) -> Path:
    """Write ``pixels`` (H, W, C), then ``extra`` (H, W) as one more channel, in strips."""
    h, w, _ = pixels.shape
    dtype = {"uint8": np.uint8, "uint16": np.uint16}.get(fmt, np.float32)
    with image_stream(path, w, h, tuple(channels), fmt, metadata) as put:
        for y0, y1 in _strips(h, w):
            part = np.asarray(pixels[y0:y1], dtype=dtype)
            if extra is not None:
                part = np.concatenate([part, np.asarray(extra[y0:y1], dtype=dtype)[..., None]],
                                      axis=2)
            put(y0, y1, part)
    return Path(path)


def png_pixels(rgba: np.ndarray, background) -> tuple[np.ndarray, tuple, str]:
    """The PNG pixels of linear premultiplied RGBA over ``background``, computed in strips.

    Parameters
    ----------
    rgba : numpy.ndarray, shape (H, W, 4)
        Linear premultiplied RGBA, float.
    background : sequence of 3 or 4 float
        Linear ``[r, g, b]`` or ``[r, g, b, a]`` in [0, 1].

    Returns
    -------
    pixels : numpy.ndarray, shape (H, W, 3) uint8 or (H, W, 4) uint16
        sRGB for an opaque background; straight-alpha sRGB RGBA for a background with
        alpha < 1.
    channels : tuple of str
        ``("R", "G", "B")`` or ``("R", "G", "B", "A")``.
    fmt : str
        ``"uint8"`` or ``"uint16"``.

    Raises
    ------
    ImageError
        For a background that is not 3 or 4 values in [0, 1].
    """
    _, a_bg = _split_background(background)
    if a_bg >= 1.0:
        return to_srgb8(rgba, background), ("R", "G", "B"), "uint8"
    h, w = rgba.shape[:2]
    out = np.empty((h, w, 4), dtype=np.uint16)
    for y0, y1 in _strips(h, w):
        colour, alpha = composite(rgba[y0:y1], background)
        out[y0:y1] = _quantise(np.concatenate([colour, alpha[..., None]], axis=2), 65535,
                               np.uint16)
    return out, ("R", "G", "B", "A"), "uint16"


def write_png(result, path, *, background=None, metadata=None, overlay=None) -> Path:
    """Write an sRGB PNG composited over ``background``.

    Parameters
    ----------
    result : RenderResult or ndarray (H, W, 4)
        Linear premultiplied RGBA.
    path : path-like
    background : (r, g, b) or (r, g, b, a), optional
        Linear RGB in [0, 1] and optional opacity; default the scene's
        ``image.background`` (or black). With ``a < 1`` the PNG is 16-bit RGBA, straight
        alpha (see the module docstring).
    metadata : dict, optional
        Extra string attributes (added to the result's own).
    overlay : callable, optional
        ``overlay(srgb_uint8) -> srgb_uint8`` applied before writing (bounding box).

    Returns
    -------
    Path
        The file, written atomically in strips of rows.

    Raises
    ------
    ImageError
        When the file cannot be written (naming it); ``ValueError`` for a bad background.

    Examples
    --------
    >>> import tempfile, pathlib, numpy as np
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "a.png"
    >>> rgba = np.zeros((2, 3, 4), np.float32); rgba[..., 0] = rgba[..., 3] = 0.5
    >>> px, meta = read_image(write_png(rgba, p, background=(0, 0, 0)))
    >>> px.shape, meta["channels"]
    ((2, 3, 3), ['R', 'G', 'B'])
    """
    rgba, _, meta = _parts(result)
    if background is None:
        scene = getattr(result, "scene", None)
        background = scene.image["background"] if scene is not None else (0.0, 0.0, 0.0)
    meta.update(metadata or {})
    out, chans, fmt = png_pixels(rgba, background)
    if overlay is not None and fmt == "uint8":
        out = overlay(out)
    elif overlay is not None:  # drawn pixels become opaque, in the overlay's 8-bit colour
        px = to_srgb8(rgba, tuple(background)[:3])
        drawn = overlay(px)
        hit = np.any(drawn != px, axis=2)
        out[hit, :3] = drawn[hit].astype(np.uint16) * 257
        out[hit, 3] = 65535
    return _write(path, out, chans, fmt, meta)


def write_exr(result, path, *, metadata=None) -> Path:
    """Write a float32 EXR: R, G, B, A (linear, premultiplied) and Z (depth) if known.

    Parameters
    ----------
    result : RenderResult or ndarray (H, W, 4)
        Linear premultiplied RGBA (and the result's depth, world units along the ray).
    path : path-like
        The ``.exr`` file (written atomically).
    metadata : dict, optional
        Extra string attributes.

    Returns
    -------
    Path

    Raises
    ------
    ImageError
        When the file cannot be written (naming it).

    Examples
    --------
    >>> import tempfile, pathlib, numpy as np
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "a.exr"
    >>> px, meta = read_image(write_exr(np.full((2, 3, 4), 0.25, np.float32), p))
    >>> float(px[0, 0, 3]), meta["channels"]
    (0.25, ['R', 'G', 'B', 'A'])
    """
    rgba, depth, meta = _parts(result)
    meta.update(metadata or {})
    chans = ["R", "G", "B", "A"] + (["Z"] if depth is not None else [])
    return _write(path, rgba, chans, "float", meta, extra=depth)


def read_image(path) -> tuple[np.ndarray, dict]:
    """Read an image: ``(pixels float32 (H, W, C), metadata)``.

    Pixels are as stored: PNG values are the sRGB-encoded codes / 255 with straight
    alpha (never premultiplied on reading); EXR values are linear (premultiplied RGBA,
    then Z when present). ``metadata`` holds the file's attributes plus ``channels``
    (the channel names) and ``float`` (whether the file stores floating-point values).

    Parameters
    ----------
    path : path-like
        A PNG or EXR file.

    Returns
    -------
    pixels : ndarray, shape (H, W, C), float32
    metadata : dict

    Raises
    ------
    FileNotFoundError
        For a missing file.
    ImageError
        For a file OpenImageIO cannot read (naming it).

    Examples
    --------
    See :func:`write_png` and :func:`write_exr`.
    """
    import OpenImageIO as oiio
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"image {str(p)!r} not found")
    config = oiio.ImageSpec()
    # OIIO premultiplies PNG alpha on read (in encoded space) unless told not to.
    config.attribute("oiio:UnassociatedAlpha", 1)
    with _oiio_name(p) as name:
        inp = oiio.ImageInput.open(name, config)
        if inp is None:
            raise ImageError(f"image {str(p)!r}: OpenImageIO cannot read it ({oiio.geterror()})")
        try:
            spec = inp.spec()
            px = inp.read_image(0, 0, 0, spec.nchannels, oiio.FLOAT)
        finally:
            inp.close()
    if px is None:
        raise ImageError(f"image {str(p)!r}: reading the pixels failed ({oiio.geterror()})")
    px = np.asarray(px, dtype=np.float32)
    if px.ndim == 2:
        px = px[..., None]
    meta = {a.name: a.value for a in spec.extra_attribs}
    meta["channels"] = list(spec.channelnames)
    meta["float"] = spec.format.basetype in (oiio.FLOAT, oiio.HALF, oiio.DOUBLE)
    return px, meta
