"""Slice views coloured by a transfer function, and a bounding-box overlay.

A slice is a plane through ``point`` (default the volume centre): axis-aligned
(``axis="x" | "y" | "z"``, normal along that axis, the image looking down the
axis with the other two axes to the right and up) or view-aligned
(``axis="view"``: perpendicular to a camera's view direction, with the camera's
right/up as the image axes). Values are sampled trilinearly (or nearest) in
world coordinates and mapped through the transfer function's colour; alpha is
1 inside the volume (or the transfer function's opacity with
``opacity=True``) and 0 outside. Output is premultiplied linear RGBA like
:func:`volpipe.render`.
"""
from __future__ import annotations

import numpy as np

from .camera import Camera
from .transfer import TransferFunction
from ..volume import Grid, Volume

__all__ = ["slice_image", "bbox_overlay"]

# image (right, up) axes per slice normal: right × up is the normal (looking down it)
_AXES = {"x": (np.array([0.0, 0.0, -1.0]), np.array([0.0, 1.0, 0.0])),
         "y": (np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, -1.0])),
         "z": (np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]))}


def _in_box(grid: Grid, points: np.ndarray) -> np.ndarray:
    """Boolean ``points.shape[:-1]``: world points inside the box of grid points."""
    p = (np.asarray(points, dtype=np.float64) - np.asarray(grid.origin)) / np.asarray(grid.spacing)
    return np.all((p >= -1e-9) & (p <= np.asarray(grid.dims) - 1 + 1e-9), axis=-1)


def _sample_world(volume: Volume, points: np.ndarray, *, interpolation: str = "trilinear") -> np.ndarray:
    """Field values at world points ``(..., 3)``; NaN outside the box of grid points."""
    g = volume.grid
    p = (np.asarray(points, dtype=np.float64) - np.asarray(g.origin)) / np.asarray(g.spacing)
    dims = np.asarray(g.dims)
    inside = _in_box(g, points)
    data = volume.data
    if interpolation == "nearest":
        idx = np.clip(np.floor(p + 0.5).astype(np.int64), 0, dims - 1)
        v = data[idx[..., 2], idx[..., 1], idx[..., 0]].astype(np.float64)
    elif interpolation == "trilinear":
        i0 = np.clip(np.floor(p).astype(np.int64), 0, np.maximum(dims - 2, 0))
        f = np.clip(p - i0, 0.0, 1.0)
        i1 = np.minimum(i0 + 1, dims - 1)
        v = 0.0
        for cz in (0, 1):
            wz = f[..., 2] if cz else 1 - f[..., 2]
            iz = i1[..., 2] if cz else i0[..., 2]
            for cy in (0, 1):
                wy = f[..., 1] if cy else 1 - f[..., 1]
                iy = i1[..., 1] if cy else i0[..., 1]
                for cx in (0, 1):
                    wx = f[..., 0] if cx else 1 - f[..., 0]
                    ix = i1[..., 0] if cx else i0[..., 0]
                    v = v + wz * wy * wx * data[iz, iy, ix]
    else:
        raise ValueError(f"interpolation: got {interpolation!r}, expected 'trilinear' or 'nearest'")
    return np.where(inside, v, np.nan)


def _slice_plane(grid: Grid, *, axis: str = "z", point=None, camera: Camera | None = None,
                width: int = 512, height: int | None = None):
    """World positions ``(height, width, 3)`` of the pixel centres of a slice plane.

    The plane is centred on ``point`` and spans the volume's bounding sphere
    diameter along its longer image side (so every axis-aligned slice fits).
    """
    c = np.asarray(grid.center if point is None else point, dtype=np.float64)
    if c.shape != (3,) or not np.all(np.isfinite(c)):
        raise ValueError(f"slice point: got {point!r}, expected [x, y, z]")
    if axis in _AXES:
        right, up = _AXES[axis]
        ext = np.asarray(grid.extent)
        span_r = float(np.abs(right) @ ext)
        span_u = float(np.abs(up) @ ext)
    elif axis == "view":
        if camera is None:
            raise ValueError("slice axis 'view' needs a camera")
        right, up = camera.right, camera.up
        span_r = span_u = float(np.linalg.norm(grid.extent))
    else:
        raise ValueError(f"slice axis: got {axis!r}, expected one of ['x', 'y', 'z', 'view']")
    if height is None:
        height = max(1, int(round(width * span_u / max(span_r, 1e-300))))
    aspect = width / height
    half_h = max(span_u, span_r / aspect) / 2.0
    u = ((np.arange(width) + 0.5) / width * 2 - 1) * aspect * half_h
    v = (1 - (np.arange(height) + 0.5) / height * 2) * half_h
    return c + u[None, :, None] * right + v[:, None, None] * up


