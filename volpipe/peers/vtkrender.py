"""The VTK render: the same scene through VTK's volume mappers (the ones pyvista's
``add_volume`` wraps), a peer volpipe's images are compared with.

:func:`vtk_render` builds, for a :class:`~volpipe.scene.Scene` and a
:class:`~volpipe.volume.Timestep`, an off-screen ``vtkRenderWindow`` (EGL where
``VTK_DEFAULT_OPENGL_WINDOW=vtkEGLRenderWindow``; no display needed) whose VTK
objects receive exactly what volpipe's renderer uses, and reads the image back.
It imports only the ``vtkmodules`` it uses, not pyvista's plotting (which imports
matplotlib.pyplot) or the whole ``vtk`` package: 2.4 s less per VTK render job
(docs/workflow.md). The window is set up as ``pyvista.Plotter(off_screen=True,
lighting="none")`` sets it up, and the images are equal to that plotter's bit for bit.

* **camera**: position, focal point, view up, vertical view angle or parallel
  scale and projection, set on the ``vtkCamera`` verbatim (both follow VTK's
  meaning), then ``ResetCameraClippingRange()``; the image is
  ``width × height`` pixels, multisampling off.
* **transfer function**: volpipe's own baked LUT (1024 entries over the
  range), as a ``vtkColorTransferFunction`` (linear RGB, RGB interpolation) and a
  ``vtkPiecewiseFunction`` built node by node (never pyvista's ``opacity=``
  argument, which reads a 256-entry array as 0–255), both with clamping; a
  field ``weight`` w becomes ``1 − (1 − a)^w``. ``scale: log10`` fields are handed
  to VTK as ``log10`` of the values (values ≤ 0 at the bottom of the range),
  since VTK's opacity function has no log scale.
* **opacity unit**: ``SetScalarOpacityUnitDistance(opacity_unit)``, so VTK's
  correction ``1 − (1 − a)^(Δs/unit)`` is the one volpipe applies.
* **sampling**: ``SetAutoAdjustSampleDistances(False)``, then
  ``SetSampleDistance(step × smallest spacing)``; one ray per pixel
  (``ImageSampleDistance = 1``); trilinear or nearest interpolation; jitter
  (``UseJittering``) where the mapper has it (GPU and smart); ``supersample n``
  renders n× larger and box-filters, the same strata centres volpipe uses.
* **mode**: composite, maximum / minimum intensity, average (GPU only) and
  isosurface (GPU only, opacity 1 at the surface like volpipe's flat surface).

The image is read with ``GetRGBAPixelData`` after an explicit
``render_window.Render()`` over a black, fully transparent background, which
gives linear RGB premultiplied by alpha — volpipe's own convention — but with 8
bits per channel (steps of 1/255 in linear light).

Where VTK cannot do what volpipe does, it says so (``notes`` in the result's
metadata) or refuses (``color_field``). Several transfer entries become
several ``vtkVolume`` s over the same box; VTK composites whole volumes one over
the other (the last drawn occludes), whereas volpipe mixes them as media in
every sample: the transmittance agrees, the colour does not (``docs/compare.md``).
"""
from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from ..render.camera import Camera
from ..scene import Scene
from ..render.transfer import LUT_SIZE, TransferFunction
from ..volume import Timestep

__all__ = ["vtk_render", "build_vtk_scene", "VtkResult", "VtkScene",
           "vtk_project", "MAPPERS"]

Mapper = Literal["gpu", "fixed_point", "smart"]
MAPPERS = ("gpu", "fixed_point", "smart")
_GPU_ONLY_MODES = ("average", "isosurface")


@dataclass
class VtkResult:
    """One VTK render of a scene.

    Attributes
    ----------
    rgba : float32 ndarray, shape (height, width, 4)
        Linear RGB premultiplied by alpha, and alpha, as VTK wrote them into
        its 8-bit framebuffer (multiples of 1/255); no background.
    camera : Camera
        The camera VTK was given.
    metadata : dict
        JSON-ready: ``mapper``, ``mapper_class``, ``vtk_version``, ``render_window``,
        ``render_ms`` (each timed render), ``render_ms_median``,
        ``first_render_ms`` (includes texture upload and shader compile),
        ``sample_distance`` (world), ``opacity_unit`` (per field), ``jitter``,
        ``mode``, ``width``, ``height``, ``supersample``, ``volumes``, ``notes``.
    """

    rgba: np.ndarray
    camera: Camera
    metadata: dict = field(default_factory=dict)


