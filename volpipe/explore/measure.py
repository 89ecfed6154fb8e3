"""Measure the explorer's interactive frame rate: ``python -m volpipe.explore.measure``.

Writes a synthetic timestep (default 128³), starts the explorer's server, and
plays a trackball drag through its WebSocket the way the browser does: a new
``interactive`` request as soon as the previous preview arrived, camera turned
by a few degrees each time. Prints previews per second (wall clock, including
PNG encoding and the socket), the preview size the adaptive sizing settled on,
and the time of the full-quality frame after the drag.
"""
from __future__ import annotations

import argparse
import json
import tempfile
import time
import urllib.request
from pathlib import Path

import numpy as np


def _turn(cam: dict, degrees: float) -> dict:
    from ..render.camera import rotate
    p, f = np.asarray(cam["position"]), np.asarray(cam["focal_point"])
    off = rotate(p - f, np.asarray(cam["view_up"], dtype=float), degrees)
    return dict(cam, position=(f + off).tolist())


def measure(resolution: int = 128, *, frames: int = 40, width: int = 384, run: str = "yA31",
            timestep_id: int = 24095) -> dict:
    """Play a trackball drag against a live explorer and time it (see the module docstring).

    Parameters
    ----------
    resolution : int, default 128
        Edge of the synthetic timestep, grid points.
    frames : int, default 40
        Preview requests in the drag (3° of turn each).
    width : int, default 384
        Full image width = height, pixels.
    run : str, default "yA31"
        Synthetic run name.
    timestep_id : int, default 24095
        Synthetic timestep id.

    Returns
    -------
    dict
        ``previews_per_s`` (wall clock), ``steady_previews_per_s`` (second half),
        ``preview_size``, ``preview_step`` (voxels), ``preview_render_ms`` (median),
        ``final_s`` and ``final_render_s`` (the full-quality frame), and the inputs.
    """
    from websockets.sync.client import connect

    from .. import synth
    from ..io import write
    from .app import Explorer, ExplorerServer
    with tempfile.TemporaryDirectory() as tmp:
        ts = synth.generate(run, timestep_id, resolution=resolution, fields=["v02", "v03"])
        write(ts, Path(tmp) / synth.file_name(resolution, timestep_id))
        ex = Explorer(tmp)
        with ExplorerServer(ex) as srv:
            req = urllib.request.Request(srv.url + "api/info",
                                         headers={"Authorization": f"token {srv.token}"})
            state = json.load(urllib.request.urlopen(req))["state"]
            state["image"].update(width=width, height=width)
            with connect(srv.url.replace("http", "ws") + f"ws?token={srv.token}",
                         max_size=None) as ws:
                def frame(i, interactive):
                    ws.send(json.dumps({"type": "render", "id": i, "interactive": interactive,
                                        "state": state}))
                    while True:
                        m = json.loads(ws.recv(timeout=600))
                        if m["type"] == "error":
                            raise RuntimeError(m["message"])
                        ws.recv(timeout=600)
                        if m["id"] == i and (interactive or m["stage"] == "final"):
                            return m
                frame(0, False)  # warm-up: kernel cache load, file read
                metas = []
                t0 = time.perf_counter()
                for i in range(1, frames + 1):
                    state["camera"] = _turn(state["camera"], 3.0)
                    metas.append(frame(i, True))
                wall = time.perf_counter() - t0
                t1 = time.perf_counter()
                final = frame(frames + 1, False)
                final_s = time.perf_counter() - t1
    last = metas[len(metas) // 2:]
    return {"resolution": resolution, "image": width, "previews": frames,
            "previews_per_s": frames / wall,
            "steady_previews_per_s": len(last) / sum(m["frame_s"] for m in last),
            "preview_size": f"{metas[-1]['width']}x{metas[-1]['height']}",
            "preview_step": metas[-1]["step"],
            "preview_render_ms": 1e3 * float(np.median([m["render_s"] for m in last])),
            "final_s": final_s, "final_render_s": final["render_s"]}


def main(argv=None) -> int:
    """The command line: ``python -m volpipe.explore.measure [--resolution N] [--frames N]
    [--width PX]``; prints :func:`measure`'s numbers.

    Parameters
    ----------
    argv : list of str, optional
        Arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
        Exit status 0.
    """
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--resolution", type=int, default=128)
    p.add_argument("--frames", type=int, default=40)
    p.add_argument("--width", type=int, default=384, help="full image width = height")
    a = p.parse_args(argv)
    r = measure(a.resolution, frames=a.frames, width=a.width)
    for k, v in r.items():
        print(f"{k:24s} {v:.3f}" if isinstance(v, float) else f"{k:24s} {v}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
