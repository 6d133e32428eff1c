"""Fleets over HTTP and the CLI: ``POST /v1/fleet/plan`` (and ``.svg``), ``detour plan FLEET.json``.

Every fleet plan document seen here is validated against its wire model and its plans go through
:func:`planner.verify_fleet`; every error path asserts its status, code, field and robot.
"""

from __future__ import annotations

import copy
import json
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from planner import FleetMember
from schemas.fleet import FleetErrorDocument, FleetPlanDocument, FleetRequest
from schemas.fleet_convert import fleet_plans_from_document, to_fleet
from service import cli
from service.fleet import handle_fleet_bytes, robot_plans
from tests.fleets import assert_valid_fleet_members
from tests.scenarios import EXAMPLES, load_document

SWAP = load_document("fleet-swap")


def assert_valid_fleet_document(request: dict[str, Any], document: dict[str, Any]) -> None:
    """A valid fleet plan document whose plans together pass ``verify_fleet``."""
    doc = FleetPlanDocument.model_validate(document)
    fleet = to_fleet(FleetRequest.model_validate(request))
    assert [r.id for r in doc.robots] == [r.id for r in fleet.robots]
    plans = fleet_plans_from_document(doc)
    assert_valid_fleet_members([FleetMember(r.id, fleet.environment(r), plans[r.id]) for r in fleet.robots])
    assert doc.makespan == pytest.approx(max(r.duration for r in doc.robots))
    assert doc.sum_of_arrivals == pytest.approx(sum(r.duration for r in doc.robots))
    assert doc.lower_bounds["sum_of_arrivals"] <= doc.sum_of_arrivals + 1e-9


def assert_fleet_error(
    document: dict[str, Any], code: str, *, field: str | None, robot: str | None, obstacle: str | None = None
) -> None:
    FleetErrorDocument.model_validate(document)
    error = document["error"]
    assert (error["code"], error["field"], error.get("robot"), error["obstacle"]) == (
        code,
        field,
        robot,
        obstacle,
    )
    assert error["message"]


def test_a_fleet_plans_over_http_and_every_robot_has_its_plan(client: TestClient) -> None:
    response = client.post("/v1/fleet/plan", json={**SWAP, "request_id": "f-1"})
    assert response.status_code == 200
    document = response.json()
    assert document["status"] == "ok" and document["request_id"] == "f-1"
    assert_valid_fleet_document(SWAP, document)
    # Each robot's entry is exactly a single-robot plan document, with its id.
    for rid, plan in robot_plans(document):
        assert rid in ("east", "west") and plan["status"] == "ok" and "id" not in plan


def _with_robots(*robots: dict[str, Any]) -> dict[str, Any]:
    return {**SWAP, "robots": list(robots)}


EAST, WEST = SWAP["robots"]


@pytest.mark.parametrize(
    ("body", "code", "field", "robot", "obstacle"),
    [
        (_with_robots(), "invalid", "robots", None, None),
        ({k: v for k, v in SWAP.items() if k != "robots"}, "invalid", "robots", None, None),
        (_with_robots(EAST, EAST), "invalid", "robots", None, None),
        (_with_robots(EAST, {**WEST, "id": "south"}), "invalid", "robots", None, None),
        (_with_robots(EAST, {**WEST, "priority": 1.5}), "invalid", "robots[1].priority", None, None),
        (
            _with_robots(EAST, {**WEST, "start": [1.3, 1.6]}),
            "start_blocked",
            "robots[1].start",
            "west",
            "east",
        ),
        (_with_robots(EAST, {**WEST, "goal": [18.8, 1.6]}), "goal_blocked", "robots[1].goal", "west", "east"),
        (_with_robots(EAST, {**WEST, "goal": [5.0, 0.5]}), "goal_blocked", "robots[1].goal", "west", "south"),
        (_with_robots(EAST, {**WEST, "start": [25.0, 1.6]}), "invalid", "robots[1].start", "west", None),
    ],
    ids=[
        "empty",
        "no-robots",
        "duplicate-id",
        "id-of-an-obstacle",
        "priority-not-integer",
        "starts-overlap",
        "goals-overlap",
        "goal-in-obstacle",
        "start-outside",
    ],
)
def test_bad_fleets_are_422_naming_the_field_and_the_robot(
    client: TestClient, body: dict[str, Any], code: str, field: str, robot: str | None, obstacle: str | None
) -> None:
    response = client.post("/v1/fleet/plan", json=body)
    assert response.status_code == 422
    assert_fleet_error(response.json(), code, field=field, robot=robot, obstacle=obstacle)
    # The Zenoh payload path answers the very same document.
    status, payload = handle_fleet_bytes(json.dumps(body).encode())
    assert (status, json.loads(payload)) == (422, response.json())


def test_a_fleet_budget_that_runs_out_is_503_timeout_naming_the_robot(client: TestClient) -> None:
    body = {**load_document("fleet-scale-100-25"), "planner": {"time_budget_ms": 1}}
    response = client.post("/v1/fleet/plan", json=body)
    assert response.status_code == 503
    document = response.json()
    assert document["error"]["code"] == "timeout" and document["error"]["robot"] in {
        r["id"] for r in body["robots"]
    }


