"""Velocity tuning: the earliest stop-and-go timing along a fixed geometric path.

Path–velocity decomposition (Kant & Zucker 1986): the path is fixed; the robot moves along it at
exactly its speed or stands still. Moving obstacles forbid open regions of the (arc length, time)
plane (:mod:`planner.regions`). The robot may stand only where and when no region covers it, and a
full-speed hop between two stopping points is allowed for the departure times that miss every
region. The paper's waiting concept is the special case of one wait at one computed spot.

Stopping points are the path's vertices and, for every region, the point just before the region
begins along the path (an optimal stop-and-go timing only needs to wait where a region would
otherwise be entered). Standing at a point is allowed on the *safe intervals* (closed complements
of the forbidden open intervals). A Dijkstra over (stopping point, safe interval) states ordered by
arrival time — safe interval path planning on a chain (Phillips & Likhachev 2011) — returns the
earliest arrival; every step is computed in closed form, without time steps.

Notes
-----
Exact with respect to the envelopes and the candidate stopping points; the envelopes contain the
true forbidden set, so the timing is safe for the true shapes.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .budget import Budget
from .errors import NoPath
from .geometry import Array
from .model import Wait
from .regions import MovingEnvelope, Region, as_moving_set, leg_regions

__all__ = [
    "Interval",
    "standing_intervals",
    "safe_intervals",
    "Chain",
    "build_chain",
    "ChainLabel",
    "search_chain",
    "tune_velocity",
    "timed_waypoints",
    "timeline_conflict",
    "trace_chain",
]

INF = math.inf

HORIZON = 1e7
"""Latest time (s, about four months) a plan may use. Beyond it float64 loses the sub-micrometre
resolution that timing needs, and an obstacle that clears a path only then has parked for good."""

Interval = tuple[float, float, str]
"""An open forbidden interval ``(lo, hi)`` of time and the obstacle id behind it."""


def standing_intervals(p: Array, movers: Sequence[MovingEnvelope], t_from: float = 0.0) -> list[Interval]:
    """Open time intervals during which standing at point ``p`` is forbidden, per obstacle."""
    p = np.asarray(p, dtype=np.float64)
    out: list[Interval] = []
    for mv, off, w, ta, tb in as_moving_set(movers).windows(p, p, t_from):
        for normals, c in mv.planes:
            # n . (p - off - w (t - ta)) < c   <=>   k (t - ta) < r  with  k = -(n . w)
            k = -(normals @ w)
            r = c - normals @ (p - off)
            if np.any((k == 0) & (r <= 0)):
                continue
            with np.errstate(divide="ignore", over="ignore"):
                bound = ta + r / k
            lo = max(ta, float(bound[k < 0].max(initial=-INF)))
            hi = min(tb, float(bound[k > 0].min(initial=INF)))
            if hi > lo:
                out.append((lo, hi, mv.obstacle_id))
    return out


def _merge(intervals: list[Interval]) -> list[Interval]:
    """Union of open intervals, sorted; touching intervals stay separate (their common end point
    is free)."""
    merged: list[list[object]] = []
    for lo, hi, oid in sorted(intervals):
        if merged and lo < float(merged[-1][1]):  # type: ignore[arg-type]
            if hi > float(merged[-1][1]):  # type: ignore[arg-type]
                merged[-1][1] = hi
                merged[-1][2] = oid
        else:
            merged.append([lo, hi, oid])
    return [(float(a), float(b), str(c)) for a, b, c in merged]  # type: ignore[arg-type]


def safe_intervals(forbidden: list[Interval], t_from: float = 0.0) -> list[tuple[float, float, str | None]]:
    """Closed safe intervals from ``t_from`` on, each with the obstacle that ended the wait
    before it (``None`` for the first)."""
    out: list[tuple[float, float, str | None]] = []
    t = t_from
    blame: str | None = None
    for lo, hi, oid in _merge(forbidden):
        if hi <= t:
            continue
        if lo > t:
            out.append((t, lo, blame))
        t = max(t, hi)
        blame = oid
    if t < INF:
        out.append((t, INF, blame))
    return out


@dataclass(frozen=True, slots=True, eq=False)
class Chain:
    """Stopping points along a polyline and what forbids standing at them and hopping between.

    ``points[j]`` is a stopping point, ``s[j]`` its arc length; ``safe[j]`` its safe intervals;
    ``windows[j]`` the merged forbidden departure windows of the hop ``j -> j+1``;
    ``vertex[j]`` is True where the point is a vertex of the polyline.
    """

    points: Array
    s: Array
    safe: tuple[tuple[tuple[float, float, str | None], ...], ...]
    windows: tuple[tuple[Interval, ...], ...]
    vertex: tuple[bool, ...]


def build_chain(
    polyline: Array,
    movers: Sequence[MovingEnvelope],
    speed: float,
    tol: float,
    *,
    t_from: float = 0.0,
    budget: Budget | None = None,
    vertex_safe: dict[tuple[float, float, float], tuple[tuple[float, float, str | None], ...]] | None = None,
) -> Chain:
    """The :class:`Chain` of ``polyline`` ``(n, 2)`` among ``movers``.

    ``vertex_safe``: a cache of the safe intervals at the polyline's vertices (keyed by point
    and ``t_from``), shared by the chains of a search whose edges meet at the same vertices.
    """
    pts: list[Array] = []
    ss: list[float] = []
    is_vertex: list[bool] = []
    hop_windows: list[list[Interval]] = []
    s_base = 0.0
    n = len(polyline)
    for i in range(n - 1):
        if budget is not None:
            budget.check()
        a, b = polyline[i], polyline[i + 1]
        length = float(np.hypot(*(b - a)))
        if length == 0.0:
            continue
        regions = leg_regions(a, b, movers, t_from)
        cuts = {0.0}
        for r in regions:
            s_stop = r.s_min - tol
            if 0.0 < s_stop < length:
                cuts.add(s_stop)
        local = sorted(cuts)
        u = (b - a) / length
        for j, s_local in enumerate(local):
            pts.append(a + u * s_local)
            ss.append(s_base + s_local)
            is_vertex.append(j == 0)
            s_next = local[j + 1] if j + 1 < len(local) else length
            hop_windows.append(_hop_windows(regions, s_local, s_next, speed))
        s_base += length
    pts.append(np.asarray(polyline[-1], dtype=np.float64))
    ss.append(s_base)
    is_vertex.append(True)
    safe_list = []
    for p, at_vertex in zip(pts, is_vertex, strict=True):
        key = (float(p[0]), float(p[1]), t_from)
        got = vertex_safe.get(key) if vertex_safe is not None and at_vertex else None
        if got is None:
            got = tuple(safe_intervals(standing_intervals(p, movers, t_from), t_from))
            if vertex_safe is not None and at_vertex:
                vertex_safe[key] = got
        safe_list.append(got)
    safe = tuple(safe_list)
    return Chain(
        np.array(pts).reshape(-1, 2),
        np.array(ss),
        safe,
        tuple(tuple(w) for w in hop_windows),
        tuple(is_vertex),
    )


def _hop_windows(regions: list[Region], s0: float, s1: float, speed: float) -> list[Interval]:
    out: list[Interval] = []
    for r in regions:
        w = r.departures(s0, s1, speed)
        if w is not None:
            out.append((w[0], w[1], r.obstacle_id))
    return _merge(out)


@dataclass(frozen=True, slots=True)
class ChainLabel:
    """Earliest arrival at stopping point ``j`` within its safe interval ``k``."""

    arrival: float
    j: int
    k: int
    parent: tuple[int, int] | None
    departure: float  # departure time from the parent point
    blame: str | None  # the obstacle that made the robot wait at the parent, if it waited


def _earliest_departure(
    t: float, latest: float, windows: Sequence[Interval]
) -> tuple[float, str | None] | None:
    """Earliest ``tau >= t`` outside every open window, or ``None`` if it exceeds ``latest``."""
    blame = None
    for lo, hi, oid in windows:
        if hi <= t:
            continue
        if lo >= t:
            break
        t, blame = hi, oid
    if t > latest or t > HORIZON:
        return None
    return t, blame


def search_chain(
    chain: Chain,
    speed: float,
    *,
    t_start: float = 0.0,
    start_latest: float | None = None,
    budget: Budget | None = None,
) -> dict[tuple[int, int], ChainLabel]:
    """Earliest arrival labels for every reachable (stopping point, safe interval) state.

    The robot is at point 0 at ``t_start`` and may stand there until ``start_latest`` (default:
    the end of the safe interval containing ``t_start``).
    """
    last = len(chain.points) - 1
    labels: dict[tuple[int, int], ChainLabel] = {}
    k0 = None
    for k, (lo, hi, _) in enumerate(chain.safe[0]):
        if lo <= t_start <= hi:
            k0 = k
            break
    if k0 is None:
        return labels
    heap: list[tuple[float, int, int, tuple[int, int] | None, float, str | None]] = [
        (t_start, 0, k0, None, t_start, None)
    ]
    while heap:
        if budget is not None:
            budget.check()
        arrival, j, k, parent, dep, blame = heapq.heappop(heap)
        if (j, k) in labels:
            continue
        labels[(j, k)] = ChainLabel(arrival, j, k, parent, dep, blame)
        if j == last:
            continue
        hi = chain.safe[j][k][1]
        if j == 0 and start_latest is not None:
            hi = min(hi, start_latest)
        dt = (chain.s[j + 1] - chain.s[j]) / speed
        for k2, (lo2, hi2, blame2) in enumerate(chain.safe[j + 1]):
            if (j + 1, k2) in labels or hi2 < arrival + dt:
                continue
            if lo2 > hi + dt:
                break
            start = max(arrival, lo2 - dt)
            got = _earliest_departure(start, min(hi, hi2 - dt), chain.windows[j])
            if got is None:
                continue
            tau, why = got
            if why is None and tau > arrival:
                why = blame2
            heapq.heappush(heap, (tau + dt, j + 1, k2, (j, k), tau, why))
    return labels


def trace_chain(
    labels: dict[tuple[int, int], ChainLabel], end: ChainLabel, chain: Chain
) -> tuple[Array, tuple[Wait, ...]]:
    """Waypoints ``(m, 3)`` and waits of the chain timing that ends in label ``end``."""
    rows: list[tuple[float, float, float]] = []
    waits: list[Wait] = []
    lab: ChainLabel | None = end
    while lab is not None:
        p = chain.points[lab.j]
        rows.append((float(p[0]), float(p[1]), lab.arrival))
        if lab.parent is None:
            break
        parent = labels[lab.parent]
        pp = chain.points[parent.j]
        if lab.departure > parent.arrival:
            rows.append((float(pp[0]), float(pp[1]), lab.departure))
            waits.append(
                Wait((float(pp[0]), float(pp[1])), parent.arrival, lab.departure - parent.arrival, lab.blame)
            )
        lab = parent
    rows.reverse()
    waits.reverse()
    return _compact(np.array(rows)), tuple(waits)


def _compact(rows: Array) -> Array:
    """Drop stopping points where the robot neither waits nor turns."""
    keep = [0]
    for i in range(1, len(rows) - 1):
        a, b, c = rows[keep[-1]], rows[i], rows[i + 1]
        waits_here = b[2] != c[2] and b[0] == c[0] and b[1] == c[1]
        waited_before = b[0] == a[0] and b[1] == a[1]
        ab = b[:2] - a[:2]
        bc = c[:2] - b[:2]
        straight = abs(ab[0] * bc[1] - ab[1] * bc[0]) <= 1e-12 * max(
            1.0, float(np.dot(ab, ab) + np.dot(bc, bc))
        )
        straight = straight and float(np.dot(ab, bc)) > 0
        if waits_here or waited_before or not straight:
            keep.append(i)
    keep.append(len(rows) - 1)
    return rows[keep]


def tune_velocity(
    polyline: Array,
    movers: Sequence[MovingEnvelope],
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
        No timing along this path avoids the moving obstacles (e.g. one parks on it for good).
    """
    polyline = np.asarray(polyline, dtype=np.float64)
    if not movers:
        return timed_waypoints(polyline, speed), ()
    chain = build_chain(polyline, movers, speed, tol, budget=budget)
    labels = search_chain(chain, speed, budget=budget)
    last = len(chain.points) - 1
    ends = [lab for (j, _), lab in labels.items() if j == last]
    if not ends:
        raise _blocked(chain, labels)
    best = min(ends, key=lambda lab: lab.arrival)
    return trace_chain(labels, best, chain)


