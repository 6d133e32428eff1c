"""A typed Python client of Detour's HTTP API (httpx), sync and async, answering pydantic models.

    from schemas import load_environment
    from service.http_client import HTTPClient

    with HTTPClient("http://127.0.0.1:8000") as detour:
        result = detour.plan(load_environment("examples/paper-partial.json"))
        if result.status == "ok":                    # a PlanDocument
            print(result.duration, [w.obstacle for w in result.waits])
        else:                                        # "no_path": an ErrorDocument, not an exception
            print(result.error.message)

:class:`AsyncHTTPClient` has the same methods as coroutines. A request is a
:class:`~schemas.environment.PlanRequest` (e.g. from :func:`schemas.load_environment`) or the JSON
object of one. Answers are the models of :mod:`schemas.plan` (see :mod:`service.answers`); every
error document other than ``no_path`` raises :class:`~service.answers.PlanRejected` with the
document, its ``code`` and the HTTP status. Transport failures are httpx's own exceptions.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from types import TracebackType
from typing import Any, TypeAlias

import httpx
from pydantic import ValidationError

from schemas.environment import PlanRequest, dump_request
from schemas.plan import BatchDocument, ErrorDocument, ReadyDocument

from .answers import BadAnswer, DetourError, PlanRejected, PlanResult, plan_result, raise_for_error

__all__ = ["HTTPClient", "AsyncHTTPClient", "Request", "PlanRejected", "DetourError", "BadAnswer"]

Request: TypeAlias = PlanRequest | Mapping[str, Any]
"""A planning request: the model, or its JSON object as a mapping."""

DEFAULT_TIMEOUT = 70.0
"""Seconds for one HTTP exchange: above the largest planning budget a request may ask (60 s)."""


def _body(request: Request) -> dict[str, Any]:
    return dump_request(request) if isinstance(request, PlanRequest) else dict(request)


def _headers(token: str | None) -> dict[str, str]:
    return {"Authorization": f"Bearer {token}"} if token else {}


def _json(response: httpx.Response) -> Any:
    try:
        return response.json()
    except ValueError as exc:
        raise BadAnswer(f"HTTP {response.status_code}: the body is not JSON") from exc


def _raise_for_status(response: httpx.Response) -> None:
    """An error status with an error document raises :class:`PlanRejected`; any other, BadAnswer."""
    if response.status_code == 200:
        return
    try:
        error = ErrorDocument.model_validate(_json(response))
    except ValidationError as exc:
        raise BadAnswer(f"HTTP {response.status_code} without an error document") from exc
    raise PlanRejected(error, response.status_code)


def _plan(response: httpx.Response) -> PlanResult:
    _raise_for_status(response)
    return raise_for_error(plan_result(_json(response)), response.status_code)


def _batch(response: httpx.Response) -> list[PlanResult]:
    _raise_for_status(response)
    try:
        return list(BatchDocument.model_validate(_json(response)).results)
    except ValidationError as exc:
        raise BadAnswer("not a Detour batch document") from exc


def _svg(response: httpx.Response) -> str:
    _raise_for_status(response)
    return response.text


def _ready(response: httpx.Response) -> ReadyDocument:
    if response.status_code not in (200, 503):  # 503: not ready, with the same document
        _raise_for_status(response)
    try:
        return ReadyDocument.model_validate(_json(response))
    except ValidationError as exc:
        raise BadAnswer("not a Detour readiness document") from exc


class HTTPClient:
    """Plans over HTTP with a :class:`httpx.Client` (one connection pool; close it, or use ``with``).

    Parameters
    ----------
    base_url
        The service, e.g. ``"http://127.0.0.1:8000"``.
    token
        The server's bearer token, where it has one (``DETOUR_API_TOKEN``).
    timeout
        Seconds for one exchange (default :data:`DEFAULT_TIMEOUT`).
    client
        An httpx client to use instead (its base URL, headers and transport are yours; not closed).
    """

    def __init__(
        self,
        base_url: str = "http://127.0.0.1:8000",
        *,
        token: str | None = None,
        timeout: float = DEFAULT_TIMEOUT,
        client: httpx.Client | None = None,
    ) -> None:
        self._owns = client is None
        self.http = client or httpx.Client(base_url=base_url, headers=_headers(token), timeout=timeout)

    def plan(self, request: Request) -> PlanResult:
        """``POST /v1/plan``: a :class:`PlanDocument`, or ``no_path``; raises :class:`PlanRejected`."""
        return _plan(self.http.post("/v1/plan", json=_body(request)))

    def plan_batch(self, requests: Iterable[Request]) -> list[PlanResult]:
        """``POST /v1/plan/batch``: one result per request, in order. Items fail alone: an item's
        error document is in the list (check ``status``); only a refused batch raises."""
        return _batch(self.http.post("/v1/plan/batch", json={"requests": [_body(r) for r in requests]}))

    def plan_svg(self, request: Request) -> str:
        """``POST /v1/plan.svg``: the SVG picture of the plan (or of why there is none)."""
        return _svg(self.http.post("/v1/plan.svg", json=_body(request)))

    def ready(self) -> ReadyDocument:
        """``GET /readyz``: whether the service can plan, per component."""
        return _ready(self.http.get("/readyz"))

    def close(self) -> None:
        if self._owns:
            self.http.close()

    def __enter__(self) -> HTTPClient:
        return self

    def __exit__(
        self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()


class AsyncHTTPClient:
    """:class:`HTTPClient` for asyncio, over :class:`httpx.AsyncClient` (``async with``)."""

    def __init__(
        self,
        base_url: str = "http://127.0.0.1:8000",
        *,
        token: str | None = None,
        timeout: float = DEFAULT_TIMEOUT,
        client: httpx.AsyncClient | None = None,
    ) -> None:
        self._owns = client is None
        self.http = client or httpx.AsyncClient(base_url=base_url, headers=_headers(token), timeout=timeout)

    async def plan(self, request: Request) -> PlanResult:
        """See :meth:`HTTPClient.plan`."""
        return _plan(await self.http.post("/v1/plan", json=_body(request)))

    async def plan_batch(self, requests: Iterable[Request]) -> list[PlanResult]:
        """See :meth:`HTTPClient.plan_batch`."""
        body = {"requests": [_body(r) for r in requests]}
        return _batch(await self.http.post("/v1/plan/batch", json=body))

    async def plan_svg(self, request: Request) -> str:
        """See :meth:`HTTPClient.plan_svg`."""
        return _svg(await self.http.post("/v1/plan.svg", json=_body(request)))

    async def ready(self) -> ReadyDocument:
        """See :meth:`HTTPClient.ready`."""
        return _ready(await self.http.get("/readyz"))

    async def aclose(self) -> None:
        if self._owns:
            await self.http.aclose()

    async def __aenter__(self) -> AsyncHTTPClient:
        return self

    async def __aexit__(
        self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        await self.aclose()
