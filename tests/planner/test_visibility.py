"""The visibility planner: shortest paths that the verifier accepts, as short as a brute-force
reference, never longer than the paper's, symmetric, and a prepared map that answers many queries."""

from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import planner
from planner import (
    Budget,
    BudgetExceeded,
    Circle,
    Environment,
    NoPath,
    Obstacle,
    Robot,
    Workspace,
    polygon,
    rectangle,
)
from planner.checks import check_environment
from planner.envelopes import PATH_LENGTH_BOUND as POLYGON_BOUND
from planner.envelopes import envelope_geometry
from planner.geometry import Array, polyline_length
from planner.model import Shape
from planner.shortest.visibility import PATH_LENGTH_BOUND, StaticMap, path_plan, prepare, shortest_path
from planner.timing.sipp import plan_visibility
from planner.verify import assert_valid
from tests.planner.reference import reference_length
from tests.scenarios import SCENARIO_NAMES, load_document, load_environment

STATIC = [n for n in SCENARIO_NAMES if not load_environment(n).moving_obstacles]
SMALL = [n for n in STATIC if not n.startswith(("scale", "paper"))]


def _reachable(name: str) -> bool:
    return bool(load_document(name)["expect"]["reachable"])


def _verify(env: Environment, plan: planner.Plan) -> None:
    from planner.verify import verify  # written alongside; imported late on purpose

    report = verify(env, plan)
    assert report.ok, [v.message for v in report.violations]


def _reference(env: Environment, m: StaticMap) -> float:
    """The brute-force shortest path around the envelopes as GEOS builds them (arcs circumscribed
    in 0.1 rad steps: at most ``POLYGON_BOUND`` longer than the true shortest path), through every
    ring vertex. Independent of the kernel: it shares no code with it."""
    import shapely

    w = env.workspace
    box = None if w is None else (w.min_x, w.min_y, w.max_x, w.max_y)
    shapes = [o.shape for o in env.obstacles if not o.is_moving]
    geometry = envelope_geometry(shapes, env.robot.safety - m.tol, "exact")
    rings = shapely.get_rings(shapely.get_parts(geometry))
    points = np.vstack([shapely.get_coordinates(r)[:-1] for r in rings]) if len(rings) else np.zeros((0, 2))
    return reference_length(geometry, points, np.asarray(env.start), np.asarray(env.goal), box, tol=m.tol)


def _matches_reference(ours: float, ref: float) -> bool:
    """Ours is the true shortest path plus at most PATH_LENGTH_BOUND; the reference the same path
    around circumscribed 0.1 rad polygons, at most POLYGON_BOUND longer than the true one."""
    return ref / (1 + POLYGON_BOUND) - 1e-9 <= ours <= ref * (1 + PATH_LENGTH_BOUND) + 1e-9


def _length(m: StaticMap, a: tuple[float, float], b: tuple[float, float]) -> float:
    return polyline_length(shortest_path(m, a, b)[0])


# --- every static scenario --------------------------------------------------------------------------


@pytest.mark.parametrize("name", [n for n in STATIC if _reachable(n)])
def test_static_scenarios_give_verified_plans_no_longer_than_the_papers(name: str) -> None:
    env = load_environment(name)
    ours = plan_visibility(env, envelope="exact", budget=Budget(30.0))
    _verify(env, ours)
    assert ours.algorithm == "visibility"
    assert ours.lower_bound == pytest.approx(ours.length / env.robot.speed)
    assert ours.duration == pytest.approx(ours.length / env.robot.speed)
    assert {"vertices", "expansions", "visibility_checks"} <= set(ours.stats)
    from planner.paper.waiting import plan_direction  # written alongside

    paper = plan_direction(env, envelope="box", budget=Budget(30.0))
    assert ours.length <= paper.length + 1e-6


