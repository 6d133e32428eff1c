"""Pydantic v2 models of fleets: the request (``examples/FORMAT.md``, "Fleets") and its documents.

A fleet document has ``workspace`` and ``obstacles`` as an environment and, instead of ``robot``,
``start`` and ``goal``, a list ``robots``: each an ``id``, a ``robot``, a ``start``, a ``goal`` and
an optional integer ``priority`` (lower plans first). Structure only, as in
:mod:`schemas.environment`: at least one robot, unique robot ids, robot ids distinct from obstacle
ids (one namespace). Whether robots' starts or goals overlap is geometry: the planner's call
(``start_blocked`` / ``goal_blocked`` naming both robots).

The answer is one fleet plan document — each robot's plan document with its ``id``, the makespan
and the sum of arrival times — or an error document whose ``error.robot`` names the robot at fault.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, Strict, ValidationInfo, field_validator

from .environment import (
    DEFAULT_LIMITS,
    ObstacleIn,
    PlannerOptionsIn,
    RobotIn,
    Text,
    Vec2,
    WorkspaceIn,
)
from .plan import ErrorDocument, PlanDocument

__all__ = [
    "MAX_ROBOTS",
    "FleetRobotIn",
    "FleetIn",
    "FleetRequest",
    "FleetRobotPlanOut",
    "FleetPlanDocument",
    "FleetErrorDocument",
    "FleetResponse",
    "is_fleet_document",
]

MAX_ROBOTS = 1_000
"""Hard cap on the robots of one fleet (prioritised planning is one plan per robot)."""

_strict = ConfigDict(extra="forbid", frozen=True)


class FleetRobotIn(BaseModel):
    """One robot of a fleet."""

    model_config = _strict
    id: Text = Field(min_length=1, max_length=200)
    robot: RobotIn
    start: Vec2
    goal: Vec2
    priority: Annotated[int, Strict()] | None = Field(
        None,
        ge=-1_000_000,
        le=1_000_000,
        description="no unit, a rank: lower plans first; without one, after all with one",
    )


class FleetIn(BaseModel):
    """A fleet: robots sharing one workspace and its obstacles, as a scenario file holds it."""

    model_config = _strict
    workspace: WorkspaceIn | None = None
    obstacles: list[ObstacleIn] = Field(default_factory=list, max_length=DEFAULT_LIMITS.max_obstacles)
    robots: list[FleetRobotIn] = Field(min_length=1, max_length=MAX_ROBOTS)
    # Test-only keys of the scenario files: accepted, ignored.
    name: Text | None = Field(None, max_length=1000)
    description: Text | None = Field(None, max_length=10_000)
    expect: dict[str, Any] | None = None

    @field_validator("obstacles")
    @classmethod
    def _unique_obstacle_ids(cls, obstacles: list[ObstacleIn]) -> list[ObstacleIn]:
        seen: set[str] = set()
        for i, o in enumerate(obstacles):
            if o.id in seen:
                raise ValueError(f"obstacles[{i}].id {o.id!r} is not unique")
            seen.add(o.id)
        return obstacles

    # After ``obstacles`` (fields validate in order), so their ids are known here.
    @field_validator("robots")
    @classmethod
    def _unique_robot_ids(cls, robots: list[FleetRobotIn], info: ValidationInfo) -> list[FleetRobotIn]:
        taken = {o.id for o in info.data.get("obstacles", [])}
        seen: set[str] = set()
        for i, r in enumerate(robots):
            if r.id in seen:
                raise ValueError(f"robots[{i}].id {r.id!r} is not unique")
            if r.id in taken:
                raise ValueError(
                    f"robots[{i}].id {r.id!r} is also an obstacle's id; robot and obstacle ids share "
                    "one namespace"
                )
            seen.add(r.id)
        return robots


class FleetRequest(FleetIn):
    """``POST /v1/fleet/plan`` body: a fleet plus optional planner options and request id.

    ``planner.time_budget_ms`` is the whole fleet's budget; without one, the server's default per
    robot, at most its maximum.
    """

    planner: PlannerOptionsIn = Field(default_factory=PlannerOptionsIn)
    request_id: Text | None = Field(None, max_length=200)


def is_fleet_document(obj: Any) -> bool:
    """Whether a parsed JSON value is meant as a fleet: an object with ``robots`` and no ``robot``."""
    return isinstance(obj, dict) and "robots" in obj and "robot" not in obj


_out = ConfigDict(extra="forbid", frozen=True)


class FleetRobotPlanOut(PlanDocument):
    """One robot's plan in a fleet: the single-robot plan document and the robot's ``id``."""

    id: str


class FleetPlanDocument(BaseModel):
    """A plan for every robot, together conflict-free: ``status`` is ``"ok"``."""

    model_config = _out
    status: Literal["ok"]
    robots: list[FleetRobotPlanOut] = Field(description="in the request's order of robots")
    makespan: float = Field(description="the last arrival, seconds")
    sum_of_arrivals: float = Field(description="the sum of the robots' arrival times, seconds")
    lower_bounds: dict[str, float] = Field(
        description="seconds: ``makespan`` and ``sum_of_arrivals`` of each robot's shortest path "
        "alone (length / speed); no fleet plan is faster"
    )
    order: list[str] = Field(description="the priority order the robots were planned in")
    compute_ms: float = Field(description="planning wall time of the whole fleet, milliseconds")
    stats: dict[str, int] = Field(
        description="search statistics, each a count: priority orders tried, refuges used, "
        "single-robot planner calls, ..."
    )
    request_id: str | None = Field(None, description="echoed from the request")


FleetErrorDocument = ErrorDocument
"""A fleet's error is the one error document (:class:`schemas.plan.ErrorDocument`), whose
``error.robot`` names the robot the error is about; ``status`` is ``"no_path"`` for a valid fleet
without a plan found."""


FleetResponse = Annotated[FleetPlanDocument | FleetErrorDocument, Field(discriminator="status")]
"""The document of one fleet request: a fleet plan, ``no_path``, or an error."""