@dataclass
class VtkScene:
    """The live VTK objects of a VTK render (for inspection and tests).

    Call :meth:`close` when done (frees the OpenGL context).

    Attributes
    ----------
    render_window : vtkRenderWindow
        Off-screen, ``width × supersample`` by ``height × supersample`` pixels.
    renderer : vtkRenderer
        The window's one renderer, holding the volumes, the light and the camera.
    volumes : list of vtkVolume
        One per transfer entry rendered.
    properties, mappers : dict
        ``{field: vtkVolumeProperty}`` and ``{field: vtkVolumeMapper}``.
    camera : Camera
        The camera VTK was given.
    width, height : int
        The final image's size, pixels.
    supersample : int
        Rendered n× larger and box-filtered by :meth:`read_rgba`.
    notes : list of str
        Where VTK differs from volpipe.
    """

    render_window: object
    renderer: object
    volumes: list
    properties: dict
    mappers: dict
    camera: Camera
    width: int
    height: int
    supersample: int
    notes: list

    def render(self) -> float:
        """Render once (explicitly: a screenshot alone does not re-render).

        Returns
        -------
        float
            Seconds taken (wall clock).
        """
        t = time.perf_counter()
        self.render_window.Render()
        return time.perf_counter() - t

    def read_rgba(self) -> np.ndarray:
        """The framebuffer, box-filtered down by the supersampling factor.

        Returns
        -------
        numpy.ndarray, shape (height, width, 4), float32
            Linear RGB premultiplied by alpha, and alpha, in multiples of 1/255 (before
            the box filter); row 0 at the top.
        """
        from vtkmodules.util.numpy_support import vtk_to_numpy
        from vtkmodules.vtkCommonCore import vtkFloatArray

        n = self.supersample
        w, h = self.width * n, self.height * n
        buf = vtkFloatArray()
        self.render_window.GetRGBAPixelData(0, 0, w - 1, h - 1, 0, buf)
        rgba = vtk_to_numpy(buf).reshape(h, w, 4)[::-1].astype(np.float32)
        if n > 1:
            rgba = rgba.reshape(self.height, n, self.width, n, 4).mean(axis=(1, 3))
        return np.ascontiguousarray(rgba, dtype=np.float32)

    def close(self) -> None:
        """Release the window's OpenGL context and drop the VTK objects."""
        if self.render_window is not None:
            self.render_window.Finalize()
        self.render_window = self.renderer = None
        self.volumes, self.properties, self.mappers = [], {}, {}


def _headless_default() -> None:
    """Without a display, default VTK to EGL (no X server needed); an explicit
    ``VTK_DEFAULT_OPENGL_WINDOW`` always wins."""
    if not os.environ.get("VTK_DEFAULT_OPENGL_WINDOW") and not os.environ.get("DISPLAY"):
        os.environ["VTK_DEFAULT_OPENGL_WINDOW"] = "vtkEGLRenderWindow"


def _check_mapper(mapper: str) -> str:
    if mapper not in MAPPERS:
        raise ValueError(f"mapper: got {mapper!r}, expected one of {list(MAPPERS)}")
    return mapper