@pytest.mark.parametrize("name", [n for n in SMALL if _reachable(n)])
def test_small_scenarios_match_the_brute_force_reference(name: str) -> None:
    env = load_environment(name)
    m = prepare(env.obstacles, env.robot, workspace=env.workspace)
    ours = _length(m, env.start, env.goal)
    assert _matches_reference(ours, _reference(env, m))


@pytest.mark.parametrize("name", ["edge-goal-walled", "edge-gap-narrow"])
def test_walled_goal_and_narrow_gap_have_no_path(name: str) -> None:
    env = load_environment(name)
    m = prepare(env.obstacles, env.robot, workspace=env.workspace)
    with pytest.raises(NoPath):
        shortest_path(m, env.start, env.goal)
    assert _reference(env, m) == math.inf


def test_a_gap_of_exactly_twice_the_safety_distance_stays_open() -> None:
    env = load_environment("edge-gap-exact")
    m = prepare(env.obstacles, env.robot, workspace=env.workspace)
    path, _ = shortest_path(m, env.start, env.goal)
    assert len(path) == 2  # straight through the gap
    assert m.segment_free(env.start, env.goal)


def test_the_u_trap_is_left_around_not_into() -> None:
    env = load_environment("edge-u-trap")
    plan = plan_visibility(env, envelope="exact")
    _verify(env, plan)
    assert plan.length > math.dist(env.start, env.goal) + 1.0


@pytest.mark.parametrize("name", ["edge-large-coords", "edge-no-workspace"])
def test_large_coordinates_and_no_workspace(name: str) -> None:
    env = load_environment(name)
    plan = plan_visibility(env, envelope="exact")
    _verify(env, plan)
    if env.workspace is None:
        assert plan.waypoints[:, 1].min() < 0  # around the wall into negative coordinates


def test_box_envelopes_work_too_and_are_never_shorter() -> None:
    env = load_environment("paper-static")
    exact = plan_visibility(env, envelope="exact")
    box = plan_visibility(env, envelope="box")
    _verify(env, box)
    assert exact.length <= box.length + 1e-9


# --- random scenes ----------------------------------------------------------------------------------

WS = Workspace(0.0, 0.0, 12.0, 8.0)
ROBOT = Robot(0.2, 0.1, 1.0)


@st.composite
def scene_shapes(draw: st.DrawFn) -> Shape:
    """A rectangle, disc or star-shaped (convex or concave) polygon between start and goal."""
    cx, cy = draw(st.floats(2.5, 9.5)), draw(st.floats(0.5, 7.5))
    kind = draw(st.sampled_from(["rectangle", "circle", "polygon", "polygon"]))
    if kind == "rectangle":
        w, h = draw(st.floats(0.2, 3.0)), draw(st.floats(0.2, 3.0))
        return rectangle((cx - w / 2, cy - h / 2), (cx + w / 2, cy + h / 2))
    if kind == "circle":
        return Circle(np.array([cx, cy]), draw(st.floats(0.1, 1.2)))
    n = draw(st.integers(3, 8))
    gaps = np.array(draw(st.lists(st.floats(0.3, 1.0), min_size=n, max_size=n)))
    angles = np.cumsum(gaps) / gaps.sum() * 2 * math.pi
    radii = np.array(draw(st.lists(st.floats(0.3, 1.8), min_size=n, max_size=n)))
    return polygon(np.column_stack((cx + radii * np.cos(angles), cy + radii * np.sin(angles))))


@st.composite
def scenes(draw: st.DrawFn) -> Environment:
    count = draw(st.integers(3, 8))
    obstacles = tuple(Obstacle(f"o{i}", draw(scene_shapes())) for i in range(count))
    # Start and goal on opposite sides, so most paths must find their way around obstacles.
    start = (draw(st.floats(0.3, 2.0)), draw(st.floats(0.3, 7.7)))
    goal = (draw(st.floats(10.0, 11.7)), draw(st.floats(0.3, 7.7)))
    env = Environment(ROBOT, start, goal, obstacles, WS)
    try:
        check_environment(env)
    except planner.PlannerError:
        assume(False)
    return env


