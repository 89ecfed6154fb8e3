"""The explorer under attack: cross-site requests, DNS rebinding, missing tokens, plain-text
state changes, unbounded renders and SIGTERM (docs/hostile.md). Each is refused with a
message saying what was expected, and nothing is written."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

import numpy as np
import pytest

from volpipe.volume import Grid, Timestep, Volume

pytest.importorskip("starlette")
pytest.importorskip("uvicorn")
ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def datadir(tmp_path_factory):
    from volpipe.io import write
    root = tmp_path_factory.mktemp("hostile_explore")
    n = 16
    g = Grid((n, n, n), spacing=(1.0, 1.0, 1.0))
    z, y, x = np.meshgrid(*(np.arange(n),) * 3, indexing="ij")
    v = (1 - np.sqrt((x - 7.5) ** 2 + (y - 7.5) ** 2 + (z - 7.5) ** 2) / 8).astype(np.float32)
    write(Timestep({"v": Volume(v, g, name="v")}), root / "ball_00001.vti")
    (root / "keep.yaml").write_text("# the user's own scene\n")
    return root


@pytest.fixture(scope="module")
def server(datadir):
    from volpipe.explore.app import Explorer, ExplorerServer
    with ExplorerServer(Explorer(datadir)) as srv:
        yield srv


def _request(srv, path, *, body=None, headers=None, token=True):
    h = dict(headers or {})
    if token is True:
        h.setdefault("Authorization", f"token {srv.token}")
    elif token:
        h["Authorization"] = f"token {token}"
    data = None if body is None else (body if isinstance(body, bytes) else json.dumps(body).encode())
    req = urllib.request.Request(srv.url + path.lstrip("/"), data=data, headers=h)
    try:
        with urllib.request.urlopen(req, timeout=60) as r:
            return r.status, json.loads(r.read() or b"null")
    except urllib.error.HTTPError as e:
        raw = e.read()
        return e.code, (json.loads(raw) if raw.startswith(b"{") else raw.decode())


def _state(srv):
    return _request(srv, "/api/info")[1]["state"]


def test_the_real_page_works_with_its_token(server):
    code, info = _request(server, "/api/info")
    assert code == 200 and info["fields"] == ["v"]
    code, _ = _request(server, "/api/info", headers={"Origin": server.url.rstrip("/")})
    assert code == 200  # same origin
    assert server.page_url == f"{server.url}?token={server.token}" and len(server.token) == 48


@pytest.mark.parametrize("token", [False, "0" * 48, "short"])
def test_api_without_the_right_token_is_refused(server, token):
    code, body = _request(server, "/api/info", token=token)
    assert code == 403 and "session token" in body["error"] and "expected" in body["error"]


def test_token_in_the_query_string_is_accepted(server):
    code, _ = _request(server, f"/api/info?token={server.token}", token=False)
    assert code == 200


def test_cross_site_text_plain_save_is_refused_and_writes_nothing(server, datadir):
    before = (datadir / "keep.yaml").read_bytes()
    listing = sorted(p.name for p in datadir.iterdir())
    body = json.dumps({"path": "keep.yaml", "state": _state(server)}).encode()
    attacks = [  # (headers, token, status, words in the message)
        ({"Origin": "http://evil.example", "Content-Type": "text/plain"}, False, 403, "Origin"),
        ({"Origin": "http://evil.example", "Content-Type": "application/json"}, True, 403,
         "'http://evil.example'"),
        ({"Origin": "null", "Content-Type": "application/json"}, True, 403, "Origin 'null'"),
        ({"Content-Type": "text/plain"}, True, 415, "application/json"),
        ({"Content-Type": "application/x-www-form-urlencoded"}, True, 415, "application/json"),
        ({"Content-Type": "application/json"}, False, 403, "session token"),
    ]
    for headers, token, status, words in attacks:
        code, resp = _request(server, "/api/save", body=body, headers=headers, token=token)
        assert code == status, (headers, resp)
        assert words in resp["error"] and "expected" in resp["error"]
    assert (datadir / "keep.yaml").read_bytes() == before
    assert sorted(p.name for p in datadir.iterdir()) == listing  # no temporary either


@pytest.mark.parametrize("path", ["/", "/api/info", "/static/app.js"])
def test_dns_rebinding_host_is_refused_everywhere(server, path):
    code, resp = _request(server, path, headers={"Host": "evil.example"})
    assert code == 403
    assert "Host 'evil.example'" in resp["error"] and "127.0.0.1" in resp["error"]


def test_loopback_host_names_are_accepted(server):
    port = server.port
    for host in (f"localhost:{port}", f"127.0.0.1:{port}", f"[::1]:{port}"):
        assert _request(server, "/api/info", headers={"Host": host})[0] == 200


def _ws(srv, *, origin=None, token=True):
    from websockets.sync.client import connect
    q = f"?token={srv.token}" if token else ""
    return connect(srv.url.replace("http", "ws") + "ws" + q, open_timeout=30,
                   origin=origin)


def test_websocket_with_a_foreign_origin_or_no_token_is_refused(server):
    from websockets.exceptions import InvalidStatus
    for kw in ({"origin": "http://evil.example"}, {"token": False},
               {"origin": "http://evil.example", "token": False}):
        with pytest.raises(InvalidStatus) as exc:
            with _ws(server, **kw):
                pass
        assert exc.value.response.status_code == 403
    with _ws(server, origin=server.url.rstrip("/")) as ws:  # its own page: accepted
        ws.send("not json")
        assert "bad message" in json.loads(ws.recv(timeout=30))["message"]


def test_an_unbounded_render_is_refused_before_any_pass(server):
    st = _state(server)
    st["render"]["step"] = 1e-9
    with _ws(server) as ws:
        ws.send(json.dumps({"type": "render", "id": 5, "state": st, "interactive": False}))
        m = json.loads(ws.recv(timeout=60))
    assert m["type"] == "error" and m["id"] == 5
    for words in ("render.step 1e-09", "image.width", "render.max_samples", "expected"):
        assert words in m["message"]


def test_sigterm_stops_the_server_while_it_renders(datadir, tmp_path):
    """A long final render is under way; SIGTERM ends the process promptly (it used to
    wait for the render and for open connections: 20 s and more)."""
    from websockets.sync.client import connect
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen([sys.executable, "-m", "volpipe.cli", "explore", str(datadir),
                             "--port", "0"], stderr=subprocess.PIPE, text=True, env=env)
    try:
        url = None
        for line in proc.stderr:
            if "?token=" in line:
                url = line.strip()
                break
        assert url and url.startswith("http://127.0.0.1:"), url
        base, token = url.split("?token=")
        req = urllib.request.Request(base + "api/info", headers={"Authorization": f"token {token}"})
        st = json.loads(urllib.request.urlopen(req, timeout=60).read())["state"]
        st["image"].update(width=1536, height=1536)
        st["render"]["step"] = 0.02
        with connect(base.replace("http", "ws") + f"ws?token={token}", open_timeout=30) as ws:
            ws.send(json.dumps({"type": "render", "id": 1, "state": st, "interactive": False}))
            m = json.loads(ws.recv(timeout=300))  # the refine pass came: the final one runs
            assert m["type"] == "frame" and m["stage"] == "refine", m
            time.sleep(0.5)
            t0 = time.monotonic()
            proc.send_signal(signal.SIGTERM)
            rc = proc.wait(timeout=15)
            took = time.monotonic() - t0
        assert rc in (0, -signal.SIGTERM), rc
        rest = proc.stderr.read()
        assert "Traceback" not in rest
        print(f"SIGTERM to exit: {took:.2f} s")
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
