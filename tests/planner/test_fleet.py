"""Specification of :func:`planner.plan_fleet`: prioritised planning, conflict-free by construction.

Every fleet plan produced here goes through :func:`planner.verify_fleet` (``tests/fleets.py``).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

import planner
from planner import Fleet, FleetRobot, Obstacle, Robot, Workspace, rectangle
from planner.fleet.prioritised import separation, simplify_rows
from planner.fleet.refuges import refuge_points
from planner.geometry import point_segment_distance
from tests.fleets import assert_valid_fleet_plan
from tests.scenarios import FLEET_NAMES, load_document, load_fleet

R = Robot(radius=0.3, clearance=0.1, speed=1.0)


@pytest.mark.parametrize("name", FLEET_NAMES)
def test_every_fleet_scenario_plans_and_verifies(name: str) -> None:
    fleet = load_fleet(name)
    assert load_document(name)["expect"]["reachable"]
    result = planner.plan_fleet(fleet, time_budget=30.0)
    assert_valid_fleet_plan(fleet, result)
    assert result.stats["orders"] >= 1
    if name == "fleet-cross":  # each goal is another robot's start: that one left in time
        for r in fleet.robots:
            other = next(o for o in fleet.robots if o.start == r.goal)
            w = result.plans[other.id].waypoints
            left = w[np.flatnonzero(np.hypot(*(w[:, :2] - other.start).T) > 0.7)[0], 2]
            assert left < result.plans[r.id].duration


def _passing(result: planner.FleetPlan) -> tuple[float, float]:
    """Where the second robot of fleet-swap is when the two pass each other (their x equal)."""
    first, second = (result.plans[i].waypoints for i in result.order)
    ts = np.linspace(0.0, result.makespan, 20001)
    dx = np.interp(ts, first[:, 2], first[:, 0]) - np.interp(ts, second[:, 2], second[:, 0])
    k = int(np.flatnonzero(np.sign(dx[:-1]) != np.sign(dx[1:]))[0])
    return float(np.interp(ts[k], second[:, 2], second[:, 0])), float(
        np.interp(ts[k], second[:, 2], second[:, 1])
    )


def test_swap_one_robot_steps_into_the_bay_while_the_other_passes() -> None:
    """The corridor is too narrow to pass (its free band is 0.4 m wide, the robots keep 0.7 m):
    one robot must stand aside in the bay (x 9..11, above y = 2.2) while the other passes."""
    fleet = load_fleet("fleet-swap")
    result = planner.plan_fleet(fleet, time_budget=30.0)
    assert_valid_fleet_plan(fleet, result)
    x, y = _passing(result)
    assert 9.0 < x < 11.0 and y >= 1.6 + 0.7 - 1e-6
    # The first drives straight through: its arrival is its lower bound.
    assert result.plans[result.order[0]].duration == pytest.approx(18.0)


def test_a_robot_that_cannot_stand_aside_by_itself_is_routed_through_a_refuge(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Where the single-robot planner finds no place to stand aside (as before its search offered
    waiting places beside the movers' bands), the fleet planner routes the robot through a refuge
    in the bay: to it, waiting there, then on. Here the planner is made to fail every direct query
    of the second robot among the first; its two legs through the refuge are real plans."""
    fleet = load_fleet("fleet-swap")
    real = planner.plan
    ends = {(r.start, r.goal) for r in fleet.robots}

    def no_direct_plan_among_others(env: planner.Environment, **kwargs: object) -> planner.Plan:
        if (env.start, env.goal) in ends and env.moving_obstacles:
            raise planner.NoPath("(test) no timed path over this graph")
        return real(env, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(planner, "plan", no_direct_plan_among_others)
    result = planner.plan_fleet(fleet, time_budget=30.0)
    assert_valid_fleet_plan(fleet, result)
    assert result.stats["refuges"] == 1
    x, y = _passing(result)
    assert 9.0 < x < 11.0 and y >= 1.6 + 0.7 - 1e-6


def test_refuges_lie_beside_the_way_clear_of_obstacles_and_of_the_other_robots_path() -> None:
    fleet = load_fleet("fleet-swap")
    east, west = fleet.robots
    need = separation(east.robot, west.robot)
    way = np.array([west.start, west.goal])
    spots = refuge_points(
        way,
        start=np.array(west.start),
        goal=np.array(west.goal),
        safety=west.robot.safety,
        separation=need,
        avoid=[(np.array([east.start, east.goal]), need)],
        obstacles=fleet.obstacles,
        workspace=fleet.workspace,
    )
    assert spots, "the bay is a refuge"
    for x, y in spots:  # only the bay is both free and off the corridor
        assert 9.0 + west.robot.safety <= x <= 11.0 - west.robot.safety and y > 1.6 + need
        assert fleet.workspace is not None and fleet.workspace.contains((x, y))
    assert all(np.hypot(a[0] - b[0], a[1] - b[1]) >= 2 * need for a in spots for b in spots if a != b)


def test_priorities_set_the_first_order_and_no_priority_plans_last() -> None:
    robots = (
        FleetRobot("c", R, (1.0, 1.0), (1.0, 9.0)),
        FleetRobot("b", R, (3.0, 1.0), (3.0, 9.0), priority=5),
        FleetRobot("a", R, (5.0, 1.0), (5.0, 9.0), priority=-1),
    )
    fleet = Fleet(robots, workspace=Workspace(0, 0, 10, 10))
    result = planner.plan_fleet(fleet)
    assert result.order == ("a", "b", "c")
    assert_valid_fleet_plan(fleet, result)


def _dead_end() -> Fleet:
    """A dead-end corridor (free band y 0..0.9 right of x = 2): ``near`` parks in it at x = 4,
    3 s after it sets off; ``far`` must pass there to x = 10 — impossible once ``near`` has parked,
    and it cannot get there first."""
    wall = Obstacle("roof", rectangle((2.0, 1.3), (12.0, 4.0)))
    robots = (
        FleetRobot("near", R, (1.0, 0.45), (4.0, 0.45), priority=0),
        FleetRobot("far", R, (0.5, 3.5), (10.0, 0.45), priority=1),
    )
    return Fleet(robots, (wall,), Workspace(0.0, 0.0, 12.0, 4.0))


def test_a_robot_blocked_under_the_given_order_is_moved_earlier() -> None:
    fleet = _dead_end()
    result = planner.plan_fleet(fleet, time_budget=30.0)
    assert result.order == ("far", "near") and result.stats["orders"] == 2
    assert_valid_fleet_plan(fleet, result)
    # near would be parked at x = 4 before far passes there: it waits at its start instead.
    assert result.stats["arrive_later"] == 1
    far_passes = np.interp(4.0, result.plans["far"].waypoints[:, 0], result.plans["far"].waypoints[:, 2])
    assert result.plans["near"].duration >= far_passes


def test_with_one_order_only_the_blocked_robot_is_named_and_no_path_says_why() -> None:
    with pytest.raises(planner.NoPath) as err:
        planner.plan_fleet(_dead_end(), time_budget=30.0, max_orders=1)
    assert err.value.robot_id == "far"
    assert "under the 1 priority order tried" in err.value.message and "not complete" in err.value.message


def test_a_robot_without_a_plan_even_alone_is_no_path_naming_it() -> None:
    ring = tuple(
        Obstacle(f"w{i}", rectangle(lo, hi))
        for i, (lo, hi) in enumerate(
            [((7, 7), (9, 7.2)), ((7, 8.8), (9, 9)), ((7, 7), (7.2, 9)), ((8.8, 7), (9, 9))]
        )
    )
    robots = (FleetRobot("free", R, (1.0, 1.0), (3.0, 1.0)), FleetRobot("shut", R, (1.0, 3.0), (8.0, 8.0)))
    with pytest.raises(planner.NoPath) as err:
        planner.plan_fleet(Fleet(robots, ring, Workspace(0, 0, 10, 10)))
    assert err.value.robot_id == "shut"


def _helper_threads() -> list[str]:
    import threading

    return [t.name for t in threading.enumerate() if t.name.startswith("detour-fleet")]


@pytest.mark.parametrize("name", ["fleet-paper-10", "fleet-scale-100-25", "fleet-swap", "fleet-cross"])
def test_robots_planned_alone_ahead_on_a_helper_thread_give_the_same_fleet_plan(
    name: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """On a large map (AHEAD_FROM circles) the robots' plans alone are made on a helper thread
    while the fleet is planned; here every map counts as large. The same plans, to the bit, and
    no helper left running once plan_fleet has returned."""
    import planner.fleet.prioritised as prioritised

    fleet = load_fleet(name)
    want = planner.plan_fleet(fleet, time_budget=None)
    monkeypatch.setattr(prioritised, "AHEAD_FROM", 0)
    got = planner.plan_fleet(fleet, time_budget=None)
    assert_valid_fleet_plan(fleet, got)
    assert got.order == want.order and dict(got.stats) == dict(want.stats)
    for r in fleet.robots:
        assert np.array_equal(got.plans[r.id].waypoints, want.plans[r.id].waypoints)
    assert _helper_threads() == []


def test_a_robot_without_a_plan_alone_found_ahead_is_no_path_naming_it_and_the_helper_stops(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import planner.fleet.prioritised as prioritised

    monkeypatch.setattr(prioritised, "AHEAD_FROM", 0)
    ring = tuple(
        Obstacle(f"w{i}", rectangle(lo, hi))
        for i, (lo, hi) in enumerate(
            [((7, 7), (9, 7.2)), ((7, 8.8), (9, 9)), ((7, 7), (7.2, 9)), ((8.8, 7), (9, 9))]
        )
    )
    robots = (
        FleetRobot("shut", R, (1.0, 3.0), (8.0, 8.0)),
        *(FleetRobot(f"r{i}", R, (1.0 + i, 1.0), (1.0 + i, 5.0)) for i in range(1, 5)),
    )
    with pytest.raises(planner.NoPath) as err:
        planner.plan_fleet(Fleet(robots, ring, Workspace(0, 0, 10, 10)))
    assert err.value.robot_id == "shut"
    assert _helper_threads() == []


def test_a_budget_that_runs_out_is_a_timeout_naming_the_robot_not_no_path() -> None:
    fleet = load_fleet("fleet-scale-100-25")
    with pytest.raises(planner.BudgetExceeded) as err:
        planner.plan_fleet(fleet, time_budget=1e-6)  # not even the static map can be prepared
    assert not isinstance(err.value, planner.NoPath)
    assert err.value.robot_id in {r.id for r in fleet.robots}


def _pair(a: tuple[float, float, float, float], b: tuple[float, float, float, float]) -> Fleet:
    return Fleet(
        (FleetRobot("a", R, a[:2], a[2:]), FleetRobot("b", R, b[:2], b[2:])),
        workspace=Workspace(0, 0, 10, 10),
    )


def test_overlapping_starts_are_start_blocked_naming_both_robots() -> None:
    with pytest.raises(planner.StartBlocked) as err:
        planner.plan_fleet(_pair((1, 1, 9, 9), (1.5, 1, 9, 1)))
    e = err.value
    assert (e.robot_id, e.obstacle_id, e.field) == ("b", "a", "robots[1].start")
    assert "'a'" in e.message and "'b'" in e.message


def test_overlapping_goals_are_goal_blocked_naming_both_robots() -> None:
    with pytest.raises(planner.GoalBlocked) as err:
        planner.plan_fleet(_pair((1, 1, 9, 9), (5, 1, 9, 9.6)))
    assert (err.value.robot_id, err.value.obstacle_id, err.value.field) == ("b", "a", "robots[1].goal")


def test_robots_exactly_their_separation_apart_may_start_side_by_side() -> None:
    gap = separation(R, R)
    fleet = _pair((1, 1, 1, 9), (1 + gap, 1, 1 + gap, 9))
    assert_valid_fleet_plan(fleet, planner.plan_fleet(fleet))


def test_an_empty_fleet_duplicate_ids_and_shared_ids_are_invalid_naming_the_field() -> None:
    with pytest.raises(planner.InvalidEnvironment) as err:
        planner.plan_fleet(Fleet(()))
    assert err.value.field == "robots"
    twice = _pair((1, 1, 9, 9), (5, 1, 5, 9))
    twice = dataclasses.replace(twice, robots=(twice.robots[0], dataclasses.replace(twice.robots[1], id="a")))
    with pytest.raises(planner.InvalidEnvironment) as err:
        planner.plan_fleet(twice)
    assert (err.value.field, err.value.robot_id) == ("robots[1].id", "a")
    shared = dataclasses.replace(
        _pair((1, 1, 9, 9), (5, 1, 5, 9)), obstacles=(Obstacle("b", rectangle((3, 5), (4, 6))),)
    )
    with pytest.raises(planner.InvalidEnvironment) as err:
        planner.plan_fleet(shared)
    assert err.value.field == "robots[1].id"


def test_a_robots_own_errors_name_it_and_its_field_in_the_fleet() -> None:
    block = (Obstacle("box", rectangle((8.5, 8.5), (9.5, 9.5))),)
    fleet = dataclasses.replace(_pair((1, 1, 1, 9), (5, 1, 9, 9)), obstacles=block)
    with pytest.raises(planner.GoalBlocked) as err:
        planner.plan_fleet(fleet)
    assert (err.value.robot_id, err.value.obstacle_id, err.value.field) == ("b", "box", "robots[1].goal")
    outside = _pair((1, 1, 1, 9), (5, 1, 11, 9))
    with pytest.raises(planner.InvalidEnvironment) as err:
        planner.plan_fleet(outside)
    assert (err.value.robot_id, err.value.field) == ("b", "robots[1].goal")


def test_mixed_sizes_keep_the_larger_clearance() -> None:
    small, big = Robot(0.1, 0.0, 1.0), Robot(0.4, 0.5, 0.5)
    robots = (
        FleetRobot("big", big, (1.0, 5.0), (9.0, 5.0)),
        FleetRobot("small", small, (5.0, 1.0), (5.0, 9.0)),
    )
    fleet = Fleet(robots, workspace=Workspace(0, 0, 10, 10))
    result = planner.plan_fleet(fleet)
    assert_valid_fleet_plan(fleet, result)
    report = planner.verify_fleet(result.members(fleet))
    assert report.min_separation >= -1e-6  # measured against 0.1 + 0.4 + 0.5


def test_the_kernels_simplification_keeps_the_ends_and_refuses_other_shapes() -> None:
    from planner import _kernel

    w = np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0], [2.0, 2.0, 2.0], [3.0, 0.0, 3.0]])
    assert _kernel.simplify_timed(w, 0.01).tolist() == [True, False, True, True]  # (1, 1) on the chord
    assert _kernel.simplify_timed(w, 0.0).all() and _kernel.simplify_timed(w[:2], 1.0).all()
    assert _kernel.simplify_timed(np.zeros((0, 3)), 1.0).tolist() == []
    with pytest.raises(ValueError):
        _kernel.simplify_timed(np.zeros((3, 2)), 1.0)


