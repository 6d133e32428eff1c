"""Forbidden regions in the (arc length, time) plane and earliest stop-and-go timing."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from planner import Circle, Environment, Obstacle, Robot, Trajectory, rectangle
from planner.geometry import as_points, clip_convex
from planner.regions import _part_regions, half_planes, leg_regions, moving_envelopes
from planner.timing import safe_intervals, standing_intervals, tune_velocity

PART = np.array([[3.0, -0.5], [5.0, -0.5], [5.0, 0.5], [3.0, 0.5]])
finite = st.floats(-3, 3, allow_nan=False)


def _clipped_by_half_planes(a, u, length, off, w, ta, tb):  # type: ignore[no-untyped-def]
    normals, c = half_planes(PART)
    poly = np.array([[0.0, ta], [length, ta], [length, tb], [0.0, tb]])
    nu, nw = normals @ u, normals @ w
    rhs = c - normals @ (a - off) - nw * ta
    for k in range(len(c)):
        poly = clip_convex(poly, np.array([nu[k], -nw[k]]), rhs[k])
        if len(poly) < 3:
            return 0.0
    return shapely.Polygon(poly).area


@settings(max_examples=200, deadline=None)
@given(
    wx=finite,
    wy=finite,
    ox=finite,
    oy=finite,
    angle=st.floats(0, 6.28),
    ta=st.floats(0, 5),
    dt=st.floats(0.5, 10),
)
def test_moving_region_is_the_preimage_of_the_envelope(wx, wy, ox, oy, angle, ta, dt) -> None:  # type: ignore[no-untyped-def]
    a = np.zeros(2)
    u = np.array([np.cos(angle), np.sin(angle)])
    w, off = np.array([wx, wy]), np.array([ox, oy])
    normals, c = half_planes(PART)
    got = list(_part_regions("x", PART, normals, c, a, u, 10.0, off, w, ta, ta + dt))
    if not got:
        area = 0.0
    elif got[0].poly is None:  # the obstacle stands still: a band
        area = (got[0].s_hi - got[0].s_lo) * (got[0].t_hi - got[0].t_lo)
    else:
        area = shapely.Polygon(got[0].poly).area
    assert area == pytest.approx(_clipped_by_half_planes(a, u, 10.0, off, w, ta, ta + dt), abs=1e-9)


ROBOT = Robot(0.3, 0.2, 1.0)  # safety 0.5
CROSSER = Obstacle(
    "crosser",
    Circle(as_points([[5.0, -5.0]])[0], 0.5),
    Trajectory.from_path(np.array([5.0, -5.0]), np.array([[5.0, 20.0]]), 1.0),
)


def test_a_crossing_obstacle_forbids_a_square_of_the_s_t_plane() -> None:
    env = Environment(ROBOT, (0.0, 0.0), (10.0, 0.0), (CROSSER,))
    (region,) = leg_regions(np.array([0.0, 0.0]), np.array([10.0, 0.0]), moving_envelopes(env, "box"))
    assert region.s_min == pytest.approx(4.0)
    assert region.s_max == pytest.approx(6.0)
    assert region.standing(5.0) == pytest.approx((4.0, 6.0))
    assert region.standing(4.0) is None  # touching the envelope is allowed
    # Leaving s=0 at tau, the robot is at s = tau + t... it hits the square for tau in (-2, 2).
    assert region.departures(0.0, 10.0, 1.0) == pytest.approx((-2.0, 2.0))


def test_standing_where_the_obstacle_passes_is_forbidden_while_it_passes() -> None:
    env = Environment(ROBOT, (0.0, 0.0), (10.0, 0.0), (CROSSER,))
    movers = moving_envelopes(env, "box")
    ((lo, hi, oid),) = standing_intervals(np.array([5.0, 0.0]), movers)
    assert (lo, hi, oid) == (pytest.approx(4.0), pytest.approx(6.0), "crosser")
    assert safe_intervals(standing_intervals(np.array([5.0, 0.0]), movers)) == [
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
    import planner.sipp
    from planner.verify import assert_valid

    env = _parked_for_good()
    assert_valid(env, planner.plan(env, time_budget=None))  # reachable
    monkeypatch.setattr(planner.sipp, "MAX_EXPANSIONS", 0)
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