def _new_mapper(kind: str, mode: str, jitter: bool, step_world: float, notes: list):
    if kind == "gpu":
        from vtkmodules.vtkRenderingVolumeOpenGL2 import vtkOpenGLGPUVolumeRayCastMapper
        m = vtkOpenGLGPUVolumeRayCastMapper()
        m.SetUseJittering(bool(jitter))
        m.SetLockSampleDistanceToInputSpacing(False)
    elif kind == "smart":
        from vtkmodules.vtkRenderingVolumeOpenGL2 import vtkSmartVolumeMapper
        m = vtkSmartVolumeMapper()
        m.SetUseJittering(bool(jitter))
        m.SetInteractiveAdjustSampleDistances(False)
    else:
        from vtkmodules.vtkRenderingVolume import vtkFixedPointVolumeRayCastMapper
        m = vtkFixedPointVolumeRayCastMapper()
        m.SetLockSampleDistanceToInputSpacing(False)
        m.SetInteractiveSampleDistance(step_world)
        if jitter:
            notes.append("fixed_point mapper has no jitter; rendered without")
    # Order matters: with auto-adjust on, VTK overwrites the sample distance per frame.
    m.SetAutoAdjustSampleDistances(False)
    m.SetSampleDistance(step_world)
    if kind != "smart":
        m.SetImageSampleDistance(1.0)
        m.SetMinimumImageSampleDistance(1.0)
        m.SetMaximumImageSampleDistance(1.0)
    blend = {"composite": m.SetBlendModeToComposite,
             "mip": m.SetBlendModeToMaximumIntensity,
             "minip": m.SetBlendModeToMinimumIntensity,
             "average": m.SetBlendModeToAverageIntensity,
             "isosurface": m.SetBlendModeToIsoSurface}[mode]
    blend()
    return m


def _vtk_values(tf: TransferFunction, data: np.ndarray, notes: list,
                name: str) -> tuple[np.ndarray, bool]:
    """The scalars VTK gets: the values (linear scale) or their log10 (log scale),
    with non-finite values moved one range-width below the bottom (opacity 0 there);
    and whether there were any."""
    lo_s, inv, is_log = tf.normalisation(LUT_SIZE)
    hi_s = lo_s + (LUT_SIZE - 1) / inv
    vals = np.asarray(data, dtype=np.float32).reshape(-1)
    bad = ~np.isfinite(vals)  # volpipe: such samples are empty
    if is_log:
        with np.errstate(divide="ignore", invalid="ignore"):
            out = np.where(vals > 0, np.log10(np.where(vals > 0, vals, 1.0)), lo_s)
        out = out.astype(np.float32)
        notes.append(f"{name}: scale log10: VTK interpolates log10 of the values, volpipe takes "
                     "log10 of the interpolated value")
    else:
        out = vals.copy()
    if bad.any():
        out[bad] = lo_s - (hi_s - lo_s)
        notes.append(f"{name}: {int(bad.sum())} non-finite values set below the range with "
                     "opacity 0 (volpipe: empty samples)")
    return out, bool(bad.any())


def _transfer_to_vtk(tf: TransferFunction, *, weight: float, mode: str, has_bad: bool):
    """``(vtkColorTransferFunction, vtkPiecewiseFunction)`` from volpipe's baked LUT,
    nodes at the LUT positions in scale units."""
    from vtkmodules.vtkCommonDataModel import vtkPiecewiseFunction
    from vtkmodules.vtkRenderingCore import vtkColorTransferFunction

    lut = tf.bake(LUT_SIZE)
    lo_s, inv, _ = tf.normalisation(LUT_SIZE)
    pos = lo_s + np.arange(LUT_SIZE) / inv
    a = np.clip(lut[:, 3], 0.0, 1.0)
    if weight != 1.0:
        a = 1.0 - (1.0 - a) ** weight if weight > 0 else np.zeros_like(a)
    if mode == "isosurface":
        a = np.ones_like(a)  # volpipe shades the surface opaque
    ctf = vtkColorTransferFunction()
    ctf.SetColorSpaceToRGB()
    ctf.SetClamping(True)
    pwf = vtkPiecewiseFunction()
    pwf.SetClamping(True)
    if has_bad:
        below = lo_s - (pos[-1] - lo_s)
        ctf.AddRGBPoint(below, *lut[0, :3])
        pwf.AddPoint(below, 0.0)
    for x, (r, g, b), ai in zip(pos, lut[:, :3], a):
        ctf.AddRGBPoint(float(x), float(r), float(g), float(b))
        pwf.AddPoint(float(x), float(ai))
    return ctf, pwf


