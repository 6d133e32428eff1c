"""The transport-agnostic core: bytes in, status and bytes out; limits, budgets, batches, observers."""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from typing import Any

import pytest

import planner
from schemas.environment import PlanRequest
from service import core
from service.errors import INTERNAL_MESSAGE
from service.settings import Settings
from tests.layering import imported_packages
from tests.scenarios import load_document, load_environment

from .helpers import assert_error, assert_valid_plan, error_body

SMALL: dict[str, Any] = {
    "robot": {"radius": 0.2, "clearance": 0.1, "speed": 0.5},
    "start": [0, 0],
    "goal": [4, 0],
    "obstacles": [{"id": "box", "shape": {"type": "rectangle", "min": [1.8, -0.5], "max": [2.2, 0.5]}}],
}


def _bytes(payload: bytes, **settings: Any) -> tuple[int, dict[str, Any]]:
    status, body = core.handle_plan_bytes(payload, settings=Settings(**settings))
    document: dict[str, Any] = json.loads(body)
    return status, document


def _polygon(n: int) -> dict[str, Any]:
    doc: dict[str, Any] = json.loads(json.dumps(SMALL))
    doc["obstacles"] = [
        {"id": "p", "shape": {"type": "polygon", "points": [[10 + i * 1e-3, 10 + (i % 2)] for i in range(n)]}}
    ]
    return doc


class Recorder:
    def __init__(self) -> None:
        self.calls: list[tuple[str, float, str]] = []

    def planned(self, algorithm: str, seconds: float, code: str) -> None:
        self.calls.append((algorithm, seconds, code))


@pytest.mark.parametrize(
    ("payload", "field"),
    [
        (b"{", None),
        (b"", None),
        (b"\xff\xfe{}", None),
        (b"[" * 100_000, None),  # deeply nested junk: the parser's nesting limit, not a crash
        (b'{"a": ' * 50_000 + b"1" + b"}" * 50_000, None),
        (b"[1, 2, 3]", None),
        (b"null", None),
        (b'{"robot": {"radius": NaN, "speed": 1}, "start": [0, 0], "goal": [1, 1]}', "robot.radius"),
        (b'{"robot": {"radius": 1, "speed": Infinity}, "start": [0, 0], "goal": [1, 1]}', "robot.speed"),
        (b'{"robot": {"radius": 1, "speed": 1}, "start": [1e400, 0], "goal": [1, 1]}', "start[0]"),
        (
            b'{"robot": {"radius": 1, "speed": 1}, "start": [1' + b"0" * 400 + b', 0], "goal": [1, 1]}',
            "start[0]",
        ),
        (
            b'{"robot": {"radius": 1, "speed": 1}, "start": [0, 0], "goal": [1, 1], '
            b'"planner": {"time_budget_ms": 1' + b"0" * 30 + b"}}",
            "planner.time_budget_ms",
        ),
    ],
)
def test_malformed_payloads_are_invalid(payload: bytes, field: str | None) -> None:
    status, doc = _bytes(payload)
    assert status == 422
    assert_error(doc, "invalid", field=field)


def test_a_body_beyond_the_limit_is_too_large() -> None:
    status, doc = _bytes(b" " * 101, max_body_bytes=100)
    assert status == 413
    assert doc == error_body("too_large", "the body has 101 bytes; this server accepts at most 100")


def million_point_polygon() -> bytes:
    """A 10^6-point polygon request (~8 MB), built as bytes (a dict of it takes seconds)."""
    points = b",".join(b"[%d,%d]" % (i, i % 2) for i in range(1_000_000))
    return (
        b'{"robot": {"radius": 0.2, "speed": 0.5}, "start": [-5, -5], "goal": [-5, 5], '
        b'"obstacles": [{"id": "p", "shape": {"type": "polygon", "points": [' + points + b"]}}]}"
    )


def test_a_million_point_polygon_is_refused_by_the_body_limit() -> None:
    status, doc = _bytes(million_point_polygon())
    assert status == 413
    assert_error(doc, "too_large")


