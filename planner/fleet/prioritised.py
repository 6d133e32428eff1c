"""Fleets: many robots in one environment, planned one after another, conflict-free by construction.

A fleet (``examples/FORMAT.md``, "Fleets") is a workspace, obstacles and robots, each with its own
size, speed, start and goal. :func:`plan_fleet` plans them by **prioritised planning**: in priority
order, each robot is planned by the single-robot planner (:func:`planner.plan`, earliest arrival)
against the obstacles *and* the robots planned before it, each of which is a moving disc following
its plan (the format's ``trajectory`` motion) — standing at its start until it leaves and at its
goal for good once it arrives. The disc of robot ``h`` as robot ``i`` sees it has radius
``radius_h + max(0, clearance_h - clearance_i)``, so that keeping ``radius_i + clearance_i`` from it
is keeping the fleet's separation ``radius_h + radius_i + max(clearance_h, clearance_i)``.

The robots not planned yet stand at their starts (the format: a robot occupies its start until it
departs). A robot whose plan comes within the separation of such a start is planned again with
those robots standing there for good, as revised prioritised planning does (Čáp et al. 2015),
which is what keeps a later robot's start free until it sets off. Where it cannot keep clear — its
goal is such a start (robots trading places), or no plan does — it plans through them, and the
robot standing there must then leave in time: its own plan, made later against this one, either
does or fails. When the single-robot planner finds no plan because it cannot stand aside (it bends
only at obstacle corners and at waiting places beside the movers' bands), the robot is routed
through a *refuge* (:mod:`planner.fleet.refuges`): a place beside its way that no earlier robot passes,
where it waits until the way is free. And since the single-robot planner does not judge
what happens after arrival while a fleet does (a parked robot still occupies its goal), a robot
whose goal an earlier robot passes after it would arrive is made to arrive later: it waits at its
start or at a refuge first (:meth:`_Planner.via_refuge`).

All robots of one size share one prepared static map (:func:`planner.prepare`); the moving discs are
per query. On a large map (:data:`AHEAD_FROM` circles) the robots' plans alone, static searches
that the kernel runs without the GIL, are made ahead on one helper thread while the robots are
planned among each other; the helper is gone when :func:`plan_fleet` returns. When a robot
finds no plan under an order, the order is repaired: that robot moves to the front and the fleet
is planned again, for at most ``max_orders`` orders.

Guarantee
---------
Every plan returned is conflict-free by construction: each robot's plan avoids every earlier
robot's whole timed plan and every obstacle, exactly as the single-robot planner guarantees, so
:func:`planner.verify_fleet` accepts it. It is *complete only for the orders tried*: prioritised
planning can miss a fleet plan that exists (a robot planned early may take a way all later robots
need), and it is *not optimal* in makespan or in the sum of arrival times. Optimal would mean
searching all robots' timed paths jointly: continuous-time conflict-based search (CCBS, Andreychuk,
Yakovlev, Surynek, Atzmon & Stern, AIJ 2022) is optimal in the sum of costs over a graph; AA-SIPP(m)
(Yakovlev & Andreychuk 2017), the prioritised any-angle safe-interval planner this module follows,
is — like this one — fast, conflict-free and incomplete.

Errors carry the robot they are about (``robot_id``): overlapping starts (``StartBlocked``) or goals
(``GoalBlocked``) name both robots (``robot_id`` and ``obstacle_id``; robot and obstacle ids share
one namespace); a robot without a plan even alone is ``NoPath``; one without a plan among the others
under every order tried is ``NoPath`` saying so; a budget that ran out is ``BudgetExceeded``, never
``NoPath``.
"""

from __future__ import annotations

import dataclasses
import math
import threading
import time
from collections.abc import Mapping, Sequence
from concurrent.futures import Executor, Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import TYPE_CHECKING

import numpy as np

from ..budget import Budget
from ..checks import check_environment
from ..errors import BudgetExceeded, GoalBlocked, InvalidEnvironment, NoPath, PlannerError, StartBlocked
from ..geometry import TOUCH_TOL, Array, as_points, point_segment_distance
from ..model import Circle, Environment, Obstacle, Plan, Point, Robot, Wait, Workspace
from ..motion import Trajectory
from .refuges import refuge_points
from .verify import FleetMember

if TYPE_CHECKING:
    from .. import Prepared

__all__ = [
    "FleetRobot",
    "Fleet",
    "FleetPlan",
    "check_fleet",
    "plan_fleet",
    "separation",
    "simplify_rows",
    "last_visit",
    "latest_visit",
    "DEFAULT_TIME_BUDGET",
    "MAX_ORDERS",
    "AHEAD_FROM",
    "REFUGES",
]

DEFAULT_TIME_BUDGET = 10.0
"""Seconds a whole fleet may take by default."""

MAX_ORDERS = 8
"""Priority orders tried at most (the given one and up to seven repairs)."""

REFUGES = 3
"""Refuges tried at most per robot and order."""

SIMPLIFY = 0.02
"""How far (as a fraction of the separation) a robot's disc may follow a simplified plan; the disc
grows by as much (see :func:`simplify_rows`)."""

AHEAD_FROM = 1_000
"""Circles of a prepared map from which :func:`plan_fleet` plans the robots alone ahead, on a
helper thread (:meth:`_Planner.plan_ahead`): the fleet of 50 among 1,000 obstacles (3,515 circles)
took 300-330 instead of 370-410 ms; on the paper's map (50 circles) and among 100 obstacles (367)
the helper cost about what it saved, or more."""

