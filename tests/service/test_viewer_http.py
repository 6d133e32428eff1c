"""The viewer's routes over HTTP (in-process): ``/v1/plan.svg``, ``/v1/examples``, ``/`` and its files.

``/v1/plan.svg`` must fail exactly as ``/v1/plan`` does — same status, same document — because it is
the same core behind it; every error case below is asked of both.
"""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

from schemas.plan import ErrorDocument
from service.viewer import SVG_MEDIA_TYPE
from tests.scenarios import EXAMPLES, FLEET_NAMES, SCENARIO_NAMES, load_document

from .helpers import PLANNING_HEADERS, error_body

MakeClient = Callable[..., TestClient]
DIRECTION = {"algorithm": "direction"}


@pytest.fixture
def viewer_client(make_client: MakeClient) -> TestClient:
    return make_client()


def obstacle_ids(svg: str) -> list[str]:
    root = ET.fromstring(svg)
    return [e.get("data-obstacle-id", "") for e in root.iter() if e.get("data-obstacle-id") is not None]


def test_plan_svg_is_a_picture_of_the_plan(viewer_client: TestClient) -> None:
    body = {**load_document("paper-partial"), "planner": DIRECTION}
    response = viewer_client.post("/v1/plan.svg", json=body)
    assert response.status_code == 200
    assert response.headers["content-type"] == "image/svg+xml"
    assert response.headers["x-detour-status"] == "ok"
    root = ET.fromstring(response.text)
    assert sorted(obstacle_ids(response.text)) == sorted(o["id"] for o in body["obstacles"])
    plan = viewer_client.post("/v1/plan", json=body).json()
    assert len([e for e in root.iter() if e.get("class") == "wait"]) == len(plan["waits"]) >= 1
    assert [e for e in root.iter() if e.get("id") == "path"]


@pytest.mark.parametrize(
    ("body", "settings"),
    [
        pytest.param(
            {**load_document("paper-static"), "robot": {"radius": -1, "speed": 1}}, {}, id="invalid"
        ),
        pytest.param(load_document("edge-start-blocked"), {}, id="start_blocked"),
        pytest.param(load_document("edge-goal-blocked"), {}, id="goal_blocked"),
        pytest.param({**load_document("paper-static"), "surprise": 1}, {}, id="unknown-key"),
        pytest.param(load_document("paper-static"), {"max_obstacles": 2}, id="too_large"),
        pytest.param(
            {**load_document("paper-static"), "planner": {"time_budget_ms": 60_000}},
            {},
            id="budget-above-cap",
        ),
        pytest.param({**load_document("paper-static"), "request_id": 7}, {}, id="bad-request-id"),
    ],
)
def test_plan_svg_errors_are_those_of_plan(
    make_client: MakeClient, body: dict[str, Any], settings: dict[str, Any]
) -> None:
    client = make_client(**settings)
    expected = client.post("/v1/plan", json=body)
    response = client.post("/v1/plan.svg", json=body)
    assert expected.status_code != 200
    assert (response.status_code, response.json()) == (expected.status_code, expected.json())
    assert response.headers["content-type"] == "application/json"
    ErrorDocument.model_validate(response.json())


@pytest.mark.parametrize("content", [b"{nope", b"", b"[]", b'"x"'])
def test_plan_svg_refuses_a_body_that_is_no_request_as_plan_does(
    viewer_client: TestClient, content: bytes
) -> None:
    expected = viewer_client.post("/v1/plan", content=content, headers=PLANNING_HEADERS)
    response = viewer_client.post("/v1/plan.svg", content=content, headers=PLANNING_HEADERS)
    assert (response.status_code, response.json()) == (expected.status_code, expected.json())
    assert response.status_code == 422


def test_plan_svg_answers_no_path_with_a_picture_of_why(viewer_client: TestClient) -> None:
    body = load_document("edge-goal-walled")
    expected = viewer_client.post("/v1/plan", json=body).json()
    assert expected["status"] == "no_path"
    response = viewer_client.post("/v1/plan.svg", json=body)
    assert response.status_code == 200
    assert response.headers["content-type"] == "image/svg+xml"
    assert response.headers["x-detour-status"] == "no_path"
    root = ET.fromstring(response.text)
    [line] = ["".join(e.itertext()) for e in root.iter() if e.get("class") == "err"]
    assert line == f"no_path: {expected['error']['message']}"


def test_a_token_guards_the_pictures_and_the_examples_but_not_the_page(
    make_client: MakeClient,
) -> None:
    client = make_client(api_token="s3cret")
    body = {**load_document("paper-static"), "planner": DIRECTION}
    expected = client.post("/v1/plan", json=body)
    assert expected.status_code == 401
    for response in (
        client.post("/v1/plan.svg", json=body),
        client.get("/v1/examples"),
        client.get("/v1/examples/paper-static"),
    ):
        assert (response.status_code, response.json()) == (401, expected.json())
        assert response.headers["www-authenticate"] == "Bearer"
    auth = {"Authorization": "Bearer s3cret"}
    assert client.post("/v1/plan.svg", json=body, headers=auth).status_code == 200
    assert client.get("/v1/examples", headers=auth).status_code == 200
    assert client.get("/").status_code == 200
    assert client.get("/static/viewer.js").status_code == 200


def test_examples_lists_the_bundled_scenarios(viewer_client: TestClient) -> None:
    response = viewer_client.get("/v1/examples")
    assert response.status_code == 200
    document = response.json()
    assert document["status"] == "ok"
    assert [e["name"] for e in document["examples"]] == sorted(SCENARIO_NAMES + FLEET_NAMES)
    assert {e["name"]: e["robots"] for e in document["examples"] if "robots" in e} == {
        n: len(load_document(n)["robots"]) for n in FLEET_NAMES
    }
    partial = next(e for e in document["examples"] if e["name"] == "paper-partial")
    scenario = load_document("paper-partial")
    assert partial == {
        "name": "paper-partial",
        "description": scenario["description"],
        "obstacles": 8,
        "moving": 3,
    }


