"""The request models: scenario files validate as they are; each malformed field is named by path."""

from __future__ import annotations

import copy
import typing
from collections.abc import Callable
from typing import Any

import pytest
from pydantic import ValidationError

from schemas.convert import json_path
from schemas.environment import (
    UNION_TAGS,
    BatchRequest,
    CircleIn,
    EnvironmentIn,
    PathMotionIn,
    PlanRequest,
    PolygonIn,
    RectangleIn,
)
from tests.scenarios import SCENARIO_NAMES, load_document

Mutation = Callable[[dict[str, Any]], None]


@pytest.mark.parametrize("name", SCENARIO_NAMES)
def test_every_scenario_file_is_a_valid_request_as_it_is(name: str) -> None:
    document = load_document(name)
    EnvironmentIn.model_validate(document)
    PlanRequest.model_validate(document)


@pytest.mark.parametrize(
    ("loc", "path"),
    [
        ((), None),
        (("start",), "start"),
        (("start", 0), "start[0]"),
        (("obstacles", 2, "shape", "circle", "radius"), "obstacles[2].shape.radius"),
        (("obstacles", 0, "shape", "polygon", "points", 7, 1), "obstacles[0].shape.points[7][1]"),
        (("obstacles", 1, "shape"), "obstacles[1].shape"),
        (("obstacles", 3, "motion", "path", "path", 0), "obstacles[3].motion.path[0]"),
        (("obstacles", 3, "motion", "velocity", "velocity"), "obstacles[3].motion.velocity"),
        (("planner", "time_budget_ms"), "planner.time_budget_ms"),
    ],
)
def test_json_path_writes_the_path_the_client_wrote(loc: tuple[int | str, ...], path: str | None) -> None:
    assert json_path(loc) == path


def test_union_tags_are_the_models_tags() -> None:
    shape_tags = {
        typing.get_args(m.model_fields["type"].annotation)[0] for m in (RectangleIn, CircleIn, PolygonIn)
    }
    assert UNION_TAGS["shape"] == shape_tags
    assert UNION_TAGS["motion"] == {"velocity", "path"}


def _set(*path: str | int, value: Any) -> Mutation:
    def mutate(doc: dict[str, Any]) -> None:
        target: Any = doc
        for key in path[:-1]:
            target = target[key]
        target[path[-1]] = value

    return mutate


BASE: dict[str, Any] = {
    "robot": {"radius": 0.2, "clearance": 0.1, "speed": 0.5},
    "start": [0, 0],
    "goal": [5, 5],
    "workspace": {"min": [-1, -1], "max": [6, 6]},
    "obstacles": [
        {"id": "box", "shape": {"type": "rectangle", "min": [2, 0], "max": [3, 1]}},
        {"id": "disc", "shape": {"type": "circle", "center": [1, 4], "radius": 0.5}},
        {"id": "tri", "shape": {"type": "polygon", "points": [[4, 1], [5, 1], [4.5, 2]]}},
        {
            "id": "cart",
            "shape": {"type": "circle", "center": [3, 3], "radius": 0.3},
            "motion": {"path": [[3, 5]], "speed": 0.2},
        },
        {
            "id": "agv",
            "shape": {"type": "circle", "center": [5, 3], "radius": 0.3},
            "motion": {"velocity": [-0.1, 0], "until": 10},
        },
    ],
}


@pytest.mark.parametrize(
    ("mutation", "field"),
    [
        (_set("obstacles", 1, "shape", "radius", value=-1), "obstacles[1].shape.radius"),
        (_set("obstacles", 1, "shape", "radius", value=float("nan")), "obstacles[1].shape.radius"),
        (_set("obstacles", 0, "shape", "type", value="blob"), "obstacles[0].shape"),
        (_set("obstacles", 2, "shape", "points", value=[[0, 0], [1, 1]]), "obstacles[2].shape.points"),
        (_set("obstacles", 2, "shape", "points", 1, value=[1]), "obstacles[2].shape.points[1][1]"),
        (_set("obstacles", 3, "motion", "speed", value=0), "obstacles[3].motion.speed"),
        (_set("obstacles", 4, "motion", "velocity", value=[1]), "obstacles[4].motion.velocity[1]"),
        (_set("obstacles", 4, "motion", value={"spin": 1}), "obstacles[4].motion"),
        (_set("obstacles", 0, "id", value=""), "obstacles[0].id"),
        (_set("obstacles", 1, "id", value="box"), "obstacles"),
        (_set("robot", "speed", value=0), "robot.speed"),
        (_set("robot", "speed", value=5e-324), "robot.speed"),  # found by the fuzzer: overflowed times
        (_set("robot", "clearance", value=-0.1), "robot.clearance"),
        (_set("start", value=[float("inf"), 0]), "start[0]"),
        (_set("start", value=[10**400, 0]), "start[0]"),
        (_set("goal", value=[1e300, 0]), "goal[0]"),
        (_set("workspace", value={"min": [5, 5], "max": [1, 1]}), "workspace"),
        (_set("bogus", value=1), "bogus"),
        (_set("planner", value={"algorithm": "astar"}), "planner.algorithm"),
        (_set("planner", value={"time_budget_ms": 0}), "planner.time_budget_ms"),
    ],
)
def test_each_malformed_field_is_named_by_its_json_path(mutation: Mutation, field: str) -> None:
    doc = copy.deepcopy(BASE)
    PlanRequest.model_validate(doc)
    mutation(doc)
    with pytest.raises(ValidationError) as caught:
        PlanRequest.model_validate(doc)
    assert json_path(caught.value.errors()[0]["loc"]) == field


def test_motion_form_is_chosen_by_its_key() -> None:
    request = PlanRequest.model_validate(BASE)
    assert isinstance(request.obstacles[3].motion, PathMotionIn)
    assert request.obstacles[4].motion is not None and not isinstance(
        request.obstacles[4].motion, PathMotionIn
    )


def test_batch_items_stay_raw_and_are_documented_as_plan_requests() -> None:
    batch = BatchRequest.model_validate({"requests": [BASE, 42, {"robot": None}]})
    assert batch.requests[1] == 42
    schema = BatchRequest.model_json_schema()
    assert schema["properties"]["requests"]["items"] == {"$ref": "#/$defs/PlanRequest"}
    assert set(schema["$defs"]["PlanRequest"]["required"]) == {"robot", "start", "goal"}
    with pytest.raises(ValidationError):
        BatchRequest.model_validate({"requests": []})
