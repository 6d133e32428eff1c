"""The paper's *waiting time concept* for moving obstacles, and partially dynamic environments.

For each leg of the static path, from the current point ``S`` towards the leg's end ``T``
(steps 1–10, Figure 5):

1–2. the robot's line ``S -> T`` and the obstacle's path line (its current straight piece) meet at
     the *imaginary intersection point* ``X``;
3.   the robot needs ``|SX| / speed`` to get there;
4.   the obstacle's envelope at that instant: if it does not interfere with ``S -> T`` the obstacle
     is *irrelevant* and the robot goes straight;
5.   otherwise the *relevant vertex* is the envelope vertex farthest from the obstacle's target;
6.   a line through it parallel to the obstacle's path meets the robot's line at ``X_ip1``;
7.   the time the relevant vertex needs to reach ``X_ip1`` ends the robot's wait;
8.   the waiting position ``P`` is where the robot's line first meets the envelope at that instant,
     so the robot's disc stays clear while it waits (its centre stays on the envelope's boundary);
9–10. the robot waits at ``P`` and goes on; ``P`` is the last manoeuvred point and the new start.

Several moving obstacles are taken in turn, nearest meeting first (Figure 7); static obstacles are
negotiated first by the direction concept and the waiting concept runs along that path (Figure 8):
:func:`plan_direction`, the paper's planner as :func:`planner.plan` calls it.

Departures from the paper, where its one-instant check would miss a collision (an obstacle that
touches the path before or after that instant, one that moves along the path, one that stops on
it) — the plan must still be valid:

- The timed plan is checked exactly against every moving envelope over continuous time
  (:func:`planner.timing.velocity.timeline_conflict`). If the paper's timing collides, the exact
  stop-and-go timing on the same path (:func:`planner.timing.velocity.tune_velocity`, which waits longer or
  elsewhere along the path) is used instead; the paper's computed waits are then not kept.
- If no timing along the path works and the blocking obstacle **parks** on it, the obstacle at its
  final position joins the static obstacles and the direction concept detours around it.
- If the blocking obstacle keeps **moving along the path**, the robot steps aside perpendicular to
  the obstacle's motion, out of its swept band, waits there, and resumes the direction concept from
  that point (the recovery Ge and Cui recommend, cited by the paper).
- After a bounded number of such repairs: :class:`~planner.errors.NoPath`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..budget import Budget
from ..envelopes import box_envelope
from ..errors import InvalidEnvironment, NoPath
from ..geometry import Array, convex_hull, tolerance
from ..model import Environment, Obstacle, Plan, Wait
from ..motion import Trajectory
from ..timing.movers import moving_envelopes
from ..timing.velocity import timed_waypoints, timeline_conflict, tune_velocity
from .direction import BoxMap, alternatives_of, negotiate, prepare_boxes, prepare_direction

__all__ = ["paper_timeline", "plan_direction", "plan_partially_dynamic", "relevant_wait"]

MAX_REPAIRS = 8
"""Detours and side-steps tried before giving up (see module docstring)."""


@dataclass(frozen=True, slots=True, eq=False)
class MovingBox:
    """A moving obstacle as the paper sees it: its amplified box at time 0 and its trajectory."""

    obstacle_id: str
    box: Array
    trajectory: Trajectory


def moving_boxes(env: Environment) -> list[MovingBox]:
    """The paper's boxes of ``env``'s moving obstacles."""
    out = []
    for o in env.moving_obstacles:
        assert o.trajectory is not None
        out.append(MovingBox(o.id, box_envelope(o.shape, env.robot.safety), o.trajectory))
    return out


STILL = 1e-15
"""m/s below which a mover stands still, as the compiled timing layer reads it (``kStill`` in
``kernel/moving.cpp``): within the planning horizon (1e7 s) it moves less than 1e-8 m, while the
paper's steps divide by its speed (a speed of 1e-308 m/s made a wait of 1e308 s)."""


PARALLEL = 1e-12
"""Lines within this angle (radians) of parallel are read as parallel: they would meet, if at all,
a trillion times their separation away (a velocity with a denormal component, 5e-324 m/s across
the robot's line, put the meeting at 1e324 and overflowed)."""


