"""Every HTTP endpoint and every error code, with exact statuses and bodies (FastAPI's TestClient)."""

from __future__ import annotations

import asyncio
import gc
import json
import logging
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient
from starlette.types import Message, Receive, Scope, Send

import planner
from schemas.plan import ErrorDocument, PlanDocument, ReadyDocument
from service import core
from service.errors import CODES, INTERNAL_MESSAGE
from service.metrics import Metrics
from service.middleware import ServiceMiddleware
from service.settings import Settings
from tests.scenarios import FLEET_NAMES, SCENARIO_NAMES, load_document, load_environment

from .conftest import MakeClient
from .helpers import PLANNING_HEADERS, assert_error, assert_valid_plan, error_body
from .test_core import SMALL, million_point_polygon

# --- health, readiness, metrics, docs ---------------------------------------------------------


def test_healthz(client: TestClient) -> None:
    response = client.get("/healthz")
    assert (response.status_code, response.json()) == (200, {"status": "ok"})


def test_readyz_is_ready_once_the_planners_have_warmed_up(client: TestClient) -> None:
    response = client.get("/readyz")
    assert (response.status_code, response.json()) == (200, {"status": "ready", "checks": {"planner": "ok"}})


def test_readyz_says_why_it_is_not_ready(
    make_client: MakeClient, planner_raising: Callable[[BaseException], None]
) -> None:
    planner_raising(ImportError("no planner"))
    response = make_client().get("/readyz")
    assert response.status_code == 503
    assert response.json() == {"status": "not_ready", "checks": {"planner": "unavailable (ImportError)"}}
    ReadyDocument.model_validate(response.json())


def test_the_served_app_freezes_its_start_up_state_out_of_the_collectors_sight() -> None:
    """``detour serve``'s app (``serve_app``) freezes what is alive once started, so full
    collections stop walking it (a 55-62 ms stall each under load); an app built in a program
    leaves the program's collector alone."""
    from service.app import create_app, serve_app

    gc.unfreeze()
    with TestClient(create_app(Settings())) as client:
        assert client.get("/readyz").status_code == 200 and gc.get_freeze_count() == 0
    try:
        with TestClient(serve_app()) as client:
            frozen = gc.get_freeze_count()
            assert frozen > 10_000  # the framework, the schemas and the planners at least
            assert client.post("/v1/plan", json=SMALL).status_code == 200
            assert gc.get_freeze_count() <= frozen  # requests freeze nothing (frozen objects may be freed)
    finally:
        gc.unfreeze()


def test_metrics_count_requests_by_route_and_plans_by_algorithm(client: TestClient) -> None:
    client.get("/healthz")
    client.get("/no/such/path/42")
    client.post("/v1/plan", json=load_document("edge-start-blocked"))
    response = client.get("/metrics")
    assert response.status_code == 200
    assert response.headers["content-type"].startswith("text/plain")
    text = response.text
    assert 'detour_http_requests_total{endpoint="/healthz",status="200"} 1.0' in text
    assert 'detour_http_requests_total{endpoint="unmatched",status="404"} 1.0' in text  # not the raw path
    assert 'detour_http_requests_total{endpoint="/v1/plan",status="422"} 1.0' in text
    assert 'detour_plans_total{algorithm="visibility",code="start_blocked"} 1.0' in text
    assert 'detour_plan_seconds_count{algorithm="visibility"} 1.0' in text
    assert "detour_http_in_flight 1.0" in text  # the /metrics request itself


def test_openapi_documents_every_route_with_the_scenarios_as_examples(client: TestClient) -> None:
    spec = client.get("/openapi.json").json()
    assert set(spec["paths"]) == {
        "/v1/plan",
        "/v1/plan/batch",
        "/v1/plan.svg",
        "/v1/fleet/plan",
        "/v1/fleet/plan.svg",
        "/v1/examples",
        "/v1/examples/{name}",
        "/healthz",
        "/readyz",
        "/metrics",
    }
    body = spec["paths"]["/v1/plan"]["post"]["requestBody"]["content"]["application/json"]
    assert set(body["examples"]) == set(SCENARIO_NAMES)
    fleet_body = spec["paths"]["/v1/fleet/plan"]["post"]["requestBody"]["content"]["application/json"]
    assert set(fleet_body["examples"]) == set(FLEET_NAMES)
    assert body["examples"]["paper-static"]["value"] == load_document("paper-static")
    responses = spec["paths"]["/v1/plan"]["post"]["responses"]
    assert set(responses) == {"200", "401", "408", "413", "415", "422", "431", "500", "503"}
    assert responses["422"]["content"]["application/json"]["schema"] == {
        "$ref": "#/components/schemas/ErrorDocument"
    }
    assert "bearer" in json.dumps(spec["components"]["securitySchemes"]).lower()
    assert client.get("/docs").status_code == 200


