"""Image-difference metrics between two renders of the same scene.

Every metric is computed on the images as a display shows them: each image is
first composited over one opaque background, in linear light. From there:

====================  ==========================================================
metric                colour space and settings
====================  ==========================================================
``rmse``              linear RGB (sRGB primaries), all pixels and 3 channels
``psnr_db``           ``10 log10(1 / MSE)`` on the same linear RGB, peak 1 (white)
``ssim``              CIE L* (D65) of the composited image, ``data_range=100``,
                      Gaussian window sigma 1.5, population covariance (the
                      settings of Wang et al. 2004), scikit-image
``delta_e2000_*``     CIEDE2000 (scikit-image ``deltaE_ciede2000``)
                      on CIE Lab: linear sRGB -> XYZ (D65, IEC 61966-2-1 matrix,
                      no adaptation) -> Lab (white = the display white, D65);
                      mean, 95th percentile
                      (linear interpolation) and max over pixels
``flip_mean``         NVIDIA FLIP (flip-evaluator, LDR mode) on the sRGB-encoded
                      composite clipped to [0, 1]; ``ppd`` pixels per degree
====================  ==========================================================

Inputs are image files or arrays. Files: EXR (and other float formats) hold
linear premultiplied RGBA, as ``volpipe render --exr`` writes them; PNG (and
other integer formats) hold sRGB-encoded colour with straight (unassociated)
alpha, the PNG convention. Arrays say their space with ``space``.
"""
from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Literal, Sequence

import numpy as np

__all__ = ["compare", "load_image", "to_linear_rgb", "linear_rgb_to_lab", "delta_e2000_map",
           "write_heatmap", "lightness_difference_map", "METRIC_KEYS", "FLIP_DEFAULT_PPD",
           "HEATMAP_COLORMAP", "DIVERGING_COLORMAP"]

Space = Literal["auto", "linear", "srgb"]
_SPACES = ("auto", "linear", "srgb")

# Keys of the numbers :func:`compare` returns, in display order.
METRIC_KEYS = ("rmse", "psnr_db", "ssim", "delta_e2000_mean", "delta_e2000_p95",
               "delta_e2000_max", "flip_mean")

# FLIP's own default: a 0.7 m wide 3840-pixel monitor seen from 0.7 m.
FLIP_DEFAULT_PPD = 67.02064514160156

# Linear sRGB (Rec. 709 primaries, D65) to CIE XYZ, IEC 61966-2-1; Y row is luminance.
_SRGB_TO_XYZ = np.array([[0.4124, 0.3576, 0.1805],
                         [0.2126, 0.7152, 0.0722],
                         [0.0193, 0.1192, 0.9505]])
# Lab's reference white is the display's white, M @ (1, 1, 1) (D65 to the matrix's 4
# digits), so neutral greys get a* = b* = 0 exactly.
_WHITE_XYZ = _SRGB_TO_XYZ.sum(axis=1)
_WHITE_XY = _WHITE_XYZ[:2] / _WHITE_XYZ.sum()

# skimage's Gaussian SSIM window: 2 * int(3.5 * sigma + 0.5) + 1 = 11 pixels for sigma 1.5.
_SSIM_WIN = 11


# ----------------------------------------------------------------------------- input

