"""The ``visibility`` planner: exact shortest paths around polygonal envelopes, prepared once.

:func:`prepare` (:mod:`planner.staticmap`) turns the static obstacles of an environment into an
immutable :class:`StaticMap`: the union of their envelopes as oriented rings, the rings' convex
vertices (the only points where a shortest path can bend), a grid index over the ring edges
(:mod:`planner.visgraph`), a tangent-direction index (:mod:`planner.tangents`) and a lazily
filled cache of vertex neighbours. :func:`shortest_path` answers a (start, goal) query with A*.

Search
------
Vertices are expanded lazily: a vertex's successors are computed when A* pops it, and only along
*taut* edges. At a ring vertex ``u`` with neighbours ``a`` (before) and ``b`` (after) on its ring,
a shortest path can only pass tangentially: its direction lies in the cone ``T(u)`` between
``u - a`` and ``b - u`` while wrapping ``u`` counter-clockwise (obstacle on its left, ``sigma =
+1``), or in ``-T(u)`` wrapping clockwise (``sigma = -1``), and it turns towards the obstacle. So an
edge ``u -> v`` is used only when it is tangent at both ends (bitangent), it leaves ``u`` turning
the same way it arrived, and ``u``'s ring neighbours lie on the obstacle side. Candidate ``v`` are
found through an index of the cones' directions (an edge's direction must lie in the cones of both
ends), so an expansion only looks at the vertices whose tangent points the right way. The
heuristic is the Euclidean distance to the goal (admissible and consistent), so A* returns a
shortest path.

Visibility is checked lazily: near successors of a convex chain in one batch when its cones are
computed, everything else (far successors, edges from the start and to the goal) only when the
edge reaches the top of the heap, in small batches. A cone's far band is not even computed until a
lower bound on the ``f`` of anything in it comes up; for cones pointing away from the goal it
never does.

Guarantees
----------
The path is a shortest path for the polygonal envelopes (optimal up to the geometric tolerance);
envelopes are outer approximations of the true forbidden regions (see :mod:`planner.envelopes`),
so the path is safe, and with exact envelopes it is at most :data:`~planner.envelopes.PATH_LENGTH_BOUND`
(< 0.1 %) longer than the true shortest path. Envelopes are built at ``safety - tol`` so that two
envelopes that exactly touch (a gap of exactly ``2 (radius + clearance)``) stay apart and the gap
stays passable; a path may come within ``2 tol`` (about ``1e-9`` of the scene's size, far below the
format's 1e-6 m touching tolerance) of the exact clearance.

Start or goal inside an envelope
--------------------------------
The exact envelope overshoots the true offset by up to ``s (1 / cos(delta / 2) - 1)`` at arcs, so a
valid start (at least ``s`` from every obstacle) may lie just inside it. A segment from such a point
is allowed when its part inside the envelope keeps at least ``min(s, d0) - tol`` from every true
obstacle shape (``d0``: the point's own clearance) and the rest is free as usual; such a start
connects to the vertices within a few ``s`` in any direction. The same holds for a goal. A start
closer than ``s`` (refused by :func:`planner.plan` as ``StartBlocked``) may thus back away without
ever getting closer; a start walled in raises :class:`NoPath`.

Workspace
---------
The robot's centre must stay inside the workspace box: vertices outside it are dropped, and since
the box is convex a segment between two points inside stays inside. Where an envelope meets the
box the free space has a convex corner, where shortest paths never bend, so no vertex is missing.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from .budget import Budget
from .errors import NoPath
from .geometry import Array, as_points
from .model import Environment, Plan
from .staticmap import StaticMap, prepare
from .tangents import BLOCKED, FREE

__all__ = ["StaticMap", "prepare", "shortest_path", "plan_visibility", "path_plan"]


# --- queries ----------------------------------------------------------------------------------------


def shortest_path(
    m: StaticMap,
    start: Array | Sequence[float],
    goal: Array | Sequence[float],
    *,
    budget: Budget | None = None,
) -> tuple[Array, dict[str, int]]:
    """Shortest path from ``start`` to ``goal`` around the prepared envelopes (A*).

    Parameters
    ----------
    m:
        The prepared map.
    start, goal:
        Points ``(2,)`` in metres.
    budget:
        Checked cooperatively in the search loop.

    Returns
    -------
    points, stats
        ``(k, 2)`` path points from start to goal (``k >= 2``, or ``1`` when start equals goal)
        and search statistics ``vertices``, ``expansions``, ``visibility_checks``.

    Raises
    ------
    NoPath
        The goal cannot be reached (walled in, truly blocked, or outside the workspace).
    BudgetExceeded

    Notes
    -----
    Optimal for the polygonal envelopes (module docstring): the Euclidean heuristic is consistent,
    taut pruning keeps every shortest path, and every edge is checked before it is pushed.
    """
    s = np.asarray(start, dtype=np.float64).reshape(2)
    t = np.asarray(goal, dtype=np.float64).reshape(2)
    n = len(m.vertices)
    stats = {"vertices": n, "expansions": 0, "visibility_checks": 0}
    checks_before = m._checks[0]
    if not (m.in_workspace(s) and m.in_workspace(t)):
        raise NoPath("start or goal lies outside the workspace", point=(float(s[0]), float(s[1])))
    if s[0] == t[0] and s[1] == t[1]:
        return as_points([s]), stats
    s_in, t_in = (bool(x) for x in m.index.inside(np.vstack((s, t))))
    xy = m._xy
    sx, sy = float(s[0]), float(s[1])
    gx, gy = float(t[0]), float(t[1])
    start_node, goal_node = n, n + 1
    n_bands = m.band_count
    assert n_bands <= _BANDS
    best = [math.inf] * (n + 2)  # lowest g of a checked edge into each node
    done = [False] * (n + 2)
    parent = [-1] * (n + 2)
    sigma = [0] * (n + 2)
    # Entries: f, g, node, parent, sigma, j. j = -1: a checked edge; j >= 0: an unchecked edge
    # from the parent's cone (2 * (_BANDS * its index there + band) + 1 if clockwise); j = -2: an
    # unchecked edge from the start or to the goal; j <= -3: far band b >= 1 of the node's cone,
    # deferred (j = -3 - 2 (b - 1) - 1 if clockwise). Unchecked edges are checked in batches at
    # the top.
    heap: list[tuple[float, float, int, int, int, int]] = []
    direct = math.hypot(gx - sx, gy - sy)
    heap.append((direct, direct, goal_node, start_node, 0, -2))
    ok, sig = m._tangent(np.arange(n), m.vertices - s)
    sig = sig.astype(np.int64)
    if s_in:
        # A start inside an arc's overshoot leaves through a nearby vertex in any direction, and
        # that vertex may then be wrapped either way (sigma 0).
        near = np.hypot(*(m.vertices - s).T) <= _ESCAPE * m.safety
        sig[near & ~ok] = 0
        ok |= near
    for v, sv in zip(np.flatnonzero(ok).tolist(), sig[ok].tolist(), strict=True):
        x, y = xy[v]
        g = math.hypot(x - sx, y - sy)
        heap.append((g + math.hypot(gx - x, gy - y), g, v, start_node, sv, -2))
    heapq.heapify(heap)

    def point(node: int) -> tuple[float, float]:
        return (sx, sy) if node == start_node else ((gx, gy) if node == goal_node else xy[node])

    def relax(u: int, g: float, su: int, sc: int, band: int, d_in: tuple[float, float]) -> None:
        """Push the successors of ``u`` from one band of its cone wrapped with ``sc``."""
        ux, uy = xy[u]
        tl = m.tol * math.hypot(*d_in)
        cone = m._cone(u, sc, band)
        tag = 2 * band + (0 if sc > 0 else 1)
        step = 2 * _BANDS
        for k, v in enumerate(cone.idx):
            status = cone.status[k]
            if done[v] or status == BLOCKED:
                continue
            gv = g + cone.dist[k]
            if gv >= best[v]:
                continue
            vx, vy = xy[v]
            # Taut: leave turning the way the path wraps u.
            if su * (d_in[0] * (vy - uy) - d_in[1] * (vx - ux)) < -tl:
                continue
            fv = gv + math.hypot(gx - vx, gy - vy)
            if status == FREE:
                best[v] = gv
                heapq.heappush(heap, (fv, gv, v, u, cone.sig[k], -1))
            else:
                heapq.heappush(heap, (fv, gv, v, u, cone.sig[k], step * k + tag))

    while heap:
        if budget is not None:
            budget.check()
        f, g, u, p, su, j = heapq.heappop(heap)
        if j <= -3:
            # A far band of an expanded vertex's cone, deferred until its lower bound on f came
            # up: most far bands (pointing away from the goal) never do. The next band waits
            # behind its own (larger) bound.
            px, py = point(p)
            band, cw = (-3 - j) // 2 + 1, (-3 - j) % 2
            sc = -1 if cw else 1
            relax(u, g, su, sc, band, (xy[u][0] - px, xy[u][1] - py))
            if band + 1 < n_bands:
                far = g + m.far_bound(u, sc, (gx, gy), band + 1)
                heapq.heappush(heap, (far, g, u, p, su, j - 2))
            continue
        if done[u]:
            continue
        if j != -1:
            batch = [(f, g, u, p, su, j)]
            window = f + _BATCH_WINDOW * f + m.tol
            # Checked edges and deferred bands inside the window are set aside (and put back),
            # so that they do not cut the batch short.
            aside = []
            while heap and len(batch) < _BATCH and heap[0][0] <= window:
                entry = heapq.heappop(heap)
                if entry[5] == -1 or entry[5] <= -3:
                    aside.append(entry)
                elif not done[entry[2]]:
                    batch.append(entry)
            for entry in aside:
                heapq.heappush(heap, entry)
            stats["visibility_checks"] += len(batch)
            checked = _check(m, batch, start_node, goal_node, point, s_in, t_in)
            for entry, free in zip(batch, checked, strict=True):
                if entry[5] >= 0:  # remember it in the cone (for later queries too)
                    k, band, cw = entry[5] // (2 * _BANDS), (entry[5] // 2) % _BANDS, entry[5] % 2
                    m._cones[(entry[3], -1 if cw else 1, band)].status[k] = FREE if free else BLOCKED
                if free and entry[1] < best[entry[2]]:
                    best[entry[2]] = entry[1]
                    heapq.heappush(heap, entry[:5] + (-1,))
            continue
        done[u] = True
        parent[u] = p
        sigma[u] = su
        if u == goal_node:
            break
        stats["expansions"] += 1
        ux, uy = xy[u]
        px, py = point(p)
        d_in = (ux - px, uy - py)
        to_goal = (gx - ux, gy - uy)
        toward_goal = su == 0 or m.departs(u, su, to_goal, d_in)
        if toward_goal or (t_in and math.hypot(*to_goal) <= _ESCAPE * m.safety):
            gg = g + math.hypot(gx - ux, gy - uy)
            if gg < best[goal_node]:
                heapq.heappush(heap, (gg, gg, goal_node, u, 0, -2))
        for sc in (su,) if su != 0 else (1, -1):
            relax(u, g, su, sc, 0, d_in)
            if n_bands > 1:
                far = g + m.far_bound(u, sc, (gx, gy), 1)
                heapq.heappush(heap, (far, g, u, p, su, -3 if sc > 0 else -4))
    stats["visibility_checks"] += m._checks[0] - checks_before
    if not done[goal_node]:
        raise NoPath(
            "the goal cannot be reached: every way is blocked by obstacles' envelopes",
            point=(gx, gy),
        )
    chain = [goal_node]
    while chain[-1] != start_node:
        chain.append(parent[chain[-1]])
    return as_points([point(v) for v in reversed(chain)]), stats


_ESCAPE = 3.0
"""A start (goal) inside an envelope's overshoot connects to vertices within this many safety
distances in any direction (the segment's clearance is then checked against the true shapes)."""

_BANDS = 64
"""Cone bands fit in a heap entry's tag (bands double in width, so 64 is never reached)."""

_BATCH = 64
_BATCH_WINDOW = 0.05
"""Unchecked edges are checked together: up to ``_BATCH`` of them from the top of the heap whose
``f`` is within ``_BATCH_WINDOW`` (relative) of the first (a few speculative checks for far fewer
numpy calls)."""


def _check(
    m: StaticMap,
    batch: list[tuple[float, float, int, int, int, int]],
    start_node: int,
    goal_node: int,
    point: Any,
    s_in: bool,
    t_in: bool,
) -> list[bool]:
    """Check the edges of heap entries ``batch``; record cone edges' results in their cones."""
    free = [False] * len(batch)
    plain: list[int] = []
    for i, (_, _, v, p, _, _) in enumerate(batch):
        a_in = s_in and p == start_node
        b_in = t_in and v == goal_node
        if a_in or b_in:
            a = np.asarray(point(p))
            b = np.asarray(point(v))
            free[i] = bool(m._free(a[None, :], b[None, :], a_in, b_in)[0])
        else:
            plain.append(i)
    if plain:
        a = np.array([point(batch[i][3]) for i in plain])
        b = np.array([point(batch[i][2]) for i in plain])
        blocked = m.index.blocked(a, b).tolist()
        for i, bl in zip(plain, blocked, strict=True):
            free[i] = not bl
    return free


def plan_visibility(
    env: Environment,
    *,
    envelope: str = "exact",
    budget: Budget | None = None,
    static_map: StaticMap | None = None,
) -> Plan:
    """Plan with the visibility planner: the shortest static path, timed if obstacles move.

    A static environment's plan drives the shortest path at robot speed without waits
    (``lower_bound`` = its duration). With moving obstacles the prepared map and the path go to
    :func:`planner.timing.plan_timed`.

    Raises
    ------
    NoPath, BudgetExceeded, InvalidEnvironment

    ``static_map`` is ``prepare(...)`` of ``env``'s static obstacles, reused across queries.
    """
    if static_map is None:
        static_map = prepare(
            env.obstacles, env.robot, envelope=envelope, workspace=env.workspace, budget=budget
        )
    path, stats = shortest_path(static_map, env.start, env.goal, budget=budget)
    if env.moving_obstacles:
        from .sipp import plan_timed

        budget = budget or Budget(None)
        return plan_timed(env, static_map, path, envelope=envelope, budget=budget, stats=stats)
    return path_plan(path, env.robot.speed, envelope=envelope, stats=stats)


def path_plan(path: Array, speed: float, *, envelope: str, stats: dict[str, Any] | None = None) -> Plan:
    """A static :class:`Plan` that drives ``path`` ``(k, 2)`` at ``speed`` without waits."""
    pts = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    if len(pts) == 1:
        pts = np.vstack((pts, pts))
    steps = np.hypot(*np.diff(pts, axis=0).T)
    times = np.r_[0.0, np.cumsum(steps)] / speed
    waypoints = np.column_stack((pts, times))
    waypoints.setflags(write=False)
    length = float(steps.sum())
    return Plan(
        waypoints=waypoints,
        waits=(),
        algorithm="visibility",
        envelope=envelope,
        lower_bound=length / speed,
        stats=dict(stats or {}),
    )
