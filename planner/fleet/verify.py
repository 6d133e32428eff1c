"""An exact, continuous-time checker of a fleet's plans: obstacles, and every pair of robots.

A fleet plan is valid (``examples/FORMAT.md``, "Fleets") when each robot's plan is valid against
the obstacles — :func:`planner.verify.verify`, robot by robot — and at every instant every two
robots' centres are at least ``radius_i + radius_j + max(clearance_i, clearance_j)`` apart. A robot
occupies its start until it departs and its goal after it arrives: before its first waypoint's time
and after its last, it stands there.

Why it is exact (no sampling)
-----------------------------
Each plan is piecewise linear in time. For a pair, the union of both plans' waypoint times cuts
``[0, T]`` (``T`` the later arrival) into intervals on which both robots move linearly, so their
relative position ``r(t) = p_i(t) - p_j(t)`` is linear: on each interval it runs straight from
``r(a)`` to ``r(b)``. The squared distance ``|r(t)|^2`` is then a quadratic in ``t``, whose minimum
over the interval is the distance from the origin to the segment ``r(a) r(b)`` — computed in closed
form. After ``T`` nobody moves, so ``r(T)`` holds for good. A near miss between two waypoints, or
while one robot waits, is never missed.

Tolerance
---------
As :func:`planner.verify.verify`: a separation may fall short by ``tol`` (default the format's
1e-6 m touching tolerance) and still count as touching.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from ..geometry import TOUCH_TOL, Array, point_segment_distance
from ..model import Environment, Plan
from ..verify import Report, verify

__all__ = ["FleetMember", "FleetConflict", "FleetReport", "verify_fleet", "required_separation"]


@dataclass(frozen=True, slots=True, eq=False)
class FleetMember:
    """One robot of a fleet: its ``id``, its environment (its own robot, start and goal; the
    fleet's workspace and obstacles) and its plan (a :class:`~planner.model.Plan` or ``(n, 3)``
    waypoints ``x, y, t``)."""

    id: str
    env: Environment
    plan: Plan | Array

    @property
    def waypoints(self) -> Array:
        raw = self.plan.waypoints if isinstance(self.plan, Plan) else self.plan
        return np.asarray(raw, dtype=np.float64).reshape(-1, 3)


@dataclass(frozen=True, slots=True)
class FleetConflict:
    """Two robots closer than their required separation: at ``time`` (their worst approach) their
    centres are ``distance`` apart, less than ``required`` by more than the tolerance."""

    robots: tuple[str, str]
    time: float
    distance: float
    required: float
    points: tuple[tuple[float, float], tuple[float, float]]

    @property
    def message(self) -> str:
        (a, b), ((ax, ay), (bx, by)) = self.robots, self.points
        return (
            f"at t = {self.time:.9g} s robots {a!r} at ({ax:.9g}, {ay:.9g}) and {b!r} at "
            f"({bx:.9g}, {by:.9g}) are {self.distance:.9g} m apart, closer than {self.required:.9g} m"
        )


@dataclass(frozen=True, slots=True)
class FleetReport:
    """The verdict on a fleet: each robot's own report (by id) and every conflicting pair.

    ``min_separation`` is the smallest, over all pairs and instants, of the distance between two
    centres minus their required separation (``inf`` with fewer than two robots).
    """

    reports: Mapping[str, Report]
    conflicts: tuple[FleetConflict, ...]
    min_separation: float

    @property
    def ok(self) -> bool:
        """Is every robot's plan valid and no pair in conflict?"""
        return not self.conflicts and all(r.ok for r in self.reports.values())


def required_separation(a: Environment, b: Environment) -> float:
    """``radius_a + radius_b + max(clearance_a, clearance_b)`` in metres."""
    return a.robot.radius + b.robot.radius + max(a.robot.clearance, b.robot.clearance)


def _positions(w: Array, times: Array) -> Array:
    """Where a plan is at ``times``: linear between waypoints, standing before the first and after
    the last (``np.interp`` holds the end values)."""
    return np.column_stack([np.interp(times, w[:, 2], w[:, 0]), np.interp(times, w[:, 2], w[:, 1])])


def _measurable(report: Report) -> bool:
    return not any(v.kind in ("malformed", "empty", "time", "teleport") for v in report.violations)


def verify_fleet(members: Sequence[FleetMember], *, tol: float = TOUCH_TOL) -> FleetReport:
    """Check a fleet's plans exactly (see module docstring).

    Parameters
    ----------
    members:
        The robots with their environments and plans; ids must be unique.
    tol:
        Metres a clearance or a separation may fall short and still count as touching.

    Returns
    -------
    FleetReport
        Every robot's :func:`~planner.verify.verify` report and every pair in conflict (one per
        pair, at its worst approach), in order of time. Pairs with a plan that cannot be read as a
        motion in time (malformed, empty, time running backwards, a jump) are not measured; that
        robot's own report says why.

    Raises
    ------
    ValueError
        Two members share an id.
    """
    ids = [m.id for m in members]
    if len(set(ids)) != len(ids):
        dup = next(i for i in ids if ids.count(i) > 1)
        raise ValueError(f"robot id {dup!r} is not unique")
    reports = {m.id: verify(m.env, m.plan, tol=tol) for m in members}
    usable = [m for m in members if _measurable(reports[m.id])]
    paths = {m.id: m.waypoints for m in usable}
    conflicts: list[FleetConflict] = []
    best = float("inf")
    for i, a in enumerate(usable):
        for b in usable[i + 1 :]:
            wa, wb = paths[a.id], paths[b.id]
            need = required_separation(a.env, b.env)
            times = np.unique(np.concatenate([[0.0], wa[:, 2], wb[:, 2]]))
            times = times[times >= 0.0]
            pa, pb = _positions(wa, times), _positions(wb, times)
            rel = pa - pb
            if len(times) == 1:
                dist = np.hypot(rel[:, 0], rel[:, 1])
                frac = np.zeros(1)
                k = 0
                lo_t, hi_t = times, times
            else:
                r0, r1 = rel[:-1], rel[1:]
                dist = point_segment_distance(np.zeros((len(r0), 2)), r0, r1)
                u = r1 - r0
                uu = np.einsum("ij,ij->i", u, u)
                with np.errstate(invalid="ignore", divide="ignore"):
                    frac = np.where(
                        uu > 0, np.clip(-np.einsum("ij,ij->i", r0, u) / np.where(uu > 0, uu, 1), 0, 1), 0
                    )
                k = int(np.argmin(dist))
                lo_t, hi_t = times[:-1], times[1:]
            worst = float(dist[k])
            best = min(best, worst - need)
            if worst < need - tol:
                t = float(lo_t[k] + frac[k] * (hi_t[k] - lo_t[k]))
                at = _positions(wa, np.array([t]))[0], _positions(wb, np.array([t]))[0]
                conflicts.append(
                    FleetConflict(
                        (a.id, b.id),
                        t,
                        worst,
                        need,
                        ((float(at[0][0]), float(at[0][1])), (float(at[1][0]), float(at[1][1]))),
                    )
                )
    conflicts.sort(key=lambda c: c.time)
    return FleetReport(MappingProxyType(reports), tuple(conflicts), best)