def _blocked(chain: Chain, labels: dict[tuple[int, int], ChainLabel]) -> NoPath:
    """The NoPath of a chain whose end cannot be reached: ``point`` is the farthest stopping point
    reached, ``obstacle_id`` the obstacle that blocks the hop after it."""
    far = max(labels.values(), key=lambda lab: (lab.j, -lab.arrival), default=None)
    if far is None:
        return NoPath("the path's first point is never free of moving obstacles")
    blame: str | None = None
    windows = chain.windows[far.j] if far.j < len(chain.windows) else ()
    if windows:
        blame = max(windows, key=lambda w: w[1])[2]
    else:
        nxt = chain.safe[far.j + 1] if far.j + 1 < len(chain.safe) else ()
        blame = next((b for _, _, b in nxt if b is not None), None)
    p = chain.points[far.j]
    return NoPath(
        "no stop-and-go timing along the path avoids the moving obstacles"
        + (f" (blocked by {blame!r})" if blame else ""),
        obstacle_id=blame,
        point=(float(p[0]), float(p[1])),
    )


def timeline_conflict(waypoints: Array, movers: Sequence[MovingEnvelope]) -> tuple[str, float] | None:
    """The first (obstacle id, time) at which a timed polyline enters a moving envelope, if any."""
    for i in range(len(waypoints) - 1):
        a, b = waypoints[i], waypoints[i + 1]
        if a[0] == b[0] and a[1] == b[1]:
            for lo, hi, oid in standing_intervals(a[:2], movers, float(a[2])):
                if lo < b[2] and hi > a[2]:
                    return oid, max(lo, float(a[2]))
            continue
        length = float(np.hypot(*(b[:2] - a[:2])))
        speed = length / float(b[2] - a[2])
        for r in leg_regions(a[:2], b[:2], movers, float(a[2])):
            w = r.departures(0.0, length, speed)
            if w is not None and w[0] < a[2] < w[1]:
                return r.obstacle_id, float(a[2])
    return None


def timed_waypoints(polyline: Array, speed: float, t0: float = 0.0) -> Array:
    """Waypoints ``(n, 3)`` of a polyline driven without stopping from time ``t0``."""
    polyline = np.asarray(polyline, dtype=np.float64)
    steps = np.hypot(*np.diff(polyline, axis=0).T) if len(polyline) > 1 else np.zeros(0)
    t = t0 + np.concatenate([[0.0], np.cumsum(steps)]) / speed
    return np.column_stack([polyline, t])
