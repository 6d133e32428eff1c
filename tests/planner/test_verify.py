"""Specification of :mod:`planner.verify`, the independent checker every test plan goes through.

Plans here are written by hand, so each test plants exactly one fault (or none) and asserts the
verifier's verdict on it. Shapely and brute-force sampling serve as oracles.
"""

from __future__ import annotations

import ast
import dataclasses
import importlib
import math
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pytest
import shapely
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from planner.geometry import Array, as_points
from planner.model import (
    Circle,
    Environment,
    Obstacle,
    Plan,
    Polygon,
    Robot,
    Shape,
    Workspace,
    polygon,
    rectangle,
)
from planner.motion import Trajectory
from planner.verify import Report, Violation, assert_valid, verify
from tests.scenarios import load_environment

ROBOT = Robot(radius=0.25, clearance=0.25, speed=0.5)  # safety 0.5 m
SAFETY = ROBOT.safety

Stop = tuple[float, float] | float


def timed(robot: Robot, *stops: Stop) -> Array:
    """Waypoints through ``stops`` at robot speed from t = 0; a bare number waits that many seconds."""
    first = stops[0]
    assert isinstance(first, tuple)
    rows = [(first[0], first[1], 0.0)]
    for stop in stops[1:]:
        x, y, t = rows[-1]
        if isinstance(stop, tuple):
            rows.append((stop[0], stop[1], t + math.hypot(stop[0] - x, stop[1] - y) / robot.speed))
        else:
            rows.append((x, y, t + stop))
    return np.array(rows, dtype=np.float64)


def scene(
    *obstacles: Obstacle,
    start: tuple[float, float] = (0.0, 0.0),
    goal: tuple[float, float] = (10.0, 0.0),
    workspace: Workspace | None = None,
) -> Environment:
    return Environment(ROBOT, start, goal, tuple(obstacles), workspace)


def circle(x: float, y: float, r: float) -> Circle:
    return Circle(as_points([[x, y]])[0], r)


def kinds(report: Report) -> list[str]:
    return [v.kind for v in report.violations]


def only(report: Report, kind: str) -> Violation:
    assert kinds(report) == [kind], report.violations
    return report.violations[0]


def clearance_at(obstacle: Obstacle, point: Sequence[float], t: float) -> float:
    """Brute force: distance from ``point`` to ``obstacle`` where it is at ``t``."""
    off = np.zeros(2) if obstacle.trajectory is None else obstacle.trajectory.offset_at(t)
    return float(_distances(obstacle.shape, (np.asarray(point, dtype=np.float64) - off)[None, :])[0])


# --- accepting valid plans ---------------------------------------------------------------------


def test_accepts_a_straight_plan_in_an_empty_scene() -> None:
    env = scene()
    report = verify(env, timed(ROBOT, (0, 0), (10, 0)))
    assert report.ok and report.violations == ()
    assert report.min_clearance == math.inf


def test_accepts_a_plan_object_as_well_as_its_waypoints() -> None:
    env = scene(Obstacle("box", rectangle((4, 1), (6, 2))))
    w = timed(ROBOT, (0, 0), (10, 0))
    plan = Plan(w, waits=(), algorithm="hand", envelope="none")
    assert verify(env, plan) == verify(env, w)
    assert verify(env, plan).min_clearance == pytest.approx(1.0 - SAFETY)


def test_accepts_a_plan_that_starts_at_the_goal_and_stays() -> None:
    env = scene(goal=(0.0, 0.0))
    assert verify(env, np.array([[0.0, 0.0, 0.0]])).ok
    assert verify(env, timed(ROBOT, (0, 0), 5.0)).ok


def test_accepts_waits_and_repeated_waypoints() -> None:
    env = scene()
    w = timed(ROBOT, (0, 0), 2.0, (5, 0), 0.0, (5, 0), 3.0, (10, 0))
    assert_valid(env, w)


def test_accepts_touching_at_exactly_radius_plus_clearance() -> None:
    """edge-touching-line: three obstacles exactly radius + clearance from the straight line."""
    env = load_environment("edge-touching-line")
    report = assert_valid(env, timed(env.robot, env.start, env.goal))
    assert report.min_clearance == pytest.approx(0.0, abs=1e-12)


