"""Cameras with VTK's meaning, and orbits around a volume.

A :class:`Camera` holds exactly what a ``vtkCamera`` holds: ``position``,
``focal_point``, ``view_up``, ``view_angle`` (the *vertical* full angle in
degrees, VTK's default since ``UseHorizontalViewAngle`` is off),
``parallel_scale`` (half the view height in world units, orthographic only) and
the projection. The pyvista reference can therefore pass these verbatim.

Orbits (:func:`orbit_camera`) follow VTK's ``Azimuth``/``Elevation``:

* start with the camera at ``centre + distance · front`` looking at the centre,
  where ``front`` is +z made perpendicular to ``view_up`` (+x when ``view_up``
  is along z) — VTK's default camera looks down −z from +z with +y up;
* ``Azimuth(azimuth)``: rotate the position about ``view_up`` through the focal
  point (right-handed, degrees): with y up, azimuth 90 moves the camera to +x;
* ``Elevation(elevation)``: rotate about −(camera right) through the focal point:
  positive elevation moves the camera up towards ``view_up``. ``view_up`` itself
  is kept (as VTK does), so elevation ±90 makes it parallel to the view
  direction, which is an error.

The ray of pixel (row ``i``, column ``j``) of a ``W×H`` image goes through the
pixel centre: with aspect ``W/H``, normalised coordinates are
``u = (2 (j + ½)/W − 1) · aspect`` and ``v = 1 − 2 (i + ½)/H`` (row 0 at the top).
Perspective rays start at the camera position with direction
``forward + tan(view_angle/2) (u·right + v·up)``; orthographic rays start at
``position + parallel_scale (u·right + v·up)`` with direction ``forward``.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from ..errors import CameraError

__all__ = ["Camera", "CameraError", "orbit_camera", "rotate"]

Projection = Literal["perspective", "orthographic"]
PROJECTIONS = ("perspective", "orthographic")


def _vec3(v, name: str) -> np.ndarray:
    a = np.asarray(v, dtype=np.float64)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise CameraError(f"camera.{name}: expected three finite numbers [x, y, z], got {v!r}")
    return a


def _look_basis(position, focal_point, view_up) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Orthonormal camera frame ``(forward, right, up)``.

    ``forward`` points from the position to the focal point, ``right =
    forward × view_up`` normalised and ``up = right × forward`` (VTK's view up
    made orthogonal). Raises :class:`CameraError` when the position equals the
    focal point or ``view_up`` is (nearly) parallel to the view direction.
    """
    p, f, u = (_vec3(position, "position"), _vec3(focal_point, "focal_point"),
               _vec3(view_up, "view_up"))
    d = f - p
    dn = np.linalg.norm(d)
    if not dn > 0:
        raise CameraError(f"camera.position: got {p.tolist()}, the same as camera.focal_point; "
                          "expected a position away from the focal point")
    fwd = d / dn
    un = np.linalg.norm(u)
    if not un > 0:
        raise CameraError(f"camera.view_up: got {u.tolist()}, expected a non-zero vector")
    r = np.cross(fwd, u / un)
    rn = np.linalg.norm(r)
    if rn < 1e-9:
        raise CameraError(f"camera.view_up: got {u.tolist()}, parallel to the view direction "
                          f"{fwd.tolist()}; expected a view_up not parallel to it")
    right = r / rn
    up = np.cross(right, fwd)
    return fwd, right, up / np.linalg.norm(up)


