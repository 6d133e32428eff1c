"""Earliest arrival among moving obstacles: velocity tuning and safe-interval search.

Two layers, both exact in continuous time for obstacles translating piecewise-linearly:

1. **Velocity tuning** (:func:`planner.timing.tune_velocity`) of the static shortest path: the
   earliest stop-and-go timing along it.
2. **Safe-interval path planning** (SIPP, Phillips & Likhachev 2011) over the visibility graph:
   states are (vertex, safe interval); an edge is traversed at full speed with optional stops at
   its start and at points just before each swept band (the stopping points of a
   :class:`~planner.timing.Chain`), and its collision windows with every moving obstacle are
   computed analytically. A* on arrival time with the admissible heuristic
   ``|p - goal| / speed`` returns the earliest arrival over the graph.

The graph is the static map's convex envelope vertices plus start and goal, and — so that the
search can go round an obstacle that parks on the path, or step aside from one that drives along
it — the corners of the envelope box of each moving obstacle that meets the static path, at the
instants it meets it, at its knots and at rest; each expansion is offered the nearest of those.
The better of the two layers is returned, so the arrival is never later than velocity tuning's; a
search that runs out of budget returns velocity tuning's plan.

Notes
-----
Optimal among plans whose bends lie on the graph's vertices and whose stops lie on chain stopping
points; not optimal in general (time-optimal planning among moving obstacles is NP-hard in the
plane). Every returned plan is collision-free with respect to the envelopes.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from .budget import Budget
from .errors import BudgetExceeded, NoPath, SearchCapReached
from .geometry import Array, polyline_length, tolerance
from .model import Environment, Plan, Wait
from .regions import MovingEnvelope, leg_regions, moving_envelopes
from .timing import (
    Chain,
    ChainLabel,
    build_chain,
    safe_intervals,
    search_chain,
    standing_intervals,
    trace_chain,
    tune_velocity,
)

__all__ = ["plan_timed", "safe_interval_search", "side_step_points"]

MAX_EXPANSIONS = 2000
"""Expansions after which the search gives up with :class:`~planner.errors.SearchCapReached`: a
bound on work that does not depend on the machine's speed. Giving up is not a proof, so it is never
reported as ``NoPath`` (which the search raises only when its open list runs empty)."""

SEARCH_SHARE = 0.5
"""Share of the remaining budget the safe-interval search may use once velocity tuning has a plan."""

EXTRA_NEIGHBOURS = 12
"""Side-step vertices offered to each expansion: the nearest ones (all would make every expansion
build a chain per side-step vertex)."""


def side_step_points(path: Array, movers: Sequence[MovingEnvelope], margin: float) -> Array:
    """Corners of the envelope boxes of the moving obstacles that meet ``path``, at the instants
    they meet it (start, middle and end of each forbidden region), at their knots and at rest."""
    pts = []
    by_id = {mv.obstacle_id: mv for mv in movers}
    instants: dict[str, set[float]] = {}
    for a, b in zip(path[:-1], path[1:], strict=True):
        for r in leg_regions(a, b, movers):
            if r.poly is not None:
                lo, hi = float(r.poly[:, 1].min()), float(r.poly[:, 1].max())
            else:
                lo, hi = r.t_lo, (r.t_lo if not np.isfinite(r.t_hi) else r.t_hi)
            instants.setdefault(r.obstacle_id, set()).update({lo, 0.5 * (lo + hi), hi})
    for oid, times in instants.items():
        mv = by_id[oid]
        traj = mv.trajectory
        times |= {0.0, *[float(t) for t in traj.times]}
        lo, hi = mv.lo - margin, mv.hi + margin
        corners = np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])
        for t in sorted(x for x in times if math.isfinite(x)):  # a never-ending region has no end instant
            pts.append(corners + traj.offset_at(t))
    return np.vstack(pts) if pts else np.zeros((0, 2))


class _Graph:
    """Start, goal, the static map's vertices and side-step vertices, with lazy neighbours."""

    def __init__(self, static_map: Any, start: Array, goal: Array, extra: Array, workspace: Any):
        self.map = static_map
        base = np.asarray(static_map.vertices, dtype=np.float64).reshape(-1, 2)
        keep = [p for p in extra if (workspace is None or workspace.contains(p)) and static_map.point_free(p)]
        self.n_static = len(base)
        self.points = np.vstack([start[None, :], goal[None, :], base, np.array(keep).reshape(-1, 2)])
        self.extra_ids = np.arange(2 + self.n_static, len(self.points))
        self._nbrs: dict[int, list[int]] = {}

    def neighbours(self, i: int) -> list[int]:
        got = self._nbrs.get(i)
        if got is not None:
            return got
        p = self.points[i]
        if 2 <= i < 2 + self.n_static:
            static = [2 + int(j) for j in self.map.neighbours(i - 2)]
        else:
            static = [2 + int(j) for j in self.map.visible_from(p)]
        out = [j for j in static if j != i]
        extras = self.extra_ids[self.extra_ids != i]
        if len(extras):
            d = np.hypot(*(self.points[extras] - p).T)
            extras = extras[np.argsort(d, kind="stable")[:EXTRA_NEIGHBOURS]]
        for j in (1, *extras.tolist()):
            if j != i and self.map.segment_free(p, self.points[j]):
                out.append(int(j))
        self._nbrs[i] = out
        return out