def test_examples_are_optional_and_robust(make_client: MakeClient, tmp_path: Path) -> None:
    absent = make_client(examples_dir=tmp_path / "absent").get("/openapi.json").json()
    assert "examples" not in absent["paths"]["/v1/plan"]["post"]["requestBody"]["content"]["application/json"]
    (tmp_path / "broken.json").write_text("{")
    (tmp_path / "list.json").write_text("[]")
    (tmp_path / "ok.json").write_text(json.dumps(SMALL))
    spec = make_client(examples_dir=tmp_path).get("/openapi.json").json()
    examples = spec["paths"]["/v1/plan"]["post"]["requestBody"]["content"]["application/json"]["examples"]
    assert set(examples) == {"ok"}


# --- POST /v1/plan: the error contract --------------------------------------------------------


@pytest.mark.parametrize(
    ("body", "field"),
    [
        ({**SMALL, "robot": {"radius": -1, "speed": 1}}, "robot.radius"),
        (
            {**SMALL, "obstacles": [{"id": "c", "shape": {"type": "circle", "center": [9, 9], "radius": 0}}]},
            "obstacles[0].shape.radius",
        ),
        ({**SMALL, "obstacles": [{"id": "c", "shape": {"type": "hexagon"}}]}, "obstacles[0].shape"),
        (
            {
                **SMALL,
                "obstacles": [
                    {
                        "id": "c",
                        "shape": {"type": "circle", "center": [9, 9], "radius": 1},
                        "motion": {"path": [[1, 1]], "speed": -2},
                    }
                ],
            },
            "obstacles[0].motion.speed",
        ),
        ({**SMALL, "goal": [1]}, "goal[1]"),
        ({**SMALL, "colour": "red"}, "colour"),
        ({**SMALL, "planner": {"envelope": "blob"}}, "planner.envelope"),
        ({"start": [0, 0], "goal": [1, 1]}, "robot"),
        ([1, 2], None),
        ("just a string", None),
    ],
)
def test_malformed_requests_are_422_invalid_naming_the_field(
    client: TestClient, body: Any, field: str | None
) -> None:
    response = client.post("/v1/plan", json=body)
    assert response.status_code == 422
    assert_error(response.json(), "invalid", field=field)


def test_invalid_body_has_exact_message(client: TestClient) -> None:
    response = client.post("/v1/plan", json={**SMALL, "robot": {"radius": -1, "speed": 1}})
    assert response.json() == error_body(
        "invalid", "robot.radius: Input should be greater than or equal to 0", field="robot.radius"
    )


POINT_ROBOT = {
    "robot": {"radius": 0, "clearance": 0, "speed": 1},
    "start": [1, 0.5],  # on the cell's right edge
    "goal": [2, 0],  # through the corner the two cells share
    "obstacles": [
        {"id": "a", "shape": {"type": "rectangle", "min": [0, 0], "max": [1, 1]}},
        {"id": "b", "shape": {"type": "rectangle", "min": [1, 1], "max": [2, 2]}},
    ],
    "planner": {"algorithm": "direction"},
}


def test_a_point_robot_is_accepted_and_planned(client: TestClient) -> None:
    response = client.post("/v1/plan", json=POINT_ROBOT)
    assert response.status_code == 200, response.json()
    assert response.json()["status"] == "ok"
    inside = {**POINT_ROBOT, "start": [0.5, 0.5]}
    response = client.post("/v1/plan", json=inside)
    assert response.status_code == 422
    assert_error(response.json(), "start_blocked", obstacle="a", field="start")


def test_openapi_says_radius_and_clearance_may_be_zero(client: TestClient) -> None:
    robot = client.get("/openapi.json").json()["components"]["schemas"]["RobotIn"]["properties"]
    assert robot["radius"]["minimum"] == 0 and "exclusiveMinimum" not in robot["radius"]
    assert robot["clearance"]["minimum"] == 0


def test_topology_errors_come_from_the_planner_as_422(client: TestClient) -> None:
    bow_tie = {"id": "tie", "shape": {"type": "polygon", "points": [[5, 5], [6, 6], [6, 5], [5, 6]]}}
    response = client.post("/v1/plan", json={**SMALL, "obstacles": [bow_tie]})
    assert response.status_code == 422
    assert_error(response.json(), "invalid", obstacle="tie", field="obstacles[0].shape.points")
    outside = {**SMALL, "workspace": {"min": [1, 1], "max": [9, 9]}}
    response = client.post("/v1/plan", json=outside)
    assert response.status_code == 422
    assert_error(response.json(), "invalid", field="start")


CLOSED_RING = [[5, 5], [6, 5], [6, 6], [5, 6], [5, 5]]
REPEATED_VERTEX = [[5, 5], [6, 5], [6, 5], [6, 6], [5, 6]]


@pytest.mark.parametrize("points", [CLOSED_RING, REPEATED_VERTEX], ids=["closed", "repeated"])
@pytest.mark.parametrize(
    ("algorithm", "envelope"), [("visibility", "exact"), ("visibility", "box"), ("direction", "box")]
)
def test_a_closed_ring_or_repeated_vertex_is_422_naming_the_obstacle(
    client: TestClient, points: list[list[float]], algorithm: str, envelope: str
) -> None:
    """The format calls both invalid; the exact envelope's offset curves used to raise (a 500)."""
    ring = {"id": "ring", "shape": {"type": "polygon", "points": points}}
    body = {**SMALL, "obstacles": [SMALL["obstacles"][0], ring]}
    body["planner"] = {"algorithm": algorithm, "envelope": envelope}
    response = client.post("/v1/plan", json=body)
    assert response.status_code == 422
    assert_error(response.json(), "invalid", obstacle="ring", field="obstacles[1].shape.points")