@dataclass(frozen=True)
class Camera:
    """A camera in VTK's terms (see the module docstring for the ray model).

    Parameters
    ----------
    position, focal_point, view_up : array_like, shape (3,)
        World coordinates ``(x, y, z)``.
    view_angle : float
        Vertical full field of view in degrees, in (0, 180); perspective only.
    parallel_scale : float
        Half the view height in world units, > 0; orthographic only.
    projection : {"perspective", "orthographic"}
        Perspective rays from ``position``, or parallel rays along the view direction.

    Raises
    ------
    CameraError
        For a non-finite vector, ``position == focal_point``, ``view_up`` parallel to the
        view direction, or an angle, scale or projection outside the allowed values.

    Examples
    --------
    >>> cam = Camera(position=(0, 0, 10), focal_point=(0, 0, 0), view_angle=30)
    >>> cam.forward.tolist()
    [0.0, 0.0, -1.0]
    """

    position: tuple[float, float, float]
    focal_point: tuple[float, float, float]
    view_up: tuple[float, float, float] = (0.0, 1.0, 0.0)
    view_angle: float = 30.0
    parallel_scale: float = 1.0
    projection: Projection = "perspective"
    _basis: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        for name in ("position", "focal_point", "view_up"):
            object.__setattr__(self, name, tuple(float(x) for x in _vec3(getattr(self, name), name)))
        if self.projection not in PROJECTIONS:
            raise CameraError(f"camera.projection: {self.projection!r} is not one of {list(PROJECTIONS)}")
        va = float(self.view_angle)
        if not (0.0 < va < 180.0):
            raise CameraError(f"camera.view_angle: {self.view_angle!r} must be in (0, 180) degrees")
        ps = float(self.parallel_scale)
        if not (np.isfinite(ps) and ps > 0):
            raise CameraError(f"camera.parallel_scale: {self.parallel_scale!r} must be a finite number > 0")
        object.__setattr__(self, "view_angle", va)
        object.__setattr__(self, "parallel_scale", ps)
        object.__setattr__(self, "_basis", _look_basis(self.position, self.focal_point, self.view_up))

    @property
    def forward(self) -> np.ndarray:
        """Unit view direction, from ``position`` towards ``focal_point``, float64 (3,)."""
        return self._basis[0]

    @property
    def right(self) -> np.ndarray:
        """Unit ``forward × view_up``: the image's +column direction, float64 (3,)."""
        return self._basis[1]

    @property
    def up(self) -> np.ndarray:
        """Unit view up made orthogonal to ``forward``: the image's −row direction, float64 (3,)."""
        return self._basis[2]

    def to_dict(self) -> dict:
        """The camera as a scene's explicit ``camera`` section.

        Returns
        -------
        dict
            ``projection``, ``position``, ``focal_point``, ``view_up`` (lists of three
            floats, world units), ``view_angle`` (degrees), ``parallel_scale`` (world
            units); ``Camera(**d)`` rebuilds the camera.
        """
        return {"projection": self.projection, "position": list(self.position),
                "focal_point": list(self.focal_point), "view_up": list(self.view_up),
                "view_angle": self.view_angle, "parallel_scale": self.parallel_scale}

    def rays(self, width: int, height: int, *, supersample: int = 1) -> tuple[np.ndarray, np.ndarray]:
        """Ray origins and unit directions for every pixel (module docstring's ray model).

        Parameters
        ----------
        width, height : int
            Image size (pixels).
        supersample : int
            ``n``: ``n × n`` rays per pixel through the centres of its strata (1: the
            pixel centre).

        Returns
        -------
        origins, directions : float64 arrays (height, width, n*n, 3)
            World positions and unit world directions; sub-pixel ``a·n + b`` is stratum
            row ``a``, column ``b``.
        """
        n = int(supersample)
        off = (np.arange(n) + 0.5) / n
        jj = np.arange(width)[None, :, None, None] + off[None, None, None, :]
        ii = np.arange(height)[:, None, None, None] + off[None, None, :, None]
        aspect = width / height
        u = (2.0 * jj / width - 1.0) * aspect
        v = 1.0 - 2.0 * ii / height
        u, v = np.broadcast_arrays(u, v)
        u = u.reshape(height, width, n * n, 1)
        v = v.reshape(height, width, n * n, 1)
        pos = np.asarray(self.position)
        if self.projection == "perspective":
            t = np.tan(np.radians(self.view_angle) / 2.0)
            d = self.forward + t * (u * self.right + v * self.up)
            d = d / np.linalg.norm(d, axis=-1, keepdims=True)
            o = np.broadcast_to(pos, d.shape).copy()
        else:
            s = self.parallel_scale
            o = pos + s * (u * self.right + v * self.up)
            d = np.broadcast_to(self.forward, o.shape).copy()
        return o, d

    def project(self, points, width: int, height: int) -> np.ndarray:
        """Continuous pixel coordinates ``(row, col)`` of world points.

        The inverse of the ray model: the centre of pixel ``(i, j)`` is at
        ``(i + 0.5, j + 0.5)``. Points behind a perspective camera give NaN.

        Parameters
        ----------
        points : array_like, shape (..., 3)
            World positions ``(x, y, z)``.
        width, height : int
            Image size (pixels).

        Returns
        -------
        float64 array (..., 2)
            ``(row, col)`` in pixels, row 0 at the top.
        """
        p = np.asarray(points, dtype=np.float64) - np.asarray(self.position)
        x = p @ self.right
        y = p @ self.up
        z = p @ self.forward
        aspect = width / height
        if self.projection == "perspective":
            t = np.tan(np.radians(self.view_angle) / 2.0)
            with np.errstate(divide="ignore", invalid="ignore"):
                u = np.where(z > 0, x / (z * t), np.nan)
                v = np.where(z > 0, y / (z * t), np.nan)
        else:
            u = x / self.parallel_scale
            v = y / self.parallel_scale
        col = (u / aspect + 1.0) * width / 2.0
        row = (1.0 - v) * height / 2.0
        return np.stack([row, col], axis=-1)


