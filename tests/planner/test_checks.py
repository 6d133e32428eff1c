"""Specification of :func:`planner.checks.check_environment` with and without a prepared map's
static shapes: a query that shares a prepared map is held to exactly the rules of one that does not.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import planner
from planner import Circle, Environment, Obstacle, PlannerError, Trajectory, polygon
from planner.checks import StaticShapes, check_environment
from planner.shortest.visibility import prepare
from tests.scenarios import SCENARIO_NAMES, load_environment

from .strategies import HEIGHT, WIDTH, environments


def _outcome(
    env: Environment, static: StaticShapes | None = None, *, ends_clear: bool = False
) -> tuple[str, ...] | None:
    """``None`` when ``env`` passes; else the error's class, message, obstacle, field and point."""
    try:
        check_environment(env, static=static, ends_clear=ends_clear)
    except PlannerError as exc:
        return (type(exc).__name__, exc.message, str(exc.obstacle_id), str(exc.field), str(exc.point))
    return None


def _valid_shapes(env: Environment) -> StaticShapes | None:
    """The static shapes of ``env``'s static part, as a prepared map keeps them (``None`` when
    the static part itself is invalid: no map is prepared from it)."""
    try:
        return check_environment(dataclasses.replace(env, obstacles=env.static_obstacles))
    except planner.InvalidEnvironment:
        return None
    except (planner.StartBlocked, planner.GoalBlocked):
        # the shapes are valid; only this start or goal is not: check them from a free spot
        far = (1e6, 1e6)
        return check_environment(
            dataclasses.replace(env, obstacles=env.static_obstacles, start=far, goal=far, workspace=None)
        )


@pytest.mark.parametrize("name", SCENARIO_NAMES)
def test_each_scenario_is_judged_alike_with_its_static_shapes(name: str) -> None:
    env = load_environment(name)
    shapes_ = _valid_shapes(env)
    if shapes_ is None:
        pytest.skip("the scenario's static part is invalid: nothing is prepared from it")
    assert _outcome(env, shapes_) == _outcome(env)


# Random environments with a start and goal anywhere in the box: free, touching or blocked.
queries = st.builds(
    lambda env, sx, sy, gx, gy: dataclasses.replace(env, start=(sx, sy), goal=(gx, gy)),
    environments(max_static=5, max_moving=3),
    st.floats(0.0, WIDTH),
    st.floats(0.0, HEIGHT),
    st.floats(0.0, WIDTH),
    st.floats(0.0, HEIGHT),
)


@settings(max_examples=150, deadline=None)
@given(queries)
def test_any_start_and_goal_are_judged_alike_with_the_static_shapes(query: Environment) -> None:
    """Blocked starts and goals (static and moving obstacles) come out the same, to the message."""
    shapes_ = _valid_shapes(query)
    assert shapes_ is not None
    assert _outcome(query, shapes_) == _outcome(query)


@settings(max_examples=150, deadline=None)
@given(queries)
def test_ends_a_prepared_map_finds_clear_are_judged_alike_without_measuring_the_static_shapes(
    query: Environment,
) -> None:
    """``planner.plan`` asks its map's kernel whether anything static is within radius + clearance
    of the start and goal; where nothing is, the checks skip the static shapes for them. The map
    is never wrong about that, and the outcome (moving obstacles, workspace) stays the same."""
    shapes_ = _valid_shapes(query)
    assert shapes_ is not None
    m = prepare(query.static_obstacles, query.robot)
    for p in (query.start, query.goal):
        if m.clear_of_obstacles(p):
            nearest = min(
                (float(o.shape.distance(np.array(p))) for o in query.static_obstacles), default=np.inf
            )
            assert nearest >= query.robot.safety - 1e-9
    if m.clear_of_obstacles(query.start) and m.clear_of_obstacles(query.goal):
        assert _outcome(query, shapes_, ends_clear=True) == _outcome(query)


@pytest.mark.parametrize("gap", [-0.05, -2e-6, -5e-7, 0.0, 5e-7, 2e-6, 0.05])
@pytest.mark.parametrize("robot_size", [0.3, 0.0])
def test_ends_at_the_safety_distance_of_a_static_polygon_are_judged_alike(
    gap: float, robot_size: float
) -> None:
    """With static shapes, only the polygons the tree finds within radius + clearance are
    measured: an end just inside, at, or just outside that distance (or the touching tolerance
    around it, or inside the polygon for a point robot) is judged as without them."""
    square = polygon([[2.0, 2.0], [4.0, 2.0], [4.0, 4.0], [2.0, 4.0]])
    others = tuple(Obstacle(f"c{k}", Circle(np.array([8.0 + k, 8.0]), 0.2)) for k in range(3))
    robot = planner.Robot(robot_size, 0.0, 1.0)
    far = (9.0, 1.0)
    shapes_ = check_environment(Environment(robot, far, far, (Obstacle("sq", square), *others)))
    for end in ("start", "goal"):
        p = (4.0 + robot_size + gap, 3.0)
        at = {"start": p, "goal": far} if end == "start" else {"start": far, "goal": p}
        query = Environment(robot, at["start"], at["goal"], (Obstacle("sq", square), *others))
        outcome = _outcome(query, shapes_)
        assert outcome == _outcome(query)
        assert (outcome is not None) == (gap < -1e-6), outcome  # blocked only beyond the tolerance


