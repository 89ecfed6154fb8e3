"""The explorer's web app: a Starlette ASGI app (HTTP API + one WebSocket for frames).

Routes
------
``GET /``                      the single-page front end (``static/index.html``)
``GET /api/info``              data directory, timesteps, fields, colormaps, capabilities, start state
``GET /api/fields?timestep=``  field names of one timestep
``GET /api/histogram?timestep=&field=&scale=[&lo=&hi=]``  1-D histogram (log counts) for the TF editor
``GET /api/histogram2d?timestep=&field=``        value × |∇f| histogram for the 2-D editor
``POST /api/scene``  ``{state}`` → ``{yaml, scene}`` (the YAML *Save scene* writes)
``POST /api/save``   ``{path, state}`` → writes the YAML inside the data directory
``POST /api/load``   ``{path}`` (inside the data directory) or ``{yaml}`` → ``{state}``
``POST /api/preset/{list,load,save}``  ParaView presets (see :mod:`volpipe.explore.presets`)
``WS /ws``           ``{"type": "render", "id", "state", "interactive"}`` in; ``frame`` JSON
                     + PNG bytes (or ``error`` JSON) out; see :mod:`volpipe.explore.frames`

Every request passes :class:`volpipe.explore.security.Guard` first (Host, Origin, the
session token on ``/api`` and ``/ws``, JSON-only state changes).

Every error of the user's making answers HTTP 400 ``{"error": message}`` (or an
``error`` WebSocket message) and the server carries on.
"""
from __future__ import annotations

import asyncio
import json
import threading
from pathlib import Path

from ..io._common import atomic_path
from ..scene import Scene, SceneError
from .data import DataDir, ExploreError
from .presets import confined_scene, preset_routes
from .security import Guard, new_token
from .state import capabilities, default_state, scene_to_state, state_to_scene

__all__ = ["Explorer", "create_app", "scene_yaml", "ExplorerServer", "LOCAL_HOSTS", "check_host",
           "server_config"]

STATIC = Path(__file__).with_name("static")
LOCAL_HOSTS = ("127.0.0.1", "localhost", "::1")
EXTRA_COLORMAPS = ("viridis", "magma", "inferno", "plasma", "cividis", "gray", "coolwarm", "turbo")
USER_ERRORS = (ExploreError, SceneError, ValueError, KeyError, FileNotFoundError)


def check_host(host: str, *, allow_remote: bool) -> str:
    """Check the address the explorer binds to.

    Parameters
    ----------
    host : str
        The ``--host`` value.
    allow_remote : bool
        Accept a host that is not a loopback name (:data:`LOCAL_HOSTS`).

    Returns
    -------
    str
        ``host``.

    Raises
    ------
    ExploreError
        A non-loopback ``host`` without ``allow_remote``.
    """
    if host in LOCAL_HOSTS or allow_remote:
        return host
    raise ExploreError(f"--host {host!r}: the explorer serves your data directory and binds to "
                       f"localhost only ({', '.join(LOCAL_HOSTS)}); pass --allow-remote to bind "
                       "to another interface")


def scene_yaml(scene_dict: dict, *, input_name: str | None = None) -> str:
    """The YAML text of a scene (exact floats; a header says how to render it).

    Parameters
    ----------
    scene_dict : dict
        A scene as plain data.
    input_name : str, optional
        The data file the header's ``volpipe render`` line names.

    Returns
    -------
    str
    """
    import yaml
    head = "# volpipe scene written by `volpipe explore`\n"
    if input_name:
        head += f"# render it: volpipe render THIS.yaml {input_name} --out image.png\n"
    return head + yaml.safe_dump(scene_dict, sort_keys=False, default_flow_style=None, width=100)


def _colormaps() -> dict:
    """Name → 64 sRGB triples (0–255) for the UI's colour bars."""
    import numpy as np

    from ..colormaps import linear_to_srgb, names
    from ..render.transfer import colormap_lut
    out = {}
    for n in list(names()) + list(EXTRA_COLORMAPS):
        try:
            tab = colormap_lut(n, 64)
        except (ValueError, KeyError):
            continue
        out[n] = np.round(np.clip(linear_to_srgb(np.clip(tab, 0, 1)), 0, 1) * 255).astype(int).tolist()
    return out