def rotate(v: np.ndarray, axis: np.ndarray, degrees: float) -> np.ndarray:
    """Right-handed rotation of ``v`` about ``axis`` (Rodrigues).

    Parameters
    ----------
    v : ndarray, shape (3,)
        The vector (world units).
    axis : ndarray, shape (3,)
        The rotation axis (normalised here; must not be zero).
    degrees : float
        The angle, counter-clockwise looking down ``axis``.

    Returns
    -------
    ndarray, shape (3,), float64

    Examples
    --------
    >>> import numpy as np
    >>> np.round(rotate(np.array([1.0, 0, 0]), np.array([0, 0, 2.0]), 90), 12).tolist()
    [0.0, 1.0, 0.0]
    """
    a = axis / np.linalg.norm(axis)
    th = np.radians(degrees)
    c, s = np.cos(th), np.sin(th)
    return v * c + np.cross(a, v) * s + a * np.dot(a, v) * (1.0 - c)


def orbit_camera(center, radius: float, *, azimuth: float = 0.0, elevation: float = 0.0,
                 distance: float = 3.5, view_up=(0.0, 1.0, 0.0), view_angle: float = 30.0,
                 parallel_scale: float | None = None,
                 projection: Projection = "perspective") -> Camera:
    """The explicit camera of an orbit around ``center`` (VTK Azimuth then Elevation).

    Parameters
    ----------
    center : array_like, shape (3,)
        Focal point (the volume's bounding-box centre).
    radius : float
        Radius of the bounding sphere (half the box diagonal), world units.
    azimuth, elevation : float
        Degrees, VTK's ``Azimuth`` then ``Elevation`` (see module docstring).
    distance : float
        Distance of the camera from ``center`` in units of ``radius`` (> 0).
    view_up : array_like, shape (3,)
        World up vector, kept as given (VTK keeps it).
    view_angle : float
        Vertical full field of view (degrees), perspective only.
    parallel_scale : float, optional
        Half view height (world units); default ``radius`` (the sphere fills the view
        height).
    projection : {"perspective", "orthographic"}

    Returns
    -------
    Camera
        ``focal_point = center``, ``position`` at ``distance · radius`` from it.

    Raises
    ------
    CameraError
        For a non-positive ``distance`` or ``radius``, a zero ``view_up``, or a
        ``view_up`` parallel to the view direction (|elevation| = 90 included).
    """
    c = _vec3(center, "focal_point")
    up = _vec3(view_up, "view_up")
    if not (np.isfinite(distance) and distance > 0):
        raise CameraError(f"camera.distance: {distance!r} must be a finite number > 0 (radii)")
    if not (np.isfinite(radius) and radius > 0):
        raise CameraError(f"bounding-sphere radius {radius!r} must be > 0")
    un = up / np.linalg.norm(up) if np.linalg.norm(up) > 0 else up
    if not np.linalg.norm(up) > 0:
        raise CameraError(f"camera.view_up: got {up.tolist()}, expected a non-zero vector")
    # front: +z made perpendicular to view_up (+x if view_up is along z)
    ref = np.array([0.0, 0.0, 1.0])
    front = ref - un * np.dot(ref, un)
    if np.linalg.norm(front) < 1e-9:
        ref = np.array([1.0, 0.0, 0.0])
        front = ref - un * np.dot(ref, un)
    front /= np.linalg.norm(front)
    off = front * distance * radius
    off = rotate(off, un, azimuth)                      # VTK Azimuth
    fwd = -off / np.linalg.norm(off)
    right = np.cross(fwd, un)
    if np.linalg.norm(right) < 1e-12:
        raise CameraError(f"camera.view_up: got {up.tolist()}, parallel to the view direction; "
                          "expected a view_up not parallel to it")
    off = rotate(off, -right / np.linalg.norm(right), elevation)   # VTK Elevation
    return Camera(position=tuple(c + off), focal_point=tuple(c), view_up=tuple(up),
                  view_angle=view_angle,
                  parallel_scale=radius if parallel_scale is None else parallel_scale,
                  projection=projection)
