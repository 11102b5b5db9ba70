"""A bare TCP connect-and-close to the server is one DEBUG line, not websockets' 25-line traceback."""

from __future__ import annotations

import logging
import socket
import time

import pytest

from app.quiet_logs import WEBSOCKETS_LOGGER, FailedHandshakeFilter, quiet_failed_handshakes


def _connect_and_close(port: int) -> None:
    socket.create_connection(("127.0.0.1", port), timeout=5).close()


def _wait_for(caplog: pytest.LogCaptureFixture, what: str, seconds: float = 10.0) -> list[logging.LogRecord]:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        found = [r for r in caplog.records if what in r.getMessage()]
        if found:
            return found
        time.sleep(0.05)
    return []


def test_a_failed_handshake_is_one_debug_line_and_other_records_pass(server, caplog) -> None:
    caplog.set_level(logging.DEBUG)
    quiet_failed_handshakes()
    quiet_failed_handshakes()  # installed once
    ours = [f for f in logging.getLogger(WEBSOCKETS_LOGGER).filters if isinstance(f, FailedHandshakeFilter)]
    assert len(ours) == 1
    _connect_and_close(server.get_port())
    (line,) = _wait_for(caplog, "closed before its WebSocket handshake")
    assert line.levelno == logging.DEBUG and line.exc_info is None
    assert "connection closed while reading HTTP request line" in line.getMessage()
    assert not [r for r in caplog.records if r.name == WEBSOCKETS_LOGGER and r.levelno >= logging.ERROR]
    logging.getLogger(WEBSOCKETS_LOGGER).warning("something else")  # only the handshake's record is filtered
    loud = [r.getMessage() for r in caplog.records if r.name == WEBSOCKETS_LOGGER and r.levelno >= logging.WARNING]
    assert loud == ["something else"]


def test_without_the_filter_websockets_logs_a_traceback(server, caplog) -> None:
    """The filter is what quiets it: websockets on its own logs the error with its exception. (viser adds a
    filter of its own too, but only once a first HTTP request has been served: a connect-and-close before
    any page load is logged in full. Both are taken off here, and put back.)"""
    logger = logging.getLogger(WEBSOCKETS_LOGGER)
    kept = list(logger.filters)
    for f in kept:
        logger.removeFilter(f)
    try:
        caplog.set_level(logging.DEBUG)
        _connect_and_close(server.get_port())
        (record,) = _wait_for(caplog, "opening handshake failed")
        assert record.levelno == logging.ERROR and record.exc_info is not None
    finally:
        for f in kept:
            logger.addFilter(f)
