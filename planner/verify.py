"""An independent, exact checker of a timed plan against an environment.

:func:`verify` judges a plan by the rules of the format (``examples/FORMAT.md``) against the
obstacles' *true* shapes, not the envelopes a planner used:

- there is at least one waypoint; the first is the start at time 0, the last is the goal;
- time never runs backwards;
- between consecutive waypoints the robot either waits (same position) or moves straight at
  exactly robot speed — in particular it never jumps (movement in zero time);
- every waypoint lies in the workspace (the workspace is a box, hence convex, and legs are straight,
  so that bounds every instant);
- at every instant of every leg, moves and waits alike, the robot's centre keeps at least
  ``radius + clearance`` from every obstacle where that obstacle is at that instant.

Why it is independent
---------------------
It shares no code with the planners beyond the primitives of :mod:`planner.geometry` and the value
types (:mod:`planner.model`, :class:`planner.motion.Trajectory`): no envelopes, no visibility graph,
no planner's notion of "free". A bug in a planner's envelope or search cannot hide here.

Why it is exact (no sampling)
-----------------------------
A leg is cut at the knot times of each moving obstacle's trajectory
(:meth:`~planner.motion.Trajectory.pieces`, which includes the never-ending ``tail_velocity``). On
each piece both the robot and the obstacle move linearly, so the robot's position *relative to the
obstacle's time-0 placement*, ``r(t) = p(t) - offset(t)``, is linear in ``t``: its trace is a
segment (a point for a wait beside a static obstacle). The smallest distance over the piece is
therefore the distance from that segment to the time-0 shape, computed in closed form — a circle:
point-to-segment distance to the centre minus the radius; a polygon (convex or concave): zero if an
end of the segment is inside or the segment meets an edge, else the smallest segment-to-edge
distance. Nothing is sampled, so a collision between two knots, or during a wait, is never missed.

Tolerance
---------
A clearance counts as violated when it falls short of ``radius + clearance`` by more than ``tol``
(default :data:`~planner.geometry.TOUCH_TOL`, the format's 1e-6 m touching tolerance): touching is
allowed. Distances are *signed* (minus the depth inside an obstacle) where it matters: for a point
robot (``radius + clearance = 0``, and any size below ``tol``, which behaves like one) a distance of
0 — a plan starting on an edge, running along it, passing a corner two obstacles share — is valid,
and a leg is a collision only when it enters an obstacle's interior deeper than ``tol`` minus the
size. The depth is measured by cutting the relative trace at every boundary contact and at the feet
of the obstacle's vertices and testing the points and midpoints for strict interior
(:meth:`_Shapes.depth`); moving obstacles alike, on their relative traces.

Start and goal must match within :func:`~planner.geometry.tolerance` of the scene's extent
(1e-9 relative), and so must "the same position" of a wait. A move's speed must equal robot speed
within 1e-6 relative; its length may also be off by the geometric tolerance, which absorbs the
rounding of the times of very short legs.

Performance
-----------
Obstacles are first screened by the distance between the bounding box of each trace and the
obstacle's bounding box (a lower bound of the true distance), vectorised over all pairs; only pairs
the screen cannot rule out are measured exactly, with numpy over all their edges at once. The
smallest clearance of the report is exact too: the screen's lower bounds drive a branch and bound.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

import numpy as np
from numpy.typing import NDArray

from .geometry import (
    REL_TOL,
    TOUCH_TOL,
    Array,
    point_segment_distance,
    ray_crossings,
    segment_segment_distance,
    tolerance,
)
from .model import Circle, Environment, Obstacle, Plan

__all__ = ["Violation", "Report", "verify", "assert_valid", "SPEED_REL_TOL"]

SPEED_REL_TOL: Final = 1e-6
"""Relative tolerance of "exactly robot speed"."""

IntArray = NDArray[np.intp]
BoolArray = NDArray[np.bool_]

_PAIRS_PER_CHUNK: Final = 1 << 18  # (trace, obstacle) pairs screened at once: bounds memory
_EXACT_BATCH: Final = 4096  # pairs measured exactly at once: bounds the (pair x edge) arrays
_BOUND_BATCH: Final = 256  # pairs measured per round of the branch and bound for the minimum


@dataclass(frozen=True, slots=True)
class Violation:
    """One broken rule.

    ``kind`` is one of ``"malformed"`` (not an ``(n, 3)`` array of finite numbers), ``"empty"``,
    ``"start"``, ``"goal"``, ``"time"`` (time runs backwards), ``"speed"``, ``"teleport"`` (movement
    in zero time), ``"workspace"`` and ``"collision"``. For a collision, ``obstacle_id``, ``time``
    and ``point`` (the robot's centre) locate the worst approach of that leg to that obstacle; for
    the other kinds they locate the offending waypoint where there is one.
    """

    kind: str
    message: str
    obstacle_id: str | None = None
    time: float | None = None
    point: tuple[float, float] | None = None


@dataclass(frozen=True, slots=True)
class Report:
    """The verdict on a plan.

    ``min_clearance`` is the smallest distance, over the whole plan, from the robot's centre to an
    obstacle minus ``radius + clearance`` (negative when a collision was found; ``-(radius +
    clearance)`` when the centre enters an obstacle, or for a robot below the tolerance, which may
    touch, minus the depth it reaches inside as well); ``inf`` when there are no obstacles or no
    leg could be measured.
    """

    violations: tuple[Violation, ...]
    min_clearance: float

    @property
    def ok(self) -> bool:
        """Is the plan valid?"""
        return not self.violations


def verify(env: Environment, waypoints: Array | Plan, *, tol: float = TOUCH_TOL) -> Report:
    """Check a plan against ``env`` exactly, by the format's rules.

    Parameters
    ----------
    env:
        The environment the plan is for.
    waypoints:
        A :class:`~planner.model.Plan` (its ``waypoints`` are used) or an ``(n, 3)`` array of
        ``x, y, t`` in metres and seconds.
    tol:
        Metres a clearance may fall short of ``radius + clearance`` and still count as touching,
        and metres a waypoint may lie outside the workspace.

    Returns
    -------
    Report
        Every violation found (all of them, not just the first) and the smallest clearance.

    Notes
    -----
    See the module docstring for why this is exact and independent of the planners. A leg whose
    time runs backwards is reported as such and not measured for clearance; a single waypoint is
    measured as an instant at the start.
    """
    raw = waypoints.waypoints if isinstance(waypoints, Plan) else waypoints
    w = np.asarray(raw, dtype=np.float64)
    if w.ndim != 2 or w.shape[1] != 3:
        return Report((Violation("malformed", f"waypoints must be (n, 3) x, y, t; got {w.shape}"),), np.inf)
    if len(w) == 0:
        return Report((Violation("empty", "the plan has no waypoints"),), np.inf)
    if not np.isfinite(w).all():
        row = int(np.nonzero(~np.isfinite(w).all(axis=1))[0][0])
        return Report((Violation("malformed", f"waypoint {row} is not finite: {w[row].tolist()}"),), np.inf)

    violations = (
        _endpoint_violations(env, w) + _timing_violations(env, w) + _workspace_violations(env, w, tol)
    )
    collisions, min_distance = _clearance(env, w, tol)
    return Report(tuple(violations + collisions), min_distance - env.robot.safety)


def assert_valid(env: Environment, plan_or_waypoints: Array | Plan, *, tol: float = TOUCH_TOL) -> Report:
    """:func:`verify`, raising ``AssertionError`` listing every violation; for tests.

    Returns
    -------
    Report
        The (clean) report, so a test can go on to look at ``min_clearance``.
    """
    report = verify(env, plan_or_waypoints, tol=tol)
    if not report.ok:
        lines = "\n".join(f"  - [{v.kind}] {v.message}" for v in report.violations)
        raise AssertionError(f"plan is invalid ({len(report.violations)} violations):\n{lines}")
    return report


# --- rules on waypoints ------------------------------------------------------------------------


def _xy(p: Array) -> tuple[float, float]:
    return (float(p[0]), float(p[1]))


def _endpoint_violations(env: Environment, w: Array) -> list[Violation]:
    out: list[Violation] = []
    pos_tol = tolerance(env.extent)
    time_tol = REL_TOL * max(1.0, float(np.abs(w[:, 2]).max()))
    first, last = w[0], w[-1]
    off = float(np.hypot(first[0] - env.start[0], first[1] - env.start[1]))
    if off > pos_tol:
        out.append(
            Violation(
                "start",
                f"the plan starts at {_xy(first)}, {off:.6g} m from the start {env.start}",
                time=float(first[2]),
                point=_xy(first),
            )
        )
    if abs(first[2]) > time_tol:
        out.append(
            Violation(
                "start",
                f"the plan starts at t = {first[2]:.9g} s, not 0",
                time=float(first[2]),
                point=_xy(first),
            )
        )
    off = float(np.hypot(last[0] - env.goal[0], last[1] - env.goal[1]))
    if off > pos_tol:
        out.append(
            Violation(
                "goal",
                f"the plan ends at {_xy(last)}, {off:.6g} m from the goal {env.goal}",
                time=float(last[2]),
                point=_xy(last),
            )
        )
    return out


def _timing_violations(env: Environment, w: Array) -> list[Violation]:
    out: list[Violation] = []
    pos_tol = tolerance(env.extent)
    speed = env.robot.speed
    dist = np.hypot(*np.diff(w[:, :2], axis=0).T)
    for i in range(len(w) - 1):
        t0, t1, d = float(w[i, 2]), float(w[i + 1, 2]), float(dist[i])
        where = _xy(w[i])
        if t1 < t0:
            out.append(
                Violation(
                    "time",
                    f"leg {i}: time runs backwards from {t0:.9g} s to {t1:.9g} s",
                    time=t0,
                    point=where,
                )
            )
        elif d <= pos_tol:
            continue  # a wait (or a repeated waypoint)
        elif t1 == t0:
            out.append(
                Violation(
                    "teleport",
                    f"leg {i}: moves {d:.6g} m in zero time at t = {t0:.9g} s",
                    time=t0,
                    point=where,
                )
            )
        elif abs(d - speed * (t1 - t0)) > SPEED_REL_TOL * speed * (t1 - t0) + pos_tol:
            out.append(
                Violation(
                    "speed",
                    f"leg {i}: moves at {d / (t1 - t0):.9g} m/s, robot speed is {speed:g} m/s",
                    time=t0,
                    point=where,
                )
            )
    return out


def _workspace_violations(env: Environment, w: Array, tol: float) -> list[Violation]:
    ws = env.workspace
    if ws is None:
        return []
    out = [
        Violation(
            "workspace", f"waypoint {i} {_xy(p)} lies outside the workspace", time=float(p[2]), point=_xy(p)
        )
        for i, p in enumerate(w)
        if not ws.contains(p, tol)
    ]
    return out


# --- clearance ---------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class _Shapes:
    """The time-0 shapes as flat arrays; polygon ``j`` owns edges ``first[j] : first[j] + count[j]``."""

    obstacles: tuple[Obstacle, ...]
    lo: Array  # (m, 2) bounding boxes
    hi: Array
    is_circle: BoolArray  # (m,)
    centre: Array  # (m, 2), circles only
    radius: Array  # (m,), circles only
    first: IntArray  # (m,), polygons only
    count: IntArray
    a: Array  # (e, 2) edge starts
    b: Array  # (e, 2) edge ends

    @staticmethod
    def build(obstacles: tuple[Obstacle, ...]) -> _Shapes:
        m = len(obstacles)
        lo, hi = np.empty((m, 2)), np.empty((m, 2))
        is_circle = np.zeros(m, dtype=bool)
        centre, radius = np.zeros((m, 2)), np.zeros(m)
        first, count = np.zeros(m, dtype=np.intp), np.zeros(m, dtype=np.intp)
        edges: list[Array] = []
        n_edges = 0
        for j, o in enumerate(obstacles):
            x0, y0, x1, y1 = o.shape.bounds
            lo[j], hi[j] = (x0, y0), (x1, y1)
            if isinstance(o.shape, Circle):
                is_circle[j] = True
                centre[j], radius[j] = o.shape.center, o.shape.radius
            else:
                v = np.asarray(o.shape.vertices, dtype=np.float64)
                edges.append(v)
                first[j], count[j] = n_edges, len(v)
                n_edges += len(v)
        a = np.concatenate(edges) if edges else np.empty((0, 2))
        b = np.concatenate([np.roll(v, -1, axis=0) for v in edges]) if edges else np.empty((0, 2))
        return _Shapes(obstacles, lo, hi, is_circle, centre, radius, first, count, a, b)

    def box_gap(self, obstacle: IntArray, r0: Array, r1: Array) -> Array:
        """Distance between the bounding box of each segment and the obstacle's: a lower bound."""
        gap = np.maximum(
            np.maximum(self.lo[obstacle] - np.maximum(r0, r1), np.minimum(r0, r1) - self.hi[obstacle]), 0.0
        )
        return np.asarray(np.hypot(gap[..., 0], gap[..., 1]))

    def distance(self, obstacle: IntArray, r0: Array, r1: Array) -> Array:
        """Exact distance from each segment ``r0 r1`` to the time-0 shape of ``obstacle`` (0 inside)."""
        d = np.empty(len(obstacle))
        circ = self.is_circle[obstacle]
        if circ.any():
            j = obstacle[circ]
            d[circ] = np.maximum(
                point_segment_distance(self.centre[j], r0[circ], r1[circ]) - self.radius[j], 0.0
            )
        poly = np.nonzero(~circ)[0]
        if len(poly):
            j = obstacle[poly]
            count = self.count[j]
            starts = np.cumsum(count) - count  # where each pair's run of edges starts
            pair = np.repeat(np.arange(len(poly)), count)
            edge = self.first[j][pair] + (np.arange(len(pair)) - starts[pair])
            a, b = self.a[edge], self.b[edge]
            s0, s1 = r0[poly][pair], r1[poly][pair]
            near = np.minimum.reduceat(segment_segment_distance(s0, s1, a, b), starts)
            # An end inside means the whole segment is inside or it crosses an edge; either way 0.
            inside = (np.add.reduceat(ray_crossings(s0, a, b).astype(np.intp), starts) % 2 == 1) | (
                np.add.reduceat(ray_crossings(s1, a, b).astype(np.intp), starts) % 2 == 1
            )
            d[poly] = np.where(inside, 0.0, near)
        return d

    def depth(self, j: int, r0: Array, r1: Array) -> float:
        """How deep the segment ``r0 r1`` reaches into the interior of shape ``j`` (0 if it never
        enters; boundary contacts are depth 0). Used where a zero distance is allowed (point robots).

        A circle: exactly. A polygon: the segment is cut at every parameter where it meets an edge
        and at the feet of all vertices; the depth is the largest distance to the boundary of a
        piece's midpoint that lies inside (a lower bound of the true depth, exact where the deepest
        point is a midpoint, e.g. a segment crossing a convex polygon).
        """
        if self.is_circle[j]:
            return max(float(self.radius[j] - point_segment_distance(self.centre[j], r0, r1)), 0.0)
        sl = slice(int(self.first[j]), int(self.first[j] + self.count[j]))
        a, b = self.a[sl], self.b[sl]
        u = r1 - r0
        uu = float(u @ u)
        if uu == 0.0:
            points = r0[None, :]
        else:
            e = b - a
            denom = u[0] * e[:, 1] - u[1] * e[:, 0]
            with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
                cut = ((a[:, 0] - r0[0]) * e[:, 1] - (a[:, 1] - r0[1]) * e[:, 0]) / denom
                along = ((a[:, 0] - r0[0]) * u[1] - (a[:, 1] - r0[1]) * u[0]) / denom
            meets = np.isfinite(cut) & (along >= 0.0) & (along <= 1.0)
            ts = np.unique(np.clip(np.concatenate([[0.0, 1.0], cut[meets], (a - r0) @ u / uu]), 0.0, 1.0))
            mids = 0.5 * (ts[:-1] + ts[1:])
            points = r0 + np.concatenate([ts, mids])[:, None] * u
        inside = np.count_nonzero(ray_crossings(points[:, None, :], a, b), axis=1) % 2 == 1
        if not inside.any():
            return 0.0
        return float(point_segment_distance(points[inside][:, None, :], a, b).min(axis=1).max())

    def closest_fraction(self, j: int, r0: Array, r1: Array) -> float:
        """Where on ``r0 r1`` (fraction in ``[0, 1]``) the segment first comes closest to shape ``j``."""
        u = r1 - r0
        uu = float(u @ u)
        if uu == 0.0:
            return 0.0
        if self.is_circle[j]:
            return float(np.clip((self.centre[j] - r0) @ u / uu, 0.0, 1.0))
        sl = slice(int(self.first[j]), int(self.first[j] + self.count[j]))
        a, b = self.a[sl], self.b[sl]
        # The closest approach of a segment to an edge is at an end of the segment, at the foot of
        # an edge vertex, or where the two cross; the earliest best of those is the answer.
        e = b - a
        denom = u[0] * e[:, 1] - u[1] * e[:, 0]
        with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
            crossing = ((a[:, 0] - r0[0]) * e[:, 1] - (a[:, 1] - r0[1]) * e[:, 0]) / denom
        fractions = np.concatenate([[0.0, 1.0], (a - r0) @ u / uu, crossing[np.isfinite(crossing)]])
        fractions = np.unique(np.clip(fractions, 0.0, 1.0))
        points = r0 + fractions[:, None] * u
        dist = point_segment_distance(points[:, None, :], a, b).min(axis=1)
        inside = np.count_nonzero(ray_crossings(points[:, None, :], a, b), axis=1) % 2 == 1
        return float(fractions[int(np.argmin(np.where(inside, 0.0, dist)))])


@dataclass(frozen=True, slots=True)
class _Traces:
    """Relative traces: on ``[t0[k], t1[k]]`` of ``leg[k]`` the robot, seen from the obstacle's
    time-0 placement, runs straight from ``r0[k]`` to ``r1[k]``."""

    leg: IntArray
    r0: Array
    r1: Array
    t0: Array
    t1: Array


def _clearance(env: Environment, w: Array, tol: float) -> tuple[list[Violation], float]:
    """Collisions (the worst approach per leg and obstacle) and the smallest centre distance."""
    if not env.obstacles:
        return [], np.inf
    shapes = _Shapes.build(env.obstacles)
    safety = env.robot.safety
    if len(w) == 1:
        legs = np.zeros(1, dtype=np.intp)
        pa, pb = w[:1, :2], w[:1, :2]
    else:
        legs = np.nonzero(np.diff(w[:, 2]) >= 0)[0]  # backwards legs are reported, not measured
        pa, pb = w[legs, :2], w[legs + 1, :2]
    ta, tb = w[legs, 2], w[np.minimum(legs + 1, len(w) - 1), 2]

    state = _Scan(shapes, safety, tol)
    static = np.array([j for j, o in enumerate(env.obstacles) if o.trajectory is None], dtype=np.intp)
    if len(static) and len(legs):
        # Against a static obstacle the relative trace is the leg itself.
        traces = _Traces(legs, pa, pb, ta, tb)
        rows = max(1, _PAIRS_PER_CHUNK // len(static))
        for start in range(0, len(legs), rows):
            k = np.arange(start, min(start + rows, len(legs)))
            state.scan(traces, np.repeat(k, len(static)), np.tile(static, len(k)))
    moving = [j for j, o in enumerate(env.obstacles) if o.trajectory is not None]
    if moving and len(legs):
        traces, obstacle = _moving_traces(env, moving, legs, pa, pb, ta, tb)
        state.scan(traces, np.arange(len(obstacle)), obstacle)
    return state.violations(w), state.best


def _moving_traces(
    env: Environment, moving: list[int], legs: IntArray, pa: Array, pb: Array, ta: Array, tb: Array
) -> tuple[_Traces, IntArray]:
    """Cut every leg at each moving obstacle's knots; one relative trace per piece."""
    leg: list[int] = []
    owner: list[int] = []
    rows: list[tuple[float, float, float, float, float, float]] = []
    for i in range(len(legs)):
        t0, t1 = float(ta[i]), float(tb[i])
        a, u = pa[i], pb[i] - pa[i]
        for j in moving:
            trajectory = env.obstacles[j].trajectory
            assert trajectory is not None
            for piece in trajectory.pieces(t0, t1):
                if t1 > t0:
                    p0 = a + (piece.t_start - t0) / (t1 - t0) * u
                    p1 = a + (piece.t_end - t0) / (t1 - t0) * u
                else:  # zero duration: a repeated waypoint, or a jump (reported as a teleport)
                    p0, p1 = a, pb[i]
                q0 = p0 - piece.offset
                q1 = p1 - (piece.offset + piece.velocity * (piece.t_end - piece.t_start))
                rows.append((q0[0], q0[1], q1[0], q1[1], piece.t_start, piece.t_end))
                leg.append(i)
                owner.append(j)
    table = np.array(rows, dtype=np.float64).reshape(-1, 6)
    traces = _Traces(
        np.asarray(legs[leg], dtype=np.intp), table[:, 0:2], table[:, 2:4], table[:, 4], table[:, 5]
    )
    return traces, np.asarray(owner, dtype=np.intp)


class _Scan:
    """Exact distances of (trace, obstacle) pairs: every pair closer than ``safety - tol`` by the
    box bound, plus a branch and bound on those bounds for the overall minimum ``best``."""

    def __init__(self, shapes: _Shapes, safety: float, tol: float) -> None:
        self.shapes = shapes
        self.safety = safety
        self.limit = safety - tol
        # With safety <= tol a zero distance (touching, running along an edge, through a shared
        # corner) is allowed, so only entering an interior can violate: pairs whose boxes touch are
        # measured, and a zero distance is refined to minus the depth reached inside.
        self.signed = self.limit <= 0.0
        self.best = float("inf")
        # (leg, obstacle) -> distance, relative trace and its time span, of the worst pair
        self.worst: dict[tuple[int, int], tuple[float, Array, Array, float, float]] = {}

    def scan(self, traces: _Traces, k: IntArray, obstacle: IntArray) -> None:
        """Measure pairs ``(trace k[q], obstacle[q])``."""
        r0, r1 = traces.r0[k], traces.r1[k]
        bound = self.shapes.box_gap(obstacle, r0, r1)
        d = np.full(len(k), np.inf)
        done = np.zeros(len(k), dtype=bool)
        # every pair that might violate
        todo = np.nonzero(bound <= 0.0 if self.signed else bound < self.limit)[0]
        while True:
            for s in range(0, len(todo), _EXACT_BATCH):
                q = todo[s : s + _EXACT_BATCH]
                d[q] = self.shapes.distance(obstacle[q], r0[q], r1[q])
                if self.signed:
                    for i in q[d[q] == 0.0].tolist():
                        d[i] = -self.shapes.depth(int(obstacle[i]), r0[i], r1[i])
            if len(todo):
                done[todo] = True
                self.best = min(self.best, float(d[todo].min()))
            # Pairs whose lower bound could still beat the best so far, nearest first.
            todo = np.nonzero(~done & (bound < self.best))[0]
            if not len(todo):
                break
            if len(todo) > _BOUND_BATCH:
                todo = todo[np.argpartition(bound[todo], _BOUND_BATCH)[:_BOUND_BATCH]]
        for i in np.nonzero(d < self.limit)[0]:
            row = int(k[i])
            key = (int(traces.leg[row]), int(obstacle[i]))
            if key not in self.worst or d[i] < self.worst[key][0]:
                self.worst[key] = (float(d[i]), r0[i], r1[i], float(traces.t0[row]), float(traces.t1[row]))

    def violations(self, w: Array) -> list[Violation]:
        """One collision per (leg, obstacle), at its worst approach, in order of time."""
        out: list[tuple[float, Violation]] = []
        for (leg, j), (d, r0, r1, t0, t1) in self.worst.items():
            f = self.shapes.closest_fraction(j, r0, r1)
            t = t0 + f * (t1 - t0)
            nxt = min(leg + 1, len(w) - 1)
            a, b, ta, tb = w[leg, :2], w[nxt, :2], float(w[leg, 2]), float(w[nxt, 2])
            point = a + ((t - ta) / (tb - ta) if tb > ta else f) * (b - a)
            oid = self.shapes.obstacles[j].id
            if d < 0:  # only with point robots: a depth inside, not a distance
                message = (
                    f"leg {leg}: from t = {t:.9g} s at {_xy(point)} the robot's centre enters obstacle "
                    f"{oid!r}, {-d:.9g} m deep into its interior"
                )
            else:
                message = (
                    f"leg {leg}: at t = {t:.9g} s the robot's centre {_xy(point)} is {d:.9g} m from "
                    f"obstacle {oid!r}, closer than radius + clearance = {self.safety:.9g} m"
                )
            out.append((t, Violation("collision", message, obstacle_id=oid, time=t, point=_xy(point))))
        out.sort(key=lambda item: item[0])
        return [v for _, v in out]
