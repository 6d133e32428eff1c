"""The transport-agnostic core: a planning request in, a status and a response document out.

HTTP (:mod:`service.http`), the CLI and the Zenoh adapter all call these functions, so every
transport validates, limits, plans and renders errors the same way. Nothing here knows a web
framework. The functions never raise: every failure becomes an error document through the one error
table (:mod:`service.errors`).

Layers, outermost first::

    handle_plan_bytes / handle_batch_bytes   bytes -> (status, bytes)      the Zenoh payload path
    handle_plan_payload                      bytes -> Outcome              read_plan, then handle_plan
    read_plan                                bytes -> PlanRequest | Outcome    HTTP's /v1/plan reads so
    handle_plan_object / handle_batch        JSON value -> Outcome         batch items, the CLI
    handle_plan                              validated PlanRequest -> Outcome   HTTP, after reading

Documents are plain JSON values; :func:`dump_document` writes them with pydantic's serialiser.
"""

from __future__ import annotations

import functools
import json
import math
import re
import time
from collections.abc import Sequence
from typing import Any, NamedTuple, Protocol

import orjson
import pydantic_core
from pydantic import ValidationError

import planner
from schemas.convert import plan_document, to_environment
from schemas.environment import BatchRequest, PlanRequest, PolygonIn
from schemas.fleet import FleetRequest

from .errors import (
    InvalidRequest,
    MalformedBody,
    TooLarge,
    error_outcome,
    from_validation_errors,
    request_id_of,
)
from .prepared import PreparedMaps
from .settings import Settings, get_settings

__all__ = [
    "Outcome",
    "PlanObserver",
    "handle_plan",
    "handle_plan_object",
    "handle_plan_payload",
    "read_plan",
    "plans_inline",
    "plan_here_or_read",
    "handle_plan_bytes",
    "handle_batch",
    "handle_batch_bytes",
    "check_limits",
    "budget_seconds",
    "dump_document",
]


class Outcome(NamedTuple):
    """A status (HTTP's; Zenoh replies with an error when it is not 200) and the document."""

    status: int
    document: dict[str, Any]


class PlanObserver(Protocol):
    """Told about every call of the planner (for metrics); must be cheap and never raise."""

    def planned(self, algorithm: str, seconds: float, code: str) -> None: ...


def dump_document(document: dict[str, Any], *, indent: int | None = None) -> bytes:
    """The document as JSON bytes; never raises for a document of JSON values.

    orjson, which writes a plan's few hundred floats in a third of the time of pydantic-core's
    serialiser (45 against 120 us for paper-static's plan) and the same bytes (floats as the
    shortest text that reads back the same; 600,000 random doubles compared); non-finite floats
    (which the documents do not contain) become ``null`` rather than the invalid JSON tokens
    ``NaN``/``Infinity`` in either. What orjson refuses (an integer beyond 64 bits a client sent,
    which an error document then quotes; a non-string key) goes through pydantic-core's. A string
    with a lone surrogate (which a client can send as an escape in an unknown key, say, that an
    error then names) cannot be UTF-8: such a document is written again with each surrogate as
    U+FFFD. ``indent`` (the CLI's) is pydantic-core's.
    """
    if indent is None:
        try:
            return orjson.dumps(document)
        except TypeError:  # orjson.JSONEncodeError is one
            pass
    try:
        return pydantic_core.to_json(document, indent=indent, inf_nan_mode="null")
    except pydantic_core.PydanticSerializationError:
        return pydantic_core.to_json(_replace_surrogates(document), indent=indent, inf_nan_mode="null")


_SURROGATE = re.compile("[\ud800-\udfff]")


