"""The service's one ASGI middleware: load shedding, the body-size limit, request logs and metrics.

Pure ASGI rather than Starlette's ``BaseHTTPMiddleware``: it costs a few microseconds a request and
does not wrap the response stream. In order, for each HTTP request:

0. the body is read whole first, within ``body_timeout`` seconds (else ``408 request_timeout``),
   and only then does the request count as in flight;
1. more than ``max_in_flight`` requests in this process: ``503 overloaded`` at once for a ``/v1``
   route (health, readiness and metrics always answer, so a busy server is not taken for a dead one);
2. a ``/v1`` body declared as anything but JSON (``text/plain``, a form): ``415
   unsupported_media_type`` naming the type (or saying there is none; a request without a body
   needs none);
3. a declared ``Content-Length`` beyond ``max_body_bytes``: ``413 too_large`` without reading the
   body; an undeclared (chunked) body is read up to the limit and then refused the same way, or
   handed on whole — so nothing behind this ever holds more than the limit;
4. one log record per request (method, path, status, duration ms, plan compute ms), and the request
   counter by route template (never the raw path, whose values a client chooses) and status.
"""

from __future__ import annotations

import asyncio
import logging
import time
from typing import Any

import anyio
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from .core import dump_document
from .errors import Overloaded, ServiceError, SlowRequest, TooLarge, UnsupportedMediaType, error_outcome
from .metrics import Metrics

__all__ = ["ServiceMiddleware", "COMPUTE_MS_KEY"]

logger = logging.getLogger(__name__)

COMPUTE_MS_KEY = "compute_ms"
"""Key in the request's ``state`` where endpoints leave the planner's compute time for the log."""

_BODY_METHODS = frozenset({"POST", "PUT", "PATCH"})


class ServiceMiddleware:
    """See the module docstring."""

    def __init__(
        self,
        app: ASGIApp,
        *,
        max_body_bytes: int,
        max_in_flight: int,
        metrics: Metrics,
        body_timeout: float = 30.0,
    ) -> None:
        self.app = app
        self.max_body_bytes = max_body_bytes
        self.max_in_flight = max_in_flight
        self.body_timeout = body_timeout
        self.metrics = metrics
        self.in_flight = 0

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        started = time.perf_counter()
        status = 500  # what the log says if the app dies before starting a response

        async def send_and_note(message: Message) -> None:
            nonlocal status
            if message["type"] == "http.response.start":
                status = int(message["status"])
            await send(message)

        scope.setdefault("state", {})  # so an endpoint's request.state is this very dict
        try:
            # The body is read whole (within its time limit) before the request counts as in
            # flight: a client trickling its body holds a connection, never a planning slot.
            try:
                # asyncio's own timeout costs 12 µs a request where anyio's fail_after costs 45
                if _on_asyncio():
                    async with asyncio.timeout(self.body_timeout):
                        body_receive = await self._limited(scope, receive, send_and_note)
                else:
                    with anyio.fail_after(self.body_timeout):
                        body_receive = await self._limited(scope, receive, send_and_note)
            except TimeoutError:
                slow = SlowRequest(f"the request's body did not arrive within {self.body_timeout:g} s")
                await _reply(send_and_note, slow)
                return
            if body_receive is None:
                return
            self.in_flight += 1
            self.metrics.in_flight.inc()
            try:
                if self.in_flight > self.max_in_flight and scope["path"].startswith("/v1/"):
                    await _reply(send_and_note, Overloaded("the server is busy; retry shortly"), retry=True)
                else:
                    await self.app(scope, body_receive, send_and_note)
            finally:
                self.in_flight -= 1
                self.metrics.in_flight.dec()
        finally:
            self._record(scope, status, time.perf_counter() - started)

    async def _limited(self, scope: Scope, receive: Receive, send: Send) -> Receive | None:
        """A ``receive`` that replays the whole body, or ``None`` after refusing it with 413."""
        if scope["method"] not in _BODY_METHODS:
            return receive
        declared = _content_length(scope)
        refusal = _not_json(scope, declared)
        if refusal is not None:
            await _reply(send, refusal)
            return None
        if declared is not None and declared > self.max_body_bytes:
            await _reply(send, self._too_large(declared))
            return None
        chunks: list[bytes] = []
        size = 0
        while True:
            message = await receive()
            if message["type"] != "http.request":  # the client went away: let the app see that
                return _replay([message], receive)
            chunk = message.get("body", b"")
            size += len(chunk)
            if size > self.max_body_bytes:
                await _reply(send, self._too_large(None))
                return None
            chunks.append(chunk)
            if not message.get("more_body", False):
                break
        body = b"".join(chunks)
        return _replay([{"type": "http.request", "body": body, "more_body": False}], receive)

    def _too_large(self, size: int | None) -> TooLarge:
        what = f"{size} bytes" if size is not None else "more bytes"
        return TooLarge(f"the body has {what}; this server accepts at most {self.max_body_bytes}")

    def _record(self, scope: Scope, status: int, seconds: float) -> None:
        route = scope.get("route")
        endpoint = getattr(route, "path", None) or "unmatched"
        self.metrics.http_request(endpoint, status, seconds)
        if not logger.isEnabledFor(logging.INFO):  # the record's fields cost more than the check
            return
        state: dict[str, Any] = scope.get("state") or {}
        compute_ms = state.get(COMPUTE_MS_KEY)
        duration_ms = seconds * 1000.0
        plan = f" (plan {compute_ms:.2f} ms)" if isinstance(compute_ms, float) else ""
        logger.info(
            "%s %s %d %.2f ms%s",
            scope["method"],
            scope["path"],
            status,
            duration_ms,
            plan,
            extra={
                "method": scope["method"],
                "path": scope["path"],
                "status": status,
                "duration_ms": round(duration_ms, 3),
                "compute_ms": compute_ms,
            },
        )