def test_accepts_the_exact_gap_and_rejects_the_narrow_one() -> None:
    exact = load_environment("edge-gap-exact")
    assert_valid(exact, timed(exact.robot, exact.start, exact.goal))
    narrow = load_environment("edge-gap-narrow")
    report = verify(narrow, timed(narrow.robot, narrow.start, narrow.goal))
    assert {v.obstacle_id for v in report.violations} == {"left", "right"}
    assert report.min_clearance == pytest.approx(-0.005)


def test_touching_keeps_full_precision_far_from_the_origin() -> None:
    env = load_environment("edge-large-coords")
    x0, y0 = 100001.0, 100002.5 - SAFETY  # then along the box's bottom edge, touching it
    legs = timed(env.robot, env.start, (x0, y0))
    report = verify(
        Environment(env.robot, env.start, (100007.0, y0), (env.obstacles[0],), env.workspace),
        np.vstack([legs, [[100007.0, y0, legs[-1, 2] + 6.0 / env.robot.speed]]]),
    )
    assert report.ok
    assert report.min_clearance == pytest.approx(0.0, abs=1e-9)


def test_the_touching_tolerance_is_one_micrometre() -> None:
    for shortfall, ok in [(0.5e-6, True), (2e-6, False)]:
        env = scene(Obstacle("box", rectangle((4, SAFETY - shortfall), (6, 2))))
        report = verify(env, timed(ROBOT, (0, 0), (10, 0)))
        assert report.ok is ok
        assert report.min_clearance == pytest.approx(-shortfall, abs=1e-12)
    env = scene(Obstacle("box", rectangle((4, SAFETY - 2e-6), (6, 2))))
    assert verify(env, timed(ROBOT, (0, 0), (10, 0)), tol=1e-5).ok


def test_the_notch_of_a_concave_obstacle_is_free_space() -> None:
    # A U opening downwards over the route; the robot drives into the notch and back out.
    u = polygon([[3, -1], [3, 3], [7, 3], [7, -1], [6, -1], [6, 2], [4, 2], [4, -1]])
    env = scene(Obstacle("u", u), start=(5.0, -3.0), goal=(5.0, -3.0))
    report = assert_valid(env, timed(ROBOT, (5, -3), (5, 1.5), (5, -3)))  # up to touch its top
    assert report.min_clearance == pytest.approx(0.0, abs=1e-12)


# --- planted collisions with static obstacles --------------------------------------------------


def test_rejects_a_leg_through_a_polygon() -> None:
    env = scene(Obstacle("box", rectangle((4, -1), (6, 1))))
    v = only(verify(env, timed(ROBOT, (0, 0), (10, 0))), "collision")
    assert v.obstacle_id == "box"
    assert v.time is not None and v.point is not None
    # The worst approach is where the leg first reaches the box (distance 0 from then on).
    assert v.time == pytest.approx(8.0) and v.point == pytest.approx((4.0, 0.0))
    assert "'box'" in v.message


def test_polygon_orientation_does_not_matter() -> None:
    box = rectangle((4, -1), (6, 1))
    clockwise = Polygon(as_points(box.vertices[::-1]))
    w = timed(ROBOT, (0, 0), (10, 0))
    assert verify(scene(Obstacle("box", box)), w) == verify(scene(Obstacle("box", clockwise)), w)


def test_rejects_a_leg_across_a_concave_notch_with_both_ends_outside() -> None:
    # The leg's ends are outside the polygon and its vertices are far from the leg: only the
    # crossing of the arms' edges betrays it.
    u = polygon([[2, -3], [8, -3], [8, 3], [7, 3], [7, -2], [3, -2], [3, 3], [2, 3]])
    env = scene(Obstacle("u", u), start=(0.0, 0.5), goal=(10.0, 0.5))
    report = verify(env, timed(ROBOT, (0, 0.5), (10, 0.5)))
    v = only(report, "collision")
    assert v.obstacle_id == "u"
    assert v.point == pytest.approx((2.0, 0.5))  # where it first reaches the left arm
    assert report.min_clearance == -SAFETY