@settings(
    max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much]
)
@given(env=scenes())
def test_random_scenes_match_the_reference_verify_and_are_symmetric(env: Environment) -> None:
    m = prepare(env.obstacles, env.robot, workspace=env.workspace)
    ref = _reference(env, m)
    if math.isinf(ref):
        with pytest.raises(NoPath):
            shortest_path(m, env.start, env.goal)
        return
    path, _ = shortest_path(m, env.start, env.goal)
    ours = polyline_length(path)
    assert _matches_reference(ours, ref)
    _verify(env, path_plan(path, env.robot.speed, envelope="exact"))
    back = _length(m, env.goal, env.start)
    assert back == pytest.approx(ours, rel=1e-9, abs=1e-9)


# --- the prepared map -------------------------------------------------------------------------------


def test_a_prepared_map_answers_many_queries_like_fresh_ones() -> None:
    env = load_environment("paper-static")
    m = prepare(env.obstacles, env.robot, workspace=env.workspace)
    queries = [((17.0, 1.0), (2.0, 11.0)), ((1.0, 6.0), (18.0, 6.0)), ((17.0, 1.0), (2.0, 11.0))]
    for a, b in queries:
        fresh = prepare(env.obstacles, env.robot, workspace=env.workspace)
        assert _length(m, a, b) == pytest.approx(_length(fresh, a, b), rel=1e-12)


def _free_pairs(env: Environment, m: StaticMap, count: int, seed: int) -> list[tuple[Array, Array]]:
    """``count`` start and goal pairs where the robot may stand, anywhere in the workspace."""
    ws = env.workspace
    assert ws is not None
    rng = np.random.default_rng(seed)
    points: list[Array] = []
    while len(points) < 2 * count:
        p = rng.uniform((ws.min_x, ws.min_y), (ws.max_x, ws.max_y))
        if m.point_free(p):
            points.append(p)
    return list(zip(points[::2], points[1::2], strict=True))


def _answers(m: StaticMap, pairs: list[tuple[Array, Array]]) -> list[Array | None]:
    out: list[Array | None] = []
    for a, b in pairs:
        try:
            out.append(shortest_path(m, a, b)[0])
        except NoPath:
            out.append(None)
    return out


def _same(ours: list[Array | None], theirs: list[Array | None]) -> bool:
    return all(
        (x is None and y is None) or (x is not None and y is not None and np.array_equal(x, y))
        for x, y in zip(ours, theirs, strict=True)
    )


def test_a_map_remembers_its_tangents_and_still_answers_exactly_like_one_that_keeps_nothing() -> None:
    env = load_environment("scale-100")
    statics = env.static_obstacles
    keeps = prepare(statics, env.robot, workspace=env.workspace)
    forgets = prepare(statics, env.robot, workspace=env.workspace, memo_bytes=0)
    pairs = _free_pairs(env, keeps, 40, seed=3)
    remembered = _answers(keeps, pairs)
    assert keeps.kernel.memo_bytes > 0
    assert forgets.kernel.memo_bytes == 0
    assert keeps.nbytes > forgets.nbytes  # the memo's budget is counted from the start
    assert _same(remembered, _answers(forgets, pairs))
    # Asked again, the map that remembers gives the same paths, bit for bit, with fewer tests.
    assert _same(_answers(keeps, pairs), remembered)
    found = [(a, b) for (a, b), x in zip(pairs, remembered, strict=True) if x is not None]

    def checks(m: StaticMap) -> int:
        return sum(shortest_path(m, a, b)[1]["visibility_checks"] for a, b in found)

    assert checks(keeps) < checks(forgets)


def test_a_full_memo_keeps_its_budget_and_the_answers_stay_the_same() -> None:
    env = load_environment("scale-100")
    statics = env.static_obstacles
    small = prepare(statics, env.robot, workspace=env.workspace, memo_bytes=20_000)
    forgets = prepare(statics, env.robot, workspace=env.workspace, memo_bytes=0)
    pairs = _free_pairs(env, small, 30, seed=5)
    assert _same(_answers(small, pairs), _answers(forgets, pairs))
    assert 0 < small.kernel.memo_bytes <= 20_000


