"""The project's own copy of the scenario files, loaded for tests (a fresh clone has no ../shared)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from planner.fleet.prioritised import Fleet
from planner.model import Environment
from schemas.convert import to_environment
from schemas.environment import EnvironmentIn
from schemas.fleet import FleetIn
from schemas.fleet_convert import to_fleet

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def _is_fleet(path: Path) -> bool:
    return "robots" in json.loads(path.read_text())


ALL_FILES = sorted(EXAMPLES.glob("*.json"))
SCENARIO_FILES = [p for p in ALL_FILES if not _is_fleet(p)]
"""The single-robot scenarios (an environment each)."""
SCENARIO_NAMES = [p.stem for p in SCENARIO_FILES]
FLEET_FILES = [p for p in ALL_FILES if _is_fleet(p)]
"""The fleet scenarios (``FORMAT.md``, "Fleets")."""
FLEET_NAMES = [p.stem for p in FLEET_FILES]


def load_document(name: str) -> dict[str, Any]:
    """The raw JSON document of scenario ``name``."""
    return json.loads((EXAMPLES / f"{name}.json").read_text())


def load_environment(name: str) -> Environment:
    """Scenario ``name`` as a planner environment."""
    return to_environment(EnvironmentIn.model_validate(load_document(name)))


def load_fleet(name: str) -> Fleet:
    """Fleet scenario ``name`` as a planner fleet."""
    return to_fleet(FleetIn.model_validate(load_document(name)))
