"""``volpipe explore``: a local web app to design scenes interactively.

* :mod:`.data` — the data directory (timesteps, paths confined to it, cached reads, histograms)
* :mod:`.state` — the UI state and its exact mapping to and from a scene
* :mod:`.frames` — per-connection rendering: previews while interacting, progressive refine
* :mod:`.app` — the Starlette app (HTTP API + WebSocket) and a threaded uvicorn server
* ``static/`` — the plain-JS front end (no build step)

The web stack (starlette, uvicorn, websockets) is imported only by :mod:`.app`.
"""
from __future__ import annotations

from .data import DataDir, ExploreError, histogram_1d, histogram_2d
from .state import capabilities, default_state, scene_to_state, state_to_scene

__all__ = ["DataDir", "ExploreError", "histogram_1d", "histogram_2d", "capabilities",
           "default_state", "scene_to_state", "state_to_scene"]
