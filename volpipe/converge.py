"""Converged reference renders: the "truth" a sweep measures its errors against.

A converged reference is volpipe's own renderer pushed to where its discretisation no
longer shows: float64 ray arithmetic, a step of at most 1/16 voxel, n×n stratified
supersampling, no early termination and no jitter (jitter trades aliasing for noise; the
reference wants neither). Convergence is measured, not assumed: the render at
``(step, n)`` is compared with the one at ``(step / 2, 2 n)``; when the CIEDE2000 95th
percentile between them is below ``epsilon`` the finer render is the reference. Otherwise
the finer pair is tried next, up to ``max_refinements`` times (and while 2 n stays within
the scene schema's supersampling limit of 8), and the result says it did not converge.

What it cannot remove: the trilinear (or nearest) reconstruction and the transfer
function's LUT are part of the scene, so they are part of the truth. A sweep over
``interpolation`` is therefore scored against the trilinear reference, by design.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from .render.camera import Camera
from .scene import Scene
from .volume import Timestep

__all__ = ["ConvergedReference", "converged_reference", "reference_scene", "MAX_SUPERSAMPLE",
           "MAX_STEP"]

#: The largest step (voxels) a converged reference may use (issue 8).
MAX_STEP = 1.0 / 16.0
#: The scene schema's largest supersampling factor.
MAX_SUPERSAMPLE = 8


@dataclass
class ConvergedReference:
    """A converged reference render and the record of how it was reached.

    Attributes
    ----------
    rgba : float64 ndarray, shape (height, width, 4)
        Linear premultiplied RGBA of the finest render (rendered at float64 precision).
    depth : float64 ndarray, shape (height, width)
        Depth of the finest render (world units along the ray, as ``RenderResult.depth``).
    scene : Scene
        The scene actually rendered last (float64, finest step and supersampling).
    converged : bool
        Whether the last refinement changed the image by less than ``epsilon``.
    epsilon : float
        The threshold on CIEDE2000 p95 between successive levels.
    levels : list of dict
        One per render: ``step``, ``supersample``, ``samples``, ``render_s`` and, from the
        second on, ``delta_e2000_p95``, ``delta_e2000_mean``, ``rmse`` against the previous
        level.
    """

    rgba: np.ndarray
    depth: np.ndarray
    scene: Scene
    converged: bool
    epsilon: float
    levels: list[dict] = field(default_factory=list)

    @property
    def change(self) -> float:
        """CIEDE2000 p95 of the last refinement (NaN with a single level)."""
        return self.levels[-1].get("delta_e2000_p95", math.nan) if self.levels else math.nan

    def summary(self) -> dict:
        """JSON-ready record (no pixels).

        Returns
        -------
        dict
            ``converged``, ``epsilon``, ``change_delta_e2000_p95``, ``levels``, ``scene_hash``,
            and the finest ``step`` (voxels), ``supersample``, ``width``, ``height``.
        """
        return {"converged": self.converged, "epsilon": self.epsilon,
                "change_delta_e2000_p95": self.change, "levels": self.levels,
                "scene_hash": self.scene.hash(), "step": self.scene.render["step"],
                "supersample": self.scene.image["supersample"],
                "width": self.scene.image["width"], "height": self.scene.image["height"]}


def reference_scene(scene: Scene, *, step: float, supersample: int) -> Scene:
    """``scene`` with the reference settings: float64, ``step``, ``supersample``, no early
    termination, no jitter (everything else — camera, image size, transfer — unchanged).

    Parameters
    ----------
    scene : Scene
    step : float
        Sample step, voxels of the smallest spacing.
    supersample : int
        Samples per pixel edge.

    Returns
    -------
    Scene
    """
    return scene.with_overrides({"render.precision": "float64", "render.step": float(step),
                                 "render.early_termination": 1.0, "render.jitter": False,
                                 "image.supersample": int(supersample)})


def _check(step, supersample, epsilon, max_refinements) -> None:
    if not (isinstance(step, (int, float)) and 0 < step <= MAX_STEP):
        raise ValueError(f"converge step: got {step!r}, expected a number in (0, {MAX_STEP}] "
                         "voxels (a converged reference needs at most 1/16 voxel)")
    if not (isinstance(supersample, int) and 1 <= supersample <= MAX_SUPERSAMPLE):
        raise ValueError(f"converge supersample: got {supersample!r}, expected an integer in "
                         f"[1, {MAX_SUPERSAMPLE}]")
    if not (isinstance(epsilon, (int, float)) and math.isfinite(epsilon) and epsilon > 0):
        raise ValueError(f"converge epsilon: got {epsilon!r}, expected a CIEDE2000 p95 > 0")
    if not (isinstance(max_refinements, int) and max_refinements >= 1):
        raise ValueError(f"converge max_refinements: got {max_refinements!r}, expected an "
                         "integer >= 1")


def converged_reference(scene: Scene, timestep: Timestep, *, step: float = MAX_STEP,
                        supersample: int = 2, epsilon: float = 0.1, max_refinements: int = 2,
                        camera: Camera | None = None, progress=None) -> ConvergedReference:
    """Render ``scene`` until halving the step and doubling the supersampling changes it by
    less than ``epsilon`` (CIEDE2000 95th percentile, linear RGB composited over the
    scene's background, see :func:`volpipe.metrics.compare`).

    Parameters
    ----------
    scene : Scene
    timestep : Timestep
    step : float
        First step in voxels, in (0, 1/16].
    supersample : int
        First n (n×n rays per pixel), 1..8.
    epsilon : float
        Convergence threshold on the CIEDE2000 p95 between successive levels.
    max_refinements : int
        Most halvings/doublings (each costs ~8× the previous render).
    camera : Camera, optional
        Overrides the scene's camera.
    progress : callable, optional
        Called with one line of text per level (e.g. ``print``).

    Returns
    -------
    ConvergedReference
        ``converged`` False when the last allowed refinement still changed the image by
        ``epsilon`` or more (the finest render is returned either way).

    Raises
    ------
    ValueError
        Settings out of range, or an image smaller than the metrics' 11×11 pixels.
    """
    from .metrics import compare
    from .render import render

    _check(step, supersample, epsilon, max_refinements)
    img = scene.image
    if min(img["width"], img["height"]) < 11:
        raise ValueError(f"image {img['width']}x{img['height']}: the convergence check "
                         "(SSIM/ΔE metrics) needs at least 11x11 pixels")
    bg = tuple(img["background"][:3])  # metrics composite over an opaque colour
    levels: list[dict] = []

    def level(st, ss):
        sc = reference_scene(scene, step=st, supersample=ss)
        t = time.perf_counter()
        res = render(sc, timestep, camera=camera)
        rec = {"step": st, "supersample": ss, "samples": int(res.stats["samples"]),
               "render_s": res.stats["render_s"], "wall_s": time.perf_counter() - t}
        return sc, res, rec

    sc, prev, rec = level(step, supersample)
    levels.append(rec)
    if progress:
        progress(f"converge: step {step:g} ss {supersample}: {rec['render_s']:.2f} s")
    converged = False
    st, ss = step, supersample
    for _ in range(max_refinements):
        if 2 * ss > MAX_SUPERSAMPLE:
            break
        st, ss = st / 2.0, ss * 2
        sc_new, res, rec = level(st, ss)
        m = compare(res.rgba, prev.rgba, space="linear", background=bg)
        rec.update({k: m[k] for k in ("delta_e2000_p95", "delta_e2000_mean", "rmse")})
        levels.append(rec)
        if progress:
            progress(f"converge: step {st:g} ss {ss}: {rec['render_s']:.2f} s, change "
                     f"ΔE00 p95 {m['delta_e2000_p95']:.4g} (ε {epsilon:g})")
        sc, prev = sc_new, res
        if m["delta_e2000_p95"] < epsilon:
            converged = True
            break
    return ConvergedReference(prev.rgba, prev.depth, sc, converged, float(epsilon), levels)
