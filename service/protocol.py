"""uvicorn's httptools protocol with limits for slow and oversized request heads.

uvicorn bounds the idle time between two requests of a connection (``timeout_keep_alive``) but not
the time a client takes to send a request's head, nor its size (``h11_max_incomplete_event_size``
only applies to the slower h11 parser). A client that trickles its head, or sends 20 MB of
headers, would hold a connection (and the memory) for as long as it likes. This protocol adds both:

* the head (request line and headers) must be complete within ``header_timeout`` seconds of its
  first byte — or of the connection's opening, so a connection that never says anything is closed
  too; otherwise ``408`` and the connection is closed;
* the head may be at most ``max_header_bytes``; beyond, ``431`` and the connection is closed. The
  bytes are counted as they arrive, so no more than one read beyond the limit is ever buffered.

The body's own read timeout is the middleware's (:mod:`service.middleware`), where the request is
known. ``detour serve`` passes this class as uvicorn's ``http`` protocol; the limits come from the
settings (``DETOUR_HEADER_TIMEOUT_S``, ``DETOUR_MAX_HEADER_BYTES``) of each worker process.
"""

from __future__ import annotations

import asyncio
from typing import Any

from uvicorn.protocols.http.httptools_impl import HttpToolsProtocol

from .core import dump_document
from .errors import HeadTooLarge, ServiceError, SlowRequest, error_outcome
from .settings import get_settings

__all__ = ["GuardedHttpToolsProtocol"]


class GuardedHttpToolsProtocol(HttpToolsProtocol):
    """See the module docstring."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        settings = get_settings()
        self.header_timeout = settings.header_timeout_s
        self.max_header_bytes = settings.max_header_bytes
        self._in_head = True  # between requests, and until a request's headers are complete
        self._head_bytes = 0
        self._head_timer: asyncio.TimerHandle | None = None

    def connection_made(self, transport: asyncio.Transport) -> None:  # type: ignore[override]
        super().connection_made(transport)
        self._start_head_timer()

    def connection_lost(self, exc: Exception | None) -> None:
        self._cancel_head_timer()
        super().connection_lost(exc)

    def data_received(self, data: bytes) -> None:
        if self._in_head:
            if self._head_timer is None:
                self._start_head_timer()
            self._head_bytes += len(data)
        super().data_received(data)
        if self._in_head and self._head_bytes > self.max_header_bytes and not self.transport.is_closing():
            self._refuse(
                431,
                HeadTooLarge(
                    f"the request line and headers exceed {self.max_header_bytes} bytes, this server's limit"
                ),
            )

    def on_headers_complete(self) -> None:
        self._in_head = False
        self._cancel_head_timer()
        super().on_headers_complete()

    def on_message_complete(self) -> None:
        super().on_message_complete()
        self._in_head, self._head_bytes = True, 0  # the next request's head; its timer starts with it

    def _start_head_timer(self) -> None:
        self._cancel_head_timer()
        self._head_timer = self.loop.call_later(self.header_timeout, self._head_too_slow)

    def _cancel_head_timer(self) -> None:
        if self._head_timer is not None:
            self._head_timer.cancel()
            self._head_timer = None

    def _head_too_slow(self) -> None:
        self._head_timer = None
        if self._in_head and not self.transport.is_closing():
            if self._head_bytes == 0 and self.cycle is not None:
                return  # between requests: uvicorn's keep-alive timeout decides
            self._refuse(
                408,
                SlowRequest(f"the request's headers did not arrive within {self.header_timeout:g} s"),
            )

    def _refuse(self, status: int, exc: ServiceError) -> None:
        """Answer ``status`` with the error document and close the connection."""
        _, document = error_outcome(exc)
        body = dump_document(document)
        reason = {408: b"Request Timeout", 431: b"Request Header Fields Too Large"}[status]
        head = (
            b"HTTP/1.1 %d %s\r\ncontent-type: application/json\r\ncontent-length: %d\r\n"
            b"connection: close\r\n\r\n" % (status, reason, len(body))
        )
        self.transport.write(head + body)
        self.transport.close()
