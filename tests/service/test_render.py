"""The SVG renderer: well-formed XML, every obstacle, the path, every wait, exact animation, size.

Plans come from the ``direction`` planner (fast on every scenario); the renderer does not care which
planner made a plan.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from typing import Any

import numpy as np
import pytest

import planner
from planner.model import Circle, Environment, Obstacle, Plan, Robot, rectangle
from service import core
from service.render import MAP_PX, render_from_documents, render_svg
from tests.scenarios import SCENARIO_NAMES, load_document, load_environment

NS = "{http://www.w3.org/2000/svg}"
MB = 1_000_000


def plan_or_error(name: str) -> tuple[Environment, Plan | None, str | None]:
    env = load_environment(name)
    try:
        return env, planner.plan(env, algorithm="direction", time_budget=10.0), None
    except planner.PlannerError as exc:
        return env, None, f"{exc.code}: {exc.message}"


class Picture:
    """A rendered SVG, parsed, with its map's origin and scale to read coordinates back."""

    def __init__(self, svg: str) -> None:
        self.svg = svg
        self.root = ET.fromstring(svg)
        self.origin = np.array([float(v) for v in self.root.get("data-origin", "").split()])
        self.scale = float(self.root.get("data-scale", "nan"))
        self.loop = float(self.root.get("data-loop", "nan"))
        # numbers keep 1e-5 of the picture's span; half of that is the rounding error
        self.atol = 1e-5 * MAP_PX / self.scale

    def all(self, tag: str) -> list[ET.Element]:
        return list(self.root.iter(NS + tag))

    def by_id(self, element_id: str) -> ET.Element:
        found = [e for e in self.root.iter() if e.get("id") == element_id]
        assert len(found) == 1, element_id
        return found[0]

    def with_attr(self, name: str) -> list[ET.Element]:
        return [e for e in self.root.iter() if e.get(name) is not None]

    def world(self, points: str) -> np.ndarray:
        local = np.array([[float(v) for v in p.split(",")] for p in points.split()])
        return local + self.origin

    def text(self, element: ET.Element) -> str:
        return "".join(element.itertext())


def key_frames(animation: ET.Element) -> tuple[np.ndarray, np.ndarray]:
    """(keyTimes, values as (n, 2)) of a translate ``animateTransform``."""
    times = np.array([float(v) for v in animation.get("keyTimes", "").split(";")])
    values = np.array([[float(v) for v in pair.split()] for pair in animation.get("values", "").split(";")])
    return times, values


def moving_group(picture: Picture, obstacle_id: str) -> ET.Element:
    for group in picture.root.iter(NS + "g"):
        if group.get("class") == "mv" and any(e.get("data-obstacle-id") == obstacle_id for e in group):
            return group
    raise AssertionError(f"no moving group for {obstacle_id}")


@pytest.mark.parametrize("name", [n for n in SCENARIO_NAMES if n != "scale-1000"])
def test_every_scenario_renders_every_obstacle_the_path_and_every_wait(name: str) -> None:
    env, plan, error = plan_or_error(name)
    picture = Picture(render_svg(env, plan, error=error))

    ids = [e.get("data-obstacle-id") for e in picture.with_attr("data-obstacle-id")]
    assert sorted(ids) == sorted(o.id for o in env.obstacles)  # one element per obstacle
    envelopes = [e.get("data-envelope-of") for e in picture.with_attr("data-envelope-of")]
    assert sorted(envelopes) == sorted(o.id for o in env.obstacles)
    motions = [e.get("data-motion-of") for e in picture.with_attr("data-motion-of")]
    assert sorted(motions) == sorted(o.id for o in env.moving_obstacles)

    world = picture.by_id("world").get("transform", "")
    a, b, c, d, _, _ = (float(v) for v in re.fullmatch(r"matrix\((.*)\)", world)[1].split())  # type: ignore[index]
    assert a > 0 and d == -a and b == c == 0  # y up

    if plan is None:
        assert error is not None
        assert [picture.text(e) for e in picture.root.iter() if e.get("class") == "err"] == [error]
        assert not [e for e in picture.root.iter() if e.get("id") == "path"]
        return
    path = picture.world(picture.by_id("path").get("points", ""))
    np.testing.assert_allclose(path, plan.waypoints[:, :2], atol=picture.atol)

    waits = [e for e in picture.all("g") if e.get("class") == "wait"]
    assert len(waits) == len(plan.waits)
    for element, wait in zip(waits, plan.waits, strict=True):
        assert float(element.get("data-duration", "nan")) == pytest.approx(wait.duration, abs=1e-3)
        assert f"wait {wait.duration:.1f} s" in picture.text(element)
        circle = element.find(NS + "circle")
        assert circle is not None
        centre = np.array([float(circle.get("cx", "nan")), float(circle.get("cy", "nan"))]) + picture.origin
        np.testing.assert_allclose(centre, wait.position, atol=picture.atol)

    legend = picture.text(next(e for e in picture.all("g") if e.get("class") == "legend"))
    for figure in (f"{plan.length:.3f} m", f"{plan.duration:.3f} s", f"{plan.compute_ms:.1f} ms"):
        assert figure in legend


