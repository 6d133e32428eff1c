"""Detour's planner core: path planning for a disc robot among static and moving obstacles.

Pure functions on immutable values; no I/O, no pydantic, no web framework. The one entry point is
:func:`plan`; :func:`verify` checks any plan independently.

>>> from planner import Environment, Robot, plan
>>> env = Environment(Robot(radius=0.2, clearance=0.1, speed=0.5), start=(0.0, 0.0), goal=(3.0, 4.0))
>>> round(plan(env).length, 6)
5.0
"""

from __future__ import annotations

import dataclasses
import time

from .budget import Budget
from .checks import check_environment
from .errors import BudgetExceeded, GoalBlocked, InvalidEnvironment, NoPath, PlannerError, StartBlocked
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

__all__ = [
    "ALGORITHMS",
    "ENVELOPES",
    "plan",
    "Alternative",
    "Budget",
    "BudgetExceeded",
    "Circle",
    "Environment",
    "GoalBlocked",
    "InvalidEnvironment",
    "NoPath",
    "Obstacle",
    "Plan",
    "PlannerError",
    "Point",
    "Polygon",
    "Robot",
    "Segment",
    "StartBlocked",
    "Trajectory",
    "Wait",
    "Workspace",
    "polygon",
    "rectangle",
]

ALGORITHMS = ("visibility", "direction")
"""Planner names accepted by :func:`plan`; the first is the default."""

ENVELOPES = ("exact", "box")
"""Envelope names: ``exact`` (Minkowski sum with the robot's safety disc) and ``box`` (the paper's)."""

DEFAULT_ENVELOPE = {"visibility": "exact", "direction": "box"}


def plan(
    env: Environment,
    *,
    algorithm: str = "visibility",
    envelope: str | None = None,
    time_budget: float | None = 1.0,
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
    check_environment(env)
    budget = Budget(time_budget)
    if algorithm == "direction":
        from .direction import plan_direction

        result = plan_direction(env, envelope=envelope, budget=budget)
    else:
        from .visibility import plan_visibility

        result = plan_visibility(env, envelope=envelope, budget=budget)
    elapsed = (time.perf_counter() - started) * 1000.0
    return dataclasses.replace(result, compute_ms=elapsed)
