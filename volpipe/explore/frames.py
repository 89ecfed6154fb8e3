"""Frames for one browser connection: latest-request-wins rendering in a worker thread.

While the pointer moves, the browser sends ``interactive: true`` requests; each
is rendered once as a *preview* (reduced resolution and a coarser step) whose
size adapts so that a preview takes about :data:`PREVIEW_TARGET_S`. When the
pointer stops the browser sends ``interactive: false`` and the frame is refined
progressively: a half-resolution pass (when the full image is large), then the
full-quality render of exactly the scene *Save scene* writes. A newer request
cancels the remaining passes, and the pass in progress between bands of rows
(``render(cancel=...)``), so the UI never waits on a stale
frame. The Numba kernels release the GIL, so the event loop keeps serving.

Frames go out as a JSON ``frame`` message (stage, sizes, render time,
samples/s, request id) followed by one binary PNG (sRGB, 8-bit, composited over
the background exactly as ``volpipe render --out`` does).
"""
from __future__ import annotations

import io
import math
import threading
import time
from typing import Callable

import numpy as np

from ..render.budget import check_budget, check_job_memory
from ..scene import Scene, SceneError
from .data import KERNEL_LOCK, DataDir, ExploreError
from .state import capabilities, state_to_scene

__all__ = ["FrameWorker", "encode_png", "preview_scene", "PREVIEW_TARGET_S"]

#: Render time a preview aims at: with scene set-up, encoding and transfer about 10-15
#: previews/s (``python -m volpipe.explore.measure``); the final frame is the full scene.
PREVIEW_TARGET_S = 0.05
PREVIEW_MIN_STEP = 2.0     # voxels: previews sample at least this coarsely
MIN_SCALE, MAX_SCALE = 1.0 / 8.0, 1.0


def encode_png(result, *, compress: int = 1) -> bytes:
    """PNG bytes of a render: sRGB 8-bit over the scene background (+ bbox overlay).

    Parameters
    ----------
    result : RenderResult
        A render (its ``rgba`` linear premultiplied, ``scene``, ``grid``, ``camera``).
    compress : int, default 1
        zlib level 0–9 (1: fast, for interactive frames).

    Returns
    -------
    bytes
        RGB PNG, or RGBA where the background is transparent.
    """
    from PIL import Image

    from ..io.images import to_srgb8
    scene = result.scene
    px = to_srgb8(result.rgba, scene.image["background"])
    if scene.image.get("bbox"):
        from ..render.slices import bbox_overlay
        px = bbox_overlay(result.grid, result.camera, scene.image["bbox_color"])(px)
    buf = io.BytesIO()
    Image.fromarray(px, "RGBA" if px.shape[2] == 4 else "RGB").save(buf, format="PNG", compress_level=compress)
    return buf.getvalue()


def preview_scene(scene_dict: dict, scale: float, *, min_step: float = PREVIEW_MIN_STEP) -> Scene:
    """The preview of a scene: ``scale`` × the resolution, step at least ``min_step`` voxels.

    Parameters
    ----------
    scene_dict : dict
        The full scene as plain data.
    scale : float
        Image size factor (the width at least 8 pixels and at most the scene's; the aspect
        ratio kept), no supersampling.
    min_step : float, default PREVIEW_MIN_STEP
        Smallest step, voxels.

    Returns
    -------
    Scene

    Raises
    ------
    SceneError
        ``scene_dict`` is not a valid scene.
    """
    d = {k: (dict(v) if isinstance(v, dict) else v) for k, v in scene_dict.items()}
    w, h = d["image"]["width"], d["image"]["height"]
    pw = max(8, int(round(w * scale)))
    ph = max(8, int(round(h * pw / w)))
    d["image"] = dict(d["image"], width=min(pw, w), height=min(ph, h), supersample=1)
    d["render"] = dict(d["render"], step=max(float(d["render"]["step"]), min_step))
    return Scene.from_dict(d)


