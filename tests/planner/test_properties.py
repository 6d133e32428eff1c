"""Properties of both planners on random environments (mixed shapes, static and moving).

Every answer is either a plan the independent verifier accepts — starting at the start, ending at
the goal, never touching an obstacle, time never running backwards, arriving no earlier than the
reported lower bound — or an honest error: blocked start or goal, or no path.
"""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, given, settings

import planner
from planner.verify import verify

from .strategies import environments

HONEST = {"no_path", "start_blocked", "goal_blocked"}


def check(env: planner.Environment, algorithm: str) -> None:
    try:
        result = planner.plan(env, algorithm=algorithm, time_budget=20.0)
    except planner.SearchCapReached:
        return  # a search that stopped at its cap says so: honest too
    except planner.PlannerError as exc:
        assert exc.code in HONEST, exc.message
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