def test_the_robot_moves_exactly_along_the_waypoints_and_visibly_waits() -> None:
    env, plan, _ = plan_or_error("paper-partial")
    assert plan is not None and plan.waits
    picture = Picture(render_svg(env, plan))
    animation = picture.by_id("robot").find(NS + "animateTransform")
    assert animation is not None and animation.get("repeatCount") == "indefinite"
    times, values = key_frames(animation)
    assert times[0] == 0 and times[-1] == 1 and np.all(np.diff(times) >= 0)
    assert picture.loop > plan.duration  # a short hold at the goal
    n = len(plan.waypoints)
    np.testing.assert_allclose(times[:n] * picture.loop, plan.waypoints[:, 2], atol=1e-5 * picture.loop)
    np.testing.assert_allclose(values[:n] + picture.origin, plan.waypoints[:, :2], atol=picture.atol)
    np.testing.assert_allclose(values[-1] + picture.origin, env.goal, atol=picture.atol)
    wait = plan.waits[0]
    at = np.flatnonzero(np.isclose(times * picture.loop, wait.t_start, atol=1e-4 * picture.loop))[0]
    np.testing.assert_allclose(values[at + 1], values[at])  # the same place at two key times: a pause
    assert (times[at + 1] - times[at]) * picture.loop == pytest.approx(wait.duration, abs=1e-4 * picture.loop)
    highlight = [e for e in picture.all("g") if e.get("class") == "wait"][0].find(NS + "animate")
    assert highlight is not None and highlight.get("calcMode") == "discrete"


@pytest.mark.parametrize("name", ["paper-dynamic", "edge-head-on", "scale-dyn-100"])
def test_moving_obstacles_follow_their_trajectories_exactly(name: str) -> None:
    env, plan, error = plan_or_error(name)
    picture = Picture(render_svg(env, plan, error=error))
    for obstacle in env.moving_obstacles:
        assert obstacle.trajectory is not None
        animation = moving_group(picture, obstacle.id).find(NS + "animateTransform")
        assert animation is not None and animation.get("type") == "translate"
        times, values = key_frames(animation)
        assert times[0] == 0 and times[-1] == 1 and np.all(np.diff(times) >= 0)
        expected = np.array([obstacle.trajectory.offset_at(k * picture.loop) for k in times])
        np.testing.assert_allclose(values, expected, atol=picture.atol + 1e-6 * picture.loop)
        # every knot inside the loop is a key time: linear interpolation between them is the motion
        knots = [t for t in obstacle.trajectory.times if 0 < t < picture.loop]
        for t in knots:
            assert np.min(np.abs(times * picture.loop - t)) < 1e-5 * picture.loop


def test_all_animations_share_one_loop() -> None:
    env, plan, _ = plan_or_error("paper-partial")
    picture = Picture(render_svg(env, plan))
    animations = picture.all("animateTransform") + picture.all("animate")
    assert len(picture.all("animateTransform")) == 1 + len(env.moving_obstacles)
    assert {a.get("dur") for a in animations} == {f"{float(picture.root.get('data-playback', '')):g}s"}
    assert {a.get("repeatCount") for a in animations} == {"indefinite"}


def test_a_static_scene_without_a_plan_has_no_animation() -> None:
    env = load_environment("paper-static")
    picture = Picture(render_svg(env, None))
    assert picture.all("animateTransform") == picture.all("animate") == []
    legend = picture.text(next(e for e in picture.all("g") if e.get("class") == "legend"))
    assert "no plan" in legend