_NEAR_CELLS = 1 << 20
"""Robot-obstacle pairs :func:`check_fleet` measures in one array (a few MB)."""

_PAIR_BLOCK = 256
"""Later robots whose distances to the earlier ones :func:`check_fleet` measures in one array."""

_MIN_DISC = TOUCH_TOL
"""Radius of a robot's disc where the separation rule gives it none (a point robot without extra
clearance): a hair larger than nothing, so the disc is a valid obstacle; conservative by 1e-6 m."""


@dataclass(frozen=True, slots=True)
class FleetRobot:
    """One robot of a fleet: ``id``, its disc and speed, ``start``, ``goal`` and ``priority``
    (lower plans first; ``None`` plans after every robot with one)."""

    id: str
    robot: Robot
    start: Point
    goal: Point
    priority: int | None = None


@dataclass(frozen=True, slots=True, eq=False)
class Fleet:
    """Several robots in one environment: shared ``obstacles`` and ``workspace``."""

    robots: tuple[FleetRobot, ...]
    obstacles: tuple[Obstacle, ...] = ()
    workspace: Workspace | None = None

    def environment(self, robot: FleetRobot) -> Environment:
        """``robot`` alone among the fleet's obstacles."""
        return Environment(robot.robot, robot.start, robot.goal, self.obstacles, self.workspace)


@dataclass(frozen=True, slots=True, eq=False)
class FleetPlan:
    """A plan per robot (``plans``, in the fleet's order of robots) and the priority ``order`` that
    produced them.

    ``stats``: ``orders`` tried, robots routed through ``refuges``, robots that planned
    ``through_starts`` of robots not yet planned, robots made to ``arrive_later`` (an earlier robot
    passed their goal after they would have arrived), and single-robot planner calls (``plans``).
    """

    plans: Mapping[str, Plan]
    order: tuple[str, ...]
    compute_ms: float = 0.0
    stats: Mapping[str, int] = field(default_factory=dict)

    @property
    def makespan(self) -> float:
        """The last arrival, seconds."""
        return max((p.duration for p in self.plans.values()), default=0.0)

    @property
    def sum_of_arrivals(self) -> float:
        """The sum of all robots' arrival times, seconds."""
        return float(sum(p.duration for p in self.plans.values()))

    def members(self, fleet: Fleet) -> list[FleetMember]:
        """The fleet's robots with their plans, as :func:`planner.verify_fleet` takes them."""
        return [FleetMember(r.id, fleet.environment(r), self.plans[r.id]) for r in fleet.robots]


def separation(a: Robot, b: Robot) -> float:
    """The distance two robots' centres keep: ``radius_a + radius_b + max(clearance_a, clearance_b)``."""
    return a.radius + b.radius + max(a.clearance, b.clearance)


def _tag(exc: PlannerError, index: int, robot: FleetRobot) -> PlannerError:
    """``exc`` about ``robot``: its id set and a robot-relative field made a path into the fleet."""
    exc.robot_id = robot.id
    if exc.field is not None and exc.field.split(".")[0].split("[")[0] in ("start", "goal", "robot"):
        exc.field = f"robots[{index}].{exc.field}"
    return exc


def check_fleet(fleet: Fleet) -> None:
    """Raise the first problem of ``fleet`` as a whole, then of each robot alone.

    Raises
    ------
    InvalidEnvironment
        No robots (``field="robots"``), a robot id used twice or also an obstacle's
        (``robots[i].id``), or a robot's own environment breaks the format.
    StartBlocked, GoalBlocked
        Two robots' starts (goals) closer than their separation: ``robot_id`` is the later robot,
        ``obstacle_id`` the earlier; or a robot's start (goal) blocked by an obstacle.
    """
    robots = fleet.robots
    if not robots:
        raise InvalidEnvironment("a fleet needs at least one robot", field="robots")
    seen: dict[str, int] = {}
    obstacle_ids = {o.id for o in fleet.obstacles}
    for j, r in enumerate(robots):
        if r.id in seen:
            raise InvalidEnvironment(
                f"robots[{j}].id {r.id!r} is not unique (robots[{seen[r.id]}] has it)",
                field=f"robots[{j}].id",
                robot_id=r.id,
            )
        if r.id in obstacle_ids:
            raise InvalidEnvironment(
                f"robots[{j}].id {r.id!r} is also an obstacle's id; robot and obstacle ids share one "
                "namespace",
                field=f"robots[{j}].id",
                robot_id=r.id,
                obstacle_id=r.id,
            )
        seen[r.id] = j
    # The obstacles' own rules once, with the first robot; each robot's start, goal and workspace
    # against the obstacles that can be near them (the check of a large map costs more than a plan).
    boxes = np.array([o.shape.bounds for o in fleet.obstacles], dtype=np.float64).reshape(-1, 4)
    near = _near_ends(robots, boxes)
    for j, r in enumerate(robots):
        if j == 0:
            env = fleet.environment(r)
        else:
            obstacles = tuple(fleet.obstacles[i] for i in near[j])
            env = Environment(r.robot, r.start, r.goal, obstacles, fleet.workspace)
        try:
            check_environment(env)
        except PlannerError as exc:
            raise _tag(exc, j, r) from None
    # Every pair, the later robot j against each earlier i, in blocks of later robots (a block's
    # distances are one array; a fleet of thousands never needs all pairs at once).
    rad = np.array([r.robot.radius for r in robots], dtype=np.float64)
    clr = np.array([r.robot.clearance for r in robots], dtype=np.float64)
    index = np.arange(len(robots))
    for end, error in (("start", StartBlocked), ("goal", GoalBlocked)):
        pts = np.array([getattr(r, end) for r in robots], dtype=np.float64)
        for j0 in range(1, len(robots), _PAIR_BLOCK):
            upto = min(j0 + _PAIR_BLOCK, len(robots))
            p, q = pts[None, :upto], pts[j0:upto, None]  # every i below upto, every j of the block
            d = np.hypot(p[..., 0] - q[..., 0], p[..., 1] - q[..., 1])
            need = rad[None, :upto] + rad[j0:upto, None] + np.maximum(clr[None, :upto], clr[j0:upto, None])
            close = np.argwhere((d < need - TOUCH_TOL) & (index[None, :upto] < index[j0:upto, None]))
            if len(close):
                k, i = (int(x) for x in close[0])
                a, b = robots[i], robots[j0 + k]
                raise error(
                    f"robots {a.id!r} and {b.id!r} have their {end}s {float(d[k, i]):.6g} m apart, closer "
                    f"than their separation {float(need[k, i]):.6g} m",
                    robot_id=b.id,
                    obstacle_id=a.id,
                    point=getattr(b, end),
                    field=f"robots[{j0 + k}].{end}",
                )