def test_rejects_a_leg_that_crosses_a_thin_spike_between_its_vertices() -> None:
    spike = polygon([[5, -3], [5.01, -3], [5.005, 3]])
    env = scene(Obstacle("spike", spike))
    v = only(verify(env, timed(ROBOT, (0, 0), (10, 0))), "collision")
    assert v.obstacle_id == "spike"


def test_rejects_a_leg_that_grazes_a_circle_by_less_than_the_safety_distance() -> None:
    env = scene(Obstacle("disc", circle(5, 1.0, 0.5 + 1e-3)))  # 0.499 m from the route
    report = verify(env, timed(ROBOT, (0, 0), (10, 0)))
    v = only(report, "collision")
    assert v.obstacle_id == "disc"
    assert v.time == pytest.approx(10.0) and v.point == pytest.approx((5.0, 0.0))
    assert report.min_clearance == pytest.approx(-1e-3)


def test_rejects_a_start_inside_an_envelope_even_when_driving_away() -> None:
    env = dataclasses.replace(load_environment("edge-start-blocked"), goal=(0.5, 3.0))
    v = only(verify(env, timed(env.robot, env.start, env.goal)), "collision")
    assert v.obstacle_id == "box" and v.time == 0.0 and v.point == env.start


def test_reports_one_collision_per_leg_and_obstacle_in_time_order() -> None:
    env = scene(Obstacle("a", rectangle((2, -1), (3, 1))), Obstacle("b", circle(7, 0, 0.5)), goal=(0.0, 0.2))
    report = verify(env, timed(ROBOT, (0, 0), (10, 0), (0, 0.2)))
    assert [(v.obstacle_id, v.kind) for v in report.violations] == [
        ("a", "collision"),
        ("b", "collision"),
        ("b", "collision"),
        ("a", "collision"),
    ]
    times = [v.time for v in report.violations if v.time is not None]
    assert len(times) == 4 and times == sorted(times)


# --- moving obstacles --------------------------------------------------------------------------


def test_rejects_a_moving_obstacle_crossing_a_waiting_robot() -> None:
    # The robot waits at the start for 10 s; a disc crosses it from below at t = 5 and stops far
    # above. At every waypoint and knot time the robot is clear: only the interval check sees it.
    cart = Obstacle("cart", circle(0, -5, 0.5), Trajectory.from_velocity((0.0, 1.0), until=10.0))
    env = scene(cart)
    w = timed(ROBOT, (0, 0), 10.0, (10, 0))
    for x, y, t in w:
        assert clearance_at(cart, (x, y), t) > SAFETY
    v = only(verify(env, w), "collision")
    assert v.obstacle_id == "cart"
    assert v.time == pytest.approx(5.0) and v.point == pytest.approx((0.0, 0.0))


def test_accepts_waiting_until_a_moving_obstacle_has_passed() -> None:
    cart = Obstacle("cart", circle(5, -10, 0.5), Trajectory.from_velocity((0.0, 1.0), until=20.0))
    env = scene(cart)
    v = only(verify(env, timed(ROBOT, (0, 0), (10, 0))), "collision")  # straight on: both at (5, 0)
    assert v.time == pytest.approx(10.0)
    assert_valid(env, timed(ROBOT, (0, 0), (3, 0), 10.0, (10, 0)))  # 1 m beside its route, 10 s


