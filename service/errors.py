"""The one error table: every failure a transport can report, as a status and an ``error.code``.

Planner errors (:mod:`planner.errors`) and the transport's own failures (:class:`ServiceError` and
its subclasses) map to an :class:`ErrorKind`, looked up along ``type(exc).__mro__`` so that a new
subclass inherits its parent's row (as Starlette looks up exception handlers). HTTP uses the status
as the response status; the Zenoh adapter sends the same document with ``reply_err`` whenever the
status is not 200. Nothing else in the service decides a status or a code.

Unknown exceptions are a bug: they are logged with their traceback and answered with a generic
``internal`` error that names no module, path or value.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import planner
from schemas.convert import error_document, json_path

__all__ = [
    "CODES",
    "CodeInfo",
    "codes_of_status",
    "error_responses",
    "ErrorKind",
    "ERROR_TABLE",
    "HTTP_STATUS_CODES",
    "ServiceError",
    "MalformedBody",
    "InvalidRequest",
    "TooLarge",
    "UnsupportedMediaType",
    "SlowRequest",
    "HeadTooLarge",
    "Unauthorized",
    "Overloaded",
    "lookup",
    "error_outcome",
    "from_validation_errors",
    "request_id_of",
]

logger = logging.getLogger(__name__)

INTERNAL_MESSAGE = "internal error; the server has logged it"


class ServiceError(Exception):
    """A failure of the request itself, found by a transport or the core before planning.

    ``errors`` lists every problem found (each a ``(field, message)`` pair) when there is more than
    one; ``message`` and ``field`` are then the first's.
    """

    def __init__(
        self, message: str, *, field: str | None = None, errors: Sequence[tuple[str | None, str]] = ()
    ) -> None:
        super().__init__(message)
        self.message = message
        self.field = field
        self.errors = tuple(errors)


class MalformedBody(ServiceError):
    """The body is not JSON (or nests too deeply to parse)."""


class InvalidRequest(ServiceError):
    """The body is JSON but not a valid request; ``field`` is the JSON path at fault."""


class TooLarge(ServiceError):
    """The body, the environment or the batch is beyond this server's configured limits."""


class UnsupportedMediaType(ServiceError):
    """The body is declared as something other than JSON (``text/plain``, a form, ...)."""


class SlowRequest(ServiceError):
    """The request's head or body did not arrive within the server's read timeout."""


class HeadTooLarge(ServiceError):
    """The request line and headers are beyond the server's limit."""


class Unauthorized(ServiceError):
    """A bearer token is required and the request did not carry the right one."""


class Overloaded(ServiceError):
    """More requests in flight than this process accepts; retry shortly."""


@dataclass(frozen=True, slots=True)
class ErrorKind:
    """One row of the table: the HTTP status and the wire ``error.code``."""

    status: int
    code: str


ERROR_TABLE: Mapping[type[BaseException], ErrorKind] = MappingProxyType(
    {
        planner.InvalidEnvironment: ErrorKind(422, "invalid"),
        planner.StartBlocked: ErrorKind(422, "start_blocked"),
        planner.GoalBlocked: ErrorKind(422, "goal_blocked"),
        # A valid environment without a plan is an answer, not a client fault.
        planner.NoPath: ErrorKind(200, "no_path"),
        planner.BudgetExceeded: ErrorKind(503, "timeout"),
        # A search that stopped at its work cap proved nothing: not "no_path", a timeout.
        planner.SearchCapReached: ErrorKind(503, "timeout"),
        # A PlannerError subclass nobody has mapped yet is the server's problem, not the client's.
        planner.PlannerError: ErrorKind(500, "internal"),
        MalformedBody: ErrorKind(422, "invalid"),
        InvalidRequest: ErrorKind(422, "invalid"),
        TooLarge: ErrorKind(413, "too_large"),
        HeadTooLarge: ErrorKind(431, "too_large"),
        SlowRequest: ErrorKind(408, "request_timeout"),
        UnsupportedMediaType: ErrorKind(415, "unsupported_media_type"),
        Unauthorized: ErrorKind(401, "unauthorized"),
        Overloaded: ErrorKind(503, "overloaded"),
        ServiceError: ErrorKind(422, "invalid"),
        Exception: ErrorKind(500, "internal"),
    }
)


