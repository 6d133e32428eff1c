"""Brute-force reference for static shortest paths: all-pairs visibility + Dijkstra.

Independent of :mod:`planner.shortest.visibility` except for the envelope rings it is given: every vertex of
every ring (convex or not) is a graph node, every pair is an edge when GEOS says the segment does
not meet the union's interior, and Dijkstra runs on the complete graph. Slow (O(n^2) GEOS calls):
small scenes only.
"""

from __future__ import annotations

import heapq
import math

import numpy as np
import shapely

__all__ = ["reference_length", "reference_path", "segment_clear"]


def segment_clear(geometry: shapely.Geometry, a: np.ndarray, b: np.ndarray) -> bool:
    """Does segment ``a b`` stay out of the interior of ``geometry`` (touching allowed)?"""
    if a[0] == b[0] and a[1] == b[1]:
        return not shapely.contains_properly(geometry, shapely.Point(a))
    line = shapely.LineString([a, b])
    # DE-9IM: the line's interior and the geometry's interior must not meet.
    return not bool(shapely.relate_pattern(line, geometry, "T********"))


def reference_length(
    geometry: shapely.Geometry,
    vertices: np.ndarray,
    start: np.ndarray,
    goal: np.ndarray,
    workspace: tuple[float, float, float, float] | None = None,
    tol: float = 1e-9,
) -> float:
    """Length of :func:`reference_path` (``inf`` when there is none)."""
    return reference_path(geometry, vertices, start, goal, workspace, tol)[0]


def reference_path(
    geometry: shapely.Geometry,
    vertices: np.ndarray,
    start: np.ndarray,
    goal: np.ndarray,
    workspace: tuple[float, float, float, float] | None = None,
    tol: float = 1e-9,
) -> tuple[float, list[np.ndarray]]:
    """Length and points of the shortest path from ``start`` to ``goal`` through ``vertices`` avoiding the
    interior of ``geometry`` (``inf`` when there is none). Vertices outside ``workspace``
    (``min_x, min_y, max_x, max_y``) are dropped.

    ``geometry`` is slightly shrunk by ``tol`` (GEOS predicates are exact, while a planner treats a
    segment within ``tol`` of an edge as touching).
    """
    shrunk = geometry.buffer(-tol, join_style="mitre") if tol > 0 else geometry
    shapely.prepare(shrunk)
    pts = [np.asarray(start, float), np.asarray(goal, float)]
    for v in np.asarray(vertices, float):
        if workspace is not None:
            x0, y0, x1, y1 = workspace
            if not (x0 - tol <= v[0] <= x1 + tol and y0 - tol <= v[1] <= y1 + tol):
                continue
        pts.append(v)
    n = len(pts)
    dist = [math.inf] * n
    dist[0] = 0.0
    parent = [-1] * n
    heap = [(0.0, 0)]
    done = [False] * n
    coords = np.array(pts)
    while heap:
        d, u = heapq.heappop(heap)
        if done[u]:
            continue
        done[u] = True
        if u == 1:
            chain = [1]
            while chain[-1] != 0:
                chain.append(parent[chain[-1]])
            return d, [pts[i] for i in reversed(chain)]
        nd = d + np.hypot(*(coords - coords[u]).T)
        cand = np.flatnonzero(~np.asarray(done) & (nd < np.asarray(dist)))
        if len(cand) == 0:
            continue
        lines = shapely.linestrings(
            np.stack([np.broadcast_to(coords[u], (len(cand), 2)), coords[cand]], axis=1)
        )
        # DE-9IM: the segment's interior must not meet the geometry's interior.
        clear = ~shapely.relate_pattern(lines, shrunk, "T********")
        for v in cand[clear].tolist():
            dist[v] = float(nd[v])
            parent[v] = u
            heapq.heappush(heap, (dist[v], v))
    return math.inf, []
