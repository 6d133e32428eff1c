"""Every scenario file, planned by both planners: a plan the verifier accepts where
``expect.reachable`` is true, the expected error code otherwise."""

from __future__ import annotations

import pytest

import planner
from planner.verify import verify
from tests.scenarios import SCENARIO_NAMES, load_document, load_environment

ALGORITHMS = ["direction", "visibility"]


def _expected(name: str) -> tuple[bool, str | None]:
    expect = load_document(name)["expect"]
    return bool(expect["reachable"]), expect.get("error")


@pytest.mark.parametrize("algorithm", ALGORITHMS)
@pytest.mark.parametrize("name", SCENARIO_NAMES)
def test_scenario_plans_verify_or_fail_as_expected(name: str, algorithm: str) -> None:
    env = load_environment(name)
    reachable, error = _expected(name)
    if reachable:
        result = planner.plan(env, algorithm=algorithm, time_budget=30.0)
        report = verify(env, result)
        assert report.ok, [v.message for v in report.violations]
        assert result.algorithm == algorithm
        if result.lower_bound is not None:
            assert result.duration >= result.lower_bound - 1e-9
    else:
        with pytest.raises(planner.PlannerError) as err:
            planner.plan(env, algorithm=algorithm, time_budget=30.0)
        assert err.value.code == (error or "no_path")
        if err.value.code in ("start_blocked", "goal_blocked"):
            assert err.value.obstacle_id is not None


@pytest.mark.parametrize("name", [n for n in SCENARIO_NAMES if _expected(n)[0]])
def test_visibility_is_never_worse_than_the_paper(name: str) -> None:
    env = load_environment(name)
    paper = planner.plan(env, algorithm="direction", time_budget=30.0)
    ours = planner.plan(env, algorithm="visibility", time_budget=30.0)
    if env.moving_obstacles:
        assert ours.duration <= paper.duration + 1e-6
    else:
        assert ours.length <= paper.length + 1e-6


@pytest.mark.parametrize("algorithm", ALGORITHMS)
@pytest.mark.parametrize("name", ["paper-static", "edge-u-trap", "paper-partial"])
def test_a_prepared_static_map_gives_the_same_plan_as_planning_afresh(name: str, algorithm: str) -> None:
    env = load_environment(name)
    prepared = planner.prepare(env, algorithm=algorithm)
    fresh = planner.plan(env, algorithm=algorithm, time_budget=None)
    for _ in range(2):  # the map's internal caches must not change later answers
        reused = planner.plan(env, algorithm=algorithm, time_budget=None, prepared=prepared)
        assert reused.length == pytest.approx(fresh.length, abs=1e-9)
        assert verify(env, reused).ok


def test_a_map_prepared_for_another_algorithm_is_refused() -> None:
    env = load_environment("paper-static")
    with pytest.raises(ValueError):
        planner.plan(env, algorithm="visibility", prepared=planner.prepare(env, algorithm="direction"))


@pytest.mark.parametrize(
    "name", [n for n in SCENARIO_NAMES if _expected(n)[0] and load_environment(n).moving_obstacles]
)
def test_the_default_budget_gives_the_unbounded_answer_among_movers(name: str) -> None:
    """Issue 11: the earliest-arrival search finishes long before the default budget, so the
    budget never changes what a robot is told; and the answer is the proven earliest over the
    search's graph."""
    env = load_environment(name)
    bounded = planner.plan(env)  # the default budget (1 s)
    unbounded = planner.plan(env, time_budget=None)
    assert bounded.duration == unbounded.duration
    assert bounded.waypoints.tolist() == unbounded.waypoints.tolist()
    assert unbounded.stats["proven_earliest"] == 1
    assert verify(env, unbounded).ok