@pytest.mark.parametrize(
    ("payload", "field"),
    [
        (b"{", None),
        (b'{"robot": ', None),
        (b"[" * 100_000, None),
        (b"\xff\xfe{}", None),
        (b'{"robot": {"radius": 1, "speed": 1}, "start": [0, 0], "goal": [1, 1]} trailing', None),
        (b'{"robot": {"radius": NaN, "speed": 1}, "start": [0, 0], "goal": [1, 1]}', "robot.radius"),
        (b'{"robot": {"radius": 1, "speed": -Infinity}, "start": [0, 0], "goal": [1, 1]}', "robot.speed"),
        (b'{"robot": {"radius": 1, "speed": 1}, "start": [1e999, 0], "goal": [1, 1]}', "start[0]"),
        (
            b'{"robot": {"radius": 1, "speed": 1}, "start": [' + b"9" * 500 + b', 0], "goal": [1, 1]}',
            "start[0]",
        ),
        (
            b'{"robot": {"radius": 1, "speed": 1}, "start": [0, 0], "goal": [1, 1], "request_id": '
            + b"[" * 5000
            + b"]" * 5000
            + b"}",
            None,
        ),
    ],
)
def test_junk_bodies_are_clean_422s(client: TestClient, payload: bytes, field: str | None) -> None:
    response = client.post("/v1/plan", content=payload, headers=PLANNING_HEADERS)
    assert response.status_code == 422
    assert_error(response.json(), "invalid", field=field)


def test_a_body_must_be_json(client: TestClient) -> None:
    response = client.post("/v1/plan", content=json.dumps(SMALL))
    assert response.status_code == 415
    assert response.json() == error_body(
        "unsupported_media_type",
        "the body has no Content-Type; this endpoint takes application/json "
        "(send 'Content-Type: application/json')",
    )
    response = client.post("/v1/plan")
    assert response.json() == error_body("invalid", "a JSON request body is required")


@pytest.mark.parametrize("name", ["edge-start-blocked", "edge-goal-blocked"])
def test_blocked_start_or_goal_is_422_naming_the_obstacle(client: TestClient, name: str) -> None:
    doc = load_document(name)
    response = client.post("/v1/plan", json={**doc, "request_id": name})
    assert response.status_code == 422
    body = response.json()
    code = doc["expect"]["error"]
    obstacle = body["error"]["obstacle"]
    assert obstacle in {o["id"] for o in doc["obstacles"]}
    assert_error(body, code, obstacle=obstacle, field=code.split("_")[0], request_id=name)
    assert repr(obstacle) in body["error"]["message"]


def test_body_beyond_the_limit_is_413(make_client: MakeClient) -> None:
    client = make_client(max_body_bytes=1000)
    response = client.post("/v1/plan", content=b" " * 1001, headers=PLANNING_HEADERS)
    assert response.status_code == 413
    assert response.json() == error_body(
        "too_large", "the body has 1001 bytes; this server accepts at most 1000"
    )


def test_a_chunked_body_beyond_the_limit_is_413(make_client: MakeClient) -> None:
    client = make_client(max_body_bytes=1000)

    def chunks() -> Iterator[bytes]:
        for _ in range(20):
            yield b" " * 100

    response = client.post("/v1/plan", content=chunks(), headers=PLANNING_HEADERS)
    assert response.status_code == 413
    assert response.json() == error_body(
        "too_large", "the body has more bytes; this server accepts at most 1000"
    )


def test_a_chunked_body_within_the_limit_is_read_whole(client: TestClient) -> None:
    payload = json.dumps({**SMALL, "robot": {"radius": -1, "speed": 1}}).encode()

    def chunks() -> Iterator[bytes]:
        for i in range(0, len(payload), 7):
            yield payload[i : i + 7]

    response = client.post("/v1/plan", content=chunks(), headers=PLANNING_HEADERS)
    assert_error(response.json(), "invalid", field="robot.radius")


def test_million_point_polygon_is_413(client: TestClient) -> None:
    response = client.post("/v1/plan", content=million_point_polygon(), headers=PLANNING_HEADERS)
    assert response.status_code == 413
    assert_error(response.json(), "too_large")


def test_environment_beyond_configured_limits_is_413(make_client: MakeClient) -> None:
    client = make_client(max_obstacles=1, max_polygon_points=4)
    two = {**SMALL, "obstacles": [{**SMALL["obstacles"][0], "id": f"box{i}"} for i in range(2)]}
    response = client.post("/v1/plan", json=two)
    assert response.status_code == 413
    assert response.json() == error_body(
        "too_large", "obstacles: 2 obstacles exceed this server's limit of 1", field="obstacles"
    )
    pentagon = {
        "id": "p",
        "shape": {"type": "polygon", "points": [[9, 9], [10, 9], [10.5, 10], [10, 11], [9, 11]]},
    }
    response = client.post("/v1/plan", json={**SMALL, "obstacles": [pentagon]})
    assert response.status_code == 413
    assert_error(response.json(), "too_large", field="obstacles[0].shape.points")


