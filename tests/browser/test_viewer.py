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


# --- labels, scale bar, deep link, time budget, small screens -------------------------------------


def test_every_obstacle_is_labelled_with_its_id_where_it_is(page: Any, server: str) -> None:
    """Waits say "for cart": the map says which obstacle that is, and the label moves with it."""
    plan_example(page, server, "paper-partial")
    scenario = load_document("paper-partial")
    labels = page.eval_on_selector_all(
        "#map text.ob-label", "els => els.map(e => [e.dataset.labelOf, e.textContent])"
    )
    assert sorted(labels) == sorted([o["id"], o["id"]] for o in scenario["obstacles"])
    for obstacle in scenario["obstacles"]:
        label_box = page.locator(f"#map text[data-label-of='{obstacle['id']}']").bounding_box()
        shape_box = page.locator(f"#map [data-obstacle-id='{obstacle['id']}']").bounding_box()
        centre = (label_box["x"] + label_box["width"] / 2, label_box["y"] + label_box["height"] / 2)
        assert shape_box["x"] - 1 <= centre[0] <= shape_box["x"] + shape_box["width"] + 1, obstacle["id"]
        assert shape_box["y"] - 1 <= centre[1] <= shape_box["y"] + shape_box["height"] + 1, obstacle["id"]
    waited_for = {w["obstacle"] for w in plan_document(server, scenario)[1]["waits"]} - {None}
    assert waited_for and waited_for <= {label for label, _ in labels}
    cart = "#map text[data-label-of='cart']"
    before = page.locator(cart).bounding_box()
    set_slider(page, 10.0)
    after = page.locator(cart).bounding_box()
    assert abs(after["x"] - before["x"]) + abs(after["y"] - before["y"]) > 5  # it moved with the cart


def test_the_scale_bar_is_as_long_as_it_says(page: Any, server: str) -> None:
    plan_example(page, server, "paper-static")
    workspace = load_document("paper-static")["workspace"]
    metres = float(page.get_attribute("#scale-bar", "data-metres") or 0)
    assert metres > 0 and f"{metres:g} m" == page.text_content("#scale-bar text")
    assert re.fullmatch(r"[125]0*(\.0+)?", f"{metres:g}".replace(".", "").lstrip("0") or "0")
    ws_box = page.locator("#map rect.ws").bounding_box()
    pixels_per_metre = ws_box["width"] / (workspace["max"][0] - workspace["min"][0])
    bar = page.locator("#scale-bar line").first.bounding_box()
    # Chromium's boxes of stroked SVG shapes include the stroke (1 px for the workspace, 2 for the bar)
    assert bar["width"] == pytest.approx(metres * pixels_per_metre, abs=3.0)
    # about a fifth of the scene, and inside the map
    map_box = page.locator("#map").bounding_box()
    assert 0.08 * map_box["width"] <= bar["width"] <= 0.3 * map_box["width"]
    assert map_box["x"] <= bar["x"] and bar["y"] + bar["height"] <= map_box["y"] + map_box["height"]


def test_a_deep_link_opens_and_plans_an_example(page: Any, server: str, console: Console) -> None:
    page.goto(f"{server}/?example=paper-partial&algorithm=direction&budget=5000")
    page.wait_for_selector("#scenario-name:has-text('paper-partial')")
    page.wait_for_selector("#plan-path", state="attached")
    assert page.input_value("#example") == "paper-partial"
    assert page.input_value("#algorithm") == "direction" and page.input_value("#envelope") == "box"
    assert page.input_value("#budget") == "5000"
    _, document = plan_document(server, load_document("paper-partial"))
    assert page.text_content("#fig-length") == f"{document['length']:.3f} m"
    # The address follows later choices, and the page offers it as a link.
    page.select_option("#example", "paper-static")
    page.wait_for_selector("#scenario-name:has-text('paper-static')")
    assert page.evaluate("location.search") == "?example=paper-static&algorithm=direction&budget=5000"
    assert page.get_attribute("#link", "href") == "?example=paper-static&algorithm=direction&budget=5000"
    assert console.errors == []


def test_a_deep_link_to_an_unknown_example_says_so(page: Any, server: str) -> None:
    page.goto(f"{server}/?example=no-such-scene")
    page.wait_for_selector("#error", state="visible")
    assert page.text_content("#error-code") == "not_found"
    assert "no-such-scene" in (page.text_content("#error-message") or "")
    assert page.locator("#plan-path").count() == 0