def _near_ends(robots: Sequence[FleetRobot], boxes: Array) -> list[list[int]]:
    """For each robot, the obstacles whose bounding box (at time 0; ``boxes`` ``(n, 4)``) comes
    within its ``radius + clearance`` (and a margin) of its start or goal: the only ones that can
    block them. All robots at once, in blocks of about :data:`_NEAR_CELLS` robot-obstacle pairs."""
    out: list[list[int]] = []
    block = max(1, _NEAR_CELLS // max(len(boxes), 1))
    for j0 in range(0, len(robots), block):
        some = robots[j0 : j0 + block]
        reach = np.array([r.robot.safety for r in some], dtype=np.float64)[:, None] + 2.0 * TOUCH_TOL
        near = np.zeros((len(some), len(boxes)), dtype=bool)
        for end in ("start", "goal"):
            p = np.array([getattr(r, end) for r in some], dtype=np.float64)
            x, y = p[:, :1], p[:, 1:]
            dx = np.maximum(np.maximum(boxes[None, :, 0] - x, x - boxes[None, :, 2]), 0.0)
            dy = np.maximum(np.maximum(boxes[None, :, 1] - y, y - boxes[None, :, 3]), 0.0)
            near |= np.hypot(dx, dy) <= reach
        out += [np.flatnonzero(row).tolist() for row in near]
    return out


def _initial_order(fleet: Fleet) -> tuple[int, ...]:
    """Robots by priority (lower first; without one, after all with one), ties in fleet order."""
    robots = fleet.robots
    return tuple(
        sorted(
            range(len(robots)),
            key=lambda i: (robots[i].priority is None, robots[i].priority or 0, i),
        )
    )


def _rows(plan: Plan) -> Array:
    """A plan's waypoints as a trajectory's rows: times strictly increasing from 0.

    A row whose time is not after the last kept row's (a repeated instant) is not kept; the row
    before the next kept one says where the robot is then. The kept rows are the records of the
    running maximum of the times.

    >>> rows = [[0.0, 0.0, 0.0], [1.0, 0.0, 1.0], [1.0, 1.0, 1.0], [2.0, 1.0, 2.0]]
    >>> _rows(Plan(np.array(rows), (), "visibility", "exact")).tolist()
    [[0.0, 0.0, 0.0], [1.0, 1.0, 1.0], [2.0, 1.0, 2.0]]
    """
    w = np.asarray(plan.waypoints, dtype=np.float64).reshape(-1, 3)
    t = w[:, 2]
    keep = np.flatnonzero(np.concatenate([[True], t[1:] > np.maximum.accumulate(t)[:-1]]))
    last = np.append(keep[1:] - 1, len(w) - 1)
    rows = np.column_stack([w[last, :2], t[keep]])
    rows[0, 2] = 0.0
    return rows


def simplify_rows(rows: Array, tol: float) -> Array:
    """Rows ``x, y, t`` of a timed polyline, fewer, that stay within ``tol`` metres of it at every
    instant (Douglas–Peucker in time: a dropped row is measured against where the kept chord is
    *at its time*).

    Both motions are linear between the union of their rows' times, so their difference is too and
    its largest norm is at a row: measuring the dropped rows is exact. A robot's plan bends along
    the arcs of the exact envelopes in many short steps; its disc, grown by ``tol``, follows the
    few rows left, conservatively, and the timing layer has far fewer pieces to cut.

    >>> rows = np.array([[0.0, 0.0, 0.0], [1.0, 0.001, 1.0], [2.0, 0.0, 2.0]])
    >>> simplify_rows(rows, 0.01).tolist()
    [[0.0, 0.0, 0.0], [2.0, 0.0, 2.0]]
    """
    from .. import _kernel  # here, not at the top: the fleet's verifier imports this package

    if len(rows) <= 2 or tol <= 0.0:
        return rows
    kept: Array = rows[_kernel.simplify_timed(np.ascontiguousarray(rows, dtype=np.float64), tol)]
    return kept


def _disc(other: FleetRobot, rows: Array, viewer: Robot, *, simplify: bool = True) -> Obstacle:
    """``other`` following ``rows`` (``x, y, t``), as the moving disc ``viewer`` must avoid.

    The disc follows the rows simplified to within :data:`SIMPLIFY` of the separation and is grown
    by as much: conservative, so avoiding it still keeps the separation from the true plan.
    """
    radius = other.robot.radius + max(0.0, other.robot.clearance - viewer.clearance)
    grow = SIMPLIFY * separation(other.robot, viewer) if simplify and len(rows) > 2 else 0.0
    if grow:
        rows = simplify_rows(rows, grow)
    centre = rows[0, :2]
    disc = Circle(centre, max(radius + grow, _MIN_DISC))
    return Obstacle(other.id, disc, Trajectory.from_waypoints(centre, rows))


def _starts_near(r: FleetRobot, plan: Plan, after: Sequence[FleetRobot]) -> list[FleetRobot]:
    """The robots of ``after`` whose start ``plan``'s path comes closer to than their separation
    from ``r`` — except those whose start is at ``r``'s goal (they have to leave first)."""
    if not after:
        return []
    way = np.asarray(plan.waypoints, dtype=np.float64)[:, :2]
    (x0, y0), (x1, y1) = way.min(axis=0).tolist(), way.max(axis=0).tolist()
    box = (x0, y0, x1, y1)
    gx, gy = r.goal
    # Only starts within the path's bounding box (grown by their separation) can be near it; a
    # fleet asks this of every robot, of a few at most, so the filter is plain floats.
    near: list[FleetRobot] = []
    need: list[float] = []
    for j in after:
        d = separation(j.robot, r.robot)
        sx, sy = j.start
        if _near_box(box, sx, sy, d) and math.hypot(sx - gx, sy - gy) >= d + TOUCH_TOL:
            near.append(j)
            need.append(d)
    if not near:
        return []
    starts = np.array([j.start for j in near], dtype=np.float64)
    a, b = (way[:-1], way[1:]) if len(way) > 1 else (way, way)
    dist = point_segment_distance(starts[:, None, :], a[None, :, :], b[None, :, :]).min(axis=1)
    return [j for j, dj, nj in zip(near, dist.tolist(), need, strict=True) if dj < nj]


def _near_box(box: tuple[float, float, float, float], x: float, y: float, d: float) -> bool:
    """Is ``(x, y)`` in ``box`` (``x0, y0, x1, y1``) grown by ``d``: can it be within ``d`` of
    something inside the box?"""
    x0, y0, x1, y1 = box
    return x0 - d <= x <= x1 + d and y0 - d <= y <= y1 + d


def _standing(other: FleetRobot) -> Array:
    """Rows of a robot that stands at its start for good."""
    return np.array([[other.start[0], other.start[1], 0.0]])


def _shifted(o: Obstacle, t0: float) -> Obstacle:
    """``o`` as seen from time ``t0`` on, with ``t0`` as its new time 0 (a static one is unchanged).

    A robot that plans its way on from a refuge at time ``t0`` plans in this shifted world.
    """
    traj = o.trajectory
    if traj is None or t0 <= 0.0:
        return o
    at = traj.offset_at(t0)
    later = traj.times > t0
    times = np.concatenate([[0.0], traj.times[later] - t0])
    times.setflags(write=False)
    offsets = as_points(np.vstack([np.zeros((1, 2)), traj.offsets[later] - at]))
    return Obstacle(o.id, o.shape_at(t0), Trajectory(times, offsets, traj.tail_velocity))


def _join(first: Plan, t0: float, then: Plan, lower_bound: float | None, waited_for: str | None) -> Plan:
    """``first`` (to a place it reaches by ``t0``), a wait there until ``t0`` where it arrives
    earlier, and ``then`` (planned on from that place with ``t0`` as its time 0), as one plan."""
    rows = np.asarray(first.waypoints, dtype=np.float64)
    waits = list(first.waits)
    arrival = float(rows[-1, 2])
    if t0 > arrival:
        here = rows[-1, :2]
        rows = np.vstack([rows, [[here[0], here[1], t0]]])
        waits.append(Wait((float(here[0]), float(here[1])), arrival, t0 - arrival, waited_for))
    later = np.asarray(then.waypoints, dtype=np.float64).copy()
    later[:, 2] += t0
    rows = np.vstack([rows, later[1:]])
    rows.setflags(write=False)
    waits += [dataclasses.replace(w, t_start=w.t_start + t0) for w in then.waits]
    stats = {f"first_{k}": v for k, v in first.stats.items()} | {
        f"then_{k}": v for k, v in then.stats.items()
    }
    return Plan(
        waypoints=rows,
        waits=_merge_waits(waits),
        algorithm=then.algorithm,
        envelope=then.envelope,
        lower_bound=lower_bound,
        stats=stats,
    )


def _standing_plan(at: Point, algorithm: str, envelope: str) -> Plan:
    """The plan of a robot that has not moved yet: at ``at`` at time 0."""
    rows = np.array([[at[0], at[1], 0.0]])
    rows.setflags(write=False)
    return Plan(waypoints=rows, waits=(), algorithm=algorithm, envelope=envelope)


def last_visit(rows: Array, point: Array, distance: float) -> tuple[float, bool]:
    """The last instant a motion (rows ``x, y, t``; standing before the first row and after the
    last) is closer than ``distance`` to ``point``, and whether it is there for good.

    Exact: on each leg the squared distance is a quadratic in time; ``(-inf, False)`` if never.

    >>> rows = np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 10.0]])
    >>> last_visit(rows, np.array([5.0, 0.0]), 1.0)
    (6.0, False)
    """
    p = np.asarray(point, dtype=np.float64)
    if float(np.hypot(*(rows[-1, :2] - p))) < distance:
        return math.inf, True
    lo, hi = rows[:, :2].min(axis=0) - distance, rows[:, :2].max(axis=0) + distance
    if len(rows) < 2 or bool((p < lo).any() or (p > hi).any()):
        return -math.inf, False
    return _last_on_legs(rows[:-1], rows[1:], p, distance), False


def _last_on_legs(a: Array, b: Array, p: Array, distance: float | Array) -> float:
    """The last instant a motion along legs ``a[k] -> b[k]`` (rows ``x, y, t``) is closer than
    ``distance`` (one, or one per leg) to ``p``: on each leg the squared distance is a quadratic
    in time; ``-inf`` if never."""
    d, u = a[:, :2] - p, b[:, :2] - a[:, :2]
    qa = np.einsum("ij,ij->i", u, u)
    qb = 2.0 * np.einsum("ij,ij->i", d, u)
    qc = np.einsum("ij,ij->i", d, d) - distance * distance
    last = -math.inf
    still = qa == 0.0
    inside = still & (qc < 0.0)
    if inside.any():
        last = float(b[inside, 2].max())
    disc = qb * qb - 4.0 * qa * qc
    cut = ~still & (disc > 0.0)
    if cut.any():
        root = np.sqrt(disc[cut])
        s_hi = (-qb[cut] + root) / (2.0 * qa[cut])
        s_lo = (-qb[cut] - root) / (2.0 * qa[cut])
        hit = (s_hi > 0.0) & (s_lo < 1.0)
        if hit.any():
            t = a[cut, 2] + np.minimum(s_hi, 1.0) * (b[cut, 2] - a[cut, 2])
            last = max(last, float(t[hit].max()))
    return last


def latest_visit(motions: Sequence[Array], point: Array, distances: Sequence[float]) -> float:
    """The last instant any of ``motions`` (rows as :func:`last_visit`'s) is closer than its
    ``distances`` entry to ``point``: the largest of their :func:`last_visit` instants, in one
    vectorised pass over all their legs (a fleet's robot asks it of every earlier robot's plan).

    >>> a = np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 10.0]])
    >>> b = np.array([[0.0, 1.0, 0.0], [10.0, 1.0, 20.0]])
    >>> latest_visit([a, b], np.array([5.0, 0.0]), [1.0, 1.5])
    12.23606797749979
    >>> max(last_visit(a, np.array([5.0, 0.0]), 1.0)[0], last_visit(b, np.array([5.0, 0.0]), 1.5)[0])
    12.23606797749979
    """
    if not motions:
        return -math.inf
    p = np.asarray(point, dtype=np.float64)
    need = np.asarray(distances, dtype=np.float64)
    ends = np.array([m[-1, :2] for m in motions])
    if bool((np.hypot(ends[:, 0] - p[0], ends[:, 1] - p[1]) < need).any()):
        return math.inf
    moving = [k for k, m in enumerate(motions) if len(m) >= 2]
    if not moving:
        return -math.inf
    a = np.concatenate([motions[k][:-1] for k in moving])
    b = np.concatenate([motions[k][1:] for k in moving])
    dist = np.repeat(need[moving], [len(motions[k]) - 1 for k in moving])
    return _last_on_legs(a, b, p, dist)


def _merge_waits(waits: Sequence[Wait]) -> tuple[Wait, ...]:
    """Waits with back-to-back ones at the same place joined (the refuge's two legs meet there)."""
    out: list[Wait] = []
    for w in waits:
        if out:
            p = out[-1]
            if p.position == w.position and abs(p.t_start + p.duration - w.t_start) <= 1e-9:
                out[-1] = dataclasses.replace(p, duration=p.duration + w.duration)
                continue
        out.append(w)
    return tuple(out)


@dataclass(slots=True)
class _Attempts:
    """What one robot's attempts under one order came to."""

    timed_out: bool = False
    last: PlannerError | None = None
    refuge: bool = False
    through: bool = False
    late: bool = False


class _Planner:
    """One fleet's planning state: its maps, budget, the robots' solo plans (made when needed) and
    the discs of the plans made so far."""

    def __init__(
        self,
        fleet: Fleet,
        budget: Budget,
        maps: Mapping[tuple[float, float], Prepared],
        algorithm: str,
        envelope: str | None,
    ) -> None:
        self.fleet = fleet
        self.budget = budget
        self.maps = maps
        self.algorithm = algorithm
        self.envelope = envelope
        self._solo: dict[str, Plan] = {}
        self._ahead: dict[str, Future[Plan]] = {}
        self._count = threading.Lock()
        self.static_obstacles = not any(o.is_moving for o in fleet.obstacles)
        self._discs: dict[tuple[int, float], Obstacle] = {}
        self._rows: dict[int, tuple[Plan, Array, tuple[float, float, float, float]]] = {}
        self.calls = 0

    def plan(self, r: FleetRobot, env: Environment, robots_left: int) -> Plan:
        """One single-robot plan within this robot's share of what is left of the budget.

        ``env`` is the robot's checked environment (:func:`check_fleet`) with discs this module
        built, or with a refuge for an end (free by construction): the planner does not check it
        again.
        """
        from .. import plan

        left = self.budget.remaining()
        if left <= 0.0:
            raise BudgetExceeded("the fleet's time budget ran out")
        share = None if math.isinf(left) else max(left / max(robots_left, 1), 1e-3)
        with self._count:  # plan_ahead's thread counts too
            self.calls += 1
        # Between its own start and goal, the robot's plan alone (when nothing of the fleet's own
        # obstacles moves: a static plan) has the static path to time.
        ends = (env.start, env.goal) == (r.start, r.goal)
        alone = self._solo.get(r.id) if ends and self.static_obstacles else None
        return plan(
            env,
            algorithm=self.algorithm,
            envelope=self.envelope,
            time_budget=share,
            prepared=self.maps[(r.robot.radius, r.robot.clearance)],
            check=False,
            static_plan=alone,
        )

    def solo(self, r: FleetRobot) -> Plan:
        """``r``'s plan alone among the obstacles (its shortest path, for refuges and the lower
        bound; and the proof, where it fails, that no order can help)."""
        got = self._solo.get(r.id)
        if got is None:
            ahead = self._ahead.pop(r.id, None)
            got = ahead.result() if ahead is not None else self._alone(r)
            self._solo[r.id] = got
        return got

    def plan_ahead(self, robots: Sequence[FleetRobot], pool: Executor) -> None:
        """Plan ``robots`` alone on ``pool`` (in that order), for :meth:`solo` to take when asked.

        A robot alone on a static map is a static search, which the kernel runs without the GIL:
        on a helper thread it runs while this one plans the robots among each other (the 50-robot
        fleet's 50 searches among 1,000 obstacles took 170 of its 430 ms on one thread).
        """
        for r in robots:
            if r.id not in self._solo and r.id not in self._ahead:
                self._ahead[r.id] = pool.submit(self._alone, r)

    def _alone(self, r: FleetRobot) -> Plan:
        return self.plan(r, self.fleet.environment(r), 1)

    def rows(self, plan: Plan) -> Array:
        """``plan``'s rows as a trajectory (:func:`_rows`), made once per plan: every later robot
        asks for the rows of every earlier one."""
        return self._rows_and_box(plan)[1]

    def box(self, plan: Plan) -> tuple[float, float, float, float]:
        """The bounding box ``x0, y0, x1, y1`` of ``plan``'s positions, made once per plan."""
        return self._rows_and_box(plan)[2]

    def _rows_and_box(self, plan: Plan) -> tuple[Plan, Array, tuple[float, float, float, float]]:
        got = self._rows.get(id(plan))
        if got is None or got[0] is not plan:
            rows = _rows(plan)
            (x0, y0), (x1, y1) = rows[:, :2].min(axis=0).tolist(), rows[:, :2].max(axis=0).tolist()
            got = self._rows[id(plan)] = (plan, rows, (x0, y0, x1, y1))
        return got

    def passing(
        self, point: Point, r: FleetRobot, before: Sequence[tuple[FleetRobot, Plan]]
    ) -> tuple[list[Array], list[float]]:
        """The rows of the plans of ``before`` whose box comes within their separation from ``r``
        of ``point`` (only they can pass it), and those separations less the touching tolerance:
        what :func:`latest_visit` takes."""
        px, py = point
        motions: list[Array] = []
        distances: list[float] = []
        for h, p in before:
            d = separation(h.robot, r.robot) - TOUCH_TOL
            if _near_box(self.box(p), px, py, d):
                motions.append(self.rows(p))
                distances.append(d)
        return motions, distances

    def disc(self, h: FleetRobot, plan: Plan, viewer: Robot) -> Obstacle:
        """Robot ``h`` following ``plan`` as ``viewer`` must avoid it (made once per plan and
        clearance: every later robot of a size sees the same disc)."""
        key = (id(plan), viewer.clearance)
        got = self._discs.get(key)
        if got is None:
            got = self._discs[key] = _disc(h, self.rows(plan), viewer)
        return got

    def plan_robot(
        self,
        r: FleetRobot,
        before: Sequence[tuple[FleetRobot, Plan]],
        after: Sequence[FleetRobot],
        attempts: _Attempts,
    ) -> Plan | None:
        """``r``'s plan among the robots planned ``before`` it and those still standing ``after``;
        ``None`` (with ``attempts`` saying why) when every attempt failed.

        First among the earlier robots alone; if that plan comes within the separation of a later
        robot's start (other than one at ``r``'s goal, which must leave first), again with those
        standing there, and the first plan only where that fails (they must then leave in time).

        A plan near a start mostly follows ``r``'s shortest path there, so the starts that path
        comes near are tried standing first: a plan among them that comes near no other start is
        taken, and the robot is planned once instead of twice (three robots of the paper's
        10-robot fleet). Otherwise the steps above are taken. (Not when the fleet's obstacles
        move: the plan alone is then a timed plan, as dear as the one it would spare.)
        """
        fleet = self.fleet
        base = fleet.obstacles + tuple(self.disc(h, p, r.robot) for h, p in before)
        env = dataclasses.replace(fleet.environment(r), obstacles=base)
        left = 1 + len(after)
        got: Plan | None = None
        # (Only when the fleet's own obstacles stand still: the plan alone is then a static one,
        # a fraction of a plan among the others; among movers it would be one more timed plan.)
        guess = _starts_near(r, self.solo(r), after) if after and self.static_obstacles else []
        if guess:
            got = self._try(r, self._with_standing(env, r, guess), left, attempts)
            if got is not None and _starts_near(r, got, [j for j in after if j not in guess]):
                got = None  # it went another way, near other starts
        if got is None:
            if not before and r.id in self._solo:
                got = self._solo[r.id]  # nothing else in its way: its plan alone
            else:
                got = self._try(r, env, left, attempts)
            near = _starts_near(r, got, after) if got is not None else []
            if near:
                kept = self._try(r, self._with_standing(env, r, near), left, attempts)
                attempts.through = kept is None
                got = kept or got
        if got is None and before:
            got = self.via_refuge(r, before, base, left, attempts, not_before=-math.inf)
        if got is None:
            return None
        # The single-robot planner does not judge what happens after arrival; a fleet does: a
        # robot parked at its goal must not be in the way of an earlier robot passing it later.
        motions, distances = self.passing(r.goal, r, before)
        park = latest_visit(motions, np.asarray(r.goal, dtype=np.float64), distances)
        if got.duration >= park:
            return got
        if math.isinf(park):  # an earlier robot parks at this goal: never free (check_fleet forbids it)
            return None
        attempts.late = True
        return self.via_refuge(r, before, base, left, attempts, not_before=park)

    @staticmethod
    def _with_standing(env: Environment, r: FleetRobot, robots: Sequence[FleetRobot]) -> Environment:
        """``env`` with ``robots`` standing at their starts for good, as ``r`` must avoid them."""
        if not robots:
            return env
        standing = tuple(_disc(j, _standing(j), r.robot) for j in robots)
        return dataclasses.replace(env, obstacles=env.obstacles + standing)

    def _try(self, r: FleetRobot, env: Environment, left: int, attempts: _Attempts) -> Plan | None:
        try:
            return self.plan(r, env, left)
        except (NoPath, StartBlocked, GoalBlocked) as exc:
            attempts.last = exc
        except BudgetExceeded as exc:  # a search cap too: no proof, so never reported as no_path
            attempts.timed_out, attempts.last = True, exc
            if self.budget.expired():
                raise
        return None

    def via_refuge(
        self,
        r: FleetRobot,
        before: Sequence[tuple[FleetRobot, Plan]],
        base: tuple[Obstacle, ...],
        left: int,
        attempts: _Attempts,
        *,
        not_before: float,
    ) -> Plan | None:
        """``r`` to a refuge beside its way (or kept at its start), waiting there, then on to its
        goal, arriving no earlier than ``not_before`` (when the last earlier robot has passed it).

        Leaving the refuge at ``t0`` with ``t0 + |refuge - goal| / speed >= not_before`` arrives in
        time, since no plan is faster than the straight line. The joined plan is checked by
        :func:`planner.verify` against the robot's obstacles and discs (the wait in between is
        new), and dropped if it is not valid.
        """
        from ..verify import verify

        solo = self.solo(r)
        avoid = [
            (np.asarray(p.waypoints, dtype=np.float64)[:, :2], separation(h.robot, r.robot))
            for h, p in before
        ]
        spots = refuge_points(
            np.asarray(solo.waypoints, dtype=np.float64)[:, :2],
            start=np.asarray(r.start, dtype=np.float64),
            goal=np.asarray(r.goal, dtype=np.float64),
            safety=r.robot.safety,
            separation=max(d for _, d in avoid),
            avoid=avoid,
            obstacles=self.fleet.obstacles,
            workspace=self.fleet.workspace,
            count=REFUGES,
        )
        env = dataclasses.replace(self.fleet.environment(r), obstacles=base)
        goal = np.asarray(r.goal, dtype=np.float64)

        def passes_last(hp: tuple[FleetRobot, Plan]) -> float:
            return last_visit(self.rows(hp[1]), goal, separation(hp[0].robot, r.robot) - TOUCH_TOL)[0]

        blame = max(before, key=passes_last)[0].id
        places: list[Point] = ([r.start] if math.isfinite(not_before) else []) + spots
        for spot in places:
            if spot == r.start:
                first: Plan | None = _standing_plan(r.start, self.algorithm, solo.envelope)
            else:
                first = self._try(r, dataclasses.replace(env, goal=spot), left, attempts)
            if first is None:
                continue
            reach = float(np.hypot(*(goal - np.asarray(spot)))) / r.robot.speed
            t0 = max(first.duration, not_before - reach + 1e-9)
            later = tuple(_shifted(o, t0) for o in base)
            then = self._try(r, dataclasses.replace(env, start=spot, obstacles=later), left, attempts)
            if then is None:
                continue
            joined = _join(first, t0, then, solo.lower_bound, blame)
            if joined.duration >= not_before and verify(env, joined).ok:
                attempts.refuge = spot != r.start
                return joined
        return None


def _prepare_maps(
    fleet: Fleet,
    budget: Budget,
    given: Mapping[tuple[float, float], Prepared] | None,
    algorithm: str,
    envelope: str | None,
) -> dict[tuple[float, float], Prepared]:
    """One prepared static map per robot size (``radius``, ``clearance``), reusing ``given`` ones."""
    from .. import prepare

    maps = dict(given or {})
    for j, r in enumerate(fleet.robots):
        key = (r.robot.radius, r.robot.clearance)
        if key not in maps:
            try:
                left = budget.remaining()
                maps[key] = prepare(
                    fleet.environment(r),
                    algorithm=algorithm,
                    envelope=envelope,
                    time_budget=None if math.isinf(left) else max(left, 1e-3),
                    check=False,  # check_fleet did
                )
            except PlannerError as exc:
                raise _tag(exc, j, r) from None
    return maps


def plan_fleet(
    fleet: Fleet,
    *,
    algorithm: str = "visibility",
    envelope: str | None = None,
    time_budget: float | None = DEFAULT_TIME_BUDGET,
    max_orders: int = MAX_ORDERS,
    prepared: Mapping[tuple[float, float], Prepared] | None = None,
    check: bool = True,
) -> FleetPlan:
    """Plan every robot of ``fleet`` by prioritised planning (see the module docstring).

    Parameters
    ----------
    fleet:
        The robots, obstacles and workspace.
    algorithm, envelope:
        The single-robot planner each robot is planned with (as :func:`planner.plan`).
    time_budget:
        Seconds for the whole fleet (``None``: unlimited): preparing, every robot, every repair.
        Each robot's planner call gets what is left divided by the robots still to plan.
    max_orders:
        Priority orders tried at most, the first included (``>= 1``).
    prepared:
        Static maps already prepared (:func:`planner.prepare` of the fleet's obstacles and
        workspace), keyed by the robot size ``(radius, clearance)`` they were prepared for; the
        others are prepared here, one per size.
    check:
        ``False``: the caller has run :func:`check_fleet` on ``fleet`` already.

    Returns
    -------
    FleetPlan
        A plan for every robot, together conflict-free; ``compute_ms`` is this call's wall time.

    Raises
    ------
    InvalidEnvironment, StartBlocked, GoalBlocked
        From :func:`check_fleet`, naming the robot(s) and the field.
    NoPath
        A robot has no plan even alone (``robot_id``), or none among the others under any of the
        orders tried (the message says which, and that prioritised planning is not complete).
    BudgetExceeded
        ``time_budget`` ran out (``robot_id``: the robot being planned then), or a robot's search
        stopped at its work cap under every order.
    """
    started = time.perf_counter()
    if max_orders < 1:
        raise ValueError("max_orders must be at least 1")
    if check:
        check_fleet(fleet)
    budget = Budget(time_budget)
    robots = fleet.robots
    planner_ = _Planner(
        fleet, budget, _prepare_maps(fleet, budget, prepared, algorithm, envelope), algorithm, envelope
    )
    order = _initial_order(fleet)
    if not (planner_.static_obstacles and _long_searches(planner_.maps)):
        return _plan_orders(fleet, planner_, order, max_orders, budget, started)
    pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="detour-fleet-alone")
    try:
        planner_.plan_ahead([robots[i] for i in order[:-1]], pool)  # the robots that guess from them
        return _plan_orders(fleet, planner_, order, max_orders, budget, started)
    finally:
        pool.shutdown(wait=True, cancel_futures=True)  # nothing of this call runs on after it


