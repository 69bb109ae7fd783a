"""The HTTP server's guards against slow and numerous clients, and a log that cannot flood.

uvicorn reads a request for as long as its client takes: a client that sends half a header line,
or 10 of the 1000 bytes it declared, holds a connection and a file descriptor forever, and a few
hundred of them exhaust the process's descriptors, which the campaigns' own files need. So:

- a request must arrive whole within ``read_timeout`` seconds of the connection (or of the
  previous response), else the connection is closed;
- at most ``max_connections`` connections are kept at once, never more than the descriptor limit
  less ``RESERVED`` for the campaigns' files, the database and dask; over the cap, the connection
  that has waited longest for its request is closed to make room (a slow client loses its place
  to a new one), or the new one when every connection is busy answering;
- a log record repeated within ``RateLimited.every`` seconds (a failing ``accept`` says "Too many
  open files" thousands of times a second) is written once, then counted.
"""

from __future__ import annotations

import logging
import resource
import time
from typing import Any

import h11
from uvicorn.protocols.http.h11_impl import H11Protocol

RESERVED = 128          # descriptors kept for everything but the HTTP connections


def connection_cap(wanted: int) -> int:
    """``wanted``, lowered below the soft descriptor limit less ``RESERVED`` (16 at least)."""
    soft, _ = resource.getrlimit(resource.RLIMIT_NOFILE)
    if soft == resource.RLIM_INFINITY:
        return wanted
    return max(16, min(wanted, soft - RESERVED))


class Guarded(H11Protocol):
    """uvicorn's h11 protocol with a deadline on reading each request and a connection cap."""

    read_timeout = 10.0
    max_connections = 512

    def connection_made(self, transport: Any) -> None:    # type: ignore[override]
        super().connection_made(transport)
        self._deadline = None
        self._waiting_since = time.monotonic()
        if len(self.connections) > self.max_connections:
            waiting = [c for c in self.connections if isinstance(c, Guarded) and c is not self and c._reading()]
            if not waiting:
                transport.close()         # freed at once: the descriptor is what the cap protects
                return
            min(waiting, key=lambda c: c._waiting_since).transport.close()
        self._arm()

    def _reading(self) -> bool:
        """Still waiting for the client's request (its headers, or the body it declared)."""
        return self.conn.their_state in (h11.IDLE, h11.SEND_BODY) and not self.transport.is_closing()

    def _arm(self) -> None:
        if getattr(self, "_deadline", None) is not None:
            self._deadline.cancel()
        self._waiting_since = time.monotonic()
        self._deadline = self.loop.call_later(self.read_timeout, self._expired)

    def _expired(self) -> None:
        if self._reading():
            self.logger.info("closed a connection whose request did not arrive within %.3g s", self.read_timeout)
            self.transport.close()

    def on_response_complete(self) -> None:
        super().on_response_complete()
        if not self.transport.is_closing():
            self._arm()                   # the next request on this connection has its own deadline

    def connection_lost(self, exc: Exception | None) -> None:
        if getattr(self, "_deadline", None) is not None:
            self._deadline.cancel()
        super().connection_lost(exc)


def protocol(read_timeout: float, max_connections: int) -> type[Guarded]:
    """The protocol class for ``uvicorn.run(http=...)`` with these limits."""
    return type("GuardedH11", (Guarded,), {"read_timeout": read_timeout,
                                           "max_connections": connection_cap(max_connections)})


class RateLimited(logging.Filter):
    """Lets a record through once per ``every`` seconds per (logger, message template); the
    next one let through says how many were held back."""

    def __init__(self, every: float = 10.0):
        super().__init__()
        self.every = every
        self._seen: dict[tuple[str, Any], tuple[float, int]] = {}

    def filter(self, record: logging.LogRecord) -> bool:
        key = (record.name, record.msg if isinstance(record.msg, str) else type(record.msg))
        now = time.monotonic()
        last, held = self._seen.get(key, (float("-inf"), 0))
        if now - last < self.every:
            self._seen[key] = (last, held + 1)
            return False
        if held:
            record.msg = f"{record.msg} ({held} more like it in the last {self.every:g} s)"
        self._seen[key] = (now, 0)
        if len(self._seen) > 10_000:          # bounded whatever varies in the messages
            self._seen.clear()
        return True


def rate_limit_logs(every: float = 10.0) -> None:
    """Rate-limit the server's and the event loop's records, and the service's own."""
    limiter = RateLimited(every)
    for name in ("uvicorn", "uvicorn.error", "uvicorn.access", "asyncio", "jettison", "distributed"):
        logging.getLogger(name).addFilter(limiter)
    for handler in logging.getLogger().handlers:
        handler.addFilter(limiter)