def safe_interval_search(
    env: Environment,
    static_map: Any,
    movers: Sequence[MovingEnvelope],
    extra: Array,
    budget: Budget,
    tol: float,
    upper: float = np.inf,
) -> tuple[Array, tuple[Wait, ...], dict[str, int]]:
    """SIPP from ``env.start`` to ``env.goal`` (see module docstring).

    States whose optimistic arrival (arrival plus straight-line time to the goal) is not below
    ``upper`` — the arrival of a plan already in hand — are pruned.

    Raises
    ------
    NoPath
        The open list ran empty: no timed path over this graph (a proof within the graph).
    SearchCapReached
        :data:`MAX_EXPANSIONS` expansions without reaching the goal (no proof either way).
    BudgetExceeded
        The time budget ran out.
    """
    speed = env.robot.speed
    start = np.asarray(env.start, dtype=np.float64)
    goal = np.asarray(env.goal, dtype=np.float64)
    graph = _Graph(static_map, start, goal, extra, env.workspace)
    safe_cache: dict[int, list[tuple[float, float, str | None]]] = {}
    chains: dict[tuple[int, int], Chain] = {}
    vertex_safe: dict[tuple[float, float, float], tuple[tuple[float, float, str | None], ...]] = {}

    def safe(i: int) -> list[tuple[float, float, str | None]]:
        got = safe_cache.get(i)
        if got is None:
            got = safe_intervals(standing_intervals(graph.points[i], movers))
            safe_cache[i] = got
        return got

    def h(i: int) -> float:
        return float(np.hypot(*(graph.points[i] - goal))) / speed

    k0 = next((k for k, (lo, hi, _) in enumerate(safe(0)) if lo <= 0.0 <= hi), None)
    if k0 is None:
        raise NoPath("the start is inside a moving obstacle's envelope at time 0")
    # state -> (arrival, parent state, edge chain, chain labels, end label)
    best: dict[tuple[int, int], float] = {(0, k0): 0.0}
    parent: dict[
        tuple[int, int], tuple[tuple[int, int], Chain, dict[tuple[int, int], ChainLabel], ChainLabel] | None
    ] = {(0, k0): None}
    closed: set[tuple[int, int]] = set()
    heap: list[tuple[float, float, int, int]] = [(h(0), 0.0, 0, k0)]
    expansions = 0
    while heap:
        budget.check()
        _, arrival, i, k = heapq.heappop(heap)
        if (i, k) in closed:
            continue
        closed.add((i, k))
        if i == 1:
            return (
                *_reconstruct(parent, (i, k), start),
                {"expansions": expansions, "graph_vertices": len(graph.points)},
            )
        expansions += 1
        if expansions > MAX_EXPANSIONS:
            raise SearchCapReached(
                f"the safe-interval search stopped after {MAX_EXPANSIONS} expansions over "
                f"{len(graph.points)} graph vertices without reaching the goal; a plan may exist"
            )
        latest = safe(i)[k][1]
        for j in graph.neighbours(i):
            budget.check()
            chain = chains.get((i, j))
            if chain is None:
                chain = build_chain(
                    graph.points[[i, j]], movers, speed, tol, budget=budget, vertex_safe=vertex_safe
                )
                chains[(i, j)] = chain
            labels = search_chain(chain, speed, t_start=arrival, start_latest=latest, budget=budget)
            last = len(chain.points) - 1
            for (jj, kk), lab in labels.items():
                if jj != last:
                    continue
                # The chain's safe intervals at its end are those of vertex j.
                state = (j, kk)
                if state in closed or lab.arrival >= best.get(state, np.inf):
                    continue
                if lab.arrival + h(j) >= upper:
                    continue
                best[state] = lab.arrival
                parent[state] = ((i, k), chain, labels, lab)
                heapq.heappush(heap, (lab.arrival + h(j), lab.arrival, j, kk))
    raise NoPath("no timed path over the visibility graph avoids the moving obstacles")