def test_more_obstacles_than_the_format_allows_is_413(make_client: MakeClient) -> None:
    client = make_client(max_body_bytes=10_000_000)
    circle = {"id": "", "shape": {"type": "circle", "center": [50, 50], "radius": 0.1}}
    many = {**SMALL, "obstacles": [{**circle, "id": f"c{i}"} for i in range(20_001)]}
    response = client.post("/v1/plan", json=many)
    assert response.status_code == 413
    assert_error(response.json(), "too_large", field="obstacles")


def test_budget_beyond_the_servers_cap_is_422(make_client: MakeClient) -> None:
    client = make_client(max_time_budget_ms=500)
    response = client.post("/v1/plan", json={**SMALL, "planner": {"time_budget_ms": 501}})
    assert response.status_code == 422
    assert_error(response.json(), "invalid", field="planner.time_budget_ms")


def test_timeout_is_503(client: TestClient) -> None:
    response = client.post("/v1/plan", json={**load_document("scale-1000"), "planner": {"time_budget_ms": 1}})
    assert response.status_code == 503
    assert_error(response.json(), "timeout")


def test_timeout_body_is_exact(client: TestClient, planner_raising: Callable[[BaseException], None]) -> None:
    planner_raising(planner.BudgetExceeded("planning exceeded its time budget of 0.001 s"))
    response = client.post("/v1/plan", json={**SMALL, "request_id": "t", "planner": {"time_budget_ms": 250}})
    assert response.status_code == 503
    assert response.json() == error_body(
        "timeout",
        "planning did not finish within its time budget of 250 ms; raise planner.time_budget_ms "
        "(this server allows up to 10000 ms) or simplify the environment",
        request_id="t",
    )


def test_internal_errors_are_500_without_internals(
    client: TestClient, planner_raising: Callable[[BaseException], None]
) -> None:
    planner_raising(ZeroDivisionError("/work/main/planner/visibility.py: line 12"))
    response = client.post("/v1/plan", json=SMALL)
    assert response.status_code == 500
    assert response.json() == error_body("internal", INTERNAL_MESSAGE)
    assert "/work" not in response.text and "Traceback" not in response.text


def test_no_path_is_200_with_the_error_object(client: TestClient) -> None:
    response = client.post("/v1/plan", json=load_document("edge-goal-walled"))
    assert response.status_code == 200
    assert_error(response.json(), "no_path", obstacle=response.json()["error"]["obstacle"])
    assert response.json()["status"] == "no_path"


def test_a_plan_echoes_its_request_id(client: TestClient) -> None:
    response = client.post("/v1/plan", json={**load_document("paper-static"), "request_id": "abc"})
    assert response.status_code == 200
    assert response.json()["request_id"] == "abc"
    assert_valid_plan(load_environment("paper-static"), response.json())


def test_unknown_routes_and_methods(client: TestClient) -> None:
    response = client.get("/v2/plan")
    assert (response.status_code, response.json()) == (404, error_body("not_found", "Not Found"))
    response = client.get("/v1/plan")
    assert (response.status_code, response.json()) == (
        405,
        error_body("method_not_allowed", "Method Not Allowed"),
    )
    ErrorDocument.model_validate(response.json())


def test_post_v1_plan_is_served_ahead_of_fastapi_and_answers_as_the_documented_route(
    make_client: MakeClient,
) -> None:
    """The direct route (service.http.direct_routes) comes first; an app without it — the FastAPI
    route alone, the one OpenAPI documents — answers every kind of request the same."""
    from service.http import direct_routes

    direct = make_client(api_token="s3cret")
    first = direct.app.router.routes[0]  # type: ignore[attr-defined]
    assert (first.path, first.methods) == (direct_routes()[0].path, {"POST"})
    documented = make_client(api_token="s3cret")
    routes = documented.app.router.routes  # type: ignore[attr-defined]
    routes[:] = [r for r in routes if type(r).__name__ != "_DirectRoute"]
    ok = {"Authorization": "Bearer s3cret"}
    cases: list[tuple[str, dict[str, Any], dict[str, str]]] = [
        ("POST", {"json": {**SMALL, "request_id": "a"}}, ok),
        ("POST", {"json": load_document("paper-dynamic")}, ok),
        ("POST", {"json": load_document("edge-start-blocked")}, ok),
        ("POST", {"json": {**SMALL, "robot": {"radius": "0.2", "speed": 1}}}, ok),
        ("POST", {"content": b"{nope"}, {**ok, "content-type": "application/json"}),
        ("POST", {"content": b"x", "headers": {"content-type": "text/plain"}}, ok),
        ("POST", {"json": SMALL}, {}),
        ("POST", {"json": SMALL}, {"Authorization": "Bearer wrong"}),
        ("GET", {}, ok),
        ("PUT", {"json": SMALL}, ok),
    ]
    for method, kwargs, headers in cases:
        extra = kwargs.pop("headers", {})
        answers = [
            c.request(method, "/v1/plan", headers={**headers, **extra}, **kwargs)
            for c in (direct, documented)
        ]
        (a, b) = answers
        assert a.status_code == b.status_code, (method, kwargs, a.text, b.text)
        assert a.headers.get("content-type") == b.headers.get("content-type")
        assert a.headers.get("allow") == b.headers.get("allow")
        assert a.headers.get("www-authenticate") == b.headers.get("www-authenticate")
        da, db = a.json(), b.json()
        for d in (da, db):
            d.pop("compute_ms", None)
            d.pop("stats", None)
        assert da == db, (method, kwargs)
    text = direct.get("/metrics").text
    assert 'detour_http_requests_total{endpoint="/v1/plan",status="200"}' in text  # the route's template


