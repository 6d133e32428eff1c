"""Earliest arrival among moving obstacles: velocity tuning and safe-interval search (in the kernel).

Two layers, both exact in continuous time for obstacles translating piecewise-linearly, both in the
compiled kernel (``kernel/timing.hpp``, ``kernel/safe_interval.hpp``):

1. **Velocity tuning** (:func:`planner.timing.velocity.tune_velocity`) of the static shortest path: the
   earliest stop-and-go timing along it.
2. **Safe-interval path planning** (SIPP, Phillips & Likhachev 2011) over the visibility graph:
   states are (vertex, safe interval); an edge is driven at full speed with optional stops at its
   start and just before each region it crosses, and its collision windows with every moving
   obstacle are computed in closed form. A* on arrival time with the admissible heuristic
   ``|p - goal| / speed`` returns the earliest arrival over the graph.

The graph is start, goal and the static map's standing points (each wrapped circle circumscribed
in steps of :data:`planner.shortest.visibility.STANDING_STEP`), joined by free segments tangent at both
ends, plus — so that the search can go round an obstacle that parks on the path, or step aside from
one that drives along it — the corners of the bounds of each moving obstacle that meets the static
path, at the instants it meets it, at its knots and at rest; each expansion is offered the nearest
of those. The better of the two layers is returned, so the arrival is never later than velocity
tuning's.

Honest answers: :class:`~planner.errors.NoPath` only when the search's open list ran empty (a
proof within the graph) and velocity tuning found nothing either; a search stopped by
:data:`MAX_EXPANSIONS` or by the budget with no plan in hand raises
:class:`~planner.errors.SearchCapReached` or :class:`~planner.errors.BudgetExceeded`. When the
search stops with velocity tuning's plan in hand, that plan is returned with
``stats["proven_earliest"] = 0``; otherwise the plan is the earliest over the graph
(``proven_earliest = 1``).

The visibility planner itself is :func:`plan_visibility`: the static shortest path on a prepared
map (:mod:`planner.shortest.visibility`), handed to :func:`plan_timed` when obstacles move. The
dependency goes one way: the static map offers its kernel object, frame and standing points
(:class:`~planner.shortest.visibility.StaticMap`), and this module builds the movers in that frame
(:func:`map_movers`) and runs the kernel's search on them.

Notes
-----
Optimal among plans whose bends lie on the graph's vertices and whose stops lie on chain stopping
points; not optimal in general (time-optimal planning among moving obstacles is NP-hard in the
plane). Every returned plan is collision-free with respect to the exact envelopes.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .. import _kernel
from ..budget import Budget, seconds_left, timed_out
from ..errors import BudgetExceeded, NoPath, SearchCapReached
from ..geometry import Array, polyline_length, tolerance
from ..model import Environment, Obstacle, Plan, Wait
from ..shortest.visibility import StaticMap, path_plan, prepare, shortest_path
from .movers import MovingSet, movers_of
from .velocity import tune_velocity, waits_of

__all__ = ["MAX_EXPANSIONS", "map_movers", "plan_timed", "plan_visibility", "safe_interval_search"]

MAX_EXPANSIONS = 200_000
"""Expansions after which the search gives up with :class:`~planner.errors.SearchCapReached`: a
bound on work that does not depend on the machine's speed (far beyond what the shared scenarios
need: they finish in tens to hundreds). Giving up is not a proof, so it is never reported as
``NoPath``."""

SEARCH_SHARE = 0.5
"""Share of the remaining budget the safe-interval search may use once velocity tuning has a plan."""


def map_movers(static_map: StaticMap, obstacles: Sequence[Obstacle], envelope: str) -> MovingSet:
    """The moving ``obstacles`` as kernel movers in ``static_map``'s frame, for envelope ``envelope``
    (what :func:`safe_interval_search` takes, and velocity tuning of :meth:`StaticMap.to_map` points)."""
    return movers_of(obstacles, static_map.safety, envelope, origin=static_map.origin)


def safe_interval_search(
    env: Environment,
    static_map: StaticMap,
    movers: MovingSet,
    path: Array,
    budget: Budget,
    upper: float = np.inf,
) -> tuple[Array, tuple[Wait, ...], dict[str, int]]:
    """SIPP from ``env.start`` to ``env.goal`` on ``static_map`` (see module docstring).

    ``path`` is the static shortest path in the caller's frame (its regions place the side-step
    points). States whose optimistic arrival (arrival plus straight-line time to the goal) is not
    below ``upper`` — the arrival of a plan already in hand — are pruned. ``movers`` must be in the
    map's frame (:func:`map_movers`).

    Raises
    ------
    NoPath
        The open list ran empty: no timed path over this graph (a proof within the graph), or the
        start is inside a moving envelope at time 0.
    SearchCapReached
        :data:`MAX_EXPANSIONS` expansions without reaching the goal (no proof either way).
    BudgetExceeded
        The time budget ran out.
    """
    pts, ein, eout = static_map.standing_points()
    a, b = static_map.to_map(np.asarray(env.start)), static_map.to_map(np.asarray(env.goal))
    tol = static_map.tol
    try:
        status, rows, waits, expansions, vertices, chains, edges = static_map.kernel.timed_search(
            movers.kernel,
            static_map.to_map(pts),
            ein,
            eout,
            float(a[0, 0]),
            float(a[0, 1]),
            float(b[0, 0]),
            float(b[0, 1]),
            static_map.to_map(path),
            10 * tol,
            float(env.robot.speed),
            float(tol),
            float(upper),
            int(MAX_EXPANSIONS),
            seconds_left(budget),
        )
    except _kernel.KernelTimeout:
        raise timed_out(budget) from None
    stats = {
        "expansions": int(expansions),
        "graph_vertices": int(vertices),
        "chains": int(chains),
        "chain_searches": int(edges),
    }
    if status == 4:
        raise NoPath("the start is inside a moving obstacle's envelope at time 0")
    if status == 3:
        raise SearchCapReached(
            f"the safe-interval search stopped after {MAX_EXPANSIONS} expansions over "
            f"{int(vertices)} graph vertices without reaching the goal; a plan may exist"
        )
    if status != 0:
        raise NoPath("no timed path over the visibility graph avoids the moving obstacles")
    out = static_map.from_map_rows(rows).copy()
    out[0, :2] = env.start  # exactly the given points, whatever the translation rounded
    out[-1, :2] = env.goal
    out.setflags(write=False)
    return out, static_map.from_map_waits(waits_of(waits, movers)), stats


def plan_timed(
    env: Environment,
    static_map: StaticMap,
    path: Array,
    *,
    envelope: str,
    budget: Budget,
    stats: dict[str, int] | None = None,
) -> Plan:
    """The earliest-arrival plan among ``env``'s moving obstacles (see module docstring).

    ``path`` is the static shortest path from start to goal on ``static_map``.
    """
    moving = env.moving_obstacles
    # env.extent, with the static part's from the map (the same shapes and workspace)
    ends = (abs(env.start[0]), abs(env.start[1]), abs(env.goal[0]), abs(env.goal[1]))
    tol = tolerance(max(static_map.extent, *ends, *(o.shape.extent for o in moving)))
    speed = env.robot.speed
    movers = map_movers(static_map, moving, envelope)
    local = static_map.to_map(path)
    out_stats = dict(stats or {})
    lower = polyline_length(path) / speed
    candidates: list[tuple[Array, tuple[Wait, ...], str]] = []
    gave_up: BudgetExceeded | None = None
    proven = False
    try:
        rows, waits = tune_velocity(local, movers, speed, tol, budget=budget)
        candidates.append(
            (static_map.from_map_rows(rows), static_map.from_map_waits(waits), "velocity_tuning")
        )
        proven = bool(rows[-1, 2] <= lower + 1e-9)  # no plan can arrive before the static bound
    except NoPath:
        pass
    if not proven:
        upper = float(candidates[0][0][-1, 2]) if candidates else np.inf
        try:
            # With a plan in hand, the search is a refinement: it gets a share of the budget.
            share = budget.share(SEARCH_SHARE) if candidates else budget
            rows, waits, sipp_stats = safe_interval_search(
                env, static_map, movers, path, share, upper=upper - 1e-9
            )
            candidates.append((rows, waits, "safe_interval_search"))
            out_stats.update(sipp_stats)
            proven = True
        except NoPath:
            proven = bool(candidates)  # nothing over the graph beats velocity tuning's plan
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
    out_stats["proven_earliest"] = int(proven)
    return Plan(
        waypoints=rows,
        waits=waits,
        algorithm="visibility",
        envelope=envelope,
        lower_bound=lower,
        stats=out_stats,
    )


def plan_visibility(
    env: Environment,
    *,
    envelope: str = "exact",
    budget: Budget | None = None,
    static_map: StaticMap | None = None,
    static_path: tuple[Array, dict[str, int]] | None = None,
) -> Plan:
    """Plan with the visibility planner: the shortest static path, timed if obstacles move.

    A static environment's plan drives the shortest path at robot speed without waits
    (``lower_bound`` = its duration). With moving obstacles the prepared map and the path go to
    :func:`plan_timed`. ``static_map`` is :func:`~planner.shortest.visibility.prepare` of ``env``'s static
    obstacles, reused across queries; ``static_path`` the path and stats
    :func:`~planner.shortest.visibility.shortest_path` gave from ``env.start`` to ``env.goal`` on
    it, when the caller has them (it is not searched for again).

    Raises
    ------
    NoPath, BudgetExceeded, InvalidEnvironment
    """
    if static_map is None:
        static_map = prepare(
            env.obstacles, env.robot, envelope=envelope, workspace=env.workspace, budget=budget
        )
    if static_path is None:
        path, stats = shortest_path(static_map, env.start, env.goal, budget=budget)
    else:
        path, stats = static_path[0], dict(static_path[1])
    if env.moving_obstacles:
        budget = budget or Budget(None)
        return plan_timed(env, static_map, path, envelope=envelope, budget=budget, stats=stats)
    return path_plan(path, env.robot.speed, envelope=envelope, stats=stats)
