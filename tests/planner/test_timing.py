"""Forbidden regions in the (arc length, time) plane and earliest stop-and-go timing, in the kernel.

The kernel's closed-form answers are checked against an exact oracle that shares nothing with it:
on every linear piece of a trajectory the robot's position relative to the obstacle moves along a
straight segment, so the smallest clearance of a hop is the distance from that segment to the true
shape at its time-0 placement (shapely, or the centre distance for a disc).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from planner import Circle, Environment, Obstacle, Polygon, Robot, Trajectory, rectangle
from planner.geometry import as_points, point_segment_distance
from planner.model import Shape
from planner.timing.movers import moving_envelopes
from planner.timing.velocity import safe_intervals, standing_intervals, tune_velocity

coord = st.floats(-4, 4, allow_nan=False)


def _distance_to_segment(shape: Shape, p: np.ndarray, q: np.ndarray) -> float:
    """Exact distance from segment ``p q`` to ``shape`` (0 when it enters the shape)."""
    if isinstance(shape, Circle):
        return max(0.0, float(point_segment_distance(shape.center, p, q)) - shape.radius)
    geom = shapely.Polygon(shape.vertices)
    line = shapely.LineString([p, q]) if np.any(p != q) else shapely.Point(p)
    return float(geom.distance(line))


def _hop_clearance(
    shape: Shape, traj: Trajectory, a: np.ndarray, u: np.ndarray, length: float, speed: float, tau: float
) -> float:
    """Smallest distance between the robot's centre and the shape while it drives the leg from
    ``a`` along ``u`` at ``speed``, leaving at ``tau``."""
    t_end = tau + length / speed
    best = math.inf
    for pc in traj.pieces(tau, t_end):
        ends = []
        for t in (pc.t_start, pc.t_end):
            robot = a + u * speed * (t - tau)
            ends.append(robot - (pc.offset + pc.velocity * (t - pc.t_start)))
        best = min(best, _distance_to_segment(shape, ends[0], ends[1]))
    return best


@st.composite
def movers(draw: st.DrawFn) -> Obstacle:
    c = np.array([draw(coord), draw(coord)])
    kind = draw(st.sampled_from(["circle", "box", "concave"]))
    if kind == "circle":
        shape: Shape = Circle(c, draw(st.floats(0.1, 1.5)))
    elif kind == "box":
        w, h, ang = draw(st.floats(0.2, 2)), draw(st.floats(0.2, 2)), draw(st.floats(0, 3.14))
        corners = np.array([[-w, -h], [w, -h], [w, h], [-w, h]]) / 2
        rot = np.array([[math.cos(ang), -math.sin(ang)], [math.sin(ang), math.cos(ang)]])
        shape = Polygon(as_points(corners @ rot.T + c))
    else:  # an L
        shape = Polygon(as_points(np.array([[0, 0], [2, 0], [2, 0.6], [0.6, 0.6], [0.6, 2], [0, 2]]) + c))
    knots = draw(st.lists(st.tuples(coord, coord), min_size=1, max_size=3))
    if draw(st.booleans()):
        traj = Trajectory.from_path(shape.centroid, np.array(knots) + 0.0, draw(st.floats(0.2, 2)))
    else:
        traj = Trajectory.from_velocity((draw(st.floats(-1, 1)), draw(st.floats(-1, 1))), None)
    return Obstacle("m", shape, traj)


@settings(max_examples=300, deadline=None)
@given(
    obstacle=movers(),
    safety=st.floats(0.05, 0.6),
    a=st.tuples(coord, coord),
    b=st.tuples(coord, coord),
    speed=st.floats(0.3, 2.0),
    taus=st.lists(st.floats(0, 12), min_size=10, max_size=10),
)
def test_departure_windows_are_exactly_the_departures_that_come_too_close(  # type: ignore[no-untyped-def]
    obstacle, safety, a, b, speed, taus
) -> None:
    a, b = np.array(a), np.array(b)
    length = float(np.hypot(*(b - a)))
    if length < 1e-3:
        return
    u = (b - a) / length
    env = Environment(Robot(safety, 0.0, speed), tuple(a), tuple(b), (obstacle,))
    windows = moving_envelopes(env, "exact").kernel.departures(*a, *b, speed, 0.0)
    assert obstacle.trajectory is not None
    for tau in taus:
        clearance = _hop_clearance(obstacle.shape, obstacle.trajectory, a, u, length, speed, tau)
        if abs(clearance - safety) < 1e-7:
            continue  # touching: either answer is right
        inside = any(lo < tau < hi for lo, hi, _ in windows)
        assert inside == (clearance < safety), (tau, clearance, windows)


@settings(max_examples=300, deadline=None)
@given(
    obstacle=movers(),
    safety=st.floats(0.05, 0.6),
    p=st.tuples(coord, coord),
    ts=st.lists(st.floats(0, 12), min_size=10, max_size=10),
)
def test_standing_is_forbidden_exactly_while_the_obstacle_is_too_close(obstacle, safety, p, ts) -> None:  # type: ignore[no-untyped-def]
    p = np.array(p)
    env = Environment(Robot(safety, 0.0, 1.0), tuple(p), tuple(p + 1), (obstacle,))
    movers_ = moving_envelopes(env, "exact")
    forbidden = standing_intervals(p, movers_)
    assert obstacle.trajectory is not None
    for t in ts:
        rel = p - obstacle.trajectory.offset_at(t)
        clearance = _distance_to_segment(obstacle.shape, rel, rel)
        if abs(clearance - safety) < 1e-7 or np.min(np.abs(obstacle.trajectory.times - t)) < 1e-9:
            continue  # touching, or at a knot, where the open intervals of two pieces meet
        assert any(lo < t < hi for lo, hi, _ in forbidden) == (clearance < safety)


ROBOT = Robot(0.3, 0.2, 1.0)  # safety 0.5
CROSSER = Obstacle(
    "crosser",
    Circle(as_points([[5.0, -5.0]])[0], 0.5),
    Trajectory.from_path(np.array([5.0, -5.0]), np.array([[5.0, 20.0]]), 1.0),
)


def test_a_crossing_obstacle_forbids_a_square_of_the_s_t_plane() -> None:
    env = Environment(ROBOT, (0.0, 0.0), (10.0, 0.0), (CROSSER,))
    kernel = moving_envelopes(env, "box").kernel
    ((mover, kind, s_min, t_lo, t_hi),) = kernel.regions(0.0, 0.0, 10.0, 0.0, 0.0)
    assert (mover, kind) == (0, 0)  # a polygon region
    assert (s_min, t_lo, t_hi) == (pytest.approx(4.0), pytest.approx(4.0), pytest.approx(6.0))
    # Leaving s=0 at tau, the robot is at s = t - tau: it meets the square for tau in (-2, 2); the
    # trajectory begins at 0, so the window starts there.
    ((lo, hi, _),) = kernel.departures(0.0, 0.0, 10.0, 0.0, 1.0, 0.0)
    assert (lo, hi) == (pytest.approx(-2.0), pytest.approx(2.0))


def test_standing_where_the_obstacle_passes_is_forbidden_while_it_passes() -> None:
    env = Environment(ROBOT, (0.0, 0.0), (10.0, 0.0), (CROSSER,))
    movers = moving_envelopes(env, "box")
    ((lo, hi, oid),) = standing_intervals(np.array([5.0, 0.0]), movers)
    assert (lo, hi, oid) == (pytest.approx(4.0), pytest.approx(6.0), "crosser")
    assert safe_intervals(np.array([5.0, 0.0]), movers) == [
        (0.0, pytest.approx(4.0), None),
        (pytest.approx(6.0), np.inf, "crosser"),
    ]


def test_earliest_stop_and_go_waits_just_before_the_band() -> None:
    env = Environment(ROBOT, (0.0, 0.0), (10.0, 0.0), (CROSSER,))
    rows, waits = tune_velocity(np.array([[0.0, 0.0], [10.0, 0.0]]), moving_envelopes(env, "box"), 1.0, 1e-9)
    assert rows[-1, 2] == pytest.approx(12.0, abs=1e-6)
    (wait,) = waits
    assert wait.position[0] == pytest.approx(4.0, abs=1e-6)
    assert wait.duration == pytest.approx(2.0, abs=1e-6)


def test_an_obstacle_parked_on_the_path_for_good_leaves_no_timing() -> None:
    parked = Obstacle("cart", rectangle((4.5, 3.0), (5.5, 4.0)), Trajectory.from_velocity((0.0, -1.0), 3.5))
    env = Environment(ROBOT, (0.0, 0.0), (10.0, 0.0), (parked,))
    from planner import NoPath

    with pytest.raises(NoPath) as err:
        tune_velocity(np.array([[0.0, 0.0], [10.0, 0.0]]), moving_envelopes(env, "box"), 1.0, 1e-9)
    assert err.value.obstacle_id == "cart"


def test_a_single_knot_trajectory_before_time_zero_stands_at_its_time_zero_placement() -> None:
    never_stops = Trajectory.from_velocity((-0.37, -0.29), None)
    assert np.array_equal(never_stops.offset_at(-1.5), [0.0, 0.0])
    assert np.allclose(never_stops.offset_at(2.0), [-0.74, -0.58])
    stops = Trajectory.from_path(np.zeros(2), np.array([[1.0, 0.0]]), 1.0)
    assert np.array_equal(stops.offset_at(-0.1), [0.0, 0.0])
    assert np.allclose(stops.offset_at(0.5), [0.5, 0.0])


def test_a_never_stopping_mover_near_the_path_plans_instead_of_crashing() -> None:
    """Issue 11: ``side_step_points`` asked a never-stopping trajectory where it was before 0."""
    import planner
    from planner import Workspace
    from planner.verify import assert_valid

    env = Environment(
        Robot(0.2, 0.1, 1.0),
        (0.5, 0.5),
        (9.5, 9.5),
        (Obstacle("m", Circle((6.02, 5.52), 0.3), Trajectory.from_velocity((-0.37, -0.29), None)),),
        Workspace(0.0, 0.0, 10.0, 10.0),
    )
    for algorithm in planner.ALGORITHMS:
        assert_valid(env, planner.plan(env, algorithm=algorithm, time_budget=None))


def _parked_for_good() -> Environment:
    """A cart parks on the straight path for good: velocity tuning has no timing, a detour does."""
    parked = Obstacle("cart", rectangle((4.5, 3.0), (5.5, 4.0)), Trajectory.from_velocity((0.0, -1.0), 3.5))
    return Environment(ROBOT, (0.0, 0.0), (10.0, 0.0), (parked,))


def test_a_capped_safe_interval_search_says_it_gave_up_not_no_path(monkeypatch: pytest.MonkeyPatch) -> None:
    import planner
    import planner.timing.sipp
    from planner.verify import assert_valid

    env = _parked_for_good()
    assert_valid(env, planner.plan(env, time_budget=None))  # reachable
    monkeypatch.setattr(planner.timing.sipp, "MAX_EXPANSIONS", 0)
    with pytest.raises(planner.SearchCapReached) as err:
        planner.plan(env, time_budget=None)
    assert err.value.code == "timeout"
    assert not isinstance(err.value, planner.NoPath)
    assert "expansions" in err.value.message


@pytest.mark.parametrize("algorithm", ["visibility", "direction"])
def test_a_tiny_scene_offset_to_6e8_plans_like_the_original(algorithm: str) -> None:
    """Issue 11: at 6e8 m float64 resolves 1.2e-7 m, more than the static map's tolerance."""
    import planner
    from planner import Workspace
    from planner.verify import assert_valid

    def scene(off: float) -> Environment:
        o = np.array([off, off])
        obstacles = (
            Obstacle("box", rectangle(tuple(o + [4, -1]), tuple(o + [5, 1]))),
            Obstacle("m", Circle(o + [7, 3], 0.3), Trajectory.from_velocity((0.0, -1.0), None)),
        )
        ws = Workspace(*(o + [-1, -3]), *(o + [11, 5]))
        return Environment(Robot(0.2, 0.1, 1.0), tuple(o + [0, 0]), tuple(o + [10, 0]), obstacles, ws)

    near, far = scene(0.0), scene(6e8)
    want = planner.plan(near, algorithm=algorithm, time_budget=None)
    got = planner.plan(far, algorithm=algorithm, time_budget=None)
    assert_valid(far, got)
    assert tuple(got.waypoints[0, :2]) == far.start and tuple(got.waypoints[-1, :2]) == far.goal
    assert got.duration == pytest.approx(want.duration, abs=1e-6)
    assert got.length == pytest.approx(want.length, abs=1e-6)
    prepared = planner.prepare(far, algorithm=algorithm)
    again = planner.plan(far, algorithm=algorithm, time_budget=None, prepared=prepared)
    assert np.array_equal(again.waypoints, got.waypoints)