def _long_searches(maps: Mapping[tuple[float, float], Prepared]) -> bool:
    """Do static searches on these maps take milliseconds: has one :data:`AHEAD_FROM` circles?"""
    return any(getattr(m.static_map, "node_count", 0) >= AHEAD_FROM for m in maps.values())


def _plan_orders(
    fleet: Fleet, planner_: _Planner, order: tuple[int, ...], max_orders: int, budget: Budget, started: float
) -> FleetPlan:
    """:func:`plan_fleet`'s loop over priority orders, from ``order``."""
    robots = fleet.robots
    index = {r.id: i for i, r in enumerate(robots)}
    tried: set[tuple[int, ...]] = set()
    stats = {"orders": 0, "refuges": 0, "through_starts": 0, "arrive_later": 0}
    while True:
        tried.add(order)
        stats["orders"] += 1
        done: list[tuple[FleetRobot, Plan]] = []
        failed: tuple[int, _Attempts] | None = None
        refuges = through = later = 0
        for k, i in enumerate(order):
            r = robots[i]
            attempts = _Attempts()
            try:
                got = planner_.plan_robot(r, done, [robots[j] for j in order[k + 1 :]], attempts)
            except BudgetExceeded as exc:
                raise _tag(_budget_error(exc, budget), i, r) from None
            except PlannerError as exc:  # its solo plan, which a refuge needs, has none: no order helps
                raise _tag(exc, i, r) from None
            if got is None:
                failed = (k, attempts)
                break
            done.append((r, got))
            refuges += attempts.refuge
            through += attempts.through
            later += attempts.late
        if failed is None:
            stats["refuges"], stats["through_starts"], stats["arrive_later"] = refuges, through, later
            stats["plans"] = planner_.calls
            plans = {r.id: p for r, p in done}
            return FleetPlan(
                plans=MappingProxyType({r.id: plans[r.id] for r in robots}),
                order=tuple(robots[i].id for i in order),
                compute_ms=(time.perf_counter() - started) * 1000.0,
                stats=MappingProxyType(stats),
            )
        k, attempts = failed
        i = order[k]
        try:  # a robot without a plan even alone: no order can help
            planner_.solo(robots[i])
        except BudgetExceeded as exc:
            raise _tag(_budget_error(exc, budget), i, robots[i]) from None
        except PlannerError as exc:
            raise _tag(exc, i, robots[i]) from None
        repaired = (i, *(j for j in order if j != i))
        if k == 0 or repaired in tried or len(tried) >= max_orders:
            raise _tag(_failure(robots[i], attempts, len(tried)), index[robots[i].id], robots[i])
        order = repaired


def _budget_error(exc: BudgetExceeded, budget: Budget) -> BudgetExceeded:
    """The fleet's own timeout when its budget ran out, else the robot's (a search cap, say)."""
    if budget.expired() or budget.remaining() <= 0.0:
        return BudgetExceeded(f"the fleet's time budget of {budget.seconds:g} s ran out")
    return exc


def _failure(r: FleetRobot, attempts: _Attempts, orders: int) -> PlannerError:
    """The error of a robot that found no plan under the last of ``orders`` orders."""
    tried = f"under the {orders} priority order{'s' if orders > 1 else ''} tried"
    if attempts.timed_out:
        return BudgetExceeded(
            f"robot {r.id!r}: the search stopped before it was done {tried} "
            f"({attempts.last.message if attempts.last else 'no detail'}); a fleet plan may exist"
        )
    why = f" ({attempts.last.message})" if attempts.last is not None else ""
    return NoPath(
        f"robot {r.id!r} has a plan alone but none that keeps clear of the robots planned before "
        f"it, {tried}{why}; prioritised planning is not complete, so a fleet plan may still exist"
    )