def _reconstruct(
    parent: dict[Any, Any], end: tuple[int, int], start: Array
) -> tuple[Array, tuple[Wait, ...]]:
    pieces = []
    waits: list[Wait] = []
    state = end
    while parent[state] is not None:
        prev, chain, labels, lab = parent[state]
        rows, w = trace_chain(labels, lab, chain)
        pieces.append(rows)
        waits[:0] = list(w)
        state = prev
    pieces.reverse()
    if not pieces:
        return np.array([[start[0], start[1], 0.0]]), ()
    rows = np.vstack([pieces[0], *[p[1:] for p in pieces[1:]]])
    return rows, tuple(waits)


def plan_timed(
    env: Environment,
    static_map: Any,
    path: Array,
    *,
    envelope: str,
    budget: Budget,
    stats: dict[str, int] | None = None,
) -> Plan:
    """The earliest-arrival plan among ``env``'s moving obstacles (see module docstring).

    ``path`` is the static shortest path from start to goal on ``static_map``.
    """
    tol = tolerance(env.extent)
    speed = env.robot.speed
    movers = moving_envelopes(env, envelope)
    out_stats = dict(stats or {})
    lower = polyline_length(path) / speed
    candidates: list[tuple[Array, tuple[Wait, ...], str]] = []
    gave_up: BudgetExceeded | None = None
    try:
        rows, waits = tune_velocity(path, movers, speed, tol, budget=budget)
        candidates.append((rows, waits, "velocity_tuning"))
    except NoPath:
        pass
    if not candidates or candidates[0][0][-1, 2] > lower + 1e-9:
        extra = side_step_points(path, movers, 10 * tol)
        upper = float(candidates[0][0][-1, 2]) if candidates else np.inf
        try:
            # With a plan in hand, the search is a refinement: it gets a share of the budget.
            share = budget.share(SEARCH_SHARE) if candidates else budget
            rows, waits, sipp_stats = safe_interval_search(
                env, static_map, movers, extra, share, tol, upper=upper - 1e-9
            )
            candidates.append((rows, waits, "safe_interval_search"))
            out_stats.update(sipp_stats)
        except NoPath:
            pass
        except SearchCapReached as exc:
            gave_up = exc
            out_stats["sipp_capped"] = 1
        except BudgetExceeded:
            if not candidates:
                raise
            out_stats["sipp_timed_out"] = 1
    if not candidates:
        if gave_up is not None:
            raise gave_up  # the search stopped short: "no path" would be a claim it cannot make
        raise NoPath("no plan avoids the moving obstacles")
    rows, waits, layer = min(candidates, key=lambda c: float(c[0][-1, 2]))
    out_stats["layer_sipp"] = int(layer == "safe_interval_search")
    return Plan(
        waypoints=rows,
        waits=waits,
        algorithm="visibility",
        envelope=envelope,
        lower_bound=lower,
        stats=out_stats,
    )