def test_the_time_budget_field_is_sent_and_checked_by_the_server(page: Any, server: str) -> None:
    plan_example(page, server, "paper-static")
    page.fill("#budget", "250")
    with page.expect_request(lambda r: r.url.endswith("/v1/plan") and r.method == "POST") as sent:
        page.click("#plan")
    body = json.loads(sent.value.post_data or "{}")
    assert body["planner"] == {"algorithm": ALGORITHM, "envelope": ENVELOPE, "time_budget_ms": 250}
    page.wait_for_selector("#plan-path", state="attached")
    page.fill("#budget", "0")  # below the format's minimum: the API's own error, with its field
    page.click("#plan")
    page.wait_for_selector("#error", state="visible")
    assert page.text_content("#error-code") == "invalid"
    assert page.text_content("#error-field code") == "planner.time_budget_ms"


def test_nothing_is_clipped_at_800_by_600(browser: Any, server: str, console: Console) -> None:
    context = browser.new_context(viewport={"width": 800, "height": 600})
    try:
        page = context.new_page()
        page.on("console", lambda m: console.errors.append(m.text) if m.type == "error" else None)
        plan_example(page, server, "paper-partial")
        size = page.evaluate(
            "() => [document.documentElement.scrollWidth, document.documentElement.scrollHeight]"
        )
        assert size[0] <= 800 and size[1] <= 600, f"the page scrolls: {size}"
        for selector in ("#map", "#timebar", "#play", "#time", "#clock", "#speed", "#status", ".legend"):
            box = page.locator(selector).bounding_box()
            assert box is not None, selector
            assert box["x"] >= 0 and box["x"] + box["width"] <= 800 + 0.5, selector
            assert box["y"] >= 0 and box["y"] + box["height"] <= 600 + 0.5, selector
        map_box = page.locator("#map").bounding_box()
        assert map_box["width"] >= 400 and map_box["height"] >= 300, map_box
        # The controls column scrolls on its own; every control in it can be reached.
        assert page.eval_on_selector("#controls", "e => getComputedStyle(e).overflowY") == "auto"
        for selector in ("#example", "#budget", "#plan", "#token", "#fig-length", "#waits li"):
            target = page.locator(selector).first
            target.scroll_into_view_if_needed()
            box = target.bounding_box()
            assert box is not None and box["y"] >= 0 and box["y"] + box["height"] <= 600 + 0.5, selector
            assert box["x"] >= 0 and box["x"] + box["width"] <= 800 + 0.5, selector
        assert console.errors == []
    finally:
        context.close()


def test_a_fleet_is_planned_and_every_robot_moves_with_the_slider(
    page: Any, server: str, console: Console
) -> None:
    """A fleet example plans through POST /v1/fleet/plan; each robot is drawn in its own colour
    where the API's plan says, and the slider moves every robot's disc."""
    scenario = load_document("fleet-swap")
    open_viewer(page, server)
    page.select_option("#example", "fleet-swap")
    page.wait_for_selector("#scenario-name:has-text('a fleet of 2 robots')")
    page.click("#plan")
    page.wait_for_selector("#map [data-path-of='west']", state="attached")
    body = {**scenario, "planner": {"algorithm": "visibility", "envelope": "exact"}}
    document = httpx.post(f"{server}/v1/fleet/plan", json=body, timeout=30.0).json()
    assert document["status"] == "ok"
    colours = set()
    for robot in document["robots"]:
        selector = f"#map [data-path-of='{robot['id']}']"
        points = page.get_attribute(selector, "points") or ""
        drawn = np.array([[float(v) for v in p.split(",")] for p in points.split()])
        np.testing.assert_allclose(drawn, [[w["x"], w["y"]] for w in robot["waypoints"]], atol=1e-9)
        colours.add(page.get_attribute(selector, "stroke"))
    assert len(colours) == 2
    set_slider(page, 9.0)
    for robot in document["robots"]:
        np.testing.assert_allclose(
            translate(page, f"#map [data-disc-of='{robot['id']}']"), robot_at(robot, 9.0), atol=1e-6
        )
    assert page.text_content("#fig-arrival") == (
        f"makespan {document['makespan']:.3f} s, sum {document['sum_of_arrivals']:.3f} s"
    )
    assert page.locator("#waits li").count() == 2
    assert console.errors == []
