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
    assert UNION_TAGS["motion"] == {"velocity", "path", "trajectory"}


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


def _with_trajectory(rows: Any) -> dict[str, Any]:
    doc = copy.deepcopy(BASE)
    doc["obstacles"][3]["motion"] = {"trajectory": rows}
    return doc


@pytest.mark.parametrize(
    ("rows", "field"),
    [
        ([], "obstacles[3].motion.trajectory"),
        ([[3, 3, 1], [3, 5, 2]], "obstacles[3].motion.trajectory"),  # does not start at t = 0
        ([[3, 3, 0], [3, 5, 2], [3, 4, 2]], "obstacles[3].motion.trajectory"),  # t not increasing
        ([[3, 3, 0], [3, 5, -1]], "obstacles[3].motion.trajectory[1][2]"),
        ([[3, 3, 0], [3, 5]], "obstacles[3].motion.trajectory[1][2]"),  # the missing time
        ([[3, 3, 0], [3, float("nan"), 1]], "obstacles[3].motion.trajectory[1][1]"),
    ],
)
def test_a_malformed_trajectory_is_named_by_its_json_path(rows: Any, field: str) -> None:
    with pytest.raises(ValidationError) as caught:
        PlanRequest.model_validate(_with_trajectory(rows))
    assert json_path(caught.value.errors()[0]["loc"]) == field


def test_a_trajectory_not_starting_at_the_centroid_is_a_planner_error_naming_its_first_row() -> None:
    import planner
    from schemas.convert import to_environment

    request = PlanRequest.model_validate(_with_trajectory([[3.5, 3, 0], [3, 5, 2]]))
    with pytest.raises(planner.InvalidEnvironment) as caught:
        to_environment(request)
    assert caught.value.field == "obstacles[3].motion.trajectory[0]"
    assert caught.value.obstacle_id == "cart"


def test_trajectory_motion_round_trips_through_the_wire() -> None:
    import numpy as np

    from schemas.convert import motion_document, to_environment
    from schemas.environment import TrajectoryMotionIn

    rows = [[3, 3, 0], [3, 5, 2], [3, 5, 4], [4, 5, 5]]
    request = PlanRequest.model_validate(_with_trajectory(rows))
    assert isinstance(request.obstacles[3].motion, TrajectoryMotionIn)
    env = to_environment(request)
    cart = env.obstacles[3]
    assert cart.trajectory is not None
    assert np.allclose(cart.trajectory.offset_at(1.0), [0, 1])
    assert np.allclose(cart.trajectory.offset_at(3.0), [0, 2])  # standing still
    assert np.allclose(cart.trajectory.offset_at(99.0), [1, 2])  # stays at the last point
    assert motion_document(cart) == {"trajectory": [[float(v) for v in r] for r in rows]}
    again = PlanRequest.model_validate(
        {**request.model_dump(), "obstacles": [request.obstacles[3].model_dump()]}
    )
    assert again.obstacles[0] == request.obstacles[3]
    assert motion_document(env.obstacles[4]) == {
        "trajectory": [[5.0, 3.0, 0.0], [4.0, 3.0, 10.0]]
    }  # a stopping velocity is a two-row trajectory
    assert motion_document(env.obstacles[0]) is None


def test_a_plans_waypoints_go_back_on_the_wire_as_a_trajectory_motion() -> None:
    import planner
    from planner.verify import assert_valid
    from schemas.convert import plan_trajectory, to_environment

    one = {"robot": {"radius": 0.3, "speed": 1}, "start": [5, 0], "goal": [5, 10]}
    first = planner.plan(to_environment(PlanRequest.model_validate(one)))
    other = {
        "robot": {"radius": 0.3, "clearance": 0.1, "speed": 1},
        "start": [0, 5],
        "goal": [10, 5],
        "obstacles": [
            {
                "id": "r1",
                "shape": {"type": "circle", "center": [5, 0], "radius": 0.3},
                "motion": plan_trajectory(first),
            }
        ],
    }
    env = to_environment(PlanRequest.model_validate(other))
    assert_valid(env, planner.plan(env))