def slice_image(volume: Volume, tf: TransferFunction, *, axis: str = "z", point=None,
                camera: Camera | None = None, width: int = 512, height: int | None = None,
                interpolation: str = "trilinear", opacity: bool = False) -> np.ndarray:
    """A slice of ``volume`` coloured by ``tf`` (module docstring).

    Colours come from :meth:`TransferFunction.color_of`, so a colormap's below- and
    above-range colours show; NaN samples inside the volume show its NaN colour (opaque
    without ``opacity``) where it has one, and are transparent otherwise, as ±inf are.

    Parameters
    ----------
    volume : Volume
        The field, sampled in world coordinates.
    tf : TransferFunction
        The field's transfer function.
    axis : {"x", "y", "z", "view"}
        Normal of the plane: a world axis, or the camera's view direction.
    point : array_like (3,), optional
        A world point on the plane, the image centre; default the volume's centre.
    camera : Camera, optional
        Required with ``axis="view"``: its right and up are the image axes.
    width : int
        Image width (pixels).
    height : int, optional
        Image height (pixels); default from the plane's aspect. The plane spans the
        box along both image axes (the bounding-sphere diameter for ``"view"``), with
        square pixels.
    interpolation : {"trilinear", "nearest"}
    opacity : bool
        Alpha from the transfer function's opacity instead of 1 inside the volume.

    Returns
    -------
    float32 array (height, width, 4)
        Premultiplied linear RGBA; alpha 0 outside the box of grid points.

    Raises
    ------
    ValueError
        For an unknown ``axis`` or ``interpolation``, a ``point`` that is not three finite
        numbers, or ``axis="view"`` without a camera.
    """
    pts = _slice_plane(volume.grid, axis=axis, point=point, camera=camera, width=width, height=height)
    v = _sample_world(volume, pts, interpolation=interpolation)
    inside = np.isfinite(v)
    shown = inside
    if tf.nan_color is not None and not opacity:
        shown = inside | (np.isnan(v) & _in_box(volume.grid, pts))
    rgb = tf.color_of(np.where(inside | np.isnan(v), v, tf.range[0]))
    a = tf.opacity_of(np.where(inside, v, tf.range[0])) if opacity else np.ones_like(v)
    a = np.where(shown, a, 0.0)
    return np.concatenate([rgb * a[..., None], a[..., None]], axis=-1).astype(np.float32)


def bbox_overlay(grid: Grid, camera: Camera, color=(1.0, 1.0, 1.0)):
    """A ``write_png`` overlay that draws the box's 12 edges (1-pixel lines, no occlusion).

    Parameters
    ----------
    grid : Grid
        Its bounds are the box drawn (world units).
    camera : Camera
        The render's camera (:meth:`Camera.project` places the edges).
    color : tuple of float (r, g, b)
        Linear RGB in [0, 1] (clipped), written as 8-bit sRGB.

    Returns
    -------
    callable
        ``draw(px) -> px'``: a copy of uint8 RGB or straight-alpha RGBA pixels
        ``(h, w, 3 | 4)`` with the edges drawn in (opaque in RGBA).
    """
    from ..colormaps._srgb import linear_to_srgb
    col = np.round(linear_to_srgb(np.clip(np.asarray(color, dtype=np.float64), 0.0, 1.0))
                   * 255).astype(np.uint8)
    b = grid.bounds
    corners = np.array([[b[i], b[2 + j], b[4 + k]] for i in (0, 1) for j in (0, 1) for k in (0, 1)])
    edges = [(a, c) for a in range(8) for c in range(a + 1, 8)
             if bin(a ^ c).count("1") == 1]

    def draw(px: np.ndarray) -> np.ndarray:
        h, w = px.shape[:2]
        out = px.copy()
        n = 4 * max(h, w)
        t = np.linspace(0.0, 1.0, n)[:, None]
        for a, c in edges:
            pts = corners[a] + t * (corners[c] - corners[a])
            rc = camera.project(pts, w, h)
            ok = np.all(np.isfinite(rc), axis=1)
            r = np.floor(rc[ok, 0]).astype(np.int64)
            cc = np.floor(rc[ok, 1]).astype(np.int64)
            m = (r >= 0) & (r < h) & (cc >= 0) & (cc < w)
            out[r[m], cc[m], :3] = col
            if out.shape[2] == 4:  # straight-alpha RGBA: the lines are opaque
                out[r[m], cc[m], 3] = 255
        return out
    return draw
