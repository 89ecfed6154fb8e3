"""Cameras: VTK semantics (checked against vtkCamera itself), projection of known points."""
from __future__ import annotations

import numpy as np
import pytest

from volpipe.render.camera import Camera, CameraError, orbit_camera


def test_project_known_points_perspective():
    cam = Camera(position=(0, 0, 10), focal_point=(0, 0, 0), view_up=(0, 1, 0), view_angle=90.0)
    w, h = 200, 100  # aspect 2; tan(45°) = 1
    assert cam.project([0, 0, 0], w, h) == pytest.approx([50, 100])
    # a point 4 above the axis at distance 4 from the camera: top edge (v = 1)
    assert cam.project([0, 4, 6], w, h) == pytest.approx([0, 100])
    # 8 to the right at distance 4: u = 2 = aspect → right edge
    assert cam.project([8, 0, 6], w, h) == pytest.approx([50, 200])
    assert np.all(np.isnan(cam.project([0, 0, 20], w, h)))  # behind the camera


def test_project_known_points_orthographic():
    cam = Camera(position=(1, 2, 3), focal_point=(1, 2, -7), view_up=(0, 1, 0),
                 parallel_scale=5.0, projection="orthographic")
    w, h = 64, 32
    assert cam.project([1, 2, -100], w, h) == pytest.approx([16, 32])
    assert cam.project([1, 7, 0], w, h) == pytest.approx([0, 32])        # +scale up: top row edge
    assert cam.project([1 + 10, 2, 0], w, h) == pytest.approx([16, 64])  # aspect·scale right


@pytest.mark.parametrize("proj", ["perspective", "orthographic"])
def test_rays_pass_through_pixel_centres(proj):
    cam = orbit_camera((1, 2, 3), 5.0, azimuth=40, elevation=-25, distance=3, projection=proj)
    o, d = cam.rays(9, 7, supersample=1)
    p = o[:, :, 0] + 7.3 * d[:, :, 0]
    rc = cam.project(p, 9, 7)
    ii, jj = np.mgrid[0:7, 0:9]
    np.testing.assert_allclose(rc[..., 0], ii + 0.5, atol=1e-9)
    np.testing.assert_allclose(rc[..., 1], jj + 0.5, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(d, axis=-1), 1.0)
    # 3x3 supersampling: strata centres at (k + 0.5) / 3 inside each pixel
    o3, d3 = cam.rays(9, 7, supersample=3)
    rc3 = cam.project(o3[2, 4, 5] + 4.0 * d3[2, 4, 5], 9, 7)  # sub-sample row 1, col 2
    assert rc3 == pytest.approx([2 + 1.5 / 3, 4 + 2.5 / 3])


@pytest.mark.parametrize("az,el,up", [(0, 0, (0, 1, 0)), (37, 21, (0, 1, 0)), (-120, -60, (0, 1, 0)),
                                      (200, 10, (0, 0, 1)), (15, 35, (1, 1, 0))])
def test_orbit_equals_vtk_azimuth_elevation(az, el, up):
    vtk = pytest.importorskip("vtkmodules.vtkRenderingCore")
    center, radius, dist = np.array([1.0, -2.0, 0.5]), 4.0, 3.0
    cam = orbit_camera(center, radius, azimuth=az, elevation=el, distance=dist, view_up=up)
    # VTK: start at centre + distance·front, then Azimuth and Elevation (no OrthogonalizeViewUp)
    upn = np.asarray(up, float) / np.linalg.norm(up)
    front = np.array([0, 0, 1.0]) - upn * upn[2]
    if np.linalg.norm(front) < 1e-9:
        front = np.array([1.0, 0, 0]) - upn * upn[0]
    front /= np.linalg.norm(front)
    vc = vtk.vtkCamera()
    vc.SetFocalPoint(*center)
    vc.SetPosition(*(center + front * dist * radius))
    vc.SetViewUp(*up)
    vc.Azimuth(az)
    vc.Elevation(el)
    np.testing.assert_allclose(cam.position, vc.GetPosition(), atol=1e-9)
    np.testing.assert_allclose(cam.focal_point, vc.GetFocalPoint(), atol=1e-12)
    np.testing.assert_allclose(cam.view_up, up)
    # the orthogonalised up VTK renders with equals ours
    vc.OrthogonalizeViewUp()
    np.testing.assert_allclose(cam.up, vc.GetViewUp(), atol=1e-9)


def test_orbit_conventions():
    c = orbit_camera((0, 0, 0), 1.0, azimuth=90, elevation=0, distance=2)
    np.testing.assert_allclose(c.position, (2, 0, 0), atol=1e-12)   # azimuth 90 → +x
    c = orbit_camera((0, 0, 0), 1.0, azimuth=0, elevation=30, distance=2)
    assert c.position[1] == pytest.approx(1.0)                       # elevation up towards +y
    c = orbit_camera((0, 0, 0), 2.0, distance=1, projection="orthographic")
    assert c.parallel_scale == 2.0                                   # default: sphere radius


@pytest.mark.parametrize("kw,match", [
    ({"position": (0, 0, 0), "focal_point": (0, 0, 0)}, "focal_point"),
    ({"position": (0, 0, 5), "focal_point": (0, 0, 0), "view_up": (0, 0, 1)}, "view_up"),
    ({"position": (0, 0, 5), "focal_point": (0, 0, 0), "view_up": (0, 0, 0)}, "view_up"),
    ({"position": (0, 0, 5), "focal_point": (0, 0, 0), "view_angle": 180}, "view_angle"),
    ({"position": (0, 0, 5), "focal_point": (0, 0, 0), "parallel_scale": 0}, "parallel_scale"),
    ({"position": (0, np.nan, 5), "focal_point": (0, 0, 0)}, "position"),
    ({"position": (0, 0, 5), "focal_point": (0, 0, 0), "projection": "fisheye"}, "projection"),
])
def test_bad_cameras(kw, match):
    with pytest.raises(CameraError, match=match):
        Camera(**kw)
    with pytest.raises(CameraError, match="view_up"):
        orbit_camera((0, 0, 0), 1.0, elevation=90)
