"""Detour's planner core: path planning for a disc robot among static and moving obstacles.

Pure functions on immutable values; no I/O, no pydantic, no web framework. The one entry point is
:func:`plan`; :func:`verify` checks any plan independently. Many robots at once:
:func:`plan_fleet`, checked by :func:`verify_fleet`.

>>> from planner import Environment, Robot, plan
>>> env = Environment(Robot(radius=0.2, clearance=0.1, speed=0.5), start=(0.0, 0.0), goal=(3.0, 4.0))
>>> round(plan(env).length, 6)
5.0
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from .budget import Budget
from .checks import StaticShapes, check_environment
from .errors import (
    BudgetExceeded,
    GoalBlocked,
    InvalidEnvironment,
    NoPath,
    PlannerError,
    SearchCapReached,
    StartBlocked,
)
from .fleet.prioritised import Fleet, FleetPlan, FleetRobot, check_fleet, plan_fleet
from .fleet.verify import FleetConflict, FleetMember, FleetReport, verify_fleet
from .frame import error_to_global, frame_origin, plan_to_global, to_local
from .geometry import TOUCH_TOL, Array
from .model import (
    Alternative,
    Circle,
    Environment,
    Obstacle,
    Plan,
    Point,
    Polygon,
    Robot,
    Segment,
    Wait,
    Workspace,
    polygon,
    rectangle,
)
from .motion import Trajectory
from .verify import Report, Violation, assert_valid, verify  # the function: planner.verify(env, plan)

__all__ = [
    "ALGORITHMS",
    "DEFAULT_ENVELOPE",
    "ENVELOPES",
    "Prepared",
    "plan",
    "prepare",
    "Alternative",
    "Budget",
    "BudgetExceeded",
    "Circle",
    "Environment",
    "Fleet",
    "FleetConflict",
    "FleetMember",
    "FleetPlan",
    "FleetRobot",
    "FleetReport",
    "GoalBlocked",
    "InvalidEnvironment",
    "NoPath",
    "Obstacle",
    "Plan",
    "PlannerError",
    "Point",
    "Polygon",
    "Report",
    "Robot",
    "SearchCapReached",
    "Segment",
    "StartBlocked",
    "Trajectory",
    "Violation",
    "Wait",
    "Workspace",
    "assert_valid",
    "check_fleet",
    "plan_fleet",
    "polygon",
    "rectangle",
    "verify",
    "verify_fleet",
]

ALGORITHMS = ("visibility", "direction")
"""Planner names accepted by :func:`plan`; the first is the default."""

ENVELOPES = ("exact", "box")
"""Envelope names: ``exact`` (Minkowski sum with the robot's safety disc) and ``box`` (the paper's)."""

DEFAULT_ENVELOPE = {"visibility": "exact", "direction": "box"}


@dataclasses.dataclass(frozen=True, slots=True, eq=False)
class Prepared:
    """The static part of an environment, prepared once for one algorithm and envelope.

    Queries whose static obstacles, robot size and workspace are the same may share it (pass it to
    :func:`plan` as ``prepared``); what a query adds — start, goal, moving obstacles, speed — stays
    per query. The map object is the planner's own (a box map or a visibility map).
    """

    algorithm: str
    envelope: str
    static_map: object
    origin: tuple[float, float] = (0.0, 0.0)
    """The local frame the map was prepared in (:func:`planner.frame.frame_origin`)."""
    static_shapes: StaticShapes | None = None
    """The static obstacles as :func:`planner.checks.check_environment` checked them, so that each
    query checks only what it adds (the start and goal, the moving obstacles)."""


def _as_planned(env: Environment, algorithm: str) -> Environment:
    """``env`` as the planners see it: a robot smaller than the touching tolerance is a point.

    A plan that keeps distance 0 falls short of ``radius + clearance`` by less than the format's
    1e-6 m there, so it is valid; planning such a robot as a disc would build envelopes thinner than
    the planners' own tolerances (the false ``no_path`` of issue 15) and close corners two obstacles
    share, which the format lets it pass.

    The visibility planner's static search opts in by a module attribute ``POINT_ROBOTS = True``
    (its static map must then handle ``radius + clearance = 0``); until it does, it sees the robot
    as given.
    """
    robot = env.robot
    if robot.safety == 0.0 or robot.safety >= TOUCH_TOL:
        return env
    if algorithm == "visibility":
        from .shortest import visibility

        if not getattr(visibility, "POINT_ROBOTS", False):
            return env
    return dataclasses.replace(env, robot=Robot(0.0, 0.0, robot.speed))


def _ends_clear(env: Environment, prepared: Prepared | None) -> bool:
    """Does ``prepared``'s visibility map (of this robot's size) say that no static obstacle comes
    within ``radius + clearance`` of ``env``'s start and goal? Then the checks need not measure
    them against the static shapes (:func:`planner.checks.check_environment`, ``ends_clear``)."""
    from .shortest.visibility import StaticMap

    if prepared is None:
        return False
    m, o = prepared.static_map, prepared.origin
    if not isinstance(m, StaticMap) or m.safety != env.robot.safety:
        return False
    local = [(p[0] - o[0], p[1] - o[1]) for p in (env.start, env.goal)]
    return all(m.clear_of_obstacles(p) for p in local)


def _local_path(plan: Plan, origin: tuple[float, float], local: Environment) -> tuple[Array, dict[str, int]]:
    """A static plan's path in the local frame of ``local`` (its ends exactly ``local``'s), and
    the stats of the search that found it."""
    path = np.asarray(plan.waypoints, dtype=np.float64)[:, :2] - np.asarray(origin, dtype=np.float64)
    path[0], path[-1] = local.start, local.goal
    path.setflags(write=False)
    return path, dict(plan.stats)


def _names(algorithm: str, envelope: str | None) -> tuple[str, str]:
    if algorithm not in ALGORITHMS:
        raise InvalidEnvironment(
            f"unknown algorithm {algorithm!r}; expected one of {', '.join(ALGORITHMS)}",
            field="planner.algorithm",
        )
    envelope = envelope or DEFAULT_ENVELOPE[algorithm]
    if envelope not in ENVELOPES:
        raise InvalidEnvironment(
            f"unknown envelope {envelope!r}; expected one of {', '.join(ENVELOPES)}",
            field="planner.envelope",
        )
    if algorithm == "direction" and envelope != "box":
        raise InvalidEnvironment(
            "the direction planner works on the paper's box envelopes only", field="planner.envelope"
        )
    return algorithm, envelope


def prepare(
    env: Environment,
    *,
    algorithm: str = "visibility",
    envelope: str | None = None,
    time_budget: float | None = None,
    check: bool = True,
) -> Prepared:
    """Prepare ``env``'s static obstacles for many queries (see :class:`Prepared`).

    ``check=False``: the caller vouches that ``env`` passes the checks (as for :func:`plan`).

    Raises
    ------
    InvalidEnvironment
        Unknown algorithm or envelope, or an environment that breaks the format's rules.
    BudgetExceeded
        Preparing took longer than ``time_budget`` seconds.
    """
    algorithm, envelope = _names(algorithm, envelope)
    shapes = check_environment(env) if check else None
    origin = frame_origin(env)
    env = to_local(_as_planned(env, algorithm), origin)
    if algorithm == "direction":
        from .paper.direction import prepare_direction

        return Prepared(algorithm, envelope, prepare_direction(env), origin, shapes)
    from .shortest.visibility import prepare as prepare_visibility

    static_map = prepare_visibility(
        env.static_obstacles,
        env.robot,
        envelope=envelope,
        workspace=env.workspace,
        budget=Budget(time_budget),
    )
    return Prepared(algorithm, envelope, static_map, origin, shapes)


def plan(
    env: Environment,
    *,
    algorithm: str = "visibility",
    envelope: str | None = None,
    time_budget: float | None = 1.0,
    prepared: Prepared | None = None,
    check: bool = True,
    static_plan: Plan | None = None,
) -> Plan:
    """Plan a collision-free, timed path from ``env.start`` to ``env.goal``.

    Parameters
    ----------
    env:
        The environment.
    algorithm:
        ``"visibility"`` (default: shortest paths and earliest arrival) or ``"direction"`` (the
        paper's direction and waiting time concepts).
    envelope:
        ``"exact"`` or ``"box"``; ``None`` picks the algorithm's default (exact for visibility,
        box for direction).
    time_budget:
        Seconds of planning allowed (``None``: unlimited), checked cooperatively.
    prepared:
        :func:`prepare` of an environment with the same static part, algorithm and envelope; the
        caller vouches that the static part is the same.
    check:
        ``False``: the caller vouches that ``env`` passes :func:`planner.checks.check_environment`
        (its topology, start and goal), which is then not repeated. :func:`plan_fleet` checks a
        fleet once and plans each robot many times among discs it builds itself; the check of a
        large map costs more than a plan.
    static_plan:
        What this function returned for ``env`` without its moving obstacles, on the same
        ``prepared`` map (the caller vouches): the visibility planner then times its path instead
        of searching for the shortest path again. :func:`plan_fleet` plans each robot alone first
        and then among the others; on a 1,000-obstacle map the search is most of a plan.

    Returns
    -------
    Plan
        ``compute_ms`` is the wall time of this call.

    Raises
    ------
    InvalidEnvironment
        Unknown algorithm or envelope, or an environment that breaks the format's rules.
    StartBlocked, GoalBlocked, NoPath, BudgetExceeded
    """
    started = time.perf_counter()
    algorithm, envelope = _names(algorithm, envelope)
    if prepared is not None and (prepared.algorithm, prepared.envelope) != (algorithm, envelope):
        raise ValueError(
            f"prepared for {prepared.algorithm}/{prepared.envelope}, asked for {algorithm}/{envelope}"
        )
    if check:
        # A prepared map's static shapes were checked when it was prepared (the caller vouches that
        # the static part is the same), so only what this query adds is checked again.
        static = prepared.static_shapes if prepared is not None else None
        check_environment(env, static=static, ends_clear=static is not None and _ends_clear(env, prepared))
    budget = Budget(time_budget)
    static_map = prepared.static_map if prepared is not None else None
    # Far from the origin, plan in a local frame (planner.frame): float64 resolves too little there.
    origin = prepared.origin if prepared is not None else frame_origin(env)
    local = to_local(_as_planned(env, algorithm), origin)
    try:
        if algorithm == "direction":
            from .paper.direction import BoxMap
            from .paper.waiting import plan_direction

            assert static_map is None or isinstance(static_map, BoxMap)
            result = plan_direction(local, envelope=envelope, budget=budget, static_map=static_map)
        else:
            from .shortest.visibility import StaticMap
            from .timing.sipp import plan_visibility

            assert static_map is None or isinstance(static_map, StaticMap)
            path = None
            if static_plan is not None and static_map is not None and local.start != local.goal:
                path = _local_path(static_plan, origin, local)
            result = plan_visibility(
                local, envelope=envelope, budget=budget, static_map=static_map, static_path=path
            )
    except PlannerError as exc:
        error_to_global(exc, origin)
        raise
    result = plan_to_global(result, origin, env)
    elapsed = (time.perf_counter() - started) * 1000.0
    return dataclasses.replace(result, compute_ms=elapsed)
