"""The FastAPI app factory and its lifespan.

``create_app(settings)`` wires the routes (:mod:`service.http`), the exception handlers that turn
every failure into an error document from the one table (:mod:`service.errors`) — so no input gets
a stack trace, a module path or a bare framework error — the ASGI middleware (load shedding, body
limit, request log, metrics) and CORS where configured. The lifespan warms the planners up once,
starts the Zenoh replica when ``settings.zenoh.enabled`` (:mod:`service.zenoh_adapter`; its state is
the ``zenoh`` check of ``/readyz``), then reports ready; on shutdown it closes the Zenoh session.

``detour serve`` has uvicorn build it with ``factory=True`` (``service.app:serve_app``, which is
``create_app`` plus a garbage collector set for a long-running server), in each worker process.
"""

from __future__ import annotations

import gc
import logging
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import anyio.to_thread
from fastapi import FastAPI, Request, Response
from fastapi.exceptions import RequestValidationError
from fastapi.middleware.cors import CORSMiddleware
from fastapi.openapi.models import Example
from fastapi_offline import FastAPIOffline
from starlette.exceptions import HTTPException as StarletteHTTPException

import planner
from schemas.convert import error_document
from schemas.fleet import is_fleet_document

from .errors import (
    HTTP_STATUS_CODES,
    MalformedBody,
    ServiceError,
    Unauthorized,
    error_outcome,
    from_validation_errors,
    request_id_of,
)
from .examples import BUNDLED_EXAMPLES, read_examples
from .fleet_http import build_fleet_router
from .http import Readiness, ServiceState, build_router, direct_routes, document_response
from .metrics import Metrics
from .middleware import ServiceMiddleware
from .settings import Settings, get_settings
from .viewer import router as viewer_router
from .zenoh_adapter import ZenohAdapter

__all__ = ["create_app", "serve_app", "load_examples", "BUNDLED_EXAMPLES"]

logger = logging.getLogger(__name__)

_MAX_SUMMARY = 120


def load_examples(folder: Path | None = None, *, fleets: bool = False) -> dict[str, Example]:
    """OpenAPI example objects of the scenario files in ``folder`` (a scenario posts as it is):
    the single-robot ones, or with ``fleets`` the fleet documents (``POST /v1/fleet/plan``)."""
    examples: dict[str, Example] = {}
    for name, document in read_examples(folder).items():
        if is_fleet_document(document) != fleets:
            continue
        summary = str(document.get("description") or name)
        if len(summary) > _MAX_SUMMARY:
            summary = summary[: _MAX_SUMMARY - 1] + "…"
        examples[name] = Example(summary=summary, value=document)
    return examples


def _warm_up(readiness: Readiness) -> None:
    """Import both planners and plan a trivial scene with each, so the first request pays nothing.

    A failure is logged and leaves the service alive but not ready (``/readyz`` says why).
    """
    env = planner.Environment(
        planner.Robot(radius=0.2, clearance=0.1, speed=1.0), start=(0.0, 0.0), goal=(1.0, 1.0)
    )
    try:
        for algorithm in planner.ALGORITHMS:
            planner.plan(env, algorithm=algorithm)  # imports the planner module on first use
    except Exception as exc:
        logger.warning("planner not ready: %s: %s", type(exc).__name__, exc)
        logger.debug("planner warm-up failed", exc_info=exc)
        readiness.checks["planner"] = f"unavailable ({type(exc).__name__})"
    else:
        readiness.checks["planner"] = "ok"


@asynccontextmanager
async def _lifespan(app: FastAPI) -> AsyncIterator[None]:
    state: ServiceState = app.state.detour
    # Planning holds the GIL: threads beyond a few do not plan faster, they time-slice, so every
    # plan takes longer in wall time and budgets run out under load. A few threads still keep one
    # slow plan from stalling the fast ones; the other requests wait in line, budgets not started.
    # Only the planning endpoints are plain ``def``, so only they use this pool.
    anyio.to_thread.current_default_thread_limiter().total_tokens = state.settings.planning_threads
    await anyio.to_thread.run_sync(_warm_up, state.readiness)
    if state.settings.zenoh.enabled:
        state.zenoh = ZenohAdapter(state.settings, metrics=state.metrics)
        await anyio.to_thread.run_sync(_start_zenoh, state.zenoh, state.readiness)
    if state.freeze_heap:
        _freeze_heap()
    try:
        yield
    finally:
        if state.zenoh is not None:
            await anyio.to_thread.run_sync(state.zenoh.close)
            state.readiness.checks["zenoh"] = state.zenoh.state
        state.metrics.close()


