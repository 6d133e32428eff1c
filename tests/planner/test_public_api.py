"""The public API of :mod:`planner` is what ``__all__`` says, pinned: adding or dropping a name is a
decision, made here on purpose."""

from __future__ import annotations

import importlib
import inspect

import planner

PUBLIC = {
    "ALGORITHMS", "DEFAULT_ENVELOPE", "ENVELOPES", "Prepared", "plan", "prepare", "Alternative", "Budget",
    "BudgetExceeded", "Circle", "Environment", "Fleet", "FleetConflict", "FleetMember", "FleetPlan",
    "FleetRobot", "FleetReport", "GoalBlocked", "InvalidEnvironment", "NoPath", "Obstacle", "Plan",
    "PlannerError", "Point", "Polygon", "Report", "Robot", "SearchCapReached", "Segment", "StartBlocked",
    "Trajectory", "Violation", "Wait", "Workspace", "assert_valid", "check_fleet", "plan_fleet", "polygon",
    "rectangle", "verify", "verify_fleet",
}  # fmt: skip


def test_all_is_the_pinned_public_api_and_every_name_exists() -> None:
    assert set(planner.__all__) == PUBLIC
    assert len(planner.__all__) == len(PUBLIC)  # no name twice
    assert all(hasattr(planner, name) for name in planner.__all__)


def test_verify_is_the_function_the_docstring_promises_even_after_its_module_is_imported() -> None:
    module = importlib.import_module("planner.verify")  # importing the submodule must not shadow it

    assert inspect.isfunction(planner.verify)
    assert planner.verify is module.verify
