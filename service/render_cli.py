"""The pictures' part of the ``detour`` command: ``detour render`` and ``detour plan --svg``.

Kept apart from :mod:`service.cli` so that the command's wiring stays one line each:

``add_cli(commands)``
    adds ``detour render SCENARIO.json PLAN.json [-o OUT.svg]``: the picture of a saved plan (or
    of an error document: the scene with the reason in red), to ``OUT.svg`` or stdout.
``add_svg_option(plan_parser)`` and ``write_plan_svg(args.scenario, document, args.svg)``
    give ``detour plan SCENARIO.json --svg OUT.svg``: the picture of the plan just printed.

Exit status of ``render``: 0 written, 2 unreadable or invalid input, or an unwritable output (as
``detour plan`` for bad input).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from schemas.convert import json_path
from schemas.fleet import is_fleet_document

from .render import render_from_documents
from .render_fleet import render_fleet_from_documents

__all__ = ["CannotRender", "add_cli", "add_svg_option", "write_plan_svg", "render_files"]

EXIT_BAD_INPUT = 2


class CannotRender(Exception):
    """A picture could not be made; the message says why, for a person."""


def _read_json(path: Path) -> Any:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise CannotRender(f"cannot read {path}: {exc.strerror or exc}") from None
    except ValueError as exc:
        raise CannotRender(f"{path} is not valid JSON: {exc}") from None


def _render(scenario_doc: Any, plan_doc: Any, scenario: Path, plan: Path | None) -> str:
    if not isinstance(scenario_doc, dict):
        raise CannotRender(f"{scenario} is not a JSON object")
    if plan_doc is not None and not isinstance(plan_doc, dict):
        raise CannotRender(f"{plan} is not a JSON object")
    try:
        if is_fleet_document(scenario_doc):  # a fleet: one colour per robot
            return render_fleet_from_documents(scenario_doc, plan_doc)
        return render_from_documents(scenario_doc, plan_doc)
    except ValidationError as exc:
        first = exc.errors()[0]
        where = json_path(first["loc"])
        # the title says which model failed: the scenario (PlanRequest, FleetRequest) or the plan
        source = scenario if exc.title in ("PlanRequest", "FleetRequest") else plan
        detail = f"{where}: {first['msg']}" if where else first["msg"]
        raise CannotRender(f"{source}: {detail}") from None


def _write(svg: str, output: Path | None) -> None:
    if output is None:
        sys.stdout.write(svg)
        return
    try:
        output.write_text(svg, encoding="utf-8")
    except OSError as exc:
        raise CannotRender(f"cannot write {output}: {exc.strerror or exc}") from None


def render_files(scenario: Path, plan: Path, output: Path | None) -> None:
    """Write the picture of the plan document in ``plan`` for the scenario in ``scenario``.

    Raises :class:`CannotRender` for unreadable, non-JSON or invalid documents and unwritable output.
    """
    _write(_render(_read_json(scenario), _read_json(plan), scenario, plan), output)


def write_plan_svg(scenario: Path, document: dict[str, Any], output: Path) -> None:
    """For ``detour plan --svg``: the picture of ``document`` (a plan or error document).

    Raises :class:`CannotRender` when the scenario cannot be drawn (it could not be read, or is no
    valid environment: then there is nothing to draw) or ``output`` cannot be written.
    """
    _write(_render(_read_json(scenario), document, scenario, None), output)


def _cmd_render(args: argparse.Namespace) -> int:
    try:
        render_files(args.scenario, args.plan, args.output)
    except CannotRender as exc:
        print(f"detour: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.output is not None:
        print(f"detour: picture -> {args.output}", file=sys.stderr)
    return 0


def add_cli(commands: Any) -> None:
    """Add ``render`` to the ``detour`` subcommands (``parser.add_subparsers(...)``)."""
    render = commands.add_parser(
        "render", help="draw a plan document (from 'detour plan' or POST /v1/plan) as an animated SVG"
    )
    render.add_argument("scenario", type=Path, metavar="SCENARIO.json")
    render.add_argument("plan", type=Path, metavar="PLAN.json", help="a plan or error document")
    render.add_argument("-o", "--output", type=Path, metavar="OUT.svg", help="default: stdout")
    render.set_defaults(run=_cmd_render)


def add_svg_option(plan_parser: argparse.ArgumentParser) -> None:
    """Add ``--svg OUT.svg`` to ``detour plan``; the command then calls :func:`write_plan_svg`."""
    plan_parser.add_argument(
        "--svg", type=Path, metavar="OUT.svg", help="also write an animated SVG picture of the plan"
    )
