"""Geometric primitives shared by every module of the planner, vectorised with numpy.

This is the only place with an ``orientation`` test, a distance function or a tolerance. Points are
``float64`` arrays of shape ``(..., 2)``; functions broadcast over leading axes.

Tolerance
---------
One named tolerance, :func:`tolerance`, scaled by the scene's extent,
``REL_TOL * max(1, extent)``, and capped at a tenth of the format's touching tolerance of 1e-6 m
(:data:`TOUCH_TOL`), so that what a planner lets pass as "touching" always stays valid for the
verifier. Coordinates of 1e5 m keep about 1e-11 m of absolute precision in float64, so the capped
1e-7 m there is still far above rounding noise; beyond about 1e8 m the tolerance is floored at four
units in the last place.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "Array",
    "Index",
    "Flags",
    "REL_TOL",
    "TOUCH_TOL",
    "tolerance",
    "as_points",
    "cross",
    "orientation",
    "signed_area",
    "polygon_centroid",
    "ensure_ccw",
    "ring_signed_areas",
    "point_segment_distance",
    "segment_segment_distance",
    "point_in_polygon",
    "segment_hits_polygon",
    "polyline_length",
    "convex_hull",
    "clip_convex",
    "ray_crossings",
    "ragged_neighbours",
]

Array = NDArray[np.float64]
Index = NDArray[np.integer[Any]]
"""Integer arrays: indices, counts, ring numbers."""
Flags = NDArray[np.bool_]

REL_TOL = 1e-9
"""Relative geometric tolerance used by the planners (see module docstring)."""

TOUCH_TOL = 1e-6
"""Absolute tolerance of the format's touching rule: a distance of ``radius + clearance - 1e-6``
still counts as touching. Only the verifier uses it; planners aim for exact clearance."""


def tolerance(extent: float) -> float:
    """The planners' absolute tolerance for a scene whose coordinates reach ``extent`` metres.

    Never below four units in the last place of ``extent``: beyond about 1e8 m float64 resolves less
    than the capped 1e-7 m, and a tolerance below the resolution is none (``planner.plan`` moves such
    scenes to a local frame first, see :mod:`planner.frame`; this floor protects direct callers).
    """
    e = abs(float(extent))
    return max(min(REL_TOL * max(1.0, e), 0.1 * TOUCH_TOL), 4.0 * float(np.spacing(e)))


def as_points(values: Iterable[Iterable[float]] | Array) -> Array:
    """A read-only float64 ``(n, 2)`` copy of ``values``."""
    pts = np.array(values, dtype=np.float64).reshape(-1, 2)
    pts.setflags(write=False)
    return pts


def cross(u: Array, v: Array) -> Array:
    """z-component of the cross product of 2-vectors ``u`` and ``v`` (broadcasting)."""
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def orientation(a: Array, b: Array, c: Array) -> Array:
    """Twice the signed area of triangle ``abc``: > 0 when ``c`` lies left of ``a -> b``."""
    return cross(b - a, c - a)


def signed_area(points: Array) -> float:
    """Signed area of a simple polygon (> 0 when counter-clockwise)."""
    if len(points) == 0:
        return 0.0
    p = points - points[0]  # shift for precision with large coordinates, as polygon_centroid
    x, y = p[:, 0], p[:, 1]
    # p[0] is the origin, so the closing edge adds nothing: slices instead of np.roll's copies.
    return 0.5 * float(np.dot(x[:-1], y[1:]) - np.dot(x[1:], y[:-1]))


def polygon_centroid(points: Array) -> Array:
    """Area centroid of a simple polygon (either orientation)."""
    origin = points[0]
    p = points - origin  # shift for precision with large coordinates
    # p[0] is the origin, so the closing edge adds nothing: slices instead of np.roll's copy.
    p, q = p[:-1], p[1:]
    w = cross(p, q)
    area2 = float(w.sum())
    if area2 == 0.0:
        return np.asarray(points.mean(axis=0))
    c = ((p + q) * w[:, None]).sum(axis=0) / (3.0 * area2)
    return np.asarray(c + origin)


def ensure_ccw(points: Array) -> Array:
    """A read-only float64 ``(n, 2)`` copy of ``points``, in counter-clockwise order."""
    pts = np.array(points, dtype=np.float64).reshape(-1, 2)  # the one copy
    if not signed_area(pts) > 0:
        pts = pts[::-1].copy()
    pts.setflags(write=False)
    return pts


def ring_signed_areas(coords: Array, counts: Index) -> Array:
    """Signed areas of many rings stored concatenated: ``coords`` ``(N, 2)``, ring ``k`` being the
    next ``counts[k]`` points. Each as :func:`signed_area` computes it (shifted to the ring's first
    point), in one pass over all rings; > 0 for a counter-clockwise ring, 0 for one of < 3 points.
    """
    counts = np.asarray(counts, dtype=np.int64)
    if len(coords) == 0:
        return np.zeros(len(counts))
    ring = np.repeat(np.arange(len(counts)), counts)
    starts = np.cumsum(counts) - counts
    p = coords - np.repeat(coords[np.minimum(starts, len(coords) - 1)], counts, axis=0)
    # Consecutive pairs within a ring; the closing edge adds nothing (its end is the origin).
    terms = p[:-1, 0] * p[1:, 1] - p[1:, 0] * p[:-1, 1]
    same = ring[:-1] == ring[1:]
    return np.asarray(0.5 * np.bincount(ring[:-1][same], weights=terms[same], minlength=len(counts)))


def point_segment_distance(p: Array, a: Array, b: Array) -> Array:
    """Distance from points ``p`` to segments ``a b`` (broadcasting over leading axes)."""
    # By coordinates, not einsum over a last axis of two: the same sums, at a fraction of the
    # per-call cost (a fleet asks this of short paths many times).
    p, a, b = np.asarray(p), np.asarray(a), np.asarray(b)
    px, py, ax, ay = p[..., 0], p[..., 1], a[..., 0], a[..., 1]
    abx, aby = b[..., 0] - ax, b[..., 1] - ay
    denom = abx * abx + aby * aby
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(denom > 0, ((px - ax) * abx + (py - ay) * aby) / np.where(denom > 0, denom, 1), 0.0)
    t = np.clip(t, 0.0, 1.0)
    return np.asarray(np.hypot(px - (ax + t * abx), py - (ay + t * aby)))


def segment_segment_distance(p0: Array, p1: Array, q0: Array, q1: Array) -> Array:
    """Exact distance between segments ``p0 p1`` and ``q0 q1`` (broadcasting).

    Zero when they intersect; otherwise the minimum of the four endpoint-to-segment distances,
    which is exact for non-intersecting segments in the plane.
    """
    d1 = orientation(q0, q1, p0)
    d2 = orientation(q0, q1, p1)
    d3 = orientation(p0, p1, q0)
    d4 = orientation(p0, p1, q1)
    crossing = (d1 * d2 < 0) & (d3 * d4 < 0)
    d = np.minimum(
        np.minimum(point_segment_distance(p0, q0, q1), point_segment_distance(p1, q0, q1)),
        np.minimum(point_segment_distance(q0, p0, p1), point_segment_distance(q1, p0, p1)),
    )
    return np.asarray(np.where(crossing, 0.0, d))


def point_in_polygon(p: Array, polygon: Array) -> Array:
    """Even-odd test: is each point of ``p`` (shape ``(..., 2)``) inside ``polygon`` ``(n, 2)``?

    Points exactly on the boundary may go either way; callers that care measure distance.
    """
    p = np.asarray(p, dtype=np.float64)
    a = polygon
    b = np.roll(polygon, -1, axis=0)
    px = p[..., 0][..., None]
    py = p[..., 1][..., None]
    straddles = (a[:, 1] > py) != (b[:, 1] > py)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):  # x_at unused where not straddling
        x_at = a[:, 0] + (py - a[:, 1]) * (b[:, 0] - a[:, 0]) / (b[:, 1] - a[:, 1])
    hits = straddles & (px < x_at)
    return np.asarray(np.count_nonzero(hits, axis=-1) % 2 == 1)


def segment_hits_polygon(a: Array, b: Array, polygon: Array, tol: float) -> bool:
    """Does the open segment ``a b`` pass through the interior of ``polygon``?

    Touching the boundary (within ``tol``), running along an edge or through a vertex is allowed.
    The segment is cut at every point where it meets the boundary; it enters the interior iff it
    properly crosses an edge or the midpoint of one of its pieces lies inside.
    """
    p = polygon
    q = np.roll(polygon, -1, axis=0)
    d = b - a
    length = float(np.hypot(*d))
    o1 = orientation(p, q, a[None, :])
    o2 = orientation(p, q, b[None, :])
    o3 = orientation(a[None, :], b[None, :], p)
    o4 = orientation(a[None, :], b[None, :], q)
    edge_len = np.hypot(*(q - p).T)
    # Strict crossing: the endpoints of each segment are on opposite sides of the other by more
    # than the tolerance (orientation values are lengths times distances).
    proper = (
        (o1 * o2 < 0)
        & (np.abs(o1) > tol * edge_len)
        & (np.abs(o2) > tol * edge_len)
        & (o3 * o4 < 0)
        & (np.abs(o3) > tol * length)
        & (np.abs(o4) > tol * length)
    )
    if proper.any():
        return True
    if length == 0.0:
        return bool(point_in_polygon(a, polygon)) and bool(
            point_segment_distance(a[None, :], p, q).min() > tol
        )
    # Cut the segment at the parameters of boundary vertices lying on it, then test each piece.
    ts = [0.0, 1.0]
    near = np.abs(o3) <= tol * length
    if near.any():
        tp = ((p[near] - a) @ d) / (length * length)
        ts.extend(float(t) for t in tp if 0.0 < t < 1.0)
    ts_arr = np.unique(np.asarray(ts))
    mids = a + ((ts_arr[:-1] + ts_arr[1:]) * 0.5)[:, None] * d
    inside = point_in_polygon(mids, polygon)
    if not inside.any():
        return False
    clearance = point_segment_distance(mids[inside][:, None, :], p[None, :, :], q[None, :, :]).min(axis=1)
    return bool((clearance > tol).any())


def polyline_length(points: Array) -> float:
    """Total Euclidean length of a polyline ``(n, 2)``."""
    if len(points) < 2:
        return 0.0
    return float(np.hypot(*np.diff(points, axis=0).T).sum())


def convex_hull(points: Array) -> Array:
    """Counter-clockwise convex hull (Andrew's monotone chain), without collinear points."""
    pts = np.unique(np.asarray(points, dtype=np.float64), axis=0)
    if len(pts) <= 2:
        return as_points(pts)

    def half(seq: Array) -> list[Array]:
        chain: list[Array] = []
        for pt in seq:
            while len(chain) >= 2 and float(orientation(chain[-2], chain[-1], pt)) <= 0:
                chain.pop()
            chain.append(pt)
        return chain

    lower = half(pts)
    upper = half(pts[::-1])
    return as_points(np.array(lower[:-1] + upper[:-1]))


def clip_convex(polygon: Array, normal: Array, offset: float) -> Array:
    """Clip a convex polygon ``(n, 2)`` to the half-plane ``normal . x <= offset``.

    Sutherland–Hodgman against one plane; returns an ``(m, 2)`` array, possibly empty.
    """
    if len(polygon) == 0:
        return polygon
    # Regions in (s, t) may reach t = inf: a normal component below 1e-15 of the other is zero
    # (not a denormal that turns inf into -inf), and zero components are left out of the dot
    # product and the interpolation (0 * inf is NaN).
    normal = np.where(np.abs(normal) < 1e-15 * float(np.abs(normal).max()), 0.0, normal)
    with np.errstate(invalid="ignore"):
        terms = np.where(normal != 0.0, polygon * normal, 0.0)
    values = terms.sum(axis=1) - offset
    keep: list[Array] = []
    n = len(polygon)
    for i in range(n):
        cur, nxt = polygon[i], polygon[(i + 1) % n]
        vc, vn = values[i], values[(i + 1) % n]
        if vc <= 0:
            keep.append(cur)
        if (vc < 0 < vn) or (vn < 0 < vc):
            frac = vc / (vc - vn) if np.isfinite(vc - vn) else (0.0 if np.isfinite(vc) else 1.0)
            with np.errstate(invalid="ignore"):
                point = cur + (nxt - cur) * frac
            keep.append(np.where(cur == nxt, cur, point))
    return np.array(keep, dtype=np.float64).reshape(-1, 2)


def ray_crossings(p: Array, a: Array, b: Array) -> NDArray[np.bool_]:
    """Does the ray from ``p`` towards ``+x`` cross edge ``a b``? (broadcasting)

    The half-open rule of :func:`point_in_polygon`, with the same arithmetic: an edge counts when
    its end points lie on different sides of the ray's line (an end point exactly on the line
    counts as below it) and the crossing lies strictly right of ``p``. Summing over a polygon's
    edges and taking the parity gives :func:`point_in_polygon`; this form lets a caller test
    points against many polygons at once, with the edges of all of them in one array.
    """
    px, py = p[..., 0], p[..., 1]
    straddles = (a[..., 1] > py) != (b[..., 1] > py)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        x_at = a[..., 0] + (py - a[..., 1]) * (b[..., 0] - a[..., 0]) / (b[..., 1] - a[..., 1])
    return np.asarray(straddles & (px < x_at))


def ragged_neighbours(ring_of: Index) -> tuple[Index, Index]:
    """Previous and next point of each point of rings stored concatenated ("ragged").

    ``ring_of`` gives each point's ring number; the points of a ring are contiguous and in ring
    order. Returns index arrays ``prev``, ``next`` (wrapping within each ring).
    """
    n = len(ring_of)
    idx = np.arange(n)
    if n == 0:
        return idx, idx
    first = np.flatnonzero(np.r_[True, ring_of[1:] != ring_of[:-1]])
    count = np.diff(np.r_[first, n])
    start = np.repeat(first, count)
    last = start + np.repeat(count, count) - 1
    return np.where(idx == start, last, idx - 1), np.where(idx == last, start, idx + 1)
