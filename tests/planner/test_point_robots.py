"""Point robots (issue 15): ``radius + clearance = 0``, and robots below the touching tolerance.

Distance 0 is touching: a point robot may start and end on an obstacle's edge or vertex, run along
edges and pass a corner two obstacles share; the interior stays forbidden. Every plan goes through
the verifier, which is specified here for the same rules; both planners take every case.
"""

from __future__ import annotations

import heapq
import math

import numpy as np
import pytest
import shapely

import planner
from planner import (
    Circle,
    Environment,
    GoalBlocked,
    NoPath,
    Obstacle,
    Robot,
    StartBlocked,
    Trajectory,
    Workspace,
    polygon,
    rectangle,
)
from planner.verify import assert_valid, verify

BOTH = ["visibility", "direction"]
TINY = [0.0, 1e-9, 1e-7]  # all below the touching tolerance: all plan like a point


def point(radius: float = 0.0, clearance: float = 0.0) -> Robot:
    return Robot(radius=radius, clearance=clearance, speed=1.0)


def cells(*corners: tuple[int, int]) -> tuple[Obstacle, ...]:
    """Unit cells by their lower-left corners."""
    return tuple(Obstacle(f"c{x}_{y}", rectangle((x, y), (x + 1, y + 1))) for x, y in corners)


def collisions(env: Environment, waypoints: np.ndarray) -> list[str | None]:
    """The obstacles a hand-written leg list collides with (start, goal, speed are not the point)."""
    return [v.obstacle_id for v in verify(env, waypoints).violations if v.kind == "collision"]


def plan_valid(env: Environment, algorithm: str) -> planner.Plan:
    result = planner.plan(env, algorithm=algorithm, time_budget=10.0)
    assert_valid(env, result)
    return result


def reference_length(env: Environment) -> float:
    """Shortest point-robot path among polygons, by brute force: nodes are all vertices, a segment is
    free when its interior meets no obstacle's interior (each obstacle on its own: running between
    two obstacles that share an edge is touching both)."""
    polys = [shapely.Polygon(o.shape.vertices) for o in env.obstacles]  # type: ignore[union-attr]
    pts = [np.asarray(env.start, float), np.asarray(env.goal, float)]
    pts += [v for o in env.obstacles for v in np.asarray(o.shape.vertices)]  # type: ignore[union-attr]
    ws = env.workspace
    if ws is not None:
        pts = [p for p in pts if ws.contains(p, 1e-12)]
    coords = np.array(pts)
    dist = [math.inf] * len(pts)
    dist[0] = 0.0
    heap = [(0.0, 0)]
    done = [False] * len(pts)
    while heap:
        d, u = heapq.heappop(heap)
        if done[u]:
            continue
        done[u] = True
        if u == 1:
            return d
        for v in range(len(pts)):
            if done[v]:
                continue
            nd = d + float(np.hypot(*(coords[v] - coords[u])))
            if nd >= dist[v]:
                continue
            line = shapely.LineString([coords[u], coords[v]])
            if not any(shapely.relate_pattern(line, p, "T********") for p in polys):
                dist[v] = nd
                heapq.heappush(heap, (nd, v))
    return math.inf


# --- what is blocked ------------------------------------------------------------------------------

SQUARE = (Obstacle("sq", rectangle((0.0, 0.0), (1.0, 1.0))),)


@pytest.mark.parametrize("radius", TINY)
@pytest.mark.parametrize("where", [(1.0, 0.5), (1.0, 1.0), (0.0, 0.0), (0.3, 1.0)])
def test_a_point_robot_may_start_and_end_on_an_edge_or_a_vertex(
    radius: float, where: tuple[float, float]
) -> None:
    planner.checks.check_environment(Environment(point(radius), where, (3.0, 3.0), SQUARE))
    planner.checks.check_environment(Environment(point(radius), (3.0, 3.0), where, SQUARE))