def test_more_points_than_the_format_allows_is_too_large() -> None:
    payload = json.dumps(_polygon(10_001)).encode()
    status, doc = _bytes(payload)
    assert status == 413
    assert_error(doc, "too_large", field="obstacles[0].shape.points")


def test_configured_limits_are_413_naming_the_field() -> None:
    settings = Settings(max_obstacles=2, max_polygon_points=10)
    many = json.loads(json.dumps(SMALL))
    many["obstacles"] = [
        {"id": f"o{i}", "shape": {"type": "circle", "center": [10, 10 + i], "radius": 0.1}} for i in range(3)
    ]
    outcome = core.handle_plan(PlanRequest.model_validate(many), settings=settings)
    assert outcome.status == 413
    assert outcome.document == error_body(
        "too_large", "obstacles: 3 obstacles exceed this server's limit of 2", field="obstacles"
    )
    outcome = core.handle_plan(PlanRequest.model_validate(_polygon(11)), settings=settings)
    assert outcome.status == 413
    assert_error(outcome.document, "too_large", field="obstacles[0].shape.points")


def test_budget_defaults_to_the_servers_and_is_capped() -> None:
    settings = Settings(default_time_budget_ms=250, max_time_budget_ms=2000)
    assert core.budget_seconds(PlanRequest.model_validate(SMALL), settings) == 0.25
    own = PlanRequest.model_validate({**SMALL, "planner": {"time_budget_ms": 1500}})
    assert core.budget_seconds(own, settings) == 1.5
    greedy = PlanRequest.model_validate({**SMALL, "planner": {"time_budget_ms": 5000}})
    outcome = core.handle_plan(greedy, settings=settings)
    assert outcome.status == 422
    assert_error(outcome.document, "invalid", field="planner.time_budget_ms")


def test_blocked_start_is_reported_before_planning() -> None:
    doc = load_document("edge-start-blocked")
    outcome = core.handle_plan_object(doc, settings=Settings())
    assert outcome.status == 422
    assert_error(
        outcome.document, "start_blocked", obstacle=outcome.document["error"]["obstacle"], field="start"
    )
    assert outcome.document["error"]["obstacle"] in {o["id"] for o in doc["obstacles"]}


def test_request_id_is_echoed_in_errors() -> None:
    outcome = core.handle_plan_object({**SMALL, "robot": {"radius": -1, "speed": 1}, "request_id": "r-9"})
    assert outcome.status == 422
    assert_error(outcome.document, "invalid", field="robot.radius", request_id="r-9")


def test_internal_errors_leak_nothing(planner_raising: Callable[[BaseException], None]) -> None:
    planner_raising(RuntimeError("boom in /work/main/planner/visibility.py"))
    status, doc = _bytes(json.dumps(SMALL).encode())
    assert status == 500
    assert doc == error_body("internal", INTERNAL_MESSAGE)


def test_a_non_finite_plan_is_an_internal_error(monkeypatch: pytest.MonkeyPatch) -> None:
    import numpy as np

    from planner.model import Plan

    def plan(env: Any, **kwargs: Any) -> Plan:
        return Plan(np.array([[0.0, 0.0, 0.0], [4.0, 0.0, np.inf]]), (), "visibility", "exact")

    monkeypatch.setattr(planner, "plan", plan)
    outcome = core.handle_plan_object(SMALL, settings=Settings())
    assert outcome == (500, error_body("internal", INTERNAL_MESSAGE))


def test_budget_exceeded_is_503_timeout(planner_raising: Callable[[BaseException], None]) -> None:
    planner_raising(planner.BudgetExceeded("planning exceeded its time budget of 0.001 s"))
    recorder = Recorder()
    outcome = core.handle_plan_object(SMALL, settings=Settings(), observer=recorder)
    assert outcome == (
        503,
        error_body(
            "timeout",
            "planning did not finish within its time budget of 1000 ms; raise planner.time_budget_ms "
            "(this server allows up to 10000 ms) or simplify the environment",
        ),
    )
    assert [(a, c) for a, _, c in recorder.calls] == [("visibility", "timeout")]


def test_batch_over_the_limit_is_413() -> None:
    outcome = core.handle_batch([SMALL] * 3, settings=Settings(max_batch=2))
    assert outcome.status == 413
    assert_error(outcome.document, "too_large", field="requests")