def load_image(path: str | os.PathLike) -> tuple[np.ndarray, str]:
    """Read an image file with OpenImageIO, keeping its values as stored.

    Parameters
    ----------
    path : path-like
        Any format OpenImageIO reads (PNG, EXR, TIFF, JPEG, ...).

    Returns
    -------
    pixels : numpy.ndarray, float64, shape (height, width, channels)
        Channels 1 (grey), 2 (grey + alpha), 3 (RGB) or 4 (RGBA), chosen by
        name (R, G, B or Y, and A; other channels such as an EXR's depth Z are
        dropped), as stored: integer formats scaled to [0, 1] and never
        premultiplied on reading.
    space : {"linear", "srgb"}
        ``"linear"`` for float formats (linear premultiplied, the EXR
        convention), ``"srgb"`` for integer formats (sRGB-encoded, straight alpha).

    Raises
    ------
    FileNotFoundError
        When ``path`` does not exist.
    ValueError
        When OpenImageIO cannot read it (the message names the file).
    """
    from volpipe.io.images import read_image

    pixels, meta = read_image(path)
    if pixels.ndim != 3:  # a volume image (depth > 1)
        raise ValueError(f"image {str(path)!r}: expected a 2-D image, got pixel array shape "
                         f"{pixels.shape}")
    pixels = pixels[:, :, _colour_channels(meta["channels"], path)].astype(np.float64)
    return pixels, ("linear" if meta["float"] else "srgb")


def _colour_channels(names: list[str], path) -> list[int]:
    """Indices of the colour (R, G, B or Y) and alpha (A) channels, by name; other
    channels (an EXR's depth Z) are left out."""
    upper = [n.upper() for n in names]
    colour = ["R", "G", "B"] if all(c in upper for c in "RGB") else (["Y"] if "Y" in upper else None)
    if colour is None:
        if len(names) <= 4:  # unnamed channels: grey, grey+alpha, RGB, RGBA
            return list(range(len(names)))
        raise ValueError(f"image {str(path)!r}: no R, G, B or Y channels among {names}")
    idx = [upper.index(c) for c in colour]
    if "A" in upper:
        idx.append(upper.index("A"))
    return idx


def _as_pixels(image, space: str, name: str) -> tuple[np.ndarray, str, str]:
    """``(pixels (H, W, C) float64, space, label)`` for a file, array or render result."""
    if space not in _SPACES:
        raise ValueError(f"{name}: space must be one of {list(_SPACES)}, got {space!r}")
    if isinstance(image, (str, os.PathLike)):
        pixels, file_space = load_image(image)
        label = str(image)
        if space != "auto" and space != file_space:
            raise ValueError(f"{name} {label!r}: space {space!r} given, but the file format "
                             f"holds {file_space!r} data")
        return pixels, file_space, label
    label = name
    if hasattr(image, "rgba") and not isinstance(image, np.ndarray):
        image = image.rgba  # a volpipe RenderResult: linear premultiplied
        if space == "srgb":
            raise ValueError(f"{name}: a render result holds linear data, space 'srgb' given")
        space = "linear"
    arr = np.asarray(image)
    if arr.dtype.kind not in "fiu":
        raise ValueError(f"{name}: image array must be numeric, got dtype {arr.dtype}")
    if arr.ndim == 2:
        arr = arr[:, :, None]
    if arr.ndim != 3 or arr.shape[2] not in (1, 2, 3, 4):
        raise ValueError(f"{name}: image array must have shape (height, width) or "
                         f"(height, width, 1|2|3|4), got {arr.shape}")
    if space == "auto":
        space = "srgb" if arr.dtype.kind in "iu" else "linear"
    if arr.dtype.kind in "iu":
        if space == "linear":
            raise ValueError(f"{name}: integer array ({arr.dtype}) given as space 'linear'; "
                             f"linear data must be float")
        if arr.dtype not in (np.uint8, np.uint16):
            raise ValueError(f"{name}: integer image arrays must be uint8 or uint16, "
                             f"got {arr.dtype}")
        arr = arr.astype(np.float64) / np.iinfo(arr.dtype).max
    return np.asarray(arr, dtype=np.float64), space, label