def _set_camera(vtk_camera, cam: Camera) -> None:
    vtk_camera.SetPosition(*cam.position)
    vtk_camera.SetFocalPoint(*cam.focal_point)
    vtk_camera.SetViewUp(*cam.view_up)
    vtk_camera.SetViewAngle(cam.view_angle)
    vtk_camera.SetUseHorizontalViewAngle(False)
    vtk_camera.SetParallelScale(cam.parallel_scale)
    vtk_camera.SetParallelProjection(cam.projection == "orthographic")


def _shading(scene: Scene):
    """The scene's shading settings when it has any (``None``: unshaded).

    Looks for a ``scene.shading`` attribute (a :class:`~volpipe.render.shading.Shading` or its
    dict) or a ``render.shading`` mapping, so the VTK render follows the scene schema as
    shading lands in it.
    """
    raw = getattr(scene, "shading", None)
    if callable(raw):
        raw = raw()
    if raw is None:
        raw = scene.render.get("shading")
    if raw is None:
        return None
    if isinstance(raw, dict):
        from ..render.shading import Shading
        d = dict(raw)
        light = d.get("light")
        if isinstance(light, dict) and "direction" in light:
            d["light"] = tuple(light["direction"])
        from_dict = getattr(Shading, "from_dict", None)
        raw = from_dict(d) if from_dict is not None else Shading(**d)
    return None if raw.model == "none" else raw


