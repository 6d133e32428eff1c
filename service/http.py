"""The HTTP transport: FastAPI routes over :mod:`service.core`.

``POST /v1/plan`` and ``POST /v1/plan/batch`` (bearer token when configured), ``GET /healthz``,
``/readyz`` and ``/metrics`` (always open). Planning runs in the thread pool (``planning_threads``
per process, see :mod:`service.app`), so a long plan never blocks the event loop and one slow plan
does not stall the fast ones: ``/v1/plan`` reads and validates its raw body itself (as Zenoh does)
and hands the plan to the pool — unless it is small (:func:`service.core.plans_inline`: a few
milliseconds at most), which it plans at once, the thread hop costing more than the plan; the
batch is a plain ``def`` FastAPI runs in the pool.

Endpoints return a ready :class:`~starlette.responses.Response` with the document serialised once
by :func:`service.core.dump_document`; ``response_model``/``responses`` are there for OpenAPI, not
to validate each response again (the test suite and the fuzzer check the documents against them).
"""

# No ``from __future__ import annotations`` here: FastAPI reads the endpoints' annotations at run
# time.
import functools
import hmac
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import anyio.to_thread
from fastapi import APIRouter, Depends, Request, Response
from fastapi.openapi.models import Example
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer
from starlette.requests import HTTPConnection
from starlette.routing import BaseRoute, Route
from starlette.types import Receive, Scope, Send

from schemas.environment import BatchRequest
from schemas.plan import BatchDocument, HealthDocument, PlanResponse, ReadyDocument

from . import core
from .errors import Unauthorized, error_responses
from .metrics import CONTENT_TYPE, Metrics
from .settings import Settings

if TYPE_CHECKING:
    from .zenoh_adapter import ZenohAdapter

__all__ = [
    "ServiceState",
    "Readiness",
    "build_router",
    "direct_routes",
    "document_response",
    "request_body",
    "service_state",
]


@dataclass
class Readiness:
    """Per component, ``"ok"`` or why not; ready when every check is ok (and there is one)."""

    checks: dict[str, str] = field(default_factory=lambda: {"planner": "starting"})

    @property
    def ready(self) -> bool:
        return bool(self.checks) and all(v == "ok" for v in self.checks.values())


@dataclass
class ServiceState:
    """What the routes need of their app, kept on ``app.state.detour``."""

    settings: Settings
    metrics: Metrics
    readiness: Readiness = field(default_factory=Readiness)
    zenoh: "ZenohAdapter | None" = None  # the Zenoh replica, when enabled and started
    freeze_heap: bool = False  # gc.freeze() once started (service.app.serve_app)


def service_state(request: Request) -> ServiceState:
    state: ServiceState = request.app.state.detour
    return state


def document_response(
    status: int, document: dict[str, Any], headers: Mapping[str, str] | None = None
) -> Response:
    """A JSON response of a document, serialised once by pydantic-core."""
    return Response(core.dump_document(document), status, headers, media_type="application/json")


class _BearerToken(HTTPBearer):
    """The ``/v1`` routes' guard: refuse a request without the configured bearer token (compared in
    constant time); without a configured token, let every request through.

    One dependency that *is* the security scheme (FastAPI documents it in OpenAPI as the plain
    ``HTTPBearer`` it replaces), rather than a function depending on an ``HTTPBearer``: FastAPI
    solves dependencies on every request, and the second level cost about 0.04 ms of the 0.4 ms the
    framework takes per ``POST /v1/plan`` in process.
    """

    async def __call__(self, request: HTTPConnection) -> HTTPAuthorizationCredentials | None:
        token = request.app.state.detour.settings.api_token
        if token is None:
            return None
        credentials = await super().__call__(request)  # None when missing or not "Bearer ..."
        given = credentials.credentials if credentials is not None else ""
        if not hmac.compare_digest(given.encode(), token.get_secret_value().encode()):
            raise Unauthorized("this server needs 'Authorization: Bearer <token>'")
        return credentials


require_token = _BearerToken(
    scheme_name="HTTPBearer",
    auto_error=False,
    description="the server's DETOUR_API_TOKEN, where it has one",
)
"""The dependency of every ``/v1`` router (see :class:`_BearerToken`)."""


async def plan_endpoint(request: Request) -> Response:
    """``POST /v1/plan``, served by :func:`direct_routes` and documented by the FastAPI route."""
    # The raw body, not a FastAPI body parameter: the core parses and validates it in one step
    # in Rust (the path Zenoh takes too), where FastAPI would parse it with the standard
    # library's json and validate the Python objects after, at three times the cost; FastAPI
    # reads and validates bodies on the event loop too. The body is already read whole
    # (ServiceMiddleware), so awaiting it here does not wait on a client.
    state = service_state(request)
    settings = state.settings
    # A small plan is planned here, on the event loop: cheaper than the hop to a thread.
    got = core.plan_here_or_read(await request.body(), settings=settings, observer=state.metrics)
    if isinstance(got, core.Outcome):
        outcome = got
    else:
        outcome = await anyio.to_thread.run_sync(
            functools.partial(core.handle_plan, got, settings=settings, observer=state.metrics)
        )
    compute = outcome.document.get("compute_ms")
    if compute is not None:
        request.state.compute_ms = compute  # for the request log (COMPUTE_MS_KEY)
    return document_response(*outcome)