def to_linear_rgb(image, *, space: Space = "auto", background: Sequence[float] = (0.0, 0.0, 0.0),
                  name: str = "image") -> np.ndarray:
    """An image composited over an opaque background, in linear RGB.

    Parameters
    ----------
    image : path-like, numpy.ndarray or RenderResult
        A file (see :func:`load_image`), an array of shape (H, W), (H, W, 1),
        (H, W, 2), (H, W, 3) or (H, W, 4), or an object with an ``.rgba``
        array (a volpipe render result).
    space : {"auto", "linear", "srgb"}
        For arrays: ``"linear"`` means linear light, premultiplied by alpha
        (volpipe's render output and EXR); ``"srgb"`` means sRGB-encoded
        values in [0, 1] (or uint8/uint16) with straight alpha (PNG).
        ``"auto"``: float arrays are linear, integer arrays sRGB. For files
        the format decides; a contradicting ``space`` is an error.
    background : 3 floats
        Linear RGB in [0, 1] under the image where alpha < 1.
    name : str
        Used in error messages.

    Returns
    -------
    numpy.ndarray, float64, shape (H, W, 3)
        Linear RGB. Not clipped (an HDR EXR may exceed 1).
    """
    bg = _background(background)
    pixels, space, label = _as_pixels(image, space, name)
    if not np.isfinite(pixels).all():
        bad = int((~np.isfinite(pixels)).sum())
        raise ValueError(f"{name} {label!r}: {bad} pixel values are NaN or infinite")
    nch = pixels.shape[2]
    if nch in (1, 2):
        colour = np.repeat(pixels[:, :, :1], 3, axis=2)
    else:
        colour = pixels[:, :, :3]
    alpha = pixels[:, :, -1:] if nch in (2, 4) else None
    if alpha is not None and (alpha.min() < -1e-6 or alpha.max() > 1 + 1e-6):
        raise ValueError(f"{name} {label!r}: alpha must lie in [0, 1], found "
                         f"[{alpha.min():.6g}, {alpha.max():.6g}]")
    if space == "srgb":
        from volpipe.colormaps import srgb_to_linear
        colour = srgb_to_linear(np.clip(colour, 0.0, 1.0))
        # Straight alpha: colour is the colour of the covered part.
        return colour if alpha is None else colour * alpha + bg * (1.0 - alpha)
    # Linear premultiplied: colour already carries alpha.
    return colour if alpha is None else colour + bg * (1.0 - alpha)


def _background(background) -> np.ndarray:
    try:
        bg = np.asarray([float(v) for v in background], dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"background must be three numbers (linear r, g, b), "
                         f"got {background!r}") from None
    if bg.shape != (3,) or not np.all(np.isfinite(bg)) or bg.min() < 0 or bg.max() > 1:
        raise ValueError(f"background must be three numbers in [0, 1] (linear r, g, b), "
                         f"got {background!r}")
    return bg


# ------------------------------------------------------------------------ colour maths

def linear_rgb_to_lab(rgb: np.ndarray) -> np.ndarray:
    """Linear sRGB to CIE Lab (D65).

    CIE 1976 L*a*b* against the display's white, written out in NumPy (the formula of
    colour-science's ``XYZ_to_Lab``, which ``tests/test_metrics.py`` checks it against):
    importing colour-science takes about 1 s, more than a comparison's arithmetic.

    Parameters
    ----------
    rgb : numpy.ndarray, shape (..., 3)
        Linear RGB with sRGB primaries; values are clipped to [0, 1] first
        (a display cannot show more).

    Returns
    -------
    numpy.ndarray, float64, shape (..., 3)
        L* in [0, 100], a*, b*.
    """
    xyz = np.clip(rgb, 0.0, 1.0) @ _SRGB_TO_XYZ.T
    t = xyz / _WHITE_XYZ
    # f(t) = t^(1/3) above (24/116)^3, else the linear segment (841/108) t + 16/116
    f = np.where(t > (24.0 / 116.0) ** 3, np.cbrt(t), (841.0 / 108.0) * t + 16.0 / 116.0)
    return np.stack([116.0 * f[..., 1] - 16.0, 500.0 * (f[..., 0] - f[..., 1]),
                     200.0 * (f[..., 1] - f[..., 2])], axis=-1)


