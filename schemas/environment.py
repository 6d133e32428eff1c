"""Pydantic v2 models of the environment description, exactly as ``examples/FORMAT.md``.

Structure only: finite numbers, positive sizes (a robot's radius and clearance may be 0), polygon
lengths, unique ids, sane sizes. Topology (self-intersecting polygons, a start inside an envelope)
is the planner's call and comes back as a planner error. The test-only keys of the scenario files
(``name``, ``description``, ``expect``) are accepted and ignored; any other unknown key is an error
naming it.
"""

from __future__ import annotations

import json
from os import PathLike
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    GetCoreSchemaHandler,
    GetJsonSchemaHandler,
    Strict,
    Tag,
    field_validator,
    model_validator,
)
from pydantic.json_schema import JsonSchemaValue
from pydantic_core import CoreSchema, core_schema

__all__ = [
    "Limits",
    "DEFAULT_LIMITS",
    "Coordinate",
    "Text",
    "Vec2",
    "Velocity",
    "WorkspaceIn",
    "RobotIn",
    "RectangleIn",
    "CircleIn",
    "PolygonIn",
    "ShapeIn",
    "VelocityMotionIn",
    "PathMotionIn",
    "TrajectoryMotionIn",
    "MotionIn",
    "ObstacleIn",
    "PlannerOptionsIn",
    "EnvironmentIn",
    "PlanRequest",
    "BatchRequest",
    "UNION_TAGS",
    "load_environment",
    "dump_request",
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


# Bounds as Field constraints rather than a validator function, so that they show in the JSON schema
# (and clients, /docs and the fuzzer see them).
# Strict JSON types on the wire (``Strict()``): a number is a JSON number, never a string ("0.2") or
# a boolean (``true`` would be 1); an integer field takes no fraction. A JSON integer is still a
# valid float. The same holds for HTTP (FastAPI validates the parsed body) and Zenoh (the raw bytes).
Coordinate = Annotated[
    float, Strict(), Field(allow_inf_nan=False, ge=-MAX_ABS_COORDINATE, le=MAX_ABS_COORDINATE)
]
Vec2 = Annotated[tuple[Coordinate, Coordinate], Field(description="[x, y] in metres")]
Velocity = Annotated[tuple[Coordinate, Coordinate], Field(description="[vx, vy] in metres per second")]
Positive = Annotated[float, Strict(), Field(gt=0, allow_inf_nan=False, le=MAX_ABS_COORDINATE)]
NonNegative = Annotated[float, Strict(), Field(ge=0, allow_inf_nan=False, le=MAX_ABS_COORDINATE)]


def _encodable(value: str) -> str:
    """Refuse a lone surrogate (JSON's ``"\\udfff"``): no UTF-8 document could echo the string.

    JSON parsers accept such escapes, Python keeps them in a ``str``, and writing that ``str`` as
    UTF-8 fails — so the request is refused here, with the field named, rather than later.
    """
    try:
        value.encode("utf-8")
    except UnicodeEncodeError as exc:
        raise ValueError(
            f"must be valid Unicode text; a lone surrogate (U+{ord(value[exc.start]):04X}) is not"
        ) from None
    return value


Text = Annotated[str, Strict(), AfterValidator(_encodable)]
"""A JSON string of valid Unicode (no lone surrogate escapes)."""

MIN_SPEED = 1e-6
"""Speeds below a micrometre per second are a unit error; they also overflow arrival times
(distance / speed) to infinity."""
Speed = Annotated[float, Strict(), Field(ge=MIN_SPEED, allow_inf_nan=False, le=MAX_ABS_COORDINATE)]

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
    radius: NonNegative = Field(
        description="disc radius in metres; 0 is a point robot (obstacles already inflated)"
    )
    clearance: NonNegative = Field(0.0, description="extra safe distance in metres")
    speed: Speed = Field(description="travel speed in metres per second")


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
    radius: Positive = Field(description="metres")


class PolygonIn(BaseModel):
    model_config = _strict
    type: Literal["polygon"]
    points: list[Vec2] = Field(
        min_length=3,
        max_length=DEFAULT_LIMITS.max_polygon_points,
        description="a simple polygon's vertices, [x, y] in metres; either orientation, not closed",
    )


ShapeIn = Annotated[RectangleIn | CircleIn | PolygonIn, Field(discriminator="type")]


class VelocityMotionIn(BaseModel):
    """Constant velocity from time 0, stopping at ``until`` (never, without it)."""

    model_config = _strict
    velocity: Velocity
    until: NonNegative | None = Field(None, description="seconds from the start; absent: never stops")


class PathMotionIn(BaseModel):
    """The shape's area centroid travels through each point in turn at ``speed``."""

    model_config = _strict
    path: list[Vec2] = Field(
        min_length=1, max_length=DEFAULT_LIMITS.max_path_points, description="points in metres, in order"
    )
    speed: Speed = Field(description="metres per second")


Time = Annotated[float, Field(ge=0, allow_inf_nan=False, le=MAX_ABS_COORDINATE)]
TimedPoint = Annotated[tuple[Coordinate, Coordinate, Time], Field(description="[x, y, t] in metres, seconds")]


class TrajectoryMotionIn(BaseModel):
    """Timed waypoints of the shape's area centroid: ``t`` strictly increasing from 0, the first point
    where the centroid is at time 0; straight at constant speed between rows, then it stays.

    That the first point is the centroid is geometry, checked when the obstacle is built (a planner
    error naming ``obstacles[i].motion.trajectory[0]``).
    """

    model_config = _strict
    trajectory: list[TimedPoint] = Field(
        min_length=1,
        max_length=DEFAULT_LIMITS.max_path_points,
        description="rows [x, y, t]: metres, metres, seconds from the start",
    )

    @field_validator("trajectory")
    @classmethod
    def _times(cls, rows: list[tuple[float, float, float]]) -> list[tuple[float, float, float]]:
        if rows[0][2] != 0:
            raise ValueError(f"trajectory[0] is at t = {rows[0][2]:g}; a trajectory starts at t = 0")
        for i in range(1, len(rows)):
            if not rows[i][2] > rows[i - 1][2]:
                raise ValueError(
                    f"trajectory[{i}] is at t = {rows[i][2]:g}, not after t = {rows[i - 1][2]:g}: "
                    "times must increase strictly"
                )
        return rows


_MOTION_KEYS = (("trajectory", "trajectory"), ("path", "path"), ("velocity", "velocity"))


def _motion_kind(value: Any) -> str | None:
    """The motion form by its key, so an error names the one form the client meant."""
    if isinstance(value, dict):
        return next((tag for key, tag in _MOTION_KEYS if key in value), None)
    if isinstance(value, TrajectoryMotionIn):
        return "trajectory"
    if isinstance(value, PathMotionIn):
        return "path"
    return "velocity" if isinstance(value, VelocityMotionIn) else None


MotionIn = Annotated[
    Annotated[VelocityMotionIn, Tag("velocity")]
    | Annotated[PathMotionIn, Tag("path")]
    | Annotated[TrajectoryMotionIn, Tag("trajectory")],
    Discriminator(
        _motion_kind,
        custom_error_type="invalid_motion",
        custom_error_message=(
            "motion needs 'velocity' (with optional 'until'), 'path' and 'speed', or 'trajectory'"
        ),
    ),
]

UNION_TAGS: dict[str, frozenset[str]] = {
    "shape": frozenset({"rectangle", "circle", "polygon"}),
    "motion": frozenset({"velocity", "path", "trajectory"}),
}
"""The tagged unions by key, with their tags. Pydantic puts the tag into an error's location
(``obstacles.0.shape.circle.radius``); :func:`schemas.convert.json_path` drops it again."""


class ObstacleIn(BaseModel):
    model_config = _strict
    id: Text = Field(min_length=1, max_length=200)
    shape: ShapeIn
    motion: MotionIn | None = None


class PlannerOptionsIn(BaseModel):
    """How to plan: which algorithm and envelope, and the time budget."""

    model_config = _strict
    algorithm: Literal["visibility", "direction"] = "visibility"
    envelope: Literal["exact", "box"] | None = None
    time_budget_ms: Annotated[int, Strict()] = Field(
        1000, ge=1, le=60_000, description="planning time allowed, milliseconds (the server may cap it)"
    )


class EnvironmentIn(BaseModel):
    """One environment description, as a scenario file holds it."""

    model_config = _strict
    workspace: WorkspaceIn | None = None
    robot: RobotIn
    start: Vec2
    goal: Vec2
    obstacles: list[ObstacleIn] = Field(default_factory=list, max_length=DEFAULT_LIMITS.max_obstacles)
    # Test-only keys of the scenario files: accepted, ignored.
    name: Text | None = Field(None, max_length=1000)
    description: Text | None = Field(None, max_length=10_000)
    expect: dict[str, Any] | None = None

    # A field validator rather than a model validator, so the error's location is ``obstacles``.
    @field_validator("obstacles")
    @classmethod
    def _unique_ids(cls, obstacles: list[ObstacleIn]) -> list[ObstacleIn]:
        seen: set[str] = set()
        for i, o in enumerate(obstacles):
            if o.id in seen:
                raise ValueError(f"obstacles[{i}].id {o.id!r} is not unique")
            seen.add(o.id)
        return obstacles


class PlanRequest(EnvironmentIn):
    """``POST /v1/plan`` body: an environment plus optional planner options and request id."""

    planner: PlannerOptionsIn = Field(default_factory=PlannerOptionsIn)
    request_id: Text | None = Field(None, max_length=200)


MAX_BATCH = 1_000
"""Hard cap on the items of one batch (the service may configure fewer)."""


class _DocumentedAs:
    """Annotation: the value stays any JSON value, while its JSON schema is ``model``'s.

    Batch items are validated later, one by one, which is what lets one bad item fail alone; the
    schema still says what each item should be.
    """

    def __init__(self, model: type[BaseModel]) -> None:
        self.model = model

    def __get_pydantic_core_schema__(self, source: Any, handler: GetCoreSchemaHandler) -> CoreSchema:
        return core_schema.any_schema()

    def __get_pydantic_json_schema__(
        self, schema: CoreSchema, handler: GetJsonSchemaHandler
    ) -> JsonSchemaValue:
        return handler(self.model.__pydantic_core_schema__)


class BatchRequest(BaseModel):
    """``POST /v1/plan/batch`` body: many plan requests, each planned independently, in order."""

    model_config = _strict
    requests: list[Annotated[Any, _DocumentedAs(PlanRequest)]] = Field(min_length=1, max_length=MAX_BATCH)


def load_environment(path: str | PathLike[str]) -> PlanRequest:
    """Read a scenario file (``examples/*.json``, the format of ``examples/FORMAT.md``) as the
    request it is: the body of ``POST /v1/plan``, validated.

    For the in-process planner, convert it: ``planner.plan(schemas.convert.to_environment(req))``;
    over HTTP or Zenoh, pass it to a client as it is.

    Raises
    ------
    OSError
        The file cannot be read.
    pydantic.ValidationError
        The file is not JSON (``json_invalid``) or breaks the format's rules, each error located.
    """
    return PlanRequest.model_validate_json(Path(path).read_bytes())


def dump_request(request: PlanRequest) -> dict[str, Any]:
    """``request`` as the JSON object of a request body (absent optional keys stay absent)."""
    return dict(json.loads(request.model_dump_json(exclude_none=True)))