def test_threads_sharing_one_map_and_its_memo_get_the_answers_of_one_alone() -> None:
    env = load_environment("scale-100")
    statics = env.static_obstacles
    shared = prepare(statics, env.robot, workspace=env.workspace)
    pairs = _free_pairs(env, shared, 24, seed=11)
    alone = _answers(prepare(statics, env.robot, workspace=env.workspace, memo_bytes=0), pairs)
    # The kernel releases the GIL while it searches: four threads fill the memo at once, each
    # asking the queries in another order.
    orders = [pairs[k:] + pairs[:k] for k in (0, 6, 12, 18)]
    with ThreadPoolExecutor(max_workers=4) as pool:
        results = list(pool.map(lambda order: _answers(shared, order), orders))
    for k, got in zip((0, 6, 12, 18), results, strict=True):
        assert _same(got, alone[k:] + alone[:k])


def test_the_map_offers_free_standing_points_around_its_corners() -> None:
    env = load_environment("paper-static")
    m = prepare(env.obstacles, env.robot, workspace=env.workspace)
    w = env.workspace
    assert w is not None
    assert m.vertices.shape[1] == 2 and not m.vertices.flags.writeable
    assert np.all(
        (m.vertices >= [w.min_x - m.tol, w.min_y - m.tol])
        & (m.vertices <= [w.max_x + m.tol, w.max_y + m.tol])
    )
    assert all(m.point_free(v) for v in m.vertices)
    assert any(m.segment_free(env.start, v) for v in m.vertices)
    assert m.point_free(env.start) and not m.point_free((5.0, 5.2))  # drum's centre


def test_segments_may_touch_and_run_along_envelopes_but_not_cross_them() -> None:
    env = load_environment("edge-touching-line")
    m = prepare(env.obstacles, env.robot, workspace=env.workspace)
    # The box's envelope edge lies on y = 3 (up to the build tolerance): along it is fine.
    assert m.segment_free((3.0, 3.0), (7.0, 3.0))
    assert not m.segment_free((3.0, 3.1), (7.0, 3.1))
    assert not m.segment_free((-1.0, 3.0), (2.0, 3.0))  # leaves the workspace


def test_a_start_exactly_at_the_safety_distance_leaves_around_the_disc() -> None:
    disc = Circle(np.array([5.0, 4.0]), 1.0)
    robot = Robot(0.3, 0.2, 1.0)
    start = (5.0 + 1.0 + robot.safety, 4.0)  # touching: exactly radius + clearance away
    env = Environment(robot, start, (0.5, 4.0), (Obstacle("disc", disc),), Workspace(0, 0, 10, 8))
    check_environment(env)
    m = prepare(env.obstacles, env.robot, workspace=env.workspace)
    assert m.point_free(start)
    plan = plan_visibility(env, envelope="exact")
    _verify(env, plan)
    # Round the safety circle (radius 1.5) from the start to the tangent towards the goal, 4.5
    # from the centre, then straight: the true shortest path, emitted at most 1e-4 longer.
    true = math.sqrt(4.5**2 - 1.5**2) + 1.5 * (math.pi - math.acos(1.5 / 4.5))
    assert true - 1e-9 <= plan.length <= true * (1 + PATH_LENGTH_BOUND)


def test_a_start_too_close_escapes_without_getting_closer() -> None:
    # planner.plan refuses it (StartBlocked); the prepared map itself lets it back away.
    disc = Circle(np.array([5.0, 4.0]), 1.0)
    env = Environment(ROBOT, (5.0, 5.1), (0.5, 4.0), (Obstacle("disc", disc),), WS)
    with pytest.raises(planner.StartBlocked):
        planner.plan(env)
    m = prepare(env.obstacles, env.robot, workspace=env.workspace)
    path, _ = shortest_path(m, env.start, env.goal)
    t = np.linspace(0.0, 1.0, 201)[:, None]
    first = path[0] + t * (path[1] - path[0])
    assert disc.distance(first).min() >= disc.distance(path[0]) - 1e-9
    for i in range(1, len(path) - 1):
        piece = path[i] + t * (path[i + 1] - path[i])
        assert disc.distance(piece).min() >= ROBOT.safety - 1e-6