def _delta_e2000(lab_a: np.ndarray, lab_b: np.ndarray) -> np.ndarray:
    from skimage.color import deltaE_ciede2000  # Sharma et al.'s CIEDE2000, kL = kC = kH = 1

    return np.asarray(deltaE_ciede2000(lab_a, lab_b), dtype=np.float64)


def _check_sizes(a: np.ndarray, b: np.ndarray, label_a: str, label_b: str) -> None:
    if a.shape[:2] != b.shape[:2]:
        raise ValueError(f"image sizes differ: A {label_a!r} is {a.shape[1]}x{a.shape[0]} "
                         f"(width x height), B {label_b!r} is {b.shape[1]}x{b.shape[0]}")


def _label(image, default: str) -> str:
    return str(image) if isinstance(image, (str, os.PathLike)) else default


def delta_e2000_map(a, b, *, space: Space | tuple[Space, Space] = "auto",
                    background: Sequence[float] = (0.0, 0.0, 0.0)) -> np.ndarray:
    """Per-pixel CIEDE2000 between two images.

    Parameters
    ----------
    a, b, space, background
        As :func:`compare` (images of the same size).

    Returns
    -------
    numpy.ndarray, float64, shape (H, W)
        ΔE00 per pixel, >= 0.

    Raises
    ------
    ValueError
        As :func:`compare`: different sizes, bad arrays, non-finite pixels.
    """
    rgb_a, rgb_b = _pair(a, b, space, background)
    return _delta_e2000(linear_rgb_to_lab(rgb_a), linear_rgb_to_lab(rgb_b))


def _pair(a, b, space, background) -> tuple[np.ndarray, np.ndarray]:
    space_a, space_b = (space, space) if isinstance(space, str) else tuple(space)
    rgb_a = to_linear_rgb(a, space=space_a, background=background, name="A")
    rgb_b = to_linear_rgb(b, space=space_b, background=background, name="B")
    _check_sizes(rgb_a, rgb_b, _label(a, "A"), _label(b, "B"))
    return rgb_a, rgb_b


# ----------------------------------------------------------------------------- compare

