"""The fleet wire models: every shared fleet scenario is a valid fleet; structure errors name the
field; a fleet and a single-robot environment are told apart by their keys."""

from __future__ import annotations

import pytest
from pydantic import ValidationError

from schemas.convert import json_path
from schemas.fleet import FleetIn, FleetRequest, is_fleet_document
from schemas.fleet_convert import to_fleet
from tests.scenarios import FLEET_NAMES, SCENARIO_NAMES, load_document


@pytest.mark.parametrize("name", FLEET_NAMES)
def test_every_fleet_scenario_is_a_valid_fleet(name: str) -> None:
    document = load_document(name)
    assert is_fleet_document(document)
    fleet = to_fleet(FleetIn.model_validate(document))
    assert [r.id for r in fleet.robots] == [r["id"] for r in document["robots"]]
    assert len(fleet.obstacles) == len(document["obstacles"])


def test_single_robot_scenarios_are_not_fleets() -> None:
    assert not any(is_fleet_document(load_document(n)) for n in SCENARIO_NAMES)


def _first_error(document: dict[str, object]) -> tuple[str | None, str]:
    with pytest.raises(ValidationError) as err:
        FleetRequest.model_validate(document)
    first = err.value.errors()[0]
    return json_path(first["loc"]), first["msg"]


SWAP = load_document("fleet-swap")
EAST, WEST = SWAP["robots"]


@pytest.mark.parametrize(
    ("change", "field", "words"),
    [
        ({"robots": []}, "robots", "at least 1"),
        ({"robots": [EAST, EAST]}, "robots", "robots[1].id 'east' is not unique"),
        ({"robots": [EAST, {**WEST, "id": "south"}]}, "robots", "share one namespace"),
        ({"robots": [EAST, {**WEST, "priority": "1"}]}, "robots[1].priority", "integer"),
        ({"robots": [EAST, {**WEST, "robot": {"radius": -1, "speed": 1}}]}, "robots[1].robot.radius", "0"),
        ({"robots": [EAST, {**WEST, "colour": "red"}]}, "robots[1].colour", "not permitted"),
        ({"robot": EAST["robot"]}, "robot", "not permitted"),
    ],
    ids=["empty", "duplicate", "namespace", "priority", "radius", "unknown-key", "robot-key"],
)
def test_structure_errors_name_the_field(change: dict[str, object], field: str, words: str) -> None:
    where, message = _first_error({**SWAP, **change})
    assert where == field and words in message