def test_a_walled_in_start_has_no_path() -> None:
    env = load_environment("edge-goal-walled")
    m = prepare(env.obstacles, env.robot, workspace=env.workspace)
    with pytest.raises(NoPath):
        shortest_path(m, env.goal, env.start)


def test_the_budget_is_honoured() -> None:
    env = load_environment("scale-100")
    m = prepare(env.obstacles, env.robot, workspace=env.workspace)
    with pytest.raises(BudgetExceeded):
        shortest_path(m, env.start, env.goal, budget=Budget(0.0, stride=1))


def test_start_equal_to_goal_and_empty_scenes() -> None:
    env = load_environment("edge-empty")
    m = prepare(env.obstacles, env.robot, workspace=env.workspace)
    assert len(shortest_path(m, env.start, env.start)[0]) == 1
    path, stats = shortest_path(m, env.start, env.goal)
    assert len(path) == 2 and stats["vertices"] == 0


def test_unknown_envelope_is_invalid() -> None:
    env = load_environment("edge-empty")
    with pytest.raises(planner.InvalidEnvironment):
        prepare(env.obstacles, env.robot, envelope="round")


def test_a_goal_within_the_tolerance_of_the_start_is_one_tiny_step() -> None:
    """Found by the fleet tests: a goal 3e-16 m from the start was answered ``no_path`` (and 1e-20 m
    off, a 6.47 m detour): the search's tangents have no direction at that distance."""
    box = Obstacle("b", rectangle((3.0, 0.0), (4.0, 2.0)))
    for goal in [(1.0 + 3e-16, 1.0), (1.0, 1.0 + 1e-15), (1.0 + 1e-12, 1.0 - 1e-12)]:
        env = Environment(Robot(0.2, 0.1, 1.0), (1.0, 1.0), goal, (box,), Workspace(0, 0, 10, 10))
        result = planner.plan(env, time_budget=None)
        assert_valid(env, result)
        assert result.length < 1e-11


@pytest.mark.parametrize("name", SCENARIO_NAMES)
def test_a_map_holds_its_static_part_of_the_scene_extent(name: str) -> None:
    """The timing layer takes the static shapes' and workspace's part of ``env.extent`` (its
    tolerance's scale) from the map: with the ends and the moving shapes it is the extent itself."""
    env = load_environment(name)
    m = prepare(env.obstacles, env.robot, workspace=env.workspace)
    ends = (abs(env.start[0]), abs(env.start[1]), abs(env.goal[0]), abs(env.goal[1]))
    assert max(m.extent, *ends, *(o.shape.extent for o in env.moving_obstacles)) == env.extent


@pytest.mark.parametrize("height", [1e-100, 1e-200, 1e-300])
def test_a_sliver_thinner_than_a_square_can_hold_is_wrapped_like_a_thin_one(height: float) -> None:
    """A rectangle 1e-200 m thin has edges whose squared length underflows to 0: its corners
    still have directions, so the path goes round its end as round a sliver 1e-100 m thin
    (until the kernel's unit vectors fell back on hypot, no corner was a bend there, and the
    search answered a false no_path)."""
    robot = Robot(0.2, 0.0, 1.0)

    def plan_round(h: float) -> planner.Plan:
        sliver = Obstacle("sliver", rectangle((0.0, 0.0), (5.0, h)))
        env = Environment(robot, (-1.0, -3.0), (9.0, 8.0), (sliver,))
        got = planner.plan(env, time_budget=None)
        assert_valid(env, got)
        return got

    assert plan_round(height).duration == pytest.approx(plan_round(1e-3).duration, abs=1e-3)