@settings(max_examples=40, deadline=None)
@given(
    st.lists(st.tuples(st.floats(0, 10), st.floats(-1, 1), st.floats(-1, 1)), min_size=1, max_size=12),
    st.floats(0.0, 0.5),
)
def test_a_simplified_trajectory_stays_within_its_tolerance_at_every_instant(steps, tol) -> None:  # type: ignore[no-untyped-def]
    rows = [[0.0, 0.0, 0.0]]
    for dt, dx, dy in steps:
        rows.append([rows[-1][0] + dx, rows[-1][1] + dy, rows[-1][2] + dt + 1e-3])
    w = np.array(rows)
    s = simplify_rows(w, tol)
    assert (s[0] == w[0]).all() and (s[-1] == w[-1]).all()
    ts = np.linspace(0, w[-1, 2], 2001)
    gap = np.hypot(
        np.interp(ts, w[:, 2], w[:, 0]) - np.interp(ts, s[:, 2], s[:, 0]),
        np.interp(ts, w[:, 2], w[:, 1]) - np.interp(ts, s[:, 2], s[:, 1]),
    )
    assert gap.max() <= tol + 1e-9


@st.composite
def small_fleets(draw: st.DrawFn) -> Fleet:
    n = draw(st.integers(1, 3))
    boxes = []
    for i in range(draw(st.integers(0, 3))):
        x, y = draw(st.floats(1.0, 8.0)), draw(st.floats(1.0, 8.0))
        boxes.append(
            Obstacle(
                f"box{i}", rectangle((x, y), (x + draw(st.floats(0.3, 2.0)), y + draw(st.floats(0.3, 2.0))))
            )
        )
    robots = []
    for i in range(n):
        robot = Robot(draw(st.floats(0.0, 0.4)), draw(st.floats(0.0, 0.2)), draw(st.floats(0.3, 1.5)))
        # On a millimetre grid: a start and goal 1e-140 m apart (not equal) trip the single-robot
        # static search (it goes round an obstacle, 6.5 m for 0): a kernel matter, not a fleet's.
        p = lambda: (round(draw(st.floats(0.0, 10.0)), 3), round(draw(st.floats(0.0, 10.0)), 3))  # noqa: E731
        robots.append(FleetRobot(f"r{i}", robot, p(), p(), draw(st.none() | st.integers(0, 3))))
    return Fleet(tuple(robots), tuple(boxes), Workspace(0.0, 0.0, 10.0, 10.0))


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(small_fleets())
def test_random_small_fleets_plan_validly_or_fail_naming_a_robot(fleet: Fleet) -> None:
    try:
        result = planner.plan_fleet(fleet, time_budget=1.0)
    except planner.PlannerError as exc:
        event(exc.code)
        assert exc.code in ("start_blocked", "goal_blocked", "no_path", "timeout", "invalid")
        assert exc.robot_id in {r.id for r in fleet.robots}
        return
    event(f"planned {len(fleet.robots)} robots")
    assert_valid_fleet_plan(fleet, result)