def test_rejects_a_hit_between_two_knot_times() -> None:
    # The obstacle's knots are t = 0, 10, 25; the robot's waypoints t = 0, 10. The two are far
    # apart at every one of those instants, yet they meet at (5, 0) at t = 5.
    cart = Obstacle(
        "cart",
        circle(5, -5, 0.5),
        Trajectory.from_path(as_points([[5, -5]])[0], as_points([[5, 5], [20, 5]]), 1.0),
    )
    assert cart.trajectory is not None and cart.trajectory.times.tolist() == [0.0, 10.0, 25.0]
    robot = Robot(0.25, 0.25, 1.0)
    env = Environment(robot, (0.0, 0.0), (10.0, 0.0), (cart,))
    w = timed(robot, (0, 0), (10, 0))
    for t in [0.0, 10.0, 25.0]:
        here = (min(t, 10.0), 0.0)
        assert clearance_at(cart, here, t) > SAFETY
    v = only(verify(env, w), "collision")
    assert v.obstacle_id == "cart"
    assert v.time == pytest.approx(5.0) and v.point == pytest.approx((5.0, 0.0))


def test_rejects_an_obstacle_that_never_stops() -> None:
    # velocity without `until`: a single knot at t = 0, all its motion is the tail velocity.
    # It catches up with the robot from behind at t = 10, x = 5.
    chaser = Obstacle("chaser", circle(-15, 0, 0.5), Trajectory.from_velocity((2.0, 0.0), until=None))
    assert chaser.trajectory is not None and chaser.trajectory.times.tolist() == [0.0]
    v = only(verify(scene(chaser), timed(ROBOT, (0, 0), (10, 0))), "collision")
    assert v.obstacle_id == "chaser"
    assert v.time == pytest.approx(10.0) and v.point == pytest.approx((5.0, 0.0))
    stops = Obstacle("chaser", circle(-15, 0, 0.5), Trajectory.from_velocity((2.0, 0.0), until=3.0))
    assert_valid(scene(stops), timed(ROBOT, (0, 0), (10, 0)))


def test_rejects_driving_into_an_obstacle_that_has_parked_on_the_route() -> None:
    env = load_environment("edge-moving-parks")
    v = only(verify(env, timed(env.robot, env.start, env.goal)), "collision")
    assert v.obstacle_id == "cart"


def test_rejects_the_head_on_straight_line() -> None:
    env = load_environment("edge-head-on")
    v = only(verify(env, timed(env.robot, env.start, env.goal)), "collision")
    assert v.obstacle_id == "oncoming"


def test_what_happens_after_arrival_is_not_judged() -> None:
    # The obstacle drives onto the goal after the robot has arrived there (t = 20).
    late = Obstacle("late", circle(10, -30, 0.5), Trajectory.from_velocity((0.0, 1.0), until=None))
    assert_valid(scene(late), timed(ROBOT, (0, 0), (10, 0)))


small = st.tuples(st.floats(-3, 3), st.floats(-3, 3))


@settings(max_examples=100, deadline=None)
@given(
    small,
    small,
    st.floats(0.5, 30),
    st.one_of(st.none(), st.lists(small, min_size=1, max_size=3)),
    st.booleans(),
)
def test_moving_clearance_agrees_with_dense_sampling(
    origin: tuple[float, float],
    velocity: tuple[float, float],
    until: float,
    path: list[tuple[float, float]] | None,
    use_polygon: bool,
) -> None:
    """Brute-force reference: the exact minimum is never above any sample and never far below.

    The obstacle moves either with ``velocity`` until ``until`` or along ``path`` at speed 1; the
    robot waits 3 s, then crosses. The reference computes the obstacle's offsets on its own.
    """
    if use_polygon:
        shape: Shape = polygon(np.array([[0, 0], [1, 0], [1.5, 1], [0.2, 0.6], [0.5, 0.4]]) + origin)
    else:
        shape = circle(origin[0], origin[1], 0.6)
    ts = np.linspace(0.0, 3.0 + math.hypot(8, 4) / 0.5, 20001)
    if path is None:
        trajectory = Trajectory.from_velocity(velocity, until)
        offset = np.asarray(velocity) * np.minimum(ts, until)[:, None]
        top_speed = math.hypot(*velocity)
    else:
        reference = shape.centroid
        trajectory = Trajectory.from_path(reference, as_points(path), 1.0)
        corners = np.vstack([reference, path])
        knots = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(corners, axis=0).T))])
        offset = np.c_[np.interp(ts, knots, corners[:, 0]), np.interp(ts, knots, corners[:, 1])] - reference
        top_speed = 1.0
    obstacle = Obstacle("o", shape, trajectory)
    env = Environment(Robot(0.1, 0.1, 0.5), (-4.0, -2.0), (4.0, 2.0), (obstacle,))
    w = timed(env.robot, (-4, -2), 3.0, (4, 2))
    assert float(w[-1, 2]) == pytest.approx(ts[-1])
    exact = verify(env, w).min_clearance + env.robot.safety
    robot = np.c_[np.interp(ts, w[:, 2], w[:, 0]), np.interp(ts, w[:, 2], w[:, 1])]
    sampled = float(_distances(shape, robot - offset).min())
    step = float(ts[1] - ts[0]) * (env.robot.speed + top_speed)
    assert exact <= sampled + 1e-9
    assert exact >= sampled - step