def _freeze_heap() -> None:
    """Take what is alive after start-up out of the garbage collector's sight (``gc.freeze``).

    A server's start-up state — FastAPI's routes and OpenAPI models, pydantic's validators, numpy,
    the planners, the Zenoh session — lives as long as the process, yet every full collection
    walks all of it: under 64 connections on paper-static, each full collection stopped a worker
    for 55-62 ms (three in 12 s), and every request in flight with it — the p99. Frozen, a full
    collection walks only what requests have made since. Frozen objects are never collected, so
    the start-up garbage is collected first: what is frozen is what is alive for good.
    """
    gc.collect()
    gc.freeze()


def _start_zenoh(adapter: ZenohAdapter, readiness: Readiness) -> None:
    """Start the Zenoh replica; a failure is logged and leaves HTTP serving but not ready."""
    readiness.checks["zenoh"] = adapter.state
    try:
        adapter.start()
    except Exception as exc:
        logger.error("Zenoh transport not started: %s: %s", type(exc).__name__, exc)
    readiness.checks["zenoh"] = adapter.state


def _install_exception_handlers(app: FastAPI) -> None:
    """Every failure as an error document; the status and code come from the error table."""

    async def on_validation(request: Request, exc: Exception) -> Response:
        assert isinstance(exc, RequestValidationError)
        error = from_validation_errors(exc.errors(), prefix=1)  # drop FastAPI's leading "body"
        return document_response(*error_outcome(error, request_id=request_id_of(exc.body)))

    async def on_service_error(request: Request, exc: Exception) -> Response:
        headers = {"WWW-Authenticate": "Bearer"} if isinstance(exc, Unauthorized) else None
        return document_response(*error_outcome(exc), headers=headers)

    async def on_http_error(request: Request, exc: Exception) -> Response:
        assert isinstance(exc, StarletteHTTPException)
        if exc.status_code == 400:  # FastAPI could not parse the body (e.g. nested too deeply)
            return document_response(*error_outcome(MalformedBody("the body could not be parsed as JSON")))
        status = exc.status_code
        code = HTTP_STATUS_CODES.get(status, "internal" if status >= 500 else "invalid")
        return document_response(status, error_document(code, str(exc.detail)), headers=exc.headers)

    async def on_exception(request: Request, exc: Exception) -> Response:
        return document_response(*error_outcome(exc))  # logs the traceback; the body names nothing

    app.add_exception_handler(RequestValidationError, on_validation)
    app.add_exception_handler(ServiceError, on_service_error)
    app.add_exception_handler(StarletteHTTPException, on_http_error)
    app.add_exception_handler(Exception, on_exception)


def _version() -> str:
    try:
        return version("detour")
    except PackageNotFoundError:
        return "0"


def create_app(settings: Settings | None = None, *, freeze_heap: bool = False) -> FastAPI:
    """The Detour HTTP service for ``settings`` (default: :func:`service.settings.get_settings`).

    ``freeze_heap``: once started, freeze what is alive for good out of the garbage collector's
    sight (:func:`_freeze_heap`) — for a process that is this server and nothing else
    (:func:`serve_app`); a test or a program hosting several apps keeps its collector as it is.
    """
    settings = settings or get_settings()
    metrics = Metrics()
    # /docs (Swagger UI) and /redoc with their scripts and styles served from the fastapi-offline
    # package under /static-offline-docs: no CDN, so the docs render where only the service is reachable.
    app = FastAPIOffline(
        title="Detour",
        version=_version(),
        summary="Path planning for disc robots among static and moving obstacles",
        lifespan=_lifespan,
    )
    app.state.detour = ServiceState(settings=settings, metrics=metrics, freeze_heap=freeze_heap)
    app.include_router(build_router(load_examples(settings.examples_dir)))
    app.include_router(build_fleet_router(load_examples(settings.examples_dir, fleets=True)))
    app.include_router(viewer_router)
    app.router.routes[:0] = direct_routes()  # matched before FastAPI's routes: the hot path
    _install_exception_handlers(app)
    app.add_middleware(
        ServiceMiddleware,
        max_body_bytes=settings.max_body_bytes,
        max_in_flight=settings.max_in_flight,
        metrics=metrics,
        body_timeout=settings.body_timeout_s,
    )
    if settings.cors_origins:  # added last, so outermost: even a 413 carries the CORS headers
        app.add_middleware(
            CORSMiddleware,
            allow_origins=list(settings.cors_origins),
            allow_methods=["GET", "POST"],
            allow_headers=["Authorization", "Content-Type"],
        )
    return app


def serve_app() -> FastAPI:
    """The app of ``detour serve``'s worker processes: :func:`create_app` with the settings of the
    environment and ``freeze_heap`` on (uvicorn's ``factory=True`` calls it in each worker)."""
    return create_app(freeze_heap=True)
