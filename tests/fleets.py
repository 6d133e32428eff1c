"""The oracle of every fleet plan the tests see: :func:`planner.verify_fleet`, and the plans' ends."""

from __future__ import annotations

import math

import numpy as np

import planner
from planner import Fleet, FleetMember, FleetPlan

__all__ = ["assert_valid_fleet_plan", "assert_valid_fleet_members"]


def assert_valid_fleet_members(members: list[FleetMember]) -> None:
    """Each plan valid against the obstacles, every pair apart at every instant (exact), and each
    plan from its robot's start at time 0 to its goal."""
    report = planner.verify_fleet(members)
    problems = [c.message for c in report.conflicts] + [
        f"{rid}: {v.message}" for rid, r in report.reports.items() for v in r.violations
    ]
    assert report.ok, problems[:5]
    for m in members:
        w = m.waypoints
        assert w[0, 2] == 0.0
        assert np.allclose(w[0, :2], m.env.start, atol=1e-6) and np.allclose(w[-1, :2], m.env.goal, atol=1e-6)


def assert_valid_fleet_plan(fleet: Fleet, result: FleetPlan) -> None:
    """:func:`assert_valid_fleet_members` of ``result``, and its figures agree with its plans."""
    assert list(result.plans) == [r.id for r in fleet.robots]
    assert sorted(result.order) == sorted(r.id for r in fleet.robots)
    assert_valid_fleet_members(result.members(fleet))
    arrivals = [p.duration for p in result.plans.values()]
    assert math.isclose(result.makespan, max(arrivals)) and math.isclose(
        result.sum_of_arrivals, sum(arrivals)
    )
    for rid, p in result.plans.items():
        assert p.lower_bound is not None and p.duration >= p.lower_bound - 1e-9, (
            rid,
            p.duration,
            p.lower_bound,
            dict(p.stats),
            [(r.id, r.robot, r.start, r.goal) for r in fleet.robots],
            [o.shape.bounds for o in fleet.obstacles],
        )