def _distances(shape: Shape, points: Array) -> Array:
    """Distances from ``points`` to ``shape`` at its time-0 placement (shapely for polygons)."""
    if isinstance(shape, Circle):
        return np.asarray(
            np.maximum(np.hypot(*(points - shape.center).T) - shape.radius, 0.0), dtype=np.float64
        )
    return np.asarray(shapely.distance(shapely.Polygon(shape.vertices), shapely.points(points)))


# --- rules on the waypoints --------------------------------------------------------------------


def test_rejects_the_wrong_speed() -> None:
    w = timed(ROBOT, (0, 0), (10, 0))
    w[1, 2] *= 1.1
    v = only(verify(scene(), w), "speed")
    assert "0.4545" in v.message


def test_rejects_a_speed_off_by_more_than_a_millionth() -> None:
    w = timed(ROBOT, (0, 0), (10, 0))
    close = w.copy()
    close[1, 2] *= 1 + 1e-7
    assert verify(scene(), close).ok
    far = w.copy()
    far[1, 2] *= 1 + 1e-5
    assert kinds(verify(scene(), far)) == ["speed"]


def test_rejects_a_teleport() -> None:
    w = np.array([[0, 0, 0], [5, 0, 0], [10, 0, 10]], dtype=np.float64)
    v = only(verify(scene(), w), "teleport")  # the second leg is 5 m in 10 s, at robot speed
    assert v.time == 0.0


def test_rejects_time_running_backwards() -> None:
    w = np.array([[0, 0, 0], [0, 0, 5], [0, 0, 4], [10, 0, 24]], dtype=np.float64)
    v = only(verify(scene(), w), "time")
    assert v.time == 5.0


def test_rejects_not_starting_at_the_start_or_at_time_zero() -> None:
    off = timed(ROBOT, (0, 0.1), (10, 0))
    assert kinds(verify(scene(), off)) == ["start"]
    late = timed(ROBOT, (0, 0), (10, 0))
    late[:, 2] += 1.0
    assert kinds(verify(scene(), late)) == ["start"]


def test_rejects_not_ending_at_the_goal() -> None:
    v = only(verify(scene(), timed(ROBOT, (0, 0), (9.9, 0))), "goal")
    assert v.point == (9.9, 0.0)


def test_rejects_leaving_the_workspace() -> None:
    env = scene(workspace=Workspace(-1, -1, 11, 1))
    assert_valid(env, timed(ROBOT, (0, 0), (5, 1), (10, 0)))  # on the boundary is inside
    v = only(verify(env, timed(ROBOT, (0, 0), (5, 1.5), (10, 0))), "workspace")
    assert v.point == (5.0, 1.5)


def test_rejects_empty_and_malformed_waypoints() -> None:
    assert kinds(verify(scene(), np.empty((0, 3)))) == ["empty"]
    assert kinds(verify(scene(), np.zeros((3, 2)))) == ["malformed"]
    w = timed(ROBOT, (0, 0), (10, 0))
    w[1, 0] = np.nan
    assert kinds(verify(scene(), w)) == ["malformed"]


def test_assert_valid_lists_every_violation() -> None:
    env = scene(Obstacle("box", rectangle((4, -1), (6, 1))))
    w = timed(ROBOT, (0, 0.2), (10, 0.2))
    with pytest.raises(AssertionError) as caught:
        assert_valid(env, w)
    text = str(caught.value)
    assert "3 violations" in text
    assert "[start]" in text and "[goal]" in text and "[collision]" in text and "'box'" in text


