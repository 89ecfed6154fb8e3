"""HTTP helpers for the explorer tests: JSON requests carrying the session token."""
from __future__ import annotations

import json
import urllib.error
import urllib.request


def _send(req):
    try:
        with urllib.request.urlopen(req, timeout=60) as r:
            return r.status, json.loads(r.read())
    except urllib.error.HTTPError as e:
        return e.code, json.loads(e.read())


def get(srv, path):
    """(status, JSON body) of ``GET path`` on the running ``ExplorerServer`` ``srv``."""
    return _send(urllib.request.Request(srv.url + path.lstrip("/"),
                                        headers={"Authorization": f"token {srv.token}"}))


def post(srv, path, body):
    """(status, JSON body) of ``POST path`` with the JSON ``body``."""
    return _send(urllib.request.Request(srv.url + path.lstrip("/"), data=json.dumps(body).encode(),
                                        headers={"Content-Type": "application/json",
                                                 "Authorization": f"token {srv.token}"}))
