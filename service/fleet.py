"""The transport-agnostic core of fleets: a fleet request in, a status and a fleet document out.

``POST /v1/fleet/plan``, the Zenoh queryable ``detour/fleet/plan``, the fleet pub/sub path and
``detour plan FLEET.json`` all call these, as :mod:`service.core` is called for one robot, and like
it they never raise: every failure goes through the one error table (:mod:`service.errors`), and
the fleet's error document adds ``error.robot``, the robot the planner error is about.

Layers, outermost first::

    handle_fleet_bytes    bytes -> (status, bytes)            the Zenoh payload path
    handle_fleet_object   JSON value -> Outcome               the CLI
    handle_fleet          validated FleetRequest -> Outcome   HTTP after FastAPI
"""

from __future__ import annotations

import math
import time
from typing import Any

from pydantic import ValidationError

import planner
from schemas.environment import PlanRequest, RobotIn
from schemas.fleet import FleetRequest
from schemas.fleet_convert import fleet_error_document, fleet_plan_document, to_fleet

from .core import Outcome, PlanObserver, _parse, budget_seconds, check_limits, dump_document, prepared_maps
from .errors import error_outcome, from_validation_errors, request_id_of
from .settings import Settings, get_settings

__all__ = [
    "FLEET_METRIC",
    "handle_fleet",
    "handle_fleet_object",
    "handle_fleet_bytes",
    "robot_plans",
]

FLEET_METRIC = "fleet"
"""The ``algorithm`` label under which a fleet's planning is counted in the metrics."""


def _error(exc: BaseException, *, request_id: str | None = None) -> Outcome:
    """The error table's status and document for ``exc``, naming its robot where it has one."""
    status, document = error_outcome(exc, request_id=request_id)
    robot = exc.robot_id if isinstance(exc, planner.PlannerError) else None
    return Outcome(status, fleet_error_document(document, robot))


def _timeout(budget: float, settings: Settings, robot: str | None) -> planner.BudgetExceeded:
    """The ``timeout`` of a fleet whose budget ran out, naming it and how to get more."""
    ms = round(budget * 1000)
    at = f" (robot {robot!r} was being planned)" if robot else ""
    return planner.BudgetExceeded(
        f"the fleet did not finish within its time budget of {ms} ms{at}; raise planner.time_budget_ms "
        f"(this server allows up to {settings.max_time_budget_ms} ms) or plan fewer robots at once",
        robot_id=robot,
    )


def _maps(
    request: FleetRequest, fleet: planner.Fleet, settings: Settings, deadline: float
) -> dict[tuple[float, float], planner.Prepared]:
    """The fleet's static maps from the service's cache, one per robot size (shared with single
    robots planning in the same map)."""
    cache = prepared_maps(settings.prepared_maps, settings.prepared_maps_bytes)
    options = request.planner
    maps: dict[tuple[float, float], planner.Prepared] = {}
    for wire, robot in zip(request.robots, fleet.robots, strict=True):
        key = (robot.robot.radius, robot.robot.clearance)
        if key in maps:
            continue
        # Only the static part keys the cache: the robot's size, the workspace, the static obstacles.
        single = PlanRequest.model_construct(
            workspace=request.workspace,
            robot=RobotIn.model_construct(
                radius=wire.robot.radius, clearance=wire.robot.clearance, speed=wire.robot.speed
            ),
            start=wire.start,
            goal=wire.goal,
            obstacles=request.obstacles,
        )
        try:
            got = cache.get(
                single,
                fleet.environment(robot),
                algorithm=options.algorithm,
                envelope=options.envelope,
                deadline=deadline,
            )
        except planner.PlannerError as exc:
            exc.robot_id = robot.id
            raise
        if got is None:  # the cache is off: the planner prepares by itself
            return {}
        maps[key] = got
    return maps


def handle_fleet(
    request: FleetRequest, *, settings: Settings | None = None, observer: PlanObserver | None = None
) -> Outcome:
    """Plan one validated fleet request.

    Returns
    -------
    Outcome
        ``200`` with a fleet plan (``status: "ok"``) or with ``no_path``; otherwise the error
        table's status with a fleet error document. ``request_id`` is echoed in either.
    """
    settings = settings or get_settings()
    rid = request.request_id
    options = request.planner
    try:
        check_limits(request, settings)
        budget = budget_seconds(request, settings)
        fleet = to_fleet(request)
        planner.check_fleet(fleet)  # before preparing maps: overlapping robots are a 422 at once
    except Exception as exc:
        return _error(exc, request_id=rid)
    started = time.perf_counter()
    try:
        maps = _maps(request, fleet, settings, started + budget)
        try:
            result = planner.plan_fleet(
                fleet,
                algorithm=options.algorithm,
                envelope=options.envelope,
                time_budget=max(started + budget - time.perf_counter(), 1e-3),
                prepared=maps,
                check=False,  # planner.check_fleet ran above
            )
        except planner.BudgetExceeded as exc:
            if time.perf_counter() < started + budget:
                raise  # a search cap under every order: its own message says what stopped
            raise _timeout(budget, settings, exc.robot_id) from exc
        document = fleet_plan_document(result, fleet, request_id=rid)
        if not all(math.isfinite(document[k]) for k in ("makespan", "sum_of_arrivals")):
            raise ArithmeticError("the planner returned a fleet plan with non-finite numbers")
        outcome = Outcome(200, document)
    except Exception as exc:
        outcome = _error(exc, request_id=rid)
    if observer is not None:
        error = outcome.document.get("error")
        seconds = time.perf_counter() - started
        observer.planned(FLEET_METRIC, seconds, "ok" if error is None else str(error["code"]))
    return outcome


def handle_fleet_object(
    obj: Any, *, settings: Settings | None = None, observer: PlanObserver | None = None
) -> Outcome:
    """Validate a parsed JSON value as a :class:`FleetRequest`, then :func:`handle_fleet` it."""
    try:
        request = FleetRequest.model_validate(obj)
    except ValidationError as exc:
        return _error(from_validation_errors(exc.errors()), request_id=request_id_of(obj))
    return handle_fleet(request, settings=settings, observer=observer)


def handle_fleet_bytes(
    payload: bytes, *, settings: Settings | None = None, observer: PlanObserver | None = None
) -> tuple[int, bytes]:
    """The pure ``bytes -> bytes`` step of a message transport for a fleet request."""
    settings = settings or get_settings()
    try:
        obj = _parse(payload, settings)
    except Exception as exc:
        status, document = _error(exc)
        return status, dump_document(document)
    outcome = handle_fleet_object(obj, settings=settings, observer=observer)
    return outcome.status, dump_document(outcome.document)


def robot_plans(document: dict[str, Any]) -> list[tuple[str, dict[str, Any]]]:
    """Each robot's own plan document of a fleet plan document (``id`` dropped), for publishing on
    the robot's key; nothing for an error document."""
    if document.get("status") != "ok":
        return []
    return [(r["id"], {k: v for k, v in r.items() if k != "id"}) for r in document["robots"]]