# --- exactness against shapely -----------------------------------------------------------------

# Coordinates to a nanometre: subnormal noise makes GEOS, the oracle, answer inf.
coord = st.floats(min_value=-10, max_value=10, allow_nan=False, allow_infinity=False).map(
    lambda v: round(v, 9)
)
point = st.tuples(coord, coord)


def _segment_clearance(shape: Shape, a: tuple[float, float], b: tuple[float, float]) -> float:
    """verify's exact distance from the static leg ``a b`` to ``shape``, through the public API."""
    robot = Robot(0.25, 0.25, 1.0)
    env = Environment(robot, a, b, (Obstacle("o", shape),))
    w = timed(robot, a, b) if a != b else np.array([[a[0], a[1], 0.0]])
    return verify(env, w).min_clearance + robot.safety


@settings(max_examples=200, deadline=None)
@given(st.lists(point, min_size=3, max_size=12), point, point)
def test_segment_to_convex_polygon_clearance_agrees_with_shapely(
    cloud: list[tuple[float, float]], a: tuple[float, float], b: tuple[float, float]
) -> None:
    hull = shapely.MultiPoint(cloud).convex_hull
    assume(hull.geom_type == "Polygon" and hull.area > 1e-6)
    shape = polygon(hull.exterior.coords[:-1])
    expected = (shapely.LineString([a, b]) if a != b else shapely.Point(a)).distance(hull)
    assert _segment_clearance(shape, a, b) == pytest.approx(expected, abs=1e-9)


@settings(max_examples=150, deadline=None)
@given(st.lists(st.floats(0.3, 4.0), min_size=5, max_size=12), point, point)
def test_segment_to_concave_polygon_clearance_agrees_with_shapely(
    radii: list[float], a: tuple[float, float], b: tuple[float, float]
) -> None:
    angles = np.linspace(0.0, 2 * math.pi, len(radii), endpoint=False)
    star = np.c_[np.cos(angles), np.sin(angles)] * np.asarray(radii)[:, None]
    expected = (shapely.LineString([a, b]) if a != b else shapely.Point(a)).distance(shapely.Polygon(star))
    assert _segment_clearance(polygon(star), a, b) == pytest.approx(expected, abs=1e-9)


@settings(max_examples=100, deadline=None)
@given(point, st.floats(0.1, 5.0), point, point)
def test_segment_to_circle_clearance_is_centre_distance_minus_radius(
    centre: tuple[float, float], r: float, a: tuple[float, float], b: tuple[float, float]
) -> None:
    expected = max(
        0.0, (shapely.LineString([a, b]) if a != b else shapely.Point(a)).distance(shapely.Point(centre)) - r
    )
    assert _segment_clearance(circle(*centre, r), a, b) == pytest.approx(expected, abs=1e-9)


# --- independence and speed --------------------------------------------------------------------


def test_verify_shares_no_code_with_the_planners() -> None:
    module = importlib.import_module("planner.verify")  # planner.verify itself is the function
    tree = ast.parse(Path(module.__file__ or "").read_text())
    imported = {node.module for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)}
    imported |= {
        alias.name for node in ast.walk(tree) if isinstance(node, ast.Import) for alias in node.names
    }
    assert imported <= {"__future__", "dataclasses", "typing", "numpy", "numpy.typing", "geometry", "model"}


def test_verifies_a_thousand_obstacle_plan_well_under_a_second() -> None:
    env = load_environment("scale-1000")
    rng = np.random.default_rng(1000)
    stops = [env.start, *map(tuple, rng.uniform(0, 200, size=(48, 2))), env.goal]
    w = timed(env.robot, *stops)
    verify(env, w)  # warm up
    started = time.perf_counter()
    report = verify(env, w)
    elapsed = time.perf_counter() - started
    assert not report.ok  # random legs through a dense field
    assert elapsed < 0.5