def test_an_example_is_served_as_it_is(viewer_client: TestClient) -> None:
    response = viewer_client.get("/v1/examples/paper-dynamic")
    assert response.status_code == 200
    assert response.json() == json.loads((EXAMPLES / "paper-dynamic.json").read_text())


@pytest.mark.parametrize("name", ["nope", "paper-static.json", "FORMAT", "README", "%2E%2E"])
def test_an_unknown_example_is_not_found(viewer_client: TestClient, name: str) -> None:
    response = viewer_client.get(f"/v1/examples/{name}")
    assert (response.status_code, response.json()) == (
        404,
        error_body("not_found", "no such example; see GET /v1/examples"),
    )


def test_no_path_leads_out_of_the_examples(viewer_client: TestClient) -> None:
    for path in ("/v1/examples/..%2Fpyproject.toml", "/v1/examples/%2E%2E%2Fpyproject"):
        response = viewer_client.get(path)
        assert response.status_code == 404
        assert response.json()["error"]["code"] == "not_found"


def test_examples_survive_a_missing_or_messy_folder(make_client: MakeClient, tmp_path: Path) -> None:
    missing = make_client(examples_dir=tmp_path / "absent")
    assert missing.get("/v1/examples").json() == {"status": "ok", "examples": []}
    assert missing.get("/v1/examples/paper-static").status_code == 404

    (tmp_path / "good.json").write_text(json.dumps(load_document("edge-empty")))
    (tmp_path / "broken.json").write_text("{nope")
    (tmp_path / "list.json").write_text("[1, 2]")
    (tmp_path / "notes.txt").write_text("not a scenario")
    messy = make_client(examples_dir=tmp_path)
    assert [e["name"] for e in messy.get("/v1/examples").json()["examples"]] == ["good"]
    assert messy.get("/v1/examples/broken").status_code == 404
    assert messy.get("/v1/examples/good").json() == load_document("edge-empty")


def test_the_page_and_its_files(viewer_client: TestClient) -> None:
    page = viewer_client.get("/")
    assert page.status_code == 200
    assert page.headers["content-type"] == "text/html; charset=utf-8"
    assert "default-src 'self'" in page.headers["content-security-policy"]
    assert 'src="static/viewer.js"' in page.text
    for name, media_type in (("viewer.js", "text/javascript"), ("viewer.css", "text/css")):
        response = viewer_client.get(f"/static/{name}")
        assert response.status_code == 200
        assert response.headers["content-type"].startswith(media_type)
    # no CDN, no external URL: the page works offline (the one absolute URL is the SVG namespace)
    for name in ("index.html", "viewer.js", "viewer.css"):
        text = viewer_client.get("/" if name == "index.html" else f"/static/{name}").text
        assert "//" not in text.replace("http://www.w3.org/2000/svg", "").replace("// ", "").replace(
            "//\n", ""
        )
    response = viewer_client.get("/static/app.py")
    assert (response.status_code, response.json()) == (404, error_body("not_found", "Not Found"))


def test_openapi_documents_the_picture_and_the_examples(viewer_client: TestClient) -> None:
    paths = viewer_client.get("/openapi.json").json()["paths"]
    svg = paths["/v1/plan.svg"]["post"]
    assert "image/svg+xml" in svg["responses"]["200"]["content"]
    assert {"401", "413", "422", "500", "503"} <= set(svg["responses"])
    assert "/v1/examples" in paths and "/v1/examples/{name}" in paths
    assert "/" not in paths and "/static/{name}" not in paths


def test_every_example_renders(viewer_client: TestClient) -> None:
    """Each bundled scenario, as the viewer's SVG button posts it, is what ``/v1/plan`` says: a
    picture (of the plan, or of why there is none) where it plans, the same error where it fails."""
    pictures = 0
    for name in SCENARIO_NAMES:
        if name.startswith("scale-"):
            continue
        body = {**load_document(name), "planner": DIRECTION}
        expected = viewer_client.post("/v1/plan", json=body)
        response = viewer_client.post("/v1/plan.svg", json=body)
        assert expected.status_code < 500, (name, expected.json())
        assert response.status_code == expected.status_code, name
        if expected.status_code == 200:
            assert response.headers["content-type"] == SVG_MEDIA_TYPE, name
            assert response.headers["x-detour-status"] == expected.json()["status"], name
            root = ET.fromstring(response.text)
            ids = sorted(o["id"] for o in body["obstacles"])
            assert sorted(obstacle_ids(response.text)) == ids, name
            if expected.json()["status"] == "ok":
                assert [e for e in root.iter() if e.get("id") == "path"], name
            pictures += 1
        else:
            assert response.json() == expected.json(), name
    # Every bundled scenario but the two with a blocked start or goal is drawn.
    assert pictures == len([n for n in SCENARIO_NAMES if not n.startswith("scale-")]) - 2


def test_a_scene_without_extent_is_still_a_picture(viewer_client: TestClient) -> None:
    """Found by the fuzzer: start == goal at 4e8 m with a radius below float resolution there made
    the picture's scale a division by zero (a 500)."""
    point = [-5.960464477539063e-08, 400961428.41888285]
    body = {"robot": {"radius": 5e-324, "speed": 1.0}, "start": point, "goal": point}
    expected = viewer_client.post("/v1/plan", json=body)
    response = viewer_client.post("/v1/plan.svg", json=body)
    assert expected.status_code == response.status_code == 200
    assert response.headers["x-detour-status"] == expected.json()["status"]
    ET.fromstring(response.text)
