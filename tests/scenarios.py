"""The project's own copy of the scenario files, loaded for tests (a fresh clone has no ../shared)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from planner.model import Environment
from schemas.convert import to_environment
from schemas.environment import EnvironmentIn

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
SCENARIO_FILES = sorted(EXAMPLES.glob("*.json"))
SCENARIO_NAMES = [p.stem for p in SCENARIO_FILES]


def load_document(name: str) -> dict[str, Any]:
    """The raw JSON document of scenario ``name``."""
    return json.loads((EXAMPLES / f"{name}.json").read_text())


def load_environment(name: str) -> Environment:
    """Scenario ``name`` as a planner environment."""
    return to_environment(EnvironmentIn.model_validate(load_document(name)))