def test_a_thousand_obstacles_stay_small() -> None:
    env, plan, _ = plan_or_error("scale-1000")
    assert plan is not None
    for envelope in ("box", "exact"):
        svg = render_svg(env, plan, envelope=envelope)
        assert len(svg.encode()) < 5 * MB, envelope
        picture = Picture(svg)
        assert len(picture.with_attr("data-obstacle-id")) == 1000
        np.testing.assert_allclose(
            picture.world(picture.by_id("path").get("points", "")), plan.waypoints[:, :2], atol=picture.atol
        )


def test_large_coordinates_are_written_relative_to_the_picture() -> None:
    env, plan, _ = plan_or_error("edge-large-coords")
    picture = Picture(render_svg(env, plan))
    assert picture.origin.min() > 99_000
    geometry = ("points", "d", "x", "y", "cx", "cy", "width", "height", "r", "values")
    numbers = [
        abs(float(v))
        for e in picture.by_id("world").iter()
        for name in geometry
        for v in re.findall(r"-?[\d.]+", e.get(name, ""))
    ]
    assert numbers and max(numbers) < 100  # short numbers, and float precision to spare


def test_ids_are_escaped_and_characters_xml_cannot_hold_are_replaced() -> None:
    robot = Robot(radius=0.2, clearance=0.1, speed=1.0)
    obstacles = (
        Obstacle('<a href="x">&</a>', rectangle((2.0, -1.0), (3.0, 1.0))),
        Obstacle("bell\x07", Circle(np.array([5.0, 2.0]), 0.5)),
    )
    env = Environment(robot, start=(0.0, 0.0), goal=(8.0, 0.0), obstacles=obstacles)
    picture = Picture(render_svg(env, None, error='bad "input" <here> & there\x00'))
    ids = [e.get("data-obstacle-id") for e in picture.with_attr("data-obstacle-id")]
    assert ids == ['<a href="x">&</a>', "bell\ufffd"]


def test_a_highlighted_obstacle_is_marked() -> None:
    env = load_environment("paper-static")
    picture = Picture(render_svg(env, None, error="start_blocked: ...", highlight=env.obstacles[0].id))
    marked = [e for e in picture.with_attr("data-obstacle-id") if "culprit" in e.get("class", "")]
    assert [e.get("data-obstacle-id") for e in marked] == [env.obstacles[0].id]


def _documents(name: str, **planner_options: Any) -> tuple[dict[str, Any], dict[str, Any]]:
    scenario = load_document(name)
    body = {**scenario, "planner": planner_options} if planner_options else scenario
    return scenario, core.handle_plan_object(body).document


def test_render_from_documents_draws_a_plan_document() -> None:
    scenario, document = _documents("paper-partial", algorithm="direction")
    picture = Picture(render_from_documents(scenario, document))
    expected = np.array([[w["x"], w["y"]] for w in document["waypoints"]])
    np.testing.assert_allclose(
        picture.world(picture.by_id("path").get("points", "")), expected, atol=picture.atol
    )
    assert len([e for e in picture.all("g") if e.get("class") == "wait"]) == len(document["waits"])


def test_render_from_documents_draws_an_error_document() -> None:
    scenario, document = _documents("edge-start-blocked")
    assert document["error"]["code"] == "start_blocked"
    picture = Picture(render_from_documents(scenario, document))
    [line] = [picture.text(e) for e in picture.root.iter() if e.get("class") == "err"]
    assert line.startswith(f"start_blocked: {document['error']['message']}")
    marked = [
        e.get("data-obstacle-id")
        for e in picture.with_attr("data-obstacle-id")
        if "culprit" in e.get("class", "")
    ]
    assert marked == [document["error"]["obstacle"]]
    assert Picture(render_from_documents(scenario, None)).all("polyline") == []


def test_render_from_documents_refuses_what_is_not_a_document() -> None:
    from pydantic import ValidationError

    scenario, _ = _documents("paper-static")
    with pytest.raises(ValidationError):
        render_from_documents({**scenario, "robot": {"radius": -1, "speed": 1}}, None)
    with pytest.raises(ValidationError):
        render_from_documents(scenario, {"status": "ok", "waypoints": "nope"})


def test_a_point_robot_alone_at_its_goal_still_gets_a_picture() -> None:
    """Found by the fuzzer once radius 0 was allowed: the scene had no extent at all."""
    import planner
    from service.render import render_svg

    env = planner.Environment(planner.Robot(0.0, 0.0, 1.0), (0.0, 0.0), (0.0, 0.0))
    assert render_svg(env, planner.plan(env)).startswith("<svg")