def compare(a, b, *, space: Space | tuple[Space, Space] = "auto",
            background: Sequence[float] = (0.0, 0.0, 0.0), ppd: float = FLIP_DEFAULT_PPD,
            heatmap: str | os.PathLike | None = None,
            lightness_map: str | os.PathLike | None = None) -> dict:
    """Difference metrics between image ``a`` (the reference) and ``b`` (the test).

    Parameters
    ----------
    a, b : path-like, numpy.ndarray or RenderResult
        Image files or arrays (see :func:`to_linear_rgb`), the same size.
    space : {"auto", "linear", "srgb"} or a pair of them
        The space of array inputs (one for both, or ``(space_a, space_b)``).
    background : 3 floats
        Linear RGB both images are composited over where alpha < 1.
    ppd : float
        Pixels per degree of visual angle for FLIP (default FLIP's 67).
    heatmap : path-like, optional
        Also write the per-pixel ΔE00 map there (see :func:`write_heatmap`).
    lightness_map : path-like, optional
        Also write the signed per-pixel ΔL* (B − A) map there, diverging colours.

    Returns
    -------
    dict
        ``rmse``, ``psnr_db`` (``inf`` for identical images), ``ssim``,
        ``delta_e2000_mean``, ``delta_e2000_p95``, ``delta_e2000_max``,
        ``flip_mean`` (floats; spaces in the module docstring), and
        ``width``, ``height``, ``background``, ``ppd``.

    Raises
    ------
    ValueError
        Different sizes (both named), bad arrays, non-finite pixels, images
        smaller than 11 x 11 pixels (the SSIM window).
    """
    from skimage.metrics import structural_similarity

    if not (isinstance(ppd, (int, float)) and math.isfinite(ppd) and ppd > 0):
        raise ValueError(f"ppd (pixels per degree for FLIP) must be a number > 0, got {ppd!r}")
    rgb_a, rgb_b = _pair(a, b, space, background)
    h, w = rgb_a.shape[:2]
    if min(h, w) < _SSIM_WIN:
        raise ValueError(f"images are {w}x{h} pixels; the metrics (SSIM's 11-pixel Gaussian "
                         f"window) need at least {_SSIM_WIN}x{_SSIM_WIN}")

    mse = float(np.mean((rgb_a - rgb_b) ** 2))
    rmse = math.sqrt(mse)
    psnr = math.inf if mse == 0.0 else 10.0 * math.log10(1.0 / mse)

    lab_a, lab_b = linear_rgb_to_lab(rgb_a), linear_rgb_to_lab(rgb_b)
    ssim = float(structural_similarity(lab_a[..., 0], lab_b[..., 0], data_range=100.0,
                                       gaussian_weights=True, sigma=1.5,
                                       use_sample_covariance=False))
    de = _delta_e2000(lab_a, lab_b)

    flip = _flip_mean(rgb_a, rgb_b, ppd)
    result = {
        "rmse": rmse,
        "psnr_db": psnr,
        "ssim": ssim,
        "delta_e2000_mean": float(de.mean()),
        "delta_e2000_p95": float(np.percentile(de, 95)),
        "delta_e2000_max": float(de.max()),
        "flip_mean": flip,
        "width": int(w),
        "height": int(h),
        "background": [float(v) for v in _background(background)],
        "ppd": float(ppd),
    }
    if heatmap is not None:
        write_heatmap(de, heatmap, title=f"CIEDE2000: mean {result['delta_e2000_mean']:.3g}, "
                                         f"p95 {result['delta_e2000_p95']:.3g}, "
                                         f"max {result['delta_e2000_max']:.3g}")
    if lightness_map is not None:
        dl = lab_b[..., 0] - lab_a[..., 0]
        write_heatmap(dl, lightness_map, kind="signed", label="ΔL* (B − A)",
                      title=f"lightness B − A: mean {dl.mean():+.3g}, "
                            f"range [{dl.min():+.3g}, {dl.max():+.3g}]")
    return result


def _flip_mean(rgb_a: np.ndarray, rgb_b: np.ndarray, ppd: float) -> float:
    import flip_evaluator

    from volpipe.colormaps import linear_to_srgb

    # LDR-FLIP takes sRGB-encoded display values in [0, 1]; reference first.
    ref = np.ascontiguousarray(linear_to_srgb(np.clip(rgb_a, 0, 1)), dtype=np.float32)
    test = np.ascontiguousarray(linear_to_srgb(np.clip(rgb_b, 0, 1)), dtype=np.float32)
    _, mean, _ = flip_evaluator.evaluate(ref, test, "LDR", inputsRGB=True, applyMagma=False,
                                         computeMeanError=True, parameters={"ppd": float(ppd)})
    return float(mean)


# ----------------------------------------------------------------------------- heatmap

# The difference map is a magnitude (0 = identical): a sequential map, volpipe's own.
HEATMAP_COLORMAP = "volpipe:heat"
# Signed differences (B lighter or darker than A): volpipe's diverging map.
DIVERGING_COLORMAP = "volpipe:diverging"


def _heatmap_cmap(name: str = HEATMAP_COLORMAP):
    """A matplotlib colormap of volpipe's colormap ``name``."""
    from matplotlib.colors import ListedColormap

    from volpipe.colormaps import lut_srgb

    # lut_srgb is sRGB-encoded, which is what matplotlib draws.
    return ListedColormap(np.clip(np.asarray(lut_srgb(name, 256)), 0, 1), name=name)


