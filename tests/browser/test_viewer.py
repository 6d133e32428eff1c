"""The web viewer in a real browser: Debian's Chromium, driven by Playwright, against a real server.

Plans use the ``direction`` planner (fast, and the one the figures are compared against); what the
page draws is compared with what the API answers for the same body.
"""

from __future__ import annotations

import json
import re
from typing import Any

import httpx
import numpy as np
import pytest

from tests.scenarios import load_document

from .conftest import TOKEN, Console

# The first test may install Chromium (apt) in its setup.
pytestmark = pytest.mark.timeout(900)

ALGORITHM = "direction"
ENVELOPE = "box"


def plan_document(server: str, scenario: dict[str, Any]) -> tuple[int, dict[str, Any]]:
    """What the API answers for the body the page sends."""
    body = {**scenario, "planner": {"algorithm": ALGORITHM, "envelope": ENVELOPE}}
    response = httpx.post(f"{server}/v1/plan", json=body, timeout=30.0)
    return response.status_code, response.json()


def open_viewer(page: Any, server: str) -> None:
    page.goto(f"{server}/")
    page.wait_for_selector("#example option[value='paper-partial']", state="attached")


def plan_example(page: Any, server: str, name: str) -> None:
    open_viewer(page, server)
    page.select_option("#example", name)
    page.wait_for_selector(f"#scenario-name:has-text('{name}')")
    page.select_option("#algorithm", ALGORITHM)
    assert page.input_value("#envelope") == ENVELOPE  # the algorithm's default follows it
    page.click("#plan")
    page.wait_for_selector("#plan-path", state="attached")


def translate(page: Any, selector: str) -> np.ndarray:
    transform = page.get_attribute(selector, "transform") or ""
    match = re.fullmatch(r"translate\(([-\d.e]+) ([-\d.e]+)\)", transform)
    assert match, transform
    return np.array([float(match[1]), float(match[2])])


def robot_at(document: dict[str, Any], t: float) -> np.ndarray:
    w = np.array([[p["x"], p["y"], p["t"]] for p in document["waypoints"]])
    return np.array([np.interp(t, w[:, 2], w[:, 0]), np.interp(t, w[:, 2], w[:, 1])])


def set_slider(page: Any, t: float) -> None:
    page.eval_on_selector(
        "#time",
        "(el, t) => { el.value = String(t); el.dispatchEvent(new Event('input', {bubbles: true})); }",
        t,
    )


def test_the_page_loads_without_console_errors(page: Any, server: str, console: Console) -> None:
    open_viewer(page, server)
    page.wait_for_load_state("networkidle")
    assert page.title() == "Detour viewer"
    assert page.input_value("#algorithm") == "visibility"  # the default planner
    options = page.eval_on_selector_all("#example option", "els => els.map(e => e.value)")
    assert {"paper-partial", "paper-static", "scale-1000"} <= set(options)
    assert console.errors == []


def test_planning_a_bundled_scenario_draws_the_path(page: Any, server: str, console: Console) -> None:
    plan_example(page, server, "paper-partial")
    status, document = plan_document(server, load_document("paper-partial"))
    assert status == 200 and document["status"] == "ok"
    points = page.get_attribute("#plan-path", "points") or ""
    drawn = np.array([[float(v) for v in p.split(",")] for p in points.split()])
    expected = np.array([[w["x"], w["y"]] for w in document["waypoints"]])
    np.testing.assert_allclose(drawn, expected, atol=1e-9)
    ids = page.eval_on_selector_all("#map [data-obstacle-id]", "els => els.map(e => e.dataset.obstacleId)")
    assert sorted(ids) == sorted(o["id"] for o in load_document("paper-partial")["obstacles"])
    assert page.text_content("#fig-length") == f"{document['length']:.3f} m"
    assert page.text_content("#fig-arrival") == f"{document['duration']:.3f} s"
    assert re.fullmatch(r"\d+\.\d ms", page.text_content("#fig-compute") or "")  # its own plan's time
    assert page.locator("#waits li").count() == len(document["waits"]) >= 1
    assert page.locator("#map .wait").count() == len(document["waits"])
    assert console.errors == []


def test_the_slider_moves_the_robot_and_the_obstacles(page: Any, server: str) -> None:
    plan_example(page, server, "paper-partial")
    _, document = plan_document(server, load_document("paper-partial"))
    np.testing.assert_allclose(translate(page, "#robot"), robot_at(document, 0.0), atol=1e-9)
    cart_at_0 = translate(page, "#map .moving .mv:has([data-obstacle-id='cart'])")
    np.testing.assert_allclose(cart_at_0, [0.0, 0.0])

    page.click("#time")  # a click on the middle of the slider, as a person would
    t = float(page.input_value("#time"))
    assert 0 < t < document["duration"]
    np.testing.assert_allclose(translate(page, "#robot"), robot_at(document, t), atol=1e-6)
    assert np.linalg.norm(translate(page, "#robot") - robot_at(document, 0.0)) > 0.5
    assert np.linalg.norm(translate(page, "#map .moving .mv:has([data-obstacle-id='cart'])")) > 0.5

    wait = document["waits"][0]
    set_slider(page, wait["t_start"] + wait["duration"] / 2)  # the robot stands still while it waits
    np.testing.assert_allclose(translate(page, "#robot"), wait["position"], atol=1e-6)
    assert "active" in (page.get_attribute("#map .wait", "class") or "")
    assert "active" in (page.get_attribute("#waits li", "class") or "")

    set_slider(page, float(page.get_attribute("#time", "max") or 0))
    np.testing.assert_allclose(translate(page, "#robot"), load_document("paper-partial")["goal"], atol=1e-9)