# --- auth and CORS ----------------------------------------------------------------------------


def test_bearer_token_guards_every_v1_route(make_client: MakeClient) -> None:
    client = make_client(api_token="s3cret")
    unauthorized = error_body("unauthorized", "this server needs 'Authorization: Bearer <token>'")
    for headers in (
        {},
        {"Authorization": "Bearer wrong"},
        {"Authorization": "Basic s3cret"},
        {"Authorization": "s3cret"},
    ):
        for path in ("/v1/plan", "/v1/plan/batch"):
            response = client.post(path, json=SMALL, headers=headers)
            assert (response.status_code, response.json()) == (401, unauthorized), (path, headers)
            assert response.headers["www-authenticate"] == "Bearer"
    ok = {"Authorization": "Bearer s3cret"}
    response = client.post("/v1/plan", json={**SMALL, "robot": {"radius": -1, "speed": 1}}, headers=ok)
    assert response.status_code == 422  # past the guard
    response = client.post("/v1/plan/batch", json={"requests": [42]}, headers=ok)
    assert response.status_code == 200
    for path in ("/healthz", "/readyz", "/metrics", "/openapi.json"):
        assert client.get(path).status_code in (200, 503), path  # open


def test_cors_is_off_unless_configured(make_client: MakeClient) -> None:
    origin = {"Origin": "https://fleet.example"}
    assert "access-control-allow-origin" not in make_client().get("/healthz", headers=origin).headers
    client = make_client(cors_origins=["https://fleet.example"])
    assert (
        client.get("/healthz", headers=origin).headers["access-control-allow-origin"]
        == "https://fleet.example"
    )
    preflight = client.options(
        "/v1/plan",
        headers={
            **origin,
            "Access-Control-Request-Method": "POST",
            "Access-Control-Request-Headers": "authorization",
        },
    )
    assert preflight.status_code == 200
    other = client.get("/healthz", headers={"Origin": "https://evil.example"})
    assert "access-control-allow-origin" not in other.headers


# --- batch ------------------------------------------------------------------------------------


def test_batch_of_failures_keeps_order_and_ids(client: TestClient) -> None:
    items = [
        {**SMALL, "robot": {"radius": -1, "speed": 1}, "request_id": "a"},
        load_document("edge-goal-blocked"),
        "junk",
        {
            **SMALL,
            "obstacles": [
                {"id": "t", "shape": {"type": "polygon", "points": [[5, 5], [6, 6], [6, 5], [5, 6]]}}
            ],
        },
    ]
    response = client.post("/v1/plan/batch", json={"requests": items})
    assert response.status_code == 200
    results = response.json()["results"]
    assert [r["error"]["code"] for r in results] == ["invalid", "goal_blocked", "invalid", "invalid"]
    assert_error(results[0], "invalid", field="robot.radius", request_id="a")
    assert_error(results[2], "invalid")
    assert results[3]["error"]["obstacle"] == "t"


def test_batch_mixes_plans_and_failures(client: TestClient) -> None:
    items = [
        load_document("paper-static"),
        {"robot": 1},
        load_document("edge-goal-walled"),
        load_document("paper-dynamic"),
    ]
    response = client.post("/v1/plan/batch", json={"requests": items})
    assert response.status_code == 200
    results = response.json()["results"]
    assert [r["status"] for r in results] == ["ok", "error", "no_path", "ok"]
    assert_valid_plan(load_environment("paper-static"), results[0])
    assert_valid_plan(load_environment("paper-dynamic"), results[3])


def test_batch_limits(make_client: MakeClient) -> None:
    client = make_client(max_batch=2)
    response = client.post("/v1/plan/batch", json={"requests": [1, 2, 3]})
    assert response.status_code == 413
    assert response.json() == error_body(
        "too_large", "requests: 3 requests exceed this server's batch limit of 2", field="requests"
    )
    response = client.post("/v1/plan/batch", json={"requests": []})
    assert response.status_code == 422
    assert_error(response.json(), "invalid", field="requests")
    response = client.post("/v1/plan/batch", json=[SMALL])
    assert response.status_code == 422


# --- middleware: load shedding, log records, in-flight ----------------------------------------


def test_overload_is_503_with_retry_after() -> None:
    async def never(scope: Scope, receive: Receive, send: Send) -> None:
        raise AssertionError("not reached")

    middleware = ServiceMiddleware(never, max_body_bytes=100, max_in_flight=1, metrics=Metrics())
    middleware.in_flight = 1  # one request already being handled
    sent: list[Message] = []

    async def receive() -> Message:
        return {"type": "http.request", "body": b"", "more_body": False}

    async def send(message: Message) -> None:
        sent.append(message)

    scope: Scope = {"type": "http", "method": "POST", "path": "/v1/plan", "headers": []}
    asyncio.run(middleware(scope, receive, send))
    assert sent[0]["status"] == 503 and (b"retry-after", b"1") in sent[0]["headers"]
    assert json.loads(sent[1]["body"]) == error_body("overloaded", "the server is busy; retry shortly")
    assert middleware.in_flight == 1