@pytest.mark.parametrize("radius", TINY)
def test_the_interior_stays_forbidden_for_a_point(radius: float) -> None:
    with pytest.raises(StartBlocked) as err:
        planner.checks.check_environment(Environment(point(radius), (0.5, 0.5), (3.0, 3.0), SQUARE))
    assert err.value.obstacle_id == "sq" and "deep inside" in err.value.message
    with pytest.raises(GoalBlocked):
        planner.checks.check_environment(Environment(point(radius), (3.0, 3.0), (0.999, 0.5), SQUARE))
    disc = (Obstacle("disc", Circle((0.0, 0.0), 1.0)),)
    planner.checks.check_environment(Environment(point(radius), (1.0, 0.0), (3.0, 3.0), disc))
    with pytest.raises(StartBlocked):
        planner.checks.check_environment(Environment(point(radius), (0.9, 0.0), (3.0, 3.0), disc))


def test_a_disc_above_the_touching_tolerance_is_still_blocked_on_an_edge() -> None:
    with pytest.raises(StartBlocked):
        planner.checks.check_environment(Environment(point(1e-5), (1.0, 0.5), (3.0, 3.0), SQUARE))


# --- the verifier agrees --------------------------------------------------------------------------

GRID = cells((0, 0), (1, 1), (1, 0))  # an L of three cells; (0, 0) and (1, 1) share the corner (1, 1)


@pytest.mark.parametrize("radius", TINY)
def test_the_verifier_lets_a_point_run_along_edges_and_through_a_shared_corner(radius: float) -> None:
    env = Environment(point(radius), (0.0, 2.0), (2.0, 2.0), cells((0, 0), (1, 1)))
    through_corner = np.array([[0.0, 2.0, 0.0], [1.0, 1.0, math.sqrt(2)], [2.0, 0.0, 2 * math.sqrt(2)]])
    along_edges = np.array([[0.0, 1.0, 0.0], [1.0, 1.0, 1.0], [1.0, 2.0, 2.0]])
    for w in (through_corner, along_edges):
        assert collisions(env, w) == []
        assert verify(env, w).min_clearance >= -1e-6


@pytest.mark.parametrize("radius", TINY)
def test_the_verifier_refuses_a_point_entering_an_interior(radius: float) -> None:
    env = Environment(point(radius), (0.0, 2.0), (2.0, 2.0), GRID)
    cut_corner = np.array([[0.5, 1.0, 0.0], [1.5, 2.0, math.sqrt(2)]])  # cuts the corner of (1, 1)
    across = np.array([[-1.0, 0.5, 0.0], [3.0, 0.5, 4.0]])  # through two cells
    graze = np.array([[0.0, 1.0 + 1e-8, 0.0], [1.0 + 1e-8, 2.0, math.sqrt(2)]])  # 1e-8 deep at most
    assert collisions(env, cut_corner) == ["c1_1"]
    assert verify(env, cut_corner).min_clearance == pytest.approx(-0.25 - radius, abs=1e-9)  # its depth
    assert set(collisions(env, across)) == {"c0_0", "c1_0"}
    assert collisions(env, graze) == []


def test_the_verifier_refuses_a_point_waiting_inside_and_a_mover_running_over_it() -> None:
    env = Environment(point(), (2.0, 0.5), (3.0, 0.5), SQUARE)
    assert not verify(env, np.array([[0.5, 0.5, 0.0], [0.5, 0.5, 1.0]])).ok
    mover = Obstacle("m", rectangle((-2.0, 0.0), (-1.0, 1.0)), Trajectory.from_velocity((1.0, 0.0), None))
    env = Environment(point(), (2.0, 0.5), (2.0, 0.5), (mover,))
    assert not verify(env, np.array([[2.0, 0.5, 0.0], [2.0, 0.5, 5.0]])).ok  # run over while waiting
    assert verify(env, np.array([[2.0, 0.5, 0.0], [2.0, 0.5, 3.0]])).ok  # touched at t = 3, no more
    grazing = Obstacle("g", rectangle((-2.0, 1.0), (-1.0, 2.0)), Trajectory.from_velocity((1.0, 0.0), None))
    env = Environment(point(), (2.0, 1.0), (2.0, 1.0), (grazing,))
    assert verify(env, np.array([[2.0, 1.0, 0.0], [2.0, 1.0, 9.0]])).ok  # slides along its bottom edge


