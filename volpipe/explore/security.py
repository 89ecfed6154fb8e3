"""The explorer's gate: who may talk to the server (an ASGI middleware).

The explorer reads the volumes of a data directory and writes scenes into it, so a
web page the user visits in the same browser must not be able to use it, the way
Jupyter and Bokeh refuse. Every HTTP request and WebSocket handshake is checked:

* ``Host`` must be a loopback name (``localhost``, ``127.0.0.1``, ``::1``) or the
  interface given with ``--host``; a wildcard bind (``0.0.0.0``, ``::``) accepts any
  name. This stops DNS rebinding (``evil.example`` resolving to 127.0.0.1).
* ``Origin``, when the client sends one (browsers always do on cross-site requests
  and WebSockets), must be the server's own (``http://`` + the ``Host``).
* ``/api/*`` and ``/ws`` need the per-session token printed in the URL
  (``http://127.0.0.1:8765/?token=…``), sent as ``Authorization: token …`` (the
  page's ``fetch``) or ``?token=…`` (the WebSocket, which cannot set headers);
  compared with :func:`hmac.compare_digest` (constant time). The page itself and
  its static files hold no data and need no token.
* A state change (``POST``) must say ``Content-Type: application/json``: a
  cross-site form or ``text/plain`` request (sent by browsers without a preflight)
  is refused with 415.

Refusals are HTTP 403 (415 for the content type) with ``{"error": message}``; a
refused WebSocket handshake is closed before acceptance (HTTP 403, close code 1008).
"""
from __future__ import annotations

import hmac
import json
import secrets
from urllib.parse import parse_qs

__all__ = ["Guard", "new_token", "host_name", "LOOPBACK_NAMES", "WILDCARD_HOSTS"]

LOOPBACK_NAMES = ("localhost", "127.0.0.1", "::1")
WILDCARD_HOSTS = ("0.0.0.0", "::", "")
TOKEN_PATHS = ("/api/", "/ws")
UNSAFE_METHODS = ("POST", "PUT", "PATCH", "DELETE")


def new_token() -> str:
    """A fresh session token.

    Returns
    -------
    str
        48 hex digits (192 random bits from :mod:`secrets`).
    """
    return secrets.token_hex(24)


def host_name(host: str) -> str:
    """The name part of a ``Host`` header value.

    Parameters
    ----------
    host : str
        E.g. ``"[::1]:8765"``, ``"a:80"``, ``"a"``.

    Returns
    -------
    str
        Lower case, port and IPv6 brackets removed: ``"::1"``, ``"a"``.
    """
    host = host.strip().lower()
    if host.startswith("["):
        return host[1:host.find("]")] if "]" in host else host[1:]
    return host.rsplit(":", 1)[0] if host.count(":") == 1 else host


class Guard:
    """ASGI middleware enforcing the checks of the module docstring around ``app``.

    Parameters
    ----------
    app : ASGI application
    token : str
        The session token (:func:`new_token`).
    hosts : sequence of str
        Extra host names to accept beside :data:`LOOPBACK_NAMES` (the ``--host`` given);
        a wildcard (:data:`WILDCARD_HOSTS`) accepts any.
    """

    def __init__(self, app, *, token: str, hosts=()) -> None:
        if not token:
            raise ValueError("token: expected a non-empty session token")
        self.app = app
        self.token = token.encode()
        names = [host_name(h) for h in hosts]
        self.any_host = any(h in WILDCARD_HOSTS for h in hosts)
        self.hosts = frozenset(LOOPBACK_NAMES) | frozenset(names)

    def refusal(self, scope) -> tuple[int, str] | None:
        """Whether a request must be refused, by the checks of the module docstring.

        Parameters
        ----------
        scope : dict
            The ASGI connection scope (type, method, path, headers, query string).

        Returns
        -------
        (int, str) or None
            ``(HTTP status, reason)`` for a refused request, else None.
        """
        headers = {}
        for k, v in scope.get("headers", ()):
            headers.setdefault(k.decode("latin-1").lower(), v.decode("latin-1"))
        host = headers.get("host")
        if host is None:
            return 403, "no Host header; expected the server's own host name"
        if not self.any_host and host_name(host) not in self.hosts:
            return 403, (f"Host {host!r} is not this server's; expected one of "
                         f"{sorted(self.hosts)} (start volpipe explore with --host to serve "
                         "another name)")
        origin = headers.get("origin")
        if origin is not None and origin.lower() != f"http://{host.lower()}":
            return 403, (f"Origin {origin!r} is not this server's; expected http://{host} "
                         "(cross-site requests are refused)")
        path = scope.get("path", "")
        if not any(path == p.rstrip("/") or path.startswith(p) for p in TOKEN_PATHS):
            return None
        given = ""
        auth = headers.get("authorization", "")
        if auth[:6].lower() == "token ":
            given = auth[6:].strip()
        else:
            q = parse_qs(scope.get("query_string", b"").decode("latin-1"))
            given = (q.get("token") or [""])[0]
        if not hmac.compare_digest(given.encode("utf-8", "surrogateescape"), self.token):
            return 403, ("missing or wrong session token; expected the token=… of the URL "
                         "volpipe explore printed")
        if scope["type"] == "http" and scope.get("method") in UNSAFE_METHODS:
            ctype = headers.get("content-type", "").split(";")[0].strip().lower()
            if ctype != "application/json":
                return 415, (f"Content-Type {ctype or '(none)'!r} refused for a state change; "
                             "expected application/json")
        return None

    async def __call__(self, scope, receive, send) -> None:
        if scope["type"] not in ("http", "websocket"):
            return await self.app(scope, receive, send)
        refused = self.refusal(scope)
        if refused is None:
            return await self.app(scope, receive, send)
        status, reason = refused
        if scope["type"] == "websocket":
            msg = await receive()  # websocket.connect
            if msg["type"] == "websocket.connect":
                await send({"type": "websocket.close", "code": 1008, "reason": reason[:120]})
            return
        body = json.dumps({"error": reason}).encode()
        await send({"type": "http.response.start", "status": status,
                    "headers": [(b"content-type", b"application/json"),
                                (b"content-length", str(len(body)).encode())]})
        await send({"type": "http.response.body", "body": body})