@dataclass(frozen=True, slots=True)
class CodeInfo:
    """What a wire ``error.code`` means, for OpenAPI and ``--help``, and the CLI's exit status."""

    meaning: str
    exit_status: int | None  # None: a transport's own, which the CLI never meets


CODES: Mapping[str, CodeInfo] = MappingProxyType(
    {
        "invalid": CodeInfo(
            "malformed or invalid request; `field` names the JSON path, `errors` lists all", 2
        ),
        "start_blocked": CodeInfo("the start is too close to an obstacle (`obstacle` names it)", 2),
        "goal_blocked": CodeInfo("the goal is too close to a static obstacle (`obstacle` names it)", 2),
        "no_path": CodeInfo("a valid environment without a plan (`status: no_path`)", 1),
        "timeout": CodeInfo("the search stopped before it was done (time budget or work cap)", 3),
        "too_large": CodeInfo("body, head, environment or batch beyond this server's limits", 2),
        "unsupported_media_type": CodeInfo("the body is not declared as `application/json`", None),
        "request_timeout": CodeInfo("the request's head or body arrived too slowly", None),
        "unauthorized": CodeInfo("no or wrong bearer token (only when the server has one)", None),
        "overloaded": CodeInfo("the server is busy; retry shortly (`Retry-After`)", None),
        "not_found": CodeInfo("no such route or example", None),
        "method_not_allowed": CodeInfo("the route does not take that method", None),
        "internal": CodeInfo("a bug; never expected, logged by the server", 4),
    }
)
"""Every wire ``error.code``: the one list that ``schemas.plan.ErrorCode`` is pinned to (by a test;
schemas cannot import the service), and from which the OpenAPI error descriptions
(:func:`error_responses`) and the CLI's exit statuses (``service.cli.EXIT_CODES``) are derived."""

HTTP_STATUS_CODES: Mapping[int, str] = MappingProxyType(
    {
        400: "invalid",
        401: "unauthorized",
        404: "not_found",
        405: "method_not_allowed",
        408: "request_timeout",
        413: "too_large",
        415: "unsupported_media_type",
        422: "invalid",
    }
)
"""``error.code`` of a status the web framework raises by itself (an unknown path, a wrong method)."""


def codes_of_status(status: int) -> list[str]:
    """The codes answered with HTTP ``status`` (from the error table and the framework's own)."""
    found = {kind.code for kind in ERROR_TABLE.values() if kind.status == status}
    if status in HTTP_STATUS_CODES:
        found.add(HTTP_STATUS_CODES[status])
    return sorted(found, key=list(CODES).index)


def error_responses(*statuses: int) -> dict[int | str, dict[str, Any]]:
    """OpenAPI ``responses`` for error ``statuses``: the one error schema, the codes described."""
    from schemas.plan import ErrorDocument

    responses: dict[int | str, dict[str, Any]] = {}
    for status in statuses:
        codes = codes_of_status(status)
        description = "; ".join(f"`{code}`: {CODES[code].meaning}" for code in codes)
        responses[status] = {"model": ErrorDocument, "description": description}
    return responses


# pydantic error types that mean "too many items": a size limit, so 413 rather than 422, where they
# concern the parts that make an environment expensive.
_SIZE_ERRORS = frozenset({"too_long"})
_SIZED_KEYS = frozenset({"obstacles", "points", "path", "trajectory", "requests"})


def lookup(exc: BaseException) -> ErrorKind:
    """The table's row for ``exc``: its class's, or the nearest base class's."""
    for cls in type(exc).__mro__:
        kind = ERROR_TABLE.get(cls)
        if kind is not None:
            return kind
    return ErrorKind(500, "internal")  # a BaseException that is no Exception: never in practice


