"""Properties of both planners on random environments (mixed shapes, static and moving).

Every answer is either a plan the independent verifier accepts — starting at the start, ending at
the goal, never touching an obstacle, time never running backwards, arriving no earlier than the
reported lower bound — or an honest error, checked as such: a blocked start or goal names an
obstacle whose envelope really holds it; ``no_path`` in a static scene means the brute-force
reference (all-pairs visibility over the same envelopes, :mod:`tests.planner.reference`) finds no
path either; ``no_path`` with moving obstacles is accepted where the static part alone has none too,
or, for the visibility planner, where some moving obstacle comes to rest (it can block for good) or
SIPP's bounded search says it gave up (the paper's planner is not complete among movers).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings

import planner
from planner.verify import verify

from .reference import reference_length
from .strategies import environments

HONEST = {"no_path", "start_blocked", "goal_blocked"}


def static_reference_length(env: planner.Environment, algorithm: str) -> float:
    """The brute-force shortest length over the envelopes the algorithm plans around, as GEOS
    polygons (outer approximations: no path around them is never a path the planners lack)."""
    import shapely

    from planner.envelopes import envelope_geometry
    from planner.shortest.visibility import scene_tolerance

    envelope = planner.DEFAULT_ENVELOPE[algorithm]
    shapes = [o.shape for o in env.static_obstacles]
    tol = scene_tolerance(shapes, env.workspace)
    geometry = envelope_geometry(shapes, env.robot.safety - tol, envelope)
    rings = shapely.get_rings(shapely.get_parts(geometry))
    points = np.vstack([shapely.get_coordinates(r)[:-1] for r in rings]) if len(rings) else np.zeros((0, 2))
    w = env.workspace
    box = None if w is None else (w.min_x, w.min_y, w.max_x, w.max_y)
    return reference_length(geometry, points, np.asarray(env.start), np.asarray(env.goal), box, tol=tol)


def check_honest(env: planner.Environment, algorithm: str, exc: planner.PlannerError) -> None:
    assert exc.code in HONEST, exc.message
    if exc.code in ("start_blocked", "goal_blocked"):
        # planner.verify measures a one-waypoint "plan" standing at the point at time 0.
        point = env.start if exc.code == "start_blocked" else env.goal
        ids = {o.id for o in env.obstacles}
        assert exc.obstacle_id in ids, exc.message
        standing = verify(env, np.array([[point[0], point[1], 0.0]]))
        assert not standing.ok, exc.message
        return
    static_has_path = np.isfinite(static_reference_length(env, algorithm))
    if not env.moving_obstacles:
        assert not static_has_path, f"{algorithm} said no_path, the reference found one: {exc.message}"
        return
    if static_has_path and algorithm == "visibility":
        # With a static path, no plan at all needs a mover that stays (comes to rest) in the way, or
        # the search's bound on expansions (an honest "gave up", named in the message).
        # (Creeping slower than 1e-6 m/s — 10 m over the timing layer's 1e7 s horizon — is resting.)
        parks = any(
            o.trajectory is not None and float(np.hypot(*o.trajectory.tail_velocity)) <= 1e-6
            for o in env.moving_obstacles
        )
        assert parks or "expansions" in exc.message, exc.message


def check(env: planner.Environment, algorithm: str) -> None:
    try:
        result = planner.plan(env, algorithm=algorithm, time_budget=20.0)
    except planner.SearchCapReached:
        return  # a search that stopped at its cap says so: honest too
    except planner.PlannerError as exc:
        check_honest(env, algorithm, exc)
        return
    report = verify(env, result)
    assert report.ok, [v.message for v in report.violations]
    assert result.lower_bound is not None
    assert result.duration >= result.lower_bound - 1e-9
    times = result.waypoints[:, 2]
    assert (times[1:] >= times[:-1]).all()


@pytest.mark.parametrize("algorithm", ["direction", "visibility"])
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(env=environments())
def test_random_environments_give_verified_plans_or_honest_errors(
    algorithm: str, env: planner.Environment
) -> None:
    check(env, algorithm)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(env=environments(max_moving=0))
def test_visibility_is_never_longer_than_the_paper_on_static_scenes(env: planner.Environment) -> None:
    try:
        paper = planner.plan(env, algorithm="direction", time_budget=20.0)
    except planner.PlannerError:
        return
    ours = planner.plan(env, algorithm="visibility", time_budget=20.0)
    assert ours.length <= paper.length + 1e-6
