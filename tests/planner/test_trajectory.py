"""The ``trajectory`` motion: timed waypoints, e.g. another robot's plan, as a moving obstacle."""

from __future__ import annotations

import numpy as np
import pytest

import planner
from planner import Circle, Environment, InvalidEnvironment, Obstacle, Robot, Trajectory, Workspace
from planner.verify import assert_valid, verify

ROBOT = Robot(radius=0.3, clearance=0.1, speed=1.0)
BOX = Workspace(-1.0, -4.0, 11.0, 14.0)


def test_from_waypoints_is_piecewise_linear_stands_still_and_stays_at_the_end() -> None:
    t = Trajectory.from_waypoints(
        np.array([1.0, 1.0]), np.array([[1, 1, 0], [3, 1, 2], [3, 1, 5], [3, 4, 8]])
    )
    assert np.allclose(t.offset_at(1.0), [1, 0])
    assert np.allclose(t.offset_at(4.0), [2, 0])
    assert np.allclose(t.offset_at(6.5), [2, 1.5])
    assert np.allclose(t.offset_at(100.0), [2, 3])
    assert t.end_time == 8.0
    assert np.allclose(t.waypoints(np.array([1.0, 1.0])), [[1, 1, 0], [3, 1, 2], [3, 1, 5], [3, 4, 8]])
    single = Trajectory.from_waypoints(np.array([2.0, 2.0]), np.array([[2, 2, 0]]))
    assert np.allclose(single.offset_at(50.0), [0, 0])


@pytest.mark.parametrize(
    ("rows", "field"),
    [
        ([[0, 0, 0.5], [1, 0, 1]], "trajectory[0]"),
        ([[0, 0, 0], [1, 0, 1], [2, 0, 1]], "trajectory[2]"),
        ([[0.1, 0, 0], [1, 0, 1]], "trajectory[0]"),
        ([], "trajectory"),
    ],
)
def test_from_waypoints_refuses_what_the_format_forbids(rows: list[list[float]], field: str) -> None:
    with pytest.raises(InvalidEnvironment) as caught:
        Trajectory.from_waypoints(np.zeros(2), np.array(rows, dtype=np.float64).reshape(-1, 3))
    assert caught.value.field == field


def _other_robot(start: tuple[float, float], goal: tuple[float, float]) -> planner.Plan:
    return planner.plan(Environment(ROBOT, start, goal, (), BOX), time_budget=None)


def _crossing_env(first: planner.Plan) -> Environment:
    """Robot B crosses the line robot A drives along, A handed over as a disc on its plan."""
    a0 = first.waypoints[0, :2]
    mover = Obstacle("A", Circle(a0, ROBOT.radius), Trajectory.from_waypoints(a0, first.waypoints))
    return Environment(ROBOT, (0.0, 5.0), (10.0, 5.0), (mover,), BOX)


@pytest.mark.parametrize("algorithm", planner.ALGORITHMS)
def test_a_plan_handed_back_as_a_trajectory_obstacle_is_planned_around(algorithm: str) -> None:
    first = _other_robot((5.0, 0.0), (5.0, 10.0))  # at (5, 5) at t = 5, as B would be
    env = _crossing_env(first)
    naive = np.array([[0.0, 5.0, 0.0], [10.0, 5.0, 10.0]])
    assert [v.obstacle_id for v in verify(env, naive).violations] == ["A"]
    got = planner.plan(env, algorithm=algorithm, time_budget=None)
    assert_valid(env, got)
    assert got.duration >= 10.0 - 1e-9


MULTI_KNOT = np.array(
    [[5, -3, 0], [5, -3, 2], [5, 5, 10], [5, 5, 12], [5, 13, 20]], dtype=np.float64
)  # waits, drives into B's line, stands on it for 2 s, drives on


@pytest.mark.parametrize("algorithm", planner.ALGORITHMS)
def test_a_multi_knot_trajectory_that_stops_on_the_line_is_waited_for_or_avoided(algorithm: str) -> None:
    a0 = MULTI_KNOT[0, :2]
    mover = Obstacle("A", Circle(a0, 0.3), Trajectory.from_waypoints(a0, MULTI_KNOT))
    env = Environment(ROBOT, (0.0, 5.0), (10.0, 5.0), (mover,), BOX)
    got = planner.plan(env, algorithm=algorithm, time_budget=None)
    assert_valid(env, got)


def test_the_verifier_checks_every_piece_of_a_trajectory() -> None:
    a0 = MULTI_KNOT[0, :2]
    mover = Obstacle("A", Circle(a0, 0.3), Trajectory.from_waypoints(a0, MULTI_KNOT))
    env = Environment(ROBOT, (0.0, 5.0), (10.0, 5.0), (mover,), BOX)
    # Reach (5, 5) at t = 11, while A stands there: a collision during A's stop, not at a knot.
    bad = np.array([[0.0, 5.0, 0.0], [0.0, 5.0, 6.0], [10.0, 5.0, 16.0]])
    report = verify(env, bad)
    assert [v.obstacle_id for v in report.violations] == ["A"]
    assert 10.0 <= report.violations[0].time <= 12.0  # type: ignore[operator]
    # Straight through before A arrives (A is >= 3.5 m away), or after it has left: fine.
    assert verify(env, np.array([[0.0, 5.0, 0.0], [10.0, 5.0, 10.0]])).ok
    assert verify(env, np.array([[0.0, 5.0, 0.0], [0.0, 5.0, 13.5], [10.0, 5.0, 23.5]])).ok


def test_a_leg_too_short_to_advance_the_clock_adds_no_knot() -> None:
    """Knot times increase strictly (the kernel relies on it), even when a path repeats a point
    within rounding: such a leg takes no representable time."""
    far = np.array([1000.0, 0.0])
    path = np.array([far, far + [0.0, 4e-14], far + [1.0, 0.0]])
    traj = Trajectory.from_path(np.zeros(2), path, 1.0)  # 4e-14 s is below half an ulp of 1000 s
    assert (np.diff(traj.times) > 0).all()
    assert np.allclose(traj.offsets[-1], far + [1.0, 0.0])
