"""The core stays free of the wire and transport layers (planner <- schemas <- service), and inside
it the families depend one way: the independent verifiers on no planner and no kernel; the static
search on nothing of the timing layer; the movers and velocity tuning on neither planner; the
safe-interval search on the static search, not on the paper's planner; the direction concept on
neither the waiting concept nor the visibility planner's families. Fleets sit on top."""

from __future__ import annotations

import pytest

from tests.layering import imported_modules, imported_packages

PLANNERS = ["planner.shortest", "planner.timing", "planner.paper"]
"""The planner families; planner.fleet is loaded with the package (its values are public) and
loads the planners only when it plans."""


def test_importing_planner_pulls_in_neither_pydantic_fastapi_nor_zenoh() -> None:
    modules = [
        "planner",
        "planner.verify",
        "planner.shortest.visibility",
        "planner.timing.sipp",
        "planner.paper.waiting",
        "planner.fleet.prioritised",
    ]
    forbidden = ["pydantic", "fastapi", "starlette", "zenoh", "schemas", "service", "uvicorn"]
    assert imported_packages(modules, forbidden) == set()


def test_the_verifiers_load_neither_the_kernel_nor_a_planner() -> None:
    """planner.verify shares no code with the planners (its module docstring), nor does the fleet's
    checker built on it: importing them, and so the package, loads no kernel and no planner."""
    verifiers = ["planner.verify", "planner.fleet.verify"]
    assert imported_modules(verifiers, ["planner._kernel", *PLANNERS]) == set()


@pytest.mark.parametrize(
    ("module", "forbidden"),
    [
        ("planner.shortest.visibility", ["planner.timing", "planner.paper"]),
        ("planner.timing.movers", ["planner.shortest", "planner.paper"]),
        ("planner.timing.velocity", ["planner.shortest", "planner.paper"]),
        ("planner.timing.sipp", ["planner.paper"]),
        ("planner.paper.direction", ["planner.paper.waiting", "planner.timing", "planner.shortest"]),
        ("planner.paper.waiting", ["planner.shortest"]),
    ],
)
def test_the_families_depend_one_way(module: str, forbidden: list[str]) -> None:
    assert imported_modules([module], forbidden) == set()
