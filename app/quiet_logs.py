"""One line, not a traceback, for a connection that closes before its WebSocket handshake.

websockets logs every failed opening handshake at ERROR with the whole exception chain (25 lines):
a port scanner, a health check's bare TCP connect, or a browser tab closed while loading each
fill the server's log with tracebacks that say nothing about the app. The filter turns each into
one DEBUG line of this module's logger, naming the reason (run with debug logging to see them).
"""

from __future__ import annotations

import logging

from labyrinth_core.errors import one_line

log = logging.getLogger(__name__)
WEBSOCKETS_LOGGER = "websockets.server"  # the logger websockets' server connections log to
_MESSAGE = "opening handshake failed"


class FailedHandshakeFilter(logging.Filter):
    """Drops websockets' "opening handshake failed" records and logs one DEBUG line instead."""

    def filter(self, record: logging.LogRecord) -> bool:
        if record.getMessage() != _MESSAGE:
            return True
        error = record.exc_info[1] if record.exc_info else None
        cause = error.__cause__ if error is not None and error.__cause__ is not None else error
        log.debug("a connection closed before its WebSocket handshake: %s", one_line(cause) if cause else "no reason")
        return False


def quiet_failed_handshakes() -> None:
    """Install the filter on websockets' server logger (once; later calls change nothing)."""
    logger = logging.getLogger(WEBSOCKETS_LOGGER)
    if not any(isinstance(f, FailedHandshakeFilter) for f in logger.filters):
        logger.addFilter(FailedHandshakeFilter())
