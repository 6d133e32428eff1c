"""Specification of :func:`planner.verify_fleet`: every pair apart at every instant, exactly."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import planner
from planner import Circle, Environment, FleetMember, Obstacle, Robot, Trajectory, rectangle, verify_fleet
from planner.fleet.verify import required_separation

R = Robot(radius=0.3, clearance=0.1, speed=1.0)


def member(
    rid: str, rows: list[list[float]], robot: Robot = R, obstacles: tuple[Obstacle, ...] = ()
) -> FleetMember:
    w = np.array(rows, dtype=np.float64)
    env = Environment(robot, (float(w[0, 0]), float(w[0, 1])), (float(w[-1, 0]), float(w[-1, 1])), obstacles)
    return FleetMember(rid, env, w)


def test_required_separation_takes_the_larger_clearance() -> None:
    a = Environment(Robot(0.2, 0.1, 1.0), (0, 0), (1, 1))
    b = Environment(Robot(0.3, 0.5, 1.0), (0, 0), (1, 1))
    assert required_separation(a, b) == pytest.approx(1.0)


def test_two_robots_crossing_at_the_same_time_conflict_there() -> None:
    a = member("a", [[0, 5, 0], [10, 5, 10]])
    b = member("b", [[5, 0, 0], [5, 10, 10]])
    report = verify_fleet([a, b])
    assert not report.ok
    (c,) = report.conflicts
    assert c.robots == ("a", "b") and c.time == pytest.approx(5.0) and c.distance == pytest.approx(0.0)
    assert c.points == ((5.0, 5.0), (5.0, 5.0))
    assert report.min_separation == pytest.approx(-0.7)


def test_one_waiting_long_enough_clears_the_crossing() -> None:
    a = member("a", [[0, 5, 0], [10, 5, 10]])
    b = member("b", [[5, 0, 0], [5, 0, 2], [5, 10, 12]])  # at (5, 5) at t = 7, a is at (7, 5)
    report = verify_fleet([a, b])
    assert report.ok
    # closest approach between waypoints: a (t, 5), b (5, t - 2): |(t - 5, 7 - t)| at t = 6
    assert report.min_separation == pytest.approx(math.sqrt(2) - 0.7)


def test_a_near_miss_between_waypoints_is_found_without_sampling() -> None:
    # Head-on on parallel lanes 0.5 m apart: the lanes keep 0.5 < 0.7, only mid-leg at t = 5.
    a = member("a", [[0, 0, 0], [10, 0, 10]])
    b = member("b", [[10, 0.5, 0], [0, 0.5, 10]])
    (c,) = verify_fleet([a, b]).conflicts
    assert c.time == pytest.approx(5.0) and c.distance == pytest.approx(0.5)


def test_a_robot_parked_at_its_goal_still_occupies_it() -> None:
    a = member("a", [[0, 0, 0], [5, 0, 5]])  # arrives at t = 5 and stays
    b = member("b", [[5, -5, 0], [5, -5, 10], [5, 5, 20]])  # passes (5, 0) at t = 15
    (c,) = verify_fleet([a, b]).conflicts
    assert c.time == pytest.approx(15.0) and c.points[0] == (5.0, 0.0)


def test_a_robot_waiting_at_its_start_occupies_it_until_it_departs() -> None:
    a = member("a", [[5, 0, 0], [5, 0, 20], [5, 8, 28]])  # waits 20 s at its start
    b = member("b", [[0, 0, 0], [10, 0, 10]])  # drives through a's start at t = 5
    (c,) = verify_fleet([a, b]).conflicts
    assert c.time == pytest.approx(5.0)
    # A plan that starts later than 0 holds its first position before its first time.
    late = member("a", [[5, 0, 0]])
    assert not verify_fleet([late, b]).ok


def test_touching_is_allowed_and_a_hair_closer_is_not() -> None:
    a = member("a", [[0, 0, 0], [10, 0, 10]])
    b = member("b", [[0, 0.7, 0], [10, 0.7, 10]])
    assert verify_fleet([a, b]).ok
    c = member("b", [[0, 0.7 - 2e-6, 0], [10, 0.7 - 2e-6, 10]])
    assert not verify_fleet([a, c]).ok


def test_obstacle_violations_come_from_each_robots_own_report() -> None:
    wall = (Obstacle("wall", rectangle((4.0, -1.0), (6.0, 1.0))),)
    a = member("a", [[0, 0, 0], [10, 0, 10]], obstacles=wall)
    b = member("b", [[0, 5, 0], [10, 5, 10]], obstacles=wall)
    report = verify_fleet([a, b])
    assert not report.ok and not report.conflicts
    assert not report.reports["a"].ok and report.reports["b"].ok


def test_duplicate_ids_are_refused() -> None:
    a = member("a", [[0, 0, 0]])
    with pytest.raises(ValueError, match="'a'"):
        verify_fleet([a, member("a", [[3, 3, 0]])])


def test_fewer_than_two_robots_have_no_pairs() -> None:
    assert (
        verify_fleet([]).ok and verify_fleet([member("a", [[0, 0, 0], [1, 0, 1]])]).min_separation == math.inf
    )


def _dense_min(a: FleetMember, b: FleetMember, horizon: float) -> float:
    ts = np.linspace(0.0, horizon, 20001)
    wa, wb = a.waypoints, b.waypoints
    pa = np.column_stack([np.interp(ts, wa[:, 2], wa[:, 0]), np.interp(ts, wa[:, 2], wa[:, 1])])
    pb = np.column_stack([np.interp(ts, wb[:, 2], wb[:, 0]), np.interp(ts, wb[:, 2], wb[:, 1])])
    return float(np.hypot(*(pa - pb).T).min())


legs = st.lists(st.tuples(st.floats(-5, 5), st.floats(-5, 5), st.floats(0.0, 3.0)), min_size=1, max_size=4)


def _rows(start: tuple[float, float], moves: list[tuple[float, float, float]]) -> list[list[float]]:
    rows = [[start[0], start[1], 0.0]]
    for x, y, pause in moves:
        t = rows[-1][2]
        if pause > 0:
            rows.append([rows[-1][0], rows[-1][1], t + pause])
        t = rows[-1][2]
        rows.append([x, y, t + math.hypot(x - rows[-1][0], y - rows[-1][1]) + 1e-3])
    return rows


@settings(max_examples=60, deadline=None)
@given(
    sa=st.tuples(st.floats(-5, 5), st.floats(-5, 5)),
    sb=st.tuples(st.floats(-5, 5), st.floats(-5, 5)),
    ma=legs,
    mb=legs,
)
def test_the_minimum_separation_is_the_dense_sampling_minimum(sa, sb, ma, mb) -> None:  # type: ignore[no-untyped-def]
    fast = Robot(0.3, 0.1, 1e6)  # speed is not the point here: only the separation is compared
    a, b = member("a", _rows(sa, ma), fast), member("b", _rows(sb, mb), fast)
    horizon = max(a.waypoints[-1, 2], b.waypoints[-1, 2]) + 1.0
    exact = verify_fleet([a, b]).min_separation + 0.7
    sampled = _dense_min(a, b, horizon)
    assert exact <= sampled + 1e-9
    assert exact >= sampled - 2.0 * 12 * horizon / 20000  # within the sampling's reach


def test_a_plan_handed_over_as_a_trajectory_obstacle_gives_a_valid_fleet() -> None:
    """Prioritised by hand: b plans against a's plan as a moving disc (the ``trajectory`` motion)."""
    ea = Environment(R, (5.0, 0.0), (5.0, 10.0))
    first = planner.plan(ea, time_budget=None)
    a0 = first.waypoints[0, :2]
    # b keeps radius_b + clearance_b from a's disc of radius_a: the fleet rule when clearances agree
    mover = Obstacle("a", Circle(a0, R.radius), Trajectory.from_waypoints(a0, first.waypoints))
    for algorithm in planner.ALGORITHMS:
        eb = Environment(R, (0.0, 5.0), (10.0, 5.0), (mover,))
        second = planner.plan(eb, algorithm=algorithm, time_budget=None)
        report = verify_fleet(
            [FleetMember("a", ea, first), FleetMember("b", Environment(R, (0.0, 5.0), (10.0, 5.0)), second)]
        )
        assert report.ok, [c.message for c in report.conflicts]
        naive = np.array([[0.0, 5.0, 0.0], [10.0, 5.0, 10.0]])
        assert not verify_fleet([FleetMember("a", ea, first), FleetMember("b", eb, naive)]).ok