class Explorer:
    """What the app serves: the data directory and the start state.

    Parameters
    ----------
    input : str or os.PathLike
        A timestep file or a directory of them (:class:`~volpipe.explore.data.DataDir`).
    scene_path : str or os.PathLike, optional
        A scene YAML to start from; default: ``v02`` (else the first field) with a default
        transfer function.

    Raises
    ------
    ExploreError
        The scene reads fields the first timestep does not have, or a bad ``input``.
    """

    def __init__(self, input, *, scene_path=None) -> None:
        self.data = DataDir(input)
        self.input = Path(input)
        self.caps = capabilities()
        self.colormaps = _colormaps()
        fields = self.data.fields(0)
        if scene_path is not None:
            scene = Scene.from_yaml(scene_path)
            missing = [f for f in scene.fields if f not in fields]
            if missing:
                raise ExploreError(f"--scene {scene_path}: fields {missing} not in "
                                   f"{self.data.files[0].name}; it has {fields}")
            grid = self.data.load(0, scene.fields).grid
            self.start = scene_to_state(scene, grid)
        else:
            first = "v02" if "v02" in fields else fields[0]
            grid = self.data.load(0, [first]).grid
            hist = {first: self.data.histogram(0, first)}
            self.start = default_state([first], hist, grid, colormaps=self.colormaps)
        self.voxel = grid.min_spacing

    def info(self) -> dict:
        """What the page loads first: input, timesteps, fields, colormaps (64 sRGB 0–255
        triples each), renderer capabilities, the start state and the voxel size (world
        units).

        Returns
        -------
        dict
        """
        return {"input": self.input.name, "root": str(self.data.root),
                "timesteps": self.data.timestep_labels(), "fields": self.data.fields(0),
                "colormaps": self.colormaps, "capabilities": self.caps, "state": self.start,
                "voxel": self.voxel}

    def file_name(self, i: int) -> str:
        """The path of timestep ``i`` relative to the data root.

        Parameters
        ----------
        i : int
            Timestep index (checked).

        Returns
        -------
        str
        """
        return self.data.relative(self.data.files[self.data.index(i)])


def create_app(explorer: Explorer, *, token: str, hosts=()):
    """The Starlette app serving ``explorer``, behind :class:`~volpipe.explore.security.Guard`.

    Parameters
    ----------
    explorer : Explorer
    token : str
        The session token every request must carry.
    hosts : iterable of str
        ``Host`` names accepted beside the loopback ones.

    Returns
    -------
    volpipe.explore.security.Guard
        An ASGI app.
    """
    from starlette.applications import Starlette
    from starlette.concurrency import run_in_threadpool
    from starlette.requests import Request
    from starlette.responses import FileResponse, JSONResponse, Response
    from starlette.routing import Mount, Route, WebSocketRoute
    from starlette.staticfiles import StaticFiles
    from starlette.websockets import WebSocket, WebSocketDisconnect

    from .frames import FrameWorker

    data = explorer.data

    def bad(exc) -> JSONResponse:
        msg = exc.args[0] if isinstance(exc, KeyError) and exc.args else str(exc)
        return JSONResponse({"error": str(msg)}, status_code=400)

    def handler(fn):
        async def wrapped(request: Request):
            try:
                body = None
                if request.method == "POST":
                    try:
                        body = json.loads(await request.body() or b"{}")
                    except json.JSONDecodeError as exc:
                        raise ExploreError(f"request body: not JSON ({exc})") from None
                    if not isinstance(body, dict):
                        raise ExploreError("request body: expected a JSON object")
                return JSONResponse(await run_in_threadpool(fn, request, body))
            except USER_ERRORS as exc:
                return bad(exc)
            except Exception as exc:  # noqa: BLE001 - the page shows it; the server carries on
                return JSONResponse({"error": f"internal error: {type(exc).__name__}: {exc}"},
                                    status_code=500)
        return wrapped

    def _int(request, key, default=0):
        v = request.query_params.get(key, default)
        try:
            return int(v)
        except (TypeError, ValueError):
            raise ExploreError(f"{key}: got {v!r}, expected an integer") from None

    def _field(request, i):
        f = request.query_params.get("field", "")
        fields = data.fields(i)
        if f not in fields:
            raise ExploreError(f"field: got {f!r}, expected one of {fields}")
        return f

    async def index(request):
        return FileResponse(STATIC / "index.html")

    async def favicon(request):
        return Response(status_code=204)

    def info(request, body):
        return explorer.info()

    def fields(request, body):
        return {"fields": data.fields(_int(request, "timestep"))}

    def histogram(request, body):
        i = _int(request, "timestep")
        q = request.query_params
        rng = None
        if q.get("lo") is not None or q.get("hi") is not None:
            try:
                rng = (float(q.get("lo", "")), float(q.get("hi", "")))
            except ValueError:
                raise ExploreError(f"lo, hi: got {q.get('lo')!r}, {q.get('hi')!r}, expected "
                                   "two numbers") from None
        return data.histogram(i, _field(request, i), scale=q.get("scale", "linear"),
                              value_range=rng)

    def histogram2d(request, body):
        i = _int(request, "timestep")
        return data.histogram2d(i, _field(request, i))

    def _scene_of(body):
        state = body.get("state")
        if not isinstance(state, dict):
            raise ExploreError("state: missing")
        i = data.index(state.get("timestep", 0))
        return state_to_scene(state, available_fields=data.fields(i), caps=explorer.caps), i

    def scene(request, body):
        d, i = _scene_of(body)
        return {"scene": d, "yaml": scene_yaml(d, input_name=explorer.file_name(i)),
                "input": explorer.file_name(i)}

    def save(request, body):
        path = data.safe_path(body.get("path", ""))  # refuse a bad path before anything else
        d, i = _scene_of(body)
        text = scene_yaml(d, input_name=explorer.file_name(i))
        with atomic_path(path) as tmp:  # nothing half-written
            tmp.write_text(text)
        return {"path": data.relative(path), "yaml": text,
                "command": f"volpipe render {data.relative(path)} {explorer.file_name(i)} "
                           "--out image.png"}

    def load(request, body):
        from ..scene import yaml_load
        i = data.index(body.get("timestep", 0))
        if body.get("path"):
            p = data.safe_path(body["path"], must_exist=True)
            scene = confined_scene(p.read_text(), data, source=str(p), base_dir=p.parent)
        elif isinstance(body.get("yaml"), str):
            d = yaml_load(body["yaml"], source="uploaded scene")
            if not isinstance(d, dict):
                raise ExploreError("scene: expected a mapping of scene keys")
            scene = confined_scene(d, data, source="uploaded scene")
        else:
            raise ExploreError("load: give a path inside the data directory or the YAML text")
        have = data.fields(i)
        missing = [f for f in scene.fields if f not in have]
        if missing:
            raise ExploreError(f"scene fields {missing} not in {data.files[i].name}; it has {have}")
        return {"state": scene_to_state(scene, data.load(i, scene.fields).grid, timestep=i)}

    async def ws_endpoint(ws: WebSocket):
        await ws.accept()
        loop = asyncio.get_running_loop()

        async def send(meta, png):
            await ws.send_json(meta)
            if png is not None:
                await ws.send_bytes(png)

        def emit(meta, png):
            fut = asyncio.run_coroutine_threadsafe(send(meta, png), loop)
            try:
                fut.result(timeout=60)
            except Exception:  # noqa: BLE001 - the browser went away; the worker stops soon
                pass

        worker = FrameWorker(data, emit)
        try:
            while True:
                text = await ws.receive_text()
                try:
                    msg = json.loads(text)
                    if not isinstance(msg, dict) or msg.get("type") != "render":
                        raise ValueError("expected {\"type\": \"render\", ...}")
                except ValueError as exc:
                    await ws.send_json({"type": "error", "message": f"bad message: {exc}"})
                    continue
                worker.submit(msg)
        except WebSocketDisconnect:
            pass
        finally:
            worker.close(timeout=0)  # stops after its current pass; never holds up shutdown

    routes = [Route("/", index), Route("/favicon.ico", favicon),
              Route("/api/info", handler(info)),
              Route("/api/fields", handler(fields)),
              Route("/api/histogram", handler(histogram)),
              Route("/api/histogram2d", handler(histogram2d)),
              Route("/api/scene", handler(scene), methods=["POST"]),
              Route("/api/save", handler(save), methods=["POST"]),
              Route("/api/load", handler(load), methods=["POST"]),
              *preset_routes(explorer, handler),
              WebSocketRoute("/ws", ws_endpoint),
              Mount("/static", StaticFiles(directory=STATIC), name="static")]
    return Guard(Starlette(routes=routes), token=token, hosts=hosts)