# --- planners -------------------------------------------------------------------------------------


@pytest.mark.parametrize("algorithm", BOTH)
@pytest.mark.parametrize("radius", TINY)
def test_through_a_corner_two_cells_share(algorithm: str, radius: float) -> None:
    env = Environment(point(radius), (0.0, 2.0), (2.0, 0.0), cells((0, 0), (1, 1)))
    assert plan_valid(env, algorithm).length == pytest.approx(2 * math.sqrt(2), abs=1e-9)


@pytest.mark.parametrize("algorithm", BOTH)
@pytest.mark.parametrize("radius", TINY)
def test_along_the_edge_two_rows_of_cells_share(algorithm: str, radius: float) -> None:
    rows = cells(*[(x, y) for x in range(3) for y in range(2)])
    for start, goal, length in (((0.0, 1.0), (3.0, 1.0), 3.0), ((0.5, 1.0), (2.5, 1.0), 2.0)):
        env = Environment(point(radius), start, goal, rows)
        assert plan_valid(env, algorithm).length == pytest.approx(length, abs=1e-9)


DIAGONAL = cells(*[(i, 5 - i) for i in range(6)])  # a wall of cells meeting at corners, across a box
BOX6 = Workspace(0.0, 0.0, 6.0, 6.0)


@pytest.mark.parametrize("algorithm", BOTH)
@pytest.mark.parametrize("radius", TINY)
def test_a_wall_of_corner_touching_cells_is_passable_for_a_point(algorithm: str, radius: float) -> None:
    env = Environment(point(radius), (0.5, 0.5), (5.5, 5.5), DIAGONAL, BOX6)
    got = plan_valid(env, algorithm)
    assert got.length == pytest.approx(reference_length(env), abs=1e-9)


@pytest.mark.parametrize("algorithm", planner.ALGORITHMS)
def test_but_not_for_a_disc_above_the_touching_tolerance(algorithm: str) -> None:
    env = Environment(point(1e-5), (0.5, 0.5), (5.5, 5.5), DIAGONAL, BOX6)
    with pytest.raises(NoPath):
        planner.plan(env, algorithm=algorithm, time_budget=10.0)


@pytest.mark.parametrize("algorithm", ["visibility", "direction"])
def test_a_goal_behind_a_wall_across_the_map_is_unreachable_for_a_point(algorithm: str) -> None:
    wall = (Obstacle("wall", rectangle((4.0, -1.0), (5.0, 7.0))),)
    env = Environment(point(), (1.0, 1.0), (5.5, 5.0), wall, BOX6)
    with pytest.raises(NoPath):
        planner.plan(env, algorithm=algorithm, time_budget=10.0)


ROOM = Workspace(0.0, 0.0, 10.0, 10.0)
HOLES = (
    Obstacle("a", rectangle((2.0, 2.0), (4.0, 6.0))),
    Obstacle("b", polygon([[6.0, 1.0], [9.0, 1.0], [7.5, 4.0]])),
    Obstacle("c", rectangle((5.0, 3.0), (6.0, 5.0))),
    Obstacle("d", polygon([[1.0, 7.0], [3.0, 7.5], [2.5, 9.0], [1.2, 8.8]])),
)
ENDS = [
    ((4.0, 3.0), (7.5, 4.0)),  # on a's right edge -> b's apex, round c along its bottom edge
    ((2.0, 2.0), (9.0, 1.0)),  # a vertex -> a vertex
    ((3.0, 6.0), (3.0, 7.5)),  # on a's top edge -> d's vertex (inside d's bounding box is box-only)
    ((9.0, 1.0), (5.5, 5.0)),  # b's vertex -> on c's top edge
    ((6.0, 4.0), (1.0, 7.0)),  # on c's right edge -> d's vertex
]