def _line_intersection(p: Array, r: Array, q: Array, s: Array) -> tuple[float, float] | None:
    """Parameters ``(t, u)`` with ``p + t r == q + u s``, or ``None`` for parallel lines (within
    :data:`PARALLEL`)."""
    denom = r[0] * s[1] - r[1] * s[0]
    if abs(denom) <= PARALLEL * float(np.hypot(*r)) * float(np.hypot(*s)):
        return None
    qp = q - p
    return (qp[0] * s[1] - qp[1] * s[0]) / denom, (qp[0] * r[1] - qp[1] * r[0]) / denom


def _box_interference(a: Array, b: Array, box: Array, tol: float) -> float | None:
    """Entry parameter of segment ``a -> b`` into the open box ``(4, 2)`` corners, or ``None``."""
    lo = box.min(axis=0) + tol
    hi = box.max(axis=0) - tol
    d = b - a
    t_in, t_out = 0.0, 1.0
    for k in range(2):
        if d[k] == 0.0:
            if not (lo[k] < a[k] < hi[k]):
                return None
            continue
        t1, t2 = (lo[k] - a[k]) / d[k], (hi[k] - a[k]) / d[k]
        t_in, t_out = max(t_in, min(t1, t2)), min(t_out, max(t1, t2))
    return t_in if t_in < t_out else None


def _swept_hulls(box0: Array, traj: Trajectory, t0: float, t1: float) -> list[Array]:
    """Convex regions covering every placement of the envelope ``box0`` during ``[t0, t1]``:
    for a translation along a straight piece, the hull of its two end placements."""
    hulls = []
    for piece in traj.pieces(t0, max(t1, t0)):
        end = piece.t_end if np.isfinite(piece.t_end) else piece.t_start
        a = box0 + piece.offset
        b = box0 + piece.offset + piece.velocity * (end - piece.t_start)
        hulls.append(convex_hull(np.vstack([a, b])))
    return hulls


def _polygon_entry(a: Array, b: Array, poly: Array, margin: float) -> float | None:
    """Entry parameter of segment ``a -> b`` into the convex polygon ``poly`` (CCW) grown by
    ``margin`` on every side, so a point before the entry is at least ``margin`` outside."""
    e0 = poly
    edge = np.roll(poly, -1, axis=0) - e0
    normals = np.column_stack([edge[:, 1], -edge[:, 0]])
    lengths = np.hypot(*normals.T)
    c = np.einsum("ij,ij->i", normals, e0) + margin * lengths
    d = b - a
    t_in, t_out = 0.0, 1.0
    for n, ck in zip(normals, c, strict=True):
        num = ck - float(n @ a)
        den = float(n @ d)
        if den == 0.0:
            if num <= 0:
                return None
        elif den > 0:
            t_out = min(t_out, num / den)
        else:
            t_in = max(t_in, num / den)
    return t_in if t_in < t_out else None