def test_errors_found_in_the_local_frame_name_points_in_the_callers() -> None:
    import planner
    from planner import Workspace

    o = np.array([6e8, 6e8])
    wall = Obstacle("wall", rectangle(tuple(o + [4, -3]), tuple(o + [5, 3])))
    env = Environment(
        ROBOT, tuple(o + [0, 0]), tuple(o + [10, 0]), (wall,), Workspace(*(o - 3), *(o + [13, 3]))
    )
    with pytest.raises(planner.NoPath) as err:
        planner.plan(env, algorithm="direction", time_budget=None)
    if err.value.point is not None:
        assert np.hypot(*(np.asarray(err.value.point) - o)) < 100


@pytest.mark.parametrize("name", ["paper-partial", "paper-dynamic", "scale-dyn-100", "edge-moving-parks"])
def test_a_plan_handed_its_static_plan_times_that_path_without_searching_again(
    name: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """``planner.plan(..., static_plan=...)`` (what a fleet passes for a robot it planned alone
    first) gives the very plan the planner finds by itself, and runs no static search for it."""
    import dataclasses

    import planner
    import planner.timing.sipp
    from planner.verify import assert_valid
    from tests.scenarios import load_environment

    env = load_environment(name)
    prepared = planner.prepare(env)
    alone = planner.plan(dataclasses.replace(env, obstacles=env.static_obstacles), prepared=prepared)
    want = planner.plan(env, prepared=prepared, time_budget=None)

    def no_search(*args: object, **kwargs: object) -> None:
        raise AssertionError("the static path was searched for again")

    monkeypatch.setattr(planner.timing.sipp, "shortest_path", no_search)
    got = planner.plan(env, prepared=prepared, time_budget=None, static_plan=alone)
    assert_valid(env, got)
    assert np.array_equal(got.waypoints, want.waypoints)
    assert got.waits == want.waits and got.lower_bound == want.lower_bound
    # the timing layer's own figures alike (the static search's count what the search that ran
    # did, and a map's memo makes a later search of the same path cheaper)
    static = set(alone.stats)
    assert set(got.stats) == set(want.stats)
    assert {k: v for k, v in got.stats.items() if k not in static} == {
        k: v for k, v in want.stats.items() if k not in static
    }


def test_a_static_plan_far_from_the_origin_is_timed_in_the_local_frame() -> None:
    """The static plan is in the caller's frame; the planner times its path in the map's local
    frame (at 6e8 m), ends exactly the caller's, and arrives as when it searches by itself."""
    import dataclasses

    import planner
    from planner import Workspace
    from planner.verify import assert_valid

    o = np.array([6e8, 6e8])
    obstacles = (
        Obstacle("box", rectangle(tuple(o + [4, -1]), tuple(o + [5, 1]))),
        Obstacle("m", Circle(o + [7, 3], 0.3), Trajectory.from_velocity((0.0, -1.0), None)),
    )
    ws = Workspace(*(o + [-1, -3]), *(o + [11, 5]))
    env = Environment(Robot(0.2, 0.1, 1.0), tuple(o + [0, 0]), tuple(o + [10, 0]), obstacles, ws)
    prepared = planner.prepare(env)
    alone = planner.plan(dataclasses.replace(env, obstacles=env.static_obstacles), prepared=prepared)
    want = planner.plan(env, prepared=prepared, time_budget=None)
    got = planner.plan(env, prepared=prepared, time_budget=None, static_plan=alone)
    assert_valid(env, got)
    assert tuple(got.waypoints[0, :2]) == env.start and tuple(got.waypoints[-1, :2]) == env.goal
    assert got.duration == pytest.approx(want.duration, abs=1e-6)