def test_play_advances_time(page: Any, server: str) -> None:
    plan_example(page, server, "paper-dynamic")
    page.select_option("#speed", "30")
    page.click("#play")
    page.wait_for_function("() => Number(document.querySelector('#time').value) > 1")
    page.click("#play")
    assert page.text_content("#play") == "Play"


def test_an_invalid_scenario_shows_the_api_message(page: Any, server: str) -> None:
    scenario = load_document("paper-static")
    scenario["robot"] = {**scenario["robot"], "radius": -1}
    status, document = plan_document(server, scenario)
    assert status == 422
    error = document["error"]
    assert error["field"] == "robot.radius"

    open_viewer(page, server)
    page.set_input_files(
        "#file",
        files=[{"name": "bad.json", "mimeType": "application/json", "buffer": json.dumps(scenario).encode()}],
    )
    page.wait_for_selector("#scenario-name:has-text('bad.json')")
    page.select_option("#algorithm", ALGORITHM)
    page.click("#plan")
    page.wait_for_selector("#error", state="visible")
    assert page.text_content("#error-code") == error["code"] == "invalid"
    assert page.text_content("#error-message") == error["message"]
    assert page.text_content("#error-field code") == "robot.radius"
    assert page.locator("#plan-path").count() == 0


def test_a_blocked_start_names_and_marks_the_obstacle(page: Any, server: str) -> None:
    open_viewer(page, server)
    page.select_option("#example", "edge-start-blocked")
    page.wait_for_selector("#scenario-name:has-text('edge-start-blocked')")
    page.click("#plan")
    page.wait_for_selector("#error", state="visible")
    _, document = plan_document(server, load_document("edge-start-blocked"))
    assert page.text_content("#error-code") == "start_blocked"
    assert page.text_content("#error-obstacle code") == document["error"]["obstacle"]
    assert page.locator("#map .ob.culprit").count() == 1


def test_a_dropped_file_loads(page: Any, server: str) -> None:
    open_viewer(page, server)
    text = json.dumps(load_document("paper-dynamic"))
    page.evaluate(
        """text => {
            const data = new DataTransfer();
            data.items.add(new File([text], 'dropped.json', {type: 'application/json'}));
            document.body.dispatchEvent(new DragEvent('drop', {dataTransfer: data, bubbles: true}));
        }""",
        text,
    )
    page.wait_for_selector("#scenario-name:has-text('dropped.json')")
    assert page.locator("#map [data-obstacle-id]").count() == 8
    page.set_input_files(
        "#file", files=[{"name": "junk.json", "mimeType": "application/json", "buffer": b"{no"}]
    )
    page.wait_for_selector("#error", state="visible")
    assert "not valid JSON" in (page.text_content("#error-message") or "")


def test_clicking_sets_the_start_and_plans_again(page: Any, server: str) -> None:
    plan_example(page, server, "paper-static")
    page.check("input[name=mode][value=start]")
    target = (12.0, 9.0)
    x, y = page.evaluate(
        """([x, y]) => {
            const p = new DOMPoint(x, y).matrixTransform(document.querySelector('#world').getScreenCTM());
            return [p.x, p.y];
        }""",
        list(target),
    )
    before = page.get_attribute("#plan-path", "points")
    page.mouse.click(x, y)
    page.wait_for_function(
        "before => { const p = document.querySelector('#plan-path');"
        " return p && p.getAttribute('points') !== before; }",
        arg=before,
    )
    first = (page.get_attribute("#plan-path", "points") or "").split()[0]
    np.testing.assert_allclose([float(v) for v in first.split(",")], target, atol=0.05)


def test_the_token_is_asked_for_and_sent(page: Any, token_server: str) -> None:
    page.goto(f"{token_server}/")
    page.wait_for_selector("#error", state="visible")
    assert page.text_content("#error-code") == "unauthorized"
    assert "token" in (page.text_content("#status") or "")
    page.fill("#token", TOKEN)
    page.locator("#token").blur()
    page.wait_for_selector("#example option[value='paper-dynamic']", state="attached")
    page.select_option("#example", "paper-dynamic")
    page.wait_for_selector("#scenario-name:has-text('paper-dynamic')")
    page.select_option("#algorithm", ALGORITHM)
    page.click("#plan")
    page.wait_for_selector("#plan-path", state="attached")
    assert page.locator("#error").is_hidden()
