"""Pydantic v2 models of the response documents: a plan, an error, a batch, health and readiness.

They are the wire contract, the same on HTTP and Zenoh, and what OpenAPI documents. The service
builds the documents as plain values in :mod:`schemas.convert` and serialises them once; these
models are not instantiated per request (a response would otherwise be validated twice). The test
suite validates every document it sees against them, and the fuzzer checks every response against
the OpenAPI schema generated from them, so the documents and the models cannot drift apart.

``extra="forbid"`` puts ``additionalProperties: false`` into the schema: clients may rely on it.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field
from pydantic.config import JsonDict

__all__ = [
    "PLAN_EXAMPLE",
    "ERROR_EXAMPLE",
    "ErrorCode",
    "WaypointOut",
    "SegmentOut",
    "WaitOut",
    "AlternativeOut",
    "PlanDocument",
    "FieldError",
    "ErrorBody",
    "ErrorDocument",
    "PlanResponse",
    "BatchDocument",
    "HealthDocument",
    "ReadyDocument",
]

_out = ConfigDict(extra="forbid", frozen=True)

XY = Annotated[tuple[float, float], Field(description="[x, y] in metres")]

ErrorCode = Literal[
    "invalid",
    "start_blocked",
    "goal_blocked",
    "no_path",
    "timeout",
    "too_large",
    "unauthorized",
    "overloaded",
    "unsupported_media_type",
    "request_timeout",
    "not_found",
    "method_not_allowed",
    "internal",
]
"""Every ``error.code`` a client can see; ``service.errors`` says which status goes with which."""


class WaypointOut(BaseModel):
    """Where the robot is at time ``t``; between waypoints it moves straight at robot speed or waits."""

    model_config = _out
    x: float = Field(description="metres")
    y: float = Field(description="metres")
    t: float = Field(description="seconds from the start")


class SegmentOut(BaseModel):
    """One straight move at robot speed."""

    model_config = _out
    start: XY
    end: XY
    t_start: float = Field(description="seconds from the start")
    t_end: float = Field(description="seconds from the start")
    length: float = Field(description="metres")


class WaitOut(BaseModel):
    """The robot stands still at ``position`` for ``duration`` seconds from ``t_start``."""

    model_config = _out
    position: XY
    t_start: float = Field(description="seconds from the start")
    duration: float = Field(description="seconds")
    obstacle: str | None = Field(description="the moving obstacle waited for, where one is to blame")


class AlternativeOut(BaseModel):
    """An alternative path the planner considered (the paper's "alternate valid paths")."""

    model_config = _out
    points: list[XY] = Field(description="[x, y] points in metres")
    length: float = Field(description="metres")


PLAN_EXAMPLE: JsonDict = {
    "status": "ok",
    "algorithm": "visibility",
    "envelope": "exact",
    "waypoints": [{"x": 0.0, "y": 0.0, "t": 0.0}, {"x": 3.0, "y": 4.0, "t": 10.0}],
    "segments": [{"start": [0.0, 0.0], "end": [3.0, 4.0], "t_start": 0.0, "t_end": 10.0, "length": 5.0}],
    "waits": [],
    "length": 5.0,
    "duration": 10.0,
    "lower_bound": 10.0,
    "compute_ms": 0.41,
    "alternatives": [],
    "stats": {"expansions": 1, "visibility_checks": 1},
    "request_id": "r-17",
}
"""A plan of an empty scene (robot speed 0.5 m/s): the example OpenAPI shows for a plan."""

ERROR_EXAMPLE: JsonDict = {
    "status": "error",
    "error": {
        "code": "start_blocked",
        "message": "start is 0.1 m from obstacle 'crate', closer than radius + clearance = 0.3 m",
        "obstacle": "crate",
        "field": "start",
    },
    "request_id": "r-17",
}
"""An error document: the example OpenAPI shows for an error."""


class PlanDocument(BaseModel):
    """A plan: ``status`` is ``"ok"``."""

    model_config = ConfigDict(extra="forbid", frozen=True, json_schema_extra={"examples": [PLAN_EXAMPLE]})
    status: Literal["ok"]
    algorithm: Literal["visibility", "direction"]
    envelope: Literal["exact", "box"]
    waypoints: list[WaypointOut]
    segments: list[SegmentOut]
    waits: list[WaitOut]
    length: float = Field(description="path length, metres")
    duration: float = Field(description="arrival time at the goal, seconds")
    lower_bound: float | None = Field(description="shortest static length / speed, seconds, where known")
    compute_ms: float = Field(description="planning wall time, milliseconds")
    alternatives: list[AlternativeOut]
    stats: dict[str, int] = Field(
        description=(
            "search statistics (expansions, visibility checks, ...). Among moving obstacles, "
            "`proven_earliest` is 1 when `duration` is the earliest arrival over the timing search's "
            "graph and 0 when the budget stopped the search with velocity tuning's plan in hand "
            "(`sipp_timed_out` 1): a valid plan, not proven earliest, never earlier than `lower_bound`"
        )
    )
    request_id: str | None = Field(None, description="echoed from the request")


class FieldError(BaseModel):
    """One problem of an invalid request body."""

    model_config = _out
    field: str | None = Field(description="JSON path of the offending field, where there is one")
    message: str


class ErrorBody(BaseModel):
    """What went wrong, for machines (``code``, ``obstacle``, ``field``, ``robot``) and people
    (``message``)."""

    model_config = _out
    code: ErrorCode
    message: str
    obstacle: str | None = Field(description="the obstacle at fault, where there is one")
    field: str | None = Field(
        description="JSON path of the offending field (``obstacles[2].shape.radius``), where there is one"
    )
    errors: list[FieldError] | None = Field(
        None,
        description="every problem of an invalid body, when it has more than one (the first is "
        "``message`` and ``field``); absent otherwise",
    )
    robot: str | None = Field(
        None,
        description="a fleet's error (``POST /v1/fleet/plan``): the robot it is about, where there is "
        "one (``obstacle`` names the other robot when two overlap); absent otherwise",
    )


class ErrorDocument(BaseModel):
    """An error; ``status`` is ``"no_path"`` for a valid environment without a plan, else ``"error"``."""

    model_config = ConfigDict(extra="forbid", frozen=True, json_schema_extra={"examples": [ERROR_EXAMPLE]})
    status: Literal["error", "no_path"]
    error: ErrorBody
    request_id: str | None = Field(None, description="echoed from the request, where it could be read")


PlanResponse = Annotated[PlanDocument | ErrorDocument, Field(discriminator="status")]
"""The document of one planning request: a plan, ``no_path``, or an error."""


class BatchDocument(BaseModel):
    """The results of a batch, in request order; each is what ``POST /v1/plan`` would have said."""

    model_config = _out
    status: Literal["ok"]
    results: list[PlanResponse]


class HealthDocument(BaseModel):
    """The process is alive and serving."""

    model_config = _out
    status: Literal["ok"]


class ReadyDocument(BaseModel):
    """Whether the service can plan; ``checks`` says ``"ok"`` or what is missing, per component."""

    model_config = _out
    status: Literal["ready", "not_ready"]
    checks: dict[str, str]