@settings(max_examples=60, deadline=None)
@given(environments(max_static=4, max_moving=0), st.integers(0, 4))
def test_a_bad_moving_polygon_is_still_refused_with_the_static_shapes(env: Environment, at: int) -> None:
    """The moving obstacles a query adds are checked in full; the first bad one is named."""
    shapes_ = _valid_shapes(env)
    assert shapes_ is not None
    closed = polygon([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 0.0]])  # last point repeats the first
    bowtie = polygon([[0.0, 0.0], [1.0, 1.0], [1.0, 0.0], [0.0, 1.0]])
    drift = Trajectory.from_velocity((1.0, 0.0), None)
    moving = [Obstacle(f"m{k}", bad, drift) for k, bad in enumerate((closed, bowtie))]
    obstacles = list(env.obstacles)
    for m in moving:
        obstacles.insert(min(at, len(obstacles)), m)
    query = dataclasses.replace(env, obstacles=tuple(obstacles))
    outcome = _outcome(query, shapes_)
    assert outcome == _outcome(query)
    assert outcome is not None and outcome[0] == "InvalidEnvironment" and outcome[3].endswith(".shape.points")


def test_a_moving_polygon_seen_before_is_judged_as_the_first_time() -> None:
    """Small moving polygons found valid are remembered (a robot's loop sends the same shapes with
    each request): a second query with them, blocked or not, comes out as the first and as a check
    without static shapes (which never uses the memory)."""
    pillar = Obstacle("pillar", Circle(np.array([8.0, 8.0]), 0.5))
    env = Environment(planner.Robot(0.2, 0.1, 1.0), (1.0, 1.0), (9.0, 1.0), (pillar,))
    shapes_ = check_environment(env)
    square = polygon([[2.0, 2.0], [3.0, 2.0], [3.0, 3.0], [2.0, 3.0]])
    drift = Trajectory.from_velocity((0.1, 0.0), None)
    for start in [(1.0, 1.0), (2.5, 2.5)]:  # clear of the square, then inside it
        query = dataclasses.replace(env, start=start, obstacles=(pillar, Obstacle("m", square, drift)))
        first, again = _outcome(query, shapes_), _outcome(query, shapes_)
        assert first == again == _outcome(query)
    assert first is not None and first[0] == "StartBlocked" and first[2] == "m"


def test_static_shapes_of_another_static_part_are_refused() -> None:
    env = load_environment("paper-static")
    shapes_ = check_environment(env)
    other = dataclasses.replace(env, obstacles=env.obstacles[1:])
    with pytest.raises(ValueError, match="not those of this environment"):
        check_environment(other, static=shapes_)
    moved = dataclasses.replace(
        env, obstacles=(Obstacle("c", Circle(np.array([1.0, 10.0]), 0.2)), *env.obstacles[1:])
    )
    with pytest.raises(ValueError, match="not those of this environment"):
        check_environment(moved, static=shapes_)


def test_a_prepared_map_keeps_its_static_shapes_and_plans_as_without() -> None:
    env = load_environment("paper-static")
    prepared = planner.prepare(env)
    assert prepared.static_shapes is not None
    assert prepared.static_shapes.kinds == tuple(
        "circle" if isinstance(o.shape, Circle) else "polygon" for o in env.static_obstacles
    )
    assert prepared.static_shapes.nbytes > 0
    blocked = dataclasses.replace(env, start=(11.2, 5.0))  # the centre of the pillar
    with pytest.raises(planner.StartBlocked) as with_map:
        planner.plan(blocked, prepared=prepared)
    with pytest.raises(planner.StartBlocked) as without:
        planner.plan(blocked)
    assert (with_map.value.message, with_map.value.obstacle_id) == (without.value.message, "pillar")
    a, b = planner.plan(env, prepared=prepared), planner.plan(env)
    assert np.array_equal(a.waypoints, b.waypoints)


def test_an_end_beside_a_rectangle_thinner_than_a_square_can_hold_is_measured_without_a_warning() -> None:
    """Found by schemathesis: a rectangle 7e-172 m thin, whose short edges' squared length
    underflows. GEOS measures those edges as the points they are, but its division left the
    floating-point flag that numpy turns into a RuntimeWarning (an error under the tests'
    settings, so a 500). The start is blocked, and said so."""
    sliver = Obstacle("a", planner.rectangle((-392004139.6496757, 5.8e-195), (0.41, 6.8e-172)))
    env = Environment(
        planner.Robot(319804258.2, 0.0, 1.0), (0.0, 213221470.9), (100198424.9, 362345861.6), (sliver,)
    )
    with pytest.raises(planner.StartBlocked) as blocked:
        check_environment(env)
    assert blocked.value.obstacle_id == "a"
