"""Pydantic v2 models of the environment description, exactly as ``examples/FORMAT.md``.

Structure only: finite numbers, positive sizes, polygon lengths, unique ids, sane sizes. Topology
(self-intersecting polygons, a start inside an envelope) is the planner's call and comes back as a
planner error. The test-only keys of the scenario files (``name``, ``description``, ``expect``) are
accepted and ignored; any other unknown key is an error naming it.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Field,
    model_validator,
)

__all__ = [
    "Limits",
    "DEFAULT_LIMITS",
    "Coordinate",
    "Vec2",
    "WorkspaceIn",
    "RobotIn",
    "RectangleIn",
    "CircleIn",
    "PolygonIn",
    "ShapeIn",
    "VelocityMotionIn",
    "PathMotionIn",
    "ObstacleIn",
    "PlannerOptionsIn",
    "EnvironmentIn",
    "PlanRequest",
]

MAX_ABS_COORDINATE = 1e9
"""Coordinates beyond a million kilometres are certainly a unit error; they also ruin float64
precision at the 1e-6 m touching tolerance."""


class Limits:
    """Size limits of one environment (the service may configure smaller ones)."""

    max_obstacles = 20_000
    max_polygon_points = 10_000
    max_path_points = 1_000


DEFAULT_LIMITS = Limits()


def _finite(v: float) -> float:
    if not (-MAX_ABS_COORDINATE <= v <= MAX_ABS_COORDINATE):
        raise ValueError(f"must be a finite number of magnitude <= {MAX_ABS_COORDINATE:g}")
    return v


Coordinate = Annotated[float, Field(allow_inf_nan=False), AfterValidator(_finite)]
Vec2 = Annotated[tuple[Coordinate, Coordinate], Field(description="[x, y] in metres")]
Positive = Annotated[float, Field(gt=0, allow_inf_nan=False, le=MAX_ABS_COORDINATE)]
NonNegative = Annotated[float, Field(ge=0, allow_inf_nan=False, le=MAX_ABS_COORDINATE)]

_strict = ConfigDict(extra="forbid", frozen=True)


class WorkspaceIn(BaseModel):
    """Axis-aligned box bounding the robot's centre."""

    model_config = _strict
    min: Vec2
    max: Vec2

    @model_validator(mode="after")
    def _ordered(self) -> WorkspaceIn:
        if not (self.min[0] < self.max[0] and self.min[1] < self.max[1]):
            raise ValueError("workspace min must be below max on both axes")
        return self


class RobotIn(BaseModel):
    """A disc robot."""

    model_config = _strict
    radius: Positive = Field(description="disc radius, m")
    clearance: NonNegative = Field(0.0, description="extra safe distance, m")
    speed: Positive = Field(description="travel speed, m/s")


class RectangleIn(BaseModel):
    model_config = _strict
    type: Literal["rectangle"]
    min: Vec2
    max: Vec2

    @model_validator(mode="after")
    def _ordered(self) -> RectangleIn:
        if not (self.min[0] < self.max[0] and self.min[1] < self.max[1]):
            raise ValueError("rectangle min must be below max on both axes")
        return self


class CircleIn(BaseModel):
    model_config = _strict
    type: Literal["circle"]
    center: Vec2
    radius: Positive


class PolygonIn(BaseModel):
    model_config = _strict
    type: Literal["polygon"]
    points: list[Vec2] = Field(
        min_length=3,
        max_length=DEFAULT_LIMITS.max_polygon_points,
        description="a simple polygon, either orientation, not closed",
    )


ShapeIn = Annotated[RectangleIn | CircleIn | PolygonIn, Field(discriminator="type")]


class VelocityMotionIn(BaseModel):
    """Constant velocity from time 0, stopping at ``until`` (never, without it)."""

    model_config = _strict
    velocity: Vec2
    until: NonNegative | None = None


class PathMotionIn(BaseModel):
    """The shape's area centroid travels through each point in turn at ``speed``."""

    model_config = _strict
    path: list[Vec2] = Field(min_length=1, max_length=DEFAULT_LIMITS.max_path_points)
    speed: Positive


class ObstacleIn(BaseModel):
    model_config = _strict
    id: str = Field(min_length=1, max_length=200)
    shape: ShapeIn
    motion: VelocityMotionIn | PathMotionIn | None = None


class PlannerOptionsIn(BaseModel):
    """How to plan: which algorithm and envelope, and the time budget."""

    model_config = _strict
    algorithm: Literal["visibility", "direction"] = "visibility"
    envelope: Literal["exact", "box"] | None = None
    time_budget_ms: int = Field(1000, ge=1, le=60_000)


class EnvironmentIn(BaseModel):
    """One environment description, as a scenario file holds it."""

    model_config = _strict
    workspace: WorkspaceIn | None = None
    robot: RobotIn
    start: Vec2
    goal: Vec2
    obstacles: list[ObstacleIn] = Field(default_factory=list, max_length=DEFAULT_LIMITS.max_obstacles)
    # Test-only keys of the scenario files: accepted, ignored.
    name: str | None = Field(None, max_length=1000)
    description: str | None = Field(None, max_length=10_000)
    expect: dict[str, Any] | None = None

    @model_validator(mode="after")
    def _unique_ids(self) -> EnvironmentIn:
        seen: set[str] = set()
        for i, o in enumerate(self.obstacles):
            if o.id in seen:
                raise ValueError(f"obstacles[{i}].id {o.id!r} is not unique")
            seen.add(o.id)
        return self


class PlanRequest(EnvironmentIn):
    """``POST /v1/plan`` body: an environment plus optional planner options and request id."""

    planner: PlannerOptionsIn = Field(default_factory=PlannerOptionsIn)
    request_id: str | None = Field(None, max_length=200)