class _DirectRoute(Route):
    """A Starlette route that names itself in the scope, as FastAPI's do for theirs (the request
    log and the metrics label a request by its route's template)."""

    async def handle(self, scope: Scope, receive: Receive, send: Send) -> None:
        scope["route"] = self
        await super().handle(scope, receive, send)


async def _plan_direct(request: Request) -> Response:
    await require_token(request)  # the guard every /v1 router depends on
    return await plan_endpoint(request)


def direct_routes() -> list[BaseRoute]:
    """The hot path as plain Starlette routes, for :func:`service.app.create_app` to put ahead of
    FastAPI's: ``POST /v1/plan``.

    FastAPI reaches an endpoint through its included routers and its request handling (dependency
    solving, two exit stacks): 0.09-0.10 ms of a paper-static request's 0.40 ms in process,
    measured side by side (blocks of 300 requests, alternating). :func:`plan_endpoint` reads its
    own body and answers a ready ``Response``, so it needs none of that; the bearer token is checked
    by the very guard the ``/v1`` routers depend on, and errors reach the same exception handlers.
    The FastAPI route stays as the documentation (OpenAPI, ``/docs``; this one is not in the schema).
    """
    return [_DirectRoute("/v1/plan", _plan_direct, methods=["POST"], include_in_schema=False)]


def request_body(model: str, examples: Mapping[str, Example] | None = None) -> dict[str, Any]:
    """The OpenAPI ``requestBody`` of an endpoint that reads its JSON body itself: the components
    schema ``model`` (registered by another route that takes it as a FastAPI body parameter, as
    ``POST /v1/plan.svg`` takes :class:`~schemas.environment.PlanRequest`), with ``examples``."""
    content: dict[str, Any] = {"schema": {"$ref": f"#/components/schemas/{model}"}}
    if examples:
        content["examples"] = {name: dict(example) for name, example in examples.items()}
    return {"content": {"application/json": content}, "required": True}


def build_router(examples: Mapping[str, Example] | None = None) -> APIRouter:
    """The service's routes; ``examples`` (OpenAPI example objects) document ``POST /v1/plan``."""
    router = APIRouter()
    v1 = APIRouter(prefix="/v1", dependencies=[Depends(require_token)], tags=["planning"])

    # Documents POST /v1/plan (OpenAPI, /docs); direct_routes() serves it.
    v1.post(
        "/plan",
        operation_id="plan",
        response_model=PlanResponse,
        responses=error_responses(401, 408, 413, 415, 422, 431, 500, 503),
        summary="Plan a path for one environment",
        description="200 answers a plan (`status: ok`) or `status: no_path` when the environment is "
        "valid but no plan exists.",
        openapi_extra={"requestBody": request_body("PlanRequest", examples)},
    )(plan_endpoint)

    @v1.post(
        "/plan/batch",
        operation_id="planBatch",
        response_model=BatchDocument,
        responses=error_responses(401, 408, 413, 415, 422, 431, 500, 503),
        summary="Plan many environments, each independently",
        description="Results come in request order, each what `POST /v1/plan` would have answered "
        "(a failing item fails alone). 413 for more items than the server's batch limit.",
    )
    def plan_batch(body: BatchRequest, request: Request) -> Response:
        state = service_state(request)
        outcome = core.handle_batch(body.requests, settings=state.settings, observer=state.metrics)
        results = outcome.document.get("results", [])
        compute = sum(float(r.get("compute_ms", 0.0)) for r in results)
        request.state.compute_ms = compute  # for the request log (COMPUTE_MS_KEY)
        return document_response(*outcome)

    @router.get(
        "/healthz",
        operation_id="health",
        response_model=HealthDocument,
        responses=error_responses(408, 431, 500),
        tags=["operations"],
        summary="Alive",
    )
    async def healthz() -> Response:
        return document_response(200, {"status": "ok"})

    @router.get(
        "/readyz",
        operation_id="ready",
        response_model=ReadyDocument,
        responses={
            **error_responses(408, 431, 500),
            503: {"model": ReadyDocument, "description": "not ready (yet)"},
        },
        tags=["operations"],
        summary="Ready to plan",
    )
    async def readyz(request: Request) -> Response:
        state = service_state(request)
        readiness = state.readiness
        if state.zenoh is not None and "zenoh" in readiness.checks:
            # live, not as at start-up: a replica that lost its planning threads is not ready
            readiness.checks["zenoh"] = state.zenoh.state
        status = "ready" if readiness.ready else "not_ready"
        return document_response(
            200 if readiness.ready else 503, {"status": status, "checks": dict(readiness.checks)}
        )

    @router.get(
        "/metrics",
        operation_id="metrics",
        response_class=Response,
        responses={
            200: {
                "content": {"text/plain": {"schema": {"type": "string"}}},
                "description": "Prometheus text format",
            },
            **error_responses(408, 431, 500),
        },
        tags=["operations"],
        summary="Prometheus metrics",
    )
    async def metrics(request: Request) -> Response:
        # async: rendering is quick (a few small files under several workers), and it must not
        # queue behind plans for a planning thread
        return Response(service_state(request).metrics.render(), media_type=CONTENT_TYPE)

    router.include_router(v1)
    return router