def build_vtk_scene(scene: Scene, timestep: Timestep, *, mapper: Mapper = "gpu",
                    camera: Camera | None = None) -> VtkScene:
    """The VTK objects that render ``scene`` like volpipe does (not yet rendered).

    Parameters
    ----------
    scene : Scene
        The scene rendered (camera, image, render settings, transfer functions).
    timestep : Timestep
        Holds every field of the scene's transfer functions.
    mapper : {"gpu", "fixed_point", "smart"}
        ``vtkOpenGLGPUVolumeRayCastMapper``, ``vtkFixedPointVolumeRayCastMapper``
        (CPU, 15-bit fixed point) or ``vtkSmartVolumeMapper``.
    camera : Camera, optional
        Overrides the scene's camera.

    Returns
    -------
    VtkScene
        Call its :meth:`~VtkScene.close` when done.

    Raises
    ------
    TypeError
        ``scene`` is not a :class:`~volpipe.scene.Scene` or ``timestep`` not a
        :class:`~volpipe.volume.Timestep`.
    ValueError
        A scene feature VTK cannot reproduce (``color_field``, average or
        isosurface with the fixed-point mapper), a bad mapper name, a grid
        with fewer than 2 points along an axis.
    """
    _headless_default()
    # Importing these registers the OpenGL implementations of VTK's render window,
    # renderer and volume mappers (object factory overrides); each import is only the
    # module it names.
    import vtkmodules.vtkRenderingOpenGL2  # noqa: F401
    import vtkmodules.vtkRenderingVolumeOpenGL2  # noqa: F401
    from vtkmodules.util.numpy_support import numpy_to_vtk
    from vtkmodules.vtkCommonDataModel import vtkImageData
    from vtkmodules.vtkRenderingCore import (vtkLight, vtkRenderWindow, vtkRenderer, vtkVolume,
                                             vtkVolumeProperty)

    _check_mapper(mapper)
    if not isinstance(scene, Scene):
        raise TypeError(f"vtk render: scene must be a volpipe.Scene, got {type(scene).__name__}")
    if not isinstance(timestep, Timestep):
        raise TypeError(f"vtk render: timestep must be a volpipe.Timestep, got "
                        f"{type(timestep).__name__}")
    grid = timestep.grid
    if min(grid.dims) < 2:
        raise ValueError(f"vtk render: grid dims {grid.dims} (x, y, z) need at least 2 points per "
                         f"axis (source: {timestep.source})")
    r, img = scene.render, scene.image
    mode = r["mode"]
    if mode in _GPU_ONLY_MODES and mapper == "fixed_point":
        raise ValueError(f"render.mode: {mode!r} is not available in VTK's fixed_point mapper; "
                         f"use --mapper gpu or smart")
    for name, spec in scene.transfer.items():
        if spec.get("color_field") not in (None, name) or spec.get("color_range") is not None \
                or spec.get("color_scale") is not None:
            raise ValueError(f"transfer.{name}.color_field/color_range: colour from another field "
                             "or range has no equivalent in VTK's single-component volume "
                             "rendering; the VTK render cannot reproduce it")
    notes: list[str] = []
    tfs = scene.transfer_functions(grid)
    if mode != "composite" and len(tfs) > 1:
        notes.append(f"mode {mode}: volpipe uses the first field only; so does the VTK render")
        tfs = dict(list(tfs.items())[:1])
    step_world = float(r["step"]) * grid.min_spacing
    n = int(img.get("supersample", 1))
    width, height = int(img["width"]), int(img["height"])
    cam = camera if camera is not None else scene.camera_for(grid)
    if float(r["early_termination"]) != 0.99:
        notes.append(f"render.early_termination {r['early_termination']}: VTK stops at its own "
                     "fixed threshold (GPU: alpha > 1 - 1/255)")

    # What pyvista.Plotter(off_screen=True, lighting="none") sets up, without its
    # interactor and overlay renderers (which draw nothing here).
    window = vtkRenderWindow()
    window.SetOffScreenRendering(1)
    window.SetMultiSamples(0)
    window.SetAlphaBitPlanes(1)
    window.SetSize(width * n, height * n)
    ren = vtkRenderer()
    ren.SetBackground(0.0, 0.0, 0.0)
    ren.SetBackgroundAlpha(0.0)
    ren.SetAutomaticLightCreation(False)  # lighting="none": only the scene's light
    window.AddRenderer(ren)
    shading = _shading(scene)
    if shading is not None:
        light = vtkLight()
        if getattr(shading, "light", "headlight") == "headlight":
            light.SetLightTypeToHeadlight()
        else:
            d = np.asarray(shading.light, dtype=float)
            light.SetLightTypeToSceneLight()
            light.SetPositional(False)
            light.SetPosition(*(-d))  # VTK: light at position shining to the focal point
            light.SetFocalPoint(0.0, 0.0, 0.0)
        light.SetIntensity(1.0)
        ren.AddLight(light)
        notes.append(f"shading {shading.model}: VTK computes its own gradients (central "
                     "differences of the scalars it gets) and uses its own Phong variant")

    volumes, props, mappers = [], {}, {}
    for name, tf in tfs.items():
        spec = scene.transfer[name]
        raw = timestep[name].data
        values, has_bad = _vtk_values(tf, raw, notes, name)
        image = vtkImageData()
        image.SetDimensions(*grid.dims)
        image.SetSpacing(*grid.spacing)
        image.SetOrigin(*grid.origin)
        # x fastest, as [z, y, x] C order flattens; VTK copies the array (deep=True),
        # so nothing it holds points into memory freed later.
        scalars = numpy_to_vtk(values, deep=True)
        scalars.SetName(name)
        image.GetPointData().SetScalars(scalars)
        ctf, pwf = _transfer_to_vtk(tf, weight=float(spec.get("weight", 1.0)), mode=mode,
                                    has_bad=has_bad)
        prop = vtkVolumeProperty()
        prop.SetColor(ctf)
        prop.SetScalarOpacity(pwf)
        prop.SetScalarOpacityUnitDistance(tf.opacity_unit)
        if r["interpolation"] == "nearest":
            prop.SetInterpolationTypeToNearest()
        else:
            prop.SetInterpolationTypeToLinear()
        if mode == "isosurface":
            s_iso = float(tf.s(r["isovalue"]))
            prop.GetIsoSurfaceValues().SetValue(0, s_iso)
        if shading is not None:
            prop.ShadeOn()
            prop.SetAmbient(shading.ambient)
            prop.SetDiffuse(shading.diffuse)
            prop.SetSpecular(shading.specular)
            prop.SetSpecularPower(shading.shininess)
        else:
            prop.ShadeOff()
        m = _new_mapper(mapper, mode, bool(r["jitter"]), step_world, notes)
        m.SetInputData(image)
        vol = vtkVolume()
        vol.SetMapper(m)
        vol.SetProperty(prop)
        ren.AddVolume(vol)
        volumes.append(vol)
        props[name] = prop
        mappers[name] = m
    if len(volumes) > 1:
        notes.append(f"{len(volumes)} fields as {len(volumes)} separate vtkVolumes: VTK composites "
                     "them one over the other, volpipe mixes them per sample")
    _set_camera(ren.GetActiveCamera(), cam)
    ren.ResetCameraClippingRange()
    return VtkScene(window, ren, volumes, props, mappers, cam, width, height, n, notes)


