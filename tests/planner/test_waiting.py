"""The paper's waiting time concept (steps 1–10, Figure 5) and the cases where its one-instant
check alone would collide."""

from __future__ import annotations

import numpy as np
import pytest

import planner
from planner import Circle, Environment, Obstacle, Robot, Trajectory, rectangle
from planner.geometry import as_points
from planner.paper.waiting import moving_boxes, relevant_wait
from planner.verify import assert_valid

ROBOT = Robot(radius=0.3, clearance=0.2, speed=1.0)  # safety 0.5


def crossing_disc(speed: float = 1.0) -> Obstacle:
    """Figure 5: a disc of radius 0.5 crossing the robot's line x in [0, 10] at x = 5, going +y.

    Its amplified box is [4, 6] x [c - 1, c + 1]; at t = 5 its centre is on the line.
    """
    return Obstacle(
        "crosser",
        Circle(as_points([[5.0, -5.0 * speed]])[0], 0.5),
        Trajectory.from_path(np.array([5.0, -5.0 * speed]), np.array([[5.0, 20.0]]), speed),
    )


FIGURE_5 = Environment(ROBOT, (0.0, 0.0), (10.0, 0.0), (crossing_disc(),))


def direction(env: Environment) -> planner.Plan:
    result = planner.plan(env, algorithm="direction", time_budget=None)
    assert_valid(env, result)
    return result


def test_figure_5_steps_1_to_8_waiting_position_and_time() -> None:
    (mv,) = moving_boxes(FIGURE_5)
    got = relevant_wait(np.array([0.0, 0.0]), np.array([10.0, 0.0]), 0.0, mv, 1.0, 1e-9)
    assert got is not None
    position, t_meet, t_clear = got
    # Imaginary intersection (5, 0), reached at t = 5; the box is then [4, 6] x [-1, 1].
    assert t_meet == pytest.approx(5.0)
    # The relevant vertex (bottom corner, farthest from the target) reaches y = 0 one second later.
    assert t_clear == pytest.approx(6.0)
    # The robot waits where its line first meets the box: x = 4 (just before it).
    assert position == pytest.approx([4.0, 0.0], abs=1e-8)
    assert position[0] < 4.0


def test_figure_5_plan_waits_two_seconds_and_arrives_at_twelve() -> None:
    result = direction(FIGURE_5)
    assert result.stats["paper_timing"] == 1
    (wait,) = result.waits
    assert wait.obstacle_id == "crosser"
    assert wait.position == pytest.approx((4.0, 0.0), abs=1e-8)
    assert wait.t_start == pytest.approx(4.0, abs=1e-8)
    assert wait.duration == pytest.approx(2.0, abs=1e-8)
    assert result.duration == pytest.approx(12.0, abs=1e-6)
    assert result.length == pytest.approx(10.0)


def test_an_irrelevant_moving_obstacle_is_discarded() -> None:
    late = Obstacle(
        "late",
        Circle(as_points([[5.0, -30.0]])[0], 0.5),
        Trajectory.from_path(np.array([5.0, -30.0]), np.array([[5.0, 20.0]]), 1.0),
    )
    env = Environment(ROBOT, (0.0, 0.0), (10.0, 0.0), (late,))
    (mv,) = moving_boxes(env)
    assert relevant_wait(np.array([0.0, 0.0]), np.array([10.0, 0.0]), 0.0, mv, 1.0, 1e-9) is None
    result = direction(env)
    assert result.waits == ()
    assert result.duration == pytest.approx(10.0)


def test_an_obstacle_that_parks_on_the_line_is_detoured_around() -> None:
    cart = Obstacle("cart", rectangle((4.5, 5.0), (5.5, 6.0)), Trajectory.from_velocity((0.0, -1.0), 5.5))
    env = Environment(ROBOT, (0.0, 0.0), (10.0, 0.0), (cart,))
    result = direction(env)
    assert result.length > 10.0


def test_an_obstacle_driving_head_on_along_the_line_is_side_stepped() -> None:
    oncoming = Obstacle(
        "oncoming", Circle(as_points([[14.0, 0.0]])[0], 0.5), Trajectory.from_velocity((-1.0, 0.0), None)
    )
    env = Environment(ROBOT, (0.0, 0.0), (10.0, 0.0), (oncoming,))
    result = direction(env)
    assert any(w.obstacle_id == "oncoming" for w in result.waits)


@pytest.mark.parametrize("drift", [5e-324, 1e-300, 1e-13])
def test_an_obstacle_all_but_parallel_to_the_line_is_read_as_parallel(drift: float) -> None:
    """A velocity within 1e-12 rad of the robot's line (here a tiny, even denormal, sideways
    component) meets it, if at all, absurdly far away: it is side-stepped like the head-on one,
    and the meeting point is not computed (at 5e-324 m/s across it overflowed)."""
    oncoming = Obstacle(
        "oncoming", Circle(as_points([[14.0, 0.0]])[0], 0.5), Trajectory.from_velocity((-1.0, drift), None)
    )
    behind = Obstacle(  # the case Hypothesis found: beside the line, going the same way
        "beside", Circle(as_points([[1.0, -1.0]])[0], 0.1), Trajectory.from_velocity((1.0, drift), None)
    )
    env = Environment(ROBOT, (0.0, 0.0), (10.0, 0.0), (oncoming, behind))
    result = direction(env)
    assert any(w.obstacle_id == "oncoming" for w in result.waits)


def test_an_obstacle_that_grazes_the_line_before_the_instant_is_still_avoided() -> None:
    # A slow obstacle moving along the line ahead of the robot, in the same direction.
    ahead = Obstacle(
        "ahead", Circle(as_points([[3.0, 0.0]])[0], 0.5), Trajectory.from_velocity((0.5, 0.0), 10.0)
    )
    env = Environment(ROBOT, (0.0, 0.0), (12.0, 0.0), (ahead,))
    result = direction(env)
    assert result.duration >= 12.0


def test_several_moving_obstacles_are_negotiated_in_turn() -> None:
    first = crossing_disc()
    second = Obstacle(
        "second",
        Circle(as_points([[8.0, 9.0]])[0], 0.5),
        Trajectory.from_path(np.array([8.0, 9.0]), np.array([[8.0, -20.0]]), 1.0),
    )
    env = Environment(ROBOT, (0.0, 0.0), (10.0, 0.0), (first, second))
    result = direction(env)
    assert {w.obstacle_id for w in result.waits} <= {"crosser", "second"}
    assert result.duration >= 10.0
