"""The conversion layer of fleets, beside :mod:`schemas.convert` (whose functions it reuses).

wire -> planner: :func:`to_fleet` (and :func:`robot_environment`, one robot's own environment, for
checks and pictures); planner result -> wire: :func:`fleet_plan_document` and back,
:func:`fleet_plans_from_document`; an error document -> a fleet's: :func:`fleet_error_document`.
"""

from __future__ import annotations

from typing import Any

import planner
from planner import model as pm

from .convert import plan_document, plan_from_document, to_obstacle
from .fleet import FleetIn, FleetPlanDocument, FleetRobotIn

__all__ = [
    "to_fleet",
    "to_fleet_robot",
    "robot_environment",
    "fleet_plan_document",
    "fleet_plans_from_document",
    "fleet_error_document",
]


def _workspace(fleet: FleetIn) -> pm.Workspace | None:
    w = fleet.workspace
    return None if w is None else pm.Workspace(w.min[0], w.min[1], w.max[0], w.max[1])


def to_fleet_robot(r: FleetRobotIn) -> planner.FleetRobot:
    """A planner :class:`~planner.FleetRobot` from its wire model."""
    return planner.FleetRobot(
        id=r.id,
        robot=pm.Robot(r.robot.radius, r.robot.clearance, r.robot.speed),
        start=(float(r.start[0]), float(r.start[1])),
        goal=(float(r.goal[0]), float(r.goal[1])),
        priority=r.priority,
    )


def to_fleet(fleet: FleetIn) -> planner.Fleet:
    """A planner :class:`~planner.Fleet` from a validated wire model.

    Raises
    ------
    planner.InvalidEnvironment
        An obstacle's ``trajectory`` does not start at its centroid (as :func:`to_environment`).
    """
    return planner.Fleet(
        robots=tuple(to_fleet_robot(r) for r in fleet.robots),
        obstacles=tuple(to_obstacle(o, index=i) for i, o in enumerate(fleet.obstacles)),
        workspace=_workspace(fleet),
    )


def robot_environment(fleet: planner.Fleet, robot_id: str) -> pm.Environment:
    """Robot ``robot_id`` alone among the fleet's obstacles (``KeyError`` for an unknown id)."""
    robot = next((r for r in fleet.robots if r.id == robot_id), None)
    if robot is None:
        raise KeyError(robot_id)
    return fleet.environment(robot)


def fleet_plan_document(
    result: planner.FleetPlan, fleet: planner.Fleet, *, request_id: str | None = None
) -> dict[str, Any]:
    """The response document of a fleet plan (``status: "ok"``), as plain JSON-able values.

    ``lower_bounds`` are the single-robot bounds: each robot's shortest path alone, length / speed
    (its plan's ``lower_bound``), as makespan (their largest) and as sum.
    """
    robots = []
    bounds = []
    for r in fleet.robots:
        plan = result.plans[r.id]
        doc = plan_document(plan)
        robots.append({"id": r.id, **doc})
        if plan.lower_bound is not None:
            bounds.append(float(plan.lower_bound))
    document: dict[str, Any] = {
        "status": "ok",
        "robots": robots,
        "makespan": float(result.makespan),
        "sum_of_arrivals": float(result.sum_of_arrivals),
        "lower_bounds": {
            "makespan": max(bounds, default=0.0),
            "sum_of_arrivals": float(sum(bounds)),
        },
        "order": list(result.order),
        "compute_ms": float(result.compute_ms),
        "stats": {str(k): int(v) for k, v in result.stats.items()},
    }
    if request_id is not None:
        document["request_id"] = request_id
    return document


def fleet_plans_from_document(document: FleetPlanDocument) -> dict[str, pm.Plan]:
    """Each robot's planner :class:`~planner.model.Plan` of a validated fleet plan document, by id."""
    return {r.id: plan_from_document(r) for r in document.robots}


def fleet_error_document(document: dict[str, Any], robot: str | None) -> dict[str, Any]:
    """An error document (:func:`schemas.convert.error_document`) as a fleet's: ``error.robot`` names
    the robot, where there is one (absent otherwise, so that every transport answers the same
    document, HTTP's own validation errors included)."""
    if robot is None:
        return document
    return {**document, "error": {**document["error"], "robot": robot}}