def _replace_surrogates(value: Any) -> Any:
    if isinstance(value, str):
        return _SURROGATE.sub("\ufffd", value)
    if isinstance(value, dict):
        return {_replace_surrogates(k): _replace_surrogates(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_replace_surrogates(v) for v in value]
    return value


def check_limits(request: PlanRequest | FleetRequest, settings: Settings) -> None:
    """Raise :class:`TooLarge` if the environment (of one robot or a fleet) is beyond this
    server's configured size limits.

    The schema's own caps are hard limits of the format; these are the operator's, usually smaller.
    """
    n = len(request.obstacles)
    if n > settings.max_obstacles:
        raise TooLarge(
            f"obstacles: {n} obstacles exceed this server's limit of {settings.max_obstacles}",
            field="obstacles",
        )
    for i, obstacle in enumerate(request.obstacles):
        shape = obstacle.shape
        if isinstance(shape, PolygonIn) and len(shape.points) > settings.max_polygon_points:
            field = f"obstacles[{i}].shape.points"
            raise TooLarge(
                f"{field}: {len(shape.points)} points exceed this server's limit of "
                f"{settings.max_polygon_points}",
                field=field,
            )


def budget_seconds(request: PlanRequest | FleetRequest, settings: Settings) -> float:
    """The planning time budget of ``request``: its own (at most the cap), or the server's default
    — for a fleet, the default per robot, at most the cap."""
    options = request.planner
    if "time_budget_ms" in options.model_fields_set:
        ms = options.time_budget_ms
        if ms > settings.max_time_budget_ms:
            raise InvalidRequest(
                f"planner.time_budget_ms: {ms} ms is more than this server allows "
                f"({settings.max_time_budget_ms} ms)",
                field="planner.time_budget_ms",
            )
    elif isinstance(request, FleetRequest):
        ms = min(settings.default_time_budget_ms * len(request.robots), settings.max_time_budget_ms)
    else:
        ms = settings.default_time_budget_ms
    return ms / 1000.0


@functools.lru_cache(maxsize=4)
def prepared_maps(capacity: int, max_bytes: int) -> PreparedMaps:
    """The process's cache of prepared static maps (one per configured capacity and size)."""
    return PreparedMaps(capacity, max_bytes)


def handle_plan(
    request: PlanRequest,
    *,
    settings: Settings | None = None,
    observer: PlanObserver | None = None,
    deadline: float | None = None,
) -> Outcome:
    """Plan one validated request.

    ``deadline`` (a :func:`time.perf_counter` instant) cuts the request's own budget short: a
    batch's overall budget.

    The request's budget runs from here: preparing (or waiting for) its static map and the query
    share it, and nothing waits for another request's query.

    Returns
    -------
    Outcome
        ``200`` with a plan (``status: "ok"``) or with ``no_path``; otherwise the error table's
        status with an error document. ``request_id`` is echoed in either.
    """
    settings = settings or get_settings()
    rid = request.request_id
    options = request.planner
    maps = prepared_maps(settings.prepared_maps, settings.prepared_maps_bytes)
    try:
        check_limits(request, settings)
        budget = budget_seconds(request, settings)
        key = maps.key(request, algorithm=options.algorithm, envelope=options.envelope)
        # a cached map's static obstacles are taken as they are: only the moving ones are converted
        env = to_environment(request, static=maps.static_obstacles(key))
    except Exception as exc:  # every failure is a document; the table decides which
        return Outcome(*error_outcome(exc, request_id=rid))
    started = time.perf_counter()
    own_deadline = started + budget
    batch_cut = deadline is not None and deadline < own_deadline
    deadline = deadline if deadline is not None and batch_cut else own_deadline
    seconds = 0.0
    try:
        try:
            if time.perf_counter() >= deadline:  # a batch item the batch's budget did not reach
                raise planner.BudgetExceeded("no time left to plan")
            prepared = maps.get(
                request,
                env,
                algorithm=options.algorithm,
                envelope=options.envelope,
                deadline=deadline,
                key=key,
            )
            result = planner.plan(
                env,
                algorithm=options.algorithm,
                envelope=options.envelope,
                time_budget=max(deadline - time.perf_counter(), 1e-3),
                prepared=prepared,
            )
        except planner.BudgetExceeded as exc:
            raise (_batch_timeout(settings) if batch_cut else _timeout(budget, settings)) from exc
        finally:
            seconds = time.perf_counter() - started
        document = plan_document(result, request_id=rid)
        if not (math.isfinite(document["length"]) and math.isfinite(document["duration"])):
            # any NaN or infinity in a waypoint reaches one of the two; JSON cannot carry them
            raise ArithmeticError("the planner returned a plan with non-finite numbers")
        outcome = Outcome(200, document)
    except Exception as exc:
        outcome = Outcome(*error_outcome(exc, request_id=rid))
    if observer is not None:
        error = outcome.document.get("error")
        observer.planned(options.algorithm, seconds, "ok" if error is None else str(error["code"]))
    return outcome


def _batch_timeout(settings: Settings) -> planner.BudgetExceeded:
    """The ``timeout`` of a batch item whose batch's overall budget ran out."""
    return planner.BudgetExceeded(
        f"the batch's overall time budget of {settings.max_batch_budget_ms} ms ran out before this "
        "item was planned; send fewer or cheaper items per batch"
    )


def _timeout(budget: float, settings: Settings) -> planner.BudgetExceeded:
    """The ``timeout`` error naming the budget the request had and how to get more."""
    ms = round(budget * 1000)
    return planner.BudgetExceeded(
        f"planning did not finish within its time budget of {ms} ms; raise planner.time_budget_ms "
        f"(this server allows up to {settings.max_time_budget_ms} ms) or simplify the environment"
    )


def handle_plan_object(
    obj: Any,
    *,
    settings: Settings | None = None,
    observer: PlanObserver | None = None,
    deadline: float | None = None,
) -> Outcome:
    """Validate a parsed JSON value as a :class:`PlanRequest`, then :func:`handle_plan` it."""
    request = _validated(obj)
    if isinstance(request, Outcome):
        return request
    return handle_plan(request, settings=settings, observer=observer, deadline=deadline)


def _validated(obj: Any) -> PlanRequest | Outcome:
    """``obj`` as a :class:`PlanRequest`, or the ``invalid`` outcome naming every problem."""
    try:
        return PlanRequest.model_validate(obj)
    except ValidationError as exc:
        errors = _errors_as_http(obj) or list(exc.errors())
        return Outcome(*error_outcome(from_validation_errors(errors), request_id=request_id_of(obj)))


def _errors_as_http(obj: Any) -> list[Any]:
    """The validation errors of an invalid request as FastAPI words them.

    FastAPI validates bodies with ``from_attributes``, which words a non-object differently
    ("a valid dictionary or object to extract fields from"); validating again that way, on the
    failure path only, keeps the documents of every transport identical (it is slower on success).
    """
    try:
        PlanRequest.model_validate(obj, from_attributes=True)
    except ValidationError as exc:
        return list(exc.errors())
    return []


def _parse(payload: bytes, settings: Settings) -> Any:
    """The JSON value of a payload within the body limit; raises a :class:`ServiceError`."""
    if len(payload) > settings.max_body_bytes:
        raise TooLarge(
            f"the body has {len(payload)} bytes; this server accepts at most {settings.max_body_bytes}"
        )
    if not payload:
        raise MalformedBody("a JSON request body is required")
    try:
        return pydantic_core.from_json(payload)
    except ValueError:  # includes the parser's nesting limit: deep junk fails here, cheaply
        return _parse_as_http(payload)


def _parse_as_http(payload: bytes) -> Any:
    """What HTTP makes of a body the fast parser refused: its value, or its error, worded alike.

    FastAPI parses request bodies with the standard library's :mod:`json`, and a message transport
    must answer the very document HTTP does; so the (rare, bounded by the body limit) failure is
    parsed again with that parser — which also accepts a few bodies the fast one does not (a UTF-8
    byte-order mark, a lone surrogate escape).
    """
    try:
        return json.loads(payload)
    except json.JSONDecodeError as exc:
        raise MalformedBody(f"the body is not valid JSON at character {exc.pos}: {exc.msg}") from None
    except (RecursionError, ValueError):  # FastAPI answers these with its generic 400
        raise MalformedBody("the body could not be parsed as JSON") from None


def read_plan(payload: bytes, *, settings: Settings | None = None) -> PlanRequest | Outcome:
    """The validated request of a raw body, or the outcome that answers a body that is not one.

    A valid body is parsed and validated in one step, in Rust (``model_validate_json``: about a
    third of the cost of the standard library's parser followed by validation of its Python
    objects). Any failure takes the path of :func:`handle_plan_object` again, which words every
    error exactly as FastAPI does; so the fast step changes how quickly a valid body is read, never
    what any body is answered (the test suite holds the two paths to the same documents).
    """
    settings = settings or get_settings()
    if len(payload) <= settings.max_body_bytes:
        try:
            return PlanRequest.model_validate_json(payload)
        except ValidationError:
            pass  # worded below, as HTTP has always worded it
    try:
        obj = _parse(payload, settings)
    except Exception as exc:
        return Outcome(*error_outcome(exc))
    return _validated(obj)


def plans_inline(request: PlanRequest, settings: Settings) -> bool:
    """Whether ``request`` is small enough to plan on the thread that received it (an event loop).

    A thread hop costs a request more CPU than its whole plan when the plan is small. Small means:
    the visibility planner (the native kernel), no moving obstacles (whose timing search has no
    such bound) and at most ``settings.inline_max_obstacles`` obstacles with at most 16 polygon
    points each on average. Such a request's work is bounded by its size — preparing its map and
    the query take a few milliseconds at most — which is what an event loop can afford; anything
    else plans in the pool.
    """
    limit = settings.inline_max_obstacles
    if request.planner.algorithm != "visibility" or len(request.obstacles) > limit:
        return False
    points = 0
    for obstacle in request.obstacles:
        if obstacle.motion is not None:
            return False
        if isinstance(obstacle.shape, PolygonIn):
            points += len(obstacle.shape.points)
    return points <= 16 * limit


def plan_here_or_read(
    payload: bytes, *, settings: Settings, observer: PlanObserver | None = None
) -> Outcome | PlanRequest:
    """What the thread that received ``payload`` does with it, the same on every transport: the
    outcome of a body that is no valid request, or of a small one (:func:`plans_inline`) planned
    right here; else the validated request, for the caller to hand to a planning thread (read
    once, never again)."""
    request = read_plan(payload, settings=settings)
    if isinstance(request, Outcome) or not plans_inline(request, settings):
        return request
    return handle_plan(request, settings=settings, observer=observer)


def handle_plan_payload(
    payload: bytes, *, settings: Settings | None = None, observer: PlanObserver | None = None
) -> Outcome:
    """Parse, validate and plan a raw request body (:func:`read_plan`, then :func:`handle_plan`)."""
    settings = settings or get_settings()
    request = read_plan(payload, settings=settings)
    if isinstance(request, Outcome):
        return request
    return handle_plan(request, settings=settings, observer=observer)


def handle_plan_bytes(
    payload: bytes, *, settings: Settings | None = None, observer: PlanObserver | None = None
) -> tuple[int, bytes]:
    """The pure ``bytes -> bytes`` step of a message transport: parse, validate, plan, serialise."""
    outcome = handle_plan_payload(payload, settings=settings, observer=observer)
    return outcome.status, dump_document(outcome.document)


def handle_batch(
    items: Sequence[Any], *, settings: Settings | None = None, observer: PlanObserver | None = None
) -> Outcome:
    """Plan each raw item independently, in order; one bad item fails alone.

    The whole batch has one budget, ``settings.max_batch_budget_ms``, from its start: each item
    plans within its own budget and what is left of the batch's; items reached after the batch's
    budget ran out are answered ``timeout`` without planning (invalid ones still ``invalid``).

    Returns ``200`` with ``{"status": "ok", "results": [...]}``, each result what
    :func:`handle_plan_object` gives for that item, or ``413`` for more items than ``max_batch``.
    """
    settings = settings or get_settings()
    if len(items) > settings.max_batch:
        exc = TooLarge(
            f"requests: {len(items)} requests exceed this server's batch limit of {settings.max_batch}",
            field="requests",
        )
        return Outcome(*error_outcome(exc))
    deadline = time.perf_counter() + settings.max_batch_budget_ms / 1000.0
    results = [
        handle_plan_object(item, settings=settings, observer=observer, deadline=deadline).document
        for item in items
    ]
    return Outcome(200, {"status": "ok", "results": results})


def handle_batch_bytes(
    payload: bytes, *, settings: Settings | None = None, observer: PlanObserver | None = None
) -> tuple[int, bytes]:
    """:func:`handle_batch` for a raw ``{"requests": [...]}`` payload."""
    settings = settings or get_settings()
    try:
        batch = BatchRequest.model_validate(_parse(payload, settings))
    except ValidationError as exc:
        status, document = error_outcome(from_validation_errors(exc.errors()))
        return status, dump_document(document)
    except Exception as exc:
        status, document = error_outcome(exc)
        return status, dump_document(document)
    outcome = handle_batch(batch.requests, settings=settings, observer=observer)
    return outcome.status, dump_document(outcome.document)
