"""What the clients give back: the service's documents as the pydantic models of :mod:`schemas.plan`.

Both clients — over HTTP (:mod:`service.http_client`) and over Zenoh (:mod:`service.client`) —
answer a planning request with a :data:`PlanResult`: a :class:`~schemas.plan.PlanDocument`
(``status == "ok"``), or an :class:`~schemas.plan.ErrorDocument` whose ``status`` is ``"no_path"``
(the environment is valid, no plan exists: an answer, not a failure). Every other error document is
raised as :class:`PlanRejected`, carrying the document, its ``code`` and, over HTTP, the status.

Imports pydantic and :mod:`schemas.plan` only: no planner, no numpy, no web framework.
"""

from __future__ import annotations

from typing import Any, TypeAlias

from pydantic import TypeAdapter, ValidationError

from schemas.plan import ErrorDocument, PlanDocument, PlanResponse

__all__ = ["PlanResult", "DetourError", "PlanRejected", "BadAnswer", "plan_result", "raise_for_error"]

PlanResult: TypeAlias = PlanDocument | ErrorDocument
"""A plan (``status == "ok"``) or ``no_path`` (an :class:`ErrorDocument` with ``status == "no_path"``)."""

_RESPONSE: TypeAdapter[PlanDocument | ErrorDocument] = TypeAdapter(PlanResponse)


class DetourError(Exception):
    """Base class of the clients' errors."""


class BadAnswer(DetourError):
    """The answer is not a Detour document (a proxy's error page, a truncated body, ...)."""


class PlanRejected(DetourError):
    """The service answered with an error document (the same body and code on HTTP and Zenoh).

    ``status`` is the HTTP status where the answer came over HTTP, else ``None``.
    """

    def __init__(self, error: ErrorDocument, status: int | None = None) -> None:
        self.error = error
        self.status = status
        self.code = error.error.code
        self.message = error.error.message
        super().__init__(f"{self.code}: {self.message}")

    @property
    def document(self) -> dict[str, Any]:
        """The error document as JSON values."""
        return self.error.model_dump(mode="json")


def plan_result(document: Any) -> PlanDocument | ErrorDocument:
    """A plan-response document (parsed JSON) as its model; :class:`BadAnswer` if it is none."""
    try:
        return _RESPONSE.validate_python(document)
    except ValidationError as exc:
        raise BadAnswer(f"not a Detour plan response: {exc.error_count()} problem(s)") from exc


def raise_for_error(result: PlanDocument | ErrorDocument, status: int | None = None) -> PlanResult:
    """``result`` when it is a plan or ``no_path``; raise :class:`PlanRejected` for any other error."""
    if isinstance(result, ErrorDocument) and result.status != "no_path":
        raise PlanRejected(result, status)
    return result