def test_batch_bytes_rejects_a_malformed_envelope() -> None:
    status, body = core.handle_batch_bytes(b'{"requests": 5}', settings=Settings())
    assert status == 422
    assert_error(json.loads(body), "invalid", field="requests")
    status, body = core.handle_batch_bytes(b"{", settings=Settings())
    assert status == 422


def test_schemas_and_core_import_no_web_framework() -> None:
    """Layering: the core is transport-agnostic, so Zenoh can use it without FastAPI."""
    modules = ["schemas.environment", "schemas.plan", "schemas.convert", "service.core", "service.errors"]
    assert imported_packages(modules, ["fastapi", "starlette", "uvicorn", "zenoh"]) == set()


# --- with the real planners -------------------------------------------------------------------


def test_plan_bytes_plans_a_scenario() -> None:
    recorder = Recorder()
    status, body = core.handle_plan_bytes(
        json.dumps(load_document("paper-static")).encode(), settings=Settings(), observer=recorder
    )
    assert status == 200
    assert_valid_plan(load_environment("paper-static"), json.loads(body))
    assert [(a, c) for a, _, c in recorder.calls] == [("visibility", "ok")]


def _without_compute(outcome: core.Outcome) -> tuple[int, dict[str, Any]]:
    """The answer less what measures the work: its time, and its counters (a cached map's memo
    saves the second request the obstacle tests the first one made)."""
    document = dict(outcome.document)
    document.pop("compute_ms", None)
    document.pop("stats", None)
    return outcome.status, document


VALID_BODIES = [
    *(json.dumps(load_document(name)).encode() for name in ("paper-static", "paper-dynamic", "edge-empty")),
    json.dumps({**SMALL, "request_id": "\U0001f600 r", "planner": {"time_budget_ms": 5000}}).encode(),
    json.dumps({**SMALL, "start": [0, -0.0], "expect": {"big": 1e308}}).encode(),
    json.dumps({**SMALL, "start": [1.7, 0]}).encode(),  # start blocked: a planner error
    b'{"robot": {"radius": 0.2, "speed": 1}, "robot": {"radius": 0.1, "speed": 2}, "start": [0, 0], '
    b'"goal": [1, 1]}',  # a repeated key: the last one counts, in both parsers
]


@pytest.mark.parametrize("payload", VALID_BODIES, ids=range(len(VALID_BODIES)))
def test_the_one_step_parse_answers_what_parsing_then_validating_answers(payload: bytes) -> None:
    """``handle_plan_payload`` reads valid bodies in one step (Rust); the answer is the same."""
    fast = core.handle_plan_payload(payload, settings=Settings())
    slow = core.handle_plan_object(json.loads(payload), settings=Settings())
    assert _without_compute(fast) == _without_compute(slow)


def test_real_budget_runs_out_on_a_big_scene() -> None:
    doc = {**load_document("scale-1000"), "planner": {"time_budget_ms": 1}}
    outcome = core.handle_plan_object(doc, settings=Settings())
    assert outcome.status == 503
    assert_error(outcome.document, "timeout")


def test_batch_mixes_good_and_bad_items_in_order() -> None:
    good = load_document("paper-static")
    items: list[Any] = [
        {**good, "request_id": "good"},
        {**SMALL, "robot": {"radius": -1, "speed": 1}, "request_id": "bad"},
        load_document("edge-start-blocked"),
        42,
        {**load_document("edge-goal-walled"), "request_id": "walled"},
    ]
    outcome = core.handle_batch(items, settings=Settings())
    assert outcome.status == 200
    results = outcome.document["results"]
    assert [r["status"] for r in results] == ["ok", "error", "error", "error", "no_path"]
    assert results[0]["request_id"] == "good"
    assert_error(results[1], "invalid", field="robot.radius", request_id="bad")
    assert results[2]["error"]["code"] == "start_blocked"
    assert_error(results[3], "invalid")
    assert results[4]["error"]["code"] == "no_path" and results[4]["request_id"] == "walled"
    assert_valid_plan(load_environment("paper-static"), results[0])