@pytest.mark.parametrize("algorithm", BOTH)
@pytest.mark.parametrize("ends", ENDS)
def test_a_polygon_map_with_holes_from_edges_and_vertices(
    algorithm: str, ends: tuple[tuple[float, float], tuple[float, float]]
) -> None:
    env = Environment(point(), ends[0], ends[1], HOLES, ROOM)
    got = plan_valid(env, algorithm)
    want = reference_length(env)
    if algorithm == "visibility":
        assert got.length == pytest.approx(want, abs=1e-9)
    else:  # the paper's concept on bounding boxes: valid, not shortest
        assert got.length >= want - 1e-9


def _grid_map() -> tuple[tuple[Obstacle, ...], Workspace]:
    rng = np.random.default_rng(15)
    free = {(0, 0), (18, 9)}
    occupied = [(x, y) for x in range(19) for y in range(10) if (x, y) not in free and rng.random() < 0.3]
    return cells(*occupied), Workspace(0.0, 0.0, 19.0, 10.0)


@pytest.mark.parametrize("algorithm", ["visibility"])
def test_on_a_grid_of_unit_cells_tiny_radii_converge_to_the_point_length(algorithm: str) -> None:
    obstacles, ws = _grid_map()
    base = Environment(point(), (0.5, 0.5), (18.5, 9.5), obstacles, ws)
    want = reference_length(base)
    assert math.isfinite(want)
    got = {
        r: plan_valid(Environment(point(r), base.start, base.goal, obstacles, ws), algorithm).length
        for r in TINY
    }
    assert all(v == pytest.approx(want, abs=1e-9) for v in got.values()), got


@pytest.mark.parametrize("algorithm", BOTH)
def test_radii_converge_to_the_point_robots_length(algorithm: str) -> None:
    """No zero-width gap on the way, so a disc's length tends to the point's as it shrinks."""
    env0 = Environment(point(), (0.5, 0.5), (9.5, 9.5), HOLES, ROOM)
    lengths = {}
    for r in (0.0, 1e-9, 1e-7, 1e-5):
        env = Environment(point(r), env0.start, env0.goal, HOLES, ROOM)
        lengths[r] = plan_valid(env, algorithm).length
    assert lengths[1e-9] == pytest.approx(lengths[0.0], abs=1e-9)
    assert lengths[1e-7] == pytest.approx(lengths[0.0], abs=1e-9)
    assert lengths[1e-5] == pytest.approx(lengths[0.0], abs=1e-3)
    assert lengths[1e-5] >= lengths[0.0] - 1e-9


# --- moving obstacles -----------------------------------------------------------------------------


@pytest.mark.parametrize("algorithm", planner.ALGORITHMS)
@pytest.mark.parametrize("radius", TINY)
def test_a_point_robot_among_moving_obstacles(algorithm: str, radius: float) -> None:
    tri = polygon([[5.0, -5.0], [6.0, -5.0], [5.5, -4.0]])
    c = tri.centroid
    movers = [
        Obstacle("parks", rectangle((4.5, 3.0), (5.5, 4.0)), Trajectory.from_velocity((0.0, -1.0), 3.5)),
        Obstacle("crosses", Circle((5.0, -5.0), 0.5), Trajectory.from_velocity((0.0, 1.0), None)),
        Obstacle(
            "stops",
            tri,
            Trajectory.from_waypoints(
                c, np.array([[c[0], c[1], 0], [c[0], 0.2, 6], [c[0], 0.2, 9], [c[0], 8, 18]])
            ),
        ),
    ]
    for mover in movers:
        env = Environment(point(radius), (0.0, 0.0), (10.0, 0.0), (mover,))
        plan_valid(env, algorithm)
