"""The safe-interval search on its own (:func:`planner.timing.sipp.safe_interval_search`), not only as the
refinement step inside :func:`planner.plan`.

Inputs are built with public functions only: :func:`planner.prepare` for the static map,
:func:`planner.timing.sipp.map_movers` for the movers (in the map's frame). Every timed path
it returns goes through the independent verifier.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import planner
from planner.geometry import tolerance
from planner.timing.movers import moving_envelopes
from planner.timing.sipp import MAX_EXPANSIONS, map_movers, safe_interval_search
from planner.timing.velocity import tune_velocity
from planner.verify import verify
from tests.scenarios import load_environment

ENVELOPE = "exact"


def search(
    env: planner.Environment, *, budget: planner.Budget | None = None, upper: float = np.inf
) -> tuple[np.ndarray, tuple[planner.Wait, ...], dict[str, int]]:
    """The search as :func:`planner.timing.sipp.plan_timed` calls it, side-step points included."""
    static_map = planner.prepare(env, algorithm="visibility", envelope=ENVELOPE).static_map
    movers = map_movers(static_map, env.moving_obstacles, ENVELOPE)
    return safe_interval_search(
        env, static_map, movers, static_path(env), budget or planner.Budget(30.0), upper=upper
    )


def static_path(env: planner.Environment) -> np.ndarray:
    """The shortest path ignoring the moving obstacles."""
    static = dataclasses.replace(env, obstacles=env.static_obstacles)
    return planner.plan(static, envelope=ENVELOPE, time_budget=None).waypoints[:, :2].copy()


def assert_verified(env: planner.Environment, rows: np.ndarray) -> None:
    report = verify(env, rows)
    assert report.ok, [v.message for v in report.violations]
    assert np.allclose(rows[0], [*env.start, 0.0])
    assert np.allclose(rows[-1, :2], env.goal)
    assert (np.diff(rows[:, 2]) >= 0).all()


def test_without_moving_obstacles_it_drives_its_graph_without_waiting() -> None:
    # Its graph's standing points circumscribe the circles in pi/4 steps, so its path is at most
    # tan(pi/8) / (pi/8) - 1 (5.5 %) longer than the true shortest path, never shorter.
    env = load_environment("paper-static")
    rows, waits, stats = search(env)
    assert_verified(env, rows)
    assert waits == ()
    length = float(np.hypot(*np.diff(static_path(env), axis=0).T).sum())
    bound = math.tan(math.pi / 8) / (math.pi / 8)
    assert length / env.robot.speed - 1e-9 <= rows[-1, 2] <= bound * length / env.robot.speed
    assert stats["expansions"] >= 1 and stats["graph_vertices"] >= 2


@pytest.mark.parametrize("name", ["paper-dynamic", "paper-partial", "edge-head-on", "edge-moving-parks"])
def test_never_later_than_velocity_tuning_and_never_earlier_than_the_lower_bound(name: str) -> None:
    env = load_environment(name)
    rows, waits, _ = search(env)
    assert_verified(env, rows)
    path = static_path(env)
    lower = float(np.hypot(*np.diff(path, axis=0).T).sum()) / env.robot.speed
    assert rows[-1, 2] >= lower - 1e-9
    try:
        movers = moving_envelopes(env, ENVELOPE)
        tuned, _ = tune_velocity(path, movers, env.robot.speed, tolerance(env.extent))
    except planner.NoPath:
        return
    # Velocity tuning's plan bends where the static path bends, which the search's graph holds.
    assert rows[-1, 2] <= tuned[-1, 2] + 1e-6
    moving_ids = {o.id for o in env.moving_obstacles}
    assert {w.obstacle_id for w in waits} <= moving_ids | {None}


def test_it_goes_round_an_obstacle_that_parks_on_the_static_path() -> None:
    """The cart stops on the straight line for good: no timing of that line reaches the goal, so
    the search must leave it (a side-step vertex) and arrive in finite time."""
    env = load_environment("edge-moving-parks")
    path = static_path(env)
    assert len(path) == 2  # the static shortest path is the straight line
    movers = moving_envelopes(env, ENVELOPE)
    with pytest.raises(planner.NoPath):
        tune_velocity(path, movers, env.robot.speed, tolerance(env.extent))
    rows, _, _ = search(env)
    assert_verified(env, rows)
    assert np.isfinite(rows[-1, 2])
    assert len(rows) > 2 and np.abs(rows[:, 1] - env.start[1]).max() > 0.5  # it left the line


def test_a_point_robot_far_from_the_map_centre_goes_round_a_parked_obstacle() -> None:
    """Side-step points are merged on a grid of cells of ten tolerances for a point robot; 4 km
    from the centre of a 10 km map that is billions of cells, beyond what the grid hashes. Such a
    point must be kept (unmerged), not dropped: it is the only way round a disc that parks on the
    line for good, with no static obstacle to wrap."""
    robot = planner.Robot(radius=0.0, clearance=0.0, speed=1.0)
    parked = planner.Obstacle(
        "cart",
        planner.Circle((9000.0, 5100.0), 5.0),
        planner.Trajectory.from_velocity((0.0, -10.0), until=10.0),  # on the line from t = 10 s
    )
    env = planner.Environment(
        robot, (100.0, 5000.0), (9900.0, 5000.0), (parked,), planner.Workspace(0.0, 0.0, 10000.0, 10000.0)
    )
    got = planner.plan(env, time_budget=None)
    assert verify(env, got).ok
    assert got.duration < 9900.0  # round the disc, not waiting for good


def test_a_plan_in_hand_prunes_everything_not_better() -> None:
    env = load_environment("paper-dynamic")
    rows, _, _ = search(env)
    best = float(rows[-1, 2])
    again, _, _ = search(env, upper=best + 1e-6)
    assert again[-1, 2] == pytest.approx(best, abs=1e-9)
    with pytest.raises(planner.NoPath):
        search(env, upper=best - 1e-3)


def test_a_start_inside_a_moving_envelope_at_time_zero_has_no_path() -> None:
    """:func:`planner.plan` refuses such a start up front (``start_blocked``); the search, called on
    its own, says so itself rather than planning from inside an obstacle."""
    env = load_environment("edge-head-on")
    static_map = planner.prepare(env, algorithm="visibility", envelope=ENVELOPE).static_map
    inside = dataclasses.replace(env, start=(17.5, 3.0), goal=(1.0, 3.0))  # the mover's centre at t=0
    movers = map_movers(static_map, inside.moving_obstacles, ENVELOPE)
    with pytest.raises(planner.NoPath, match="at time 0"):
        safe_interval_search(
            inside, static_map, movers, np.array([inside.start, inside.goal]), planner.Budget(30.0)
        )


def test_it_stops_at_its_budget() -> None:
    env = load_environment("paper-partial")
    with pytest.raises(planner.BudgetExceeded):
        search(env, budget=planner.Budget(0.0, stride=1))


def test_expansions_are_bounded() -> None:
    env = load_environment("paper-partial")
    _, _, stats = search(env)
    assert 1 <= stats["expansions"] <= MAX_EXPANSIONS


def test_it_waits_beside_a_one_lane_corridor_while_an_obstacle_comes_the_other_way() -> None:
    """Issue 11: a mover fills the corridor coming the other way and goes on along the robot's
    line, so the robot must wait off its path, as close to the corridor's mouth as is free."""
    walls = (
        planner.Obstacle("low", planner.rectangle((4, -5), (8, -0.6))),
        planner.Obstacle("high", planner.rectangle((4, 0.6), (8, 5))),
    )
    mover = planner.Obstacle(
        "m",
        planner.Circle(np.array([10.0, 0.0]), 0.3),
        planner.Trajectory.from_path(np.array([10.0, 0.0]), np.array([[-3.0, 0.0]]), 1.0),
    )
    env = planner.Environment(
        planner.Robot(0.2, 0.1, 1.0),
        (0.0, 0.0),
        (12.0, 0.0),
        (*walls, mover),
        planner.Workspace(-4, -5, 14, 5),
    )
    result = planner.plan(env, time_budget=None)
    assert verify(env, result).ok
    # The mover is clear of the mouth (x = 4 - 0.6) at t = 6.6 + 0.6; from there 8.6 m remain.
    assert result.duration < 16.0
    (wait,) = result.waits
    assert wait.obstacle_id == "m"
    assert 3.0 <= wait.position[0] < 4.0 and abs(wait.position[1]) >= 0.6 - 1e-6  # beside the mouth
    paper = planner.plan(env, algorithm="direction", time_budget=None)
    assert result.duration < paper.duration