def relevant_wait(
    s: Array, t: Array, t_s: float, mv: MovingBox, speed: float, tol: float
) -> tuple[Array, float, float] | None:
    """The paper's steps 1–8 for one moving obstacle on the robot's line ``s -> t`` left at ``t_s``.

    Returns
    -------
    (P, t_meet, t_clear) or None
        ``None`` when the obstacle is irrelevant. Otherwise the waiting position ``P``, the instant
        of the imaginary intersection, and the time the relevant vertex crosses the robot's line.
    """
    r = t - s
    box0 = mv.box
    ref0 = box0.mean(axis=0)  # the box envelope's centre moves like the obstacle
    traj = mv.trajectory
    best: tuple[Array, float, float] | None = None
    for piece in traj.pieces(t_s):
        w = piece.velocity
        v = float(np.hypot(*w))
        if v < STILL:  # standing (or creeping too slowly to matter, as the kernel reads it)
            continue
        start = ref0 + piece.offset
        hit = _line_intersection(s, r, start, w)  # step 2 (u: time after the piece's start)
        if hit is None:
            continue
        t_line, u = hit
        if not (0.0 <= t_line <= 1.0) or u < 0:
            continue
        t_x = t_s + t_line * float(np.hypot(*r)) / speed  # step 3
        if not (piece.t_start <= t_x <= piece.t_end):
            continue
        offset = traj.offset_at(t_x)
        box = box0 + offset  # step 4
        entry = _box_interference(s, t, box, tol)
        if entry is None:
            continue  # irrelevant at that instant
        # Step 5: the vertex farthest from the obstacle's target; for an obstacle that never stops
        # the target is at infinity along its velocity, so that is the vertex farthest behind.
        if np.isfinite(piece.t_end):
            target = ref0 + traj.offset_at(piece.t_end)
            vertex = box[np.argmax(np.hypot(*(box - target).T))]
        else:
            vertex = box[np.argmin(box @ w)]
        cross = _line_intersection(s, r, vertex, w)  # step 6
        t_clear = t_x
        if cross is not None and cross[1] > 0:
            t_clear = t_x + cross[1]  # step 7: u is already in seconds (w is a velocity)
        # Step 8, made safe for the whole wait: the robot's line first meets the region the
        # envelope sweeps from now until it has crossed (the convex hull of its placements at the
        # ends of each linear piece), not just the envelope at the instant of the intersection.
        first = entry
        for sweep in [box, *_swept_hulls(box0, traj, t_s, t_clear)]:
            got = _polygon_entry(s, t, sweep, tol)
            if got is not None:
                first = min(first, got)
        p = s + r * first
        if best is None or t_x < best[1]:
            best = (p, t_x, t_clear)
    return best


def paper_timeline(
    path: Array, movers: Sequence[MovingBox], speed: float, tol: float, budget: Budget
) -> tuple[Array, tuple[Wait, ...]]:
    """Time ``path`` by the paper's waiting concept alone (no exactness guarantee; see module)."""
    rows: list[tuple[float, float, float]] = [(float(path[0][0]), float(path[0][1]), 0.0)]
    waits: list[Wait] = []
    now = 0.0
    for i in range(len(path) - 1):
        cur, end = np.asarray(path[i], dtype=np.float64), np.asarray(path[i + 1], dtype=np.float64)
        handled: set[str] = set()
        for _ in range(len(movers) + 1):
            budget.check()
            found = []
            for mv in movers:
                if mv.obstacle_id in handled:
                    continue
                got = relevant_wait(cur, end, now, mv, speed, tol)
                if got is not None:
                    found.append((got[1], mv.obstacle_id, got))
            if not found:
                break
            _, oid, (p, _, t_clear) = min(found, key=lambda f: f[0])
            handled.add(oid)
            now += float(np.hypot(*(p - cur))) / speed
            if float(np.hypot(*(p - cur))) > 0:
                rows.append((float(p[0]), float(p[1]), now))
            if t_clear > now:
                waits.append(Wait((float(p[0]), float(p[1])), now, t_clear - now, oid))
                now = t_clear
                rows.append((float(p[0]), float(p[1]), now))
            cur = p
        now += float(np.hypot(*(end - cur))) / speed
        rows.append((float(end[0]), float(end[1]), now))
    return np.array(rows), tuple(waits)


def _evade_points(p: Array, mv: MovingBox, m: BoxMap, env: Environment) -> list[Array]:
    """Points beside ``p``, just outside the band ``mv`` sweeps along its first two moving pieces."""
    pieces = [pc for pc in mv.trajectory.pieces(0.0) if np.any(pc.velocity != 0)]
    out = []
    margin = 10 * m.tol
    for pc in pieces[:2]:
        w = pc.velocity / float(np.hypot(*pc.velocity))
        n = np.array([-w[1], w[0]])
        proj = mv.box @ n + float(pc.offset @ n)
        lo, hi = float(proj.min()), float(proj.max())
        here = float(p @ n)
        for step in sorted((hi - here + margin, lo - here - margin), key=abs):
            e = p + n * step
            inside = env.workspace is None or env.workspace.contains(e)
            if inside and not m.strictly_inside(e) and len(m.interfering(p, e)[0]) == 0:
                out.append(e)
    return out