def test_planning_threads_are_limited(make_client: MakeClient) -> None:
    import anyio.to_thread

    client = make_client(planning_threads=3)
    tokens = client.portal.call(lambda: anyio.to_thread.current_default_thread_limiter().total_tokens)  # type: ignore[union-attr]
    assert tokens == 3


def test_a_small_plan_skips_the_thread_hop_and_answers_the_same(
    make_client: MakeClient, monkeypatch: pytest.MonkeyPatch
) -> None:
    import anyio.to_thread

    hops: list[object] = []
    run_sync = anyio.to_thread.run_sync

    async def counting(func: Any, *args: Any, **kwargs: Any) -> Any:
        hops.append(func)
        return await run_sync(func, *args, **kwargs)

    monkeypatch.setattr(anyio.to_thread, "run_sync", counting)
    moving = {**SMALL, "obstacles": [{**SMALL["obstacles"][0], "motion": {"velocity": [0, 1], "until": 1}}]}
    answers = []
    for inline in (32, 0):
        client = make_client(inline_max_obstacles=inline)
        hops.clear()
        answers.append([client.post("/v1/plan", json=body).json() for body in (SMALL, moving)])
        assert len(hops) == (1 if inline else 2)  # only the moving obstacle's plan hopped, at 32
    for a, b in zip(*answers, strict=True):
        assert a.pop("compute_ms") > 0 and b.pop("compute_ms") > 0
        # The work counters differ: the second client's map was cached with its memo filled.
        assert a.pop("stats").keys() == b.pop("stats").keys()
        assert a == b


def test_health_is_never_shed(make_client: MakeClient) -> None:
    client = make_client(max_in_flight=1)
    middleware = client.app.middleware_stack  # type: ignore[attr-defined]
    while not isinstance(middleware, ServiceMiddleware):
        middleware = middleware.app
    middleware.in_flight = 5
    assert client.get("/healthz").status_code == 200
    response = client.post("/v1/plan", json=SMALL)
    assert response.status_code == 503
    assert response.headers["retry-after"] == "1"
    assert_error(response.json(), "overloaded")


def test_each_request_is_logged_once_with_its_figures(
    client: TestClient, caplog: pytest.LogCaptureFixture
) -> None:
    with caplog.at_level(logging.INFO, logger="service.middleware"):
        client.post("/v1/plan", json=load_document("edge-start-blocked"))
    records = [r for r in caplog.records if r.name == "service.middleware"]
    assert len(records) == 1
    record: Any = records[0]
    assert (record.method, record.path, record.status) == ("POST", "/v1/plan", 422)
    assert record.duration_ms > 0
    assert record.getMessage().startswith("POST /v1/plan 422 ")


def test_a_plan_logs_its_compute_time(client: TestClient, caplog: pytest.LogCaptureFixture) -> None:
    with caplog.at_level(logging.INFO, logger="service.middleware"):
        client.post("/v1/plan", json=load_document("paper-static"))
    record: Any = next(r for r in caplog.records if r.name == "service.middleware")
    assert record.status == 200 and isinstance(record.compute_ms, float) and record.compute_ms > 0
    assert "(plan " in record.getMessage()


def test_a_trajectory_motion_is_planned_and_a_misplaced_first_point_is_a_422_naming_it(
    client: TestClient,
) -> None:
    mover = {
        "id": "r1",
        "shape": {"type": "circle", "center": [5, 0], "radius": 0.3},
        "motion": {"trajectory": [[5, 0, 0], [5, 0, 2], [5, 10, 12]]},
    }
    body = {"robot": {"radius": 0.3, "speed": 1}, "start": [0, 5], "goal": [10, 5], "obstacles": [mover]}
    response = client.post("/v1/plan", json=body)
    assert response.status_code == 200 and response.json()["status"] == "ok"
    moved = {**mover, "motion": {"trajectory": [[5, 1, 0], [5, 10, 9]]}}
    response = client.post("/v1/plan", json={**body, "obstacles": [mover, {**moved, "id": "r2"}]})
    assert response.status_code == 422
    assert_error(response.json(), "invalid", obstacle="r2", field="obstacles[1].motion.trajectory[0]")
    late = {**mover, "motion": {"trajectory": [[5, 0, 1], [5, 10, 9]]}}
    response = client.post("/v1/plan", json={**body, "obstacles": [late]})
    assert response.status_code == 422
    assert_error(response.json(), "invalid", field="obstacles[0].motion.trajectory")


# --- strings that no UTF-8 document can hold ---------------------------------------------------