def _on_asyncio() -> bool:
    """Whether the running event loop is asyncio's (uvicorn's always is; a test may run trio)."""
    try:
        asyncio.get_running_loop()
    except RuntimeError:
        return False
    return True


def _media_type(scope: Scope) -> str | None:
    """The request's declared media type (lower case, no parameters), or ``None`` without one."""
    for name, value in scope["headers"]:
        if name == b"content-type":
            return str(value.decode("latin-1")).partition(";")[0].strip().lower()
    return None


def _not_json(scope: Scope, declared: int | None) -> UnsupportedMediaType | None:
    """The refusal of a ``/v1`` body that is not declared as JSON, or ``None`` for one that is.

    A request without a body needs no ``Content-Type`` (the app says the body is missing).
    """
    if not scope["path"].startswith("/v1/"):
        return None
    media_type = _media_type(scope)
    if media_type is None:
        if declared == 0 or (declared is None and not _chunked(scope)):
            return None
        return UnsupportedMediaType(
            "the body has no Content-Type; this endpoint takes application/json "
            "(send 'Content-Type: application/json')"
        )
    if media_type == "application/json" or media_type.endswith("+json"):
        return None
    return UnsupportedMediaType(
        f"the body is declared as {media_type!r}; this endpoint takes application/json "
        "(send 'Content-Type: application/json')"
    )


def _chunked(scope: Scope) -> bool:
    return any(name == b"transfer-encoding" for name, _ in scope["headers"])


def _content_length(scope: Scope) -> int | None:
    for name, value in scope["headers"]:
        if name == b"content-length":
            try:
                return int(value)
            except ValueError:
                return None
    return None


def _replay(messages: list[Message], receive: Receive) -> Receive:
    """``receive`` that gives ``messages`` first, then defers to the real one (for disconnects)."""
    pending = list(messages)

    async def replay() -> Message:
        if pending:
            return pending.pop(0)
        return await receive()

    return replay


async def _reply(send: Send, exc: ServiceError, *, retry: bool = False) -> None:
    status, document = error_outcome(exc)
    body = dump_document(document)
    headers = [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode())]
    if retry:
        headers.append((b"retry-after", b"1"))
    else:  # the unread rest of the body makes the connection useless
        headers.append((b"connection", b"close"))
    await send({"type": "http.response.start", "status": status, "headers": headers})
    await send({"type": "http.response.body", "body": body})