def server_config(app, *, host: str, port: int):
    """uvicorn's config for the explorer: a second of grace on shutdown (SIGTERM ends the
    server within 2 s even with a render running; the render thread is a daemon).

    Parameters
    ----------
    app : ASGI app
        What :func:`create_app` returned.
    host : str
        Bind address.
    port : int
        TCP port (0: a free one).

    Returns
    -------
    uvicorn.Config
    """
    import uvicorn
    return uvicorn.Config(app, host=host, port=port, log_level="warning", ws="websockets-sansio",
                          lifespan="off", timeout_graceful_shutdown=1)


class ExplorerServer:
    """uvicorn running the app in a background thread (for tests and notebooks).

    ``with ExplorerServer(explorer) as srv: srv.url`` — port 0 picks a free port.
    ``srv.url`` is the base address, ``srv.token`` the session token and
    ``srv.page_url`` the address with ``?token=`` that a browser opens.

    Parameters
    ----------
    explorer : Explorer
    host : str, default "127.0.0.1"
        Bind address.
    port : int, default 0
        TCP port; 0 picks a free one (``srv.port`` once started).
    token : str, optional
        Session token (default: a new random one).
    """

    def __init__(self, explorer: Explorer, *, host: str = "127.0.0.1", port: int = 0,
                 token: str | None = None) -> None:
        self.token = token or new_token()
        import uvicorn
        self.config = server_config(create_app(explorer, token=self.token), host=host, port=port)
        self.server = uvicorn.Server(self.config)
        self._thread = threading.Thread(target=self.server.run, daemon=True)

    def __enter__(self) -> "ExplorerServer":
        import time
        self._thread.start()
        t0 = time.monotonic()
        while not self.server.started:
            if not self._thread.is_alive() or time.monotonic() - t0 > 30:
                raise RuntimeError("explorer server did not start")
            time.sleep(0.02)
        sock = self.server.servers[0].sockets[0]
        self.port = sock.getsockname()[1]
        self.url = f"http://{self.config.host}:{self.port}/"
        self.page_url = f"{self.url}?token={self.token}"
        return self

    def __exit__(self, *exc) -> None:
        self.server.should_exit = True
        self._thread.join(timeout=30)