@pytest.mark.parametrize(
    ("payload", "field"),
    [
        (
            b'{"robot": {"radius": 0.2, "speed": 1}, "start": [0, 0], "goal": [1, 1], '
            b'"request_id": "\\udfff"}',
            "request_id",
        ),
        (
            b'{"robot": {"radius": 0.2, "speed": 1}, "start": [0, 0], "goal": [1, 1], "name": "a\\ud800b"}',
            "name",
        ),
        (
            b'{"robot": {"radius": 0.2, "speed": 1}, "start": [0, 0], "goal": [5, 5], "obstacles": '
            b'[{"id": "\\udfff", "shape": {"type": "circle", "center": [2, 2], "radius": 0.5}}]}',
            "obstacles[0].id",
        ),
        (b'{"robot": {"radius": 0.2, "speed": 1}, "start": [0, 0], "goal": [1, 1], "\\udfff": 1}', None),
    ],
    ids=["request_id", "name", "obstacle_id", "unknown_key"],
)
def test_a_lone_surrogate_is_422_on_both_transports(
    client: TestClient, payload: bytes, field: str | None
) -> None:
    """Rejected naming the field; a key that cannot be named is written with U+FFFD in the message."""
    response = client.post("/v1/plan", content=payload, headers=PLANNING_HEADERS)
    assert response.status_code == 422
    document = response.json()
    assert_error(document, "invalid", field=field)
    status, body = core.handle_plan_bytes(payload, settings=Settings())
    assert (status, json.loads(body)) == (422, document)
    batch = client.post(
        "/v1/plan/batch", content=b'{"requests": [' + payload + b"]}", headers=PLANNING_HEADERS
    )
    assert batch.status_code == 200
    assert batch.json()["results"] == [document]


# --- strict JSON types; JSON bodies only; every error reported -----------------------------------


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"robot": {"radius": "0.2", "speed": 0.5}}, "robot.radius"),
        ({"robot": {"radius": 0.2, "speed": True}}, "robot.speed"),
        ({"start": [True, False]}, "start[0]"),
        ({"goal": ["4", 0]}, "goal[0]"),
        ({"planner": {"time_budget_ms": True}}, "planner.time_budget_ms"),
        ({"planner": {"time_budget_ms": 100.0}}, "planner.time_budget_ms"),
        ({"planner": {"time_budget_ms": "100"}}, "planner.time_budget_ms"),
        ({"request_id": 5}, "request_id"),
        (
            {"obstacles": [{"id": "c", "shape": {"type": "circle", "center": [2, 2], "radius": "1"}}]},
            "obstacles[0].shape.radius",
        ),
    ],
)
def test_wire_types_are_strict_json(client: TestClient, change: dict[str, Any], field: str) -> None:
    """A string is not a number, a boolean is not 1, an integer field takes no fraction."""
    body = json.dumps({**SMALL, **change}).encode()
    response = client.post("/v1/plan", content=body, headers=PLANNING_HEADERS)
    assert response.status_code == 422
    assert_error(response.json(), "invalid", field=field)
    status, answer = core.handle_plan_bytes(body, settings=Settings())
    assert (status, json.loads(answer)) == (422, response.json())


def test_integers_are_still_numbers(client: TestClient) -> None:
    body = {**SMALL, "robot": {"radius": 1, "clearance": 0, "speed": 2}, "start": [0, 0], "goal": [5, 0]}
    assert client.post("/v1/plan", json={**body, "obstacles": []}).status_code == 200


@pytest.mark.parametrize(
    "content_type",
    ["text/plain", "application/x-www-form-urlencoded", "multipart/form-data; boundary=x", "text/json"],
)
@pytest.mark.parametrize("path", ["/v1/plan", "/v1/plan/batch", "/v1/plan.svg"])
def test_a_body_not_declared_as_json_is_415_naming_its_type(
    client: TestClient, content_type: str, path: str
) -> None:
    response = client.post(path, content=json.dumps(SMALL), headers={"content-type": content_type})
    assert response.status_code == 415
    media_type = content_type.partition(";")[0]
    assert response.json() == error_body(
        "unsupported_media_type",
        f"the body is declared as {media_type!r}; this endpoint takes application/json "
        "(send 'Content-Type: application/json')",
    )
    ErrorDocument.model_validate(response.json())


def test_json_media_types_are_accepted(client: TestClient) -> None:
    for content_type in ("application/json", "application/json; charset=utf-8", "application/vnd.x+json"):
        response = client.post("/v1/plan", content=json.dumps(SMALL), headers={"content-type": content_type})
        assert response.status_code == 200, content_type


def test_every_validation_error_of_a_body_is_reported(client: TestClient) -> None:
    body = {
        "robot": {"radius": "0.2", "speed": 0.5},
        "start": [True, 0],
        "goal": [4, 0],
        "planner": {"time_budget_ms": True},
        "colour": "red",
    }
    response = client.post("/v1/plan", json=body)
    assert response.status_code == 422
    document = response.json()
    ErrorDocument.model_validate(document)
    error = document["error"]
    assert [e["field"] for e in error["errors"]] == [
        "robot.radius",
        "start[0]",
        "planner.time_budget_ms",
        "colour",
    ]
    assert error["field"] == "robot.radius"
    assert error["message"] == (
        "robot.radius: Input should be a valid number (and 3 more errors, listed in 'errors')"
    )
    assert error["errors"][3] == {"field": "colour", "message": "colour: Extra inputs are not permitted"}
    status, answer = core.handle_plan_bytes(json.dumps(body).encode(), settings=Settings())
    assert (status, json.loads(answer)) == (422, document)