def plan_direction(
    env: Environment, *, envelope: str = "box", budget: Budget, static_map: BoxMap | None = None
) -> Plan:
    """Plan with the paper's direction concept (static) and waiting time concept (moving).

    ``static_map`` is ``prepare_direction(env)``, computed here when not given.

    Raises
    ------
    InvalidEnvironment
        ``envelope`` is not ``"box"`` (the paper encloses every obstacle in a rectangle).
    NoPath, BudgetExceeded
    """
    if envelope != "box":
        raise InvalidEnvironment(
            "the direction planner works on the paper's box envelopes only", field="planner.envelope"
        )
    return plan_partially_dynamic(env, budget, static_map or prepare_direction(env))


def plan_partially_dynamic(env: Environment, budget: Budget, static_map: BoxMap) -> Plan:
    """The paper's planner (Figure 8): direction concept for static obstacles, waiting time
    concept for moving ones, with the repairs of the module docstring.

    ``static_map`` holds the boxes of ``env``'s static obstacles (prepared once, reused).
    """
    tol = tolerance(env.extent)
    speed = env.robot.speed
    start = np.asarray(env.start, dtype=np.float64)
    goal = np.asarray(env.goal, dtype=np.float64)
    boxes = moving_boxes(env)
    movers = moving_envelopes(env, "box")
    parked: list[Obstacle] = []
    prefix: list[Array] = [start]
    stats = {"repairs": 0, "paper_timing": 0}
    first_alternatives: list[Array] | None = None
    for _ in range(MAX_REPAIRS + 1):
        m = (
            prepare_boxes([*env.static_obstacles, *parked], env.robot.safety, env.workspace, tol)
            if parked
            else static_map
        )
        origin = prefix[-1]
        if m.strictly_inside(origin) or m.strictly_inside(goal):
            break
        alts = negotiate(m, origin, goal, budget)
        if first_alternatives is None:
            first_alternatives = [np.array([*prefix[:-1], *a]) for a in alts]
        if not alts:
            break
        paths = [np.array([*prefix[:-1], *a]) for a in alts]
        if not movers:
            wps = timed_waypoints(paths[0], speed)
            return _plan(env, wps, (), first_alternatives, stats)
        wps, waits = paper_timeline(paths[0], boxes, speed, tol, budget)
        if timeline_conflict(wps, movers) is None:
            stats["paper_timing"] = 1
            return _plan(env, wps, waits, first_alternatives, stats)
        blocked: NoPath | None = None
        for path in paths:
            try:
                wps, waits = tune_velocity(path, movers, speed, tol, budget=budget)
            except NoPath as exc:
                blocked = blocked or exc
                continue
            return _plan(env, wps, waits, first_alternatives, stats)
        stats["repairs"] += 1
        assert blocked is not None
        mv = next((x for x in boxes if x.obstacle_id == blocked.obstacle_id), None)
        if mv is None:
            break
        obstacle = next(o for o in env.moving_obstacles if o.id == mv.obstacle_id)
        if np.isfinite(mv.trajectory.end_time) and obstacle.id not in {p.id for p in parked}:
            end = mv.trajectory.end_time
            parked.append(Obstacle(obstacle.id, obstacle.shape_at(end)))
            continue
        candidates = _evade_points(prefix[-1], mv, m, env)
        if not candidates:
            break
        prefix = [*prefix, candidates[0]]
    raise NoPath(
        "the direction and waiting time concepts found no valid plan",
        point=env.goal,
    )


def _plan(
    env: Environment,
    waypoints: Array,
    waits: tuple[Wait, ...],
    alternatives: list[Array] | None,
    stats: dict[str, int],
) -> Plan:
    straight = float(np.hypot(env.goal[0] - env.start[0], env.goal[1] - env.start[1]))
    return Plan(
        waypoints=waypoints,
        waits=waits,
        algorithm="direction",
        envelope="box",
        alternatives=alternatives_of(alternatives or []),
        lower_bound=straight / env.robot.speed,
        stats=dict(stats),
    )
