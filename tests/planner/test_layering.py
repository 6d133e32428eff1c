"""The core stays free of the wire and transport layers: planner <- schemas <- service."""

from __future__ import annotations

from tests.layering import imported_packages


def test_importing_planner_pulls_in_neither_pydantic_fastapi_nor_zenoh() -> None:
    modules = [
        "planner",
        "planner.verify",
        "planner.shortest.visibility",
        "planner.paper.waiting",
        "planner.timing.sipp",
    ]
    forbidden = ["pydantic", "fastapi", "starlette", "zenoh", "schemas", "service", "uvicorn"]
    assert imported_packages(modules, forbidden) == set()
