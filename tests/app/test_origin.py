"""Finding 2: only the app's own page may use it (cross-site WebSocket hijacking, DNS rebinding).

Checked at the HTTP level with raw requests: a WebSocket handshake from a foreign Origin, or any
request naming a foreign Host, gets 403 and a log line; the app's own origin gets 101.
"""

from __future__ import annotations

import base64
import logging
import os
import socket

import pytest

from labyrinth_core.errors import LabyrinthError


def request(
    port: int, host: str | None, origin: str | None = None, websocket: bool = True, extra: tuple[str, ...] = ()
) -> tuple[int, bytes]:
    """Send one raw HTTP request to 127.0.0.1:`port`; the status code and the head of the answer."""
    lines = ["GET / HTTP/1.1", *([f"Host: {host}"] if host is not None else []), *extra]
    if websocket:
        key = base64.b64encode(os.urandom(16)).decode()
        lines += [
            "Upgrade: websocket",
            "Connection: Upgrade",
            f"Sec-WebSocket-Key: {key}",
            "Sec-WebSocket-Version: 13",
            "Sec-WebSocket-Protocol: viser-v1.1.1",
        ]
    if origin is not None:
        lines.append(f"Origin: {origin}")
    with socket.create_connection(("127.0.0.1", port), timeout=10) as sock:
        sock.sendall(("\r\n".join(lines) + "\r\n\r\n").encode())
        answer = b""
        while b"\r\n\r\n" not in answer:
            chunk = sock.recv(4096)
            if not chunk:
                break
            answer += chunk
    status = int(answer.split(b" ", 2)[1])
    return status, answer


@pytest.fixture
def app(make_app):
    return make_app()


def test_a_handshake_from_a_foreign_origin_is_refused_with_403_and_a_log_line(app, caplog):
    own = f"127.0.0.1:{app.port}"
    with caplog.at_level(logging.WARNING, logger="app.origin"):
        status, answer = request(app.port, own, origin="http://evil.example")
    assert status == 403, answer
    assert any("evil.example" in r.getMessage() and "Origin" in r.getMessage() for r in caplog.records)


@pytest.mark.parametrize("host", ["127.0.0.1", "localhost"])
def test_the_apps_own_origin_is_accepted(app, host):
    own = f"{host}:{app.port}"
    assert request(app.port, own, origin=f"http://{own}")[0] == 101
    assert request(app.port, own, origin=None)[0] == 101  # no Origin: not a browser page


@pytest.mark.parametrize("websocket", [True, False])
def test_a_foreign_host_is_refused_dns_rebinding(app, websocket):
    evil = f"evil.example:{app.port}"
    status, _ = request(app.port, evil, origin=f"http://{evil}" if websocket else None, websocket=websocket)
    assert status == 403
    assert request(app.port, f"127.0.0.1:{app.port + 1}", websocket=websocket)[0] == 403  # another port
    assert request(app.port, f"127.0.0.1:{app.port}", websocket=False)[0] == 200  # the page itself


def test_a_missing_or_repeated_host_or_origin_is_refused(app):
    own = f"127.0.0.1:{app.port}"
    assert request(app.port, None)[0] == 403
    assert request(app.port, own, extra=(f"Host: evil.example:{app.port}",))[0] == 403
    assert request(app.port, own, origin=f"http://{own}", extra=("Origin: http://evil.example",))[0] == 403


def test_allow_origin_lets_a_named_page_in(make_app):
    app = make_app(allow_origins=("https://lab.example.com",))
    own = f"127.0.0.1:{app.port}"
    assert request(app.port, own, origin="https://lab.example.com")[0] == 101
    assert request(app.port, "lab.example.com", origin="https://lab.example.com")[0] == 101  # behind a proxy
    assert request(app.port, own, origin="http://evil.example")[0] == 403


@pytest.mark.parametrize("url", ["evil.example", "ftp://x.example", "http://x.example/path", "http://x.example:99999"])
def test_allow_origin_takes_only_origins(url):
    from app.origin import normalise_origin

    with pytest.raises(LabyrinthError, match="--allow-origin"):
        normalise_origin(url)
    assert normalise_origin("HTTP://Lab.Example.com:8080/") == "http://lab.example.com:8080"