def vtk_render(scene: Scene, timestep: Timestep, *, mapper: Mapper = "gpu",
                     camera: Camera | None = None, repeats: int = 5) -> VtkResult:
    """Render ``scene`` with VTK like volpipe renders it (see the module docstring).

    Parameters
    ----------
    scene, timestep, mapper, camera
        As :func:`build_vtk_scene`.
    repeats : int
        Timed renders after the first (>= 1); their median is ``render_ms_median``.

    Returns
    -------
    VtkResult

    Raises
    ------
    ValueError
        As :func:`build_vtk_scene`, or ``repeats`` < 1.
    """
    _headless_default()
    from vtkmodules.vtkCommonCore import vtkVersion

    if not (isinstance(repeats, int) and repeats >= 1):
        raise ValueError(f"repeats: got {repeats!r}, expected an integer >= 1")
    vs = build_vtk_scene(scene, timestep, mapper=mapper, camera=camera)
    try:
        first = vs.render()
        times = [vs.render() for _ in range(repeats)]
        rgba = vs.read_rgba()
        grid = timestep.grid
        meta = {
            "mapper": mapper,
            "mapper_class": type(next(iter(vs.mappers.values()))).__name__,
            "vtk_version": vtkVersion.GetVTKVersion(),
            "render_window": type(vs.render_window).__name__,
            "first_render_ms": first * 1e3,
            "render_ms": [t * 1e3 for t in times],
            "render_ms_median": float(np.median(times) * 1e3),
            "sample_distance": float(next(iter(vs.mappers.values())).GetSampleDistance()),
            "opacity_unit": {k: float(p.GetScalarOpacityUnitDistance())
                             for k, p in vs.properties.items()},
            "jitter": bool(scene.render["jitter"]) and mapper != "fixed_point",
            "mode": scene.render["mode"],
            "width": vs.width, "height": vs.height, "supersample": vs.supersample,
            "volumes": len(vs.volumes),
            "camera": vs.camera.to_dict(),
            "scene_hash": scene.hash(),
            "timestep": timestep.timestep,
            "source": None if timestep.source is None else str(timestep.source),
            "grid": grid.to_dict(),
            "readback": "8-bit linear RGBA, premultiplied, black transparent background",
            "notes": list(vs.notes),
        }
    finally:
        vs.close()
    return VtkResult(rgba, vs.camera, meta)


def vtk_project(vs: VtkScene, points) -> np.ndarray:
    """Pixel coordinates ``(row, col)`` of world points as VTK projects them
    (``vtkCoordinate`` world → display), pixel centres at ``+0.5`` and row 0 at
    the top, in the units of the final (not supersampled) image.

    Parameters
    ----------
    vs : VtkScene
        A built VTK render (its renderer's camera).
    points : array_like, shape (N, 3)
        World points.

    Returns
    -------
    ndarray, shape (N, 2), float64
        (row, col) in pixels of the final image.
    """
    from vtkmodules.vtkRenderingCore import vtkCoordinate

    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    coord = vtkCoordinate()
    coord.SetCoordinateSystemToWorld()
    out = np.empty((len(pts), 2))
    h = vs.height * vs.supersample
    for i, p in enumerate(pts):
        coord.SetValue(*p)
        x, y = coord.GetComputedDoubleDisplayValue(vs.renderer)
        # VTK display: origin at the bottom-left corner of the window.
        out[i] = ((h - y) / vs.supersample, x / vs.supersample)
    return out
