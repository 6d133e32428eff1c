"""Assertions shared by the service tests: exact error bodies, and plans checked by the verifier."""

from __future__ import annotations

from typing import Any

import numpy as np

from planner.model import Environment
from schemas.plan import BatchDocument, ErrorDocument, PlanDocument

PLANNING_HEADERS = {"content-type": "application/json"}


def error_body(
    code: str,
    message: str,
    *,
    obstacle: str | None = None,
    field: str | None = None,
    status: str | None = None,
    request_id: str | None = None,
) -> dict[str, Any]:
    """The exact error document expected on the wire."""
    doc: dict[str, Any] = {
        "status": status or ("no_path" if code == "no_path" else "error"),
        "error": {"code": code, "message": message, "obstacle": obstacle, "field": field},
    }
    if request_id is not None:
        doc["request_id"] = request_id
    return doc


def assert_error(
    document: dict[str, Any],
    code: str,
    *,
    obstacle: str | None = None,
    field: str | None = None,
    request_id: str | None = None,
) -> None:
    """``document`` is a valid error document with exactly this code, obstacle, field and id.

    The message is the planner's or pydantic's wording, so only its presence is pinned here (tests
    that own the wording compare whole bodies with :func:`error_body`).
    """
    ErrorDocument.model_validate(document)
    message = document["error"]["message"]
    assert isinstance(message, str) and message
    errors = document["error"].get("errors")
    if errors is not None:  # a body with several problems lists them all, the first as `field`
        assert len(errors) > 1 and errors[0]["field"] == field
        document = {**document, "error": {k: v for k, v in document["error"].items() if k != "errors"}}
    assert document == error_body(code, message, obstacle=obstacle, field=field, request_id=request_id)


def waypoints_of(document: dict[str, Any]) -> np.ndarray:
    return np.array([[w["x"], w["y"], w["t"]] for w in document["waypoints"]], dtype=np.float64)


def assert_valid_plan(env: Environment, document: dict[str, Any]) -> None:
    """``document`` is a plan document whose waypoints the independent verifier accepts."""
    from planner.verify import verify  # lands with the planners

    assert document["status"] == "ok", document
    PlanDocument.model_validate(document)
    report = verify(env, waypoints_of(document))
    assert report.ok, report.violations


def assert_valid_batch(document: dict[str, Any]) -> None:
    BatchDocument.model_validate(document)