def test_a_batch_has_one_overall_budget(monkeypatch: pytest.MonkeyPatch) -> None:
    """Ten items of 100 ms each under a 250 ms batch budget: the batch answers in about 250 ms."""
    real = planner.plan

    def slow(*args: Any, **kwargs: Any) -> Any:
        time.sleep(min(0.1, kwargs["time_budget"]))
        if kwargs["time_budget"] < 0.1:
            raise planner.BudgetExceeded("ran out")
        return real(*args, **kwargs)

    monkeypatch.setattr(planner, "plan", slow)
    settings = Settings(max_batch_budget_ms=250, prepared_maps=0)
    items = [{**SMALL, "request_id": str(i), "planner": {"time_budget_ms": 1000}} for i in range(10)]
    items.insert(5, {**SMALL, "robot": {"radius": "big", "speed": 1}, "request_id": "bad"})
    started = time.perf_counter()
    outcome = core.handle_batch(items, settings=settings)
    elapsed = time.perf_counter() - started
    assert outcome.status == 200 and elapsed < 0.6
    results = outcome.document["results"]
    codes = [r["status"] if r["status"] == "ok" else r["error"]["code"] for r in results]
    assert codes[0] == "ok" and codes[5] == "invalid"  # an invalid item is still named as such
    first_timeout = codes.index("timeout")
    assert first_timeout <= 3
    assert all(c == "timeout" for i, c in enumerate(codes[first_timeout:], first_timeout) if i != 5)
    assert results[-1] == error_body(
        "timeout",
        "the batch's overall time budget of 250 ms ran out before this item was planned; "
        "send fewer or cheaper items per batch",
        request_id="9",
    )


def test_small_static_visibility_requests_plan_inline_and_nothing_else() -> None:
    """Inline planning (on the event loop) is for work bounded by a small size, never for the
    moving obstacles' timing search, the paper's planner or big scenes."""
    settings = Settings()
    small = PlanRequest.model_validate(SMALL)
    assert core.plans_inline(small, settings)
    assert core.plans_inline(PlanRequest.model_validate(load_document("paper-static")), settings)
    assert not core.plans_inline(small, Settings(inline_max_obstacles=0))
    direction = PlanRequest.model_validate({**SMALL, "planner": {"algorithm": "direction"}})
    assert not core.plans_inline(direction, settings)
    moving = {**SMALL, "obstacles": [{**SMALL["obstacles"][0], "motion": {"velocity": [1, 0]}}]}
    assert not core.plans_inline(PlanRequest.model_validate(moving), settings)
    assert not core.plans_inline(PlanRequest.model_validate(load_document("scale-100")), settings)
    assert not core.plans_inline(PlanRequest.model_validate(_polygon(600)), settings)  # 1 obstacle


def test_the_receiving_thread_answers_bad_and_small_bodies_and_hands_on_the_rest() -> None:
    """What HTTP's event loop and Zenoh's callback do with a body (plan_here_or_read)."""
    settings = Settings()
    bad = core.plan_here_or_read(b"{", settings=settings)
    assert isinstance(bad, core.Outcome) and bad.status == 422  # HTTP's answer to malformed JSON
    small = core.plan_here_or_read(json.dumps(SMALL).encode(), settings=settings)
    assert isinstance(small, core.Outcome) and small.status == 200 and small.document["status"] == "ok"
    big = core.plan_here_or_read(json.dumps(load_document("scale-100")).encode(), settings=settings)
    assert isinstance(big, PlanRequest) and len(big.obstacles) == 100  # read once, to plan elsewhere


def test_read_plan_gives_the_request_or_the_answer_to_a_body_that_is_none() -> None:
    request = core.read_plan(json.dumps(SMALL).encode(), settings=Settings())
    assert isinstance(request, PlanRequest) and request.goal == (4.0, 0.0)
    refused = core.read_plan(b'{"robot": 1, "request_id": "r"}', settings=Settings())
    assert isinstance(refused, core.Outcome) and refused.status == 422
    assert refused.document["request_id"] == "r"
    assert core.read_plan(b"x" * 11, settings=Settings(max_body_bytes=10)).status == 413  # type: ignore[union-attr]
