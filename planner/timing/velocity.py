"""Velocity tuning: the earliest stop-and-go timing along a fixed geometric path (in the kernel).

Path–velocity decomposition (Kant & Zucker 1986): the path is fixed; the robot moves along it at
exactly its speed or stands still. Moving obstacles forbid open regions of the (arc length, time)
plane of each leg — convex polygons for polygon pieces, ellipses for discs, computed in closed form
by the kernel (``kernel/moving.hpp``). The robot may stand only where and when no region covers it,
and a full-speed hop between two stopping points is allowed for the departure times that miss every
region. The paper's waiting concept is the special case of one wait at one computed spot.

Stopping points are the path's vertices and, for every region, the point just before the region
begins along the path: an optimal stop-and-go timing only needs to wait where a region would
otherwise be entered. A Dijkstra over (stopping point, safe interval) states by arrival time — safe
interval path planning on a chain (Phillips & Likhachev 2011) — returns the earliest arrival; every
step is closed-form, without time steps (``kernel/timing.hpp``).

Notes
-----
Exact with respect to the envelopes and the candidate stopping points; the envelopes are the exact
Minkowski sums, so the timing is safe for the true shapes.
"""

from __future__ import annotations

import numpy as np

from .. import _kernel
from ..budget import Budget, seconds_left, timed_out
from ..errors import NoPath
from ..geometry import Array
from ..model import Wait
from .movers import MovingSet

__all__ = [
    "HORIZON",
    "safe_intervals",
    "standing_intervals",
    "timed_waypoints",
    "timeline_conflict",
    "tune_velocity",
]

HORIZON = 1e7
"""Latest time (s, about four months) a plan may use (``kHorizon`` in the kernel). Beyond it
float64 loses the sub-micrometre resolution that timing needs, and an obstacle that clears a path
only then has parked for good."""


def standing_intervals(p: Array, movers: MovingSet, t_from: float = 0.0) -> list[tuple[float, float, str]]:
    """Open time intervals during which standing at point ``p`` is forbidden, per obstacle."""
    rows = movers.kernel.standing(float(p[0]), float(p[1]), float(t_from))
    return [(float(lo), float(hi), movers.ids[int(m)]) for lo, hi, m in rows]


def safe_intervals(p: Array, movers: MovingSet, t_from: float = 0.0) -> list[tuple[float, float, str | None]]:
    """Closed safe intervals of standing at ``p`` from ``t_from`` on, each with the obstacle that
    ended the wait before it (``None`` for the first)."""
    rows = movers.kernel.safe(float(p[0]), float(p[1]), float(t_from))
    return [(float(lo), float(hi), movers.name(b)) for lo, hi, b in rows]


def waits_of(rows: Array, movers: MovingSet) -> tuple[Wait, ...]:
    """The kernel's ``(k, 5)`` wait rows (x, y, t, duration, mover) as :class:`Wait` values."""
    return tuple(
        Wait((float(x), float(y)), float(t), float(d), movers.name(m)) for x, y, t, d, m in np.asarray(rows)
    )


def tune_velocity(
    polyline: Array,
    movers: MovingSet,
    speed: float,
    tol: float,
    *,
    budget: Budget | None = None,
) -> tuple[Array, tuple[Wait, ...]]:
    """Earliest-arrival stop-and-go timing of ``polyline`` among ``movers``.

    Returns
    -------
    (waypoints, waits)
        ``waypoints`` ``(m, 3)`` rows ``x, y, t``; ``waits`` with the obstacle each is for.

    Raises
    ------
    NoPath
        No timing along this path avoids the moving obstacles (e.g. one parks on it for good):
        ``point`` is the farthest stopping point reached, ``obstacle_id`` the obstacle that blocks
        the way on from there.
    BudgetExceeded
        The time budget ran out.
    """
    pts = np.ascontiguousarray(polyline, dtype=np.float64).reshape(-1, 2)
    if len(movers) == 0:
        return timed_waypoints(pts, speed), ()
    try:
        status, rows, waits, at, by, never = movers.kernel.tune_velocity(
            pts, float(speed), float(tol), seconds_left(budget)
        )
    except _kernel.KernelTimeout:
        raise timed_out(budget) from None
    if status == 0:
        out = np.array(rows)
        out.setflags(write=False)
        return out, waits_of(waits, movers)
    if never:
        raise NoPath("the path's first point is never free of moving obstacles")
    blame = movers.name(by)
    raise NoPath(
        "no stop-and-go timing along the path avoids the moving obstacles"
        + (f" (blocked by {blame!r})" if blame else ""),
        obstacle_id=blame,
        point=(float(at[0]), float(at[1])),
    )


def timeline_conflict(waypoints: Array, movers: MovingSet) -> tuple[str, float] | None:
    """The first (obstacle id, time) at which a timed polyline enters a moving envelope, if any."""
    if len(movers) == 0:
        return None
    rows = np.ascontiguousarray(waypoints, dtype=np.float64).reshape(-1, 3)
    mover, t = movers.kernel.timeline_conflict(rows)
    return None if mover < 0 else (movers.ids[mover], float(t))


def timed_waypoints(polyline: Array, speed: float, t0: float = 0.0) -> Array:
    """Waypoints ``(n, 3)`` of a polyline driven without stopping from time ``t0``."""
    polyline = np.asarray(polyline, dtype=np.float64)
    steps = np.hypot(*np.diff(polyline, axis=0).T) if len(polyline) > 1 else np.zeros(0)
    t = t0 + np.concatenate([[0.0], np.cumsum(steps)]) / speed
    return np.column_stack([polyline, t])