def write_heatmap(values: np.ndarray, path: str | os.PathLike, *, title: str | None = None,
                  vmax: float | None = None, label: str = "CIEDE2000 ΔE00",
                  kind: Literal["magnitude", "signed"] = "magnitude",
                  colormap: str | None = None) -> Path:
    """Draw a per-pixel difference map with a colour bar and save it atomically.

    Parameters
    ----------
    values : numpy.ndarray, shape (H, W)
        Differences: non-negative for ``kind="magnitude"`` (ΔE00 from
        :func:`delta_e2000_map`), of either sign for ``kind="signed"`` (ΔL* from
        :func:`lightness_difference_map`).
    path : path-like
        Output file; the format follows the suffix (``.png``, ``.pdf``, ``.svg``).
    title : str, optional
        Figure title.
    vmax : float, optional
        Top of the colour scale (signed: the scale is ``[-vmax, vmax]``); by
        default the largest magnitude, at least 1 so a near-identical pair does
        not look alarming.
    label : str
        Colour-bar label.
    kind : {"magnitude", "signed"}
        Scale from 0 with a sequential map, or symmetric about 0 with a diverging one.
    colormap : str, optional
        Any name :func:`volpipe.colormaps.lut` knows; default volpipe's sequential
        ``volpipe:heat`` (magnitude) or ``volpipe:diverging`` (signed).

    Returns
    -------
    pathlib.Path
        The written file.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    from volpipe.io._common import atomic_path

    if kind not in ("magnitude", "signed"):
        raise ValueError(f"kind: got {kind!r}, expected 'magnitude' or 'signed'")
    de = np.asarray(values, dtype=np.float64)
    if de.ndim != 2 or not np.isfinite(de).all():
        raise ValueError(f"difference map must be a finite (H, W) array, got shape {de.shape}")
    if kind == "magnitude" and de.size and de.min() < 0:
        raise ValueError(f"a magnitude map must be non-negative, found {de.min():.6g}; "
                         "use kind='signed'")
    peak = float(np.abs(de).max()) if de.size else 1.0
    top = float(vmax) if vmax is not None else max(1.0, peak)
    if not (math.isfinite(top) and top > 0):
        raise ValueError(f"vmax must be a number > 0, got {vmax!r}")
    path = Path(path)
    fmt = path.suffix.lstrip(".").lower()
    if fmt not in ("png", "pdf", "svg", "jpg", "jpeg"):
        raise ValueError(f"heatmap {str(path)!r}: suffix must be .png, .pdf, .svg or .jpg, "
                         f"got {path.suffix!r}")
    if colormap is None:
        colormap = HEATMAP_COLORMAP if kind == "magnitude" else DIVERGING_COLORMAP
    cmap = _heatmap_cmap(colormap)
    h, w = de.shape
    width_in = 6.0
    fig = Figure(figsize=(width_in, width_in * h / w * 0.85 + 0.6),
                 dpi=max(100, int(1.2 * w / width_in)))
    ax = fig.add_subplot()
    lo = 0.0 if kind == "magnitude" else -top
    im = ax.imshow(de, cmap=cmap, vmin=lo, vmax=top, interpolation="nearest")
    ax.set_axis_off()
    if title:
        ax.set_title(title, fontsize=9)
    fig.colorbar(im, ax=ax, label=label, fraction=0.046, pad=0.04)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format=fmt, bbox_inches="tight")
    return path


def lightness_difference_map(a, b, *, space: Space | tuple[Space, Space] = "auto",
                             background: Sequence[float] = (0.0, 0.0, 0.0)) -> np.ndarray:
    """Per-pixel CIE L* of ``b`` minus that of ``a``.

    Parameters
    ----------
    a, b, space, background
        The images (same size), their colour spaces and the background, as in
        :func:`compare`.

    Returns
    -------
    numpy.ndarray, float64, shape (H, W)
        ΔL* in [-100, 100]: positive where B is lighter than A.

    Raises
    ------
    ValueError
        As :func:`compare`: different sizes, bad arrays, non-finite pixels.
    """
    rgb_a, rgb_b = _pair(a, b, space, background)
    return linear_rgb_to_lab(rgb_b)[..., 0] - linear_rgb_to_lab(rgb_a)[..., 0]
