"""Every scenario file posted as it is: a plan the verifier accepts, ``no_path``, or its expected error."""

from __future__ import annotations

from typing import Any

import pytest
import shapely
from fastapi.testclient import TestClient

from tests.scenarios import SCENARIO_NAMES, load_document, load_environment

from .conftest import MakeClient
from .helpers import assert_error, assert_valid_plan

STATUS = {"invalid": 422, "start_blocked": 422, "goal_blocked": 422}
BLOCKED_POINT = {"start_blocked": "start", "goal_blocked": "goal"}


def _shape(shape: dict[str, Any]) -> shapely.Geometry:
    if shape["type"] == "rectangle":
        return shapely.box(*shape["min"], *shape["max"])
    if shape["type"] == "circle":
        return shapely.Point(shape["center"]).buffer(shape["radius"], quad_segs=64)
    return shapely.Polygon(shape["points"])


def _blocking_obstacle(document: dict[str, Any], point: str) -> str:
    """The one obstacle closer to ``document[point]`` than radius + clearance, found with GEOS on
    the file itself (not from the answer under test)."""
    robot = document["robot"]
    reach = robot["radius"] + robot.get("clearance", 0.0)
    where = shapely.Point(document[point])
    [blocking] = [o["id"] for o in document["obstacles"] if _shape(o["shape"]).distance(where) < reach]
    return str(blocking)


def _expected_error(document: dict[str, Any], code: str) -> dict[str, str | None]:
    """``obstacle`` and ``field`` of the error the file expects, derived from the file alone."""
    if code in BLOCKED_POINT:
        point = BLOCKED_POINT[code]
        return {"obstacle": _blocking_obstacle(document, point), "field": point}
    return {"obstacle": None, "field": None}  # no_path blames no one obstacle, and no field


def _check(client: TestClient, name: str, body: dict[str, object]) -> None:
    document = load_document(name)
    expect = document.get("expect", {})
    response = client.post("/v1/plan", json=body)
    result = response.json()
    if "error" in expect:
        assert response.status_code == STATUS[expect["error"]], result
        assert_error(result, expect["error"], **_expected_error(document, expect["error"]))
    elif expect.get("reachable", True):
        assert response.status_code == 200 and result["status"] == "ok", result
        assert_valid_plan(load_environment(name), result)
    else:
        assert response.status_code == 200 and result["status"] == "no_path", result
        assert_error(result, "no_path", **_expected_error(document, "no_path"))


@pytest.mark.parametrize("name", SCENARIO_NAMES)
def test_scenario_posted_as_is(make_client: MakeClient, name: str) -> None:
    # The 1,000-obstacle scene takes about a second on a 2-core machine: the server (not the
    # request) is given a default budget that leaves room for a slow CI machine.
    client = make_client(default_time_budget_ms=10_000) if name.startswith("scale-") else make_client()
    _check(client, name, load_document(name))


@pytest.mark.parametrize("name", [n for n in SCENARIO_NAMES if not n.startswith("scale-")])
def test_scenario_with_the_papers_planner(client: TestClient, name: str) -> None:
    _check(client, name, {**load_document(name), "planner": {"algorithm": "direction"}})
