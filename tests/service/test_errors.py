"""The one error table: lookup along the MRO, codes that agree with the planner's, no leaks."""

from __future__ import annotations

import logging
import typing

import pytest

import planner
from schemas.plan import ErrorCode
from service.errors import (
    ERROR_TABLE,
    HTTP_STATUS_CODES,
    INTERNAL_MESSAGE,
    InvalidRequest,
    MalformedBody,
    TooLarge,
    Unauthorized,
    error_outcome,
    from_validation_errors,
    lookup,
    request_id_of,
)

CODES = set(typing.get_args(ErrorCode))


def test_every_code_of_the_table_is_a_documented_wire_code() -> None:
    assert {kind.code for kind in ERROR_TABLE.values()} | set(HTTP_STATUS_CODES.values()) <= CODES


@pytest.mark.parametrize(
    "cls",
    [
        planner.InvalidEnvironment,
        planner.StartBlocked,
        planner.GoalBlocked,
        planner.NoPath,
        planner.BudgetExceeded,
        planner.SearchCapReached,
    ],
)
def test_planner_errors_keep_their_own_code(cls: type[planner.PlannerError]) -> None:
    assert lookup(cls("x")).code == cls.code


@pytest.mark.parametrize(
    ("exc", "status", "code"),
    [
        (planner.InvalidEnvironment("x"), 422, "invalid"),
        (planner.StartBlocked("x"), 422, "start_blocked"),
        (planner.GoalBlocked("x"), 422, "goal_blocked"),
        (planner.NoPath("x"), 200, "no_path"),
        (planner.BudgetExceeded("x"), 503, "timeout"),
        (planner.SearchCapReached("x"), 503, "timeout"),
        (MalformedBody("x"), 422, "invalid"),
        (InvalidRequest("x"), 422, "invalid"),
        (TooLarge("x"), 413, "too_large"),
        (Unauthorized("x"), 401, "unauthorized"),
        (RuntimeError("x"), 500, "internal"),
    ],
)
def test_status_contract(exc: Exception, status: int, code: str) -> None:
    kind = lookup(exc)
    assert (kind.status, kind.code) == (status, code)


def test_subclasses_inherit_their_parents_row() -> None:
    class WalledIn(planner.NoPath):
        pass

    class Weird(planner.PlannerError):
        code = "weird"

    assert lookup(WalledIn("x")).code == "no_path"
    assert lookup(Weird("x")).status == 500  # unmapped planner error: the server's fault
    assert lookup(KeyError("x")).code == "internal"


def test_planner_error_context_reaches_the_document() -> None:
    exc = planner.StartBlocked("too close", obstacle_id="box", point=(1.0, 2.0), field="start")
    assert error_outcome(exc, request_id="r") == (
        422,
        {
            "status": "error",
            "error": {"code": "start_blocked", "message": "too close", "obstacle": "box", "field": "start"},
            "request_id": "r",
        },
    )


def test_unknown_errors_are_logged_and_say_nothing(caplog: pytest.LogCaptureFixture) -> None:
    with caplog.at_level(logging.ERROR, logger="service.errors"):
        status, doc = error_outcome(RuntimeError("/srv/secret/module.py line 3: key=hunter2"))
    assert status == 500
    assert doc == {
        "status": "error",
        "error": {"code": "internal", "message": INTERNAL_MESSAGE, "obstacle": None, "field": None},
    }
    assert caplog.records and caplog.records[0].exc_info is not None


def test_validation_errors_become_service_errors() -> None:
    too_many = from_validation_errors(
        [{"type": "too_long", "loc": ("body", "obstacles"), "msg": "too long"}], prefix=1
    )
    assert isinstance(too_many, TooLarge) and too_many.field == "obstacles"
    points = from_validation_errors(
        [{"type": "too_long", "loc": ("obstacles", 0, "shape", "polygon", "points"), "msg": "too long"}]
    )
    assert isinstance(points, TooLarge) and points.field == "obstacles[0].shape.points"
    long_id = from_validation_errors(
        [{"type": "string_too_long", "loc": ("obstacles", 0, "id"), "msg": "long"}]
    )
    assert isinstance(long_id, InvalidRequest) and long_id.field == "obstacles[0].id"
    bad_json = from_validation_errors(
        [{"type": "json_invalid", "loc": ("body", 7), "msg": "x", "ctx": {"error": "oops"}}], prefix=1
    )
    assert (
        isinstance(bad_json, MalformedBody)
        and bad_json.message == "the body is not valid JSON at character 7: oops"
    )
    value = from_validation_errors(
        [{"type": "value_error", "loc": ("workspace",), "msg": "Value error, min > max"}]
    )
    assert value.message == "workspace: min > max" and value.field == "workspace"


def test_request_id_is_echoed_only_when_usable() -> None:
    assert request_id_of({"request_id": "abc"}) == "abc"
    assert request_id_of({"request_id": 5}) is None
    assert request_id_of({"request_id": "x" * 201}) is None
    assert request_id_of([1, 2]) is None