def test_a_robot_walled_in_is_no_path_naming_it(client: TestClient) -> None:
    walled = load_document("edge-goal-walled")
    body = {
        "workspace": walled.get("workspace"),
        "obstacles": walled["obstacles"],
        "robots": [
            {"id": "in", "robot": walled["robot"], "start": walled["start"], "goal": walled["goal"]},
        ],
    }
    body = {k: v for k, v in body.items() if v is not None}
    response = client.post("/v1/fleet/plan", json=body)
    assert response.status_code == 200
    assert_fleet_error(response.json(), "no_path", field=None, robot="in")
    assert response.json()["status"] == "no_path"


def test_the_fleet_picture_has_a_colour_per_robot(client: TestClient) -> None:
    response = client.post("/v1/fleet/plan.svg", json=SWAP)
    assert response.status_code == 200 and response.headers["content-type"] == "image/svg+xml"
    root = ET.fromstring(response.text)
    ns = "{http://www.w3.org/2000/svg}"
    paths = {
        e.get("data-path-of"): e.get("stroke") for e in root.iter(f"{ns}polyline") if e.get("data-path-of")
    }
    assert set(paths) == {"east", "west"} and len(set(paths.values())) == 2
    discs = [e for e in root.iter(f"{ns}g") if e.get("data-disc-of")]
    assert [d.get("data-disc-of") for d in discs] == ["east", "west"]
    assert all(d.find(f"{ns}animateTransform") is not None for d in discs)
    assert sorted(e.get("data-obstacle-id") for e in root.iter() if e.get("data-obstacle-id")) == [
        "north-east",
        "north-west",
        "south",
    ]
    bad = client.post("/v1/fleet/plan.svg", json=_with_robots(EAST, EAST))
    assert bad.status_code == 422 and bad.json()["error"]["code"] == "invalid"


def _run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, dict[str, Any], str]:
    code = cli.main(argv)
    out = capsys.readouterr()
    return code, json.loads(out.out) if out.out.strip() else {}, out.err


def test_detour_plan_detects_a_fleet_and_prints_the_fleet_plan(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    svg = tmp_path / "swap.svg"
    code, document, err = _run(["plan", str(EXAMPLES / "fleet-swap.json"), "--svg", str(svg)], capsys)
    assert code == 0, err
    assert_valid_fleet_document(SWAP, document)
    assert "fleet plan of 2 robots" not in err  # stdout carries the document; no summary without -o
    root = ET.fromstring(svg.read_text())
    assert root.get("data-robots") == "2"
    saved = tmp_path / "plan.json"
    saved.write_text(json.dumps(document))
    out = tmp_path / "again.svg"
    assert cli.main(["render", str(EXAMPLES / "fleet-swap.json"), str(saved), "-o", str(out)]) == 0
    assert out.read_text() == svg.read_text()


def test_detour_plan_of_a_bad_fleet_exits_2_naming_the_robot(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = copy.deepcopy(SWAP)
    bad["robots"][1]["start"] = [1.3, 1.6]
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(bad))
    code, document, err = _run(["plan", str(path)], capsys)
    assert code == 2
    assert_fleet_error(document, "start_blocked", field="robots[1].start", robot="west", obstacle="east")
    assert "(robot 'west')" in err and "(obstacle 'east')" in err


@st.composite
def fleet_bodies(draw: st.DrawFn) -> dict[str, Any]:
    """Small random fleet requests in a 10 m square: a few boxes, one to three robots anywhere
    (overlapping, inside boxes, now and then outside the workspace: whatever comes)."""
    # on a millimetre grid, as in tests/planner/test_fleet.py (sub-nanometre start-goal gaps trip
    # the single-robot static search)
    coord = (st.floats(0.0, 10.0) | st.floats(-1.0, 11.0)).map(lambda v: round(v, 3))
    boxes = []
    for i in range(draw(st.integers(0, 3))):
        x, y = draw(st.floats(1.0, 8.0)), draw(st.floats(1.0, 8.0))
        w, h = draw(st.floats(0.3, 2.0)), draw(st.floats(0.3, 2.0))
        boxes.append({"id": f"b{i}", "shape": {"type": "rectangle", "min": [x, y], "max": [x + w, y + h]}})
    robots = []
    for i in range(draw(st.integers(1, 3))):
        robot = {"radius": draw(st.floats(0.0, 0.4)), "clearance": draw(st.floats(0.0, 0.2)), "speed": 1.0}
        robots.append(
            {
                "id": f"r{i}",
                "robot": robot,
                "start": [draw(coord), draw(coord)],
                "goal": [draw(coord), draw(coord)],
            }
        )
    return {
        "workspace": {"min": [0, 0], "max": [10, 10]},
        "obstacles": boxes,
        "robots": robots,
        "planner": {"time_budget_ms": 1000},
    }


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(fleet_bodies())
def test_random_fleets_get_a_valid_plan_or_a_clear_error_never_a_500(body: dict[str, Any]) -> None:
    status, payload = handle_fleet_bytes(json.dumps(body).encode())
    document = json.loads(payload)
    assert status in (200, 422, 503), document
    event(document["status"] if document["status"] == "ok" else document["error"]["code"])
    if document["status"] == "ok":
        assert_valid_fleet_document(body, document)
        return
    FleetErrorDocument.model_validate(document)
    error = document["error"]
    assert error["code"] in ("invalid", "start_blocked", "goal_blocked", "no_path", "timeout")
    if error["code"] != "invalid":
        assert error.get("robot") in {r["id"] for r in body["robots"]}
    else:
        assert error["field"] and error["field"].startswith("robots[")