def test_a_picture_of_a_scene_without_extent_is_drawn(client: TestClient) -> None:
    """A plan that starts at its goal with a tiny robot has no extent in float64 (was a 500)."""
    body = {"robot": {"radius": 1e-300, "speed": 1}, "start": [1e6, 1e6], "goal": [1e6, 1e6]}
    response = client.post("/v1/plan.svg", json=body)
    assert response.status_code == 200
    assert response.text.startswith("<svg")


# --- one source of truth for error codes; OpenAPI for generated clients ---------------------------


def test_every_error_code_is_in_the_one_list() -> None:
    import typing

    from schemas.plan import ErrorCode
    from service.cli import EXIT_CODES
    from service.errors import CODES, ERROR_TABLE, HTTP_STATUS_CODES

    assert set(typing.get_args(ErrorCode)) == set(CODES)
    assert {kind.code for kind in ERROR_TABLE.values()} | set(HTTP_STATUS_CODES.values()) <= set(CODES)
    assert set(EXIT_CODES) <= set(CODES)


def test_openapi_operation_ids_and_error_statuses(client: TestClient) -> None:
    spec = client.get("/openapi.json").json()
    ids = {
        (path, method): operation["operationId"]
        for path, item in spec["paths"].items()
        for method, operation in item.items()
    }
    assert ids[("/v1/plan", "post")] == "plan"
    assert ids[("/v1/plan/batch", "post")] == "planBatch"
    assert ids[("/v1/plan.svg", "post")] == "planSvg"
    assert ids[("/v1/examples/{name}", "get")] == "getExample"
    for path in ("/v1/plan", "/v1/plan/batch", "/v1/plan.svg"):
        responses = spec["paths"][path]["post"]["responses"]
        for status in ("401", "408", "413", "415", "422", "431", "500", "503"):
            assert status in responses, (path, status)
            schema = responses[status]["content"]["application/json"]["schema"]
            assert schema == {"$ref": "#/components/schemas/ErrorDocument"}
    assert "`timeout`" in spec["paths"]["/v1/plan"]["post"]["responses"]["503"]["description"]
    assert "`overloaded`" in spec["paths"]["/v1/plan"]["post"]["responses"]["503"]["description"]


def test_metrics_have_process_metrics_request_durations_and_no_created_series(client: TestClient) -> None:
    assert client.post("/v1/plan", json=SMALL).status_code == 200
    text = client.get("/metrics").text
    assert "process_resident_memory_bytes " in text and "process_cpu_seconds_total " in text
    assert 'detour_http_request_duration_seconds_count{endpoint="/v1/plan",status="200"} 1.0' in text
    assert "_created" not in text


UNIT_WORDS = ("metres", "seconds", "milliseconds", "metres per second", "count", "statistics", "no unit")
"""What a numeric field's description must name: its unit, that it counts (search statistics), or
that it has none (a fleet robot's ``priority`` is a rank)."""


def _numeric(schema: dict[str, Any]) -> bool:
    """Does a JSON schema (a property's) hold numbers, directly or in its items?"""
    if schema.get("type") in ("number", "integer"):
        return True
    parts = [*schema.get("anyOf", []), *schema.get("oneOf", []), *schema.get("prefixItems", [])]
    if isinstance(schema.get("items"), dict):
        parts.append(schema["items"])
    if isinstance(schema.get("additionalProperties"), dict):
        parts.append(schema["additionalProperties"])
    return any(_numeric(p) for p in parts)


def test_openapi_gives_the_unit_of_every_numeric_field(client: TestClient) -> None:
    schemas = client.get("/openapi.json").json()["components"]["schemas"]
    missing = [
        f"{name}.{prop}"
        for name, component in schemas.items()
        for prop, schema in component.get("properties", {}).items()
        if _numeric(schema) and not any(word in schema.get("description", "") for word in UNIT_WORDS)
    ]
    assert missing == []
    velocity = schemas["VelocityMotionIn"]["properties"]["velocity"]["description"]
    assert "metres per second" in velocity


def test_openapi_examples_are_valid_documents(client: TestClient) -> None:
    schemas = client.get("/openapi.json").json()["components"]["schemas"]
    (plan,) = schemas["PlanDocument"]["examples"]
    (error,) = schemas["ErrorDocument"]["examples"]
    PlanDocument.model_validate(plan)
    ErrorDocument.model_validate(error)
    assert error["error"]["code"] in CODES


def test_every_operation_lists_its_error_statuses_with_the_one_error_schema(client: TestClient) -> None:
    paths = client.get("/openapi.json").json()["paths"]
    for path, item in paths.items():
        for method, operation in item.items():
            statuses = {"408", "431", "500"} | ({"401", "503"} if path.startswith("/v1/") else set())
            assert statuses <= set(operation["responses"]), (path, method)
            for status in statuses:
                content = operation["responses"][status]["content"]["application/json"]
                assert content["schema"] == {"$ref": "#/components/schemas/ErrorDocument"}, (path, status)
