"""The HTTP routes of fleets: ``POST /v1/fleet/plan`` and ``POST /v1/fleet/plan.svg``.

A router of its own, beside :mod:`service.http`'s and :mod:`service.viewer`'s, with the same bearer
token and the same shape: plain ``def`` endpoints (planning is CPU work; FastAPI runs them in its
thread pool) over the transport-agnostic :mod:`service.fleet`, answering the document serialised
once — or, for ``.svg``, the picture of it (:mod:`service.render_fleet`), with errors as JSON.
"""

# No ``from __future__ import annotations``: FastAPI reads the endpoints' annotations at run time.
from collections.abc import Mapping
from typing import Annotated

from fastapi import APIRouter, Body, Depends, Request, Response
from fastapi.openapi.models import Example

from schemas.fleet import FleetPlanDocument, FleetRequest, FleetResponse
from schemas.fleet_convert import fleet_plans_from_document, to_fleet

from . import fleet
from .core import Outcome
from .errors import error_outcome, error_responses
from .http import document_response, require_token, service_state
from .render_fleet import render_fleet_svg
from .viewer import SVG_MEDIA_TYPE, SVGResponse

__all__ = ["build_fleet_router"]

_DESCRIPTION = (
    "Prioritised planning: in priority order (lower `priority` first), each robot avoids the "
    "obstacles and the robots planned before it, which stand at their starts until they leave and at "
    "their goals once they arrive; a robot without a plan moves earlier in the order. Conflict-free by "
    "construction, complete only for the orders tried, not optimal. `planner.time_budget_ms` is the "
    "whole fleet's budget (default: the server's per robot, at most its maximum). Errors name the robot "
    "in `error.robot`; overlapping starts or goals are `start_blocked`/`goal_blocked` naming both "
    "robots (`robot` and `obstacle`)."
)


def _plan(body: FleetRequest, request: Request) -> Outcome:
    state = service_state(request)
    outcome = fleet.handle_fleet(body, settings=state.settings, observer=state.metrics)
    compute = outcome.document.get("compute_ms")
    if compute is not None:
        request.state.compute_ms = compute  # for the request log (COMPUTE_MS_KEY)
    return outcome


def build_fleet_router(examples: Mapping[str, Example] | None = None) -> APIRouter:
    """The fleet routes (under ``/v1``, behind the bearer token when one is configured);
    ``examples`` (OpenAPI example objects of the bundled fleets) document the body."""
    v1 = APIRouter(prefix="/v1", dependencies=[Depends(require_token)], tags=["fleets"])
    body = Body(openapi_examples=dict(examples)) if examples else Body()

    @v1.post(
        "/fleet/plan",
        operation_id="planFleet",
        response_model=FleetResponse,
        responses=error_responses(401, 408, 413, 415, 422, 431, 500, 503),
        summary="Plan every robot of a fleet, conflict-free",
        description="200 answers a fleet plan (`status: ok`) or `status: no_path`. " + _DESCRIPTION,
    )
    def plan_fleet(body: Annotated[FleetRequest, body], request: Request) -> Response:
        return document_response(*_plan(body, request))

    @v1.post(
        "/fleet/plan.svg",
        operation_id="planFleetSvg",
        response_class=Response,
        responses={
            200: {
                "content": {SVG_MEDIA_TYPE: {"schema": {"type": "string"}}},
                "description": "an animated SVG of the fleet's plans, one colour per robot; for "
                "`no_path`, of the scene with the reason (header `X-Detour-Status: no_path`)",
            },
            **error_responses(401, 408, 413, 415, 422, 431, 500, 503),
        },
        tags=["pictures"],
        summary="Plan a fleet, and answer a picture of it",
        description="The same body, planning and errors as `POST /v1/fleet/plan`.",
    )
    def plan_fleet_svg(body: Annotated[FleetRequest, Body()], request: Request) -> Response:
        outcome = _plan(body, request)
        document = outcome.document
        error = document.get("error")
        if error is not None and document.get("status") != "no_path":
            return document_response(*outcome)
        try:
            scene = to_fleet(body)
            if error is None:
                doc = FleetPlanDocument.model_validate(document)
                figures = {
                    "makespan": doc.makespan,
                    "sum_of_arrivals": doc.sum_of_arrivals,
                    "compute_ms": doc.compute_ms,
                }
                svg = render_fleet_svg(scene, fleet_plans_from_document(doc), figures=figures)
                headers = {"X-Detour-Status": "ok"}
            else:
                text = f"{error['code']}: {error['message']}"
                svg = render_fleet_svg(scene, None, error=text, highlight=error.get("robot"))
                headers = {"X-Detour-Status": "no_path"}
        except Exception as exc:  # a bug: logged, answered like every internal error
            return document_response(*error_outcome(exc, request_id=body.request_id))
        return SVGResponse(svg, headers=headers)

    return v1
