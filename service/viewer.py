"""Pictures over HTTP and the web viewer: ``POST /v1/plan.svg``, the bundled examples, ``GET /``.

``POST /v1/plan.svg`` takes exactly the body of ``POST /v1/plan`` and plans through the same core
(:func:`service.core.handle_plan`), so limits, budgets, metrics and errors are the same: an error is
the same JSON error document with the same status. A ``no_path`` answer (200 on ``/v1/plan``) is a
picture too, of the scene with the reason in red, marked by the ``X-Detour-Status: no_path`` header
— seeing the walled-in goal is the point of asking for a picture.

``GET /v1/examples`` lists the bundled scenario files and ``GET /v1/examples/{name}`` serves one
(``/v1``, so behind the bearer token like planning). The folder is the settings' ``examples_dir``,
else the repository's ``examples/``; a missing folder lists none, and an unreadable or non-object
file is skipped, so a wheel without examples still serves the viewer.

``GET /`` is the viewer page and ``GET /static/{name}`` its three files, packaged with the service
(no build step, no CDN: the page works offline). They are open, like ``/docs``: the page itself asks
for a token when the API needs one. A restrictive Content-Security-Policy keeps it to this origin.
"""

# No ``from __future__ import annotations``: FastAPI reads the endpoints' annotations at run time.
import logging
from importlib import resources
from pathlib import Path
from typing import Any, Literal

from fastapi import APIRouter, Depends, Request, Response
from pydantic import BaseModel, ConfigDict, Field

from schemas.convert import error_document, plan_from_document, to_environment
from schemas.environment import PlanRequest
from schemas.fleet import is_fleet_document
from schemas.plan import PlanDocument

from . import core
from .errors import error_outcome, error_responses
from .examples import BUNDLED_EXAMPLES, read_examples
from .http import document_response, require_token, service_state
from .render import render_svg

__all__ = ["router", "SVG_MEDIA_TYPE", "ExampleOut", "ExampleList", "examples_folder"]

logger = logging.getLogger(__name__)

SVG_MEDIA_TYPE = "image/svg+xml"


STATIC_FILES = {
    "index.html": "text/html; charset=utf-8",
    "viewer.js": "text/javascript; charset=utf-8",
    "viewer.css": "text/css; charset=utf-8",
}
"""The viewer's files: served by name from this table only, so no path reaches the file system."""

PAGE_HEADERS = {
    "Content-Security-Policy": (
        "default-src 'self'; img-src 'self' data: blob:; style-src 'self'; script-src 'self'; "
        "connect-src 'self'; object-src 'none'; base-uri 'none'; frame-ancestors 'none'"
    ),
    "X-Content-Type-Options": "nosniff",
    "Cache-Control": "no-cache",
}


class SVGResponse(Response):
    media_type = SVG_MEDIA_TYPE


class ExampleOut(BaseModel):
    """One bundled scenario file."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    name: str = Field(description="file name without .json; GET /v1/examples/{name} serves it")
    description: str | None
    obstacles: int = Field(description="how many obstacles (a count)")
    moving: int = Field(description="how many of them move (a count)")
    robots: int | None = Field(
        None, description="a fleet (POST /v1/fleet/plan): how many robots (a count); absent for one robot"
    )


class ExampleList(BaseModel):
    """The bundled scenario files, by name."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    status: Literal["ok"]
    examples: list[ExampleOut]


def examples_folder(request: Request) -> Path:
    """The settings' ``examples_dir``, else the repository's ``examples/``."""
    folder = service_state(request).settings.examples_dir
    return folder if folder is not None else BUNDLED_EXAMPLES


def _summary(name: str, document: dict[str, Any]) -> dict[str, Any]:
    obstacles = document.get("obstacles")
    obstacles = obstacles if isinstance(obstacles, list) else []
    description = document.get("description")
    summary = {
        "name": name,
        "description": description if isinstance(description, str) else None,
        "obstacles": len(obstacles),
        "moving": sum(1 for o in obstacles if isinstance(o, dict) and o.get("motion") is not None),
    }
    robots = document.get("robots")
    if is_fleet_document(document) and isinstance(robots, list):
        summary["robots"] = len(robots)
    return summary


def _static(name: str) -> Response:
    data = resources.files("service").joinpath("static", name).read_bytes()
    return Response(data, media_type=STATIC_FILES[name], headers=PAGE_HEADERS)


router = APIRouter()
_v1 = APIRouter(prefix="/v1", dependencies=[Depends(require_token)])


@_v1.post(
    "/plan.svg",
    operation_id="planSvg",
    # plain Response: the error models are then documented as JSON, the 200 as SVG (below)
    response_class=Response,
    responses={
        200: {
            "content": {SVG_MEDIA_TYPE: {"schema": {"type": "string"}}},
            "description": "an animated SVG of the plan; for `no_path`, of the scene with the reason "
            "(header `X-Detour-Status: no_path`)",
        },
        **error_responses(401, 408, 413, 415, 422, 431, 500, 503),
    },
    tags=["pictures"],
    summary="Plan, and answer a picture of the plan",
    description="The same body, planning and errors as `POST /v1/plan`; a plan comes back as an "
    "animated SVG (SMIL: the robot and moving obstacles move, looping).",
)
def plan_svg(body: PlanRequest, request: Request) -> Response:
    state = service_state(request)
    outcome = core.handle_plan(body, settings=state.settings, observer=state.metrics)
    document = outcome.document
    compute = document.get("compute_ms")
    if compute is not None:
        request.state.compute_ms = compute  # for the request log, as /v1/plan
    error = document.get("error")
    if error is not None and document.get("status") != "no_path":
        return document_response(*outcome)
    try:
        env = to_environment(body)
        if error is None:
            svg = render_svg(env, plan_from_document(PlanDocument.model_validate(document)))
            headers = {"X-Detour-Status": "ok"}
        else:
            text = f"{error['code']}: {error['message']}"
            svg = render_svg(env, None, error=text, envelope=body.planner.envelope)
            headers = {"X-Detour-Status": "no_path"}
    except Exception as exc:  # a bug: logged, answered like every internal error
        return document_response(*error_outcome(exc, request_id=body.request_id))
    return SVGResponse(svg, headers=headers)


@_v1.get(
    "/examples",
    operation_id="listExamples",
    response_model=ExampleList,
    responses=error_responses(401, 408, 431, 500, 503),
    tags=["examples"],
    summary="The bundled scenario files",
)
def examples(request: Request) -> Response:
    found = read_examples(examples_folder(request))
    return document_response(200, {"status": "ok", "examples": [_summary(n, d) for n, d in found.items()]})


@_v1.get(
    "/examples/{name}",
    operation_id="getExample",
    response_model=dict[str, Any],
    responses=error_responses(401, 404, 408, 422, 431, 500, 503),
    tags=["examples"],
    summary="One bundled scenario file, as it is (it posts to /v1/plan unchanged)",
)
def example(name: str, request: Request) -> Response:
    document = read_examples(examples_folder(request)).get(name)
    if document is None:  # the message does not echo the name: clients choose it
        return document_response(404, error_document("not_found", "no such example; see GET /v1/examples"))
    return document_response(200, document)


@router.get("/", include_in_schema=False)
def page() -> Response:
    return _static("index.html")


@router.get("/static/{name}", include_in_schema=False)
def static(name: str) -> Response:
    if name not in STATIC_FILES:
        return document_response(404, error_document("not_found", "Not Found"))
    return _static(name)


router.include_router(_v1)
