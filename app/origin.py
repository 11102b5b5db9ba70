"""Only the app's own page may talk to the app: every request's Host and Origin are checked first.

Without this, any web page the user visits could open a WebSocket to 127.0.0.1:8080 (browsers
let pages do so across origins) and drive the app, and a page on a name that the attacker
re-points at 127.0.0.1 (DNS rebinding) could even read it. So every HTTP request and WebSocket
handshake must carry a Host naming the address served, and an Origin, when there is one
(browsers always send it on handshakes), equal to the page's own `http://<Host>`, or one given
with `labyrinth serve --allow-origin`. Anything else gets HTTP 403 and a log line.

viser 1.1.1 has no hook for this: it starts websockets' `serve()` in its own thread, with its own
`process_request` (the static files) and no `origins=`. `install()` therefore wraps websockets'
`serve` so that every server started afterwards runs `OriginGuard` before viser's handler; the
guard finds the port from the connection, so it needs nothing from viser. Deliberate exceptions
are kept per port (`allow_origins`), because the port is only known once the server runs.
"""

from __future__ import annotations

import http
import ipaddress
import logging
import socket
import threading
from collections.abc import Callable, Iterable
from typing import Any
from urllib.parse import urlsplit

import websockets.asyncio.server as ws_server

from labyrinth_core.errors import LabyrinthError

log = logging.getLogger(__name__)
LOOPBACK_NAMES = frozenset({"localhost", "127.0.0.1", "::1"})
WILDCARD_HOSTS = frozenset({"", "0.0.0.0", "::"})

_allowed: dict[int, frozenset[str]] = {}  # port -> extra origins accepted there (`--allow-origin`)
_lock = threading.Lock()


def normalise_origin(url: str) -> str:
    """'http://host:port' (lower case, no path) for an --allow-origin URL; LabyrinthError if it is not one."""
    parts = urlsplit(url.strip())
    try:
        port = parts.port
    except ValueError:
        port = -1
    if (
        parts.scheme not in ("http", "https")
        or not parts.hostname
        or port == -1
        or parts.path not in ("", "/")
        or parts.query
        or parts.fragment
        or parts.username
        or parts.password
    ):
        raise LabyrinthError(f"--allow-origin {url!r}: give an origin such as http://host:8080 (scheme, host, port)")
    return f"{parts.scheme}://{parts.netloc.lower()}"


def allow_origins(port: int, origins: Iterable[str]) -> None:
    """Accept these (normalised) origins, and their host names as Host, on `port` too."""
    with _lock:
        _allowed[port] = frozenset(origins)


def forget_port(port: int) -> None:
    with _lock:
        _allowed.pop(port, None)


def _split_host(value: str) -> tuple[str, int | None] | None:
    """('127.0.0.1', 8080) for a Host header '127.0.0.1:8080' ('[::1]:80' too); None if malformed."""
    parts = urlsplit(f"//{value}")
    try:
        return (parts.hostname or "", parts.port)
    except ValueError:
        return None


def _is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


class OriginGuard:
    """Decides whether one request may reach viser (see the module's docstring)."""

    def __init__(self, served_host: str | None) -> None:
        self.served_host = (served_host or "").strip("[]").lower()

    def _host_names(self, local_address: str) -> set[str]:
        """The names a Host header may give with the served port: the address served, loopback
        names when that is loopback, this machine's address and name when serving on every address."""
        names = {self.served_host} - WILDCARD_HOSTS
        if self.served_host in WILDCARD_HOSTS or _is_loopback(self.served_host):
            names |= LOOPBACK_NAMES
        if self.served_host in WILDCARD_HOSTS:
            names |= {local_address.lower(), socket.gethostname().lower()}
        return names

    def refusal(self, headers: Any, local: tuple) -> str | None:
        """Why a request with these headers (websockets' `Headers`), arriving at `local` (address,
        port, ...), is refused; None if it is not."""
        port = local[1]
        with _lock:
            allowed = _allowed.get(port, frozenset())
        hosts, origins = headers.get_all("Host"), headers.get_all("Origin")
        if len(hosts) != 1 or len(origins) > 1:
            return f"{len(hosts)} Host and {len(origins)} Origin headers (one Host, at most one Origin)"
        host_header = hosts[0].lower()
        host = _split_host(host_header)
        ours = host is not None and host[0] in self._host_names(str(local[0])) and (host[1] or 80) == port
        # An allowed origin's own host and port may be the Host too (a proxy that keeps the name it was asked for).
        if not ours and host_header not in {urlsplit(o).netloc for o in allowed}:
            return f"Host {host_header!r} does not name this server"
        if origins and origins[0].lower() not in {f"http://{host_header}", *allowed}:
            return f"Origin {origins[0]!r} is not this server's page"
        return None

    def wrap(self, process_request: Callable | None) -> Callable:
        """`process_request` (viser's static-file handler, or None) behind the check."""

        def guarded(connection: Any, request: Any) -> Any:
            reason = self.refusal(request.headers, connection.local_address)
            if reason is not None:
                log.warning("refused %s from %s: %s", request.path, connection.remote_address[0], reason)
                return connection.respond(http.HTTPStatus.FORBIDDEN, f"Forbidden: {reason}\n")
            return process_request(connection, request) if process_request is not None else None

        return guarded


def install() -> None:
    """Guard every websockets server started from now on in this process (idempotent)."""
    with _lock:
        if getattr(ws_server.serve, "labyrinth_guarded", False):
            return
        original = ws_server.serve

        def serve(
            handler: Callable,
            host: str | None = None,
            port: int | None = None,
            *args: Any,
            process_request: Callable | None = None,
            **kwargs: Any,
        ) -> Any:
            return original(
                handler, host, port, *args, process_request=OriginGuard(host).wrap(process_request), **kwargs
            )

        serve.labyrinth_guarded = True  # type: ignore[attr-defined]
        ws_server.serve = serve  # type: ignore[assignment, misc]