class FrameWorker:
    """Renders the newest request of one connection in a background thread.

    Parameters
    ----------
    data : DataDir
    emit : callable(meta: dict, png: bytes | None)
        Called from the worker thread for each frame (``png`` None for messages);
        it must hand over to the event loop and may block until sent.
    """

    def __init__(self, data: DataDir, emit: Callable[[dict, bytes | None], None]) -> None:
        self.data = data
        self.emit = emit
        self.caps = capabilities()
        self.scale = 0.5
        self._cond = threading.Condition()
        self._pending: dict | None = None
        self._closed = False
        self.last_final: dict | None = None   # scene dict of the last full-quality frame
        self._thread = threading.Thread(target=self._run, name="volpipe-explore-render",
                                        daemon=True)
        self._thread.start()

    def submit(self, request: dict) -> None:
        """Queue a request; it replaces any not yet started.

        Parameters
        ----------
        request : dict
            ``{id, state, interactive}``: the UI state to render and whether it is a
            preview (during a drag) or the full-quality frame.
        """
        with self._cond:
            self._pending = request
            self._cond.notify()

    def close(self, *, timeout: float = 30.0) -> None:
        """Stop: no new pass starts; wait for the current one.

        Parameters
        ----------
        timeout : float, default 30
            Seconds to wait for the render thread (0: do not wait).
        """
        with self._cond:
            self._closed = True
            self._cond.notify()
        if timeout > 0:
            self._thread.join(timeout=timeout)

    def _newer(self) -> bool:
        with self._cond:
            return self._pending is not None or self._closed

    def _run(self) -> None:
        while True:
            with self._cond:
                while self._pending is None and not self._closed:
                    self._cond.wait()
                if self._closed:
                    return
                req, self._pending = self._pending, None
            try:
                self._serve(req)
            except (ExploreError, SceneError, ValueError, KeyError, OSError) as exc:
                msg = exc.args[0] if isinstance(exc, KeyError) and exc.args else str(exc)
                self.emit({"type": "error", "id": req.get("id"), "message": str(msg)}, None)
            except Exception as exc:  # noqa: BLE001 - keep the session alive, say what broke
                self.emit({"type": "error", "id": req.get("id"),
                           "message": f"internal error: {type(exc).__name__}: {exc}"}, None)

    def _serve(self, req: dict) -> None:
        from ..render import render
        from ..render.api import RenderCancelled
        state = req.get("state")
        if not isinstance(state, dict):
            raise ExploreError("request: no state")
        idx = self.data.index(state.get("timestep", 0))
        scene_dict = state_to_scene(state, available_fields=self.data.fields(idx), caps=self.caps)
        scene = Scene.from_dict(scene_dict)
        ts = self.data.load(idx, scene.fields)
        check_budget(scene, ts.grid)  # refuse, before any pass, what the final frame cannot do
        check_job_memory(scene, ts.grid, outputs=["explorer"])
        w, h = scene.image["width"], scene.image["height"]
        if req.get("interactive"):
            passes = [("preview", preview_scene(scene_dict, self.scale))]
        else:
            passes = []
            if w * h > 200 * 200:
                passes.append(("refine", preview_scene(scene_dict, 0.5, min_step=1.0)))
            passes.append(("final", scene))
        for stage, sc in passes:
            if self._newer():
                return
            t0 = time.perf_counter()
            try:
                with KERNEL_LOCK:  # one parallel kernel at a time (see data.KERNEL_LOCK)
                    # a newer request cancels this render between bands of rows
                    res = render(sc, ts, cancel=self._newer)
            except RenderCancelled:
                return
            png = encode_png(res)
            rs = res.stats["render_s"]
            if stage == "preview" and rs > 0:
                # Adapt the preview size to the measured speed (area ∝ time).
                f = min(1.4, max(0.6, math.sqrt(PREVIEW_TARGET_S / rs)))
                self.scale = float(np.clip(self.scale * f, MIN_SCALE, MAX_SCALE))
            if stage == "final":
                self.last_final = scene_dict
            self.emit({"type": "frame", "id": req.get("id"), "stage": stage,
                       "width": res.rgba.shape[1], "height": res.rgba.shape[0],
                       "full_width": w, "full_height": h, "step": sc.render["step"],
                       "render_s": rs, "frame_s": time.perf_counter() - t0,
                       "compile_s": res.stats["compile_s"],
                       "samples_per_s": res.stats["samples_per_s"],
                       "scene_hash": scene.hash(), "timestep": idx}, png)