def test_an_earlier_robot_goes_round_a_later_robots_start_rather_than_through_it() -> None:
    """FORMAT.md: a robot occupies its start until it departs. ``a``'s straight way crosses ``b``'s
    start; ``a`` is planned again with ``b`` standing there, and goes round it."""
    robots = (
        FleetRobot("a", R, (1.0, 5.0), (9.0, 5.0), priority=0),
        FleetRobot("b", R, (5.0, 5.0), (5.0, 9.0), priority=1),
    )
    fleet = Fleet(robots, workspace=Workspace(0, 0, 10, 10))
    result = planner.plan_fleet(fleet)
    assert_valid_fleet_plan(fleet, result)
    assert result.stats["through_starts"] == 0
    way = result.plans["a"].waypoints[:, :2]
    gap = point_segment_distance(np.array([[5.0, 5.0]]), way[:-1], way[1:]).min()
    assert gap >= separation(R, R) - 1e-6


def test_where_no_way_keeps_clear_of_a_later_start_the_later_robot_leaves_in_time() -> None:
    """``b`` starts in the middle of a corridor ``a`` must drive through: ``a`` cannot keep clear of
    it, so it plans through, and ``b`` — planned against ``a`` — leaves ahead of it."""
    walls = (
        Obstacle("south", rectangle((2.0, 0.0), (10.0, 1.0))),
        Obstacle("north", rectangle((2.0, 2.2), (10.0, 4.0))),
    )
    robots = (
        FleetRobot("a", R, (0.5, 1.6), (11.5, 1.6), priority=0),
        FleetRobot("b", R, (6.0, 1.6), (11.5, 3.5), priority=1),
    )
    fleet = Fleet(robots, walls, Workspace(0.0, 0.0, 12.0, 4.0))
    result = planner.plan_fleet(fleet, time_budget=30.0)
    assert_valid_fleet_plan(fleet, result)
    assert result.order == ("a", "b") and result.stats["through_starts"] == 1
    b = result.plans["b"].waypoints
    a = result.plans["a"].waypoints
    a_there = float(np.interp(6.0 - separation(R, R), a[:, 0], a[:, 2]))
    b_gone = float(b[np.flatnonzero(np.hypot(b[:, 0] - 6.0, b[:, 1] - 1.6) > 1e-9)[0], 2])
    assert b_gone < a_there