def error_outcome(exc: BaseException, *, request_id: str | None = None) -> tuple[int, dict[str, Any]]:
    """The status and error document for ``exc``.

    Planner errors carry their obstacle and field; service errors their field; anything else is
    logged with its traceback and rendered as a generic ``internal`` error.
    """
    kind = lookup(exc)
    obstacle: str | None = None
    field: str | None = None
    errors: list[dict[str, Any]] | None = None
    if isinstance(exc, planner.PlannerError) and kind.code != "internal":
        message, obstacle, field = exc.message, exc.obstacle_id, exc.field
    elif isinstance(exc, ServiceError):
        message, field = exc.message, exc.field
        if len(exc.errors) > 1:
            errors = [{"field": f, "message": m} for f, m in exc.errors]
    else:
        logger.error("internal error while handling a request", exc_info=exc)
        message = INTERNAL_MESSAGE
    return kind.status, error_document(
        kind.code, message, obstacle=obstacle, field=field, request_id=request_id, errors=errors
    )


MAX_REPORTED_ERRORS = 50
"""At most this many validation errors of one body are listed (a body may hold thousands)."""


def from_validation_errors(errors: Sequence[Mapping[str, Any]], *, prefix: int = 0) -> ServiceError:
    """The service error for a list of pydantic errors (``ValidationError.errors()``).

    The first error decides the kind: ``json_invalid`` is a malformed body; too many obstacles,
    polygon or path points, or batch items are :class:`TooLarge`; anything else is
    :class:`InvalidRequest` naming the JSON path. Every error is reported (up to
    :data:`MAX_REPORTED_ERRORS`): the first as ``message`` and ``field``, all of them in ``errors``
    when there are several. ``prefix`` location parts are dropped first (FastAPI's ``"body"``).
    Input values are never echoed: a body may hold anything.
    """
    if not errors:
        return InvalidRequest("invalid request")
    first = errors[0]
    kind = str(first.get("type", ""))
    loc = tuple(first.get("loc", ()))[prefix:]
    if kind == "json_invalid":
        message = str(first.get("msg", "invalid value"))
        detail = (first.get("ctx") or {}).get("error", message)
        where = f" at character {loc[0]}" if loc and isinstance(loc[0], int) else ""
        return MalformedBody(f"the body is not valid JSON{where}: {detail}")
    found = [_field_error(e, prefix) for e in errors[:MAX_REPORTED_ERRORS]]
    field, text = found[0]
    if len(errors) > 1:
        more = len(errors) - 1
        text = f"{text} (and {more} more error{'s' if more > 1 else ''}, listed in 'errors')"
    if kind in _SIZE_ERRORS and loc and isinstance(loc[-1], str) and loc[-1] in _SIZED_KEYS:
        return TooLarge(text, field=field, errors=found)
    return InvalidRequest(text, field=field, errors=found)


def _field_error(error: Mapping[str, Any], prefix: int) -> tuple[str | None, str]:
    """One pydantic error as ``(JSON path, "path: message")``."""
    loc = tuple(error.get("loc", ()))[prefix:]
    message = str(error.get("msg", "invalid value")).removeprefix("Value error, ")
    field = json_path(loc)
    if field is None and error.get("type") == "missing":
        message = "a JSON request body is required"
    return field, f"{field}: {message}" if field else message


def request_id_of(obj: Any) -> str | None:
    """The ``request_id`` of a raw request object, if it has a usable one (to echo it in an error)."""
    if isinstance(obj, Mapping):
        rid = obj.get("request_id")
        if isinstance(rid, str) and len(rid) <= 200 and _encodable(rid):
            return rid
    return None


def _encodable(text: str) -> bool:
    """Whether ``text`` can be written as UTF-8 (no lone surrogate, which JSON's escapes allow)."""
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:
        return False
    return True
